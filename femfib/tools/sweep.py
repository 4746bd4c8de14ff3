"""Sweeps: one base scene, some of its keys varied, every point run in its own folder.

A sweep file (TOML, or the same dict)::

    base = "scene.toml"        # a path relative to the sweep file, or an inline [base] table
    combine = "grid"           # every combination ("grid") or the i-th values together ("zip")
    [[vary]]
    key = "network.mu"         # a scene key path; fiber keys as fiber.<name>.<key>
    values = [0.06, 0.6]
    [[vary]]
    key = ["myosin.alpha", "myosin.beta"]   # several keys moved together (one value: all the same,
    values = [0.1, 1.0]                      # or a list with one entry per key)

:func:`run_sweep` runs the points on dask.distributed (a LocalCluster of ``workers`` processes by
default, or an existing scheduler) and writes ``DIR/summary.csv``: one row per point, a column per
varied key path, ``status``, ``error``, ``wall_time`` and the headline numbers of :func:`headline`.
A failed point is recorded with its error; a rerun skips the points already finished with the same
scene. FEM meshes are built once in the calling process (gmsh is not thread-safe) and shipped to the
workers with the points.

The Python API (:func:`load_sweep`, :meth:`Sweep.points`, :func:`run_points`, :func:`headline`) is
what fitting evaluates forward runs through.
"""

from __future__ import annotations

import copy
import csv
import hashlib
import io
import itertools
import json
import math
import time as _time
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from femfib.io.files import atomic_write
from femfib.model import load_scene
from femfib.scene.checks import SceneError
from femfib.scene.toml import scene_to_dict

__all__ = [
    "SweepError",
    "Vary",
    "Sweep",
    "Point",
    "load_sweep",
    "set_key",
    "run_points",
    "run_sweep",
    "check_points",
    "captured_warnings",
    "show_worker_warnings",
    "headline",
    "read_summary",
]

COMBINE = ("grid", "zip")
FINISHED = ("completed", "steady")


class SweepError(ValueError):
    """A sweep file that cannot be run; the message names the file and the key."""


def _fail(where: str, key: str, reason: str):
    raise SweepError(f"{where}sweep key '{key}': {reason}")


# ----------------------------------------------------------------------------- key paths


def set_key(scene: dict, path: str, value: Any) -> dict:
    """Set a key path (``network.mu``, ``fiber.<name>.KE``, ``fiber.<name>.adhesion.k``) in a scene
    dict in place; returns it. Tables on the way are created; a fiber is found by its name."""
    parts = path.split(".")
    if not all(parts):
        raise SceneError(f"key path '{path}': empty part")
    node: Any = scene
    if parts[0] in ("fiber", "fibers"):
        if len(parts) < 3:
            raise SceneError(f"key path '{path}': a fiber key is fiber.<name>.<key>")
        fibers = scene.get("fiber", scene.get("fibers", []))
        if isinstance(fibers, Mapping):
            fibers = [fibers]
        names = [f.get("name", f"fiber{i}") for i, f in enumerate(fibers)]
        if parts[1] not in names:
            raise SceneError(
                f"key path '{path}': the base scene has no fiber named '{parts[1]}' "
                f"(fibers: {', '.join(names) or 'none'})"
            )
        node, parts = fibers[names.index(parts[1])], parts[2:]
    for p in parts[:-1]:
        nxt = node.get(p)
        if nxt is None:
            nxt = node[p] = {}
        if not isinstance(nxt, dict):
            raise SceneError(f"key path '{path}': '{p}' is not a table in the base scene")
        node = nxt
    node[parts[-1]] = copy.deepcopy(value)
    return scene


# ----------------------------------------------------------------------------- the sweep file


@dataclass(frozen=True)
class Vary:
    keys: tuple[str, ...]
    values: tuple[Any, ...]

    def assignments(self, i: int) -> dict[str, Any]:
        v = self.values[i]
        if len(self.keys) > 1 and isinstance(v, (list, tuple)) and len(v) == len(self.keys):
            return dict(zip(self.keys, v))
        return {k: v for k in self.keys}


@dataclass(frozen=True)
class Point:
    """One scene of a sweep: its index, folder name, varied values (key path → value) and scene dict."""

    index: int
    name: str
    values: dict
    scene: dict

    @property
    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.scene, sort_keys=True, default=str).encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Sweep:
    base: dict  # the resolved base scene (every default filled in, file paths absolute)
    vary: tuple[Vary, ...]
    combine: str = "grid"
    source: str | None = None

    @property
    def keys(self) -> list[str]:
        return [k for v in self.vary for k in v.keys]

    def points(self) -> list[Point]:
        if self.combine == "zip":
            combos = [tuple(i for _ in self.vary) for i in range(len(self.vary[0].values))] if self.vary else [()]
        else:
            combos = list(itertools.product(*(range(len(v.values)) for v in self.vary)))
        out = []
        for n, combo in enumerate(combos):
            scene = copy.deepcopy(self.base)
            values: dict[str, Any] = {}
            for v, i in zip(self.vary, combo):
                for k, x in v.assignments(i).items():
                    set_key(scene, k, x)
                    values[k] = x
            scene["name"] = f"{self.base.get('name', 'scene')}-{n:04d}"
            out.append(Point(n, f"point_{n:04d}", values, scene))
        return out


def load_sweep(source: str | Path | Mapping) -> Sweep:
    """Read and check a sweep file (or dict). Raises :class:`SweepError` naming the file and key."""
    base_dir = Path.cwd()
    where = ""
    if isinstance(source, (str, Path)):
        path = Path(source)
        where = f"{path}: "
        if not path.exists():
            raise SweepError(f"sweep file '{path}' does not exist")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise SweepError(f"sweep file '{path}' is not valid TOML: {e}") from None
        except (OSError, UnicodeDecodeError) as e:
            raise SweepError(f"sweep file '{path}' cannot be read: {e}") from None
        base_dir = path.resolve().parent
        src = str(path)
    elif isinstance(source, Mapping):
        data, src = source, None
    else:
        raise SweepError(f"a sweep is a TOML path or a dict, got {type(source).__name__}")
    for k in data:
        if k not in ("base", "combine", "vary"):
            _fail(where, str(k), "unknown key; known keys here: base, combine, vary")
    if "base" not in data:
        _fail(where, "base", "missing: give a scene file path or an inline [base] table")
    base = data["base"]
    try:
        if isinstance(base, str):
            p = Path(base)
            p = p if p.is_absolute() else base_dir / p
            scene = load_scene(p)
        elif isinstance(base, Mapping):
            scene = load_scene(base)
        else:
            _fail(where, "base", f"must be a scene file path or a table, got {type(base).__name__} {base!r}")
    except SceneError as e:
        raise SweepError(f"{where}sweep key 'base': {e}") from None
    combine = data.get("combine", "grid")
    if combine not in COMBINE:
        _fail(where, "combine", f"must be one of {', '.join(COMBINE)}; got {combine!r}")
    vary_data = data.get("vary", [])
    if isinstance(vary_data, Mapping):
        vary_data = [vary_data]
    if not isinstance(vary_data, list):
        _fail(where, "vary", "must be an array of tables ([[vary]] key = ..., values = [...])")
    vary = []
    for i, v in enumerate(vary_data):
        if not isinstance(v, Mapping):
            _fail(where, f"vary[{i}]", f"must be a table, got {v!r}")
        for k in v:
            if k not in ("key", "values"):
                _fail(where, f"vary[{i}].{k}", "unknown key; known keys here: key, values")
        keys = v.get("key")
        keys = [keys] if isinstance(keys, str) else keys
        if not isinstance(keys, list) or not keys or not all(isinstance(k, str) and k for k in keys):
            _fail(
                where,
                f"vary[{i}].key",
                f'must be a key path like "network.mu" (or a list of them), got {v.get("key")!r}',
            )
        values = v.get("values")
        if not isinstance(values, list) or not values:
            _fail(where, f"vary[{i}].values", f"must be a non-empty list, got {values!r}")
        vary.append(Vary(tuple(keys), tuple(values)))
    if combine == "zip" and len({len(v.values) for v in vary}) > 1:
        _fail(
            where,
            "vary",
            'combine = "zip" needs the same number of values in every [[vary]], got '
            + ", ".join(str(len(v.values)) for v in vary),
        )
    sweep = Sweep(base=scene_to_dict(scene), vary=tuple(vary), combine=combine, source=src)
    # a key path the base scene does not know is an error of the sweep file, not of one point
    for i, v in enumerate(sweep.vary):
        for k in v.keys:
            trial = copy.deepcopy(sweep.base)
            try:
                set_key(
                    trial,
                    k,
                    v.values[0]
                    if len(v.keys) == 1 or not isinstance(v.values[0], (list, tuple))
                    else v.values[0][v.keys.index(k)],
                )
                load_scene(trial)
            except SceneError as e:
                if "unknown key" in str(e) or "key path" in str(e) or "must be a table" in str(e):
                    raise SweepError(f"{where}sweep key 'vary[{i}].key' ({k}): {e}") from None
    return sweep


# ----------------------------------------------------------------------------- headline numbers


def _peak_and_width(model, values_m, values_b):
    """(peak, FWHM along x through the peak) of m and b, on the discretisation's own points."""
    from femfib.tools.analysis import full_width_half_max

    out = {}
    if model.kind == "fd":
        x = model.grid.cell_centres()[0]
        for name, f in (("m", values_m), ("b", values_b)):
            f = np.asarray(f)
            i, j = np.unravel_index(int(np.argmax(f)), f.shape)
            out[f"{name}_peak"] = float(f[i, j])
            out[f"{name}_halfwidth"] = full_width_half_max(x, f[:, j])
        return out
    from scipy.interpolate import LinearNDInterpolator

    mv, bv = model.transport.values_at_vertices(values_m, values_b)
    # the peaks of the fields themselves (the DG values of m, not their vertex averages, which
    # understate a sharp peak); the width from the vertex profile
    peaks = dict(zip("mb", model.transport.maxima(values_m, values_b)))
    p = model.grid.p.T
    for name, f in (("m", mv), ("b", bv)):
        k = int(np.argmax(f))
        xs = np.linspace(p[:, 0].min(), p[:, 0].max(), 401)
        prof = LinearNDInterpolator(p, f)(np.column_stack([xs, np.full_like(xs, p[k, 1])]))
        keep = np.isfinite(prof)
        out[f"{name}_peak"] = peaks[name]
        out[f"{name}_halfwidth"] = full_width_half_max(xs[keep], prof[keep]) if keep.sum() > 2 else math.nan
    return out


def _tau_fit(t, L) -> float:
    """τ of an exponential fit to a fiber's length, where one is meaningful (else NaN)."""
    from femfib.tools.analysis import exponential_fit

    t, L = np.asarray(t, float), np.asarray(L, float)
    keep = np.isfinite(L)
    t, L = t[keep], L[keep]
    if len(t) < 6 or abs(L[-1] - L[0]) < 1e-6 * max(abs(L[0]), 1e-300):
        return math.nan
    try:
        tau, _, _ = exponential_fit(t, L)
    except Exception:  # curve_fit's RuntimeError/OptimizeWarning: no exponential to speak of
        return math.nan
    return tau if 0 < tau < 10 * (t[-1] - t[0]) else math.nan


def headline(run) -> dict[str, float]:
    """The numbers a sweep row reports for a run: final max speed, peak and half-width (FWHM along x
    through the peak) of m and b, each fiber's final length and τ_L (exponential fit; NaN when the
    length hardly changes or no exponential fits); a free outline's final area and centroid."""
    s = run.series
    out = {"t_final": float(s["time"][-1]), "final_max_speed": float(s["max_speed"][-1])}
    final = run.final
    if final.m is not None:
        out.update(_peak_and_width(run.model.at(final.mesh), final.m, final.b))
    for k in ("area", "centroid_x", "centroid_y"):
        if k in s:
            out[f"final_{k}"] = float(s[k][-1])
    for k, v in s.items():
        if k.startswith("length:"):
            name = k.split(":", 1)[1]
            fin = v[np.isfinite(v)]
            out[f"final_length:{name}"] = float(fin[-1]) if len(fin) else math.nan
            out[f"tau_L:{name}"] = _tau_fit(s["time"], v)
    return out


# ----------------------------------------------------------------------------- running points


def model_for(scene, mesh):
    """build_model, with a FEM mesh made elsewhere (the calling process) instead of meshing here."""
    from femfib.model import Model, build_model, free_outline

    if mesh is None or scene.network is None or scene.solver.method != "fem":
        return build_model(scene)
    from femfib.network.fem import build_fem

    network, transport = build_fem(mesh, scene)
    model = Model(kind="fem", network=network, transport=transport, grid=network.mesh, mesh=mesh)
    if scene.domain.free:  # the point's own moving mesh, started from the shared one
        model.motion = free_outline(scene, model)
    return model


def _json_safe(v):
    """NaN and infinities as null (JSON has no NaN); numpy scalars as Python numbers."""
    if isinstance(v, dict):
        return {k: _json_safe(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [_json_safe(x) for x in v]
    if isinstance(v, (np.floating, np.integer)):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _atomic_json(path: Path, data: dict):
    atomic_write(path, json.dumps(_json_safe(data), indent=1, default=float, allow_nan=False).encode())


def _read_point_json(path: Path) -> dict:
    """point.json back as written by run_point, null numbers as NaN."""
    row = json.loads(path.read_text())
    return {k: math.nan if v is None and k not in ("status", "error", "digest") else v for k, v in row.items()}


def captured_warnings(caught) -> list[str]:
    """The distinct texts of recorded warnings, in order (a worker returns them in its row for the
    calling process to show once: a worker's own stderr would print them once per run)."""
    return list(dict.fromkeys(" ".join(str(w.message).split()) for w in caught))


def show_worker_warnings(row: dict, seen: set, kind=None) -> None:
    """Re-issue, in this process, the warnings a worker returned in `row` that were not shown yet
    (`kind(text)`: what counts as the same warning; default the text itself)."""
    import warnings

    for text in row.get("warnings") or ():
        k = kind(text) if kind is not None else text
        if k not in seen:
            seen.add(k)
            warnings.warn(text, UserWarning, stacklevel=2)


def run_point(scene_dict: dict, out: str | Path | None, mesh=None, digest: str = "") -> dict:
    """Run one scene (in a worker); never raises. Returns {status, error, wall_time, headline...} and
    writes it to ``out/point.json`` when `out` is given."""
    import warnings

    from femfib.io.run import simulate
    from femfib.stepping.stepper import SimulationError

    t0 = _time.perf_counter()
    row: dict[str, Any] = {"status": "failed", "error": ""}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = load_scene(scene_dict)
            model = model_for(scene, mesh)
            run = simulate(scene, out=out, progress=False, model=model, overwrite=True, keep_checkpoint=False)
            row.update(status=run.status, **headline(run))
        except SimulationError as e:
            row["error"] = str(e)
            if getattr(e, "run", None) is not None and e.run.states:
                try:
                    row.update(headline(e.run))
                except Exception:
                    pass
        except Exception as e:  # a failed point is recorded, never the end of the sweep
            row["error"] = f"{type(e).__name__}: {e}"
    if caught:
        row["warnings"] = captured_warnings(caught)
    row["wall_time"] = _time.perf_counter() - t0
    row["digest"] = digest
    if out is not None:
        try:
            Path(out).mkdir(parents=True, exist_ok=True)
            _atomic_json(Path(out) / "point.json", row)
        except OSError:
            pass
    return row


def _meshes(points: Iterable[Point]) -> dict[str, Any]:
    """One FEM mesh per point that needs one, built here (the main process), shared when equal."""
    from femfib.geometry.mesh import mesh_for_scene

    out = {}
    for p in points:
        try:
            scene = load_scene(p.scene)
        except SceneError:
            continue
        if scene.network is not None and scene.solver.method == "fem":
            out[p.name] = mesh_for_scene(scene)  # cached on domain and sizes: equal meshes built once
    return out


class _Progress:
    def __init__(self, total: int, enabled: bool | None, desc: str):
        import sys

        self.bar = None
        self.done = 0
        self.total = total
        self.desc = desc
        self.enabled = enabled
        if enabled is None:
            enabled = sys.stderr.isatty()
            self.enabled = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="point", dynamic_ncols=True)

    def update(self, name: str, status: str):
        import sys

        self.done += 1
        if self.bar is not None:
            self.bar.set_postfix_str(f"{name} {status}")
            self.bar.update(1)
        elif self.enabled is not False:
            print(f"femfib sweep: {self.done}/{self.total} {name} {status}", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


def _probe(address: str, timeout: float = 5.0) -> None:
    """Fail at once (OSError) when nothing listens at a tcp://host:port address, instead of dask's
    30 s of retries; other address forms are left to dask."""
    import socket
    from urllib.parse import urlsplit

    u = urlsplit(address if "://" in address else f"tcp://{address}")
    if u.scheme not in ("tcp", "tls") or not u.hostname or u.port is None:
        return
    with socket.create_connection((u.hostname, u.port), timeout=timeout):
        pass


def dask_client(workers: int | None, scheduler: str | None):
    from dask.distributed import Client, LocalCluster

    if scheduler:
        try:
            _probe(scheduler)
        except ValueError as e:  # a port that is not a number
            raise OSError(f"not a scheduler address ({e})") from None
        return Client(scheduler, timeout="30s"), None
    cluster = LocalCluster(
        n_workers=max(1, workers or 1),
        threads_per_worker=1,
        processes=True,
        dashboard_address=":0",
        env={"OMP_NUM_THREADS": "1"},
    )
    from femfib.tools.worker_warnings import WarningLines

    client = Client(cluster)
    client.register_plugin(WarningLines())  # the workers share this terminal: femfib lines there too
    return client, cluster


def run_points(
    points: list[Point],
    out: str | Path | None = None,
    *,
    workers: int | None = 2,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
    skip_finished: bool = True,
    desc: str = "sweep",
    task=None,
    on_result=None,
    warned: set | None = None,
    warning_kind=None,
) -> list[dict]:
    """Run points on dask (an existing `client`, a scheduler address, or a LocalCluster of `workers`);
    one result dict per point, in point order. With `out`, each point runs in ``out/<point.name>``
    and a point already finished there with the same scene is read back instead of rerun.

    `task(scene_dict, out, mesh, digest)` replaces :func:`run_point` as what a worker runs (it must
    return a dict with ``status``, never raise, and be picklable: a module-level function or a
    functools.partial of one); `on_result(point, row)` is called in this process as each point ends.
    The workers' warnings are shown once each (`warned`: the set of those shown, to share it across
    calls; `warning_kind`: as :func:`show_worker_warnings`' `kind`)."""
    out = Path(out) if out is not None else None
    results: dict[int, dict] = {}
    todo = []
    for p in points:
        prev = None
        if out is not None and skip_finished and (out / p.name / "point.json").exists():
            try:
                prev = _read_point_json(out / p.name / "point.json")
            except (OSError, ValueError):
                prev = None
        if prev is not None and prev.get("status") in FINISHED and prev.get("digest") == p.digest:
            prev["skipped"] = True
            results[p.index] = prev
        else:
            todo.append(p)
    bar = _Progress(len(points), progress, desc)
    for p in points:
        if p.index in results:
            bar.update(p.name, "done before")
    meshes = _meshes(todo)
    own = client is None and todo
    cluster = None
    shown: set[str] = warned if warned is not None else set()
    try:
        if todo:
            if own:
                try:
                    client, cluster = dask_client(workers, scheduler)
                except (OSError, TimeoutError) as e:
                    where = f"the dask scheduler at {scheduler}" if scheduler else "a local dask cluster"
                    raise SweepError(f"cannot reach {where}: {e}") from None
            from dask.distributed import as_completed

            futures = {}
            shipped: dict[int, Any] = {}  # one scattered copy per distinct mesh
            for p in todo:
                mesh = meshes.get(p.name)
                if mesh is not None and id(mesh) not in shipped:
                    shipped[id(mesh)] = client.scatter(mesh, broadcast=False)
                mesh_f = shipped[id(mesh)] if mesh is not None else None
                f = client.submit(
                    task or run_point,
                    p.scene,
                    str(out / p.name) if out is not None else None,
                    mesh_f,
                    p.digest,
                    key=f"femfib-{p.name}-{p.digest}",
                    pure=False,
                )
                futures[f] = p
            for f in as_completed(futures):
                p = futures[f]
                try:
                    row = f.result()
                except Exception as e:  # the worker itself died (memory, killed): record it
                    row = {
                        "status": "failed",
                        "error": f"worker lost: {type(e).__name__}: {e}",
                        "wall_time": math.nan,
                        "digest": p.digest,
                    }
                results[p.index] = row
                show_worker_warnings(row, shown, warning_kind)
                bar.update(p.name, row["status"])
                if on_result is not None:
                    on_result(p, row)
    finally:
        bar.close()
        if own and client is not None:  # None: the scheduler was never reached
            client.close()
        if own and cluster is not None:
            cluster.close()
    return [results[p.index] for p in points]


def _cell(v) -> str:
    if isinstance(v, float):
        return repr(v)
    if isinstance(v, (list, tuple, dict)):
        return json.dumps(v)
    return str(v)


def write_summary(path: Path, sweep: Sweep, points: list[Point], rows: list[dict]) -> Path:

    heads: list[str] = []
    for r in rows:
        for k in r:
            if k not in ("status", "error", "wall_time", "digest", "skipped", "warnings") and k not in heads:
                heads.append(k)
    cols = ["point"] + sweep.keys + ["status", "wall_time"] + heads + ["error"]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(cols)
    for p, r in zip(points, rows):
        w.writerow(
            [p.name]
            + [_cell(p.values[k]) for k in sweep.keys]
            + [r.get("status", ""), _cell(r.get("wall_time", math.nan))]
            + [_cell(r.get(k, math.nan)) for k in heads]
            + [r.get("error", "")]
        )
    atomic_write(path, buf.getvalue().encode())
    return path


def check_points(sweep: Sweep, points: list[Point]) -> None:
    """Refuse a sweep with a point `femfib validate` finds an error in, before any point runs: a
    SweepError naming every such point, its values and the error (one line each)."""
    from femfib.validate import validate

    where = f"{sweep.source}: " if sweep.source else ""
    bad = []
    for p in points:
        _, findings = validate(p.scene)
        errors = [f for f in findings if f.level == "error"]
        if errors:
            vals = ", ".join(f"{k} = {v!r}" for k, v in p.values.items())
            bad.append(f"{where}{p.name} ({vals}): {errors[0]}")
    if bad:
        raise SweepError(f"{len(bad)} of {len(points)} points would be refused; nothing was run:\n" + "\n".join(bad))


def run_sweep(
    sweep: Sweep | str | Path | Mapping,
    out: str | Path,
    *,
    workers: int | None = 2,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
    check: bool = False,
) -> list[dict]:
    """Run every point of a sweep into ``out/point_NNNN`` and write ``out/summary.csv``; returns the
    rows (varied values, status, wall_time, headline numbers, error) in point order. A point the
    scene checks refuse is recorded as failed with its error; with `check` (``femfib sweep``) the
    whole sweep is refused first instead (:func:`check_points`), before any point runs."""
    sweep = sweep if isinstance(sweep, Sweep) else load_sweep(sweep)
    out = Path(out)
    points = sweep.points()
    if check:
        check_points(sweep, points)
    out.mkdir(parents=True, exist_ok=True)
    rows = run_points(points, out, workers=workers, scheduler=scheduler, client=client, progress=progress)
    write_summary(out / "summary.csv", sweep, points, rows)
    return [{"point": p.name, **p.values, **r} for p, r in zip(points, rows)]


def read_summary(path: str | Path) -> list[dict]:
    """summary.csv back as dicts (numbers as floats where they parse)."""

    def conv(x: str):
        try:
            return float(x)
        except ValueError:
            try:
                return json.loads(x)
            except ValueError:
                return x

    with open(path, newline="") as fh:
        return [
            {k: conv(v) if k not in ("point", "status", "error") else v for k, v in r.items()}
            for r in csv.DictReader(fh)
        ]
