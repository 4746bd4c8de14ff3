"""The scene: the validated, frozen description of one simulation (the bottom of the house).

Holds: the declaration of every scene key, its type, bounds, default and description
(:mod:`~femfib.scene.schema`, pydantic models, also the JSON Schema of a scene file:
:func:`json_schema`), the scene's dataclasses built on it (:mod:`~femfib.scene.data`), the scene
error (:mod:`~femfib.scene.checks`), reading TOML files and dicts (:mod:`~femfib.scene.parse`),
writing scenes back (:mod:`~femfib.scene.toml`), quantities with units and the ``[units]`` table
(:mod:`~femfib.scene.units`) and the built-in scenes (:mod:`~femfib.scene.library`).

May import: nothing else of femfib. A scene is plain data; what needs geometry (fibers along the
outline, mask traces) is resolved a layer above, by :func:`femfib.geometry.resolve_scene`, and
:func:`femfib.load_scene` does both.
"""

from femfib.scene.checks import SceneError
from femfib.scene.data import (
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
    density,
)
from femfib.scene.library import BUILTIN_FOLDER, builtin_scenes
from femfib.scene.parse import parse_scene
from femfib.scene.schema import json_schema
from femfib.scene.toml import scene_to_dict, to_toml

__all__ = [
    "Ablation",
    "Adaptive",
    "Adhesion",
    "BoundaryPath",
    "Domain",
    "Event",
    "Fiber",
    "Myosin",
    "Network",
    "Scene",
    "SceneError",
    "Solver",
    "Spot",
    "Time",
    "density",
    "BUILTIN_FOLDER",
    "builtin_scenes",
    "parse_scene",
    "json_schema",
    "scene_to_dict",
    "to_toml",
]
