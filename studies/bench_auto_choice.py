"""What ``coupling = "auto"`` and ``stiff_forces = "auto"`` cost against the best explicit choice.

On the paper's fiber scenes (Fig 5, Fig 6, the flagship's four peripheral fibers), FD and FEM, each
scene is run for the same number of fixed steps with the auto defaults and with every explicit
choice that applies (FPI with explicit stiff forces; the implicit coupling with explicit, implicit
and trapezoidal stiff forces). Printed per run: wall time, network solves, solves a step, whether
it ran to the end, and for auto what it chose and the solves its estimate of ρ(M C) took (they are
counted in its total). "vs best" is auto's wall time over the fastest explicit choice that ran to
the end; the estimate's own share is its solves times the run's mean wall time per solve.

    OMP_NUM_THREADS=1 python -m studies.bench_auto_choice [--steps N] [--only NAME]
"""

from __future__ import annotations

import argparse
import re
import time

import femfib
from femfib.scene import scene_to_dict
from femfib.stepping.stepper import SimulationError
from studies.common import TimedSolves

CHOICES = [
    ("auto", "auto"),
    ("fpi", "explicit"),
    ("implicit", "explicit"),
    ("implicit", "implicit"),
    ("implicit", "trapezoidal"),
]


def fig5(method: str) -> dict:
    d = scene_to_dict(femfib.load_scene(femfib.builtin_scenes()["fig5-centre"]))
    if method == "fem":
        d["solver"] = {"method": "fem", "mesh_size": 0.05, "fiber_mesh_size": 0.025}
    return d


def fig6(method: str) -> dict:
    d = scene_to_dict(femfib.load_scene(femfib.builtin_scenes()["fig6-bending"]))
    d["solver"] = {"method": "fd", "grid": 100} if method == "fd" else {"method": "fem", "mesh_size": 0.05}
    return d


def flagship(method: str) -> dict:
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    p = flag.PRESETS["paper"]
    solver = (
        {"method": "fd", "grid": p.grid}
        if method == "fd"
        else {"method": "fem", "mesh_size": flag.matched_fem_mesh_size(128)}
    )
    return {
        "name": "flagship",
        "network": flag.NETWORK,
        "fiber": flag.peripheral_fibers(p.n_points),
        "myosin": {**flag.MYOSIN, "bound": flag.SPOT, "free": flag.SPOT},
        "time": {"dt": p.dt, "end": 1.0, "save_every": 0.1},
        "solver": solver,
    }


SCENES = {
    "fig5-fd": lambda: fig5("fd"),
    "fig5-fem": lambda: fig5("fem"),
    "fig6-fd": lambda: fig6("fd"),
    "fig6-fem": lambda: fig6("fem"),
    "flagship-fd": lambda: flagship("fd"),
    "flagship-fem": lambda: flagship("fem"),
}


def one(d: dict, steps: int, coupling: str, stiff: str) -> dict:
    d = {**d, "time": {**d["time"], "end": steps * d["time"]["dt"], "save_every": steps * d["time"]["dt"]}}
    d["time"].pop("adaptive", None)
    d["event"] = []
    d["solver"] = {**d["solver"], "coupling": coupling, "stiff_forces": stiff}
    d["solver"].pop("tol_measure", None)
    scene = femfib.load_scene(d)
    model = femfib.build_model(scene)
    solves = TimedSolves(model.network)
    t0 = time.perf_counter()
    try:
        run = femfib.simulate(scene, model=model, progress=False)
        status, choices = run.status, run.choices
    except SimulationError as e:
        status, choices = f"failed: {str(e)[:70]}", []
    finally:
        solves.restore()
    wall = time.perf_counter() - t0
    estimate = sum(int(n) for n in re.findall(r"(\d+) network solves? to estimate", " ".join(choices)))
    chose = "; ".join(c.split(":")[0].replace(" chose", "") for c in choices) if coupling == "auto" else ""
    return {
        "coupling": coupling,
        "stiff": stiff,
        "ok": status == "completed",
        "status": status,
        "wall": wall,
        "solves": solves.columns,
        "per_step": solves.columns / steps,
        "estimate": estimate,
        "chose": chose,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--only", default=None, help="one scene: " + ", ".join(SCENES))
    args = ap.parse_args(argv)
    names = [args.only] if args.only else list(SCENES)
    print(f"{args.steps} fixed steps each (no events); wall includes nothing but the steps")
    print(f"{'scene':<13} {'coupling':<9} {'stiff':<12} {'wall s':>7} {'solves':>7} {'/step':>6} {'est.':>5}  result")
    for name in names:
        d = SCENES[name]()
        rows = [one(d, args.steps, c, s) for c, s in CHOICES]
        best = min((r["wall"] for r in rows[1:] if r["ok"]), default=float("nan"))
        for r in rows:
            note = r["status"] if not r["ok"] else ""
            if r["coupling"] == "auto":
                share = r["estimate"] * r["wall"] / max(r["solves"], 1)
                note = f"chose {r['chose']}; vs best {r['wall'] / best:.2f}x (estimate ≈ {share:.3f} s) {note}"
            print(
                f"{name:<13} {r['coupling']:<9} {r['stiff']:<12} {r['wall']:7.2f} {r['solves']:7d} "
                f"{r['per_step']:6.2f} {r['estimate']:5d}  {note}",
                flush=True,
            )


if __name__ == "__main__":
    main()
