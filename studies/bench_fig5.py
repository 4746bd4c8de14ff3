"""Benchmark: the paper's Fig 5 edge-fiber run (200 steps of dt = 1e-3 to t = 0.2, FD 101², the
fiber from (0.125, 0.1) to (0.875, 0.1), K_E = 2, ξ = 0.018, F_s = 0.5, v0 = 15, passive network)
against the authors' own code.

The authors' MATLAB code (mariyasavinov/ContractileStressFibers), configured for this run and run
under Octave 7.3 on this machine in December 2026, gave L(0.2) = 0.62489695671732 in 526 s of CPU
time (two runs, 525.7 and 527.0 s; see the closing note of issue 8). A machine's speed moves from
day to day (one network solve here took 2.6 ms on the day of those runs and 5.2 ms on another):
``--authors-cpu S`` compares with the authors' run timed the same day instead. This script runs femfib's
implicit coupling at several tolerances and implicit solvers and prints, for each, the CPU time of
the run (model built outside the timer; the best of ``--reps``), the network solves a step, a step's
CPU time in units of one network solve timed (CPU) right after the run (which the machine's load
moves less than either time), L(0.2), its difference from the authors' value and from femfib's own tightest result, and the
speed-up against the authors' 526 s.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.bench_fig5 [--reps 3]

``--convergence`` measures instead how far L(0.2) is from its dt → 0 limit. femfib's explicit
scheme (the paper's, as the authors' code runs it) converges to first order in dt; Richardson
extrapolation of its runs at dt = 2.5e-4 and 1.25e-4 gives the limit L*, and every run (the authors'
included) is then quoted by its own time error L/L* − 1. It prints the convergence table (explicit,
and the stiff forces by the linearised trapezoidal rule and by backward Euler) and the equal-accuracy
table: the fewest steps of the trapezoidal rule whose error stays below the authors' own, with CPU
time and speed-up.

    OMP_NUM_THREADS=1 .venv/bin/python -m studies.bench_fig5 --convergence [--reps 3]

``--breakdown`` counts where a step's network solves go (initial residual, GMRES or Newton steps,
final network velocity, the direct solver's mobility) at tol 1e-9, 1e-8 and 1e-7.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

AUTHORS_L = 0.62489695671732
AUTHORS_CPU_S = 526.0

SCENE = {
    "network": {"mu": 0.6, "lam": 0.4},
    "fiber": [
        {
            "name": "f",
            "points": [[0.125, 0.1], [0.875, 0.1]],
            "n_points": 60,
            "rest_length": 0.75,
            "KE": 2.0,
            "xi": 0.018,
            "Fs": 0.5,
            "v0": 15.0,
        }
    ],
    "time": {"dt": 1e-3, "end": 0.2},
    "solver": {"method": "fd", "grid": 101, "coupling": "implicit"},
}


def one(
    tol: float, solver: str, reps: int, dt: float = 1e-3, stiff: str = "explicit", authors_cpu: float = AUTHORS_CPU_S
) -> dict:
    import femfib

    d = {
        **SCENE,
        "solver": {**SCENE["solver"], "tol": tol, "implicit_solver": solver, "stiff_forces": stiff},
        "time": {"dt": dt, "end": 0.2},
    }
    scene = femfib.load_scene(d)
    best, best_build, run = np.inf, np.inf, None
    for _ in range(reps):
        c = time.process_time()
        model = femfib.build_model(scene)
        b = time.process_time()
        run = femfib.simulate(scene, model=model, progress=False)
        best, best_build = min(best, time.process_time() - b), min(best_build, time.process_time() - c)
    L = float(run.series["length:f"][-1])
    solve = solve_cpu_time(model.network)
    return {
        "tol": tol,
        "solver": solver,
        "dt": dt,
        "stiff": stiff,
        "cpu_s": best,
        "cpu_with_build_s": best_build,
        "solves_per_step": float(np.mean(run.series["iterations"][1:])),
        "L": L,
        "vs_authors": L / AUTHORS_L - 1,
        "speedup": authors_cpu / best,
        "solve_ms": 1e3 * solve,
        "step_over_solve": best / (round(0.2 / dt) * solve),
    }


def solve_cpu_time(network, repeats: int = 20) -> float:
    """CPU time of one network solve (s), one BLAS thread as in the steps, timed like the run
    (process_time), right after it: the run's steps in units of it do not move with the machine's load."""
    from femfib.stepping.threads import blas_threads

    b = np.random.default_rng(0).normal(size=network.n_dofs)
    with blas_threads(1):
        network.solve(b)
        c = time.process_time()
        for _ in range(repeats):
            network.solve(b)
        return (time.process_time() - c) / repeats


def breakdown(tol: float, solver: str) -> dict:
    """Where the network solves of the Fig 5 run go, a step on average: the initial residual (one
    solve at the start, every step), the GMRES steps (one solve each), the final network velocity
    (none: the combination of the responses already solved) and the direct solver's mobility
    (2N right-hand sides in one solve, counted as 2N); the set-up at t = 0 apart. Counts, not times."""
    import femfib
    import femfib.stepping.stepper as stepper
    from femfib.coupling import coupler
    from studies.common import TimedSolves

    d = {**SCENE, "solver": {**SCENE["solver"], "tol": tol, "implicit_solver": solver, "stiff_forces": "explicit"}}
    scene = femfib.load_scene(d)
    model = femfib.build_model(scene)
    made = []
    original = stepper.coupler
    stepper.coupler = lambda solver_keys, **kw: made.append(coupler(solver_keys, **kw)) or made[-1]
    timed = TimedSolves(model.network)
    rows = []
    try:
        for st in femfib.steps(scene, model):
            c = made[0]
            direct = getattr(c, "direct", c if getattr(c, "method_used", "") == "direct" else None)
            refreshes = getattr(direct, "refreshes", 0)
            rows.append((st.step, st.iterations, timed.calls, getattr(c, "method_used", ""), refreshes))
    finally:
        stepper.coupler = original
        timed.restore()
    n2 = 2 * SCENE["fiber"][0]["n_points"]
    steps = rows[1:]
    its = np.array([r[1] for r in steps], dtype=float)
    fresh = np.diff([rows[0][4]] + [r[4] for r in steps]) > 0  # steps whose mobility was (re)computed
    mobility = n2 * fresh
    gmres = np.where([r[3] == "krylov" for r in steps], its - 1, its - 1 - mobility)
    return {
        "tol": tol,
        "solver": solver,
        "setup": rows[0][1],
        "steps": len(steps),
        "initial": 1.0,
        "gmres": float(np.mean(gmres)),
        "final_u": 0.0,
        "mobility": float(np.mean(mobility)),
        "total": float(np.mean(its)),
        "one_solve_steps": int(np.sum(its == 1)),
        "calls": (rows[-1][2] - rows[0][2]) / len(steps),
    }


def convergence(reps: int, authors_cpu: float = AUTHORS_CPU_S) -> None:
    """The time error of L(0.2): femfib's own dt → 0 limit, and each run's (the authors' too) distance
    from it; then the trapezoidal rule at the authors' accuracy."""
    explicit = [one(1e-9, "krylov", 1, dt) for dt in (1e-3, 5e-4, 2.5e-4, 1.25e-4)]
    a, b = explicit[-2]["L"], explicit[-1]["L"]
    limit = 2 * b - a  # first order: the differences halve with dt (printed below)
    rows = explicit + [one(1e-9, "krylov", 1, dt, "trapezoidal") for dt in (8e-3, 4e-3, 2e-3, 1e-3, 5e-4)]
    rows += [one(1e-9, "krylov", 1, dt, "implicit") for dt in (1e-3, 5e-4)]
    authors_err = AUTHORS_L / limit - 1
    print(
        f"L* (Richardson, explicit dt = 2.5e-4 and 1.25e-4) = {limit:.10f}; the authors' L(0.2) at dt = 1e-3 "
        f"is {authors_err:+.2e} from it; femfib's spatial offset from theirs at dt = 1e-3: "
        f"{explicit[0]['vs_authors']:+.2e}"
    )
    print(
        "| stiff forces | dt | steps | L(0.2) | time error L/L* − 1 | vs authors | change from the dt twice as long |"
    )
    print("|---|---|---|---|---|---|---|")
    prev = {}
    for r in rows:
        change = r["L"] - prev[r["stiff"]] if r["stiff"] in prev else np.nan
        prev[r["stiff"]] = r["L"]
        print(
            f"| {r['stiff']} | {r['dt']:g} | {round(0.2 / r['dt'])} | {r['L']:.10f} | {r['L'] / limit - 1:+.2e} | "
            f"{r['vs_authors']:+.2e} | {change:+.2e} |"
        )
    print(f"\nAt the authors' accuracy (|time error| ≤ {abs(authors_err):.2e}), timed (best of {reps}):")
    print(
        "| stiff forces | dt | tol | CPU s | solves/step | step / one solve | time error | vs authors | speed-up | "
        "with the model build |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for dt, tol in ((4e-3, 1e-9), (4e-3, 1e-7), (4e-3, 1e-6), (8e-3, 1e-9), (8e-3, 1e-7), (8e-3, 1e-6)):
        r = one(tol, "krylov", reps, dt, "trapezoidal", authors_cpu)
        err = r["L"] / limit - 1
        mark = "" if abs(err) <= abs(authors_err) else " (less accurate than the authors')"
        print(
            f"| trapezoidal | {dt:g} | {tol:g} | {r['cpu_s']:.3f} | {r['solves_per_step']:.2f} | "
            f"{r['step_over_solve']:.2f} (solve {r['solve_ms']:.2f} ms) | {err:+.2e}{mark} | "
            f"{r['vs_authors']:+.2e} | {r['speedup']:.0f}× | {r['cpu_with_build_s']:.3f} s, "
            f"{authors_cpu / r['cpu_with_build_s']:.0f}× |"
        )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument(
        "--authors-cpu",
        type=float,
        default=AUTHORS_CPU_S,
        help=f"the authors' run's CPU seconds to compare with, measured the same day (default {AUTHORS_CPU_S:g})",
    )
    ap.add_argument("--convergence", action="store_true", help="the time error of L(0.2) and the equal-accuracy runs")
    ap.add_argument("--breakdown", action="store_true", help="where a step's network solves go (counts)")
    args = ap.parse_args(argv)
    if args.convergence:
        convergence(args.reps, args.authors_cpu)
        return
    if args.breakdown:
        print(
            "| tol | implicit solver | set-up (t = 0) | initial residual | GMRES / Newton steps | final u | "
            "mobility columns | solves a step | steps at one solve | solve calls a step |"
        )
        print("|---|---|---|---|---|---|---|---|---|---|")
        for tol in (1e-9, 1e-8, 1e-7):
            for solver in ("auto", "direct"):
                r = breakdown(tol, solver)
                print(
                    f"| {tol:g} | {solver} | {r['setup']} | {r['initial']:.2f} | {r['gmres']:.3f} | {r['final_u']:.0f} | "
                    f"{r['mobility']:.2f} | {r['total']:.3f} | {r['one_solve_steps']} of {r['steps']} | {r['calls']:.3f} |"
                )
        return
    rows = [
        one(tol, solver, args.reps, authors_cpu=args.authors_cpu)
        for tol in (1e-9, 1e-8, 1e-7, 1e-6, 1e-5)
        for solver in ("auto", "krylov", "direct")
    ]
    tight = rows[0]["L"]
    print(
        "| tol | implicit solver | CPU s | solves/step | step / one solve | one solve ms | L(0.2) | vs authors | "
        "vs femfib tol 1e-9 | speed-up |"
    )
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        print(
            f"| {r['tol']:g} | {r['solver']} | {r['cpu_s']:.3f} | {r['solves_per_step']:.2f} | "
            f"{r['step_over_solve']:.2f} | {r['solve_ms']:.2f} | {r['L']:.10f} | "
            f"{r['vs_authors']:+.2e} | {r['L'] / tight - 1:+.1e} | {r['speedup']:.0f}× |"
        )


if __name__ == "__main__":
    main()
