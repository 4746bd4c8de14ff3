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


def to_toml(data: dict) -> str:
    """Scene data as TOML text (tomli-w): scalars, tables and arrays of tables."""
    import tomli_w

    return tomli_w.dumps(_plain(data))
