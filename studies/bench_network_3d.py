"""Benchmark of the 3D network solvers: SuperLU against AMG-preconditioned CG, by number of unknowns.

Meshes: the slab [0,1]² × [0,0.2] (a thin cell, femfib.meshes3d.box) at decreasing mesh sizes, vector
P2, μ = 0.6, λ = 0.4, ζ = 1, load = a centred Gaussian myosin spot (P1-DG) plus a point force.
For each size, in a fresh subprocess (so that its maxrss increase over the post-import baseline
means something):

- ``direct``: SuperLU in symmetric mode (permc_spec MMD_AT_PLUS_A), what FEMNetwork3D uses for
  solver="direct": factor time, median solve time, fill (nnz of L + U) and factor memory
  (12 bytes per nonzero: value and row index);
- ``amg-cg``: pyamg smoothed aggregation (rigid-body near-null space, BSR 3×3 blocks) as a CG
  preconditioner to relative residual 1e-10: setup time, median solve time from a cold start and
  from the previous solution (warm, the time loop's case: the load changes little per step), CG
  iterations, hierarchy memory (12 bytes per nonzero of every level's A, P, R).

The cost of a run of n solves is setup + n·solve; the script prints the number of solves above
which the direct solver is cheaper ("break-even"), and the crossover size for a 1000-step run, the
rule behind femfib.network.fem3d.DIRECT_MAX_DOFS. Direct is skipped above --direct-max unknowns
(its factor time grows too fast to wait for). Timings are upper bounds on a shared, loaded machine.

    OMP_NUM_THREADS=1 python -m studies.bench_network_3d [--sizes 0.2 0.14 0.1 0.07 0.05] [--repeats 5]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

SIZES = (0.2, 0.14, 0.1, 0.07, 0.05)


def _case(h: float, method: str, repeats: int) -> dict:
    import resource
    import time

    import numpy as np
    import skfem

    from femfib.geometry.mesh3d import box
    from femfib.network.fem3d import FEMNetwork3D, dg_element_3d
    from femfib.scene import Network

    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    t0 = time.perf_counter()
    mesh = box((0, 0, 0), (1.0, 1.0, 0.2), h)
    t_mesh = time.perf_counter() - t0
    t0 = time.perf_counter()
    net = FEMNetwork3D(mesh, Network(0.6, 0.4, 1.0), solver=method)
    t_build = time.perf_counter() - t0 - net.setup_time
    mb = skfem.Basis(net.mesh, dg_element_3d(1), intorder=4)
    m = mb.project(lambda x: np.exp(-((x[0] - 0.5) ** 2 + (x[1] - 0.5) ** 2 + (x[2] - 0.1) ** 2) / 0.1**2))
    b = net.myosin_load(m) + net.spread(np.array([[0.3, 0.5, 0.1]]), np.array([[1.0, 0.0, 0.0]]))
    times, warm, iters = [], [], []
    for _ in range(repeats):
        net._x0 = None
        t0 = time.perf_counter()
        u = net.solve(b)
        times.append(time.perf_counter() - t0)
        iters.append(net.last_iterations)
        t0 = time.perf_counter()
        net.solve(b * 1.01)  # the next step's load: warm start from u
        warm.append(time.perf_counter() - t0)
    res = np.linalg.norm(net.operator @ u - b) / np.linalg.norm(b)
    if method == "direct":
        mem = 12 * (net.lu.L.nnz + net.lu.U.nnz)
        fill = int(net.lu.L.nnz + net.lu.U.nnz)
    else:
        mem = 12 * sum(lv.A.nnz + (lv.P.nnz + lv.R.nnz if hasattr(lv, "P") else 0) for lv in net._amg.levels)
        fill = int(sum(lv.A.nnz for lv in net._amg.levels))
    return {
        "h": h,
        "method": method,
        "n_dofs": net.n_dofs,
        "nnz_A": int(net.operator.nnz),
        "mesh_s": round(t_mesh, 3),
        "assemble_s": round(t_build, 3),
        "setup_s": round(net.setup_time, 3),
        "solve_s": round(float(np.median(times)), 4),
        "warm_solve_s": round(float(np.median(warm)), 4),
        "iterations": int(np.median(iters)),
        "residual": float(res),
        "stored_nnz": fill,
        "solver_MB": round(mem / 2**20, 1),
        "maxrss_MB": round((resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - base) / 1024, 1),
    }


def run_case(h, method, repeats):
    code = (
        "import json, sys; from studies.bench_network_3d import _case; "
        f"print('RESULT' + json.dumps(_case({h!r}, {method!r}, {repeats})))"
    )
    env = dict(os.environ, OMP_NUM_THREADS="1")
    out = subprocess.run(
        [sys.executable, "-c", code],
        capture_output=True,
        text=True,
        env=env,
        cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))),
    )
    for line in out.stdout.splitlines():
        if line.startswith("RESULT"):
            return json.loads(line[6:])
    raise RuntimeError(f"case h={h} {method} failed:\n{out.stderr[-2000:]}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=float, nargs="+", default=list(SIZES))
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--direct-max", type=int, default=60_000, help="skip SuperLU above this many unknowns")
    ap.add_argument("--steps", type=int, default=1000, help="solves per run for the crossover rule")
    args = ap.parse_args(argv)
    cols = (
        "n_dofs",
        "method",
        "assemble_s",
        "setup_s",
        "solve_s",
        "warm_solve_s",
        "iterations",
        "solver_MB",
        "maxrss_MB",
        "residual",
    )
    print(" ".join(f"{c:>12s}" for c in cols) + f" {'break-even':>11s}", flush=True)
    rows = []
    for h in args.sizes:
        amg = run_case(h, "amg-cg", args.repeats)
        rows.append(amg)
        direct = run_case(h, "direct", args.repeats) if amg["n_dofs"] <= args.direct_max else None
        for r in ([direct] if direct else []) + [amg]:
            be = ""
            if direct and r is direct:
                gain = amg["warm_solve_s"] - direct["solve_s"]
                be = (
                    "      never"
                    if gain <= 0
                    else "     always"
                    if direct["setup_s"] <= amg["setup_s"]
                    else f"{(direct['setup_s'] - amg['setup_s']) / gain:11.0f}"
                )
            print(
                " ".join(f"{r[c]:>12}" if not isinstance(r[c], float) else f"{r[c]:12.4g}" for c in cols)
                + f" {be:>11s}",
                flush=True,
            )
        if direct:
            rows.append(direct)
            cost_d = direct["setup_s"] + args.steps * direct["solve_s"]
            cost_a = amg["setup_s"] + args.steps * amg["warm_solve_s"]
            print(
                f"    {args.steps} solves at {amg['n_dofs']} unknowns: direct {cost_d:.1f} s, amg-cg {cost_a:.1f} s "
                f"-> {'direct' if cost_d < cost_a else 'amg-cg'}",
                flush=True,
            )
    return rows


if __name__ == "__main__":
    main()
