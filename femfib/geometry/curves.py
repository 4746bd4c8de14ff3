"""Plane curves of cell outlines: point-in-polygon tests, self-crossings, outline points."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from femfib.scene.checks import fail
from femfib.scene.data import Domain

__all__ = ["read_outline_points"]


def topological_boundary(t: np.ndarray) -> np.ndarray:
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    s = np.sort(e, axis=1)
    _, inv, cnt = np.unique(s, axis=0, return_inverse=True, return_counts=True)
    return e[cnt[inv.ravel()] == 1]


def inside_polygon(q: np.ndarray, p: np.ndarray, edges: np.ndarray) -> np.ndarray:
    a, b = p[edges[:, 0]], p[edges[:, 1]]
    res = np.zeros(len(q), bool)
    for i in range(0, len(q), 256):
        x, y = q[i : i + 256, 0:1], q[i : i + 256, 1:2]
        cond = (a[:, 1] > y) != (b[:, 1] > y)
        with np.errstate(divide="ignore", invalid="ignore"):
            xc = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / (b[:, 1] - a[:, 1])
        res[i : i + 256] = (np.sum(cond & (x < xc), axis=1) % 2) == 1
    return res


# ----------------------------------------------------------------------------- geometry checks


def first_crossing(P: np.ndarray, closed: bool = True):
    """First pair (i, j) of non-adjacent segments of the polyline P that cross or touch, else None.

    Also reports adjacent segments that fold back onto each other. Segment i joins P[i] and P[i+1]
    (P[0] for the last segment of a closed polyline).
    """
    P = np.asarray(P, float)
    Q = np.roll(P, -1, axis=0) if closed else P[1:]
    A = P if closed else P[:-1]
    n = len(A)
    scale = max(float(np.ptp(P[:, 0])), float(np.ptp(P[:, 1])), 1e-300)
    eps = 1e-12 * scale * scale
    d = Q - A

    def orient(a, b, c):
        return (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])

    # adjacent segments folding back (collinear, opposite directions)
    nxt = np.roll(np.arange(n), -1) if closed else np.arange(1, n)
    cur = np.arange(n) if closed else np.arange(n - 1)
    cr = d[cur, 0] * d[nxt, 1] - d[cur, 1] * d[nxt, 0]
    dot = np.sum(d[cur] * d[nxt], axis=1)
    fold = np.nonzero((np.abs(cr) <= eps) & (dot < 0))[0]
    if len(fold):
        return int(cur[fold[0]]), int(nxt[fold[0]])

    idx = np.arange(n)
    chunk = max(1, 2_000_000 // max(n, 1))
    for i0 in range(0, n, chunk):
        I = idx[i0 : i0 + chunk, None]
        J = idx[None, :]
        a, b = A[I[:, 0]][:, None, :], Q[I[:, 0]][:, None, :]
        c, dd = A[None, :, :], Q[None, :, :]
        o1, o2 = orient(a, b, c), orient(a, b, dd)
        o3, o4 = orient(c, dd, a), orient(c, dd, b)
        hit = (o1 * o2 <= eps * eps) & (o3 * o4 <= eps * eps)
        # collinear segments: require overlapping extents
        col = (np.abs(o1) <= eps) & (np.abs(o2) <= eps)
        if np.any(col):
            lo1, hi1 = np.minimum(a, b), np.maximum(a, b)
            lo2, hi2 = np.minimum(c, dd), np.maximum(c, dd)
            ov = np.all((lo1 <= hi2 + 1e-12 * scale) & (lo2 <= hi1 + 1e-12 * scale), axis=-1)
            hit = np.where(col, ov, hit)
        adjacent = np.abs(I - J) <= 1
        if closed:
            adjacent |= np.abs(I - J) == n - 1
        hit &= ~adjacent & (J > I)
        w = np.argwhere(hit)
        if len(w):
            return int(I[w[0, 0], 0]), int(w[0, 1])
    return None


def segment_intersection(P, i, j, closed=True):
    P = np.asarray(P, float)
    n = len(P)
    a, b = P[i], P[(i + 1) % n]
    c, d = P[j], P[(j + 1) % n]
    r, s = b - a, d - c
    den = r[0] * s[1] - r[1] * s[0]
    if abs(den) < 1e-300:
        return 0.5 * (a + b)
    tpar = ((c - a)[0] * s[1] - (c - a)[1] * s[0]) / den
    return a + np.clip(tpar, 0, 1) * r


def read_outline_points(path: str | os.PathLike, key: str = "domain.file") -> np.ndarray:
    """Read an outline: CSV/text with two columns x, y (header line allowed) or a .npy (n, 2) array."""
    p = Path(path)
    if not p.exists():
        fail(key, f"outline file '{p}' does not exist")
    try:
        if p.suffix.lower() == ".npy":
            pts = np.load(p, allow_pickle=False)
        else:
            delim = "," if p.suffix.lower() == ".csv" else None
            try:
                pts = np.loadtxt(p, delimiter=delim, ndmin=2)
            except ValueError:
                pts = np.loadtxt(p, delimiter=delim, ndmin=2, skiprows=1)
    except Exception as e:  # noqa: BLE001 - any read failure is the same user error
        fail(key, f"outline file '{p}' cannot be read as two columns x, y: {e}")
    pts = np.asarray(pts, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2:
        fail(key, f"outline file '{p}' must hold an (n, 2) array of x, y points, got shape {pts.shape}")
    if not np.all(np.isfinite(pts)):
        fail(key, f"outline file '{p}' holds non-finite values")
    return pts


def domain_points(domain: Domain) -> tuple[np.ndarray, str]:
    """Points of a polygon/outline, cleaned (closing duplicate dropped) and validated."""
    if domain.shape == "outline" and not domain.points:
        if domain.file is None:
            fail("domain.points", "an outline needs points or a file")
        key = "domain.file"
        pts = read_outline_points(domain.file, key)
    else:
        key = "domain.points"
        pts = np.asarray(domain.points, dtype=float).reshape(-1, 2)
    if len(pts) >= 2 and np.allclose(pts[0], pts[-1], rtol=0, atol=1e-14):
        pts = pts[:-1]
    if len(pts) < 3:
        fail(key, f"a {domain.shape} needs at least 3 distinct points, got {len(pts)}")
    scale = max(float(np.ptp(pts[:, 0])), float(np.ptp(pts[:, 1])))
    seg = np.linalg.norm(np.roll(pts, -1, axis=0) - pts, axis=1)
    if scale <= 0 or np.any(seg <= 1e-12 * scale):
        k = int(np.argmin(seg))
        fail(key, f"points {k} and {(k + 1) % len(pts)} coincide")
    hit = first_crossing(pts, closed=True)
    if hit is not None:
        i, j = hit
        x, y = segment_intersection(pts, i, j)
        fail(
            key,
            f"the {domain.shape} intersects itself (segments {i} and {j} cross near "
            f"({x:.4g}, {y:.4g}); segment k joins points k and k+1)",
        )
    twice_area = np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])
    if abs(twice_area) <= 1e-12 * scale * scale:
        fail(key, f"the {domain.shape} has zero area (all points on a line?)")
    return pts, key
