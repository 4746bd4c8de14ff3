"""Figs 7, 8 and S4 (Movies 1, 2): four peripheral stress fibers in a contractile network, and the
ablation of the left one.

Four fibers lie 0.1 from the edges of the unit square, each from 0.125 to 0.875 (rest length
0.75, Nb = 64), ends adhered (k_adh = 100), K_E = 0.25, K_B = 0.001, ξ = 0.035, F_s = 0.05,
v0 = 15. The network (μ = 0.6, λ = 0.4, α = β = 0.5623, d0 = 0.00178) starts from the steady
myosin of Fig 3b (top), computed here by running that scene to its steady state (or to a time
cap: the steady state femfib reaches is reported). The left fiber is cut between its nodes 31 and
32 at t = 30; the run goes on to t = 50.

Measured: when the fibers become stationary before the cut; the sign of the midline velocity
u(x, 0.5) next to the left and right fibers before the cut; the right fiber's outward velocity
after the cut (paper: > 0 at t ≈ 36.7, balanced again by 50); left–right symmetry breaking (the
x-centroid of bound myosin, max flow speed on either half); and (Fig S4) the length of an
ablated piece, fitted from 2.5 after the cut by L(t) = L∞ + (L(t0) − L∞) e^{−(t−t0)/τ_L}, in the
active network and in passive networks with one and with four fibers. The isolated prediction
for a piece of 31 of the 63 rest segments is 0.75 · 31/63 · (1 − F_s/K_E) = 0.2952.

    python -m studies.fig7_fig8_peripheral_fibers.fig7_fig8_peripheral_fibers --preset paper
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

import femfib
from femfib.io.fields import frame_fields
from femfib.scene.data import ADAPTIVE_TOL
from femfib.tools.analysis import exponential_fit
from studies.common import cli, output_dir, paper_numbers, write_csv

FIBER = dict(KE=0.25, KB=0.001, xi=0.035, Fs=0.05, v0=15.0)
NETWORK = dict(mu=0.6, lam=0.4)
MYOSIN = dict(alpha=0.5623, beta=0.5623, d0=0.00178)
SPOT = [{"gaussian": {"center": [0.5, 0.5], "width": 0.1, "amplitude": 1.0}}]


@dataclass(frozen=True)
class Preset:
    grid: int = 128
    n_points: int = 64
    dt: float = 1e-3
    myosin_cap: float = 30.0  # time cap for the Fig 3b steady state (femfib compacts, see fig3b study)
    t_cut: float = 30.0
    end: float = 50.0
    passive_end: float = 20.0  # passive S4 runs: cut at passive_cut, run this long after
    passive_cut: float = 0.5
    fit_delay: float = 2.5
    save_every: float = 0.1
    coupling: str = "fpi"
    stiff_forces: str = "explicit"
    adaptive: float | None = None  # time.adaptive.tol (None: the fixed step dt)
    fem_mesh_size: float | None = None  # FEM: None → 4/grid, graded to fem_fiber_mesh_size near the fibers
    fem_fiber_mesh_size: float | None = None  # None → 1.3/grid
    cut_remove: int = 0  # nodes the cut takes out besides its segment (the paper's cut: 0)

    def time(self, end: float, save_every: float, **extra) -> dict:
        t = {"dt": self.dt, "end": end, "save_every": save_every, **extra}
        if self.adaptive is not None:
            t["adaptive"] = {"tol": self.adaptive}
        return t


#: FEM P2 mesh size with the hydrodynamic radius of the FD grid: r_h = 1.05 h_FD = 0.19 h_FEM
def matched_fem_mesh_size(grid: int) -> float:
    from femfib.fibers.slip import RH_RATIO

    return RH_RATIO["fd"] / grid / RH_RATIO["fem2"]


PRESETS = {
    # the coarse preset takes femfib's implicit coupling and forces, for a large step
    "coarse": Preset(
        grid=24,
        n_points=16,
        dt=4e-3,
        myosin_cap=1.0,
        t_cut=1.0,
        end=9.0,
        passive_end=8.0,
        passive_cut=0.2,
        fit_delay=1.0,
        save_every=0.1,
        coupling="implicit",
        stiff_forces="implicit",
    ),
    "paper": Preset(),
    # the paper's scene with femfib's error-controlled step (implicit coupling and stiff forces)
    "adaptive": Preset(coupling="implicit", stiff_forces="implicit", adaptive=ADAPTIVE_TOL),
}


def peripheral_fibers(n_points: int, which=("bottom", "top", "left", "right")) -> list[dict]:
    a, b, e = 0.125, 0.875, 0.1
    ends = {
        "bottom": [[a, e], [b, e]],
        "top": [[a, 1 - e], [b, 1 - e]],
        "left": [[e, a], [e, b]],
        "right": [[1 - e, a], [1 - e, b]],
    }
    return [
        {"name": w, "points": ends[w], "n_points": n_points, "adhesion": {"k": 100.0, "nodes": "ends"}, **FIBER}
        for w in which
    ]


def _solver(p: Preset, method: str) -> dict:
    if method == "fd":
        return {"method": "fd", "grid": p.grid, "coupling": p.coupling, "stiff_forces": p.stiff_forces}
    return {
        "method": "fem",
        "mesh_size": p.fem_mesh_size or 2.0 / p.grid * 2,
        "fiber_mesh_size": p.fem_fiber_mesh_size or 1.0 / p.grid * 1.3,
        "coupling": "implicit",
        "stiff_forces": p.stiff_forces,
    }


def steady_myosin(p: Preset, method: str, out: Path) -> tuple[Path, dict]:
    """Run the Fig 3b (top) scene to steady state; its checkpoint seeds the fiber runs."""
    folder = out / "fig3b_top_steady"
    scene = {
        "name": "fig3b-top",
        "network": NETWORK,
        "myosin": {**MYOSIN, "bound": SPOT, "free": SPOT},
        "time": p.time(p.myosin_cap, 1.0, steady_tol=1e-4),
        "solver": {k: v for k, v in _solver(p, method).items() if k not in ("coupling", "stiff_forces")},
    }
    if method == "fem":  # the FEM mesh for the fibers must be the one the myosin lives on
        scene["fiber"] = peripheral_fibers(p.n_points)
        for f in scene["fiber"]:
            f.update(KE=0.0, Fs=0.0, xi=0.0, KB=0.0, adhesion={"k": 0.0, "nodes": "ends"})
    run = femfib.simulate(scene, out=folder, progress=False)
    s = run.series
    info = {
        "status": run.status,
        "t_end": float(s["time"][-1]),
        "max_bound_myosin": float(s["max_bound_myosin"][-1]),
        "max_free_myosin": float(s["max_free_myosin"][-1]),
    }
    return folder / "checkpoint.npz", info


def _fiber_scene(
    p: Preset, method: str, name: str, fibers: list[dict], myosin_file: Path | None, t_cut: float, end: float
) -> dict:
    d = {
        "name": name,
        "network": NETWORK,
        "fiber": fibers,
        "event": [
            {"time": t_cut, "ablate": {"fiber": "left", "after_node": p.n_points // 2 - 1, "remove": p.cut_remove}}
        ],
        "time": p.time(end, p.save_every),
        "solver": _solver(p, method),
    }
    if myosin_file is not None:
        d["myosin"] = {**MYOSIN, "from_file": str(myosin_file)}
    return d


def _piece_fit(run, p: Preset, t_cut: float, piece="left.0") -> dict:
    t = run.series["time"]
    L = run.series[f"length:{piece}"]
    rest = 0.75 * (p.n_points // 2 - 1) / (p.n_points - 1)
    tau, L_inf, _ = exponential_fit(t, L, t_start=t_cut + p.fit_delay)
    return {
        "tau_L": tau,
        "final_length": L_inf,
        "rest_length": rest,
        "isolated_prediction": rest * (1 - FIBER["Fs"] / FIBER["KE"]),
        "apparent_Fs_over_KE": 1 - L_inf / rest,
        "length_at_end": float(L[-1]),
    }


def _fiber_speed(state, name):
    for f, U in zip(state.fibers, state.U):
        if f.name == name:
            return float(np.linalg.norm(U, axis=1).max())
    return np.nan


def _analyse_active(run, p: Preset) -> dict:
    t = run.times
    states = run.states
    pre = [s for s in states if s.t < p.t_cut - 1e-9]
    speeds = np.array([max(_fiber_speed(s, n) for n in ("bottom", "top", "left", "right")) for s in pre])
    stationary = next((s.t for s, v in zip(pre, speeds) if v < 0.05 * speeds.max()), np.nan)
    xs = np.linspace(0.02, 0.98, 97)
    mid = np.column_stack([xs, np.full_like(xs, 0.5)])
    k_pre = len(pre) - 1
    u_pre = run.velocity(mid, frame=k_pre)[:, 0]
    near_left = u_pre[(xs > 0.1) & (xs < 0.2)]
    near_right = u_pre[(xs > 0.8) & (xs < 0.9)]
    out = {
        "stationary_time": stationary,
        "t_pre_cut": float(t[k_pre]),
        "midline_u_near_left_min": float(near_left.min()),
        "midline_u_near_left_max": float(near_left.max()),
        "midline_u_near_right_min": float(near_right.min()),
        "midline_u_near_right_max": float(near_right.max()),
    }
    # after the cut: the right fiber's outward (x) velocity, and symmetry breaking
    target = p.t_cut + 0.335 * (p.end - p.t_cut)  # paper's t ≈ 36.69 for a 30 → 50 run
    k = int(np.argmin(np.abs(t - target)))
    Ur = states[k].U[[f.name for f in states[k].fibers].index("right")]
    out.update(
        t_right=float(t[k]),
        right_fiber_mean_vx=float(Ur[:, 0].mean()),
        right_fiber_mean_vx_end=float(states[-1].U[[f.name for f in states[-1].fibers].index("right")][:, 0].mean()),
    )
    m = states[-1].m
    model = run.model
    if model.kind == "fd":
        xc, _ = np.meshgrid(*model.grid.cell_centres(), indexing="ij")
        out["bound_myosin_x_centroid"] = float((m * xc).sum() / m.sum())
        sp = np.linalg.norm(model.network.velocity_at_cells(states[-1].u), axis=-1)
        out["max_speed_left_half"] = float(sp[xc < 0.5].max())
        out["max_speed_right_half"] = float(sp[xc > 0.5].max())
    out.update({f"piece_{k}": v for k, v in _piece_fit(run, p, p.t_cut).items()})
    return out


def run(preset: str = "coarse", method: str = "fd", out=None) -> dict:
    p = PRESETS[preset]
    outdir = output_dir(__file__, out, preset if method == "fd" else f"{preset}-{method}")
    myosin_file, myosin_info = steady_myosin(p, method, outdir)
    active = femfib.simulate(
        _fiber_scene(p, method, "fig7-fig8-active", peripheral_fibers(p.n_points), myosin_file, p.t_cut, p.end),
        progress=False,
    )
    res = {"myosin_start": myosin_info, "active": _analyse_active(active, p)}
    passive = {}
    for label, which in (("passive_one_fiber", ("left",)), ("passive_four_fibers", ("bottom", "top", "left", "right"))):
        r = femfib.simulate(
            _fiber_scene(
                p,
                method,
                label,
                peripheral_fibers(p.n_points, which),
                None,
                p.passive_cut,
                p.passive_cut + p.passive_end,
            ),
            progress=False,
        )
        passive[label] = _piece_fit(r, p, p.passive_cut)
    res.update(passive)
    res["iterations"] = {
        "mean": float(active.series["iterations"][1:].mean()),
        "max": float(active.series["iterations"].max()),
    }
    res["wall_time_active"] = active.wall_time
    results = {"paper": paper_numbers(__file__), f"femfib-{method}": res}
    _write(outdir, results, active, p, method)
    return results


def _flat(prefix, d, rows):
    for k, v in d.items():
        if isinstance(v, dict):
            _flat(f"{prefix}{k}.", v, rows)
        else:
            rows.append({"quantity": f"{prefix}{k}", "value": v})


def _write(outdir: Path, results: dict, active, p: Preset, method: str):
    rows: list[dict] = []
    _flat("", results[f"femfib-{method}"], rows)
    write_csv(outdir / "summary.csv", rows)
    s = active.series
    write_csv(outdir / "series_active.csv", [{k: float(v[i]) for k, v in s.items()} for i in range(len(s["time"]))])
    try:
        _figures(outdir, active, p)
    except Exception as e:  # pictures must not lose the numbers
        print(f"(figures failed: {e})")


def _figures(outdir: Path, run, p: Preset):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from femfib.tools.plots import draw_frame

    times = [
        0.0,
        p.t_cut / 3,
        2 * p.t_cut / 3,
        p.t_cut - p.dt,
        p.t_cut + 0.025 * (p.end - p.t_cut),
        p.t_cut + 0.15 * (p.end - p.t_cut),
        p.t_cut + 0.335 * (p.end - p.t_cut),
        p.end,
    ]
    t = run.times
    fig, axes = plt.subplots(2, 4, figsize=(18, 8.5))
    for ax, target in zip(axes.ravel(), times):
        k = int(np.argmin(np.abs(t - target)))
        st = run.states[k]
        pts, cells, pdata, cdata = frame_fields(run.model, st)
        draw_frame(ax, pts, cells, pdata, cdata, [f.X for f in st.fibers], title=f"t = {st.t:.2f}")
    fig.suptitle(f"Figs 7–8: peripheral fibers in a contractile network; the left fiber cut at t = {p.t_cut:g}")
    fig.tight_layout()
    fig.savefig(outdir / "fig7_fig8_snapshots.png", dpi=90)
    plt.close(fig)
    s = run.series
    fig, ax = plt.subplots(1, 3, figsize=(15, 4))
    for k in s:
        if k.startswith("length:"):
            ax[0].plot(s["time"], s[k], label=k[7:])
    ax[0].set_xlabel("time")
    ax[0].set_ylabel("fiber length")
    ax[0].legend(fontsize=7)
    ax[1].plot(s["time"], s["max_bound_myosin"], label="max m")
    ax[1].plot(s["time"], s["max_free_myosin"], label="max b")
    ax[1].set_xlabel("time")
    ax[1].legend()
    xs = np.linspace(0.02, 0.98, 97)
    for target in (p.t_cut - p.dt, p.t_cut + 0.335 * (p.end - p.t_cut)):
        k = int(np.argmin(np.abs(t - target)))
        ax[2].plot(
            xs, run.velocity(np.column_stack([xs, np.full_like(xs, 0.5)]), frame=k)[:, 0], label=f"t = {t[k]:.2f}"
        )
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set_xlabel("x")
    ax[2].set_ylabel("u(x, 0.5)")
    ax[2].legend()
    fig.tight_layout()
    fig.savefig(outdir / "fig7_fig8_series.png", dpi=100)
    plt.close(fig)


def main(argv=None):
    args = cli(__doc__.splitlines()[0], presets=tuple(PRESETS)).parse_args(argv)
    res = run(args.preset, args.method, args.out)
    for k, v in res[f"femfib-{args.method}"].items():
        print(k, v)


if __name__ == "__main__":
    main()
