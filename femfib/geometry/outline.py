"""The cell's outline as a curve: what fibers along the outline are made of.

- :func:`boundary_curve`: ∂Ω of any domain shape as a closed, counter-clockwise polyline (no
  repeated end point), densely sampled: rectangles and polygons keep their corners; disks and
  ellipses are sampled from their parametrisation; outlines (and traced masks) are the smooth
  closed spline through their points that gmsh meshes (``occ.addSpline``, evaluated by gmsh).
- :func:`offset_inward`: the curve moved a distance d along its inward normal. Each vertex moves
  to the intersection of its two adjacent segments' offset lines (a mitre join), so the offset of a
  convex corner stays a sharp corner at distance d from both sides (the exact distance-d level set)
  and a smooth curve moves by d along its normal.
- :func:`boundary_fiber`: the polyline of a fiber that follows ∂Ω counter-clockwise from the
  boundary point nearest `start` to the one nearest `end` (or the whole outline, closed) at
  distance `offset` inside Ω, checked: the offset curve must not cross itself, must stay inside Ω
  and must keep its distance d from every part of the outline (a cell narrower than 2d somewhere
  along the fiber cannot hold it).

Errors are :class:`femfib.scene.SceneError` naming the scene key (``fiber[i].boundary.offset``, ...).
"""

from __future__ import annotations

import math

import numpy as np

from femfib.geometry.curves import domain_points, first_crossing, inside_polygon, segment_intersection
from femfib.geometry.occ import GmshSession
from femfib.scene.checks import fail
from femfib.scene.data import Domain

__all__ = [
    "boundary_curve",
    "offset_inward",
    "boundary_fiber",
    "arc_length",
    "resample_closed",
    "signed_area",
    "project",
    "pin_problems",
    "DENSE_POINTS",
]

DENSE_POINTS = 1024  # vertices of the dense boundary polyline (about; corners are kept)


# ----------------------------------------------------------------------------- curves


def signed_area(P) -> float:
    """Signed area of the closed polyline P (> 0: counter-clockwise)."""
    P = np.asarray(P, float)
    x, y = P[:, 0], P[:, 1]
    return 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))


def _ccw(P: np.ndarray) -> np.ndarray:
    return P if signed_area(P) > 0 else P[::-1].copy()


def arc_length(P, closed: bool = True) -> np.ndarray:
    """Cumulative arc length at each vertex of P; closed: one more entry, the whole perimeter."""
    P = np.asarray(P, float)
    Q = np.vstack([P, P[:1]]) if closed else P
    return np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(Q, axis=0), axis=1))])


def resample_closed(P, n: int) -> np.ndarray:
    """n points equally spaced in arc length along the closed polyline P, starting at P[0]."""
    P = np.asarray(P, float)
    s = arc_length(P, closed=True)
    Q = np.vstack([P, P[:1]])
    t = np.linspace(0.0, s[-1], n, endpoint=False)
    return np.column_stack([np.interp(t, s, Q[:, 0]), np.interp(t, s, Q[:, 1])])


def _densify_polygon(P: np.ndarray, n_total: int) -> np.ndarray:
    """The closed polygon P with its edges split into equal pieces (about n_total vertices), corners kept."""
    seg = np.linalg.norm(np.roll(P, -1, axis=0) - P, axis=1)
    h = seg.sum() / n_total
    out = []
    for a, b, L in zip(P, np.roll(P, -1, axis=0), seg):
        k = max(1, int(math.ceil(L / h)))
        out.append(a + (np.arange(k)[:, None] / k) * (b - a))
    return np.concatenate(out)


def periodic_spline(points, n: int) -> np.ndarray:
    """n points equally spaced in arc length along the closed smooth curve through `points` that the
    mesh of an outline domain follows: gmsh's ``occ.addSpline`` through the points, first = last
    (evaluated with gmsh itself, so fiber and mesh see the same outline)."""

    P = np.asarray(points, float)
    if np.allclose(P[0], P[-1]):
        P = P[:-1]
    with GmshSession() as gmsh:
        occ = gmsh.model.occ
        tags = [occ.addPoint(x, y, 0.0) for x, y in P]
        curve = occ.addSpline(tags + [tags[0]])
        occ.synchronize()
        lo, hi = gmsh.model.getParametrizationBounds(1, curve)
        u = np.linspace(lo[0], hi[0], max(8 * n, 16 * len(P)), endpoint=False)
        fine = np.asarray(gmsh.model.getValue(1, curve, u)).reshape(-1, 3)[:, :2]
    return resample_closed(fine, n)


def boundary_curve(domain: Domain, mesh_size: float | None = None, n: int = DENSE_POINTS) -> np.ndarray:
    """∂Ω as a closed counter-clockwise polyline of about n vertices (no repeated end point).

    mesh_size: the spacing a mask's traced outline is resampled at (the mesh size); unused otherwise.
    """
    shape = domain.shape
    if shape == "rectangle":
        (x0, y0), (lx, ly) = domain.origin, domain.size
        P = np.array([(x0, y0), (x0 + lx, y0), (x0 + lx, y0 + ly), (x0, y0 + ly)])
        return _densify_polygon(P, n)
    if shape in ("disk", "ellipse"):
        t = np.linspace(0.0, 2 * math.pi, 8 * n, endpoint=False)
        if shape == "disk":
            a = b = float(domain.radius)
            angle = 0.0
        else:
            (a, b), angle = map(float, domain.semi_axes), float(domain.angle)
        c, s = math.cos(angle), math.sin(angle)
        x, y = a * np.cos(t), b * np.sin(t)
        fine = np.column_stack([domain.center[0] + c * x - s * y, domain.center[1] + s * x + c * y])
        return resample_closed(fine, n)
    if shape == "polygon":
        P, _ = domain_points(domain)
        return _densify_polygon(_ccw(P), n)
    if shape == "outline":
        P, _ = domain_points(domain)
        return periodic_spline(_ccw(P), n)
    if shape == "mask":
        from femfib.geometry.mask import outline_points

        P = outline_points(domain, mesh_size, warn=False)  # load_scene has warned
        return periodic_spline(_ccw(P), n)
    raise ValueError(f"no boundary curve for domain shape {shape!r}")  # pragma: no cover


def offset_inward(P, d: float) -> np.ndarray:
    """The closed counter-clockwise polyline P moved by d along its inward normal (mitre joins)."""
    P = np.asarray(P, float)
    T = np.roll(P, -1, axis=0) - P  # segment k: P[k] -> P[k+1]
    T /= np.linalg.norm(T, axis=1)[:, None]
    N = np.column_stack([-T[:, 1], T[:, 0]])  # left of the direction of travel: inward for CCW
    n_in, n_out = np.roll(N, 1, axis=0), N  # normals of the segments before and after each vertex
    denom = 1.0 + np.sum(n_in * n_out, axis=1)
    # a hairpin (denom → 0) has no mitre point: cap it, the checks below then report the offset
    denom = np.maximum(denom, 1e-3)
    return P + d * (n_in + n_out) / denom[:, None]


def project(P, q) -> tuple[int, float, float]:
    """The point of the closed polyline P nearest q: (segment index k, fraction t in [0, 1], distance)."""
    P = np.asarray(P, float)
    A, B = P, np.roll(P, -1, axis=0)
    D = B - A
    t = np.clip(np.sum((np.asarray(q, float) - A) * D, axis=1) / np.sum(D * D, axis=1), 0.0, 1.0)
    dist = np.linalg.norm(A + t[:, None] * D - q, axis=1)
    k = int(np.argmin(dist))
    return k, float(t[k]), float(dist[k])


def _distance_to_polyline(Q: np.ndarray, P: np.ndarray, k: int = 8) -> np.ndarray:
    """Distance from each point of Q to the closed polyline P (densely and about evenly sampled: the
    nearest point lies on a segment next to one of the k nearest vertices)."""
    from scipy.spatial import cKDTree

    k = min(k, len(P))
    _, near = cKDTree(P).query(Q, k=k)
    near = np.asarray(near).reshape(len(Q), k)
    seg = np.concatenate([near, (near - 1) % len(P)], axis=1)  # segments starting or ending at them
    A = P[seg]
    D = P[(seg + 1) % len(P)] - A
    q = np.asarray(Q, float)[:, None, :]
    t = np.clip(np.sum((q - A) * D, axis=2) / np.sum(D * D, axis=2), 0.0, 1.0)
    return np.min(np.linalg.norm(A + t[..., None] * D - q, axis=2), axis=1)


def pin_problems(pins, P, limit: float) -> list[tuple[str, str]]:
    """(key, reason) for each pin of a free outline farther than `limit` (a mesh cell) from the closed
    polyline P: a pin holds the outline's nearest vertex in place, so one set off the outline would
    drag that vertex to it (a notch, or a spike across the cell) instead of pinning it."""
    if not len(pins):
        return []
    Q = np.asarray(pins, float).reshape(-1, 2)
    dist = _distance_to_polyline(Q, np.asarray(P, float))
    return [
        (
            f"domain.pins[{i}]",
            f"({q[0]:g}, {q[1]:g}) is {d:.3g} from the outline, farther than a mesh cell (solver.mesh_size = "
            f"{limit:g}): a pin holds the outline where it touches it; put it on the outline",
        )
        for i, (q, d) in enumerate(zip(Q, dist))
        if d > limit
    ]


def _insert(P: np.ndarray, k: int, t: float) -> tuple[np.ndarray, int]:
    """P with the point at fraction t of segment k inserted as a vertex (or an existing vertex reused);
    returns the new polyline and the vertex index of that point."""
    n = len(P)
    a, b = P[k], P[(k + 1) % n]
    seg = float(np.linalg.norm(b - a))
    if t * seg <= 1e-9 * seg + 1e-15:
        return P, k
    if (1 - t) * seg <= 1e-9 * seg + 1e-15:
        return P, (k + 1) % n
    return np.insert(P, k + 1, a + t * (b - a), axis=0), k + 1


def boundary_fiber(
    domain: Domain, offset: float, start=None, end=None, *, mesh_size: float | None = None, key: str = "fiber.boundary"
) -> tuple[np.ndarray, bool]:
    """The initial polyline of a fiber along ∂Ω at distance `offset` inside: (points, closed).

    start, end: points (x, y); the fiber runs counter-clockwise from the boundary point nearest
    `start` to the one nearest `end`. Both None: the whole outline, a closed fiber. The returned
    polyline is dense (about DENSE_POINTS vertices along the whole outline); resample it to the
    fiber's nodes in arc length (:func:`femfib.fibers.state.resample_polyline`).
    """
    d = float(offset)
    if not (math.isfinite(d) and d > 0):
        fail(f"{key}.offset", f"must be > 0, got {offset!r}")
    P = boundary_curve(domain, mesh_size)
    perimeter = arc_length(P)[-1]
    closed = start is None and end is None
    if closed:
        idx = np.arange(len(P))
    else:
        if start is None or end is None:
            fail(
                f"{key}.{'from' if start is None else 'to'}",
                "give both from and to (a fiber along part of the outline), or neither (the whole outline)",
            )
        k0, t0, _ = project(P, start)
        s_start = arc_length(P)[k0] + t0 * np.linalg.norm(P[(k0 + 1) % len(P)] - P[k0])
        k1, t1, _ = project(P, end)
        s_end = arc_length(P)[k1] + t1 * np.linalg.norm(P[(k1 + 1) % len(P)] - P[k1])
        gap = abs(s_end - s_start)
        if min(gap, perimeter - gap) < 1e-3 * perimeter:
            fail(
                f"{key}.to",
                f"from {list(start)} and to {list(end)} are at the same boundary point "
                f"(s = {s_start:.4g} of the outline's {perimeter:.4g}): the fiber would have no "
                f"length; leave both out for a fiber along the whole outline",
            )
        # insert the later point first so the earlier index stays valid
        if (k0, t0) > (k1, t1):
            P, i0 = _insert(P, k0, t0)
            P, i1 = _insert(P, k1, t1)
        else:
            P, i1 = _insert(P, k1, t1)
            P, i0 = _insert(P, k0, t0)
        n = len(P)
        idx = np.arange(i0, i0 + ((i1 - i0) % n) + 1) % n
    Q_all = offset_inward(P, d)
    return _level_set_part(P, Q_all, idx, closed, d, perimeter, key), closed


def _level_set_part(
    P: np.ndarray, Q_all: np.ndarray, idx: np.ndarray, closed: bool, d: float, perimeter: float, key: str
) -> np.ndarray:
    """The vertices Q_all[idx] that lie on the distance-d level set of the outline P, checked.

    The mitre offset of a dense polyline overshoots at convex corners (and where the outline bends
    more tightly than radius d): vertices within the swallowtail come closer than d to the other
    side. Dropping them leaves the level set itself, with its sharp corner. What is left must be one
    simple curve at distance d from the whole outline: a chord between kept vertices that passes
    closer means the level set splits there (the cell is narrower than 2d).
    """

    k = f"{key}.offset"
    Q = Q_all[idx]
    dist = _distance_to_polyline(Q, P)
    keep = dist >= d * (1 - 1e-9)
    if keep.sum() < 2:
        fail(
            k,
            f"no part of the fiber fits at offset {d:g} from the outline (the cell is smaller than that); "
            f"use a smaller offset",
        )
    Q = Q[keep]
    if closed and signed_area(Q) <= 0:
        fail(k, f"an offset of {d:g} turns the outline inside out (the cell is smaller than that)")
    mids = 0.5 * (Q + (np.roll(Q, -1, axis=0) if closed else np.vstack([Q[1:], Q[-1:]])))
    mdist = _distance_to_polyline(mids, P)
    tol = 0.02 * d + 1e-3 * perimeter / DENSE_POINTS
    if np.min(mdist) < d - tol:
        j = int(np.argmin(mdist))
        x, y = mids[j]
        fail(
            k,
            f"the fiber at offset {d:g} from the outline would come within {mdist[j]:.3g} of it near "
            f"({x:.4g}, {y:.4g}): the cell is narrower than {2 * d:g} there; use a smaller offset",
        )
    hit = first_crossing(Q, closed=closed)
    if hit is not None:
        x, y = segment_intersection(Q, *hit)
        fail(
            k,
            f"the fiber at offset {d:g} from the outline crosses itself near ({x:.4g}, {y:.4g}); use a smaller offset",
        )
    edges = np.column_stack([np.arange(len(P)), (np.arange(len(P)) + 1) % len(P)])
    inside = inside_polygon(Q, P, edges)
    if not np.all(inside):
        x, y = Q[int(np.argmin(inside))]
        fail(k, f"the fiber at offset {d:g} leaves the cell near ({x:.4g}, {y:.4g}); use a smaller offset")
    return Q
