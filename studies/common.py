"""Helpers shared by the studies: presets, paper numbers, output folders, CSV."""

from __future__ import annotations

import argparse
import csv
import time
import tomllib
from pathlib import Path

import numpy as np

STUDIES = Path(__file__).resolve().parent


def paper_numbers(study_file: str | Path) -> dict:
    """The `<name>.paper.toml` beside a study script."""
    p = Path(study_file)
    return tomllib.loads(p.with_suffix(".paper.toml").read_text())


def output_dir(study_file: str | Path, out: str | Path | None, preset: str) -> Path:
    """`out` if given, else studies/<name>/output/<preset>; created."""
    p = Path(study_file)
    d = Path(out) if out is not None else p.parent / "output" / preset
    d.mkdir(parents=True, exist_ok=True)
    return d


def write_csv(path: Path, rows: list[dict]):
    if not rows:
        return
    cols = list(rows[0])
    for r in rows[1:]:
        cols += [c for c in r if c not in cols]
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=cols)
        w.writeheader()
        w.writerows(rows)
    tmp.replace(path)


def cli(description: str, presets=("coarse", "paper")):
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--preset", choices=presets, default=presets[0])
    ap.add_argument("--method", choices=("fd", "fem"), default="fd")
    ap.add_argument("--out", default=None, help="output folder (default: studies/<name>/output/<preset>)")
    return ap


def fd_study_main(study_file, doc: str, presets, run, write, summary, argv=None):
    """The command line of a finite-difference network study: run a preset, write, summarise."""
    args = cli(doc.splitlines()[0], presets=tuple(presets)).parse_args(argv)
    if args.method != "fd":
        raise SystemExit("only the finite-difference solver is wired into this study so far (--method fd)")
    return _run_write_summarise(study_file, args, run, write, summary)


def preset_study_main(study_file, doc: str, presets, run, write, summary, argv=None):
    """The command line of a study with presets only (--preset, --out): run, write, summarise."""
    ap = argparse.ArgumentParser(description=doc.splitlines()[0])
    presets = tuple(presets)
    ap.add_argument("--preset", choices=presets, default=presets[0])
    ap.add_argument("--out", default=None, help="output folder (default: studies/<name>/output/<preset>)")
    return _run_write_summarise(study_file, ap.parse_args(argv), run, write, summary)


def _run_write_summarise(study_file, args, run, write, summary):
    results = run(args.preset)
    out = output_dir(study_file, args.out, args.preset)
    write(results, out)
    print(summary(results))
    print(f"wrote {out}")
    return results


def public(row: dict) -> dict:
    """A result row without its private (underscore) entries: arrays kept for plots, not CSVs."""
    return {k: v for k, v in row.items() if not k.startswith("_")}


class TimedSolves:
    """Wraps a network's solve to count (right-hand sides) and time it; ``restore()`` puts the
    network's own solve back."""

    def __init__(self, network):
        self.network, self.inner = network, network.solve
        self.calls = self.columns = 0
        self.time = 0.0
        network.solve = self

    def __call__(self, load):
        t = time.perf_counter()
        out = self.inner(load)
        self.time += time.perf_counter() - t
        self.calls += 1
        self.columns += 1 if np.ndim(load) == 1 else np.shape(load)[1]
        return out

    def restore(self):
        self.network.solve = self.inner


def one_solve_time(solve, n_dofs: int, blas_threads: int = 1, repeats: int = 20) -> float:
    """One network solve (s): `repeats` solves of one fixed load after a warm one, with the BLAS
    threads the time loop uses (solver.blas_threads, femfib.threads)."""
    from femfib.stepping.threads import blas_threads as threads

    b = np.random.default_rng(0).normal(size=n_dofs)
    with threads(blas_threads):
        solve(b)
        t = time.perf_counter()
        for _ in range(repeats):
            solve(b)
        return (time.perf_counter() - t) / repeats


#: the closed Kelvin–Voigt ring of issue 13 (bench_coupling parts 5–6, studies/ring_contraction):
#: rest radius R0, stiffness K_E and dashpot ξ, drawn as a 400-gon of radius RING_RADIUS about
#: RING_CENTER and resampled to the ring's nodes
RING = dict(R0=0.2, KE=1.0, xi=0.5)
RING_CENTER, RING_RADIUS = (0.5, 0.5), 0.3


def ring_fiber(n: int = 188, center=RING_CENTER) -> dict:
    """The scene's [[fiber]] table of :data:`RING` with n nodes."""
    th = np.linspace(0, 2 * np.pi, 400, endpoint=False)
    return {
        "name": "ring",
        "points": [[center[0] + RING_RADIUS * np.cos(t), center[1] + RING_RADIUS * np.sin(t)] for t in th],
        "closed": True,
        "n_points": n,
        "KE": RING["KE"],
        "xi": RING["xi"],
        "rest_length": 2 * np.pi * RING["R0"],
    }


def paired_step_cost(scene, model=None, chunk: int = 100, probes: int = 10) -> dict:
    """A run's wall time per step in units of one network solve, measured so that a machine whose
    speed drifts (this one's solve varies 3–9 ms with its neighbours' load) cancels out.

    The steps of `scene` (``femfib.steps``: no output folder, no frames) are taken in chunks of
    `chunk`; before the first and after each chunk, `probes` solves of one fixed load are timed,
    under the scene's BLAS threads as the steps are. Each chunk's ms per step is divided by the
    mean of the solve times measured on either side of it. Returns the median of those ratios
    (``step_over_solve``), their quartiles, the median step and solve times (ms), the network
    solves per step the run made (the probes not counted), and the number of chunks."""
    import femfib

    model = model or femfib.build_model(scene)
    net = model.network
    timed = TimedSolves(net)  # the steps' solves counted; the probes call the solve itself

    def probe():
        return one_solve_time(timed.inner, net.n_dofs, scene.solver.blas_threads, probes)

    try:
        states = femfib.steps(scene, model)
        next(states)  # the set-up at t = 0 is not a step
        timed.columns = 0
        before, ratios, steps_ms, solves_ms, n_steps = probe(), [], [], [], 0
        while True:
            t, n = time.perf_counter(), 0
            for _ in states:
                n += 1
                if n == chunk:
                    break
            if n == 0:
                break
            step = (time.perf_counter() - t) / n
            after = probe()
            ratios.append(step / (0.5 * (before + after)))
            steps_ms.append(1e3 * step)
            solves_ms.append(1e3 * after)
            n_steps += n
            before = after
            if n < chunk:
                break
    finally:
        timed.restore()
    q1, med, q3 = np.percentile(ratios, [25, 50, 75])
    return {
        "step_over_solve": float(med),
        "q1": float(q1),
        "q3": float(q3),
        "step_ms": float(np.median(steps_ms)),
        "solve_ms": float(np.median(solves_ms)),
        "solves_per_step": timed.columns / max(n_steps, 1),
        "chunks": len(ratios),
        "steps": n_steps,
    }


def pyplot():
    """matplotlib's pyplot on the Agg backend (studies draw to files)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_figures(draw, *args) -> None:
    """draw(*args), a study's figures, after its numbers are written: a failure is printed, never raised."""
    try:
        draw(*args)
    except Exception as e:  # pictures must not lose the numbers
        print(f"(figures failed: {e})")
