"""Stress fibers in real cell outlines (femfib): the flagship's physics (Figs 7, 8, S4) on cells that are
not squares.

The flagship's fibers (K_E = 0.25, K_B = 0.001, ξ = 0.035, F_s = 0.05, v0 = 15, ends adhered with
k_adh = 100) in its contractile network (μ = 0.6, λ = 0.4, α = β = 0.5623, d0 = 0.00178, a myosin
spot of width 0.1 at the cell's middle), one fiber cut half-way at t_cut, on:

- ``square``: the flagship itself (four fibers 0.1 inside the unit square, 0.125 → 0.875);
- ``concave-cell``: the cell pinned at four adhesion corners with concave arcs between them, a fiber
  lining each arc 0.05 inside it (``boundary = { from, to, offset }``), the paper's picture of
  peripheral fibers;
- ``disk-ring``: a disk (r = 0.45) with a closed cortical ring 0.05 inside its edge, adhered at four
  nodes, cut between two of them;
- ``disk-chords``: the same disk with four straight chords 0.3 from its centre;
- ``motile-cell``: the keratocyte-like fan with a transverse arc behind its leading edge (cut) and a
  fiber along its long axis;
- ``mask-cell``: the cell traced from the sample mask (meshes/sample-cell-mask.png) with a fiber
  0.03 inside the outline of each of its four lobes.

Fibers move with the slip law (``motion = "slip"``, radius a = 0.005): their node mobility is that of
a fiber of radius a whatever the mesh (studies/hydrodynamic_radius), so τ_L converges with the mesh
and FEM can be set against FD on the square.

Measured per cell (after the cut): the ablated piece's length fitted from t_cut + fit_delay by
L(t) = L∞ + (L(t0) − L∞) e^{−(t−t0)/τ_L}, its apparent F_s/K_E = 1 − L∞/rest (true 0.2), the other
fibers' mean outward velocity (away from the cell's centroid) at t_cut + 0.335 (end − t_cut) (the
paper's t ≈ 36.7 of a 30 → 50 run), and symmetry breaking: the shift of the bound-myosin centroid
from the cell's centroid and the max flow speed on either side of the centroid (x). A table sets
each cell against the square; the concave cell is run at two mesh sizes (τ_L within 2 % is the
target), and the square on FD for the same table (FEM vs FD within 2 %).

The myosin starts as the flagship's does, from the spot run alone (fibers passive) for a while
(the flagship: its Fig 3b state; femfib's is compacted, see studies/fig3b_steady_myosin). The run
time includes that pre-run.

Presets: ``coarse`` (pre-run 0.2, cut at t = 1, end 4; coarse meshes; what the test runs: its τ_L
fits span less than one τ_L and its meshes are far from converged, so its numbers only exercise the
pipeline), ``medium`` (pre-run 5, cut at 5, end 20, dt = 1e-2 with trapezoidal stiff forces; the
flagship's meshes and nodes; minutes) and ``paper`` (the flagship's times: pre-run to t = 30, cut at
30, end 50, dt = 1e-3). The paper preset is long on FEM with a fixed step (≈ 50 000 steps per cell);
``adaptive`` runs the paper's times with the error-controlled step (``time.adaptive.tol = 1e-4``:
steps of 0.02–0.1; 12–68 s per run on this 2-core machine, 6–18 min when all ran at once on a loaded one) and the implicit (L-stable) stiff forces.
``coarse-adaptive`` is the coarse preset with adaptive steps: it reproduces the fixed-step coarse
numbers within 0.5 % (τ_L, final lengths, myosin shift, flow speeds).

A run that stops early (a fiber leaving the cell: the disk ring's free end slides along its
tangent into the edge) is analysed up to where it stopped, its row saying so (``status``, ``t_end``).
Each run writes its row (``row_<key>.json``) and series as it finishes; ``--runs`` picks runs (run
them in parallel processes into one folder) and the tables are rebuilt from every row there.

    python -m studies.cell_outline_fibers.cell_outline_fibers --preset adaptive   # or coarse, medium, paper
    python -m studies.cell_outline_fibers.fem_fd_gap    # the square's FEM-vs-FD gap, case by case
"""

from __future__ import annotations

import dataclasses
import json
import math
import time
import tomllib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

import femfib
from femfib.io.fields import frame_fields
from femfib.tools.analysis import exponential_fit
from studies.common import cli, output_dir, paper_numbers, write_csv

REPO = Path(__file__).resolve().parents[2]
# radius a = 0.003: below every discretisation's hydrodynamic radius here (the slip law needs r_h > a;
# FEM P2 r_h ≈ 0.19 h: 0.004 at the finest fiber mesh 0.021, FD r_h = 1.05/128 = 0.0082)
FIBER = dict(KE=0.25, KB=0.001, xi=0.035, Fs=0.05, v0=15.0, motion="slip", radius=0.003)
ADHESION_K = 100.0
NETWORK = dict(mu=0.6, lam=0.4)
MYOSIN = dict(alpha=0.5623, beta=0.5623, d0=0.00178)
CELLS = ("square", "concave-cell", "disk-ring", "disk-chords", "motile-cell", "mask-cell")


@dataclass(frozen=True)
class Preset:
    n_points: int = 64
    dt: float = 1e-3
    t_cut: float = 30.0
    end: float = 50.0
    fit_delay: float = 2.5
    save_every: float = 0.1
    mesh_size: float = 0.06  # FEM bulk
    fiber_mesh_size: float = 0.03  # FEM near the fibers (r_h = 0.0057 > a)
    fine_factor: float = 0.5**0.5  # the convergence run: both sizes × this
    fd_grid: int = 128  # the square on FD
    cells: tuple = CELLS
    stiff_forces: str = "implicit"
    # the myosin start: the spot run alone (fibers passive) to this time, as the flagship starts from
    # its Fig 3b state; None: start from the spot itself
    myosin_prerun: float | None = 30.0
    # the error-controlled time step's tolerance (time.adaptive.tol; dt is then its first step);
    # None: the fixed step dt
    adaptive: float | None = None


PRESETS = {
    "coarse": Preset(
        n_points=16,
        dt=0.02,
        t_cut=1.0,
        end=4.0,
        fit_delay=0.2,
        save_every=0.04,
        mesh_size=0.1,
        fiber_mesh_size=0.05,
        fd_grid=40,
        myosin_prerun=0.2,
    ),
    # the coarse preset with the error-controlled step (the check that it reproduces the fixed step)
    "coarse-adaptive": Preset(
        n_points=16,
        dt=0.02,
        t_cut=1.0,
        end=4.0,
        fit_delay=0.2,
        save_every=0.04,
        mesh_size=0.1,
        fiber_mesh_size=0.05,
        fd_grid=40,
        myosin_prerun=0.2,
        adaptive=1e-4,
    ),
    # a first look at the flagship's times within minutes: a shorter myosin pre-run (5) and run (cut at
    # 5, end 20: the fit spans 12.5 ≈ 3 τ_L), dt = 1e-2 with trapezoidal stiff forces (τ_L within
    # 0.3 % of dt = 1e-4 on Fig 5, studies/implicit_coupling)
    "medium": Preset(
        n_points=64,
        dt=1e-2,
        t_cut=5.0,
        end=20.0,
        fit_delay=2.5,
        save_every=0.1,
        myosin_prerun=5.0,
        stiff_forces="trapezoidal",
    ),
    "paper": Preset(),
    # the paper's times with the error-controlled step (tol 1e-4, femfib's default) and the implicit
    # (L-stable) stiff forces: the trapezoidal rule rings on the stiff adhesion at the large steps
    # the controller takes between the cut's transients
    "adaptive": Preset(adaptive=1e-4, stiff_forces="implicit"),
}


# ----------------------------------------------------------------------------- cells


def _points(path: Path) -> list:
    return tomllib.loads(path.read_text())["domain"]["points"]


def _fiber(name, n, geometry: dict, adhesion_nodes="ends") -> dict:
    return {"name": name, "n_points": n, **geometry, **FIBER, "adhesion": {"k": ADHESION_K, "nodes": adhesion_nodes}}


def _quarters(n: int) -> list[int]:
    return [0, n // 4, n // 2, 3 * n // 4]


def cell(name: str, n: int) -> tuple[dict, list[dict], str, int, tuple[float, float]]:
    """(domain table, fibers, the fiber to cut, the node to cut after, spot centre) of a cell."""
    half = n // 2 - 1  # open fibers: cut half-way (the flagship's node 31 of 64)
    if name == "square":
        a, b, e = 0.125, 0.875, 0.1
        ends = {
            "bottom": [[a, e], [b, e]],
            "top": [[a, 1 - e], [b, 1 - e]],
            "left": [[e, a], [e, b]],
            "right": [[1 - e, a], [1 - e, b]],
        }
        fibers = [_fiber(k, n, {"points": v}) for k, v in ends.items()]
        return {"shape": "rectangle"}, fibers, "left", half, (0.5, 0.5)
    if name == "concave-cell":
        arcs = {
            "bottom": ([0.2, 0.09], [0.8, 0.09]),
            "right": ([0.91, 0.2], [0.91, 0.8]),
            "top": ([0.8, 0.91], [0.2, 0.91]),
            "left": ([0.09, 0.8], [0.09, 0.2]),
        }
        fibers = [_fiber(k, n, {"boundary": {"from": f, "to": t, "offset": 0.05}}) for k, (f, t) in arcs.items()]
        dom = {"shape": "polygon", "points": _points(REPO / "meshes" / "concave-cell.toml")}
        return dom, fibers, "left", half, (0.5, 0.5)
    if name == "disk-ring":
        dom = {"shape": "disk", "center": [0.5, 0.5], "radius": 0.45}
        ring = _fiber("ring", 2 * n, {"boundary": {"offset": 0.05}}, _quarters(2 * n))
        # node 0 is at angle 0; cut half-way between the adhesions at angles π and 3π/2 (lower left)
        return dom, [ring], "ring", 2 * n // 2 + 2 * n // 8, (0.5, 0.5)
    if name == "disk-chords":
        dom = {"shape": "disk", "center": [0.5, 0.5], "radius": 0.45}
        a, b, e = 0.25, 0.75, 0.2
        ends = {
            "bottom": [[a, e], [b, e]],
            "top": [[a, 1 - e], [b, 1 - e]],
            "left": [[e, a], [e, b]],
            "right": [[1 - e, a], [1 - e, b]],
        }
        return dom, [_fiber(k, n, {"points": v}) for k, v in ends.items()], "left", half, (0.5, 0.5)
    if name == "motile-cell":
        dom = {"shape": "outline", "points": _points(REPO / "meshes" / "motile-cell.toml")}
        fibers = [
            _fiber("arc", n, {"boundary": {"from": [0.85, 0.6], "to": [0.15, 0.62], "offset": 0.08}}),
            _fiber("axis", n, {"points": [[0.15, 0.46], [0.85, 0.46]]}),
        ]
        return dom, fibers, "arc", half, (0.5, 0.46)
    if name == "mask-cell":
        # a fiber along each of the traced cell's four lobes (convex caps: under tension a fiber
        # straightens toward its chord, inside the cell; along a concave stretch it would leave it)
        dom = {"shape": "mask", "file": str(REPO / "meshes" / "sample-cell-mask.png"), "pixel_size": 1 / 256}
        lobes = {"right": 0.0, "top": math.pi / 2, "left": math.pi, "bottom": 3 * math.pi / 2}

        def towards(theta):
            return [0.5 + 0.6 * math.cos(theta), 0.5 + 0.6 * math.sin(theta)]

        fibers = [
            _fiber(k, n, {"boundary": {"from": towards(a - 0.6), "to": towards(a + 0.6), "offset": 0.03}})
            for k, a in lobes.items()
        ]
        return dom, fibers, "left", half, (0.5, 0.5)
    raise KeyError(name)


def scene(name: str, p: Preset, method: str = "fem", refine: float = 1.0, myosin_file: Path | None = None) -> dict:
    """The scene of one cell; myosin from `myosin_file` (a checkpoint of :func:`myosin_start`) if given."""
    dom, fibers, cut, after, spot = cell(name, p.n_points)
    g = {"gaussian": {"center": list(spot), "width": 0.1, "amplitude": 1.0}}
    myosin = {**MYOSIN, "from_file": str(myosin_file)} if myosin_file else {**MYOSIN, "bound": [g], "free": [g]}
    if method == "fd":
        solver = {"method": "fd", "grid": p.fd_grid, "coupling": "implicit", "stiff_forces": p.stiff_forces}
    else:
        solver = {
            "method": "fem",
            "mesh_size": p.mesh_size * refine,
            "fiber_mesh_size": p.fiber_mesh_size * refine,
            "coupling": "implicit",
            "stiff_forces": p.stiff_forces,
        }
    return {
        "name": f"{name}-{method}",
        "domain": dom,
        "network": NETWORK,
        "myosin": myosin,
        "fiber": fibers,
        "event": [{"time": p.t_cut, "ablate": {"fiber": cut, "after_node": after}}],
        "time": _time(p, p.end, p.save_every),
        "solver": solver,
    }


def _time(p: Preset, end: float, save_every: float) -> dict:
    t = {"dt": p.dt, "end": end, "save_every": save_every}
    if p.adaptive is not None:
        t["adaptive"] = {"tol": p.adaptive}
    return t


# ----------------------------------------------------------------------------- measures


def _cell_geometry(run):
    """(centroid, sample points over the cell) of the run's domain."""
    model = run.model
    if model.kind == "fd":
        xc, yc = np.meshgrid(*model.grid.cell_centres(), indexing="ij")
        pts = np.column_stack([xc.ravel(), yc.ravel()])
        return pts.mean(axis=0), pts, np.ones(len(pts)) / len(pts)
    mesh = model.mesh
    tri = mesh.points[mesh.triangles]
    area = np.abs(mesh.signed_areas())
    cent = tri.mean(axis=1)
    return (area[:, None] * cent).sum(axis=0) / area.sum(), cent, area


def _myosin_centroid(run, frame=-1):
    m = np.asarray(run.states[frame].m, float)
    c, pts, w = _cell_geometry(run)
    if m.size != len(pts):
        raise ValueError(f"bound myosin has {m.size} values for {len(pts)} cells (use myosin_order = 0)")
    wm = w * m.ravel()
    return (wm[:, None] * pts).sum(axis=0) / wm.sum()


def analyse(run, p: Preset, cut: str) -> dict:
    t = run.series["time"]
    piece = f"{cut}.0"
    L = run.series[f"length:{piece}"]
    rest = run.final.fiber(piece).rest_length
    after = L[t >= p.t_cut + p.fit_delay]
    # a piece that retracts and is then stretched again by the flow (by more than 5 % of its
    # retraction since the cut) has no single τ_L: no fit
    retraction = float(L[np.isfinite(L)][0] - after.min())
    monotone = bool(after[-1] - after.min() <= 0.05 * retraction)
    tau, L_inf = exponential_fit(t, L, t_start=p.t_cut + p.fit_delay)[:2] if monotone else (math.nan, math.nan)
    c, pts, _ = _cell_geometry(run)
    k = int(np.argmin(np.abs(run.times - (p.t_cut + 0.335 * (p.end - p.t_cut)))))
    st = run.states[k]
    outward = []
    for f, U in zip(st.fibers, st.U):
        if f.name.split(".")[0] == cut:
            continue
        r = f.X - c
        outward.append(float(np.mean(np.sum(U * r, axis=1) / np.linalg.norm(r, axis=1))))
    speed = np.linalg.norm(run.velocity(pts), axis=1)
    mc = _myosin_centroid(run)
    return {
        "tau_L": tau,
        "final_length": L_inf,
        "piece_rest_length": rest,
        "apparent_Fs_over_KE": 1 - L_inf / rest,
        "length_at_end": float(L[-1]),
        "fit_monotone": monotone,
        "t_outward": float(run.times[k]),
        "other_fibers_outward_velocity": float(np.mean(outward)) if outward else math.nan,
        "myosin_shift_x": float(mc[0] - c[0]),
        "myosin_shift_y": float(mc[1] - c[1]),
        "max_speed_left": float(speed[pts[:, 0] < c[0]].max()),
        "max_speed_right": float(speed[pts[:, 0] > c[0]].max()),
    }


def myosin_start(name: str, p: Preset, method: str, refine: float, out: Path, progress: bool = False) -> Path | None:
    """Run the cell's myosin alone (its fibers passive: no forces, so the mesh is the fiber run's) to
    p.myosin_prerun; return the checkpoint the fiber run starts from (None: no pre-run)."""
    if p.myosin_prerun is None:
        return None
    d = scene(name, p, method, refine)
    for f in d["fiber"]:
        f.update(KE=0.0, KB=0.0, xi=0.0, Fs=0.0, adhesion={"k": 0.0, "nodes": "ends"})
    d.update(name=f"{d['name']}-myosin-start", event=[], time=_time(p, p.myosin_prerun, p.myosin_prerun))
    folder = out / f"myosin_start_{name}_{method}_{refine:.3g}"
    femfib.simulate(d, out=folder, progress=progress)
    return folder / "checkpoint.npz"


def run_key(name: str, method: str = "fem", refine: float = 1.0) -> str:
    """The name of one run's files (series_<key>.csv, row_<key>.json)."""
    return f"{name}_{method}_{refine:.3g}"


def one_run(
    name: str, p: Preset, method: str = "fem", refine: float = 1.0, out: Path | None = None, progress: bool = False
) -> dict:
    t0 = time.perf_counter()
    d = scene(name, p, method, refine, myosin_start(name, p, method, refine, out, progress) if out else None)
    try:
        run, status = femfib.simulate(d, progress=progress), "completed"
    except femfib.SimulationError as e:  # e.g. a fiber leaves the cell: analyse what ran, say where it stopped
        run, status = e.run, f"stopped: {e}"
        if run.times[-1] < p.t_cut + p.fit_delay + 2 * p.save_every:
            raise
    key = run_key(name, method, refine)
    if out is not None:  # the series, to redo the analysis without the run
        s = run.series
        write_csv(out / f"series_{key}.csv", [{k: float(v[i]) for k, v in s.items()} for i in range(len(s["time"]))])
    row = {
        "cell": name,
        "method": method,
        "mesh": f"h = {p.mesh_size * refine:.4g} / {p.fiber_mesh_size * refine:.4g}"
        if method == "fem"
        else f"grid {p.fd_grid}",
        "status": status,
        "t_end": float(run.times[-1]),
        **analyse(run, p, d["event"][0]["ablate"]["fiber"]),
        "wall_time": time.perf_counter() - t0,
    }
    if out is not None:  # the row as soon as it is known: a long preset keeps what has finished
        tmp = out / f".row_{key}.json.tmp"
        tmp.write_text(json.dumps(_public(row), indent=1))
        tmp.replace(out / f"row_{key}.json")
    row["_run"] = run
    return row


def runs_of(p: Preset) -> list[tuple[str, str, float]]:
    """Every run of a preset, (cell, method, refine), the checks' runs first (a long preset that is
    stopped early has its FEM-vs-FD and mesh-convergence rows)."""
    first = [
        ("square", "fem", 1.0),
        ("square", "fd", 1.0),
        ("concave-cell", "fem", 1.0),
        ("concave-cell", "fem", p.fine_factor),
    ]
    return first + [(c, "fem", 1.0) for c in p.cells if (c, "fem", 1.0) not in first]


def run(preset: str = "coarse", out=None, only: list[str] | None = None, progress: bool = False) -> dict:
    """Run the preset's runs (or those of `only`, by :func:`run_key`) and write the tables from every
    row in the output folder (those of earlier or parallel invocations included)."""
    p = PRESETS[preset]
    outdir = output_dir(__file__, out, preset)
    todo = runs_of(p)
    if only is not None:
        unknown = sorted(set(only) - {run_key(*r) for r in todo})
        if unknown:
            raise SystemExit(f"--runs: unknown run(s) {unknown}; the preset's: {[run_key(*r) for r in todo]}")
        todo = [r for r in todo if run_key(*r) in only]
    done = {}
    for r in todo:
        done[run_key(*r)] = one_run(r[0], p, r[1], r[2], out=outdir, progress=progress)
        _write(outdir, _results(p, _rows_from(outdir, done)), p, figures=False)
    results = _results(p, _rows_from(outdir, done))
    _write(outdir, results, p)
    return results


def _rows_from(outdir: Path, done: dict) -> dict:
    """The rows of this invocation (with their runs) and those found in the output folder."""
    rows = {f.name[4:-5]: json.loads(f.read_text()) for f in sorted(outdir.glob("row_*.json"))}
    rows.update(done)
    return rows


def _results(p: Preset, rows: dict) -> dict:
    """The study's results from the rows at hand (a check whose runs are missing is left out)."""
    cells = [rows[run_key(c)] for c in p.cells if run_key(c) in rows]
    square = rows.get(run_key("square"))
    for r in cells:
        r["tau_L_vs_square"] = r["tau_L"] / square["tau_L"] if square else math.nan
    res = {"cells": cells}
    coarse_cc, fine = rows.get(run_key("concave-cell")), rows.get(run_key("concave-cell", refine=p.fine_factor))
    if coarse_cc and fine:
        res["convergence"] = {
            "coarse": coarse_cc,
            "fine": fine,
            "tau_L_relative_change": fine["tau_L"] / coarse_cc["tau_L"] - 1,
        }
    fd = rows.get(run_key("square", "fd"))
    if square and fd:
        res["fem_vs_fd"] = {
            "fem": square,
            "fd": fd,
            "tau_L_relative_difference": square["tau_L"] / fd["tau_L"] - 1,
            "final_length_relative_difference": square["final_length"] / fd["final_length"] - 1,
        }
    return {"paper": paper_numbers(__file__), "femfib-fem": res, "preset": dataclasses.asdict(p)}


# ----------------------------------------------------------------------------- output


def _public(r: dict) -> dict:
    return {k: v for k, v in r.items() if not k.startswith("_")}


def _write(outdir: Path, results: dict, p: Preset, figures: bool = True):
    res = results["femfib-fem"]
    write_csv(outdir / "cells.csv", [_public(r) for r in res["cells"]])
    checks = []
    if "convergence" in res:
        conv = res["convergence"]
        checks.append(
            {
                "check": "mesh convergence of tau_L (concave cell)",
                "a": conv["coarse"]["tau_L"],
                "b": conv["fine"]["tau_L"],
                "relative": conv["tau_L_relative_change"],
                "a_mesh": conv["coarse"]["mesh"],
                "b_mesh": conv["fine"]["mesh"],
            }
        )
    if "fem_vs_fd" in res:
        ff = res["fem_vs_fd"]
        checks += [
            {
                "check": "FEM vs FD tau_L (square)",
                "a": ff["fem"]["tau_L"],
                "b": ff["fd"]["tau_L"],
                "relative": ff["tau_L_relative_difference"],
                "a_mesh": ff["fem"]["mesh"],
                "b_mesh": ff["fd"]["mesh"],
            },
            {
                "check": "FEM vs FD final length (square)",
                "a": ff["fem"]["final_length"],
                "b": ff["fd"]["final_length"],
                "relative": ff["final_length_relative_difference"],
                "a_mesh": ff["fem"]["mesh"],
                "b_mesh": ff["fd"]["mesh"],
            },
        ]
    write_csv(outdir / "checks.csv", checks)
    if not figures:
        return
    try:
        _figures(outdir, res, p)
    except Exception as e:  # pictures must not lose the numbers
        print(f"(figures failed: {e})")


def _figures(outdir: Path, res: dict, p: Preset):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from femfib.tools.plots import draw_frame

    rows = [r for r in res["cells"] if "_run" in r]  # snapshots: the runs of this invocation
    if rows:
        fig, axes = plt.subplots(2, len(rows), figsize=(4.2 * len(rows), 8.5), squeeze=False)
        for j, r in enumerate(rows):
            run = r["_run"]
            for i, target in enumerate((p.t_cut - p.save_every / 2, p.end)):
                k = int(np.argmin(np.abs(run.times - target)))
                st = run.states[k]
                pts, cells, pdata, cdata = frame_fields(run.model, st)
                draw_frame(
                    axes[i, j],
                    pts,
                    cells,
                    pdata,
                    cdata,
                    [np.vstack([f.X, f.X[:1]]) if f.closed else f.X for f in st.fibers],
                    title=f"{r['cell']}, t = {st.t:.2f}",
                    fiber_names=[f.name for f in st.fibers],
                )
        fig.tight_layout()
        fig.savefig(outdir / "cells_snapshots.png", dpi=80)
        plt.close(fig)
    # the series of every finished run (from its CSV: parallel or earlier invocations included)
    fig, ax = plt.subplots(1, 2, figsize=(12, 4))
    runs = [(r, run_key(r["cell"])) for r in res["cells"]] + (
        [(res["fem_vs_fd"]["fd"], run_key("square", "fd"))] if "fem_vs_fd" in res else []
    )
    for r, key in runs:
        f = outdir / f"series_{key}.csv"
        if not f.exists():
            continue
        data = np.genfromtxt(f, delimiter=",", names=True, deletechars="")
        cut = next(k for k in data.dtype.names if k.startswith("length:") and k.endswith(".0"))
        label = r["cell"] + (" (FD)" if r["method"] == "fd" else "")
        ax[0].plot(data["time"], data[cut] / r["piece_rest_length"], label=f"{label} ({cut[7:]})")
        ax[1].plot(data["time"], data["max_speed"], label=label)
    ax[0].axvline(p.t_cut, color="k", lw=0.5)
    ax[0].set_xlabel("time")
    ax[0].set_ylabel("ablated piece length / its rest length")
    ax[0].legend(fontsize=7)
    ax[1].set_xlabel("time")
    ax[1].set_ylabel("max flow speed")
    ax[1].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(outdir / "cells_series.png", dpi=100)
    plt.close(fig)


def summary(results: dict) -> str:
    res = results["femfib-fem"]
    lines = [
        f"{'cell':14s} {'tau_L':>9s}  {'vs sq':>6s} {'L_inf':>7s} {'Fs/KE':>6s} {'out v':>9s} "
        f"{'myo dx':>8s} {'myo dy':>8s} {'|u| L/R':>15s}"
    ]
    for r in res["cells"]:
        lines.append(
            f"{r['cell']:14s} {r['tau_L']:9.4g}{' ' if r['fit_monotone'] else '*'} "
            f"{r['tau_L_vs_square']:6.3f} {r['final_length']:7.4f} "
            f"{r['apparent_Fs_over_KE']:6.3f} {r['other_fibers_outward_velocity']:9.2e} "
            f"{r['myosin_shift_x']:8.1e} {r['myosin_shift_y']:8.1e} "
            f"{r['max_speed_left']:7.4f}/{r['max_speed_right']:.4f}"
        )
    if "convergence" in res:
        c = res["convergence"]
        lines.append(
            f"mesh convergence (concave cell): tau_L {c['coarse']['tau_L']:.4f} -> {c['fine']['tau_L']:.4f} "
            f"({100 * c['tau_L_relative_change']:+.2f} %)"
        )
    if "fem_vs_fd" in res:
        f = res["fem_vs_fd"]
        lines.append(
            f"FEM vs FD (square): tau_L {f['fem']['tau_L']:.4f} vs {f['fd']['tau_L']:.4f} "
            f"({100 * f['tau_L_relative_difference']:+.2f} %)"
        )
    lines.append("* the piece retracts and is then stretched again by the flow (> 5 % of its retraction): no fit")
    return "\n".join(lines)


def main(argv=None):
    # --method is not used: the study runs FEM on every cell and FD on the square itself
    ap = cli(__doc__.splitlines()[0], presets=tuple(PRESETS))
    ap.add_argument(
        "--runs",
        default=None,
        help="comma-separated runs to do (e.g. square_fem_1,square_fd_1; default: all); the tables "
        "are written from every row_*.json in the output folder",
    )
    ap.add_argument("--progress", action="store_true", help="a progress bar per run (on stderr)")
    args = ap.parse_args(argv)
    results = run(args.preset, args.out, args.runs.split(",") if args.runs else None, args.progress)
    print(summary(results))


if __name__ == "__main__":
    main()
