"""Benchmark of the finite-difference network solver on the Fig 2 scene (centered spot, λ = 2μ/3).

For μ = 0.06 and 0.6 at 64², 128², 256²: time to assemble and factor (``FDNetwork(...)``), the
factor alone and the fill for SuperLU in symmetric mode (what FDNetwork uses: MMD on AᵀA + A,
no pivoting) against SciPy's default (COLAMD, partial pivoting), the median time of one network
solve and of one full time step (myosin transport ``FDMyosin.step`` with the Fig 3b rates, then
``myosin_load`` and the solve, as in the time loop), and peak memory. Every case runs in a fresh
subprocess so that its maxrss increase over the post-import baseline means something; the
tracemalloc peak covers NumPy/SciPy Python-level allocations of assembly and factorisation.

Targets at 128²: < 15 ms per solve and < 40 ms per full step. When a target is missed, the
full step is profiled (cProfile) and the top entries printed.

    OMP_NUM_THREADS=1 python -m studies.bench_fd_network [--repeats 30] [--grids 64 128 256]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

GRIDS = (64, 128, 256)
MUS = (0.06, 0.6)
TARGETS = {"solve_ms": 15.0, "step_ms": 40.0}  # at 128²
DT = 1e-3


def _setup(grid: int, mu: float):
    import numpy as np

    from femfib.network.fd import StaggeredGrid
    from femfib.scene import Spot, density

    g = StaggeredGrid((0.0, 0.0), (1.0, 1.0), grid)
    x, y = np.meshgrid(*g.cell_centres(), indexing="ij")
    return g, density((Spot(),), x, y)


def _median_ms(fn, repeats: int) -> float:
    import time

    import numpy as np

    fn()  # warm-up (first call factors the Crank–Nicolson matrix, touches caches)
    times = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def measure(grid: int, mu: float, repeats: int) -> dict:
    """One case, in this process."""
    import resource
    import time
    import tracemalloc

    import scipy.sparse.linalg as spla

    from femfib.network.fd import FDNetwork
    from femfib.network.fd_myosin import FDMyosin
    from femfib.scene import Myosin, Network

    g, m = _setup(grid, mu)
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    tracemalloc.start()
    t = time.perf_counter()
    net = FDNetwork(g, Network(mu=mu, lam=2.0 * mu / 3.0, zeta=1.0))
    build_s = time.perf_counter() - t
    _, traced_peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    A, load = net.operator, net.myosin_load(m)
    t = time.perf_counter()
    sym = spla.splu(A, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True), diag_pivot_thresh=0.0)
    sym_factor_s = time.perf_counter() - t
    t = time.perf_counter()
    colamd = spla.splu(A)
    colamd_factor_s = time.perf_counter() - t

    myosin = FDMyosin(g, Myosin(alpha=0.5623, beta=0.5623, d0=0.00178))
    u = net.solve(load)
    state = {"m": m.copy(), "b": m.copy(), "u": u}

    def full_step():
        state["m"], state["b"] = myosin.step(state["m"], state["b"], state["u"], DT)
        state["u"] = net.solve(net.myosin_load(state["m"]))

    out = dict(
        grid=grid,
        mu=mu,
        dofs=net.n_dofs,
        build_s=build_s,
        sym_factor_s=sym_factor_s,
        colamd_factor_s=colamd_factor_s,
        nnz_sym=int(sym.L.nnz + sym.U.nnz),
        nnz_colamd=int(colamd.L.nnz + colamd.U.nnz),
        solve_ms=_median_ms(lambda: net.solve(load), repeats),
        sym_solve_ms=_median_ms(lambda: sym.solve(load), repeats),
        colamd_solve_ms=_median_ms(lambda: colamd.solve(load), repeats),
        myosin_ms=_median_ms(lambda: myosin.step(m, m, u, DT), repeats),
        step_ms=_median_ms(full_step, repeats),
        traced_peak_mb=traced_peak / 2**20,
        maxrss_delta_mb=(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0) / 1024.0,  # Linux: kB
    )
    return out


def profile_step(grid: int, mu: float, n: int = 50) -> str:
    import cProfile
    import io
    import pstats

    from femfib.network.fd import FDNetwork
    from femfib.network.fd_myosin import FDMyosin
    from femfib.scene import Myosin, Network

    g, m = _setup(grid, mu)
    net = FDNetwork(g, Network(mu=mu, lam=2.0 * mu / 3.0, zeta=1.0))
    myosin = FDMyosin(g, Myosin(alpha=0.5623, beta=0.5623, d0=0.00178))
    b, u = m.copy(), net.solve(net.myosin_load(m))
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(n):
        m, b = myosin.step(m, b, u, DT)
        u = net.solve(net.myosin_load(m))
    prof.disable()
    s = io.StringIO()
    pstats.Stats(prof, stream=s).sort_stats("tottime").print_stats(12)
    return s.getvalue()


def run_case_subprocess(grid: int, mu: float, repeats: int) -> dict:
    cmd = [sys.executable, "-m", "studies.bench_fd_network", "--case", str(grid), str(mu), "--repeats", str(repeats)]
    res = subprocess.run(cmd, capture_output=True, text=True, check=True)
    return json.loads(res.stdout.strip().splitlines()[-1])


def table(rows: list[dict]) -> str:
    head = (
        "| grid | μ | dofs | assemble+factor (s) | factor sym / COLAMD (s) | nnz(L+U) sym / COLAMD "
        "| solve (ms) | solve sym / COLAMD (ms) | myosin step (ms) | full step (ms) | tracemalloc peak (MB) | maxrss Δ (MB) |"
    )
    lines = [head, "|" + "---|" * (head.count("|") - 1)]
    for r in rows:
        lines.append(
            f"| {r['grid']}² | {r['mu']:g} | {r['dofs']} | {r['build_s']:.3f} | {r['sym_factor_s']:.3f} / {r['colamd_factor_s']:.3f} "
            f"| {r['nnz_sym'] / 1e6:.2f}M / {r['nnz_colamd'] / 1e6:.2f}M | {r['solve_ms']:.2f} "
            f"| {r['sym_solve_ms']:.2f} / {r['colamd_solve_ms']:.2f} | {r['myosin_ms']:.2f} | {r['step_ms']:.2f} "
            f"| {r['traced_peak_mb']:.1f} | {r['maxrss_delta_mb']:.1f} |"
        )
    return "\n".join(lines)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30, help="timed repetitions per median (≥ 20)")
    ap.add_argument("--grids", type=int, nargs="+", default=list(GRIDS))
    ap.add_argument("--case", nargs=2, metavar=("GRID", "MU"), help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.case:
        print(json.dumps(measure(int(args.case[0]), float(args.case[1]), args.repeats)))
        return
    rows = [run_case_subprocess(g, mu, args.repeats) for g in args.grids for mu in MUS]
    print(table(rows))
    print(
        f"load average while benchmarking (1, 5, 15 min): {', '.join(f'{x:.2f}' for x in os.getloadavg())} "
        f"on {os.cpu_count()} cores"
    )
    at128 = [r for r in rows if r["grid"] == 128]
    if not at128:
        print("targets are stated at 128²: not measured (add 128 to --grids)")
        return
    missed = []
    for key, limit in TARGETS.items():
        worst = max((r[key] for r in at128), default=float("nan"))
        ok = worst < limit
        print(
            f"target 128² {key.replace('_ms', '')} < {limit:g} ms: {'met' if ok else 'MISSED'} (worst {worst:.2f} ms"
            + ("" if ok else f", {worst / limit:.2f}× the target")
            + ")"
        )
        if not ok:
            missed.append(key)
    if missed:
        print("\nprofile of 50 full steps at 128², μ = 0.06:\n" + profile_step(128, 0.06))


if __name__ == "__main__":
    main()
