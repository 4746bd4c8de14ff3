"""Scenes from TOML files or dicts: :func:`parse_scene` builds the frozen :class:`~femfib.scene.Scene`.

Every check runs here, before anything is computed or written, and every error names the scene
key it is about (``network.mu``, ``fiber[1].KE``, ...). Geometry (fibers along the outline, mask
traces) is resolved a layer above, by :func:`femfib.geometry.resolve_scene`.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from femfib.scene.checks import (
    SceneError,
    as_integer,
    as_number,
    as_point,
    as_point_nd,
    as_points,
    as_points_nd,
    as_string,
    as_table,
    as_triple,
    choice,
    fail,
    known_keys,
    positive,
)
from femfib.scene.data import (
    ADHESION_NODE_CHOICES,
    DOMAIN_SHAPES,
    DOMAIN_SHAPES_2D,
    DOMAIN_SHAPES_3D,
    SHAPE_KEYS,
    SPOT_KINDS,
    Ablation,
    Adaptive,
    Adhesion,
    BoundaryPath,
    Domain,
    Event,
    Fiber,
    Myosin,
    Network,
    Scene,
    Solver,
    Spot,
    Time,
)

__all__ = ["parse_scene"]


# ----------------------------------------------------------------------------- building from dicts


def _spot_from(key: str, value: Any) -> Spot:
    t = as_table(key, value)
    if len(t) != 1:
        fail(key, f"a spot is one of {{ gaussian = {{...}} }} or {{ uniform = {{...}} }}, got {dict(t)!r}")
    ((kind, params),) = t.items()
    choice(key, kind, SPOT_KINDS)
    p = as_table(f"{key}.{kind}", params)
    allowed = ("center", "width", "amplitude") if kind == "gaussian" else ("amplitude",)
    known_keys(f"{key}.{kind}", p, allowed)
    kw: dict[str, Any] = {"kind": kind}
    if "center" in p:
        kw["center"] = as_point_nd(f"{key}.{kind}.center", p["center"])
    if "width" in p:
        kw["width"] = positive(f"{key}.{kind}.width", p["width"])
    if "amplitude" in p:
        kw["amplitude"] = as_number(f"{key}.{kind}.amplitude", p["amplitude"])
    return _build(f"{key}.{kind}", Spot, kw)


def _spots_from(key: str, value: Any) -> tuple[Spot, ...]:
    if isinstance(value, Mapping):
        value = [value]
    if not isinstance(value, (list, tuple)):
        fail(key, f"must be a list of spots, got {value!r}")
    return tuple(_spot_from(f"{key}[{i}]", v) for i, v in enumerate(value))


def _build(key: str, cls, kw: dict[str, Any]):
    """Construct cls(**kw), re-raising its own checks under the full key path."""
    try:
        return cls(**kw)
    except SceneError as e:
        msg = str(e)
        prefix = "scene key '"
        if msg.startswith(prefix):
            inner = msg[len(prefix) :]
            local, _, rest = inner.partition("'")
            full = f"{key}.{local.split('.', 1)[1]}" if "." in local else key
            raise SceneError(f"{prefix}{full}'{rest}") from None
        raise


_DOMAIN_TYPES = {
    "origin": as_point,
    "size": as_point,
    "center": as_point,
    "semi_axes": as_point,
    "radius": as_number,
    "angle": as_number,
    "points": as_points,
    "file": as_string,
    "pixel_size": as_number,
    "threshold": as_number,
    "invert": lambda k, v: _bool(k, v),
    "height": as_number,
    "rim": as_number,
    "layers": as_integer,
    "thickness": as_number,
}


_DOMAIN_TYPES_3D = {"origin": as_triple, "size": as_triple, "center": as_triple}


def _domain_from(value: Any, base: Path | None, key: str = "domain") -> Domain:
    t = as_table(key, value)
    shape = choice(f"{key}.shape", t.get("shape", "rectangle"), DOMAIN_SHAPES)
    if key != "domain" and shape in DOMAIN_SHAPES_3D:
        fail(f"{key}.shape", f"the footprint is a 2D shape ({', '.join(DOMAIN_SHAPES_2D)}), got '{shape}'")
    known_keys(key, t, ("shape",) + SHAPE_KEYS[shape])
    kw: dict[str, Any] = {"shape": shape}
    for k, v in t.items():
        if k == "footprint":
            kw[k] = _domain_from(v, base, f"{key}.footprint")
        elif k != "shape":
            parse = _DOMAIN_TYPES_3D.get(k, _DOMAIN_TYPES[k]) if shape in DOMAIN_SHAPES_3D else _DOMAIN_TYPES[k]
            kw[k] = parse(f"{key}.{k}", v)
    if "file" in kw and base is not None and not Path(kw["file"]).is_absolute():
        kw["file"] = str((base / kw["file"]).resolve())
    if shape == "mask" and "file" in kw and not Path(kw["file"]).exists():
        fail(f"{key}.file", f"mask file '{kw['file']}' does not exist")
    return _build(key, Domain, kw)


def _simple_from(key: str, cls, value: Any, types: dict[str, Any], **given):
    """cls from the table `value`, each key parsed by its entry in `types`; `given`: fields already parsed."""
    t = as_table(key, value)
    known_keys(key, t, tuple(types))
    kw = {k: types[k](f"{key}.{k}", v) for k, v in t.items()}
    return _build(key, cls, {**kw, **given})


def _optional_number(key, v):
    return None if v is None else as_number(key, v)


def _adhesion_from(key: str, value: Any) -> Adhesion:
    t = as_table(key, value)
    known_keys(key, t, ("k", "nodes"))
    kw: dict[str, Any] = {}
    if "k" in t:
        kw["k"] = as_number(f"{key}.k", t["k"])
    if "nodes" in t:
        nodes = t["nodes"]
        if isinstance(nodes, str):
            kw["nodes"] = choice(f"{key}.nodes", nodes, ADHESION_NODE_CHOICES)
        elif isinstance(nodes, (list, tuple)) and nodes:
            kw["nodes"] = tuple(as_integer(f"{key}.nodes[{i}]", n) for i, n in enumerate(nodes))
        else:
            fail(f"{key}.nodes", f'must be "ends", "all" or a list of node indices, got {nodes!r}')
    return _build(key, Adhesion, kw)


def _bool(key, v):
    if not isinstance(v, bool):
        fail(key, f"must be true or false, got {v!r}")
    return v


_FIBER_TYPES = {
    "name": as_string,
    "points": as_points_nd,
    "n_points": as_integer,
    "rest_length": as_number,
    "KE": as_number,
    "KB": as_number,
    "xi": as_number,
    "Fs": as_number,
    "v0": as_number,
    "adhesion": _adhesion_from,
    "drag": as_number,
    "closed": _bool,
    "motion": as_string,
    "radius": as_number,
    "boundary": lambda k, v: _boundary_from(k, v),
}


def _boundary_from(key: str, value: Any) -> BoundaryPath:
    t = as_table(key, value)
    known_keys(key, t, ("from", "to", "offset"))
    if "offset" not in t:
        fail(f"{key}.offset", "missing: the distance of the fiber inside the outline")
    kw: dict[str, Any] = {"offset": as_number(f"{key}.offset", t["offset"])}
    if "from" in t:
        kw["start"] = as_point(f"{key}.from", t["from"])
    if "to" in t:
        kw["end"] = as_point(f"{key}.to", t["to"])
    return _build(key, BoundaryPath, kw)


def _fiber_from(key: str, value: Any, index: int, domain: Domain | None = None) -> Fiber:
    t = dict(as_table(key, value))
    t.setdefault("name", f"fiber{index}")
    if "boundary" in t:
        if "points" in t:
            fail(f"{key}.boundary", "give the fiber's points or boundary = { from, to, offset }, not both")
        if domain is not None and domain.dimension == 3:
            fail(f"{key}.boundary", "fibers along the outline are 2D only; give a 3D fiber its points")
        path = _boundary_from(f"{key}.boundary", t.pop("boundary"))
        if "closed" in t and _bool(f"{key}.closed", t["closed"]) != path.closed:
            fail(
                f"{key}.closed",
                "a fiber along the whole outline (boundary without from/to) is closed, "
                "one between from and to is open: leave closed out",
            )
        # its points are the outline's, found by the geometry layer (femfib.geometry.resolve_scene)
        t.pop("closed", None)
        return _simple_from(key, Fiber, t, _FIBER_TYPES, points=(), closed=path.closed, boundary=path)
    return _simple_from(key, Fiber, t, _FIBER_TYPES)


def _event_from(key: str, value: Any) -> Event:
    t = as_table(key, value)
    known_keys(key, t, ("time", "ablate"))
    kw: dict[str, Any] = {}
    if "time" not in t:
        fail(f"{key}.time", "an event needs a time")
    kw["time"] = as_number(f"{key}.time", t["time"])
    if "ablate" in t:
        a = as_table(f"{key}.ablate", t["ablate"])
        known_keys(f"{key}.ablate", a, ("fiber", "after_node", "remove"))
        for req in ("fiber", "after_node"):
            if req not in a:
                fail(f"{key}.ablate.{req}", "missing")
        kw["ablate"] = _build(
            f"{key}.ablate",
            Ablation,
            {
                "fiber": as_string(f"{key}.ablate.fiber", a["fiber"]),
                "after_node": as_integer(f"{key}.ablate.after_node", a["after_node"]),
                "remove": as_integer(f"{key}.ablate.remove", a.get("remove", 0)),
            },
        )
    return _build(key, Event, kw)


def _adaptive_from(key: str, value: Any) -> Adaptive | None:
    """``adaptive = true | false`` or ``adaptive = { tol, dt_min, dt_max }``."""
    if isinstance(value, bool):
        return Adaptive() if value else None
    if not isinstance(value, Mapping):
        fail(key, f"must be true, false or a table {{ tol, dt_min, dt_max }}, got {value!r}")
    return _simple_from(
        key, Adaptive, value, {"tol": as_number, "dt_min": _optional_number, "dt_max": _optional_number}
    )


_TOP_KEYS = ("name", "domain", "network", "myosin", "fiber", "event", "time", "solver", "fibers", "events")


def parse_scene(source: str | Path | Mapping[str, Any] | Scene) -> Scene:
    """Read and validate a scene from a TOML path, a TOML string path, a dict, or a Scene.

    Raises :class:`SceneError` naming the key at fault; nothing is computed or written before.
    """
    if isinstance(source, Scene):
        return source
    base: Path | None = None
    src_name: str | None = None
    if isinstance(source, (str, Path)):
        path = Path(source)
        if not path.exists():
            raise SceneError(f"scene file '{path}' does not exist")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"scene file '{path}' is not valid TOML: {e}") from None
        base = path.resolve().parent
        src_name = str(path)
    elif isinstance(source, Mapping):
        data = source
    else:
        raise SceneError(f"a scene is a TOML path or a dict, got {type(source).__name__}")

    known_keys("", data, _TOP_KEYS)
    kw: dict[str, Any] = {"source": src_name}
    if "name" in data:
        kw["name"] = as_string("name", data["name"])
    if "domain" in data:
        kw["domain"] = _domain_from(data["domain"], base)
    if "network" in data:
        kw["network"] = _simple_from(
            "network",
            Network,
            data["network"],
            {
                "mu": as_number,
                "lam": as_number,
                "zeta": as_number,
                "basal_friction": as_number,
                "basal_contact": as_string,
            },
        )
    if "myosin" in data:
        t = as_table("myosin", data["myosin"])
        known_keys("myosin", t, ("alpha", "beta", "d0", "bound", "free", "from_file"))
        mkw: dict[str, Any] = {}
        for k in ("alpha", "beta", "d0"):
            if k in t:
                mkw[k] = as_number(f"myosin.{k}", t[k])
        for k in ("bound", "free"):
            if k in t:
                mkw[k] = _spots_from(f"myosin.{k}", t[k])
        if "from_file" in t:
            f = Path(as_string("myosin.from_file", t["from_file"]))
            if base is not None and not f.is_absolute():
                f = base / f
            if not f.exists():
                fail("myosin.from_file", f"file '{f}' does not exist")
            mkw["from_file"] = str(f)
        if not mkw.get("bound") and not mkw.get("free") and "from_file" not in mkw:
            fail("myosin.bound", "no initial myosin: give bound and/or free spots, or from_file")
        kw["myosin"] = _build("myosin", Myosin, mkw)
    if "time" in data:
        kw["time"] = _simple_from(
            "time",
            Time,
            data["time"],
            {
                "dt": as_number,
                "end": as_number,
                "save_every": _optional_number,
                "steady_tol": _optional_number,
                "steady_window": as_number,
                "adaptive": _adaptive_from,
            },
        )
    if "solver" in data and isinstance(data["solver"], Mapping) and "mesh_file" in data["solver"]:
        solver_table = dict(data["solver"])
        f = Path(as_string("solver.mesh_file", solver_table["mesh_file"]))
        if base is not None and not f.is_absolute():
            f = base / f
        if not f.exists():
            fail("solver.mesh_file", f"mesh file '{f}' does not exist")
        solver_table["mesh_file"] = str(f)
        data = {**data, "solver": solver_table}
    if "solver" in data:
        kw["solver"] = _simple_from(
            "solver",
            Solver,
            data["solver"],
            {
                "method": as_string,
                "mesh_size": as_number,
                "order": as_integer,
                "myosin_order": as_integer,
                "fiber_mesh_size": _optional_number,
                "mesh_file": as_string,
                "grid": as_integer,
                "coupling": as_string,
                "stiff_forces": as_string,
                "tol": as_number,
                "max_iterations": as_integer,
                "implicit_solver": as_string,
                "tol_measure": as_string,
                "blas_threads": as_integer,
            },
        )
    domain = kw.get("domain", Domain())
    fibers = data.get("fiber", data.get("fibers", []))
    if isinstance(fibers, Mapping):
        fibers = [fibers]
    if not isinstance(fibers, (list, tuple)):
        fail("fiber", "must be an array of tables ([[fiber]])")
    kw["fibers"] = tuple(_fiber_from(f"fiber[{i}]", f, i, domain) for i, f in enumerate(fibers))
    events = data.get("event", data.get("events", []))
    if isinstance(events, Mapping):
        events = [events]
    if not isinstance(events, (list, tuple)):
        fail("event", "must be an array of tables ([[event]])")
    kw["events"] = tuple(sorted((_event_from(f"event[{i}]", e) for i, e in enumerate(events)), key=lambda e: e.time))
    return Scene(**kw)
