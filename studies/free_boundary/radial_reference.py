"""Convergence of the 1D free-disk reference (femfib.reference.free_disk) under refinement.

The contracting spot of ``contracting_spot_case`` (μ = 0.6, λ = 0.4, ζ = 1, α = β = 0.5623, d0 = 0.01,
m0 = b0 = 0.5 exp(−r²/0.1²) + 0.02 on R0 = 0.5, t_end = 1). Space: n_cells doubled at a fixed dt;
time: dt halved at a fixed n_cells. The observed order of a quantity q from three successive runs is
log2(|q_h − q_{h/2}| / |q_{h/2} − q_{h/4}|) (the other discretisation's error cancels in the
differences). Prints the table; ``radial_reference.txt`` beside this file is its committed output.

    OMP_NUM_THREADS=1 python studies/free_boundary/radial_reference.py [--coarse]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from femfib.reference.free_disk import contracting_spot_case, free_disk

SPACE = dict(n_cells=(50, 100, 200, 400, 800), dt=0.005)
TIME = dict(n_cells=200, dt=(0.08, 0.04, 0.02, 0.01, 0.005, 0.0025))
COARSE_SPACE = dict(n_cells=(50, 100, 200), dt=0.01)
COARSE_TIME = dict(n_cells=100, dt=(0.04, 0.02, 0.01))


def run(n_cells: int, dt: float) -> dict:
    """One run of the case: R(t_end), max m(t_end), the relative drift of ∫(m + b) and the wall time."""
    t0 = time.perf_counter()
    sol = free_disk(**contracting_spot_case(), n_cells=n_cells, dt=dt)
    wall = time.perf_counter() - t0
    drift = float(np.max(np.abs(sol.total - sol.total[0])) / sol.total[0])
    return dict(n_cells=n_cells, dt=dt, R=float(sol.R[-1]), m_peak=float(sol.m_peak[-1]), drift=drift, wall=wall)


def observed_orders(values) -> list:
    """log2 of successive difference ratios (one order per three values; NaN for the first two)."""
    d = np.abs(np.diff(np.asarray(values, dtype=float)))
    return [np.nan, np.nan] + [float(np.log2(d[k - 1] / d[k])) for k in range(1, d.size)]


def refinement(rows) -> list:
    """The rows with the observed orders of R(t_end) and max m(t_end) added."""
    pR, pm = observed_orders([r["R"] for r in rows]), observed_orders([r["m_peak"] for r in rows])
    return [dict(r, order_R=a, order_m=b) for r, a, b in zip(rows, pR, pm)]


def space_study(n_cells=SPACE["n_cells"], dt=SPACE["dt"]) -> list:
    return refinement([run(n, dt) for n in n_cells])


def time_study(n_cells=TIME["n_cells"], dt=TIME["dt"]) -> list:
    return refinement([run(n_cells, h) for h in dt])


def table(title: str, rows) -> str:
    head = f"{'n_cells':>8} {'dt':>8} {'R(t_end)':>18} {'max m(t_end)':>18} {'drift ∫(m+b)':>13} {'wall s':>7}"
    lines = [title, head + f" {'order R':>8} {'order m':>8}"]
    for r in rows:
        lines.append(
            f"{r['n_cells']:>8d} {r['dt']:>8.4g} {r['R']:>18.13f} {r['m_peak']:>18.13f} {r['drift']:>13.2e}"
            f" {r['wall']:>7.2f} {r['order_R']:>8.2f} {r['order_m']:>8.2f}"
        )
    return "\n".join(lines)


def main(coarse: bool = False) -> str:
    space, tim = (COARSE_SPACE, COARSE_TIME) if coarse else (SPACE, TIME)
    text = "\n\n".join(
        [
            "free-disk reference, contracting_spot_case (R0 = 0.5, t_end = 1): R(0) = 0.5, max m(0) ≈ 0.52",
            table(f"space: dt = {space['dt']}", space_study(space["n_cells"], space["dt"])),
            table(f"time: n_cells = {tim['n_cells']}", time_study(tim["n_cells"], tim["dt"])),
        ]
    )
    print(text)
    return text


if __name__ == "__main__":
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--coarse", action="store_true", help="three small runs per refinement")
    main(parser.parse_args().coarse)
