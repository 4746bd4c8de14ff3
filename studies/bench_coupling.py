"""Benchmark: what the coupled fiber–network step costs, per scheme, and what a scene skips.

Part 1 — cost of the couplings (steps after t = 0; the t = 0 set-up in its own columns) for 1 fiber (the Fig 5 fiber, 60 nodes, T = 3) and 4 fibers
(the Fig 7 peripheral fibers, 64 nodes each, adhered ends, T = 1) in a passive network, FD grid
100, dt = 1e-3: wall time per step, network solves per step (mean), and both as multiples of
one network solve. FPI at the paper's tol (1e-5) and at a tight tol (1e-9); implicit (direct,
Krylov and the auto choice) at the same two tolerances (its tol measures the same change of Xⁿ⁺¹).

Part 2 — a scene pays only for its physics: the same fiber with and without [myosin], and an
isolated fiber (no network at all).

Part 4 — Woodbury against CG preconditioned by A's factor, for 1, 4 and 8 fibers of 64 nodes.

Part 3 — speed against accuracy for the coupled problem: the error in the fiber length L(t = 1)
of the Fig 5 scene (ξ = 0.018, K_E = 2, μ = 0.6) against wall time, for FD grids 50, 100, 200
and FEM with the fiber mesh size matched to the FD hydrodynamic radius, each coupling that runs,
several dt. Reference: FD grid 200, implicit coupling, dt = 2.5e-4, tol 1e-10. (A plain
immersed-boundary fiber has a grid-dependent hydrodynamic radius, so "error" here includes the
change of the effective fiber radius with resolution; see studies/hydrodynamic_radius.)

Part 5 — the implicit coupling's cost against the number of fiber nodes N (64 to 1024; many open
fibers of 64 nodes, the flagship's parameters, and one closed Kelvin–Voigt ring), tol 1e-5 and 1e-9,
FD and FEM, for FPI, the direct (Newton on a dense mobility) and the Krylov solver: network solves
and wall time per step over 100 steps of dt = 1e-3 (``--quick``: 10), and the t = 0 set-up separately.

Part 6 — the closed Kelvin–Voigt ring of issue 13: 188 nodes, ξ = 0.5, K_E = 1, rest radius 0.2,
radius 0.3, in a disk of radius 0.5 (FEM P2, mesh 0.02, implicit, tol 1e-9, dt = 1e-3, 100 steps):
solves and wall time per step, set-up, and the mean radius at the end for each solver; the step
also against solves timed between chunks of 20 steps (``paired_step_over_solve``,
studies.common.paired_step_cost), which the machine's drifting speed does not move; and the
contraction R(0) − R(0.1) against the 1D reference of femfib.reference.ring from the same R(0)
(``contraction_vs_reference``; studies/ring_contraction for its convergence).

    python -m studies.bench_coupling [--part 1|2|3|4|5|6] [--quick]

(``--quick``: parts 5 and 6 with fewer steps and sizes, a few minutes on a loaded 2-core machine.)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

import femfib
from femfib.reference import ring_contraction
from femfib.stepping.stepper import SimulationError
from studies.common import RING, one_solve_time, paired_step_cost, ring_fiber

OUT = Path(__file__).resolve().parent / "bench_coupling" / "output"


def fig5_fiber(n=60, xi=0.018):
    return {
        "name": "f",
        "points": [[0.125, 0.1], [0.875, 0.1]],
        "n_points": n,
        "KE": 2.0,
        "xi": xi,
        "Fs": 0.5,
        "v0": 15.0,
    }


def four_fibers(n=64):
    a, b, e = 0.125, 0.875, 0.1
    ends = {
        "bottom": [[a, e], [b, e]],
        "top": [[a, 1 - e], [b, 1 - e]],
        "left": [[e, a], [e, b]],
        "right": [[1 - e, a], [1 - e, b]],
    }
    return [
        {
            "name": k,
            "points": v,
            "n_points": n,
            "KE": 0.25,
            "KB": 0.001,
            "xi": 0.035,
            "Fs": 0.05,
            "v0": 15.0,
            "adhesion": {"k": 100.0, "nodes": "ends"},
        }
        for k, v in ends.items()
    ]


def scene(fibers, coupling, tol, dt=1e-3, end=0.5, grid=100, method="fd", myosin=False, fiber_mesh_size=None):
    d = {
        "name": "bench",
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": fibers,
        "time": {"dt": dt, "end": end, "save_every": None},
        "solver": {
            "method": method,
            "grid": grid,
            "coupling": coupling,
            "tol": tol,
            "mesh_size": 0.05,
            "fiber_mesh_size": fiber_mesh_size or 1.0 / grid,
        },
    }
    if myosin:
        spot = [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]
        d["myosin"] = {"alpha": 0.5623, "beta": 0.5623, "d0": 0.00178, "bound": spot, "free": spot}
    return d


def solve_time(d) -> float:
    """One network solve of scene `d` (s), with the BLAS threads the time loop uses."""
    model = femfib.build_model(femfib.load_scene(d))
    return one_solve_time(model.network.solve, model.network.n_dofs)


def timed(d):
    s = femfib.load_scene(d)
    model = femfib.build_model(s)
    t = time.perf_counter()
    solves, n = 0, 0
    try:
        for st in femfib.steps(s, model):
            if st.step:
                solves += st.iterations
                n += 1
            else:
                t = time.perf_counter()  # set-up (the t = 0 solve, a first mobility) amortised: not timed
    except SimulationError as e:
        return np.nan, np.nan, str(e).split(":")[1][:60] if ":" in str(e) else str(e)[:60], None
    return (time.perf_counter() - t) / max(n, 1), solves / max(n, 1), "", st


def part1():
    rows = []
    for label, fibers, end in (("1 fiber", [fig5_fiber()], 3.0), ("4 fibers", four_fibers(), 1.0)):
        t_solve = solve_time(scene(fibers, "fpi", 1e-5))
        for coupling, solver in (("fpi", "auto"), ("implicit", "direct"), ("implicit", "krylov"), ("implicit", "auto")):
            for tol in (1e-5, 1e-9):
                d = scene(fibers, coupling, tol, end=end)
                d["solver"]["implicit_solver"] = solver
                r = timed_setup(d)
                per_step = r.get("ms_per_step", np.nan) / 1e3
                rows.append(
                    {
                        "scene": label,
                        "coupling": coupling if coupling == "fpi" else f"implicit/{solver}",
                        "used": r.get("used", ""),
                        "tol": tol,
                        "setup_solves": r.get("setup_solves", np.nan),
                        "setup_s": r.get("setup_s", np.nan),
                        "ms_per_step": 1e3 * per_step,
                        "solves_per_step": r.get("solves_per_step", np.nan),
                        "step_over_one_solve": per_step / t_solve,
                        "one_solve_ms": 1e3 * t_solve,
                        "note": r.get("note", ""),
                    }
                )
    return rows


def part2():
    rows = []
    for label, d in (
        ("passive network + fiber", scene([fig5_fiber()], "implicit", 1e-5)),
        ("active network + fiber", scene([fig5_fiber()], "implicit", 1e-5, myosin=True)),
        (
            "isolated fiber",
            {
                "fiber": [{**fig5_fiber(), "drag": 0.01}],
                "time": {"dt": 1e-3, "end": 0.5, "save_every": 0.5},
                "solver": {"coupling": "implicit"},
            },
        ),
    ):
        s = femfib.load_scene(d)
        per_step, solves, err, _ = timed(d)
        rows.append(
            {
                "scene": label,
                "ms_per_step": 1e3 * per_step,
                "solves_per_step": solves,
                "physics": ", ".join(k for k, v in s.physics.items() if v),
            }
        )
    return rows


def _length_at_end(d):
    t = time.perf_counter()
    try:
        run = femfib.simulate(d, progress=False)
    except SimulationError as e:
        return np.nan, time.perf_counter() - t, str(e)[:50]
    return float(run.series["length:f"][-1]), time.perf_counter() - t, ""


def part3(fd_radius_ratio=1.05, fem_radius_ratio=None):
    ref_d = scene([fig5_fiber()], "implicit", 1e-10, dt=2.5e-4, end=1.0, grid=200)
    L_ref, w_ref, _ = _length_at_end(ref_d)
    rows = [
        {
            "method": "fd",
            "resolution": 200,
            "coupling": "implicit",
            "dt": 2.5e-4,
            "L": L_ref,
            "error": 0.0,
            "wall_s": w_ref,
            "note": "reference",
        }
    ]
    for grid in (50, 100, 200):
        for coupling in ("fpi", "implicit"):
            for dt in (1e-3, 4e-3):
                if grid == 200 and dt < 2e-3 and coupling == "implicit":
                    continue
                L, w, note = _length_at_end(scene([fig5_fiber()], coupling, 1e-5, dt=dt, end=1.0, grid=grid))
                rows.append(
                    {
                        "method": "fd",
                        "resolution": grid,
                        "coupling": coupling,
                        "dt": dt,
                        "L": L,
                        "error": abs(L - L_ref) / L_ref,
                        "wall_s": w,
                        "note": note,
                    }
                )
    if fem_radius_ratio:
        for grid in (50, 100):
            size = min(fd_radius_ratio / grid / fem_radius_ratio, 0.05)  # the far-field size caps it
            for dt in (1e-3, 4e-3):
                L, w, note = _length_at_end(
                    scene([fig5_fiber()], "implicit", 1e-5, dt=dt, end=1.0, method="fem", fiber_mesh_size=size)
                )
                rows.append(
                    {
                        "method": "fem-p2",
                        "resolution": f"fiber h {size:.4f}",
                        "coupling": "implicit",
                        "dt": dt,
                        "L": L,
                        "error": abs(L - L_ref) / L_ref,
                        "wall_s": w,
                        "note": note,
                    }
                )
    return rows


def eight_fibers(n=64):
    """The four peripheral fibers and four more 0.2 further in."""
    out = four_fibers(n)
    a, b, e = 0.25, 0.75, 0.3
    ends = {
        "bottom2": [[a, e], [b, e]],
        "top2": [[a, 1 - e], [b, 1 - e]],
        "left2": [[e, a], [e, b]],
        "right2": [[1 - e, a], [1 - e, b]],
    }
    return out + [{**out[0], "name": k, "points": v} for k, v in ends.items()]


def part4(grid=100):
    """Woodbury (2N solves, then direct) against CG preconditioned by A's factor, on the exact
    implicit system (A + Pᵀ C P) u = b for 1, 4 and 8 fibers of 64 nodes (ξ = 0.035, F_s/v0 = 1/300)."""
    import scipy.sparse.linalg as spla

    from femfib import fibers as fib
    from femfib.coupling.base import mobility

    rows = []
    for label, fibers in (("1 fiber", [four_fibers()[0]]), ("4 fibers", four_fibers()), ("8 fibers", eight_fibers())):
        s = femfib.load_scene(scene(fibers, "implicit", 1e-5, grid=grid))
        model = femfib.build_model(s)
        net = model.network
        states = [fib.initial_state(f) for f in s.fibers]
        X = np.concatenate([st.X for st in states])
        P = net.interpolation(X)
        import scipy.sparse as sp

        C = sp.block_diag([fib.dashpot(st) for st in states], format="csr")
        F = np.concatenate([fib.position_forces(st) for st in states]).ravel()
        b = P.T @ F
        t0 = time.perf_counter()
        Z, M = mobility(net, P)
        U = np.linalg.solve(np.eye(len(F)) + M @ C.toarray(), M @ F)
        u_w = Z @ (F - C @ U)
        t_wood = time.perf_counter() - t0
        A = net.operator
        op = spla.LinearOperator(A.shape, matvec=lambda v: A @ v + P.T @ (C @ (P @ v)))
        pre = spla.LinearOperator(A.shape, matvec=net.solve)
        its = [0]
        t0 = time.perf_counter()
        u_cg, info = spla.cg(op, b, M=pre, rtol=1e-10, maxiter=500, callback=lambda xk: its.__setitem__(0, its[0] + 1))
        t_cg = time.perf_counter() - t0
        t_solve = solve_time(scene(fibers, "implicit", 1e-5, grid=grid))
        rows.append(
            {
                "scene": label,
                "nodes": len(X),
                "woodbury_solves": 2 * len(X) + 1,
                "woodbury_s": t_wood,
                "cg_iterations": its[0],
                "cg_s": t_cg,
                "one_solve_ms": 1e3 * t_solve,
                "difference": float(np.abs(u_cg - u_w).max() / np.abs(u_w).max()),
            }
        )
    return rows


class scene_solver_keys:
    """Run femfib.steps keeping the coupler it builds (from the scene's solver keys) in ``.used``."""

    def __init__(self, s):
        self.s, self.used = s, None

    def __enter__(self):
        import femfib.stepping.stepper as sim
        from femfib.coupling import coupler

        self._orig = sim.coupler

        def make(solver, **kw):
            self.used = coupler(solver, **kw)
            return self.used

        sim.coupler = make
        return self

    def __exit__(self, *exc):
        import femfib.stepping.stepper as sim

        sim.coupler = self._orig


def timed_setup(d):
    """Like ``timed``, with the set-up (t = 0) solves and wall time, and the solver the run used."""
    s = femfib.load_scene(d)
    model = femfib.build_model(s)
    solves, n, t_setup, setup_solves = 0, 0, np.nan, 0
    first = None
    with scene_solver_keys(s) as keys:
        t = time.perf_counter()
        try:
            for st in femfib.steps(s, model):
                first = first or st
                if st.step:
                    solves += st.iterations
                    n += 1
                else:
                    t_setup, setup_solves = time.perf_counter() - t, st.iterations
                    t = time.perf_counter()
        except SimulationError as e:
            return {"note": str(e).split(": ", 2)[-1][:50]}
    return {
        "setup_solves": setup_solves,
        "setup_s": t_setup,
        "solves_per_step": solves / max(n, 1),
        "ms_per_step": 1e3 * (time.perf_counter() - t) / max(n, 1),
        "used": getattr(keys.used, "method_used", "") or "",
        "state": st,
        "first_state": first,  # t = 0
    }


def open_fibers(n_fibers, n=64):
    """n_fibers horizontal flagship-like fibers of n nodes, rows spread over the unit square."""
    ys = np.linspace(0.1, 0.9, n_fibers) if n_fibers > 1 else [0.5]
    base = four_fibers(n)[0]
    return [{**base, "name": f"f{i}", "points": [[0.125, float(y)], [0.875, float(y)]]} for i, y in enumerate(ys)]


def ring_scene(n=188, solver="krylov", tol=1e-9, end=0.1, mesh=0.02, dt=1e-3):
    return {
        "name": "ring",
        "domain": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5},
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [ring_fiber(n)],
        "time": {"dt": dt, "end": end, "save_every": None},
        "solver": {"method": "fem", "mesh_size": mesh, "coupling": "implicit", "tol": tol, "implicit_solver": solver},
    }


def part5(quick=False):
    rows = []
    sizes = (64, 256, 1024)
    end = 0.01 if quick else 0.1  # 100 steps: 30 (the earlier setting) weighed the first steps' transient by a third
    for method in ("fd", "fem"):
        for geometry in ("open fibers", "ring"):
            for N in sizes:
                if method == "fem" and quick and N > 256:
                    continue
                fibers = open_fibers(N // 64) if geometry == "open fibers" else [ring_fiber(N)]
                for tol in (1e-5, 1e-9):
                    for coupling, solver in (("fpi", "auto"), ("implicit", "direct"), ("implicit", "krylov")):
                        if solver == "direct" and quick and N > 256:
                            continue
                        d = scene(fibers, coupling, tol, end=end, method=method, fiber_mesh_size=0.02)
                        d["solver"].update(implicit_solver=solver, mesh_size=0.04)
                        r = timed_setup(d)
                        r.pop("state", None)
                        rows.append(
                            {
                                "method": method,
                                "geometry": geometry,
                                "N": N,
                                "tol": tol,
                                "scheme": coupling if coupling == "fpi" else solver,
                                **r,
                            }
                        )
    cols = [
        "method",
        "geometry",
        "N",
        "tol",
        "scheme",
        "setup_solves",
        "setup_s",
        "solves_per_step",
        "ms_per_step",
        "note",
    ]
    return [{c: r.get(c, "") for c in cols} for r in rows]


def part6(quick=False):
    rows = []
    end = 0.03 if quick else 0.1
    for solver in ("direct", "krylov", "auto"):
        r = timed_setup(ring_scene(solver=solver, end=end))
        st, first = r.pop("state"), r.pop("first_state")
        t_solve = solve_time(ring_scene())
        mean_radius = lambda state: float(np.linalg.norm(state.fibers[0].X - 0.5, axis=1).mean())
        R_start, R = mean_radius(first), mean_radius(st)  # R(0) 0.29999383: a 400-gon resampled
        # the contraction against the 1D reference from the same start (femfib.reference.ring; the
        # ring of ring_fiber(), N = 188, in the disk of radius 0.5)
        ref = ring_contraction(R_start, end, **RING, mu=0.6, lam=0.4, n_nodes=188)
        dR_ref = R_start - float(ref(end))
        # the same run again, its steps timed against solves measured between chunks of them
        pr = paired_step_cost(femfib.load_scene(ring_scene(solver=solver, end=end)), chunk=10 if quick else 20)
        rows.append(
            {
                "solver": solver,
                "used": r["used"],
                "setup_solves": r["setup_solves"],
                "setup_s": r["setup_s"],
                "solves_per_step": r["solves_per_step"],
                "ms_per_step": r["ms_per_step"],
                "step_over_one_solve": r["ms_per_step"] / (1e3 * t_solve),
                "one_solve_ms": 1e3 * t_solve,
                "paired_step_over_solve": pr["step_over_solve"],
                "paired_quartiles": f"{pr['q1']:.2f}–{pr['q3']:.2f}",
                "steps": int(round(end / 1e-3)),
                "mean_radius_end": R,
                "contraction_vs_reference": (R_start - R) / dR_ref - 1,
            }
        )
    for r in rows:
        r["radius_vs_direct"] = abs(r["mean_radius_end"] - rows[0]["mean_radius_end"]) / rows[0]["mean_radius_end"]
    return rows


def table(rows):
    cols = list(rows[0])
    fmt = lambda v: f"{v:.3g}" if isinstance(v, float) else str(v)
    lines = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    lines += ["| " + " | ".join(fmt(r.get(c, "")) for c in cols) + " |" for r in rows]
    return "\n".join(lines)


def main(argv=None):
    import csv

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", type=int, choices=(1, 2, 3, 4, 5, 6), action="append")
    ap.add_argument("--quick", action="store_true", help="parts 5 and 6: fewer steps and sizes")
    ap.add_argument(
        "--fem-radius-ratio",
        type=float,
        default=None,
        help="FEM r_h / fiber mesh size (from studies/hydrodynamic_radius); enables the FEM rows of part 3",
    )
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    for part in args.part or (1, 2, 3, 4, 5, 6):
        rows = {
            1: part1,
            2: part2,
            3: lambda: part3(fem_radius_ratio=args.fem_radius_ratio),
            4: part4,
            5: lambda: part5(args.quick),
            6: lambda: part6(args.quick),
        }[part]()
        print(f"\n## part {part}\n")
        print(table(rows))
        with open(OUT / f"part{part}.csv", "w", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=list(rows[0]))
            w.writeheader()
            w.writerows(rows)


if __name__ == "__main__":
    main()
