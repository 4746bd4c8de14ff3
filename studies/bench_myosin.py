"""Benchmark: the cost of one myosin update against one network solve, before and after issue 8.

The Fig 3b scene (myosin spot as bound and free myosin, α = β = 0.5623, d0 = 0.00178, μ = 0.6,
λ = 0.4) on FD 64², 128², 256² and on FEM P2 meshes of size 1/32 and 1/64 (P0 bound myosin, P1
free myosin; one P1-DG row at 1/32). The velocity is the network's response to the initial
myosin. Per case, the median wall time of:

    solve            one network solve, ``femfib.model.build_model(scene).network.solve(load)``
    before, fixed dt ``transport.step`` with the old free-myosin solve (``free_solver="direct"``:
                     sparse LU of the Crank–Nicolson block system, factored once per dt value),
                     at dt = 1e-3 every step (the factor reused)
    before, dt varies  the same with dt changing every step (as an adaptive run does): one LU
                     factorisation per step
    after            ``transport.step`` with the default solver (FD: DCT-II per-mode solve; FEM:
                     Jacobi-CG on the Schur complement, warm-started from b), dt changing every step
    after, CN only   its exchange–diffusion part (``react_diffuse``) alone
and, with the velocity scaled so that dt = 1e-3 is 5× the bound-myosin stable dt, the number of
advection substeps and the cost of the subcycled step. Every time is also given as a multiple of one network solve. The FEM rows also
report the CG iterations of the exchange–diffusion solve.

Timings on a shared machine are upper bounds.

    OMP_NUM_THREADS=1 python -m studies.bench_myosin [--repeats 15] [--grids 64 128 256] [--fem 32 64]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import femfib
from femfib.model import build_model
from studies.common import write_csv

OUT = Path(__file__).resolve().parent / "bench_myosin" / "output"
DT = 1e-3


def fig3b_scene(method: str, resolution: int, myosin_order: int = 0) -> dict:
    spot = [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]
    return {
        "name": "bench-myosin",
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"alpha": 0.5623, "beta": 0.5623, "d0": 0.00178, "bound": spot, "free": spot},
        "time": {"dt": DT, "end": 1.0},
        "solver": {
            "method": method,
            "grid": resolution,
            "mesh_size": 1.0 / resolution,
            "order": 2,
            "myosin_order": myosin_order,
        },
    }


def _median_ms(f, repeats: int) -> float:
    f(0)  # warm up (first factorisation, caches)
    times = []
    for k in range(1, repeats + 1):
        t = time.perf_counter()
        f(k)
        times.append(time.perf_counter() - t)
    return 1e3 * float(np.median(times))


def _direct_twin(model, scene):
    """The same transport with the old direct free-myosin solve."""
    if model.kind == "fd":
        from femfib.network.fd_myosin import FDMyosin

        return FDMyosin(model.grid, scene.myosin, free_solver="direct")
    from femfib.network.fem_myosin import FEMMyosin

    return FEMMyosin(
        model.network.mesh, scene.myosin, model.network, dg_order=scene.solver.myosin_order, free_solver="direct"
    )


def case(method: str, resolution: int, repeats: int, myosin_order: int = 0) -> dict:
    scene = femfib.load_scene(fig3b_scene(method, resolution, myosin_order))
    model = build_model(scene)
    net, new = model.network, model.transport
    old = _direct_twin(model, scene)
    m, b = new.initial()
    load = net.myosin_load(m)
    u = net.solve(load)
    varying = lambda k: DT * (1 + 0.01 * k)  # a new dt every step
    row = {
        "case": f"{method} {resolution}²" if method == "fd" else f"{method} P{myosin_order} h=1/{resolution}",
        "unknowns": net.n_dofs,
    }
    row["solve_ms"] = _median_ms(lambda k: net.solve(load), repeats)
    row["before_fixed_dt_ms"] = _median_ms(lambda k: old.step(m, b, u, DT), repeats)
    row["before_varying_dt_ms"] = _median_ms(lambda k: old.step(m, b, u, varying(k)), max(3, repeats // 3))
    row["after_ms"] = _median_ms(lambda k: new.step(m, b, u, varying(k)), repeats)
    row["after_cn_ms"] = _median_ms(lambda k: new.react_diffuse(m, b, varying(k)), repeats)
    if hasattr(new, "last_cg_iterations"):
        row["cg_iterations"] = new.last_cg_iterations
    # the velocity scaled so that dt = 1e-3 is 5× the bound-myosin limit (as on the refined FEM mesh)
    u5 = u * (5.0 * new.stable_dt(u) / DT)
    row["stable_dt_5x_cfl"] = new.stable_dt(u5)
    row["after_5x_cfl_ms"] = _median_ms(lambda k: new.step(m, b, u5, DT), repeats)
    row["substeps_5x_cfl"] = new.last_substeps
    if hasattr(new, "last_cg_iterations"):
        row["cg_iterations_5x_cfl"] = new.last_cg_iterations
    s = row["solve_ms"]
    for key in ("before_fixed_dt", "before_varying_dt", "after", "after_cn", "after_5x_cfl"):
        row[f"{key}_per_solve"] = row[f"{key}_ms"] / s
    return row


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--grids", type=int, nargs="*", default=[64, 128, 256])
    ap.add_argument("--fem", type=int, nargs="*", default=[32, 64])
    ap.add_argument("--no-p1dg", action="store_true", help="skip the P1-DG row")
    args = ap.parse_args(argv)
    rows = [case("fd", n, args.repeats) for n in args.grids]
    rows += [case("fem", n, args.repeats) for n in args.fem]
    if args.fem and not args.no_p1dg:
        rows.append(case("fem", min(args.fem), args.repeats, myosin_order=1))
    OUT.mkdir(parents=True, exist_ok=True)
    write_csv(OUT / "bench_myosin.csv", rows)
    head = (
        f"{'case':<18}{'unknowns':>9}{'solve ms':>10} | {'before ms (×solve)':>20}{'before, dt varies':>20} | "
        f"{'after ms (×solve)':>19}{'CN only':>16}{'CG it':>6} | {'5×CFL: substeps':>15}{'ms (×solve)':>16}{'CG it':>6}"
    )
    print(head)
    print("-" * len(head))
    for r in rows:
        f = lambda k: f"{r[k + '_ms']:.3g} ({r[k + '_per_solve']:.2g})"
        print(
            f"{r['case']:<18}{r['unknowns']:>9}{r['solve_ms']:>10.3g} | {f('before_fixed_dt'):>20}"
            f"{f('before_varying_dt'):>20} | {f('after'):>19}{f('after_cn'):>16}{r.get('cg_iterations', ''):>6} | "
            f"{r['substeps_5x_cfl']:>15}{f('after_5x_cfl'):>16}{r.get('cg_iterations_5x_cfl', ''):>6}"
        )
    print(
        f"(median of {args.repeats} steps, dt = {DT:g}, varied by 1 % per step where it varies (not at 5× CFL); "
        f"timings on a shared machine are upper bounds; table in {OUT / 'bench_myosin.csv'})"
    )


if __name__ == "__main__":
    main()
