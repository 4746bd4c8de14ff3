"""Conservative transfer of the myosin from one triangle mesh to another of the same domain (a free
outline's remesh, :class:`femfib.network.free_outline.FreeOutline`).

Bound myosin (P0)
    Cell by cell by exact overlap: W[j, i] = |K_new_j ∩ K_old_i|, the intersection of two triangles
    (Sutherland–Hodgman clipping of one by the other's three half-planes, vectorised over the pairs
    whose bounding boxes overlap, found by a k-d tree of centroids). The new cell means are
    m_new = W m_old / |K_new|. Each old cell's overlaps are scaled to sum to its area (they do to
    round-off when the meshes cover the same polygon), so ∫ m is kept to round-off; the transfer is
    first order (exact for a constant, and for any field the new mesh's cells refine).
Bound myosin (limited P1-DG)
    The exact L2 projection of the old linear pieces onto the new cells, integrated over the same
    overlaps (:func:`remap_dg1`): second order, ∫ m kept; the time loop's positivity scaling follows.
Free myosin (P1)
    Linear interpolation at the new vertices (their old triangle, barycentric weights: second order,
    exact for a linear field), then a constant added so that ∫ b is kept to round-off.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
from scipy.spatial import cKDTree

__all__ = [
    "overlap_matrix",
    "remap_bound",
    "remap_dg1",
    "interpolate_free",
    "triangle_intersection_areas",
    "clip_triangles",
]


def _cross(a, b, p):
    """(b − a) × (p − a), broadcast over the leading axes."""
    return (b[..., 0] - a[..., 0]) * (p[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (p[..., 0] - a[..., 0])


def _ccw(T):
    """Triangles (n, 3, 2) with their vertices counter-clockwise."""
    T = T.copy()
    flip = _cross(T[:, 0], T[:, 1], T[:, 2]) < 0
    T[flip] = T[flip][:, [0, 2, 1]]
    return T


def clip_triangles(S: np.ndarray, C: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The polygons S_k ∩ C_k for pairs of triangles S, C (n, 3, 2) (S clipped by C's three half-planes,
    Sutherland–Hodgman): their vertices (n, 9, 2), counter-clockwise, and their counts (n,) (< 3: empty)."""
    n = len(S)
    S, C = _ccw(S), _ccw(C)
    MAXV = 9  # a triangle clipped by three half-planes has at most 6 vertices
    P = np.zeros((n, MAXV, 2))
    P[:, :3] = S
    cnt = np.full(n, 3)
    rows = np.arange(n)
    for e in range(3):
        a, b = C[:, e][:, None, :], C[:, (e + 1) % 3][:, None, :]
        k = P.shape[1]
        idx = np.arange(k)[None, :]
        valid = idx < cnt[:, None]
        nxt_i = (idx + 1) % np.maximum(cnt, 1)[:, None]
        cur = P
        nxt = np.take_along_axis(P, nxt_i[..., None].repeat(2, axis=2), axis=1)
        dc, dn = _cross(a, b, cur), _cross(a, b, nxt)
        ic, inn = dc >= 0, dn >= 0
        with np.errstate(divide="ignore", invalid="ignore"):
            s = np.where(ic != inn, dc / (dc - dn), 0.0)
        inter = cur + s[..., None] * (nxt - cur)
        emit = np.stack([valid & ic, valid & (ic != inn)], axis=2).reshape(n, 2 * k)
        pts = np.stack([cur, inter], axis=2).reshape(n, 2 * k, 2)
        pos = np.cumsum(emit, axis=1) - 1
        out = np.zeros((n, MAXV, 2))
        r, c = np.nonzero(emit)
        keep = pos[r, c] < MAXV
        out[rows[r[keep]], pos[r[keep], c[keep]]] = pts[r[keep], c[keep]]
        P, cnt = out, np.minimum(emit.sum(axis=1), MAXV)
    return P, cnt


def triangle_intersection_areas(S: np.ndarray, C: np.ndarray) -> np.ndarray:
    """|S_k ∩ C_k| for pairs of triangles S, C (n, 3, 2)."""
    P, cnt = clip_triangles(S, C)
    MAXV = P.shape[1]
    idx = np.arange(MAXV)[None, :]
    nxt_i = (idx + 1) % np.maximum(cnt, 1)[:, None]
    nxt = np.take_along_axis(P, nxt_i[..., None].repeat(2, axis=2), axis=1)
    cr = P[..., 0] * nxt[..., 1] - nxt[..., 0] * P[..., 1]
    area = 0.5 * np.where(idx < cnt[:, None], cr, 0.0).sum(axis=1)
    return np.where(cnt >= 3, np.abs(area), 0.0)


def _overlapping_pairs(p_old, t_old, p_new, t_new):
    """(j, i, new triangles (m, 3, 2), old triangles (m, 3, 2)) of the pairs (new j, old i) whose bounding
    boxes overlap (candidates from a k-d tree of the old centroids)."""
    To = np.transpose(np.moveaxis(p_old[:, t_old], 0, -1), (1, 0, 2))  # (nt, 3, 2)
    Tn = np.transpose(np.moveaxis(p_new[:, t_new], 0, -1), (1, 0, 2))
    co, cn = To.mean(axis=1), Tn.mean(axis=1)
    ro = np.linalg.norm(To - co[:, None], axis=2).max(axis=1)
    rn = np.linalg.norm(Tn - cn[:, None], axis=2).max(axis=1)
    tree = cKDTree(co)
    near = tree.query_ball_point(cn, rn + ro.max())
    j = np.repeat(np.arange(len(Tn)), [len(x) for x in near])
    i = np.concatenate([np.asarray(x, dtype=np.int64) for x in near]) if len(j) else np.zeros(0, np.int64)
    lo_o, hi_o, lo_n, hi_n = To.min(axis=1), To.max(axis=1), Tn.min(axis=1), Tn.max(axis=1)
    boxes = np.all((lo_n[j] <= hi_o[i]) & (lo_o[i] <= hi_n[j]), axis=1)
    j, i = j[boxes], i[boxes]
    return j, i, Tn, To


def overlap_matrix(p_old, t_old, p_new, t_new) -> sp.csr_matrix:
    """W (n_new × n_old): W[j, i] = |K_new_j ∩ K_old_i| (p: (2, nv), t: (3, nt), scikit-fem's layout)."""
    j, i, Tn, To = _overlapping_pairs(p_old, t_old, p_new, t_new)
    a = triangle_intersection_areas(Tn[j], To[i])
    keep = a > 0
    return sp.csr_matrix((a[keep], (j[keep], i[keep])), shape=(len(Tn), len(To)))


def _barycentric(T: np.ndarray, x: np.ndarray) -> np.ndarray:
    """The barycentric coordinates (..., 3) of points x (..., 2) in the triangles T (n, 3, 2) (broadcast
    over x's middle axes)."""
    e1, e2 = T[:, 1] - T[:, 0], T[:, 2] - T[:, 0]
    det = e1[:, 0] * e2[:, 1] - e1[:, 1] * e2[:, 0]
    shape = (len(T),) + (1,) * (x.ndim - 2)
    d = x - T[:, 0].reshape(shape + (2,))
    xi = (d[..., 0] * e2[:, 1].reshape(shape) - d[..., 1] * e2[:, 0].reshape(shape)) / det.reshape(shape)
    eta = (e1[:, 0].reshape(shape) * d[..., 1] - e1[:, 1].reshape(shape) * d[..., 0]) / det.reshape(shape)
    return np.stack([1.0 - xi - eta, xi, eta], axis=-1)


def remap_dg1(m_old, p_old, t_old, p_new, t_new, areas_old, areas_new) -> np.ndarray:
    """P1-DG bound myosin (3 values per triangle, at its vertices in the order of t) on the new mesh: the
    exact L2 projection of the old piecewise-linear field, cell by cell,

        M_j m_j = ∫_{K_j} λ^j_k m_old = Σ_i ∫_{K_j ∩ K_i} λ^j_k m_i,     M_j = |K_j| (1 + δ_kl)/12,

    each overlap polygon split into a fan of triangles and integrated by the edge-midpoint rule (exact
    for the quadratic integrand). Second order (exact for a linear field), conservative: the constants
    are in the space, so ∫ m is kept (where the new outline leaves out a sliver of the old domain, by a
    factor on the whole field, as :func:`remap_bound`)."""
    m_old = np.asarray(m_old, float).reshape(-1, 3)
    j, i, Tn, To = _overlapping_pairs(p_old, t_old, p_new, t_new)
    P, cnt = clip_triangles(Tn[j], To[i])
    MAXV = P.shape[1]
    # the fan (P_0, P_k, P_k+1), k = 1 … cnt − 2
    k = np.arange(1, MAXV - 1)
    valid = k[None, :] <= (cnt[:, None] - 2)
    a = np.broadcast_to(P[:, :1], (len(P), MAXV - 2, 2))
    b, c = P[:, 1:-1], P[:, 2:]
    area = 0.5 * np.abs(
        (b[..., 0] - a[..., 0]) * (c[..., 1] - a[..., 1]) - (b[..., 1] - a[..., 1]) * (c[..., 0] - a[..., 0])
    )
    area = np.where(valid, area, 0.0)
    mids = np.stack([0.5 * (a + b), 0.5 * (b + c), 0.5 * (c + a)], axis=2)  # (pairs, fan, 3, 2)
    lam_new = _barycentric(Tn[j], mids)  # (pairs, fan, 3 points, 3)
    lam_old = _barycentric(To[i], mids)
    m_at = (lam_old * m_old[i][:, None, None, :]).sum(axis=-1)  # the old field at the points
    r_pair = ((area / 3.0)[..., None, None] * lam_new * m_at[..., None]).sum(axis=(1, 2))  # (pairs, 3)
    r = np.zeros((len(Tn), 3))
    np.add.at(r, j, r_pair)
    # M_j⁻¹ = (12/|K_j|)(I − J/4): the P1 mass's inverse on a triangle
    m_new = (12.0 / np.asarray(areas_new, float))[:, None] * (r - r.sum(axis=1, keepdims=True) / 4.0)
    total_old = float(np.asarray(areas_old, float) @ m_old.mean(axis=1))
    total_new = float(np.asarray(areas_new, float) @ m_new.mean(axis=1))
    if total_new > 0:
        m_new *= total_old / total_new
    return m_new.ravel()


def remap_bound(m_old, W: sp.csr_matrix, areas_old, areas_new) -> np.ndarray:
    """P0 cell means on the new mesh, ∫ m kept to round-off (module docstring). Where the new outline
    leaves out a sliver of the old domain (a coarsened outline), each old cell's amount goes to the
    new cells it overlaps, and a cell that overlaps none is restored by a factor on the whole field."""
    m_old, areas_old, areas_new = (np.asarray(a, float) for a in (m_old, areas_old, areas_new))
    covered = np.asarray(W.sum(axis=0)).ravel()
    scale = np.where(covered > 0, areas_old / np.where(covered > 0, covered, 1.0), 0.0)
    m = (W @ (m_old * scale)) / areas_new
    total, got = float(areas_old @ m_old), float(areas_new @ m)
    return m * (total / got) if got > 0 else m


def _locate_each(locate, points):
    """(cells, reference coordinates) point by point, a point outside taken to the nearest point of the
    nearest triangle it was tested against (its coordinates clipped to the triangle)."""
    cells, xi = np.zeros(len(points), np.int64), np.zeros((len(points), 2))
    for k, x in enumerate(points):
        try:
            c, r = locate(x[None, :])
        except ValueError:
            # the triangle whose first vertex is nearest (PointLocator's b), the point clipped into it
            c = np.array([int(np.argmin(np.linalg.norm(locate.b - x, axis=1)))])
            r = np.clip((locate.Ainv[c[0]] @ (x - locate.b[c[0]]))[None, :], 0.0, 1.0)
            r = r / max(1.0, float(r.sum()))
        cells[k], xi[k] = c[0], r[0]
    return cells, xi


def interpolate_free(b_old, locate, t_old, points_new, weights_old, weights_new) -> np.ndarray:
    """P1 values at the new vertices by linear interpolation in the old mesh (`locate`: a point locator
    giving (cells, reference coordinates)), plus the constant that keeps ∫ b (``weights``: ∫ φ_i)."""
    try:
        cells, xi = locate(points_new)
    except ValueError:  # a vertex of a coarsened outline just outside the old domain: its nearest point
        cells, xi = _locate_each(locate, points_new)
    lam = np.column_stack([1.0 - xi[:, 0] - xi[:, 1], xi[:, 0], xi[:, 1]])
    b = (np.asarray(b_old)[t_old[:, cells].T] * lam).sum(axis=1)
    defect = float(np.asarray(weights_old) @ b_old - np.asarray(weights_new) @ b)
    return b + defect / np.sum(weights_new)
