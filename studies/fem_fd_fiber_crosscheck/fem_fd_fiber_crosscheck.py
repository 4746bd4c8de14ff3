"""FEM vs FD on the Fig 5 fiber, with and without matching the hydrodynamic radius; FPI boundary.

The fiber of Fig 5: (0.125, 0.1)–(0.875, 0.1), rest length 0.75, Nb = 60, K_E = 2, passive network
μ = 0.6, λ = 0.4, ζ = 1, at parameters where both FPI schemes converge: ξ = 0, F_s = 0.5, v0 = 60,
dt = 1e-3, T = 2. τ_L is fitted to L(t) (femfib.analysis.exponential_fit) for the paper's FD grid
100 (h = 0.01) and for FEM (P2, mesh_size 0.05 far) at several fiber mesh sizes.

Choosing the mesh size near a fiber from its physical radius
------------------------------------------------------------
An immersed fiber node moves like a disk of the discretisation's hydrodynamic radius
r_h = c h (studies/hydrodynamic_radius; femfib.slip.RH_RATIO): c = 1.05 for the FD 4-point delta
(h = grid spacing), 0.19 for FEM P2 point loads and 0.44 for P1 (h = mean edge length near the
fiber, FEMNetwork.spacing_near). A fiber of physical radius a is therefore resolved with

    FD:   h = a / 1.05,     FEM P2:  fiber_mesh_size = a / 0.19,     FEM P1:  fiber_mesh_size = a / 0.44,

and an FEM run reproduces an FD run of grid spacing h_FD when fiber_mesh_size = (1.05/c) h_FD
("matched" rows below). For P2 this is coarser than the FD grid (5.5 h_FD): P2 point loads are
much more concentrated than the 4-point delta. When that size would be above the far-field size,
the whole mesh takes it (mesh_size = fiber_mesh_size). For a fiber thinner than the resolvable r_h,
keep a coarser mesh and use motion = "slip" with fiber.radius = a (femfib.slip, r_h > a required).

FPI converges iff the spectral radius ρ(M C) < 1, with M = P A⁻¹ Pᵀ (femfib.coupling.mobility)
and C the fiber dashpot (femfib.fibers.dashpot). C is proportional to c = ξ + F_s/v0, so
ρ = c ρ₁ with ρ₁ = ρ(M C₁) at c = 1; the table lists ξ ∈ {0, 0.018, 0.035, 0.1} and
F_s/v0 ∈ {1/30, 1/120}.

    python -m studies.fem_fd_fiber_crosscheck.fem_fd_fiber_crosscheck --preset paper
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

import femfib
from femfib import fibers as fib
from femfib.coupling.base import mobility
from femfib.fibers.slip import RH_RATIO
from femfib.fibers.state import initial_state
from femfib.model import build_model
from femfib.tools.analysis import exponential_fit
from studies.common import cli, output_dir, paper_numbers, public, write_csv

H_FD = 0.01


@dataclass(frozen=True)
class Preset:
    grid: int = 100
    mesh_size: float = 0.05
    # (label, order, fiber_mesh_size); "matched" sizes come from RH_RATIO
    fem_runs: tuple = (
        ("P2 unmatched h=0.01", 2, 0.01),
        ("P2 unmatched h=0.02", 2, 0.02),
        ("P2 unmatched h=0.03", 2, 0.03),
        ("P2 uniform 0.05", 2, 0.05),
        ("P2 matched", 2, None),
        ("P1 matched", 1, None),
        ("P1 unmatched h=0.01", 1, 0.01),
    )
    rho_fem: tuple = ((2, 0.01), (2, 0.02), (2, 0.03), (2, 0.05), (2, None), (1, None))
    end: float = 2.0
    dt: float = 1e-3
    xis: tuple = (0.0, 0.018, 0.035, 0.1)
    fs_over_v0: tuple = (1 / 30, 1 / 120)


PRESETS = {
    "coarse": Preset(
        grid=100,
        fem_runs=(("P2 unmatched h=0.01", 2, 0.01), ("P2 matched", 2, None)),
        rho_fem=((2, 0.01), (2, None)),
        end=0.6,
        dt=2e-3,
    ),
    "paper": Preset(),
}


def matched_size(order: int) -> float:
    return RH_RATIO["fd"] / RH_RATIO[f"fem{order}"] * H_FD


def scene(method: str, preset: Preset, order: int = 2, fiber_mesh_size=None, coupling="fpi", Fs=0.5, v0=60.0, xi=0.0):
    solver = dict(method=method, coupling=coupling)
    if method == "fd":
        solver["grid"] = preset.grid
    else:
        fm = matched_size(order) if fiber_mesh_size is None else fiber_mesh_size
        solver.update(order=order, mesh_size=max(preset.mesh_size, fm), fiber_mesh_size=fm)
    return femfib.load_scene(
        dict(
            name="fig5-crosscheck",
            domain=dict(shape="rectangle", size=[1.0, 1.0]),
            network=dict(mu=0.6, lam=0.4, zeta=1.0),
            fiber=[
                dict(
                    name="f",
                    points=[[0.125, 0.1], [0.875, 0.1]],
                    n_points=60,
                    rest_length=0.75,
                    KE=2.0,
                    xi=xi,
                    Fs=Fs,
                    v0=v0,
                )
            ],
            time=dict(dt=preset.dt, end=preset.end, save_every=0.01),
            solver=solver,
        )
    )


def spacing_and_rh(model, sc, order=None):
    X = initial_state(sc.fibers[0]).X
    if model.kind == "fd":
        return model.network.spacing, RH_RATIO["fd"] * model.network.spacing
    h = model.network.spacing_near(X)
    return h, RH_RATIO[f"fem{order}"] * h


def tau_runs(preset: Preset):
    rows = []
    runs = [(f"FD grid {preset.grid}", "fd", 2, None)] + [(lab, "fem", o, s) for lab, o, s in preset.fem_runs]
    for label, method, order, size in runs:
        sc = scene(method, preset, order, size)
        model = build_model(sc)
        h, rh = spacing_and_rh(model, sc, order)
        t0 = time.perf_counter()
        run = femfib.simulate(sc, progress=False, model=model)
        secs = time.perf_counter() - t0
        t, L = run.series["time"], run.series["length:f"]
        tau, Linf, L0 = exponential_fit(t, L)
        rows.append(
            dict(
                run=label,
                method=method,
                order=order if method == "fem" else "",
                fiber_mesh_size=sc.solver.fiber_mesh_size if method == "fem" else "",
                mesh_size=sc.solver.mesh_size if method == "fem" else "",
                h_near_fiber=h,
                r_h=rh,
                n_dofs=model.network.n_dofs,
                tau_L=tau,
                L_inf=Linf,
                L_end=float(L[-1]),
                max_iterations=int(np.max(run.series["iterations"])),
                seconds=secs,
                _t=t,
                _L=L,
            )
        )
    tau_fd = rows[0]["tau_L"]
    for r in rows:
        r["tau_rel_to_fd"] = r["tau_L"] / tau_fd - 1
    return rows


def rho_table(preset: Preset):
    rows = []
    base = fib.dashpot_coefficient(0.0, 1.0, 1.0)  # = 1
    cases = [("fd", 2, None)] + [("fem", o, s) for o, s in preset.rho_fem]
    for method, order, size in cases:
        sc = scene(method, preset, order, size, Fs=1.0, v0=1.0)  # dashpot coefficient c = 1
        model = build_model(sc)
        st = initial_state(sc.fibers[0])
        P = model.network.interpolation(st.X)
        _, M = mobility(model.network, P)
        C1 = fib.dashpot(st).toarray() / base
        rho1 = float(np.max(np.abs(np.linalg.eigvals(M @ C1))))
        h, rh = spacing_and_rh(model, sc, order)
        label = (
            f"FD grid {preset.grid}"
            if method == "fd"
            else (f"P{order} fiber_mesh_size {sc.solver.fiber_mesh_size:.4g}" + (" (matched)" if size is None else ""))
        )
        for fsv in preset.fs_over_v0:
            for xi in preset.xis:
                c = xi + fsv
                rows.append(
                    dict(
                        case=label,
                        h_near_fiber=h,
                        r_h=rh,
                        xi=xi,
                        Fs_over_v0=fsv,
                        c=c,
                        rho1=rho1,
                        rho=c * rho1,
                        fpi_converges=bool(c * rho1 < 1),
                    )
                )
    return rows


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    return {"tau": tau_runs(p), "rho": rho_table(p), "paper": paper_numbers(__file__)}


def plot(res, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for r in res["tau"]:
        ax[0].plot(r["_t"], r["_L"], label=f"{r['run']}: τ_L = {r['tau_L']:.4g} ({100 * r['tau_rel_to_fd']:+.1f}%)")
    ax[0].set_xlabel("t")
    ax[0].set_ylabel("fiber length")
    ax[0].legend(fontsize=7)
    ax[0].set_title("Fig 5 fiber, ξ = 0, F_s/v0 = 1/120")
    cases = list(dict.fromkeys(r["case"] for r in res["rho"]))
    for k, case in enumerate(cases):
        for fsv, ls in zip(sorted({r["Fs_over_v0"] for r in res["rho"]}, reverse=True), ("-", "--")):
            sel = [r for r in res["rho"] if r["case"] == case and r["Fs_over_v0"] == fsv]
            ax[1].plot(
                [r["xi"] for r in sel],
                [r["rho"] for r in sel],
                f"C{k}o" + ls,
                label=f"{case}, F_s/v0 = 1/{round(1 / fsv)}" if ls == "-" else None,
            )
    ax[1].axhline(1.0, color="k", lw=0.8)
    ax[1].set_yscale("log")
    ax[1].set_xlabel("ξ (solid F_s/v0 = 1/30, dashed 1/120)")
    ax[1].set_ylabel("ρ(M C)  (FPI converges below 1)")
    ax[1].legend(fontsize=6)
    fig.tight_layout()
    path = out / "fem_fd_fiber_crosscheck.png"
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def main(argv=None):
    args = cli(__doc__.splitlines()[0]).parse_args(argv)
    out = output_dir(__file__, args.out, args.preset)
    res = run(args.preset)
    write_csv(out / "tau_L.csv", [public(r) for r in res["tau"]])
    write_csv(out / "spectral_radius.csv", res["rho"])
    plot(res, out)
    for r in res["tau"]:
        print({k: (round(v, 5) if isinstance(v, float) else v) for k, v in r.items() if not k.startswith("_")})
    for r in res["rho"]:
        print({k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.items()})
    return res


if __name__ == "__main__":
    main()
