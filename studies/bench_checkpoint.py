"""What a checkpoint's restart data costs: restart.npz (data, femfib.io.checkpoint) against the pickle
femfib wrote before it (checkpoint.pkl), on the same resume data.

The scene is Fig 5's fiber on FD grids with the implicit coupling by the Krylov solver at tol 1e-9,
run for a few steps; the coupler's store is then filled to its capacity (200 network velocities and
their loads: what a long run holds, and most of a checkpoint's bytes). Printed per grid: the size of
each file, and the median wall time to serialise it (on the time loop's thread), to write it (to a
temporary file, with fsync, as the frame thread does) and to read it back (as restart does).

    OMP_NUM_THREADS=1 python -m studies.bench_checkpoint [--grids 64 128] [--repeat 5] [--only npz|pickle]

``--only`` times one of the two (for whole-process comparisons of the same set-up).
"""

from __future__ import annotations

import argparse
import os
import pickle
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

import femfib
from femfib.io.checkpoint import read_restart, restart_members
from femfib.io.files import atomic_savez, atomic_write
from femfib.io.output import resolved_toml
from femfib.scene import scene_to_dict
from femfib.stepping.stepper import Stepper


def snapshot(grid: int, steps: int = 5):
    """(scene, the resume data of a run of Fig 5 on an FD grid, its Krylov store full)."""
    d = scene_to_dict(femfib.load_scene(femfib.builtin_scenes()["fig5-centre"]))
    d["solver"].update(method="fd", grid=grid, coupling="implicit", implicit_solver="krylov", tol=1e-9)
    scene = femfib.load_scene(d)
    stepper = Stepper(scene)
    for state in stepper:
        if state.step == steps:
            break
    k = stepper.scheme.implicit.krylov if hasattr(stepper.scheme, "implicit") else stepper.scheme
    k = getattr(k, "krylov", k)
    n = k._Y.shape[0]
    cap = k._capacity(n)
    k._store(n, cap)
    rng = np.random.default_rng(0)
    k._Y[:, :cap], k._L[:, :cap] = rng.normal(size=(n, cap)), rng.normal(size=(n, cap))
    k._filled, k._next = cap, 0
    rows = [{"time": 0.01 * i, "max_speed": 1.0} for i in range(100)]
    resume = {"snapshot": stepper.snapshot(copy_state=False), "rows": rows, "frame": 100, "pvd": []}
    return scene, resume


def median_time(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return statistics.median(times)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", type=int, nargs="+", default=[64, 128])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--only", choices=("npz", "pickle"))
    args = ap.parse_args(argv)
    print("| grid | file | MB | serialise s | write s | read s |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for grid in args.grids:
            scene, resume = snapshot(grid)
            text = resolved_toml(scene)
            path = Path(tmp) / "file"
            ways = {  # (serialise, write what it gave, read the file)
                "restart.npz": (
                    lambda: restart_members(resume, scene, text),
                    lambda members: atomic_savez(path, **members),
                    lambda: read_restart(path),
                ),
                "checkpoint.pkl (before)": (
                    lambda: pickle.dumps(resume, protocol=5),
                    lambda raw: atomic_write(path, raw),
                    lambda: pickle.loads(path.read_bytes()),
                ),
            }
            for name, (dump, write, read) in ways.items():
                if args.only and not name.startswith({"npz": "restart", "pickle": "checkpoint"}[args.only]):
                    continue
                made = dump()
                t_dump = median_time(dump, args.repeat)
                t_write = median_time(lambda: write(made), args.repeat)
                t_read = median_time(read, args.repeat)
                size = path.stat().st_size
                print(f"| {grid}² | {name} | {size / 1e6:.1f} | {t_dump:.3f} | {t_write:.3f} | {t_read:.3f} |")
                os.unlink(path)


if __name__ == "__main__":
    main()
