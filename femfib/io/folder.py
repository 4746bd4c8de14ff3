"""An output folder read back (the writer is :mod:`femfib.io.output`): its series, its saved frames
(the VTU files fields.pvd lists), its resolved scene, its fibers and a free outline's first shape,
as the pictures and users' scripts read them. Readers only: nothing here writes."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = [
    "read_series",
    "frames",
    "read_frame",
    "read_scene",
    "fiber_polylines",
    "fiber_names_at",
    "linear_cells",
    "initial_outline",
]


def read_series(folder: Path) -> dict[str, np.ndarray]:
    """series.csv of an output folder as arrays (an incomplete last line, left by a kill, is dropped)."""
    with open(Path(folder) / "series.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    head, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]

    def num(x):
        try:
            return float(x)
        except ValueError:
            return np.nan

    return {k: np.array([num(r[i]) for r in body]) for i, k in enumerate(head)}


def frames(folder: Path) -> list[tuple[float, str | None, str | None]]:
    """(time, fields VTU, fibers VTU) of every saved frame listed in fields.pvd."""
    import xml.etree.ElementTree as ET

    folder = Path(folder)
    if not (folder / "fields.pvd").exists():
        return []
    by_t: dict[float, list] = {}
    for ds in ET.parse(folder / "fields.pvd").getroot().iter("DataSet"):
        t = float(ds.get("timestep"))
        slot = by_t.setdefault(t, [None, None])
        slot[0 if ds.get("part") == "0" else 1] = ds.get("file")
    return [(t, a, b) for t, (a, b) in sorted(by_t.items())]


def linear_cells(kind: str, conn: np.ndarray, cell_data: dict):
    """Quadratic triangles ("triangle6") as 4 linear triangles each, cell data repeated to match."""
    if kind != "triangle6":
        return kind, conn, cell_data
    c = conn
    tris = np.vstack([c[:, [0, 3, 5]], c[:, [3, 1, 4]], c[:, [5, 4, 2]], c[:, [3, 4, 5]]])
    return "triangle", tris, {k: [np.tile(np.asarray(v[0]), 4)] for k, v in cell_data.items()}


def fiber_polylines(path) -> list[np.ndarray]:
    """The fibers of a fibers_*.vtu frame as polylines, one per fiber id: (n, 2), or (n, 3) for the
    fibers of a 3D run (VTU points always have three coordinates; a planar run's z are 0)."""
    import meshio

    fm = meshio.read(path)
    ids = fm.cell_data["fiber"][0]
    lines = fm.cells[0].data
    dim = 3 if np.any(fm.points[:, 2] != 0) else 2
    out = []
    for i in np.unique(ids):
        seg = lines[ids == i]
        out.append(fm.points[np.concatenate([seg[:, 0], seg[-1:, 1]]), :dim])
    return out


def read_frame(folder: Path, index: int = -1):
    """(time, points, [(kind, cells)], point_data, cell_data, [fiber polylines]) of one saved frame."""
    import meshio

    folder = Path(folder)
    fr = frames(folder)
    if not fr:
        raise FileNotFoundError(f"'{folder}' has no saved frames (fields.pvd)")
    if not -len(fr) <= index < len(fr):
        raise IndexError(f"'{folder}' has no frame {index}: it saved {len(fr)} frames (0 to {len(fr) - 1})")
    t, fields, fibers = fr[index]
    fiber_xy = fiber_polylines(folder / fibers) if fibers else []
    if fields is None:
        return t, None, None, {}, {}, fiber_xy
    m = meshio.read(folder / fields)
    kind, conn, cdata = linear_cells(m.cells[0].type, m.cells[0].data, dict(m.cell_data))
    return t, m.points, [(kind, conn)], dict(m.point_data), cdata, fiber_xy


def read_scene(folder: Path) -> dict:
    """The resolved scene of the run in `folder` (its scene.toml) as a dict; {} without one."""
    import tomllib

    p = Path(folder) / "scene.toml"
    return tomllib.loads(p.read_text()) if p.exists() else {}


def fiber_names_at(folder: Path, t: float, polylines) -> list[str | None]:
    """The names of a frame's fiber polylines: matched against fibers.npz at the frame's time."""
    path = Path(folder) / "fibers.npz"
    names: list[str | None] = [None] * len(polylines)
    if not path.exists():
        return names
    with np.load(path, allow_pickle=False) as z:
        cand = []
        for k in z.files:
            if k.endswith(":time"):
                continue
            times = z.get(f"{k}:time")
            if times is None:
                continue
            hit = np.flatnonzero(np.abs(np.asarray(times) - t) <= 1e-9 * max(1.0, abs(t)))
            if len(hit):
                cand.append((k, np.asarray(z[k][hit[-1]])))
    for i, X in enumerate(polylines):
        for k, Y in cand:
            if Y.shape[0] == X.shape[0] and np.allclose(Y[:, :2], X[:, :2], atol=1e-9):
                names[i] = k
                break
    return names


def initial_outline(folder: Path) -> np.ndarray | None:
    """A free outline's vertices (k, 2) at t = 0 (outline.npz), None for a fixed outline."""
    p = Path(folder) / "outline.npz"
    if not p.exists():
        return None
    with np.load(p, allow_pickle=False) as o:
        if len(o["offsets"]) > 1:
            return o["points"][o["offsets"][0] : o["offsets"][1]]
    return None
