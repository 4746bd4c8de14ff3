"""Fig 3a: steady peak amplitude and half-width of bound (m) and free (b) myosin over two sweeps.

The full active-network system, no fibers (scene ``fig3a_myosin_sweep.toml``):

    div σ = u,   σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ),   σ·n = 0,
    ∂m/∂t = −div(u m) − α m + β b,   ∂b/∂t = d0 Δb + α m − β b,

m = b = the unit spot (FWHM 0.1665) at t = 0. Top row (``top.sweep.toml``): d0 × α = β at μ = 0.6,
λ = 0.4; bottom row (``bottom.sweep.toml``): d0 × μ (λ = 2μ/3) at α = β = 1. Each point runs until
the paper's steady test (relative L∞ change of m over 0.2 time units < 1e-4) or a time cap; the
sweep engine (:mod:`femfib.sweep`, dask) writes one row per point: status (``steady`` or
``completed`` = reached the cap), peak and FWHM along x through the peak of m and b.

Presets: ``coarse`` (16², 2 × 2 points a row, cap 1, for the test), ``paper`` (the sweep files:
5 × 5 points a row, 64² and a time cap instead of 128² until steady: t = 12 for the top row, t = 2
for the bottom row; sized for about 20 CPU minutes unloaded, it took far longer on the loaded
machine it ran on, see the note).

    python -m studies.fig3a_myosin_sweep.fig3a_myosin_sweep --preset paper --workers 2
"""

from __future__ import annotations

import argparse
import copy
import dataclasses
import math
import shutil
import time as _time
from pathlib import Path

import numpy as np

from femfib.tools.sweep import Vary, load_sweep, run_sweep
from studies.common import output_dir, paper_numbers

HERE = Path(__file__).resolve().parent
ROWS = {"top": HERE / "top.sweep.toml", "bottom": HERE / "bottom.sweep.toml"}
MEASURES = ("m_peak", "b_peak", "m_halfwidth", "b_halfwidth")
PRESETS = {
    "coarse": {
        "grid": 16,
        "end": 1.0,
        "values": {"top": ([0.001, 0.01], [0.1, 1.0]), "bottom": ([0.001, 0.01], [[0.06, 0.04], [0.6, 0.4]])},
    },
    # the sweep files' points on 64²; the bottom row capped at t = 2 (at t = 12 a point took 6–13
    # minutes on this machine under a load average of 12: 25 points did not fit the time there was)
    "paper": {"grid": 64, "end": {"top": 12.0, "bottom": 2.0}, "values": None},
}


def sweep_for(row: str, preset: str):
    """The row's sweep file, with the preset's grid, cap and (coarse) values."""
    sw = load_sweep(ROWS[row])
    p = PRESETS[preset]
    base = copy.deepcopy(sw.base)
    base["solver"]["grid"] = p["grid"]
    base["time"]["end"] = p["end"][row] if isinstance(p["end"], dict) else p["end"]
    vary = sw.vary
    if p["values"] is not None:
        vary = tuple(Vary(v.keys, tuple(vals)) for v, vals in zip(sw.vary, p["values"][row]))
    return dataclasses.replace(sw, base=base, vary=vary)


def run(preset: str = "coarse", workers: int = 2, scheduler: str | None = None, out: Path | None = None) -> dict:
    out = Path(out) if out is not None else output_dir(__file__, None, preset)
    res = {"paper": paper_numbers(__file__), "femfib-fd": {}, "preset": {"name": preset, **PRESETS[preset]}}
    for row in ROWS:
        sw = sweep_for(row, preset)
        t0 = _time.perf_counter()
        rows = run_sweep(sw, out / "runs" / row, workers=workers, scheduler=scheduler, progress=False)
        res["femfib-fd"][row] = {
            "rows": rows,
            "keys": sw.keys,
            "wall_time": _time.perf_counter() - t0,
            "cpu_time": float(np.nansum([r.get("wall_time", math.nan) for r in rows])),
        }
        shutil.copyfile(out / "runs" / row / "summary.csv", out / f"{row}_summary.csv")
    return res


def _grid(rows: list[dict], xkey: str, ykey: str, measure: str):
    xs = sorted({r[xkey] for r in rows})
    ys = sorted({r[ykey] if not isinstance(r[ykey], list) else r[ykey][0] for r in rows})
    Z = np.full((len(ys), len(xs)), np.nan)
    S = np.zeros((len(ys), len(xs)), bool)
    for r in rows:
        y = r[ykey] if not isinstance(r[ykey], list) else r[ykey][0]
        i, j = ys.index(y), xs.index(r[xkey])
        Z[i, j] = r.get(measure, np.nan)
        S[i, j] = r["status"] == "steady"
    return xs, ys, Z, S


def draw(res: dict, path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm

    fig, axes = plt.subplots(2, 4, figsize=(16, 7.5))
    labels = {"top": ("myosin.alpha", "α = β"), "bottom": ("network.mu", "μ (λ = 2μ/3)")}
    for r, row in enumerate(ROWS):
        rows = res["femfib-fd"][row]["rows"]
        ykey, ylabel = labels[row]
        for c, measure in enumerate(MEASURES):
            ax = axes[r, c]
            xs, ys, Z, S = _grid(rows, "myosin.d0", ykey, measure)
            finite = Z[np.isfinite(Z) & (Z > 0)]
            norm = (
                LogNorm(vmin=finite.min(), vmax=finite.max()) if len(finite) and finite.max() > finite.min() else None
            )
            im = ax.imshow(Z, origin="lower", cmap="viridis", norm=norm, aspect="auto")
            fig.colorbar(im, ax=ax, shrink=0.85)
            for i in range(len(ys)):
                for j in range(len(xs)):
                    txt = f"{Z[i, j]:.3g}" + ("" if S[i, j] else "*")
                    ax.text(j, i, txt, ha="center", va="center", fontsize=7, color="w")
            ax.set_xticks(range(len(xs)), [f"{x:g}" for x in xs], fontsize=7)
            ax.set_yticks(range(len(ys)), [f"{y:g}" for y in ys], fontsize=7)
            ax.set_xlabel("d0")
            ax.set_ylabel(ylabel)
            name = {
                "m_peak": "bound m: peak",
                "b_peak": "free b: peak",
                "m_halfwidth": "bound m: half-width",
                "b_halfwidth": "free b: half-width",
            }[measure]
            ax.set_title(f"{'top' if r == 0 else 'bottom'}: {name}", fontsize=9)
    p = res.get("preset", {})
    grid, end = p.get("grid"), p.get("end")
    caps = ", ".join(f"{k} t = {v:g}" for k, v in end.items()) if isinstance(end, dict) else f"t = {end:g}"
    fig.suptitle(
        f"Fig 3a (femfib FD {grid}², grid cell h = {1 / grid:.4g}, time cap {caps}): peak and FWHM of m and b "
        "at steady state; * = not steady by the cap (values at the cap). Initial peak 1, FWHM 0.1665",
        fontsize=10,
    )
    fig.tight_layout()
    tmp = path.with_name(f".{path.stem}.tmp.png")
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def summary(res: dict) -> str:
    lines = []
    for row, data in res["femfib-fd"].items():
        rows = data["rows"]
        n_steady = sum(r["status"] == "steady" for r in rows)
        lines.append(
            f"{row}: {len(rows)} points, {n_steady} steady, wall {data['wall_time']:.0f} s, "
            f"CPU (sum over points) {data['cpu_time']:.0f} s"
        )
        for r in rows:
            vals = ", ".join(f"{k}={r[k]}" for k in data["keys"] if k not in ("myosin.beta", "network.lam"))
            lines.append(
                f"  {vals}: {r['status']:9s} t={r.get('t_final', math.nan):<6.4g} m {r.get('m_peak', math.nan):.3g} "
                f"(FWHM {r.get('m_halfwidth', math.nan):.3g}), b {r.get('b_peak', math.nan):.3g} "
                f"(FWHM {r.get('b_halfwidth', math.nan):.3g})"
            )
    return "\n".join(lines)


def from_summaries(out: Path, preset: str) -> dict:
    """The results read back from ``<row>_summary.csv`` (to redraw without rerunning)."""
    from femfib.tools.sweep import read_summary

    res = {"paper": paper_numbers(__file__), "femfib-fd": {}, "preset": {"name": preset, **PRESETS[preset]}}
    for row in ROWS:
        rows = read_summary(Path(out) / f"{row}_summary.csv")
        keys = sweep_for(row, preset).keys
        res["femfib-fd"][row] = {
            "rows": rows,
            "keys": keys,
            "wall_time": float("nan"),
            "cpu_time": float(np.nansum([r["wall_time"] for r in rows])),
        }
    return res


def collect(out: Path, preset: str) -> dict:
    """Summaries from whatever points finished (``runs/<row>/point_NNNN/point.json``), for a sweep
    stopped before its end; points not run are listed with status "not run"."""
    import json

    from femfib.tools.sweep import write_summary

    out = Path(out)
    for row in ROWS:
        sw = sweep_for(row, preset)
        points = sw.points()
        rows = []
        for p in points:
            f = out / "runs" / row / p.name / "point.json"
            r = json.loads(f.read_text()) if f.exists() else {"status": "not run", "error": "", "wall_time": math.nan}
            rows.append(r if r.get("digest") in (None, p.digest) else {"status": "stale", "wall_time": math.nan})
        write_summary(out / f"{row}_summary.csv", sw, points, rows)
    return from_summaries(out, preset)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--preset", choices=tuple(PRESETS), default="coarse")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--scheduler", default=None)
    ap.add_argument("--out", default=None)
    ap.add_argument("--redraw", action="store_true", help="redraw the figure from the committed summary CSVs")
    ap.add_argument("--collect", action="store_true", help="summaries and figure from the points finished so far")
    args = ap.parse_args(argv)
    out = output_dir(__file__, args.out, args.preset)
    if args.redraw:
        res = from_summaries(out, args.preset)
    elif args.collect:
        res = collect(out, args.preset)
    else:
        res = run(args.preset, workers=args.workers, scheduler=args.scheduler, out=out)
    draw(res, out / "fig3a_heat_maps.png")
    text = summary(res)
    (out / "summary.txt").write_text(text + "\n")
    print(text)
    print(f"wrote {out}")
    return res


if __name__ == "__main__":
    main()
