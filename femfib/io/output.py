"""Results of a run, in memory (:class:`Run`) and in an output folder.

The folder (DESIGN.md, "Scene files"): ``series.csv`` (one row per saved time, appended and
flushed as the run goes), ``fibers.npz``, ``fields.pvd`` indexing one VTU per saved frame
(network velocity, m, b; fibers as polylines in a second part), ``scene.toml`` as resolved,
``checkpoint.npz`` (the latest saved state as plain arrays), ``restart.npz`` (what ``femfib restart``
continues from: data only, :mod:`femfib.io.checkpoint`) and ``status.txt`` (``completed``, ``steady``
or the error that stopped the run). Every file but the CSV is written to a temporary name and renamed,
so a crash never leaves a half-written file, and whatever was saved before a crash stays.
"""

from __future__ import annotations

import collections
import concurrent.futures
import contextlib
import csv
import io
import math
import os
import time as _time
import types
from pathlib import Path

import numpy as np

from femfib import fibers as fib
from femfib.io.checkpoint import RESTART_FORMAT, FormatError, read_restart, restart_members
from femfib.io.fields import frame_fields_p2, xyz
from femfib.io.files import atomic_savez, atomic_write, npz_bytes, package_versions
from femfib.model import Model, load_scene
from femfib.network.ale import outline_measures
from femfib.scene.checks import SceneError
from femfib.scene.data import Scene
from femfib.scene.toml import scene_to_dict, to_toml
from femfib.stepping.diagnostics import fiber_speed, max_speed, network_speed
from femfib.stepping.stepper import State, fiber_names

__all__ = [
    "Run",
    "Recorder",
    "OutputFolder",
    "OutputError",
    "prepare_folder",
    "resolved_toml",
    "series_columns",
    "breaking_bonds",
    "frame_outline",
    "OUTLINE_COLUMNS",
]


def series_columns(scene: Scene) -> list[str]:
    cols = ["time", "max_speed", "iterations"]
    if scene.myosin is not None:
        cols += ["max_bound_myosin", "max_free_myosin", "total_myosin"]
    cols += [f"length:{n}" for n in fiber_names(scene)]
    # added after the original columns (whose order users' scripts may rely on)
    cols += ["dt"]
    if scene.myosin is not None:
        cols += ["myosin_substeps"]
    if scene.network is not None and scene.fibers:
        cols += ["network_speed", "fiber_speed"]
    if scene.myosin is not None:
        cols += ["myosin_outflow"]
    if scene.domain.free:  # a fixed outline's are constants: its series stays as it was
        cols += list(OUTLINE_COLUMNS)
    if breaking_bonds(scene):  # fixed bonds are constants: their scene's series stays as it was
        cols += [f"bonds:{n}" for n in fiber_names(scene)]
    return cols


def breaking_bonds(scene: Scene) -> bool:
    """True when some fiber's adhesion bonds can break (``adhesion.rupture_force``): the series then
    counts each fiber's bonds (``bonds:<fiber>``, fractional while broken bonds rebind)."""
    return any(f.adhesion is not None and f.adhesion.breaks for f in scene.fibers)


#: the series columns of a free outline (domain.boundary = "free"), from its polygon of boundary vertices
OUTLINE_COLUMNS = ("area", "centroid_x", "centroid_y", "perimeter")


def frame_outline(model: Model, state: State) -> np.ndarray | None:
    """A free outline's vertices (k, 2), counter-clockwise, at `state` (None for a fixed outline)."""
    if model.motion is None:
        return None
    return model.motion.outline(state.mesh)


def _row(scene: Scene, model: Model, state: State) -> dict[str, float]:
    model = model.at(state.mesh)  # a free outline: the discretisation on this level's mesh
    # the network's node speeds (max_speed's measure), shared with network_speed when there are fibers
    speeds = (
        model.network.node_speeds(state.u)
        if scene.network is not None and scene.fibers and state.u is not None
        else None
    )
    row = {
        "time": state.t,
        "max_speed": float(speeds[1].max()) if speeds is not None else max_speed(model, state),
        "iterations": state.iterations,
    }
    if scene.myosin is not None:
        mb, mf = model.transport.maxima(state.m, state.b)
        row.update(max_bound_myosin=mb, max_free_myosin=mf, total_myosin=model.transport.total(state.m, state.b))
    for name in fiber_names(scene):
        row[f"length:{name}"] = np.nan
    for f in state.fibers:
        row[f"length:{f.name}"] = fib.length(f)
    row["dt"] = state.dt
    if scene.myosin is not None:
        row["myosin_substeps"] = state.substeps
    if scene.network is not None and scene.fibers:
        row["network_speed"] = network_speed(model, state, speeds)
        row["fiber_speed"] = fiber_speed(state)
    if scene.myosin is not None:
        # bound myosin that has left through the outline since t = 0: total_myosin + this is constant
        row["myosin_outflow"] = state.outflow
    outline = frame_outline(model, state)
    if outline is not None:
        row.update(outline_measures(outline))
    if breaking_bonds(scene):
        for name in fiber_names(scene):
            row[f"bonds:{name}"] = np.nan
        for f in state.fibers:
            row[f"bonds:{f.name}"] = f.bond_count
    return row


class Run:
    """What a run produced, in memory.

    ``series``: column name → array (row 0 is the initial state); ``fibers``: fiber name → node
    positions over the frames in which the fiber exists (frames × nodes × 2), with
    ``fiber_times`` giving those frames' times; ``velocity(points, frame)`` samples the network
    velocity of a saved frame. A free outline (``domain.boundary = "free"``): ``outline(frame)`` is
    its vertices (k, 2, counter-clockwise) in a saved frame, ``area`` the enclosed area per frame.
    """

    def __init__(self, scene: Scene, model: Model):
        self.scene, self.model = scene, model
        self._rows: list[dict] = []
        self._frames: list[State] = []
        self._fiber_frames: dict[str, list] = {}
        self._fiber_times: dict[str, list] = {}
        self._outlines: list[np.ndarray] = []  # a free outline's vertices per saved frame
        self.status = "running"
        self.error: str | None = None
        self.out: Path | None = None
        self.wall_time = 0.0
        self.timings: dict[str, float] = {}  # wall time per phase of the time loop (seconds)
        #: what coupling = "auto" and stiff_forces = "auto" chose, one line each (Stepper.choices)
        self.choices: list[str] = []
        self._t_start = _time.perf_counter()

    def _clock(self) -> float:
        """Wall time of the stretch under way."""
        return _time.perf_counter() - self._t_start

    # filled in by the recorder
    def _add(self, state: State, row: dict):
        self._rows.append(row)
        self._frames.append(state)
        for f in state.fibers:
            self._fiber_frames.setdefault(f.name, []).append(np.array(f.X))
            self._fiber_times.setdefault(f.name, []).append(state.t)
        outline = frame_outline(self.model, state)
        if outline is not None:
            self._outlines.append(outline)

    def outline(self, frame: int = -1) -> np.ndarray:
        """The free outline's vertices (k, 2), counter-clockwise, in a saved frame (from the start,
        also after a restart)."""
        if not self.scene.domain.free:
            raise ValueError('the outline of this scene is fixed (domain.boundary = "fixed"): see scene.domain')
        return self._outlines[frame].copy()

    @property
    def area(self) -> np.ndarray:
        """The area enclosed by the free outline per saved frame (the series column ``area``)."""
        if not self.scene.domain.free:
            raise ValueError('the outline of this scene is fixed (domain.boundary = "fixed"): its area is constant')
        return self.series["area"]

    @property
    def series(self) -> dict[str, np.ndarray]:
        """The columns of ``series.csv`` as arrays, one entry per saved frame (row 0 is t = 0)."""
        cols = series_columns(self.scene)
        return {c: np.array([r[c] for r in self._rows], dtype=float) for c in cols}

    @property
    def fibers(self) -> dict[str, np.ndarray]:
        """Fiber name → node positions over the frames in which the fiber exists (frames × nodes × 2)."""
        return {k: np.array(v) for k, v in self._fiber_frames.items()}

    @property
    def fiber_times(self) -> dict[str, np.ndarray]:
        """Fiber name → the times of the frames in :attr:`fibers` (a cut's pieces start at the cut)."""
        return {k: np.array(v) for k, v in self._fiber_times.items()}

    @property
    def times(self) -> np.ndarray:
        """The times of the saved frames."""
        return np.array([s.t for s in self._frames])

    @property
    def states(self) -> list[State]:
        return list(self._frames)

    @property
    def final(self) -> State:
        """The last saved :class:`~femfib.State`."""
        return self._frames[-1]

    def velocity(self, points, frame: int = -1, outside: float | None = None) -> np.ndarray:
        """Network velocity (n, 2), or (n, 3) in 3D, at the given points in a saved frame (a free
        outline: on that frame's moved mesh).

        A point outside the domain raises ``ValueError`` naming it (finite differences extrapolate
        from the grid instead); with `outside` a number, such points get that value: ``outside=np.nan``
        samples a lattice over the cell's bounding box, NaN where it leaves the cell."""
        if self.model.network is None:
            raise ValueError("this scene has no network: there is no velocity field to sample")
        state = self._frames[frame]
        network = self.model.at(state.mesh).network
        if outside is None:
            return network.sample(state.u, np.atleast_2d(points))
        return network.sample(state.u, np.atleast_2d(points), outside=outside)

    def myosin(self, frame: int = -1):
        """(bound, free) myosin of a saved frame, in the discretisation's own arrays (None without myosin)."""
        s = self._frames[frame]
        return s.m, s.b

    def __repr__(self):
        return (
            f"Run({self.scene.name!r}, {len(self._frames)} frames, t = {self.times[-1] if self._frames else 0:g}, "
            f"status={self.status!r})"
        )


def _stacked(frames: list[np.ndarray]):
    """A fiber's node positions over its frames as one array (a list where the shapes differ)."""
    try:
        return np.stack(frames)
    except ValueError:
        return list(frames)


class OutputError(RuntimeError):
    """An output folder that cannot be used (unwritable, holding another scene's run, a corrupt checkpoint)."""


def _outline_frames(packed) -> list[np.ndarray]:
    """A free outline's vertices per frame from the restart data's ``{"points", "offsets"}``
    (outline.npz's layout; none for a fixed outline)."""
    if not packed:
        return []
    points, offsets = packed["points"], packed["offsets"]
    return [points[a:b] for a, b in zip(offsets[:-1], offsets[1:])]


def _one_line(e: BaseException) -> str:
    return " ".join(f"{type(e).__name__}: {e}".split())


def read_checkpoint(folder: str | Path) -> dict:
    """The data `restart` continues from (restart.npz, read as data: :mod:`femfib.io.checkpoint`),
    with the scene under ``"scene"``; OutputError with one line when it is missing, corrupt, of
    another format, or only an old checkpoint.pkl (never opened: a pickle can run code)."""
    folder = Path(folder)
    p = folder / "restart.npz"
    rerun = f"femfib run {folder / 'scene.toml'} --out {folder}"
    if not p.exists():
        if (folder / "checkpoint.pkl").exists():
            raise OutputError(
                f"'{folder}' holds only a checkpoint.pkl of an older femfib, which this one does not open "
                f"(a pickle can run code when it is read); run the scene again ({rerun}), or restart it "
                "with the femfib version that wrote it"
            )
        raise OutputError(
            f"'{folder}' has no checkpoint (restart.npz): the run stopped before its first saved "
            f"frame; run the scene again ({rerun})"
        )
    try:
        scene, data = read_restart(p)
        for k in ("snapshot", "rows", "fiber_frames", "fiber_times", "frame", "pvd"):
            if k not in data:
                raise ValueError(f"'{k}' missing")
    except SceneError as e:
        first = str(e).splitlines()[0] if str(e) else type(e).__name__
        raise OutputError(f"the checkpoint in '{folder}' holds a scene this femfib refuses: {first}") from None
    except FormatError as e:
        raise OutputError(
            f"the restart data '{p}' is of another format ({e}; this femfib reads format "
            f"{RESTART_FORMAT}): restart it with that femfib version, or run the scene again ({rerun})"
        ) from None
    except Exception as e:  # noqa: BLE001 — a damaged zip or tree raises nearly anything; it is only data
        raise OutputError(
            f"the restart data '{p}' is corrupt ({_one_line(e)}); run the scene again ({rerun})"
        ) from None
    data["scene"] = scene
    data["outlines"] = _outline_frames(data.get("outlines"))
    return data


# files femfib writes in an output folder; a rerun into the same folder removes these only
_OWN_FILES = (
    "series.csv",
    "fibers.npz",
    "fields.pvd",
    "scene.toml",
    "checkpoint.npz",
    "restart.npz",
    "checkpoint.pkl",  # written by femfib before restart.npz
    "outline.npz",
    "status.txt",
    "overview.png",
    "series_units.csv",
    "point.json",
    "movie.mp4",
    "movie.gif",
)
_OWN_PATTERNS = ("fields_*.vtu", "fibers_*.vtu", ".*.tmp", ".*.tmp.*", "plot_*.png")


def resolved_toml(scene: Scene, versions: bool = True, notes=()) -> str:
    """The resolved scene as a scene file: every default filled in, loadable as it is.

    What is derived from it (the physics it switches on) and the package versions that ran it
    are comments above the scene, so that the file reruns, and can be copied or edited, as it is
    (``femfib run DIR/scene.toml``)."""
    on = [k for k, v in scene.physics.items() if v] or ["nothing"]
    head = [
        f"# the scene '{scene.name}' as femfib resolved it: every default filled in",
        f"# physics switched on: {', '.join(on)}",
    ]
    if scene.units is not None:  # the reference scales, and what each quantity with units became
        head += [f"# {line}" for line in scene.units.comment_lines()]
    head += [f"# {line}" for line in notes]  # what the automatic choices decided in the run
    if versions:
        head.append("# " + ", ".join(f"{k} {v}" for k, v in package_versions().items()))
    return "\n".join(head) + "\n" + to_toml(scene_to_dict(scene))


def _resolved(scene: Scene) -> dict:
    """The resolved scene as TOML data, as it is written to and read back from scene.toml."""
    import tomllib

    return tomllib.loads(resolved_toml(scene, versions=False))


#: tables an older femfib wrote into scene.toml beside the scene (now comments)
_DERIVED_TABLES = ("versions", "physics")


def _same_run(a: dict, b: dict) -> bool:
    """Two scene.toml contents describe the same scene (package versions aside). A file written
    by an older femfib lacks the keys added since; it is read again with their defaults."""
    strip = lambda d: {k: v for k, v in d.items() if k not in _DERIVED_TABLES}
    if strip(a) == strip(b):
        return True
    try:
        a_now = _resolved(load_scene(strip(a)))
    except Exception:  # noqa: BLE001 — an unreadable or refused old scene is simply another scene
        return False
    return strip(a_now) == strip(b)


def prepare_folder(out: str | Path, scene: Scene, overwrite: bool = False) -> str | None:
    """Make `out` ready for a run of `scene`; returns a one-line note when an earlier run is replaced.

    An empty or missing folder is used as is; a folder holding a run of the same scene is cleared
    of femfib's files and reused; a folder holding another scene's run, or other files, is refused
    unless `overwrite`. Raises :class:`OutputError` with one clear line.
    """
    import tomllib

    out = Path(out)
    note = None
    if out.exists() and not out.is_dir():
        raise OutputError(f"'{out}' exists and is not a folder")
    if out.is_dir() and any(out.iterdir()):
        prev = out / "scene.toml"
        if prev.exists():
            try:
                old = tomllib.loads(prev.read_text())
            except (OSError, ValueError, UnicodeDecodeError):
                old = None
            if old is not None and _same_run(old, _resolved(scene)):
                note = f"replacing the earlier run of this scene in {out}"
            elif not overwrite:
                name = old.get("name", "?") if old else "unreadable"
                raise OutputError(
                    f"'{out}' holds the run of a different scene ('{name}'); use --overwrite to "
                    "replace it, or another --out"
                )
            else:
                note = f"overwriting the run of a different scene in {out}"
        elif not overwrite and any(not p.name.startswith(".") for p in out.iterdir()):
            raise OutputError(f"'{out}' is not empty and holds no femfib run; use --overwrite, or another --out")
        for name in _OWN_FILES:
            (out / name).unlink(missing_ok=True)
        for pat in _OWN_PATTERNS:
            for p in out.glob(pat):
                p.unlink(missing_ok=True)
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / ".femfib-write-test"
        probe.write_bytes(b"")
        probe.unlink()
    except OSError as e:
        raise OutputError(f"cannot write to '{out}': {e.strerror or e}") from None
    return note


#: zlib level of the VTU frames. meshio compresses with zlib's default (6); on femfib's float
#: fields level 1 writes a frame in half the time at the same size (FD 128²: 25 → 13 ms, 660 →
#: 669 KB), and frames are a large part of a long run's output time.
VTU_ZLIB_LEVEL = 1


@contextlib.contextmanager
def _vtu_zlib_level(level: int = VTU_ZLIB_LEVEL):
    """meshio's VTU writer compressing at `level` while inside (it calls its module's
    ``zlib.compress(block)``; where a meshio version does not, nothing changes)."""
    import zlib

    try:
        import meshio.vtu._vtu as vtu
    except ImportError:  # pragma: no cover - a meshio without that module
        yield
        return
    if getattr(vtu, "zlib", None) is not zlib:
        yield
        return
    vtu.zlib = types.SimpleNamespace(compress=lambda block: zlib.compress(block, level))
    try:
        yield
    finally:
        vtu.zlib = zlib


def _own(data: dict) -> dict:
    """Copies of a frame's arrays, or lists of arrays (cell data), for the writer thread, which
    must not see them change."""
    return {k: [np.array(a) for a in v] if isinstance(v, list) else np.array(v) for k, v in data.items()}


def _write_vtu(folder: Path, name: str, pts, cells, point_data, cell_data):
    import meshio

    tmp = folder / f".{name}.tmp.vtu"
    with _vtu_zlib_level():
        meshio.write_points_cells(tmp, pts, cells, point_data=point_data, cell_data=cell_data)
    os.replace(tmp, folder / name)


class _FrameWriter:
    """Writes frame files in one background thread, in the order given, so that compressing a
    frame overlaps the next steps (zlib works outside the interpreter lock). At most ``depth``
    writes wait; an error in a write is raised in the caller's thread at the next call."""

    def __init__(self, depth: int = 6):
        self.depth = depth
        self._pool = None
        self._jobs: collections.deque = collections.deque()

    def submit(self, fn, *args):
        if self._pool is None:
            self._pool = concurrent.futures.ThreadPoolExecutor(max_workers=1, thread_name_prefix="femfib-frames")
        while self._jobs and (self._jobs[0].done() or len(self._jobs) >= self.depth):
            self._jobs.popleft().result()
        self._jobs.append(self._pool.submit(fn, *args))

    def drain(self):
        while self._jobs:
            self._jobs.popleft().result()

    def close(self):
        try:
            self.drain()
        finally:
            if self._pool is not None:
                self._pool.shutdown(wait=True)
                self._pool = None


#: checkpoints due by frame count wait until they would take at most this fraction of the wall time
#: (a checkpoint carries the coupler's kept network velocities: 0.3–0.5 s at FD 128²); the wall-time
#: bound (checkpoint_seconds, 30 s) holds whatever they cost
CHECKPOINT_BUDGET = 0.02


class OutputFolder:
    """Writes a run's folder as it goes; see the module docstring."""

    def __init__(
        self,
        out: str | Path,
        scene: Scene,
        model: Model,
        checkpoint_every: int = 20,
        checkpoint_seconds: float = 30.0,
        keep_checkpoint: bool = True,
    ):
        self.dir = Path(out)
        # a completed run has nothing to continue: without keep_checkpoint its restart.npz (the
        # resume data, most of a folder's size with the Krylov store) goes once the status is written;
        # checkpoint.npz (the last state as plain arrays) stays
        self.keep_checkpoint = keep_checkpoint
        self.dir.mkdir(parents=True, exist_ok=True)
        self.scene, self.model = scene, model
        # a checkpoint (and fibers.npz) at the first saved frame, then every checkpoint_every frames
        # (but not within a third of checkpoint_seconds of the last, nor so soon that checkpoints
        # would take more than CHECKPOINT_BUDGET of the wall time: cheap frames do not make a run
        # spend its time checkpointing) or checkpoint_seconds of wall time, whichever comes first,
        # and at the end
        self.checkpoint_every = checkpoint_every
        self.checkpoint_seconds = checkpoint_seconds
        self.checkpoint_min_seconds = checkpoint_seconds / 3.0
        self._checkpoint_cost = 0.0  # wall time the last checkpoint took
        self._checkpoint_write_cost = 0.0  # of which its files' writing, on the frame thread
        self._frames = _FrameWriter()
        self._last_checkpoint = -math.inf
        self.columns = series_columns(scene)
        self._pvd: list[tuple[float, str, int]] = []
        self._frame = 0
        atomic_write(self.dir / "scene.toml", resolved_toml(scene).encode())
        self._scene_toml = resolved_toml(scene)  # restart.npz's copy of the scene
        self.snapshot = None  # set by the caller: () -> the Snapshot to resume from
        if scene.units is not None:  # the units series.csv's columns convert to (it stays dimensionless)
            from femfib.io.units import SERIES_UNITS, series_units_csv

            atomic_write(self.dir / SERIES_UNITS, series_units_csv(scene, self.columns).encode())
        self._csv = open(self.dir / "series.csv", "w", newline="")
        self._writer = csv.DictWriter(self._csv, fieldnames=self.columns)
        self._writer.writeheader()
        self._csv.flush()
        self._status("running")

    def note(self, notes) -> None:
        """Record what the automatic choices decided, as comments in scene.toml."""
        atomic_write(self.dir / "scene.toml", resolved_toml(self.scene, notes=notes).encode())

    def _status(self, text: str):
        atomic_write(self.dir / "status.txt", (text.rstrip() + "\n").encode())

    def write(self, state: State, row: dict, run: Run):
        self._writer.writerow({k: row[k] for k in self.columns})
        self._csv.flush()
        if self.model.network is not None:
            pts, cells, pdata, cdata = frame_fields_p2(self.model, state)
            name = f"fields_{self._frame:05d}.vtu"
            self._frames.submit(_write_vtu, self.dir, name, pts, cells, _own(pdata), _own(cdata))
            self._pvd.append((state.t, name, 0))
        if state.fibers:
            name = f"fibers_{self._frame:05d}.vtu"
            pts = np.concatenate([xyz(f.X) for f in state.fibers])
            offsets = np.cumsum([0] + [f.n for f in state.fibers])
            lines = np.concatenate(
                [np.column_stack([np.arange(a, b - 1), np.arange(a + 1, b)]) for a, b in zip(offsets[:-1], offsets[1:])]
            )
            fiber_id = np.concatenate([np.full(f.n - 1, i) for i, f in enumerate(state.fibers)])
            vel = np.concatenate([xyz(U) for U in state.U])
            self._frames.submit(
                _write_vtu, self.dir, name, pts, [("line", lines)], {"velocity": vel}, {"fiber": [fiber_id]}
            )
            self._pvd.append((state.t, name, 1))
        self._frames.submit(self._write_pvd, list(self._pvd))
        self._frame += 1
        since = _time.monotonic() - self._last_checkpoint
        spacing = max(self.checkpoint_min_seconds, self._checkpoint_cost / CHECKPOINT_BUDGET)
        if (
            self._frame == 1
            or since >= self.checkpoint_seconds
            or (self._frame % self.checkpoint_every == 0 and since >= spacing)
        ):
            self.checkpoint(state, run)

    def _write_pvd(self, entries=None):
        entries = self._pvd if entries is None else entries
        rows = "\n".join(f'    <DataSet timestep="{t:.10g}" part="{part}" file="{name}"/>' for t, name, part in entries)
        xml = (
            '<?xml version="1.0"?>\n<VTKFile type="Collection" version="0.1">\n  <Collection>\n'
            f"{rows}\n  </Collection>\n</VTKFile>\n"
        )
        atomic_write(self.dir / "fields.pvd", xml.encode(), durable=False)

    def checkpoint(self, state: State, run: Run):
        """Serialise the checkpoint here (restart.npz, checkpoint.npz, fibers.npz) and write it on
        the frame thread while the steps go on: after the frames and .pvd queued before it (first in,
        first out), so that what it counts is on disk first, and each file whole or not at all. Its
        cost, which CHECKPOINT_BUDGET weighs, is the time spent here plus the last write's (a
        checkpoint holding the Krylov coupler's full store is 0.1 GB at FD 128², 0.4 GB at 256²:
        copying its arrays here takes a sixth of the time, writing the .npz on the frame thread the
        rest; studies/bench_checkpoint.py)."""
        start = _time.monotonic()  # its own cost, not the frames' (which overlap the steps anyway)
        arrays = {"time": np.array(state.t), "step": np.array(state.step)}
        if state.u is not None:
            arrays["velocity"] = state.u
        if state.m is not None:
            arrays["bound_myosin"], arrays["free_myosin"] = state.m, state.b
        if state.mesh is not None:  # a free outline: the moved mesh (restart.npz holds it for restart)
            arrays["mesh_points"], arrays["mesh_triangles"] = state.mesh.p.T, state.mesh.t.T
        for f, U in zip(state.fibers, state.U):
            arrays[f"fiber:{f.name}:X"] = np.array(f.X)
            arrays[f"fiber:{f.name}:U"] = np.array(U)
            arrays[f"fiber:{f.name}:rest_spacings"] = np.array(f.dq)
        # written first: restart.npz is what `femfib restart` reads; checkpoint.npz (the same
        # state as plain arrays) is for people and other tools
        restart = (
            restart_members(self._resume_data(run), self.scene, self._scene_toml) if self.snapshot is not None else None
        )
        files = [
            ("restart.npz", restart),
            ("checkpoint.npz", npz_bytes(**arrays)),
            ("fibers.npz", npz_bytes(**self._fiber_arrays(run))),
        ]
        if self.scene.domain.free:
            files.append(("outline.npz", npz_bytes(**self._outline_arrays(run))))
        self._frames.submit(self._write_checkpoint, [(n, b) for n, b in files if b is not None])
        self._last_checkpoint = _time.monotonic()
        self._checkpoint_cost = self._last_checkpoint - start + self._checkpoint_write_cost

    def _write_checkpoint(self, files):
        """On the frame thread: the checkpoint's files, in order, each atomically and on disk (an
        .npz given as its members is streamed into its file)."""
        t = _time.perf_counter()
        for name, data in files:
            if isinstance(data, dict):
                atomic_savez(self.dir / name, **data)
            else:
                atomic_write(self.dir / name, data)
        self._checkpoint_write_cost = _time.perf_counter() - t

    def _resume_data(self, run: Run) -> dict:
        """What `restart` needs besides the scene: the loop's snapshot, and the recorder's rows and
        frames (a fiber's frames as one array, a free outline's as outline.npz packs them)."""
        outlines = None
        if run._outlines:
            packed = self._outline_arrays(run)
            outlines = {"points": packed["points"], "offsets": packed["offsets"]}
        return {
            "snapshot": self.snapshot(),
            "rows": run._rows,
            "fiber_frames": {k: _stacked(v) for k, v in run._fiber_frames.items()},
            "fiber_times": run._fiber_times,
            "outlines": outlines,
            "frame": self._frame,
            "pvd": self._pvd,
            "wall_time": run.wall_time + run._clock(),
        }

    def resume(self, data: dict):
        """Take up a folder at its checkpoint: the series and frames saved after it are dropped (the
        run recomputes them), the CSV is rewritten from the checkpoint's rows and appended to."""
        self._frame, self._pvd = int(data["frame"]), list(data["pvd"])
        keep = {name for _, name, _ in self._pvd}
        for pat in ("fields_*.vtu", "fibers_*.vtu"):
            for p in self.dir.glob(pat):
                if p.name not in keep:
                    p.unlink(missing_ok=True)
        self._write_pvd()
        self._csv.close()
        buf = io.StringIO()
        w = csv.DictWriter(buf, fieldnames=self.columns)
        w.writeheader()
        for row in data["rows"]:
            w.writerow({k: row.get(k, "") for k in self.columns})
        atomic_write(self.dir / "series.csv", buf.getvalue().encode())
        self._csv = open(self.dir / "series.csv", "a", newline="")
        self._writer = csv.DictWriter(self._csv, fieldnames=self.columns)
        self._last_checkpoint = _time.monotonic()

    @staticmethod
    def _fiber_arrays(run: Run) -> dict:
        arrays = {}
        for name, X in run.fibers.items():
            arrays[name] = X
            arrays[f"{name}:time"] = run.fiber_times[name]
        return arrays

    @staticmethod
    def _outline_arrays(run: Run) -> dict:
        """outline.npz: ``time`` (frames,), ``offsets`` (frames + 1,) and ``points`` (Σ k, 2): frame i's
        outline is points[offsets[i]:offsets[i + 1]] (counter-clockwise vertices)."""
        loops = run._outlines
        offsets = np.cumsum([0] + [len(x) for x in loops])
        points = np.concatenate(loops) if loops else np.zeros((0, 2))
        return {"time": np.array([r["time"] for r in run._rows[: len(loops)]]), "offsets": offsets, "points": points}

    def write_fibers(self, run: Run):
        atomic_savez(self.dir / "fibers.npz", **self._fiber_arrays(run))
        if self.scene.domain.free:
            atomic_savez(self.dir / "outline.npz", **self._outline_arrays(run))

    def close(self, state: State | None, run: Run, status: str, checkpoint: bool = True):
        try:
            try:
                self._frames.drain()  # a failed frame write is raised here, before the checkpoint
                if state is not None and checkpoint:
                    self.checkpoint(state, run)
                else:
                    self.write_fibers(run)
            finally:
                self._frames.close()  # everything on disk before the status says the run ended
        finally:
            self._csv.close()
            self._status(status)
        if status in ("completed", "steady") and not self.keep_checkpoint:
            (self.dir / "restart.npz").unlink(missing_ok=True)  # after the status: restart says "nothing to do"


class Recorder:
    """Keeps the saved frames of a run in memory and, optionally, in an output folder."""

    def __init__(
        self,
        scene: Scene,
        model: Model,
        out=None,
        checkpoint_seconds: float = 30.0,
        resume: dict | None = None,
        keep_checkpoint: bool = True,
    ):
        self.scene, self.model = scene, model
        self.run = Run(scene, model)
        self.folder = (
            OutputFolder(out, scene, model, checkpoint_seconds=checkpoint_seconds, keep_checkpoint=keep_checkpoint)
            if out is not None
            else None
        )
        if resume is not None:
            self.run._rows = list(resume["rows"])
            self.run._fiber_frames = {k: list(v) for k, v in resume["fiber_frames"].items()}
            self.run._fiber_times = {k: list(v) for k, v in resume["fiber_times"].items()}
            self.run._outlines = list(resume.get("outlines", ()))
            self.run.wall_time = float(resume.get("wall_time", 0.0))
            if self.folder is not None:
                self.folder.resume(resume)
        if self.folder is not None:
            self.run.out = self.folder.dir
        self._last_saved: State | None = None
        self._t0 = _time.perf_counter()

    def save(self, state: State):
        row = _row(self.scene, self.model, state)
        self.run._add(state, row)
        if self.folder is not None:
            self.folder.write(state, row, self.run)
        self._last_saved = state

    def tick(self, state: State):
        """After every state: a checkpoint when checkpoint_seconds of wall time have passed since the last."""
        f = self.folder
        if f is not None and _time.monotonic() - f._last_checkpoint >= f.checkpoint_seconds:
            f.checkpoint(state, self.run)

    def note(self, notes) -> None:
        """What the automatic choices decided so far (``run.choices``; comments in scene.toml)."""
        self.run.choices = list(notes)
        if self.folder is not None:
            self.folder.note(notes)

    def finish(self, last: State | None, status: str, error: str | None = None, checkpoint: bool = True):
        # an interrupted run saves no extra frame: its restart then writes the same series as an
        # uninterrupted run; the checkpoint still holds the last state
        if last is not None and last is not self._last_saved and status != "interrupted":
            self.save(last)
        self.run.status = status
        self.run.error = error
        self.run.wall_time += self.run._clock()
        if self.folder is not None:
            text = status if error is None else f"{status}: {error}"
            switches = [c for c in self.run.choices if "did not converge" in c]  # said in the status too
            self.folder.close(last, self.run, "\n".join([text, *switches]), checkpoint)
