"""Drag on a sphere in the 3D compressible network: the appendix's formula, the closed form, a P2 FEM solve.

Problem (the paper's appendix "Modified IBM for 3D networks", ζ neglected since a ≪ ℓ):
(λ + μ/3)∇(∇·u) + μΔu = 0 outside a sphere of radius a; in the lab frame u = U e_x on the sphere
and u → 0 at infinity (the appendix's sphere frame, u = 0 on it and u → U, is the same flow minus
the constant U).

FEM: vector P2 on the shell a < r < R (femfib.meshes3d.sphere_in_ball, graded from `sphere_size` on
the sphere to `mesh_size`), u = U e_x on r = a, u = 0 on r = R. The drag is the consistent
reaction D = (A u)·1_x summed over the sphere's x-dofs: a(u, v) for the test function v = e_x on
the sphere (one element layer wide), which by Green's formula is the force the sphere exerts on
the network (superconvergent, no stress recovery). The finite outer ball adds a wall effect; the
mobility 1/D(a, R) is fitted as c0 + c1 β + c2 β², β = a/R, over several radii at fixed R (the
method of reflections gives a series in β; for Stokes, 1/K = 1 − 9β/4 + 5β³/2 + …, so the fit's
error is O(β³)), and c0 is the unbounded mobility. The extrapolated drag is compared with
femfib.slip.sphere_drag_3d and with the appendix's formula (sphere_drag_3d.paper.toml).

    python -m studies.sphere_drag_3d.sphere_drag_3d --preset paper
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse.linalg as spla
import skfem

from femfib.fibers.slip import appendix_sphere_drag_3d, sphere_drag_3d
from femfib.geometry.mesh3d import sphere_in_ball
from femfib.network.fem3d import elasticity_matrix, rigid_body_modes
from studies.common import cli, output_dir, paper_numbers, write_csv

MU = 1.0
LAMBDAS = {"lam=2mu/3": 2.0 / 3.0, "lam=10mu": 10.0}


@dataclass(frozen=True)
class Preset:
    radii: tuple = (0.05, 0.075, 0.1, 0.125)  # a, with R = 1
    R: float = 1.0
    sphere_cells: float = 6.0  # sphere_size = a / sphere_cells
    mesh_size: float = 0.25  # at r = R
    grading: float = 0.3
    order: int = 2
    wall_degree: int = 2  # degree of the fit of 1/D in β = a/R


# measured on the paper preset: the fitted β² coefficient of a/D is small (0.016 at λ = 2μ/3, 0.083
# at λ = 10μ, against β¹ −0.24, −0.33), so two radii and a linear fit already extrapolate to 0.3 %
PRESETS = {
    "coarse": Preset(radii=(0.06, 0.1), sphere_cells=3.0, mesh_size=0.5, grading=0.5, wall_degree=1),
    "paper": Preset(),
    "fine": Preset(sphere_cells=8.0, mesh_size=0.2),
}


def fem_drags(
    mu: float,
    lams,
    a: float,
    R: float = 1.0,
    mesh_size: float = 0.25,
    sphere_size: float | None = None,
    grading: float = 0.3,
    order: int = 2,
    direct_max: int = 3000,
) -> dict:
    """P2 (or P1) FEM drag per unit velocity on a sphere of radius a in a ball of radius R for each
    λ in `lams`, on one mesh (module docstring). SuperLU up to `direct_max` free unknowns, AMG-CG
    (rtol 1e-10) above (SuperLU's fill grows too fast in 3D: studies/bench_network_3d.py).
    Returns {"drag": {λ: D}, "n_dofs", "seconds"}."""
    t0 = time.perf_counter()
    mesh = sphere_in_ball(a, R, mesh_size, sphere_size, grading=grading).to_skfem()
    selem = skfem.ElementTetP2() if order == 2 else skfem.ElementTetP1()
    sb = skfem.Basis(mesh, selem, intorder=2 * order)
    vb = skfem.Basis(mesh, skfem.ElementVector(selem), intorder=2 * order)
    comp = np.empty((sb.N, 3), dtype=np.int64)
    for k in range(sb.element_dofs.shape[0]):
        for c in range(3):
            comp[sb.element_dofs[k], c] = vb.element_dofs[3 * k + c]
    sphere = np.unique(sb.get_dofs("sphere").flatten())
    outer = np.unique(sb.get_dofs("outer").flatten())
    D = np.concatenate([comp[sphere].ravel(), comp[outer].ravel()])
    free = np.setdiff1d(np.arange(vb.N), D)
    drags = {}
    for lam in lams:
        A = elasticity_matrix(sb, vb, mu, lam, 0.0)
        x = np.zeros(vb.N)
        x[comp[sphere, 0]] = 1.0
        Aff = A[free][:, free].tocsr()
        rhs = -(A[free][:, D] @ x[D])
        if len(free) <= direct_max:
            x[free] = spla.splu(Aff.tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)).solve(rhs)
        else:
            import pyamg

            B = rigid_body_modes(sb.doflocs.T, comp, vb.N)[free]
            ml = pyamg.smoothed_aggregation_solver(Aff, B=B, symmetry="symmetric", max_coarse=500, coarse_solver="splu")
            x[free], info = spla.cg(Aff, rhs, rtol=1e-10, atol=0.0, M=ml.aspreconditioner(), maxiter=2000)
            if info:
                raise RuntimeError(f"sphere drag: AMG-CG did not converge (a = {a}, λ = {lam})")
        drags[lam] = float((A @ x)[comp[sphere, 0]].sum())
    return {"drag": drags, "n_dofs": int(len(free)), "seconds": time.perf_counter() - t0}


def extrapolate(radii, R, drags, degree: int = 2) -> tuple[float, np.ndarray]:
    """Unbounded drag per unit radius, D∞/a, from 1/D(a, R) ≈ (c0 + c1 β + c2 β²)/a, β = a/R
    (polynomial of `degree`, at most len(radii) − 1)."""
    beta = np.asarray(radii) / R
    mob = 1.0 / (np.asarray(drags) / np.asarray(radii))  # a/D: the mobility times a
    deg = min(degree, len(beta) - 1)
    c = np.polyfit(beta, mob, deg)
    return 1.0 / float(c[-1]), c


def run(preset: str = "coarse", lambdas=tuple(LAMBDAS)) -> dict:
    P = PRESETS[preset]
    paper = paper_numbers(__file__)
    out = {"paper": {}, "femfib-fem": {}, "closed-form": {}, "rows": []}
    lams = {name: LAMBDAS[name] for name in lambdas}
    drags = {name: [] for name in lams}
    for a in P.radii:
        r = fem_drags(MU, list(lams.values()), a, P.R, P.mesh_size * P.R, a / P.sphere_cells, P.grading, P.order)
        for name, lam in lams.items():
            drags[name].append(r["drag"][lam])
            out["rows"].append(
                {
                    "lam_over_mu": lam / MU,
                    "a": a,
                    "R": P.R,
                    "n_dofs": r["n_dofs"],
                    "drag_over_pi_mu_a": r["drag"][lam] / (math.pi * MU * a),
                    "seconds_both_lambdas": round(r["seconds"], 2),
                }
            )
    for name, lam in lams.items():
        d_inf, coeffs = extrapolate(P.radii, P.R, drags[name], P.wall_degree)
        exact = sphere_drag_3d(MU, lam, 1.0)
        out["femfib-fem"][name] = {
            "drag_over_pi_mu_a": d_inf / math.pi,
            "wall_coefficients": [float(c) for c in coeffs],
        }
        out["closed-form"][name] = {"drag_over_pi_mu_a": exact / math.pi}
        out["paper"][name] = {
            "drag_over_pi_mu_a": float(paper["drag_over_pi_mu_a"][name]),
            "formula_check": appendix_sphere_drag_3d(MU, lam, 1.0) / math.pi,
        }
        out["femfib-fem"][name]["rel_error_vs_closed_form"] = d_inf / exact - 1.0
        out["femfib-fem"][name]["rel_error_vs_appendix"] = d_inf / appendix_sphere_drag_3d(MU, lam, 1.0) - 1.0
    return out


def summary(res: dict) -> str:
    lines = ["F/(π μ a U)      FEM (R → ∞)   closed form   appendix   FEM/closed − 1   FEM/appendix − 1"]
    for name in LAMBDAS:
        f, c, p = res["femfib-fem"][name], res["closed-form"][name], res["paper"][name]
        lines.append(
            f"{name:14s} {f['drag_over_pi_mu_a']:12.4f} {c['drag_over_pi_mu_a']:13.4f} "
            f"{p['drag_over_pi_mu_a']:10.4f} {f['rel_error_vs_closed_form']:+15.4f} "
            f"{f['rel_error_vs_appendix']:+17.4f}"
        )
    return "\n".join(lines)


def write(res: dict, out):
    write_csv(out / "drag_by_radius.csv", res["rows"])
    rows = [
        {
            "case": n,
            "fem_extrapolated": res["femfib-fem"][n]["drag_over_pi_mu_a"],
            "closed_form": res["closed-form"][n]["drag_over_pi_mu_a"],
            "appendix": res["paper"][n]["drag_over_pi_mu_a"],
            "fem_vs_closed_form": res["femfib-fem"][n]["rel_error_vs_closed_form"],
            "fem_vs_appendix": res["femfib-fem"][n]["rel_error_vs_appendix"],
        }
        for n in LAMBDAS
    ]
    write_csv(out / "drag.csv", rows)
    plot(res, out / "sphere_drag_3d.png")


def plot(res: dict, path):
    """Drag per πμa against β = a/R: FEM points, the wall fit down to β = 0, the closed form and
    the appendix's value at β = 0."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4))
    for (name, lam), color in zip(LAMBDAS.items(), ("C0", "C1")):
        rows = [r for r in res["rows"] if abs(r["lam_over_mu"] - lam / MU) < 1e-12]
        if not rows:
            continue
        beta = np.array([r["a"] / r["R"] for r in rows])
        d = np.array([r["drag_over_pi_mu_a"] for r in rows])
        c = res["femfib-fem"][name]["wall_coefficients"]  # of a/D in β, D in units of μ a
        bb = np.linspace(0, beta.max(), 50)
        ax.plot(beta, d, "o", color=color, label=f"FEM, {name}")
        ax.plot(bb, 1.0 / (math.pi * np.polyval(c, bb)), "-", color=color, lw=1)
        ax.plot(
            [0],
            [res["closed-form"][name]["drag_over_pi_mu_a"]],
            "*",
            ms=12,
            color=color,
            label=f"12(3λ+4μ)/(6λ+11μ), {name}",
        )
        ax.plot(
            [0],
            [res["paper"][name]["drag_over_pi_mu_a"]],
            "x",
            ms=10,
            mew=2,
            color=color,
            label=f"appendix formula, {name}",
        )
    ax.axhline(6.0, color="gray", ls=":", lw=1, label="Stokes 6 (λ → ∞)")
    ax.set_xlabel("β = a / R (sphere radius / outer ball radius)")
    ax.set_ylabel("drag / (π μ a U)")
    ax.set_title("Sphere in the 3D compressible network")
    ax.set_xlim(-0.01, None)
    ax.legend(fontsize=7, loc="upper right")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv=None):
    ap = cli(__doc__.splitlines()[0], presets=tuple(PRESETS))
    args = ap.parse_args(argv)
    res = run(args.preset)
    out = output_dir(__file__, args.out, args.preset)
    write(res, out)
    print(summary(res))
    for r in res["rows"]:
        print(r)
    print(f"wrote {out}")
    return res


if __name__ == "__main__":
    main()
