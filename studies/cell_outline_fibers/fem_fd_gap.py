"""Where does the square's FEM-vs-FD τ_L gap of the cell-outline study come from?

The medium preset (pre-run 5, cut 5, end 20, dt 1e-2, trapezoidal stiff forces) gives τ_L = 2.666 on
FEM (h = 0.06 bulk / 0.03 at the fibers) against 2.580 on FD 128² (+3.3 %). Three candidate causes:

- the fibers' hydrodynamic radius: FEM P2 r_h ≈ 0.19 · 0.03 = 0.0057 (± 15 % with the node's
  position in its element), FD r_h = 1.05/128 = 0.0082; the slip law (radius 0.003) corrects each
  node's self-mobility to that of radius 0.003 on both;
- the myosin start: the pre-run's compaction is resolution dependent (studies/fig3b_steady_myosin):
  FEM P0 and FD CTU reach different peaks from the same spot;
- the time step (dt = 1e-2; here adaptive, tol 1e-4, except the case prerun-5-fixed-dt).

Each case runs the square on FEM and on FD with the study's settings (its `medium` preset) except the
one named, on shorter times (cut at 2, end 12, the fit from 3 on: 9 time units ≈ 3.5 τ_L), and
reports both τ_L, the final lengths and the myosin peaks at t = 0 and at the cut.

    OMP_NUM_THREADS=1 python -m studies.cell_outline_fibers.fem_fd_gap [case ...]
"""

from __future__ import annotations

import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

import femfib
from studies.cell_outline_fibers import cell_outline_fibers as study
from studies.common import write_csv

# the medium preset on shorter times, with the adaptive preset's step (tol 1e-4, implicit stiff
# forces: ≈ 5× fewer steps than dt = 1e-2; the adaptive preset's own FEM-vs-FD row is the
# medium's fixed dt = 1e-2 against adaptive steps)
BASE = dataclasses.replace(
    study.PRESETS["medium"],
    t_cut=2.0,
    end=12.0,
    fit_delay=1.0,
    cells=("square",),
    adaptive=1e-4,
    stiff_forces="implicit",
)

#: case: (preset, scene edits {fiber key: value}, myosin amplitude)
CASES = {
    "prerun-5": (BASE, {}, 1.0),  # the medium preset's start
    "spot-start": (dataclasses.replace(BASE, myosin_prerun=None), {}, 1.0),
    "no-myosin": (dataclasses.replace(BASE, myosin_prerun=None), {}, 0.0),
    "no-myosin-no-slip": (dataclasses.replace(BASE, myosin_prerun=None), {"motion": "no-slip"}, 0.0),
    "prerun-5-fixed-dt": (dataclasses.replace(BASE, adaptive=None, stiff_forces="trapezoidal"), {}, 1.0),
}
OUT = Path(__file__).resolve().parent / "output" / "fem_fd_gap"


def one(case: str, method: str) -> dict:
    p, edits, amplitude = CASES[case]
    folder = OUT / f"myosin_start_{case}_{method}"  # (git-ignored: the pre-runs' checkpoints)
    folder.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    start = study.myosin_start("square", p, method, 1.0, folder) if amplitude else None
    d = study.scene("square", p, method, 1.0, start)
    for f in d["fiber"]:
        f.update(edits)
    if not amplitude:
        for k in ("bound", "free"):
            d["myosin"][k][0]["gaussian"]["amplitude"] = 0.0
    run = femfib.simulate(d, progress=False)
    row = study.analyse(run, p, "left")
    s = run.series
    k_cut = int(np.argmin(np.abs(s["time"] - p.t_cut)))
    return {
        "case": case,
        "method": method,
        "tau_L": row["tau_L"],
        "final_length": row["final_length"],
        "apparent_Fs_over_KE": row["apparent_Fs_over_KE"],
        "max_bound_myosin_t0": float(s["max_bound_myosin"][0]),
        "max_bound_myosin_cut": float(s["max_bound_myosin"][k_cut]),
        "max_speed_cut": float(s["max_speed"][k_cut]),
        "wall_time": time.perf_counter() - t0,
    }


def main(argv=None):
    cases = (argv if argv is not None else sys.argv[1:]) or list(CASES)
    rows = []
    for c in cases:
        a, b = one(c, "fem"), one(c, "fd")
        rows += [a, b]
        print(
            f"{c:22s} tau_L FEM {a['tau_L']:.4f} FD {b['tau_L']:.4f} ({100 * (a['tau_L'] / b['tau_L'] - 1):+.2f} %)  "
            f"L_inf {a['final_length']:.4f} / {b['final_length']:.4f}  m_max(t0) {a['max_bound_myosin_t0']:.3g} / "
            f"{b['max_bound_myosin_t0']:.3g}",
            flush=True,
        )
        write_csv(OUT / f"gap_{c}.csv", rows[-2:])


if __name__ == "__main__":
    main()
