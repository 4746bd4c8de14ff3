"""A passive free disk under its line tension alone: the FEM free outline (``domain.tension``) against
the closed form, under refinement in h and dt, and the explicit step's stability limit.

The case: a disk of radius R0 = 0.5 with ``domain.boundary = "free"`` and ``domain.tension = γ`` (γ = 0.1),
the network μ = 0.6, λ = 0.4, ζ = 1, no myosin, no fibers, to t = 1. The traction −γ/R on the outline is a
uniform myosin m0 = γ/R's, so the flow is u = C I₁(kr) e_r and dR/dt = C(R) I₁(kR)
(:func:`femfib.reference.free_disk.tension_disk_radius`: R(0.5) = 0.460229, R(1) = 0.420170). Measured:
the contraction R(0) − R(t) of the outline polygon (R = √(area/π)) against R0 − R(t) of the closed form,
at t = 0.5 and 1, over the mesh sizes at a short step (its error in space), and over the steps at one
mesh with the tension explicit (``solver.tension_scheme = "explicit"``: its order in time, from
successive differences; the outline moves by second-order Adams–Bashforth,
:mod:`femfib.network.free_outline`).

Stability: the linearised rate of the outline's normal displacements (the Jacobian of the vertices'
normal velocity with respect to their normal positions, by finite differences: one network solve a
vertex) has real eigenvalues, the stiffest −λ_max; explicit Adams–Bashforth is stable for dt λ_max < 1
(forward Euler: 2). The study runs a disk of radius 2 R0 at 0.8 and 1.5 times that limit with the
tension explicit and reports the growth of the outline's zigzag (the rms second difference of its
vertices' distances from the centroid) over 8 steps.

Measured (paper preset, output/paper/tension_disk.txt): the contraction's relative error at t = 0.5
and 1 is 4.0e-3, 1.1e-3, 2.8e-4 at h = 0.1, 0.05, 0.025 (order 1.92), inside the issue's 1 % from
h = 0.1 on; in dt (h = 0.05, explicit) the successive differences of R fall with order 2.01;
λ_max = 1.79, 3.60, 7.23 at h = 0.1, 0.05, 0.025, i.e. 1.08 γ/(μ h) (the half-space estimate of
:mod:`femfib.network.free_outline`): at 0.8/λ_max the zigzag stays within 0.85–1.17 of its start, at
1.5/λ_max it grows 26–213 times in 8 steps.

    OMP_NUM_THREADS=1 python -m studies.free_boundary.tension_disk --preset paper   # or coarse

Results (``tension_disk.txt``, ``tension_disk.csv``, ``tension_disk.png``) go to
studies/free_boundary/output/<preset>.
"""

from __future__ import annotations

import time

import numpy as np

import femfib
from femfib.reference.free_disk import tension_disk_radius
from studies.common import preset_study_main, write_csv

CASE = dict(R0=0.5, gamma=0.1, mu=0.6, lam=0.4, zeta=1.0, t_end=1.0)
TIMES = (0.5, 1.0)
STABILITY_FACTORS = (0.8, 1.5)  # dt over the explicit limit 1/λ_max
PRESETS = {
    "coarse": dict(mesh_sizes=(0.1, 0.05), dt=0.025, time_h=0.1, time_dts=(0.25, 0.125, 0.0625), stability_h=(0.1,)),
    "paper": dict(
        mesh_sizes=(0.1, 0.05, 0.025),
        dt=0.0125,
        time_h=0.05,
        time_dts=(0.25, 0.125, 0.0625, 0.03125),
        stability_h=(0.1, 0.05, 0.025),
    ),
}


def scene(h: float, dt: float, t_end: float = CASE["t_end"], save_every: float = 0.5, scheme: str = "auto") -> dict:
    """The tension disk as a femfib scene; `scheme`: solver.tension_scheme."""
    c = CASE
    return {
        "name": f"tension-disk-h{h:g}-dt{dt:g}",
        "domain": {"shape": "disk", "center": [0.0, 0.0], "radius": c["R0"], "boundary": "free", "tension": c["gamma"]},
        "network": {"mu": c["mu"], "lam": c["lam"], "zeta": c["zeta"]},
        "time": {"dt": dt, "end": t_end, "save_every": save_every},
        "solver": {"method": "fem", "mesh_size": h, "tension_scheme": scheme},
    }


def fem_run(h: float, dt: float, scheme: str = "auto") -> dict:
    """One run: the contraction at TIMES against the closed form."""
    t0 = time.perf_counter()
    run = femfib.simulate(scene(h, dt, scheme=scheme), progress=False)
    wall = time.perf_counter() - t0
    s = run.series
    R = np.sqrt(s["area"] / np.pi)
    c = CASE
    row = {"h": h, "dt": dt, "scheme": scheme, "vertices": len(run.outline(0)), "wall": wall}
    for t in TIMES:
        k = int(np.argmin(np.abs(s["time"] - t)))
        exact = float(c["R0"] - tension_disk_radius([t], c["R0"], c["gamma"], c["mu"], c["lam"], c["zeta"])[0])
        row[f"R_{t:g}"] = float(R[k])
        row[f"contraction_{t:g}"] = float(R[0] - R[k])
        row[f"exact_{t:g}"] = exact
        row[f"rel_error_{t:g}"] = float((R[0] - R[k] - exact) / exact)
    return row


def stiffest_rate(h: float) -> tuple[float, int]:
    """(λ_max, outline vertices): the most negative eigenvalue's size of the outline's linearised normal
    motion at t = 0 (finite differences, one network solve a vertex)."""
    from femfib.network.ale import vertex_normals

    sc = femfib.load_scene(scene(h, 0.01))
    model = femfib.build_model(sc)
    motion = model.motion
    loop, p = motion.loop, model.grid.p
    xy0 = p[:, loop].T.copy()
    n = vertex_normals(xy0)

    def normal_speeds(xy):
        p[:, loop] = xy.T
        V = motion.boundary_velocity(model.network.solve(motion.outline_load()))
        return (V * n).sum(axis=1)

    base, eps = normal_speeds(xy0), 1e-7
    J = np.zeros((len(loop), len(loop)))
    for j in range(len(loop)):
        xy = xy0.copy()
        xy[j] += eps * n[j]
        J[:, j] = (normal_speeds(xy) - base) / eps
    p[:, loop] = xy0.T
    return float(-np.linalg.eigvals(J).real.min()), len(loop)


def zigzag_growth(h: float, dt: float, steps: int = 8) -> float:
    """The growth over `steps` steps of dt of the outline's zigzag, the rms second difference of its
    vertices' distances from the centroid (the stiffest mode alternates vertex by vertex), over its value
    after the first step, on a disk of radius 2 R0 (so that it contracts little meanwhile)."""
    sc = scene(h, dt, t_end=steps * dt, save_every=dt, scheme="explicit")
    sc["domain"]["radius"] = 2 * CASE["R0"]
    run = femfib.simulate(sc, progress=False)
    zig = []
    for k in range(len(run.times)):
        xy = run.outline(k)
        r = np.linalg.norm(xy - [run.series["centroid_x"][k], run.series["centroid_y"][k]], axis=1)
        zig.append(float(np.sqrt(np.mean((np.roll(r, -1) - 2 * r + np.roll(r, 1)) ** 2))))
    return zig[-1] / zig[1]


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    space = [fem_run(h, p["dt"]) for h in p["mesh_sizes"]]
    in_time = [fem_run(p["time_h"], dt, scheme="explicit") for dt in p["time_dts"]]  # the explicit step's order
    orders = {}
    for t in TIMES:
        e = np.abs([r[f"rel_error_{t:g}"] for r in space])
        orders[f"h_{t:g}"] = float(np.polyfit(np.log([r["h"] for r in space]), np.log(e), 1)[0])
        q = [r[f"R_{t:g}"] for r in in_time]
        d = np.abs(np.diff(q))
        orders[f"dt_{t:g}"] = [float(np.log2(d[k] / d[k + 1])) for k in range(len(d) - 1)]
    stability = []
    for h in p["stability_h"]:
        lam_max, k = stiffest_rate(h)
        limit = 1.0 / lam_max
        row = {
            "h": h,
            "vertices": k,
            "lambda_max": lam_max,
            "ab2_limit": limit,
            "mu_h_over_gamma": CASE["mu"] * h / CASE["gamma"],
        }
        for f in STABILITY_FACTORS:
            row[f"growth_{f:g}"] = zigzag_growth(h, f * limit)
        stability.append(row)
    return {"preset": preset, "space": space, "in_time": in_time, "orders": orders, "stability": stability}


def summary(res: dict) -> str:
    c = CASE
    lines = [
        f"tension disk ({res['preset']}): R0 = {c['R0']:g}, γ = {c['gamma']:g}, μ = {c['mu']:g}, λ = {c['lam']:g}, "
        f"ζ = {c['zeta']:g}; closed form R0 − R = "
        + ", ".join(f"{res['space'][0][f'exact_{t:g}']:.6f} (t = {t:g})" for t in TIMES),
        f"{'h':>6} {'dt':>7} {'verts':>5} "
        + " ".join(f"{'R0-R t=' + format(t, 'g'):>12} {'rel err':>9}" for t in TIMES)
        + f" {'wall s':>7}",
    ]
    for r in res["space"] + res["in_time"]:
        lines.append(
            f"{r['h']:>6g} {r['dt']:>7g} {r['vertices']:>5d} "
            + " ".join(f"{r[f'contraction_{t:g}']:>12.6f} {r[f'rel_error_{t:g}']:>9.2e}" for t in TIMES)
            + f" {r['wall']:>7.1f}"
        )
    o = res["orders"]
    lines.append("orders in h (relative error): " + ", ".join(f"t = {t:g}: {o[f'h_{t:g}']:.2f}" for t in TIMES))
    lines.append(
        f"orders in dt at h = {res['in_time'][0]['h']:g} (successive differences of R): "
        + "; ".join(f"t = {t:g}: " + ", ".join(f"{v:.2f}" for v in o[f"dt_{t:g}"]) for t in TIMES)
    )
    lines.append("stability of the explicit step (λ_max: the stiffest outline mode's rate at t = 0):")
    head = " ".join(f"{'zigzag ×' + format(f, 'g'):>11}" for f in STABILITY_FACTORS)
    lines.append(f"{'h':>6} {'verts':>5} {'λ_max':>8} {'1/λ_max':>8} {'μh/γ':>6} {head}")
    for r in res["stability"]:
        growth = " ".join(f"{r[f'growth_{f:g}']:>11.3g}" for f in STABILITY_FACTORS)
        lines.append(
            f"{r['h']:>6g} {r['vertices']:>5d} {r['lambda_max']:>8.3f} {r['ab2_limit']:>8.4f} "
            f"{r['mu_h_over_gamma']:>6.3f} {growth}"
        )
    lines.append(
        "(zigzag ×f: the outline's zigzag after 8 steps of dt = f/λ_max over its value after the first, on a disk of "
        "radius 2 R0; Adams–Bashforth's growth factor of the stiffest mode per step is 0.74 at f = 0.8, 1.69 at 1.5)"
    )
    return "\n".join(lines)


def write(res: dict, out) -> None:
    write_csv(
        out / "tension_disk.csv",
        [{"part": "space", **r} for r in res["space"]] + [{"part": "time", **r} for r in res["in_time"]],
    )
    write_csv(out / "tension_disk_stability.csv", res["stability"])
    (out / "tension_disk.txt").write_text(summary(res) + "\n")
    from femfib.tools.plots import pyplot

    plt = pyplot()
    fig, ax = plt.subplots(1, 2, figsize=(10, 4), layout="constrained")
    for t, mark in zip(TIMES, "os"):
        ax[0].loglog(
            [r["h"] for r in res["space"]],
            [abs(r[f"rel_error_{t:g}"]) for r in res["space"]],
            mark + "-",
            label=f"t = {t:g}",
        )
    hs = np.array([r["h"] for r in res["space"]])
    e0 = abs(res["space"][0]["rel_error_1"])
    ax[0].loglog(hs, e0 * (hs / hs[0]) ** 2, "k:", label="slope 2")
    ax[0].axhline(0.01, color="0.6", lw=0.8, ls="--", label="1 %")
    ax[0].set(xlabel="mesh size h", ylabel="|relative error| of R0 − R", title="against the closed form")
    ax[0].legend(fontsize=8)
    dts = [r["dt"] for r in res["in_time"]]
    d = np.abs(np.diff([r["R_1"] for r in res["in_time"]]))
    ax[1].loglog(dts[1:], d, "o-", label="|R(1; dt) − R(1; 2 dt)|")
    ax[1].loglog(dts[1:], d[0] * (np.array(dts[1:]) / dts[1]) ** 2, "k:", label="slope 2")
    ax[1].set(xlabel="dt", ylabel="successive difference", title=f"in time (h = {res['in_time'][0]['h']:g})")
    ax[1].legend(fontsize=8)
    fig.savefig(out / "tension_disk.png", dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    return preset_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
