"""Benchmark: the whole flagship (Figs 7/8/S4) — the myosin pre-run to t = 30, then four adhered
peripheral fibers to t = 50 with the left one cut at t = 30 — and what each step costs.

For each configuration (each run in its own process, so that its peak memory is its own):

    fd-fixed       FD 128², the paper's dt = 1e-3, FPI, explicit stiff forces (the paper's scheme)
    fd-adaptive    FD 128², error-controlled step (time.adaptive, default tol), implicit coupling
                   and stiff forces
    fem-adaptive   FEM P2 with the FD grid's hydrodynamic radius (mesh 1.05/grid/0.19 near the
                   fibers, graded to the 128² value 0.043 elsewhere: uniform at 128²), the same
                   adaptive scheme (fem-uniform: that size everywhere)

it prints the wall time (pre-run and fiber run), the steps, the network solves per step, the
wall time per step split by phase (fiber forces, interpolation, network solves, the rest of the
coupling, myosin, step control, output) also in units of one network solve, the peak memory,
and the cut piece's τ_L, final length and apparent F_s/K_E (fitted from 2.5 after the cut, as
in Fig S4). ``--split`` measures only the per-step split over the first steps of the fiber run
(fixed dt), for the code on the Python path: run it with PYTHONPATH set to an older checkout to
get the split before a change. ``--work-precision`` runs fixed steps and tolerances and draws
τ_L and the final length against wall time.

    .venv/bin/python -m studies.bench_flagship [--configs fd-fixed,fd-adaptive]
        [--grid 256] [--remove 3] [--split] [--paired] [--work-precision] [--replot] [--pieces] [--quick]

(The steps run with one BLAS thread whatever the environment: solver.blas_threads, femfib/threads.py.)
``--paired`` times fixed FD and FEM steps against solves measured between chunks of them
(studies.common.paired_step_cost), the measure of "a step in network solves" that the machine's
drifting speed does not move.

``--grid`` runs the FD configs on another grid and gives the FEM ones its hydrodynamic radius;
``--remove`` widens the cut by that many nodes (``ablate.remove``; the paper's cut: 0).

``--pieces`` draws the cut pieces' lengths of the FD and FEM adaptive flagships over time, at the
paper's grid 128 and at 256 (FEM with the hydrodynamic radius of each grid); ``--pieces --replot``
redraws them from pieces.json.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import json
import pstats
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from studies.common import TimedSolves, one_solve_time

OUT = Path(__file__).resolve().parent / "bench_flagship" / "output"
ROOT = Path(__file__).resolve().parent.parent

PHASES = ("fibers", "interpolation", "solves", "coupling", "myosin", "control", "output")
#: a FEM config with this suffix (fem-adaptive-p1, fem-uniform-p1) runs the limited P1-DG bound
#: myosin (solver.myosin_order = 1) in its pre-run and fiber run; without it, P0 (the default)
P1_SUFFIX = "-p1"


def _preset(
    config: str,
    quick: bool,
    tol: float | None = None,
    dt: float | None = None,
    grid: int | None = None,
    remove: int = 0,
):
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    config = config.removesuffix(P1_SUFFIX)
    p = flag.PRESETS["paper"]
    if config.startswith("fd-fixed"):
        p = dataclasses.replace(p, dt=dt or p.dt)
    else:
        p = dataclasses.replace(flag.PRESETS["adaptive"], adaptive=tol or flag.PRESETS["adaptive"].adaptive)
    if grid is not None:
        p = dataclasses.replace(p, grid=grid)
    if remove:
        p = dataclasses.replace(p, cut_remove=remove)
    if config.startswith("fem"):
        # near the fibers the r_h of the grid; elsewhere no finer than the r_h of the paper's 128²
        # (uniform at 128², graded above it)
        h = flag.matched_fem_mesh_size(p.grid)
        p = dataclasses.replace(p, fem_mesh_size=max(h, flag.matched_fem_mesh_size(128)), fem_fiber_mesh_size=h)
        if config == "fem-uniform":
            p = dataclasses.replace(p, fem_mesh_size=h)
    if quick:
        p = dataclasses.replace(p, myosin_cap=3.0, t_cut=3.0, end=8.0)
    return p


def _one_solve(model, blas_threads: int = 1) -> float:
    """One network solve (s), timed with the BLAS threads the time loop uses (solver.blas_threads)."""
    return one_solve_time(model.network.solve, model.network.n_dofs, blas_threads)


def _timed_run(scene_dict, out: Path | None):
    """simulate() with the network solves counted; (run, solves, phases)."""
    import femfib

    scene = femfib.load_scene(scene_dict)
    model = femfib.build_model(scene)
    solves = TimedSolves(model.network)
    t = time.perf_counter()
    run = femfib.simulate(scene, out=out, progress=False, model=model)
    wall = time.perf_counter() - t
    ph = dict(getattr(run, "timings", {}) or {})
    ph["solves"] = solves.time
    ph["coupling"] = ph.get("coupling", 0.0) - solves.time
    ph["output"] = wall - sum(v for k, v in ph.items() if k != "output")  # the recorder, files, loop overhead
    return run, model, solves, ph, wall


def _fiber_run_scene(config: str, p, tmp: Path):
    """The myosin pre-run of `config` (written into tmp), then the fiber run's scene starting from it:
    (scene, the pre-run's info)."""
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    method = "fem" if config.startswith("fem") else "fd"
    if config.endswith(P1_SUFFIX):
        scene = flag._fiber_scene(p, method, "flagship", flag.peripheral_fibers(p.n_points), None, p.t_cut, p.end)
        scene["solver"]["myosin_order"] = 1
        myosin_file, info = steady_myosin_of_order(p, scene["solver"], tmp)
        scene["myosin"] = {**flag.MYOSIN, "from_file": str(myosin_file)}
        return scene, info
    myosin_file, info = flag.steady_myosin(p, method, tmp)
    return flag._fiber_scene(
        p, method, "flagship", flag.peripheral_fibers(p.n_points), myosin_file, p.t_cut, p.end
    ), info


def steady_myosin_of_order(p, fiber_solver: dict, out: Path) -> tuple[Path, dict]:
    """The flagship's FEM myosin pre-run (the scene of fig7_fig8_peripheral_fibers.steady_myosin)
    with the fiber run's solver keys, solver.myosin_order among them."""
    import femfib
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    folder = out / "fig3b_top_steady"
    fibers = flag.peripheral_fibers(p.n_points)
    for f in fibers:  # the mesh of the fiber run, passive fibers
        f.update(KE=0.0, Fs=0.0, xi=0.0, KB=0.0, adhesion={"k": 0.0, "nodes": "ends"})
    scene = {
        "name": "fig3b-top",
        "network": flag.NETWORK,
        "myosin": {**flag.MYOSIN, "bound": flag.SPOT, "free": flag.SPOT},
        "time": p.time(p.myosin_cap, 1.0, steady_tol=1e-4),
        "solver": {k: v for k, v in fiber_solver.items() if k not in ("coupling", "stiff_forces")},
        "fiber": fibers,
    }
    run = femfib.simulate(scene, out=folder, progress=False)
    s = run.series
    info = {
        "status": run.status,
        "t_end": float(s["time"][-1]),
        "max_bound_myosin": float(s["max_bound_myosin"][-1]),
        "max_free_myosin": float(s["max_free_myosin"][-1]),
    }
    return folder / "checkpoint.npz", info


def child(config: str, quick: bool, tol=None, dt=None, grid=None, remove=0) -> dict:
    """One whole flagship; returns its numbers (run in a fresh process by main)."""
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    p = _preset(config, quick, tol, dt, grid, remove)
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        t0 = time.perf_counter()
        scene, info = _fiber_run_scene(config, p, tmp)
        pre = time.perf_counter() - t0
        run, model, solves, ph, wall = _timed_run(scene, tmp / "active")
        fit = flag._piece_fit(run, p, p.t_cut)
        n_steps = run.final.step
        one = _one_solve(model)
    s = run.series
    return {
        "config": config,
        "grid": p.grid,
        "cut_remove": p.cut_remove,
        "tol": p.adaptive,
        "dt": p.dt,
        "pre_run_wall": pre,
        "fiber_run_wall": wall,
        "total_wall": pre + wall,
        "pre_run_end": info["t_end"],
        "pre_run_max_bound_myosin": info["max_bound_myosin"],
        "myosin_order": 1 if config.endswith(P1_SUFFIX) else 0,
        "steps": n_steps,
        "solves_per_step": solves.columns / max(n_steps, 1),
        "one_solve_ms": one * 1e3,
        "phases_ms_per_step": {k: 1e3 * ph.get(k, 0.0) / max(n_steps, 1) for k in PHASES},
        "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
        "cpu_s": resource.getrusage(resource.RUSAGE_SELF).ru_utime + resource.getrusage(resource.RUSAGE_SELF).ru_stime,
        "n_dofs": model.network.n_dofs,
        "tau_L": fit["tau_L"],
        "final_length": fit["final_length"],
        "apparent_Fs_over_KE": fit["apparent_Fs_over_KE"],
        "length_at_end": fit["length_at_end"],
        "max_myosin_substeps": float(np.nanmax(s["myosin_substeps"])) if "myosin_substeps" in s else 1.0,
        "dt_min": float(np.min(s["dt"][1:])) if "dt" in s else p.dt,
        "dt_max": float(np.max(s["dt"])) if "dt" in s else p.dt,
        "lengths": _lengths(s),
    }


#: the fibers (and cut pieces) whose lengths child() returns, for the --pieces chart
PIECES = ("left.0", "left.1", "bottom", "right")


def _lengths(series, most: int = 1000) -> dict:
    """The series' time and the lengths of PIECES (NaN before the cut: null), at no more than about
    `most` of its rows (every k-th and the last)."""
    t = np.asarray(series["time"], float)
    keep = np.unique(np.r_[np.arange(0, len(t), max(1, -(-len(t) // most))), len(t) - 1])
    out = {"time": t[keep].tolist()}
    for name in PIECES:
        v = np.asarray(series[f"length:{name}"], float)[keep]
        out[name] = [None if not np.isfinite(x) else float(x) for x in v]
    return out


def _fixed_step_scene(method: str, steps: int, grid: int = 128) -> dict:
    """The flagship's four fibers from the myosin spot at the paper's dt = 1e-3: FD (the paper's
    grid, FPI) or FEM P2 with the hydrodynamic radius of `grid` everywhere (implicit coupling: FPI
    diverges there, its node mobility being larger)."""
    from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag

    p = flag.PRESETS["paper"]
    solver = (
        {"method": "fd", "grid": p.grid, "coupling": "fpi"}
        if method == "fd"
        else {
            "method": "fem",
            "mesh_size": flag.matched_fem_mesh_size(grid),
            "coupling": "implicit",
            "stiff_forces": "explicit",
        }
    )
    return {
        "name": "split",
        "network": flag.NETWORK,
        "fiber": flag.peripheral_fibers(p.n_points),
        "myosin": {**flag.MYOSIN, "bound": flag.SPOT, "free": flag.SPOT},
        "time": {"dt": p.dt, "end": steps * p.dt, "save_every": 0.1},
        "solver": solver,
    }


def paired(steps: int = 3000, fem_steps: int = 1000) -> list[dict]:
    """A fixed step in network solves, measured against solves timed between chunks of steps
    (studies.common.paired_step_cost): FD 128² and FEM P2 with the r_h of 128² and of 256²."""
    import femfib
    from studies.common import paired_step_cost

    rows = []
    for label, method, n, grid in (
        ("FD 128², FPI", "fd", steps, 128),
        ("FEM P2, r_h of 128²", "fem", fem_steps, 128),
        ("FEM P2, r_h of 256²", "fem", fem_steps, 256),
    ):
        r = paired_step_cost(femfib.load_scene(_fixed_step_scene(method, n, grid)))
        rows.append({"config": label, **r})
        print(
            f"{label:22s} step {r['step_ms']:6.2f} ms = {r['step_over_solve']:.3f} solves (quartiles "
            f"{r['q1']:.3f}–{r['q3']:.3f}, {r['chunks']} chunks); one solve {r['solve_ms']:.2f} ms; "
            f"{r['solves_per_step']:.3f} solves a step",
            flush=True,
        )
    return rows


def split_old_or_new(steps: int = 300) -> dict:
    """Per-step phase split over the first `steps` steps of the fixed-dt fiber run (FD 128², FPI,
    myosin from the spot), by profiling the functions that do each phase: works for the code
    before the Stepper (which has no phase timers) as well as after."""
    import femfib

    scene = femfib.load_scene(_fixed_step_scene("fd", steps))
    model = femfib.build_model(scene)
    one = _one_solve(model)
    with tempfile.TemporaryDirectory() as tmp:
        pr = cProfile.Profile()
        t = time.perf_counter()
        pr.enable()
        femfib.simulate(scene, out=Path(tmp), progress=False, model=model)
        pr.disable()
        wall = time.perf_counter() - t
    st = pstats.Stats(pr).stats  # {(file, line, name): (cc, nc, tt, ct, callers)}

    def cum(*names, files=()):
        tot = 0.0
        for (f, _, name), (_, _, _, ct, _) in st.items():
            if name in names and (not files or any(x in f for x in files)):
                tot += ct
        return tot

    solve = cum("solve", files=("network/fd.py",))
    fibers = cum(
        "position_forces",
        "dashpot",
        "position_force_jacobian",
        "block_diag",
        files=("fibers/forces.py", "fibers/assembly.py", "_construct.py"),
    )
    interp = cum("interpolation", files=("network/fd.py",))
    coupling = cum("solve_coupled", files=("coupling.py",)) - solve
    myosin = cum("step", files=("fd_myosin.py",))
    output = cum("save", files=("output.py",))
    rows = {
        "fibers": fibers,
        "interpolation": interp,
        "solves": solve,
        "coupling": coupling,
        "myosin": myosin,
        "control": 0.0,
        "output": output,
    }
    n = steps
    return {
        "femfib": femfib.__file__,
        "steps": n,
        "wall_ms_per_step": 1e3 * wall / n,
        "one_solve_ms": 1e3 * one,
        "phases_ms_per_step": {k: 1e3 * v / n for k, v in rows.items()},
    }


def _print_split(label, r):
    one = r["one_solve_ms"]
    ph = r["phases_ms_per_step"]
    print(
        f"{label}: {r.get('wall_ms_per_step', sum(ph.values())):.2f} ms/step = "
        f"{r.get('wall_ms_per_step', sum(ph.values())) / one:.2f} solves (one solve {one:.2f} ms)"
    )
    print("   " + "  ".join(f"{k} {v:.2f} ({v / one:.2f})" for k, v in ph.items()))


def _run_child(config, quick, tol=None, dt=None, grid=None, remove=0) -> dict:
    cmd = [sys.executable, "-m", "studies.bench_flagship", "--child", config]
    if grid is not None:
        cmd += ["--grid", str(grid)]
    if remove:
        cmd += ["--remove", str(remove)]
    if quick:
        cmd.append("--quick")
    if tol is not None:
        cmd += ["--tol", repr(tol)]
    if dt is not None:
        cmd += ["--dt", repr(dt)]
    out = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        return {"config": config, "error": out.stderr.strip().splitlines()[-1] if out.stderr.strip() else "failed"}
    return json.loads(out.stdout.strip().splitlines()[-1])


def table(rows):
    head = (
        f"{'config':14s} {'wall s':>8s} {'CPU s':>7s} {'pre s':>7s} {'fibers s':>8s} {'steps':>7s} {'solves/st':>9s} "
        f"{'ms/step':>8s} {'=solves':>7s} {'RSS MB':>7s} {'tau_L':>8s} {'L_final':>8s} {'Fs/KE':>7s}"
    )
    print(head)
    for r in rows:
        if "error" in r:
            print(f"{r['config']:14s} FAILED: {r['error']}")
            continue
        ms = 1e3 * r["fiber_run_wall"] / max(r["steps"], 1)
        print(
            f"{r['config']:14s} {r['total_wall']:8.1f} {r.get('cpu_s', float('nan')):7.1f} {r['pre_run_wall']:7.1f} "
            f"{r['fiber_run_wall']:8.1f} "
            f"{r['steps']:7d} {r['solves_per_step']:9.2f} {ms:8.2f} {ms / r['one_solve_ms']:7.2f} "
            f"{r['peak_rss_mb']:7.0f} {r['tau_L']:8.4f} {r['final_length']:8.5f} {r['apparent_Fs_over_KE']:7.4f}"
        )
    for r in rows:
        if "error" not in r:
            _print_split(
                f"  {r['config']} fiber run per step",
                {"one_solve_ms": r["one_solve_ms"], "phases_ms_per_step": r["phases_ms_per_step"]},
            )


def _fixed_rows_from(csv_path: Path) -> list[dict]:
    """The fixed-step rows of an earlier work-precision CSV, as _run_child returns them."""
    import csv

    with open(csv_path, newline="") as fh:
        rows = list(csv.DictReader(fh))
    out = []
    for r in rows:
        if r["config"] != "fd-fixed":
            continue
        if r.get("failed"):
            out.append({"config": "fd-fixed", "dt": float(r["dt"]), "error": r["failed"]})
            continue
        out.append(
            {
                "config": "fd-fixed",
                "dt": float(r["dt"]),
                "tol": None,
                **{k: float(r[k]) for k in ("total_wall", "cpu_s", "tau_L", "final_length")},
                "steps": int(float(r["steps"])),
            }
        )
    return out


def work_precision(quick: bool, adaptive_only: bool = False):
    """Run the fixed steps and the tolerances, write work_precision.csv and draw the chart
    (``adaptive_only``: the fixed-step rows are taken from the CSV already there; they take 10–20 min)."""
    name = "work_precision_quick" if quick else "work_precision"
    if adaptive_only:
        fixed = _fixed_rows_from(OUT / f"{name}.csv")
    else:
        fixed = [_run_child("fd-fixed", quick, dt=dt) for dt in ((4e-3, 2e-3, 1e-3) if not quick else (2e-3, 1e-3))]
    adaptive = [_run_child("fd-adaptive", quick, tol=tol) for tol in (1e-3, 3e-4, 1e-4, 5e-5, 4e-5, 3e-5, 1e-5)]
    ref = [r for r in fixed if "error" not in r and r["dt"] == 1e-3][0]
    OUT.mkdir(parents=True, exist_ok=True)
    rows = []
    for r in fixed + adaptive:
        if "error" in r:
            print(f"{r['config']}: FAILED {r['error']}")
            rows.append({"config": r["config"], "dt": r.get("dt"), "tol": r.get("tol"), "failed": r["error"]})
            continue
        rows.append(
            {k: r.get(k) for k in ("config", "dt", "tol", "total_wall", "cpu_s", "steps", "tau_L", "final_length")}
        )
        rows[-1]["tau_L_rel_diff"] = r["tau_L"] / ref["tau_L"] - 1
        rows[-1]["final_length_rel_diff"] = r["final_length"] / ref["final_length"] - 1
    from studies.common import write_csv

    write_csv(OUT / f"{name}.csv", rows)
    plot_work_precision(OUT / f"{name}.csv")
    for r in rows:
        print(r)


def plot_work_precision(csv_path: Path):
    """The chart of a work_precision CSV: the cut piece's τ_L and final length against the wall time of
    the whole flagship, fixed step and adaptive; failed runs are named in the title."""
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    with open(csv_path) as fh:
        rows = list(csv.DictReader(fh))
    num = lambda v: float(v) if v not in ("", None) else None
    ok = [r for r in rows if not r.get("failed")]
    failed = [r for r in rows if r.get("failed")]
    ref = [r for r in ok if r["config"] == "fd-fixed" and num(r["dt"]) == 1e-3][0]
    fig, ax = plt.subplots(1, 2, figsize=(11, 4.2))
    for key, a in (("tau_L", ax[0]), ("final_length", ax[1])):
        for kind, marker in (("fd-fixed", "o-"), ("fd-adaptive", "s-")):
            rr = [r for r in ok if r["config"] == kind]
            a.plot([num(r["total_wall"]) for r in rr], [num(r[key]) for r in rr], marker, label=kind)
            for r in rr:
                a.annotate(
                    f"dt {num(r['dt']):g}" if kind == "fd-fixed" else f"tol {num(r['tol']):g}",
                    (num(r["total_wall"]), num(r[key])),
                    fontsize=7,
                )
        v = num(ref[key])
        a.axhspan(v * 0.99, v * 1.01, color="0.9", label="±1 % of dt = 1e-3")
        a.set_xscale("log")
        a.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
        a.set_xlabel("wall time of the whole flagship (s)")
        a.set_ylabel(key)
        a.legend(fontsize=8)
    title = "Flagship (FD 128²): cut piece's τ_L and final length against wall time"
    if failed:
        title += (
            "\nfailed: "
            + ", ".join(f"{r['config']} dt {num(r['dt']):g}" for r in failed)
            + " (explicit stiff forces: nodes leave the domain)"
        )
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(csv_path.with_suffix(".png"), dpi=110)
    print(f"wrote {csv_path.with_suffix('.png')}")


#: the --pieces runs: FD and FEM (P2 with the FD grid's hydrodynamic radius) adaptive at two grids
PIECE_RUNS = (
    ("fd-adaptive", 128),
    ("fem-adaptive", 128),
    ("fd-adaptive", 256),
    ("fem-adaptive", 256),
    ("fem-uniform", 256),
)


def pieces(replot: bool = False):
    """The cut pieces' and two intact fibers' lengths over time, FD against FEM at the paper's grid and
    at twice its resolution (each run a whole flagship with its own pre-run, in its own process);
    rows in pieces.json, chart fem_fd_pieces.png, and a table of τ_L and the final length."""
    path = OUT / "pieces.json"
    if replot:
        rows = json.loads(path.read_text())
    else:
        rows = [_run_child(c, False, grid=g) for c, g in PIECE_RUNS]
        OUT.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(rows))
    plot_pieces(rows)


def plot_pieces(rows):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    fd = {r["grid"]: r for r in rows if "error" not in r and r["config"].startswith("fd")}
    print("| run | grid | tau_L | final length | tau_L vs FD same grid | final length vs FD same grid |")
    print("|---|---|---|---|---|---|")
    for i, r in enumerate(rows):
        color = f"C{i}"
        if "error" in r:
            print(f"| {r['config']} | {r.get('grid', '')} | FAILED: {r['error']} | | | |")
            continue
        ref = fd.get(r["grid"])
        dtau = r["tau_L"] / ref["tau_L"] - 1 if ref else np.nan
        dL = r["final_length"] / ref["final_length"] - 1 if ref else np.nan
        print(f"| {r['config']} | {r['grid']} | {r['tau_L']:.4f} | {r['final_length']:.5f} | {dtau:+.2%} | {dL:+.3%} |")
        L = r["lengths"]
        t = np.asarray(L["time"], float)
        style = "-" if r["config"].startswith("fd") else "--"
        label = (
            f"FD {r['grid']}²"
            if r["config"].startswith("fd")
            else f"FEM P2, r_h of {r['grid']}²"
            + (", uniform" if r["config"] == "fem-uniform" else " near the fibers" if r["grid"] != 128 else "")
        )
        v = np.array([np.nan if x is None else x for x in L["left.0"]], float)
        ok = np.isfinite(v)
        ax[0].plot(t[ok], v[ok], style, color=color, label=label)
        ax[1].plot(t, np.array(L["bottom"], float), style, color=color, label=label)
    ax[0].set_ylabel("cut piece left.0: length")
    ax[1].set_ylabel("intact bottom fiber: length")
    for a in ax:
        a.set_xlabel("t")
        a.legend(fontsize=7)
    fig.tight_layout()
    OUT.mkdir(parents=True, exist_ok=True)
    fig.savefig(OUT / "fem_fd_pieces.png", dpi=100)
    print(f"wrote {OUT / 'fem_fd_pieces.png'}")


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--configs", default="fd-fixed,fd-adaptive,fem-adaptive")
    ap.add_argument("--quick", action="store_true", help="pre-run and cut at t = 3, end at 8")
    ap.add_argument("--split", action="store_true", help="per-step split of the fixed-dt fiber run only")
    ap.add_argument(
        "--paired",
        action="store_true",
        help="a fixed step in network solves, timed against solves between chunks of steps",
    )
    ap.add_argument("--work-precision", action="store_true")
    ap.add_argument(
        "--adaptive-only",
        action="store_true",
        help="--work-precision: rerun the adaptive rows only, the fixed ones from the CSV",
    )
    ap.add_argument("--replot", action="store_true", help="redraw the work-precision chart from its CSV")
    ap.add_argument(
        "--pieces",
        action="store_true",
        help="the cut pieces' lengths, FD adaptive against FEM adaptive at grids 128 and 256",
    )
    ap.add_argument(
        "--grid",
        type=int,
        default=None,
        help="FD grid (default the paper's 128); the FEM configs take its hydrodynamic radius",
    )
    ap.add_argument(
        "--remove",
        type=int,
        default=0,
        help="nodes the cut takes out besides its segment (a wider cut; the paper's: 0)",
    )
    ap.add_argument("--child", default=None, help=argparse.SUPPRESS)
    ap.add_argument("--tol", type=float, default=None, help=argparse.SUPPRESS)
    ap.add_argument("--dt", type=float, default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        print(json.dumps(child(args.child, args.quick, args.tol, args.dt, args.grid, args.remove)))
        return
    if args.split:
        _print_split("per-step split (FD 128², 4 fibers, FPI, dt 1e-3)", split_old_or_new())
        return
    if args.paired:
        rows = paired(300 if args.quick else 3000, 200 if args.quick else 1000)
        OUT.mkdir(parents=True, exist_ok=True)
        (OUT / ("paired_quick.json" if args.quick else "paired.json")).write_text(json.dumps(rows, indent=1))
        return
    if args.pieces:
        pieces(replot=args.replot)
        return
    if args.replot:
        plot_work_precision(OUT / ("work_precision_quick.csv" if args.quick else "work_precision.csv"))
        return
    if args.work_precision:
        work_precision(args.quick, args.adaptive_only)
        return
    rows = [_run_child(c, args.quick, grid=args.grid) for c in args.configs.split(",")]
    table(rows)
    OUT.mkdir(parents=True, exist_ok=True)
    name = "flagship" + ("" if args.grid in (None, 128) else f"_grid{args.grid}") + ("_quick" if args.quick else "")
    (OUT / f"{name}.json").write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
