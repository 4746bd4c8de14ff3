"""Restart data that is data: ``restart.npz``, read without running code.

What `femfib restart` continues from — the time loop's :class:`~femfib.stepping.stepper.Snapshot`
(the state, the coupler's stored state, the step control), the recorder's rows and frames, the
frame count — is one NumPy ``.npz`` written atomically and read with ``np.load(...,
allow_pickle=False)``. Its members:

``meta``
    JSON text (UTF-8 bytes as a uint8 array): ``{"format": 1, "femfib": version, "data": tree}``.
``scene``
    the resolved scene, TOML text (UTF-8 bytes as a uint8 array), as ``scene.toml`` holds it.
every other member
    an array of the tree, named after where it sits (``resume.snapshot.state.u``).

The tree of ``restart.npz`` is the resume data: ``snapshot`` (the Snapshot), ``rows`` (series.csv's
rows so far), ``fiber_frames`` and ``fiber_times`` (each fiber's saved node positions and their
times), ``outlines`` (a free outline's vertices per frame, packed as outline.npz packs them),
``frame``, ``pvd`` (the frames written so far) and ``wall_time``. :func:`save_data` and
:func:`load_data` write and read any such tree the same way (a study's results).

The tree is JSON; what JSON has no word for is an object with one key that starts with ``$``:
``{"$array": member}``, ``{"$numpy": [dtype, value]}`` (a NumPy scalar), ``{"$tuple": [...]}``,
``{"$set": [...]}``, ``{"$dict": [[key, value], ...]}`` (keys other than strings),
``{"$sparse": {...}}`` (a CSR/CSC matrix as its three arrays), ``{"$mesh": {...}}`` (a skfem mesh
as its vertices and elements), ``{"$fiber": {"index": i, "replace": {...}}}`` (a fiber's constants:
the scene's ``fiber[i]``, with the name and ``closed`` a piece of it took), ``{"$dataclass": [name,
fields]}`` (State, Snapshot, FiberState: their fields, found by introspection) and ``{"$coupler":
{"kind": name, "state": tree}}`` (the coupler, rebuilt from the scene and given its state,
:class:`femfib.coupling.base.DataState`). Reading builds nothing but these: no class is looked up by
a name the file gives beyond those listed here and skfem's mesh types.

A value the format cannot carry is refused when it is written (:class:`RestartDataError`, naming
where it sits), so a field added to State, Snapshot or FiberState either round-trips or fails loudly.
"""

from __future__ import annotations

import dataclasses
import io
import json
import re
import tomllib
from pathlib import Path

import numpy as np
import scipy.sparse as sp

from femfib.coupling import coupler_kind, coupler_state, load_coupler_state
from femfib.fibers.state import FiberState
from femfib.io.files import atomic_write, npz_bytes, package_versions
from femfib.model import load_scene
from femfib.scene.data import Fiber, Scene
from femfib.stepping.stepper import Snapshot, State, scene_coupler

__all__ = [
    "RESTART_FORMAT",
    "RestartDataError",
    "FormatError",
    "restart_members",
    "restart_bytes",
    "read_restart",
    "data_bytes",
    "read_data",
    "save_data",
    "load_data",
    "to_data",
    "from_data",
]

#: the version of the restart file's layout; a file of another format is refused
RESTART_FORMAT = 1

#: the dataclasses the tree may hold, by the name it gives them
DATACLASSES = {cls.__name__: cls for cls in (State, Snapshot, FiberState)}

#: sparse matrix classes the tree may hold (their data, indices and indptr)
SPARSE = {cls.__name__: cls for cls in (sp.csr_matrix, sp.csc_matrix, sp.csr_array, sp.csc_array)}

#: array element kinds a member may have (bool, integers, floats, complex, text): never objects
ARRAY_KINDS = "biufcUS"

#: the skfem mesh fields carried (the others must keep their defaults)
MESH_FIELDS = ("doflocs", "t", "_boundaries", "_subdomains")


class RestartDataError(TypeError):
    """A value the restart format cannot carry (raised when writing, naming where it sits)."""


def _same(a, b) -> bool:
    """Equal as scene data (arrays element by element; nested tuples and lists too)."""
    if a is b:
        return True
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        return isinstance(a, np.ndarray) and isinstance(b, np.ndarray) and np.array_equal(a, b)
    if isinstance(a, (tuple, list)) and isinstance(b, (tuple, list)):
        return type(a) is type(b) and len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b))
    try:
        return bool(a == b)
    except Exception:  # noqa: BLE001 — values that do not compare are not the same
        return False


def _member_name(path: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.:\-\[\]]", "_", path) or "value"


class _Writer:
    """The tree of a value, its arrays collected as members (each array object once)."""

    def __init__(self, scene: Scene | None):
        self.scene = scene
        self.arrays: dict[str, np.ndarray] = {}
        self._seen: dict[int, tuple[np.ndarray, str]] = {}  # id → (the array, kept alive; its member)

    def array(self, a: np.ndarray, path: str) -> dict:
        if a.dtype.kind not in ARRAY_KINDS or a.dtype.fields is not None:
            raise RestartDataError(f"{path}: an array of {a.dtype}, which restart data does not carry")
        seen = self._seen.get(id(a))
        if seen is not None:
            return {"$array": seen[1]}
        name = base = _member_name(path)
        k = 1
        while name in self.arrays or name in TEXT_MEMBERS:
            name, k = f"{base}~{k}", k + 1
        self.arrays[name] = a
        self._seen[id(a)] = (a, name)
        return {"$array": name}

    def value(self, v, path: str):
        if v is None or type(v) in (bool, str):
            return v
        if isinstance(v, np.generic):
            if v.dtype.kind not in "biuf" or v.dtype.itemsize > 8:
                raise RestartDataError(f"{path}: a NumPy {v.dtype} scalar, which restart data does not carry")
            return {"$numpy": [v.dtype.name, v.item()]}
        if type(v) in (int, float):
            return v
        if type(v) is np.ndarray:  # (a subclass, np.matrix say, would come back as another type)
            return self.array(v, path)
        if type(v) is list:
            return [self.value(x, f"{path}[{i}]") for i, x in enumerate(v)]
        if type(v) is tuple:
            return {"$tuple": [self.value(x, f"{path}[{i}]") for i, x in enumerate(v)]}
        if type(v) in (set, frozenset):
            items = sorted(v) if all(type(x) in (int, float, str) for x in v) else list(v)
            return {"$set": [self.value(x, f"{path}{{}}") for x in items]}
        if type(v) is dict:
            if all(type(k) is str and not k.startswith("$") for k in v):
                return {k: self.value(x, f"{path}.{k}") for k, x in v.items()}
            return {"$dict": [[self.value(k, f"{path}.key"), self.value(x, f"{path}[{k!r}]")] for k, x in v.items()]}
        if sp.issparse(v):
            return self.sparse(v, path)
        if isinstance(v, Fiber):
            return self.fiber(v, path)
        if type(v).__name__ in DATACLASSES and type(v) is DATACLASSES[type(v).__name__]:
            fields = {f.name: self.value(getattr(v, f.name), f"{path}.{f.name}") for f in dataclasses.fields(v)}
            return {"$dataclass": [type(v).__name__, fields]}
        if _is_mesh(v):
            return self.mesh(v, path)
        kind = coupler_kind(v)
        if kind is not None:
            return {"$coupler": {"kind": kind, "state": self.value(coupler_state(v), f"{path}.state")}}
        raise RestartDataError(
            f"{path}: a {type(v).__module__}.{type(v).__qualname__}, which restart data does not carry "
            "(arrays, numbers, strings, None, tuples, lists, sets and dicts of those, sparse matrices, "
            "fiber states, skfem meshes)"
        )

    def sparse(self, v, path: str) -> dict:
        name = type(v).__name__
        if name not in SPARSE:
            raise RestartDataError(f"{path}: a sparse {name}, which restart data does not carry (CSR or CSC)")
        return {
            "$sparse": {
                "class": name,
                "shape": list(v.shape),
                **{k: self.array(getattr(v, k), f"{path}.{k}") for k in ("data", "indices", "indptr")},
            }
        }

    def fiber(self, v: Fiber, path: str) -> dict:
        """A fiber's constants: the scene's fiber[i] itself, or a piece's (its name and closed replaced)."""
        names = [f.name for f in dataclasses.fields(Fiber)]
        fibers = self.scene.fibers if self.scene is not None else ()
        for i, sf in enumerate(fibers):
            if v is sf:
                return {"$fiber": {"index": i, "replace": {}}}
        for i, sf in enumerate(fibers):
            diff = {k: getattr(v, k) for k in names if not _same(getattr(v, k), getattr(sf, k))}
            if set(diff) <= {"name", "closed"}:
                return {"$fiber": {"index": i, "replace": self.value(diff, f"{path}.replace")}}
        raise RestartDataError(
            f"{path}: the constants of fiber '{v.name}' are not those of a scene fiber or a piece of one"
        )

    def mesh(self, v, path: str) -> dict:
        for f in dataclasses.fields(v):
            if f.name in MESH_FIELDS or f.name == "sort_t":
                continue
            if not _same(getattr(v, f.name), getattr(type(v), f.name, f.default)):
                raise RestartDataError(f"{path}.{f.name}: a mesh with a {f.name} other than its type's default")
        return {
            "$mesh": {
                "class": type(v).__name__,
                **{k.lstrip("_"): self.value(getattr(v, k), f"{path}.{k.lstrip('_')}") for k in MESH_FIELDS},
            }
        }


def _is_mesh(v) -> bool:
    import skfem

    return isinstance(v, skfem.Mesh) and dataclasses.is_dataclass(v)


class _Reader:
    """The value of a tree: data and the few types named in the module docstring, nothing else."""

    def __init__(self, arrays: dict, scene: Scene | None):
        self.arrays, self.scene = arrays, scene

    def _scene(self, path) -> Scene:
        if self.scene is None:
            raise ValueError(f"{path}: a value that needs the run's scene, in data without one")
        return self.scene

    def value(self, node, path: str):
        if node is None or type(node) in (bool, int, float, str):
            return node
        if type(node) is list:
            return [self.value(x, f"{path}[{i}]") for i, x in enumerate(node)]
        if type(node) is not dict:
            raise ValueError(f"{path}: not a value of the restart format")
        if len(node) == 1 and next(iter(node)).startswith("$"):
            tag, body = next(iter(node.items()))
            read = getattr(self, "tag_" + tag[1:], None)
            if read is None:
                raise ValueError(f"{path}: unknown tag {tag}")
            return read(body, path)
        return {k: self.value(x, f"{path}.{k}") for k, x in node.items()}

    def tag_array(self, name, path):
        if name not in self.arrays:
            raise ValueError(f"{path}: member '{name}' missing")
        return self.arrays[name]

    def tag_numpy(self, body, path):
        dtype, value = body
        dt = np.dtype(str(dtype))
        if dt.kind not in "biuf":
            raise ValueError(f"{path}: a NumPy scalar of {dt}")
        return dt.type(value)

    def tag_tuple(self, items, path):
        return tuple(self.value(x, f"{path}[{i}]") for i, x in enumerate(items))

    def tag_set(self, items, path):
        return {self.value(x, f"{path}{{}}") for x in items}

    def tag_dict(self, pairs, path):
        return {self.value(k, f"{path}.key"): self.value(x, f"{path}[{k!r}]") for k, x in pairs}

    def tag_sparse(self, body, path):
        cls = SPARSE[body["class"]]
        parts = [self.value(body[k], f"{path}.{k}") for k in ("data", "indices", "indptr")]
        return cls(tuple(parts), shape=tuple(int(n) for n in body["shape"]))

    def tag_fiber(self, body, path):
        base = self._scene(path).fibers[int(body["index"])]
        replace = self.value(body["replace"], f"{path}.replace")
        if not set(replace) <= {"name", "closed"}:
            raise ValueError(f"{path}: a piece's constants replace only its name and closed")
        return dataclasses.replace(base, **replace) if replace else base

    def tag_dataclass(self, body, path):
        name, fields = body
        cls = DATACLASSES[name]
        known = {f.name: f for f in dataclasses.fields(cls)}
        unknown = set(fields) - set(known)
        if unknown:
            raise ValueError(f"{path}: {name} has no field {', '.join(sorted(unknown))} (written by another femfib?)")
        values = {k: self.value(x, f"{path}.{k}") for k, x in fields.items()}
        obj = cls(**{k: v for k, v in values.items() if known[k].init})
        for k, v in values.items():
            if not known[k].init:
                object.__setattr__(obj, k, v)
        return obj

    def tag_mesh(self, body, path):
        import skfem

        cls = getattr(skfem, str(body["class"]), None)
        if not (isinstance(cls, type) and issubclass(cls, skfem.Mesh)):
            raise ValueError(f"{path}: not a skfem mesh type: {body['class']}")
        parts = {k: self.value(body[k.lstrip("_")], f"{path}.{k.lstrip('_')}") for k in MESH_FIELDS}
        return cls(parts.pop("doflocs"), parts.pop("t"), sort_t=False, **parts)

    def tag_coupler(self, body, path):
        scheme = scene_coupler(self._scene(path))
        kind = coupler_kind(scheme)
        if body["kind"] != kind:
            raise ValueError(f"{path}: the coupling saved ({body['kind']}) is not the one the scene builds ({kind})")
        if body["state"] is not None:
            load_coupler_state(scheme, self.value(body["state"], f"{path}.state"))
        return scheme


def to_data(value, scene: Scene | None = None, root: str = "data") -> tuple[object, dict[str, np.ndarray]]:
    """(the JSON-able tree of `value`, its arrays by member name); RestartDataError names a value it cannot carry."""
    w = _Writer(scene)
    return w.value(value, root), w.arrays


def from_data(tree, arrays: dict, scene: Scene | None = None, root: str = "data"):
    """The value of a tree :func:`to_data` made (ValueError, KeyError, TypeError on a damaged one)."""
    return _Reader(arrays, scene).value(tree, root)


def _text(s: str) -> np.ndarray:
    return np.frombuffer(s.encode(), dtype=np.uint8)


#: members holding text beside the tree's arrays
TEXT_MEMBERS = ("meta", "scene")


def _members(tree, arrays: dict, **texts: str) -> dict[str, np.ndarray]:
    """The .npz members: meta (the tree as JSON), the texts, the arrays."""
    meta = {"format": RESTART_FORMAT, "femfib": package_versions().get("femfib"), "data": tree}
    text = json.dumps(meta, allow_nan=True, separators=(",", ":"))
    return {"meta": _text(text), **{k: _text(v) for k, v in texts.items()}, **arrays}


def _pack(tree, arrays: dict, **texts: str) -> bytes:
    return npz_bytes(**_members(tree, arrays, **texts))


class FormatError(ValueError):
    """A restart file of another format version."""


def _unpack(source) -> tuple[dict, dict]:
    """(meta, the other members) of an .npz :func:`_pack` wrote (a path or its bytes), read as data;
    its format checked."""
    if isinstance(source, bytes):
        head, source = source[:4], io.BytesIO(source)
    else:
        with open(source, "rb") as fh:
            head = fh.read(4)
    if head != b"PK\x03\x04":  # (np.load would take anything else for a pickle, and refuse it)
        raise ValueError("not an .npz (zip) file")
    with np.load(source, allow_pickle=False) as z:
        arrays = {k: z[k] for k in z.files}
    if "meta" not in arrays:
        raise ValueError("member 'meta' missing")
    meta = json.loads(arrays.pop("meta").tobytes().decode())
    if type(meta) is not dict or "format" not in meta or "data" not in meta:
        raise ValueError("no format number and data")
    if meta["format"] != RESTART_FORMAT:
        raise FormatError(f"format {meta['format']!r}, written by femfib {meta.get('femfib', '?')}")
    return meta, arrays


def restart_members(resume: dict, scene: Scene, scene_toml: str) -> dict[str, np.ndarray]:
    """The members of ``restart.npz`` for `resume` (the output folder's resume data) of a run of
    `scene`, whose resolved TOML text is `scene_toml`: every array an own copy, so that the run may go
    on (and change the coupler's store in place) while another thread writes them."""
    tree, arrays = to_data(resume, scene, "resume")
    return _members(tree, {k: np.array(a, copy=True) for k, a in arrays.items()}, scene=scene_toml)


def restart_bytes(resume: dict, scene: Scene, scene_toml: str) -> bytes:
    """The bytes of ``restart.npz`` (:func:`restart_members` as one .npz)."""
    return npz_bytes(**restart_members(resume, scene, scene_toml))


def read_restart(source) -> tuple[Scene, dict]:
    """(the scene, the resume data) of a ``restart.npz`` (a path or its bytes).

    Raises :class:`FormatError` for another format, :class:`~femfib.scene.SceneError` for a scene
    this femfib refuses, and ValueError (or whatever a damaged zip raises) for a damaged file."""
    meta, arrays = _unpack(source)
    if "scene" not in arrays:
        raise ValueError("member 'scene' missing")
    scene = load_scene(tomllib.loads(arrays.pop("scene").tobytes().decode()))
    resume = from_data(meta["data"], arrays, scene, "resume")
    if type(resume) is not dict:
        raise ValueError("the resume data is not a table")
    return scene, resume


def data_bytes(value) -> bytes:
    """The bytes of an .npz holding a tree of data (what :func:`to_data` carries, without fibers or
    couplers): :func:`read_data` reads them back without running code."""
    return _pack(*to_data(value))


def read_data(source):
    """The tree of an .npz :func:`data_bytes` made (a path or the bytes), read as data."""
    meta, arrays = _unpack(source)
    return from_data(meta["data"], arrays)


def save_data(path, value) -> None:
    """:func:`data_bytes` written to `path` atomically (a study's results, say)."""
    atomic_write(Path(path), data_bytes(value))


def load_data(path):
    """The tree :func:`save_data` wrote."""
    return read_data(path)
