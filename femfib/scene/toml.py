"""Scenes back to data: :func:`scene_to_dict` (the dict :func:`~femfib.scene.parse_scene` reads) and TOML text."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np

from femfib.scene.data import SHAPE_KEYS, Domain, Scene, Spot

__all__ = ["scene_to_dict", "to_toml"]


# ----------------------------------------------------------------------------- back to data


def _spot_dict(s: Spot) -> dict:
    if s.kind == "uniform":
        return {"uniform": {"amplitude": s.amplitude}}
    return {"gaussian": {"center": list(s.center), "width": s.width, "amplitude": s.amplitude}}


def _domain_dict(dom: Domain) -> dict:
    out: dict[str, Any] = {"shape": dom.shape}
    for k in SHAPE_KEYS[dom.shape]:
        v = getattr(dom, k)
        if v is None or (k == "points" and not v):
            continue
        if k == "footprint":
            out[k] = _domain_dict(v)
        else:
            out[k] = [list(p) for p in v] if k == "points" else (list(v) if isinstance(v, tuple) else v)
    if dom.free:  # a fixed outline's table stays as it was
        out["boundary"] = "free"
        if dom.protrusion is not None:
            pr = dom.protrusion
            out["protrusion"] = {"speed": pr.speed}
            if pr.center is not None:
                out["protrusion"].update(center=list(pr.center), width=pr.width)
        if dom.pins:
            out["pins"] = [list(p) for p in dom.pins]
        if dom.tension:
            out["tension"] = dom.tension
    return out


def scene_to_dict(scene: Scene) -> dict:
    """The resolved scene as plain data (every default filled in); load_scene reads it back."""
    d: dict[str, Any] = {"name": scene.name}
    d["domain"] = _domain_dict(scene.domain)
    if scene.network is not None:
        d["network"] = dataclasses.asdict(scene.network)
        if d["network"]["basal_friction"] == 0.0:  # a 2D scene's table stays as it was
            del d["network"]["basal_friction"]
        if d["network"]["basal_contact"] == "friction" and not scene.domain.has_basal_face:
            del d["network"]["basal_contact"]  # 2D: no substrate face
    if scene.myosin is not None:
        m = scene.myosin
        d["myosin"] = {
            "alpha": m.alpha,
            "beta": m.beta,
            "d0": m.d0,
            "bound": [_spot_dict(s) for s in m.bound],
            "free": [_spot_dict(s) for s in m.free],
        }
        if m.from_file:
            d["myosin"]["from_file"] = m.from_file
    fibers = []
    for f in scene.fibers:
        fd = {k: v for k, v in dataclasses.asdict(f).items() if v is not None}
        fd["points"] = [list(p) for p in f.points]
        if f.boundary is not None:  # the user's table; load_scene resolves the points again
            del fd["points"], fd["closed"]
            b = f.boundary
            fd["boundary"] = {"offset": b.offset, **({"from": list(b.start), "to": list(b.end)} if b.start else {})}
        if f.adhesion is not None:
            nodes = f.adhesion.nodes
            fd["adhesion"] = {"k": f.adhesion.k, "nodes": nodes if isinstance(nodes, str) else list(nodes)}
            for key in ("rupture_force", "rebinding_rate"):  # bonds that let go; absent: as before
                if getattr(f.adhesion, key) is not None:
                    fd["adhesion"][key] = getattr(f.adhesion, key)
        fibers.append(fd)
    if fibers:
        d["fiber"] = fibers
    if scene.events:
        d["event"] = [
            {
                "time": e.time,
                "ablate": {
                    "fiber": e.ablate.fiber,
                    "after_node": e.ablate.after_node,
                    **({"remove": e.ablate.remove} if e.ablate.remove else {}),
                },
            }
            for e in scene.events
            if e.ablate is not None
        ]
    d["time"] = {k: v for k, v in dataclasses.asdict(scene.time).items() if v is not None and k != "adaptive"}
    if scene.time.adaptive is not None:
        d["time"]["adaptive"] = {
            "tol": scene.time.adaptive.tol,
            "dt_min": scene.time.dt_min,
            "dt_max": scene.time.dt_max,
        }
    d["solver"] = {k: v for k, v in dataclasses.asdict(scene.solver).items() if v is not None}
    if not scene.domain.free:  # a fixed outline's solver table stays as it was
        del d["solver"]["remesh_quality"]
    if not (scene.domain.free and scene.domain.tension):  # and so does a free outline's without a tension
        del d["solver"]["tension_scheme"]
    if scene.units is not None:  # the scales as given; the values above are the model's
        d["units"] = dict(scene.units.table)
    return d


def _plain(v):
    """Scene data as TOML-writable Python: NumPy scalars to numbers, tuples to lists, None dropped."""
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items() if x is not None}
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v if x is not None]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (int, np.integer)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v)
    if isinstance(v, (str, Path)):
        return str(v)
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


#: the width a written scene keeps to: a short array or table fits on its key's line; a longer
#: array of numbers or pairs wraps, as many items a line as fit
WIDTH = 100
_INDENT = "    "


def to_toml(data: dict) -> str:
    """Scene data as TOML text laid out as a hand-written scene file: scalars, numbers and pairs
    inline (``origin = [0.0, 0.0]``); a list of points wrapped at :data:`WIDTH` columns, several
    pairs a line; a small table inline (``adhesion = { k = 100.0, nodes = "ends" }``); ``[[fiber]]``
    and ``[[event]]`` as arrays of tables. tomllib reads back exactly the data given."""
    return "".join(_table_lines(_plain(data), "", top=True))


def _key(k: str) -> str:
    return k if k and all(c.isalnum() and c.isascii() or c in "-_" for c in k) else _string(k)


def _string(s: str) -> str:
    import json

    # a JSON string is a TOML basic string (the same escapes), but for DEL, which TOML escapes too
    return json.dumps(s, ensure_ascii=False).replace("\x7f", "\\u007f")


def _inline(v) -> str:
    """A value on one line: scalars, arrays and tables inline."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)  # shortest round-trip form; inf, nan and 1e-05 are TOML as they are
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, list):
        return "[" + ", ".join(_inline(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_inline(x)}" for k, x in v.items()) + " }" if v else "{}"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _array(head: str, v: list) -> str:
    """`head` (``key = ``) and an array: on one line when it fits, else wrapped, as many items a
    line (after an indent) as fit in WIDTH columns, one a line where an item alone is longer."""
    one = head + _inline(v)
    if len(one) <= WIDTH or not v:
        return one
    items = [_inline(x) + "," for x in v]
    lines, line = [], ""
    for it in items:
        if line and len(_INDENT) + len(line) + 1 + len(it) > WIDTH:
            lines.append(line)
            line = it
        else:
            line = f"{line} {it}" if line else it
    lines.append(line)
    return head + "[\n" + "".join(f"{_INDENT}{ln}\n" for ln in lines) + "]"


def _is_tables(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _fits_inline(key: str, v) -> bool:
    """A table, or an array of tables, short enough for one line under its key (none holding an
    array of tables of its own)."""

    def flat(x):
        if isinstance(x, dict):
            return all(flat(y) for y in x.values())
        if isinstance(x, list):
            return all(flat(y) for y in x)
        return True

    items = v if isinstance(v, list) else [v]
    return flat(v) and all(len(f"{_INDENT}{_key(key)} = {_inline(x)},") <= WIDTH for x in items)


def _table_lines(table: dict, name: str, top: bool = False, aot: bool = False):
    literals, tables = [], []
    for k, v in table.items():
        if isinstance(v, dict) and (top or (v and not _fits_inline(k, v))):  # [network], [domain.footprint]
            tables.append((k, v, False))
        elif _is_tables(v) and (top or not _fits_inline(k, v)):
            tables.extend((k, t, True) for t in v)  # [[fiber]], [[event]]: tables as users write them
        else:
            literals.append((k, v))
    written = False
    if aot or (name and (literals or not tables)):
        yield f"[[{name}]]\n" if aot else f"[{name}]\n"
        written = True
    for k, v in literals:
        head = f"{_key(k)} = "
        if _is_tables(v) and len(head + _inline(v)) > WIDTH:  # several short tables: one a line
            yield head + "[\n" + "".join(f"{_INDENT}{_inline(t)},\n" for t in v) + "]\n"
        elif isinstance(v, list):
            yield _array(head, v) + "\n"
        else:
            yield head + _inline(v) + "\n"
        written = True
    for k, v, in_aot in tables:
        if written:
            yield "\n"
        written = True
        yield from _table_lines(v, f"{name}.{_key(k)}" if name else _key(k), aot=in_aot)
