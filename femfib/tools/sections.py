"""Plane sections of a 3D frame: the triangles in which an axis-aligned plane cuts the tetrahedra,
with the fields carried over, so that a 3D run is drawn by the same 2D map code as a planar one.

A frame is the dict the pictures use (``points`` (n, 3), ``cells`` [(kind, connectivity)] with
kind "tetra" or "tetra10" — only the four corners are used —, ``point_data``, ``cell_data``,
``fibers`` as (k, 3) polylines). :func:`section` returns the same dict in the plane's own two
coordinates: every tetrahedron the plane crosses gives one triangle or two (a quadrilateral cut),
point fields interpolated linearly along the cut edges (exact for the corner values), cell fields
(the bound myosin's cell values) copied to the triangles of their tetrahedron. Cut points are shared
between neighbouring tetrahedra (one per mesh edge), so the section is a conforming triangulation
whose edges used once are the outline of the cut.
"""

from __future__ import annotations

import numpy as np

__all__ = ["section", "AXES"]

#: the plane ``x[axis] = value`` is drawn in the two other coordinates, in this order
AXES = {0: (1, 2), 1: (0, 2), 2: (0, 1)}
_EDGES = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]


def _cut_polygons(d: np.ndarray) -> list[tuple[np.ndarray, list[tuple[int, int]]]]:
    """For signed distances d (n_tets, 4): per crossing pattern, the tets and their cut edges in order
    around the polygon (a triangle: 3 edges, a quadrilateral: 4)."""
    above = d > 0
    out = []
    for pattern in range(1, 15):  # 0 and 15: all on one side
        bits = np.array([(pattern >> k) & 1 for k in range(4)], bool)
        tets = np.flatnonzero((above == bits).all(axis=1))
        if not len(tets):
            continue
        edges = [e for e in _EDGES if bits[e[0]] != bits[e[1]]]
        if len(edges) == 4:  # order them around the quadrilateral: consecutive edges share a vertex
            ordered = [edges.pop(0)]
            while edges:
                k = next(i for i, e in enumerate(edges) if set(e) & set(ordered[-1]))
                ordered.append(edges.pop(k))
            edges = ordered
        out.append((tets, edges))
    return out


def section(frame: dict, axis: int, value: float, stretch: float = 1.0) -> dict:
    """The frame cut by the plane ``x[axis] = value``, in the coordinates AXES[axis] (the second
    one, and the velocity's component along it, multiplied by `stretch`: a thin cell's vertical
    section drawn taller). Fibers: the (x, y) polylines for a horizontal plane (axis 2), else the
    points where they cross the plane."""
    pts = np.asarray(frame["points"], float)
    kind, conn = frame["cells"][0]
    if not str(kind).startswith("tetra"):
        raise ValueError(f"a section needs a tetrahedral frame, got cells of kind '{kind}'")
    tets = np.asarray(conn)[:, :4]
    # nudge the plane off vertices lying on it (a face in the plane would cut nothing)
    span = np.ptp(pts[:, axis]) or 1.0
    d = pts[tets, axis] - value
    d = np.where(np.abs(d) < 1e-9 * span, 1e-9 * span, d)
    a, b = AXES[axis]
    edge_point: dict[tuple[int, int], int] = {}
    ends, weights, tris, owner = [], [], [], []

    def cut(i: int, j: int, di: float, dj: float) -> int:
        key = (i, j) if i < j else (j, i)
        if key not in edge_point:
            edge_point[key] = len(ends)
            s = di / (di - dj)
            ends.append((i, j))
            weights.append(s)
        return edge_point[key]

    for cells, edges in _cut_polygons(d):
        for c in cells:
            poly = [cut(tets[c, p], tets[c, q], d[c, p], d[c, q]) for p, q in edges]
            tris.append(poly[:3])
            owner.append(c)
            if len(poly) == 4:
                tris.append([poly[0], poly[2], poly[3]])
                owner.append(c)
    if not tris:
        raise ValueError(f"the plane x[{axis}] = {value:g} does not cut the mesh")
    ends_a = np.asarray(ends)
    s = np.asarray(weights)[:, None]
    lerp = lambda v: (
        (1 - s) * np.asarray(v)[ends_a[:, 0]].reshape(len(s), -1) + s * np.asarray(v)[ends_a[:, 1]].reshape(len(s), -1)
    )
    xyz = lerp(pts)
    points = np.column_stack([xyz[:, a], stretch * xyz[:, b]])
    point_data = {}
    for k, v in frame.get("point_data", {}).items():
        v = np.asarray(v)
        if v.ndim == 2 and v.shape[1] == 3:  # a vector: its in-plane components
            w = lerp(v)
            point_data[k] = np.column_stack([w[:, a], stretch * w[:, b]])
        else:
            point_data[k] = lerp(v).ravel()
    owner_a = np.asarray(owner)
    cell_data = {k: [np.asarray(v[0])[owner_a]] for k, v in frame.get("cell_data", {}).items()}
    fibers = []
    for X in frame.get("fibers", []):
        X = np.asarray(X, float)
        if axis == 2:
            fibers.append(X[:, [a, b]] * [1.0, stretch])
            continue
        dx = X[:, axis] - value
        k = np.flatnonzero(np.sign(dx[:-1]) != np.sign(dx[1:]))
        t = dx[k] / (dx[k] - dx[k + 1])
        P = X[k] + t[:, None] * (X[k + 1] - X[k])
        fibers.append(np.column_stack([P[:, a], stretch * P[:, b]]) if len(P) else np.empty((0, 2)))
    return {
        **frame,
        "points": points,
        "cells": [("triangle", np.asarray(tris))],
        "point_data": point_data,
        "cell_data": cell_data,
        "fibers": fibers,
    }
