"""Scenes from TOML files or dicts: :func:`parse_scene` builds the frozen :class:`~femfib.scene.Scene`.

The file is validated against its declaration (:class:`femfib.scene.schema.SceneFile`), every error
at once, before anything is computed or written; each error names the scene key it is about
(``network.mu``, ``fiber[1].KE``, ...). The validated tables become the scene's dataclasses, and the
scene checks what involves several tables. Quantities given with units (``"25 um"``) are converted to the
model's values before the validation, by the scene's ``[units]`` table (:mod:`femfib.scene.units`), so
every check applies to the converted values. Geometry (fibers along the outline, mask traces) is
resolved a layer above, by :func:`femfib.geometry.resolve_scene`.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from pydantic import ValidationError

from femfib.scene.checks import SceneError
from femfib.scene.data import DATACLASSES, Scene, Spot, validated
from femfib.scene.schema import FiberTable, SceneFile, SpotTable, Table, problems
from femfib.scene.units import Units, apply_units

__all__ = ["parse_scene", "read_scene_data"]


def read_scene_data(source: str | Path | Mapping[str, Any]) -> tuple[Mapping[str, Any], Path | None, str | None]:
    """(the scene's data, the folder its files are relative to, its file name) of a TOML path or a dict."""
    if isinstance(source, (str, Path)):
        path = Path(source)
        if not path.exists():
            raise SceneError(f"scene file '{path}' does not exist")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as e:
            raise SceneError(f"scene file '{path}' is not valid TOML: {e}") from None
        return data, path.resolve().parent, str(path)
    if isinstance(source, Mapping):
        return source, None, None
    raise SceneError(f"a scene is a TOML path or a dict, got {type(source).__name__}")


def parse_scene(source: str | Path | Mapping[str, Any] | Scene) -> Scene:
    """Read and validate a scene from a TOML path, a dict, or a Scene.

    Raises :class:`SceneError` listing every error (one line each, naming its key); nothing is
    computed or written before.
    """
    if isinstance(source, Scene):
        return source
    data, base, src_name = read_scene_data(source)
    units, found, superseded = None, [], set()
    if isinstance(data, Mapping):
        data, units, found, superseded = apply_units(data)
    try:
        table = SceneFile.model_validate(data, context={"base": base})
    except ValidationError as e:  # with the units' problems first: they say why a quantity is refused
        raise SceneError.of(found + [p for p in problems(e) if p[0] not in superseded]) from None
    if found:
        raise SceneError.of(found)
    return scene_from_table(table, source=src_name, units=units)


def scene_from_table(t: SceneFile, source: str | None = None, units: Units | None = None) -> Scene:
    """The Scene of a validated scene file (its dataclasses check themselves, the Scene across tables)."""
    with validated():
        return _scene(t, source, units)


def _scene(t: SceneFile, source: str | None, units: Units | None = None) -> Scene:
    return Scene(
        name=t.name,
        domain=_data(t.domain),
        network=_data(t.network),
        myosin=_data(t.myosin),
        fibers=tuple(_data(f) for f in t.fiber),
        events=tuple(sorted((_data(e) for e in t.event), key=lambda e: e.time)),
        time=_data(t.time),
        solver=_data(t.solver),
        source=source,
        units=units,
    )


def _data(v: Any) -> Any:
    """A validated value as scene data: tables as their dataclasses, arrays as tuples."""
    if isinstance(v, SpotTable):
        kind = "gaussian" if v.gaussian is not None else "uniform"
        return Spot(kind=kind, **{k: _data(x) for k, x in getattr(v, kind)})
    if isinstance(v, Table):
        kw = {name: _data(getattr(v, name)) for name in type(v).model_fields}
        if isinstance(v, FiberTable) and v.boundary is not None:
            kw.update(points=(), closed=v.boundary.closed)  # the geometry layer finds its points
        return DATACLASSES[type(v)](**kw)
    if isinstance(v, (list, tuple)):
        if v and isinstance(v[0], (list, tuple)):  # points: numbers only below
            return tuple(map(tuple, v))
        return tuple(map(_data, v)) if v and isinstance(v[0], Table) else tuple(v)
    return v
