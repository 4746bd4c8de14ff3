"""``femfib trace``: an actin image's traced fibers as ``[[fiber]]`` tables, or with a mask a whole scene.

The fibers are traced in pixels (:func:`femfib.geometry.trace.trace_fibers`) and mapped to scene
coordinates as a ``domain.shape = "mask"`` domain maps pixels: pixel (r, c) of an H-row image is
centred at (x0 + s(c + ½), y0 + s(H − r − ½)) (:func:`femfib.geometry.mask.pixel_centres`), so the
fibers and a mask traced with the same pixel size and origin line up.

With a mask (the same size as the image): the scene's domain is the mask (``shape = "mask"``), fibers
are traced inside it only, and each fiber keeps its points at least ``MARGIN_PIXELS`` inside the
meshed outline (a fiber that leaves the cell is split where it does); the scene has a network with
its default viscosities and an FEM solver with a mesh size of a thirtieth of the cell.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from femfib.geometry.mask import pixel_centres, read_mask_image, trace_mask
from femfib.geometry.trace import FiberTrace, trace_fibers
from femfib.scene.data import Domain

__all__ = ["TracedImage", "trace_image", "MARGIN_PIXELS"]

#: traced fibers keep this many pixels inside a mask's meshed outline
MARGIN_PIXELS = 1.0


@dataclass(frozen=True, eq=False)
class TracedImage:
    """A traced image: the scene data to write, the trace in pixels, the fibers in scene
    coordinates (name → (n, 2)), the image, its extent (x_min, x_max, y_min, y_max) and, with a
    mask, the meshed outline (scene coordinates)."""

    data: dict
    trace: FiberTrace
    fibers: dict
    image: np.ndarray
    extent: tuple
    outline: np.ndarray | None = None


def _length(P: np.ndarray, closed: bool = False) -> float:
    Q = np.vstack([P, P[:1]]) if closed else P
    return float(np.sum(np.linalg.norm(np.diff(Q, axis=0), axis=1)))


def _inside_runs(P: np.ndarray, keep: np.ndarray) -> list[np.ndarray]:
    """The stretches of P where keep is true, each of at least two points."""
    runs, start = [], None
    for i, k in enumerate(np.append(keep, False)):
        if k and start is None:
            start = i
        elif not k and start is not None:
            if i - start >= 2:
                runs.append(P[start:i])
            start = None
    return runs


def trace_image(
    image: str | os.PathLike,
    pixel_size: float,
    origin=(0.0, 0.0),
    min_length: float | None = None,
    mask: str | os.PathLike | None = None,
    scene_dir: str | os.PathLike | None = None,
    width: float = 3.0,
    threshold: float = 1.0,
    filter: str = "sato",
    spacing: float = 2.0,
) -> TracedImage:
    """Trace `image` (PNG or TIFF) and make the scene data: ``fiber`` tables (``name``, ``points``,
    longest first), with `mask` also the mask ``domain``, a ``network`` and a ``solver``.

    pixel_size, origin: the mapping to scene coordinates; min_length: the shortest fiber kept, in
    scene units (default: 10 pixels); scene_dir: the folder of the scene file, which the mask's path
    is written relative to; width, threshold, filter, spacing: :func:`trace_fibers`'s (pixels).
    """
    from femfib.geometry.curves import inside_polygon
    from femfib.geometry.outline import boundary_curve

    s, x0, y0 = float(pixel_size), float(origin[0]), float(origin[1])
    img = read_mask_image(image, key=None, what="image file")
    H, W = img.shape
    extent = (x0, x0 + s * W, y0, y0 + s * H)
    min_px = 10.0 if min_length is None else float(min_length) / s
    data: dict = {}
    keep_px, outline = None, None
    if mask is not None:
        domain = Domain(shape="mask", file=str(Path(mask).resolve()), pixel_size=s, origin=(x0, y0))
        m = read_mask_image(domain.file, key=None, what="mask file")
        if m.shape != img.shape:
            raise ValueError(
                f"the mask '{mask}' is {m.shape[1]}×{m.shape[0]} pixels, the image {W}×{H}: give a mask of the image"
            )
        t = trace_mask(domain)  # warns of several regions, holes, the border
        outline = boundary_curve(domain, 4.0 * s)
        rr, cc = np.mgrid[0:H, 0:W]
        centres = pixel_centres(np.column_stack([rr.ravel(), cc.ravel()]), H, s, (x0, y0))
        n = len(outline)
        edges = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
        keep_px = inside_polygon(centres, outline, edges).reshape(H, W)
        rel = os.path.relpath(domain.file, Path(scene_dir).resolve()) if scene_dir is not None else domain.file
        data["name"] = Path(image).stem
        data["domain"] = {"shape": "mask", "file": rel, "pixel_size": s, "origin": [x0, y0]}
        data["network"] = {"mu": 0.6, "lam": 0.4, "zeta": 1.0}
        size = max(float(np.ptp(t.outline[:, 0])), float(np.ptp(t.outline[:, 1])))
        data["solver"] = {"method": "fem", "mesh_size": float(f"{size / 30:.3g}")}
    tr = trace_fibers(
        img, width=width, min_length=min_px, mask=keep_px, threshold=threshold, filter=filter, spacing=spacing
    )
    fibers: dict[str, np.ndarray] = {}
    pieces: list[tuple[np.ndarray, bool]] = []
    if outline is not None:
        from scipy.spatial import cKDTree

        n = len(outline)
        edges = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
        near = cKDTree(outline)
    for f in tr.fibers:
        xy = pixel_centres(f.points, H, s, (x0, y0))
        if outline is None:
            pieces.append((xy, f.closed))
            continue
        inside = inside_polygon(xy, outline, edges) & (near.query(xy)[0] > MARGIN_PIXELS * s)
        if inside.all():
            pieces.append((xy, f.closed))
        else:
            pieces += [(p, False) for p in _inside_runs(xy, inside) if _length(p) >= min_px * s]
    pieces.sort(key=lambda pc: -_length(pc[0], pc[1]))
    tables = []
    for i, (p, closed) in enumerate(pieces):
        name = f"fiber{i}"
        fibers[name] = p
        table = {"name": name, "points": [[float(f"{v:.6g}") for v in q] for q in p]}
        if closed:
            table["closed"] = True
        tables.append(table)
    if tables:
        data["fiber"] = tables
    return TracedImage(data=data, trace=tr, fibers=fibers, image=img, extent=extent, outline=outline)
