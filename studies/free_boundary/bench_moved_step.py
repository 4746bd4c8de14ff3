"""Where a moved step's time goes: the default cell pinned at its four corners with a free outline
against the same cell with its outline fixed, 60 steps of dt = 1e-3, phase by phase.

The scene is the built-in ``default`` (four adhered peripheral fibers, a myosin spot, P2 velocity on a
mesh graded toward the fibers, the implicit coupling) with ``time.dt = 1e-3`` and ``time.end = 0.06``;
the free run adds ``domain.boundary = "free"`` and ``domain.pins`` at the four corners. Each run is
timed in-process from the scene to its last state (``build`` makes the mesh and the model; ``steps``
iterates the stepper), best of ``--repeat`` runs; the table gives each phase's total over the run
and its time per step. The time loop's phases are :class:`femfib.stepping.Stepper`'s ``timings``
(``mesh motion`` is the whole of a free outline's move), the moved step's own are the free outline's
(:class:`femfib.network.free_outline.FreeOutline`'s ``timings``: the mesh velocity, the mesh checks,
the bound and free myosin carried on the moving mesh, the exchange, the rebuilt operator, network and
transport). ``network solves`` counts the coupling's solves; on a moved mesh each is a solve with the
factorisation of an earlier mesh, corrected by ``CG iterations``, and ``refactors`` counts the
factorisations of moved meshes.

    OMP_NUM_THREADS=1 python -m studies.free_boundary.bench_moved_step [--repeat 3]
"""

from __future__ import annotations

import argparse
import time
import tomllib

import femfib
from femfib.stepping.stepper import Stepper

PINS = [[0.05, 0.05], [0.95, 0.05], [0.95, 0.95], [0.05, 0.95]]


def scene(free: bool, steps: int = 60, dt: float = 1e-3) -> dict:
    sc = tomllib.loads(femfib.builtin_scenes()["default"].read_text())
    if free:
        sc["domain"].update(boundary="free", pins=PINS)
    sc["time"] = {"dt": dt, "end": steps * dt, "save_every": 10 * dt}
    return sc


def timed(free: bool, steps: int, dt: float) -> dict:
    """One run: wall times of the build, the steps and each phase, and the solve counts."""
    from femfib.geometry.mesh import mesh_for_scene

    mesh_for_scene.cache_clear()
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(free, steps, dt))
    model = femfib.build_model(sc)
    t1 = time.perf_counter()
    stepper = Stepper(sc, model)
    solves = sum(s.iterations for s in stepper)
    t2 = time.perf_counter()
    out = {"build": t1 - t0, "steps": t2 - t1, "run": t2 - t0, "network solves": solves}
    out.update({f"loop: {k}": v for k, v in stepper.timings.items()})
    if model.motion is not None:
        out.update({f"moved: {k}": v for k, v in model.motion.timings.items()})
        out.update({k: v for k, v in model.motion.counts().items()})
    return out


def best(free: bool, steps: int, dt: float, repeat: int) -> dict:
    runs = [timed(free, steps, dt) for _ in range(repeat)]
    return min(runs, key=lambda r: r["run"])


COUNTS = ("network solves", "CG iterations", "refactors", "remeshes")


def table(fixed: dict, free: dict, steps: int) -> str:
    keys = ["build", "steps", "run"] + sorted({k for k in fixed.keys() | free.keys() if k.startswith("loop: ")})
    keys += sorted(k for k in free if k.startswith("moved: "))
    lines = [f"{'phase':<28} {'fixed s':>9} {'ms/step':>8} {'free s':>9} {'ms/step':>8} {'ratio':>6}"]
    for k in keys:
        a, b = fixed.get(k, 0.0), free.get(k, 0.0)
        ratio = f"{b / a:6.1f}" if a > 0 else ""
        lines.append(f"{k:<28} {a:>9.3f} {1e3 * a / steps:>8.2f} {b:>9.3f} {1e3 * b / steps:>8.2f} {ratio:>6}")
    for k in COUNTS:
        if k in fixed or k in free:
            lines.append(f"{k:<28} {fixed.get(k, 0):>9d} {'':>8} {free.get(k, 0):>9d}")
    lines.append(
        f"free / fixed, the whole run: {free['run'] / fixed['run']:.2f}; the steps: {free['steps'] / fixed['steps']:.2f}"
    )
    return "\n".join(lines)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="runs of each, the fastest kept (default 3)")
    ap.add_argument("--steps", type=int, default=60)
    ap.add_argument("--dt", type=float, default=1e-3)
    ap.add_argument("--only", choices=("fixed", "free"), help="time one of the two (for whole-process timings)")
    a = ap.parse_args(argv)
    if a.only:
        r = best(a.only == "free", a.steps, a.dt, a.repeat)
        print(f"{a.only}: run {r['run']:.3f} s (build {r['build']:.3f}, steps {r['steps']:.3f})")
        return r
    fixed = best(False, a.steps, a.dt, a.repeat)
    free = best(True, a.steps, a.dt, a.repeat)
    print(table(fixed, free, a.steps))
    return {"fixed": fixed, "free": free}


if __name__ == "__main__":
    main()
