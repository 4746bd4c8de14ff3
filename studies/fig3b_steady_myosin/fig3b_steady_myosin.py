"""Fig 3b: does a myosin spot relax to a steady peak (d0 = 0.00178) or spread out (d0 = 0.00562)?

The full active-network system, no fibers (scene: ``fig3b_steady_myosin.toml``):

    div σ = u,   σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ),   σ·n = 0,
    ∂m/∂t = −div(u m) − α m + β b   (m = 0 on inflow),   ∂b/∂t = d0 Δb + α m − β b   (∂b/∂n = 0),

α = β = 0.5623, μ = 0.6, λ = 0.4, m = b = the unit spot at t = 0. Each run goes until the paper's
steady test passes (relative L∞ change of m over 0.2 time units < 1e-4) or until a time cap, and
reports the amplitude (max) and the half-width (FWHM along x through the peak, by linear
interpolation between cell centres; 0.1665 initially; the domain width 1 when the profile never
falls to half its peak) of m and of b, whether it reached steady state, and m_max(t).

Presets: ``coarse`` (32², short cap, for the test), ``paper`` (128², cap 30), ``investigate``
(d0 = 0.00178 only: resolution 32/64/128, initial free myosin spot vs 0, dt 1e-3 vs 5e-4,
and one long 64² run to t = 150).

    python -m studies.fig3b_steady_myosin.fig3b_steady_myosin --preset paper
"""

from __future__ import annotations

import dataclasses
import sys
import time as _time
from pathlib import Path

import numpy as np

from femfib import load_scene
from femfib.model import build_model
from femfib.stepping.stepper import SimulationError, steps
from femfib.tools.analysis import full_width_half_max
from studies.common import fd_study_main, paper_numbers, write_csv

SCENE = Path(__file__).with_suffix(".toml")
D0S = (0.00178, 0.00562)

# each case: (label, d0, grid, dt, end, initial free myosin "spot" | "zero")
PRESETS = {
    "coarse": [(f"d0={d0:g}", d0, 32, 1e-3, 3.0, "spot") for d0 in D0S],
    "paper": [(f"d0={d0:g}", d0, 128, 1e-3, 30.0, "spot") for d0 in D0S],
    "investigate": [
        ("32², b0 = spot", 0.00178, 32, 1e-3, 10.0, "spot"),
        ("64², b0 = spot", 0.00178, 64, 1e-3, 10.0, "spot"),
        ("128², b0 = spot", 0.00178, 128, 1e-3, 10.0, "spot"),
        ("64², b0 = 0", 0.00178, 64, 1e-3, 10.0, "zero"),
        ("128², b0 = 0", 0.00178, 128, 1e-3, 10.0, "zero"),
        ("64², b0 = spot, dt = 5e-4", 0.00178, 64, 5e-4, 10.0, "spot"),
        ("64², b0 = spot, long", 0.00178, 64, 1e-3, 150.0, "spot"),  # does the compacted peak ever settle?
    ],
}
RECORD_EVERY = 0.05  # time between samples of the time series


def peak_measures(x: np.ndarray, field: np.ndarray) -> tuple[float, float]:
    """(amplitude, FWHM along x through the peak) of a cell-centred field (Nx, Ny)."""
    i, j = np.unravel_index(int(np.argmax(field)), field.shape)
    return float(field[i, j]), full_width_half_max(x, field[:, j])


def case_scene(d0: float, grid: int, dt: float, end: float, free: str):
    base = load_scene(SCENE)
    myosin = dataclasses.replace(base.myosin, d0=d0, free=base.myosin.free if free == "spot" else ())
    return dataclasses.replace(
        base,
        name=f"{base.name}-d0={d0:g}-{grid}-{free}",
        myosin=myosin,
        time=dataclasses.replace(base.time, dt=dt, end=end),
        solver=dataclasses.replace(base.solver, grid=grid),
    )


def run_case(label: str, d0: float, grid: int, dt: float, end: float, free: str) -> dict:
    """Run one case to steady state or the cap; the time series and the final peak measures."""
    scene = case_scene(d0, grid, dt, end, free)
    model = build_model(scene)
    x = model.grid.cell_centres()[0]
    stride = max(1, int(round(RECORD_EVERY / dt)))
    series, last, status, message = [], None, "cap", ""
    wall = _time.perf_counter()

    def sample(s):
        am, wm = peak_measures(x, s.m)
        ab, wb = peak_measures(x, s.b)
        series.append(
            dict(
                time=s.t,
                max_bound=am,
                fwhm_bound=wm,
                max_free=ab,
                fwhm_free=wb,
                max_speed=model.network.max_speed(s.u),
                total=model.transport.total(s.m, s.b),
            )
        )

    try:
        for s in steps(scene, model):
            if s.step % stride == 0 or s.steady:
                sample(s)
                if s.step % (100 * stride) == 0:
                    print(
                        f"  {label}: t = {s.t:.4g}, max m = {series[-1]['max_bound']:.4g}", file=sys.stderr, flush=True
                    )
            last = s
            if s.steady:
                status = "steady"
    except SimulationError as e:
        status, message = "failed", str(e)
        last = e.state or last
        if last is not None and (not series or series[-1]["time"] != last.t):
            sample(last)
    final = series[-1]
    return dict(
        label=label,
        d0=d0,
        grid=grid,
        dt=dt,
        cap=end,
        free0=free,
        status=status,
        message=message,
        t_final=final["time"],
        bound_amplitude=final["max_bound"],
        bound_half_width=final["fwhm_bound"],
        free_amplitude=final["max_free"],
        free_half_width=final["fwhm_free"],
        max_bound_ever=max(r["max_bound"] for r in series),
        wall_time=_time.perf_counter() - wall,
        series={k: np.array([r[k] for r in series]) for k in series[0]},
        x=x,
        m=None if last is None else last.m,
        b=None if last is None else last.b,
    )


def run(preset: str = "coarse") -> dict:
    return {"paper": paper_numbers(__file__), "femfib-fd": [run_case(*case) for case in PRESETS[preset]]}


# ----------------------------------------------------------------------------- output

SUMMARY_KEYS = (
    "label",
    "d0",
    "grid",
    "dt",
    "cap",
    "free0",
    "status",
    "t_final",
    "bound_amplitude",
    "bound_half_width",
    "free_amplitude",
    "free_half_width",
    "max_bound_ever",
    "wall_time",
    "message",
)


def write(results: dict, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cases = results["femfib-fd"]
    write_csv(out / "summary.csv", [{k: c[k] for k in SUMMARY_KEYS} for c in cases])
    write_csv(
        out / "series.csv",
        [
            dict(label=c["label"], **{k: float(v[i]) for k, v in c["series"].items()})
            for c in cases
            for i in range(len(c["series"]["time"]))
        ],
    )
    np.savez_compressed(out / "final_myosin.npz", **{f"{c['label']}:{f}": c[f] for c in cases for f in ("m", "b")})

    fig, axs = plt.subplots(1, 3, figsize=(15, 4))
    for c in cases:
        s = c["series"]
        axs[0].semilogy(s["time"], s["max_bound"], label=f"{c['label']} ({c['status']})")
        axs[1].semilogy(s["time"], s["max_free"], label=c["label"])
        axs[2].plot(s["time"], s["fwhm_bound"], label=c["label"])
    for ax, title in zip(axs, ("max bound myosin m", "max free myosin b", "FWHM of m along x through the peak")):
        ax.set_title(title)
        ax.set_xlabel("t")
    axs[0].axhline(0.6, color="k", ls="--", lw=0.8, label="paper, d0 = 0.00178: ≈ 0.6")
    axs[2].axhline(0.1665, color="k", ls=":", lw=0.8, label="initial 0.1665")
    axs[0].legend(fontsize=7)
    axs[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "fig3b_time_series.png", dpi=120)
    plt.close(fig)

    fig, axs = plt.subplots(2, len(cases) + 1, figsize=(4 * (len(cases) + 1), 7.5), squeeze=False)
    for k, c in enumerate(cases):
        for row, f in enumerate(("m", "b")):
            ax = axs[row, k]
            im = ax.imshow(c[f].T, origin="lower", extent=(0, 1, 0, 1), cmap="magma")
            fig.colorbar(im, ax=ax, shrink=0.8)
            ax.set_title(f"{c['label']}: {f}, t = {c['t_final']:.3g} ({c['status']})", fontsize=8)
            j = int(np.unravel_index(int(np.argmax(c[f])), c[f].shape)[1])
            axs[row, -1].plot(c["x"], c[f][:, j], label=c["label"])
    for row, f in enumerate(("bound m", "free b")):
        axs[row, -1].set_title(f"final {f} along x through the peak", fontsize=8)
        axs[row, -1].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(out / "fig3b_final_myosin.png", dpi=110)
    plt.close(fig)


def summary(results: dict) -> str:
    lines = []
    for c in results["femfib-fd"]:
        lines.append(
            f"Fig 3b {c['label']} ({c['grid']}², dt {c['dt']:g}, b0 {c['free0']}): {c['status']} at t = {c['t_final']:.4g}; "
            f"m amplitude {c['bound_amplitude']:.4g}, FWHM {c['bound_half_width']:.4g}; "
            f"b amplitude {c['free_amplitude']:.4g}, FWHM {c['free_half_width']:.4g}; "
            f"max m over the run {c['max_bound_ever']:.4g} [{c['wall_time']:.0f} s]"
            + (f"\n    {c['message']}" if c["message"] else "")
        )
    return "\n".join(lines)


def main(argv=None):
    return fd_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
