"""Checks of scene values: each error is a :class:`SceneError` naming the scene key at fault."""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Mapping
from typing import Any

__all__ = ["SceneError"]


class SceneError(ValueError):
    """A scene that cannot be run; the message names the offending key."""


# ----------------------------------------------------------------------------- checks


def fail(key: str, reason: str):
    raise SceneError(f"scene key '{key}': {reason}")


def as_number(key: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        fail(key, f"must be a number, got {type(value).__name__} {value!r}")
    if not math.isfinite(value):
        fail(key, f"must be finite, got {value!r}")
    return float(value)


def as_integer(key: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int):
        fail(key, f"must be an integer, got {type(value).__name__} {value!r}")
    return int(value)


def as_string(key: str, value: Any) -> str:
    if not isinstance(value, str):
        fail(key, f"must be a string, got {type(value).__name__} {value!r}")
    return value


def positive(key: str, value: Any) -> float:
    v = as_number(key, value)
    if v <= 0:
        fail(key, f"must be > 0, got {v}")
    return v


def nonnegative(key: str, value: Any) -> float:
    v = as_number(key, value)
    if v < 0:
        fail(key, f"must be >= 0, got {v}")
    return v


def as_point(key: str, value: Any) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        fail(key, f"must be a pair [x, y], got {value!r}")
    return (as_number(f"{key}[0]", value[0]), as_number(f"{key}[1]", value[1]))


def as_point_nd(key: str, value: Any) -> tuple[float, ...]:
    """A point of a fiber or a spot centre: [x, y], or [x, y, z] in a 3D scene (load_scene checks
    that the count matches the domain's dimension)."""
    if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
        fail(key, f"must be a pair [x, y] (or [x, y, z] in a 3D scene), got {value!r}")
    return tuple(as_number(f"{key}[{i}]", v) for i, v in enumerate(value))


def as_points_nd(key: str, value: Any) -> tuple[tuple[float, ...], ...]:
    if not isinstance(value, (list, tuple)):
        fail(key, f"must be a list of [x, y] (or [x, y, z]) points, got {value!r}")
    return tuple(as_point_nd(f"{key}[{i}]", p) for i, p in enumerate(value))


def as_triple(key: str, value: Any) -> tuple[float, float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 3:
        fail(key, f"must be three numbers [x, y, z] in a 3D domain, got {value!r}")
    return tuple(as_number(f"{key}[{i}]", v) for i, v in enumerate(value))


def as_points(key: str, value: Any) -> tuple[tuple[float, float], ...]:
    if not isinstance(value, (list, tuple)):
        fail(key, f"must be a list of [x, y] pairs, got {value!r}")
    return tuple(as_point(f"{key}[{i}]", p) for i, p in enumerate(value))


def choice(key: str, value: Any, choices: tuple[str, ...]) -> str:
    v = as_string(key, value)
    if v not in choices:
        hint = difflib.get_close_matches(v, choices, n=1)
        extra = f" (did you mean '{hint[0]}'?)" if hint else ""
        fail(key, f"must be one of {', '.join(choices)}; got '{v}'{extra}")
    return v


def as_table(key: str, value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        fail(key, f"must be a table, got {type(value).__name__} {value!r}")
    return value


def known_keys(key: str, table: Mapping[str, Any], allowed: tuple[str, ...]) -> None:
    for k in table:
        if k not in allowed:
            hint = difflib.get_close_matches(str(k), allowed, n=1)
            extra = f" (did you mean '{hint[0]}'?)" if hint else ""
            where = f"{key}.{k}" if key else str(k)
            fail(where, f"unknown key{extra}; known keys here: {', '.join(allowed)}")


def field_names(cls) -> tuple[str, ...]:
    return tuple(f.name for f in dataclasses.fields(cls))
