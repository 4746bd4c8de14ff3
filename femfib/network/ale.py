"""A free outline on the 2D FEM mesh: arbitrary Lagrangian–Eulerian (ALE) motion and myosin on it.

Outline motion
    Each boundary vertex moves with V = (u·n + v_p) n: the network's normal velocity at the vertex
    plus the protrusion speed v_p (``domain.protrusion``), along the vertex normal n (the mean of the
    two adjacent edges' outward normals, weighted by their lengths). The tangential part of u is left
    out, so boundary vertices do not bunch up where the network slides along the outline; the outline
    as a curve moves as the network's does. A pinned vertex (``domain.pins``, the boundary vertex
    nearest each pin) does not move at all: the outline is held there while the network flows past
    it (an adhesion site anchoring the membrane, not the network). What that means for the myosin: the
    outline next to a pin no longer moves with the network's normal velocity, yet no bound myosin
    crosses it (the fluxes through the outline are zero everywhere), so the network's flow towards or
    away from a pin leaves its bound myosin in, or takes it from, the cells there: ∫ m is kept.

Mesh velocity
    w is the harmonic extension of V: each component solves the P1 Laplace equation on the current
    mesh with w = V on the boundary vertices. Harmonic extension reproduces affine fields exactly,
    so a mesh moved by an affine velocity stays the affine image of itself.

Time stepping (first order, as the fixed-mesh scheme): the vertices move x ↦ x + dt w over a step,
the network velocity's dofs held at their values (the ALE identification: a field's dofs ride with
the mesh). The geometric conservation law is exact because every geometric quantity of a step is
taken at the midpoint configuration x + dt/2 w, where the rule is exact for the area of a triangle
(quadratic in t): |K⁺| − |K| = dt Σ_facets ∫ w·n.

Bound myosin (P0, conservative ALE upwinding)
    A_K = |K| m_K changes by upwind facet fluxes of the velocity relative to the mesh:
    A_K⁺ = A_K − dt Σ_f F_f, F_f = m_up ∫_f (u − w)·n (midpoint configuration; u·n by Simpson's rule on
    the P2 nodal values, w·n exactly), m⁺ = A⁺/|K⁺|. On the outline the relative normal velocity is
    −v_p (the membrane moves with the network plus the protrusion), an inflow of m = 0: no bound myosin
    leaves the cell, and ∫ m changes only by the exchange. A uniform m stays uniform under any
    motion of the mesh whose outline moves with the network (GCL). Subcycled at the positivity bound.

Bound myosin (limited P1-DG, ``solver.myosin_order = 1``)
    The same ALE form for the DG basis riding the mesh, d/dt (M(t) m) = G(u − w) m, by SSP-RK2 with G at
    each substep's midpoint configuration (GCL exact: a uniform m stays uniform), the vertex limiter
    after each stage (means kept, m ≥ 0); the relative velocity is zero on the outline's nodes, so no
    bound myosin leaves (:func:`ale_dg1_step`). A remesh carries its cell means (first order).

Free myosin (P1, continuous)
    The membrane moves and no myosin crosses it: the flux relative to the moving outline is zero,
    −d0 ∂b/∂n = b V_n. With the basis functions riding the mesh (∂φ_i/∂t = −w·∇φ_i at a fixed point),
    Reynolds' theorem and that condition give the ALE weak form

        d/dt (M(t) b) = −d0 K b − A_w b + M·(exchange),    A_w[i, j] = ∫ φ_j w·∇φ_i,

    the outline's terms cancelling. Σ_i φ_i = 1 makes the columns of A_w (and K) sum to zero, so ∫ b
    changes only by the exchange, on any mesh. The mesh-motion part is a backward Euler step
    M_L⁺ b* + dt (A_w − D) b* = M_L b with A_w at the midpoint configuration, lumped masses and the
    discrete upwinding D (:func:`ale_free_step`: b* ≥ 0; GCL: a uniform b stays uniform when the outline
    does not move); the exchange and diffusion are then the fixed-mesh Crank–Nicolson step on the new
    mesh (:class:`femfib.network.fem_myosin.FEMMyosin`).
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
import skfem
from skfem import Basis, BilinearForm, ElementTriP1, asm
from skfem.helpers import dot, grad

from femfib.network import substep_count
from femfib.network.fem_myosin import upwind_p0_rate

__all__ = [
    "boundary_loop",
    "vertex_normals",
    "outline_measures",
    "protrusion_speeds",
    "nearest_loop_vertices",
    "coarsened_outline",
    "harmonic_extension",
    "radius_ratios",
    "signed_areas",
    "turned_over",
    "outline_crossing",
    "moved_mesh",
    "ale_bound_step",
    "ale_free_step",
    "ale_dg1_step",
    "relative_velocity_dofs",
    "discrete_upwinding",
    "facet_velocities",
    "relative_fluxes",
    "facet_flips",
    "ALE_POSITIVITY_FRACTION",
    "m_matrix_solve",
]

#: the ALE P0 substeps are this fraction of the positivity bound at the step's start (the cells'
#: areas change within the step)
ALE_POSITIVITY_FRACTION = 0.9


# ----------------------------------------------------------------------------- the outline


def boundary_loop(t: np.ndarray, p: np.ndarray) -> np.ndarray:
    """The boundary vertices (indices) of the triangles t (3, nt) at positions p (2, nv), in order,
    counter-clockwise. One closed outline: a domain with holes is refused."""
    t = np.asarray(t)
    e = np.sort(np.concatenate([t[[0, 1]], t[[1, 2]], t[[2, 0]]], axis=1).T, axis=1)
    u, cnt = np.unique(e, axis=0, return_counts=True)
    b = u[cnt == 1]
    nbr: dict[int, list[int]] = {}
    for a, c in b.tolist():
        nbr.setdefault(a, []).append(c)
        nbr.setdefault(c, []).append(a)
    start = int(b[0, 0])
    loop, prev = [start], -1
    while True:
        here = loop[-1]
        nxt = [v for v in nbr[here] if v != prev]
        v = nxt[0] if prev != -1 else nbr[here][0]
        if v == start:
            break
        prev = here
        loop.append(v)
        if len(loop) > len(b):  # pragma: no cover - a broken boundary
            raise ValueError("the mesh boundary is not a closed loop")
    if len(loop) != len(b):
        raise ValueError("a free outline needs one closed boundary; this mesh has more than one (holes)")
    loop = np.asarray(loop, dtype=np.int64)
    x, y = p[0, loop], p[1, loop]
    if (x * np.roll(y, -1) - np.roll(x, -1) * y).sum() < 0:
        loop = loop[::-1].copy()
    return loop


def vertex_normals(xy: np.ndarray) -> np.ndarray:
    """Outward unit normals (k, 2) at the vertices of a counter-clockwise closed polygon xy (k, 2):
    the sum of the two adjacent edges' outward normals times their lengths, normalised."""
    d = np.roll(xy, -1, axis=0) - xy  # edge i: vertex i -> i + 1
    en = np.column_stack([d[:, 1], -d[:, 0]])  # outward normal × length (domain on the left)
    n = en + np.roll(en, 1, axis=0)
    return n / np.linalg.norm(n, axis=1)[:, None]


def outline_measures(xy: np.ndarray) -> dict[str, float]:
    """Area, centroid and perimeter of a closed polygon xy (k, 2) (counter-clockwise: area > 0)."""
    x, y = xy[:, 0], xy[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cr = x * yn - xn * y
    a = 0.5 * cr.sum()
    return {
        "area": float(a),
        "centroid_x": float(((x + xn) * cr).sum() / (6 * a)),
        "centroid_y": float(((y + yn) * cr).sum() / (6 * a)),
        "perimeter": float(np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1).sum()),
    }


def coarsened_outline(xy: np.ndarray, min_edge: float, keep=()) -> np.ndarray:
    """The closed polygon xy (k, 2) without the vertices that end an edge shorter than `min_edge`
    (the shortest first; vertices at the positions `keep` indexes are never dropped), at least 3 left."""
    xy = np.asarray(xy, float)
    alive = np.ones(len(xy), bool)
    protected = np.zeros(len(xy), bool)
    protected[np.asarray(keep, dtype=np.int64)] = True
    while alive.sum() > 3:
        idx = np.flatnonzero(alive)
        e = np.linalg.norm(xy[np.roll(idx, -1)] - xy[idx], axis=1)
        k = int(np.argmin(e))
        if e[k] >= min_edge:
            break
        a, b = idx[k], idx[(k + 1) % len(idx)]
        if protected[a] and protected[b]:  # two pins this close: keep both (and look no further: rare)
            break
        alive[b if not protected[b] else a] = False
    return xy[alive]


def nearest_loop_vertices(xy: np.ndarray, points) -> np.ndarray:
    """For each point, the position in the loop xy (k, 2) of the vertex nearest it."""
    P = np.asarray(points, float).reshape(-1, 2)
    return np.array([int(np.argmin(np.linalg.norm(xy - p, axis=1))) for p in P], dtype=np.int64)


def protrusion_speeds(xy: np.ndarray, protrusion) -> np.ndarray:
    """The protrusion's outward speed at each vertex of the loop xy: uniform, or
    speed · exp(−s²/width²) with s the arc length (either way round the closed outline) from the vertex
    nearest protrusion.center."""
    k = len(xy)
    if protrusion is None or protrusion.speed == 0:
        return np.zeros(k)
    if protrusion.center is None:
        return np.full(k, float(protrusion.speed))
    seg = np.linalg.norm(np.roll(xy, -1, axis=0) - xy, axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)[:-1]])
    c = nearest_loop_vertices(xy, [protrusion.center])[0]
    d = np.abs(s - s[c])
    d = np.minimum(d, seg.sum() - d)
    return protrusion.speed * np.exp(-((d / protrusion.width) ** 2))


# ----------------------------------------------------------------------------- mesh velocity


@BilinearForm
def _laplace(u, v, w):
    return dot(grad(u), grad(v))


def harmonic_extension(mesh, boundary: np.ndarray, values: np.ndarray) -> np.ndarray:
    """w (nv, 2) at every vertex: each component P1-harmonic on `mesh`, equal to `values` (nb, 2) on
    the vertices `boundary`."""
    nv = mesh.p.shape[1]
    w = np.zeros((nv, 2))
    w[boundary] = values
    if not np.any(values):
        return w
    L = asm(_laplace, Basis(mesh, ElementTriP1())).tocsr()
    interior = np.setdiff1d(np.arange(nv), boundary)
    if len(interior):
        Lii = L[interior][:, interior].tocsc()
        rhs = -(L[interior][:, boundary] @ values)
        lu = spla.splu(Lii, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True))
        w[interior] = lu.solve(np.ascontiguousarray(rhs))
    return w


def signed_areas(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Each triangle's signed area (its sign the orientation of its vertex order in t)."""
    d1, d2 = p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]
    return 0.5 * (d1[0] * d2[1] - d1[1] * d2[0])


def turned_over(p_old: np.ndarray, p_new: np.ndarray, t: np.ndarray) -> np.ndarray:
    """The triangles whose orientation differs (or which are degenerate) at p_new from p_old."""
    return signed_areas(p_old, t) * signed_areas(p_new, t) <= 0


def outline_crossing(xy: np.ndarray) -> np.ndarray | None:
    """Where the closed polygon xy (k, 2) crosses itself: the crossing point of the first two
    non-adjacent edges that cross (in the order of their indices), or None for a simple polygon. (A mesh
    whose outline's two sides pass through each other at a cusp can keep every triangle's orientation.)
    Only edges whose midpoints are closer than the longest edge can cross: those pairs are found with a
    k-d tree and tested."""
    from scipy.spatial import cKDTree

    a = np.asarray(xy, float)
    d = np.roll(a, -1, axis=0) - a
    k = len(a)
    mid = a + 0.5 * d
    pairs = cKDTree(mid).query_pairs(float(np.linalg.norm(d, axis=1).max()) * (1 + 1e-12), output_type="ndarray")
    if not len(pairs):
        return None
    i, j = np.sort(pairs, axis=1).T
    keep = (j - i >= 2) & ~((i == 0) & (j == k - 1))  # adjacent edges share a vertex
    i, j = i[keep], j[keep]
    order = np.lexsort((j, i))
    i, j = i[order], j[order]

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    r = a[j] - a[i]
    den = cross(d[i], d[j])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = cross(r, d[j]) / den  # along edge i
        u = cross(r, d[i]) / den  # along edge j
    hit = (den != 0) & (s > 0) & (s < 1) & (u > 0) & (u < 1)
    if not hit.any():
        return None
    n = int(np.argmax(hit))
    return a[i[n]] + s[n] * d[i[n]]


def radius_ratios(p: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Each triangle's quality 2 r_in / r_circ (1 for an equilateral triangle, 0 for a degenerate one)."""
    a = np.linalg.norm(p[:, t[1]] - p[:, t[2]], axis=0)
    b = np.linalg.norm(p[:, t[2]] - p[:, t[0]], axis=0)
    c = np.linalg.norm(p[:, t[0]] - p[:, t[1]], axis=0)
    area = signed_areas(p, t)
    s = 0.5 * (a + b + c)
    # r_in = area / s, r_circ = abc / (4 area): 2 r_in / r_circ = 8 area² / (s a b c)
    return 8.0 * area**2 / (s * a * b * c)


def moved_mesh(mesh, w: np.ndarray, dt: float):
    """The skfem mesh with its vertices moved by dt w (same triangles, and the same facet tables: they
    are topology only, and finding them again is most of a small mesh's set-up)."""
    new = skfem.MeshTri(np.ascontiguousarray(mesh.p + dt * w.T), mesh.t, sort_t=False)
    for name in ("_facets", "_t2f", "_f2t"):
        if hasattr(mesh, name):
            object.__setattr__(new, name, getattr(mesh, name))
    return new


# ----------------------------------------------------------------------------- bound myosin


def _areas(p, t):
    return np.abs(signed_areas(p, t))


def _facet_normals(p, mesh, flip=None):
    """Outward normal × length (2, nf) of each facet at the positions p, out of its first cell f2t[0].
    `flip`: which facets' rotated edge points into that cell (:func:`facet_flips`; the same at every
    position that turns no triangle over)."""
    f = mesh.facets
    edge = p[:, f[1]] - p[:, f[0]]
    n = np.array([edge[1], -edge[0]])
    n[:, facet_flips(p, mesh) if flip is None else flip] *= -1
    return n


def facet_flips(p, mesh) -> np.ndarray:
    """Which facets' edge f[0] → f[1], turned clockwise, points into their first cell f2t[0] (at the
    positions p): a property of the triangles, the same at every position that turns none over."""
    f, t = mesh.facets, mesh.t
    edge = p[:, f[1]] - p[:, f[0]]
    cen = p[:, t].mean(axis=1)
    mid = 0.5 * (p[:, f[0]] + p[:, f[1]])
    return ((mid - cen[:, mesh.f2t[0]]) * np.array([edge[1], -edge[0]])).sum(axis=0) < 0


def relative_fluxes(mesh, p, u_ends, u_mid, w, flip=None):
    """∫_f (u − w)·n per facet at positions p (n out of f2t[0]): u by Simpson's rule on its values at
    the facet's ends (2, nf, 2) and midpoint (nf, 2), w (nv, 2) linear along the facet. Zero on the
    outline, where the membrane moves with the network (the protrusion's inflow carries m = 0)."""
    f = mesh.facets
    n = _facet_normals(p, mesh, flip)
    u_f = (u_ends[0] + 4.0 * u_mid + u_ends[1]) / 6.0
    w_f = 0.5 * (w[f[0]] + w[f[1]])
    phi = ((u_f - w_f) * n.T).sum(axis=1)
    phi[mesh.f2t[1] < 0] = 0.0
    return phi


def ale_bound_step(mesh, m, u_ends, u_mid, w, dt, flip=None):
    """(m on the moved mesh, substeps): P0 bound myosin carried from `mesh` to its vertices moved by
    dt w, conservatively (module docstring). u_ends (2, nf, 2), u_mid (nf, 2): the network velocity at
    each facet's ends and midpoint (its dofs held fixed over the step); `flip`: the mesh's
    :func:`facet_flips`, if known."""
    t = mesh.t
    interior = mesh.f2t[1] >= 0
    p0 = mesh.p
    m = np.asarray(m, float)
    # the number of substeps from the start's geometry (the positivity bound |K| / Σ outflow)
    flip = facet_flips(p0, mesh) if flip is None else flip
    phi0 = relative_fluxes(mesh, p0, u_ends, u_mid, w, flip)
    out = np.bincount(mesh.f2t[0], np.maximum(phi0, 0.0), minlength=t.shape[1])
    out += np.bincount(mesh.f2t[1][interior], np.maximum(-phi0[interior], 0.0), minlength=t.shape[1])
    with np.errstate(divide="ignore"):
        bound = np.where(out > 0, _areas(p0, t) / np.where(out > 0, out, 1.0), np.inf).min()
    n = substep_count(dt, ALE_POSITIVITY_FRACTION * bound, " (FEM, ALE P0)")
    tau = dt / n
    ones = np.ones(t.shape[1])
    for k in range(n):
        pa = p0 + (k * tau) * w.T
        pb = p0 + ((k + 1) * tau) * w.T
        pm = p0 + ((k + 0.5) * tau) * w.T
        phi = relative_fluxes(mesh, pm, u_ends, u_mid, w, flip)
        A = m * _areas(pa, t) + tau * upwind_p0_rate(m, phi, mesh.f2t, interior, ones)
        m = A / _areas(pb, t)
    return m, n


def relative_velocity_dofs(basis, u, w, boundary_vertices, boundary_facets) -> np.ndarray:
    """The dofs of u − w in the vector Lagrange `basis` (P1 or P2; w P1 on the vertices, so the mean of
    its ends at a facet's midpoint), zero on the outline's nodes: there the membrane moves with the
    network (plus the protrusion, whose inflow carries m = 0), so no bound myosin crosses it."""
    rel = np.array(u, dtype=float)
    nd, fd = basis.nodal_dofs, basis.facet_dofs
    f = basis.mesh.facets
    for c in range(2):
        rel[nd[c]] -= w[:, c]
        if fd.shape[0] == 2:
            rel[fd[c]] -= 0.5 * (w[f[0], c] + w[f[1], c])
    rel[nd[:, boundary_vertices].ravel()] = 0.0
    if fd.shape[0] == 2:
        rel[fd[:, boundary_facets].ravel()] = 0.0
    return rel


def ale_dg1_step(mesh, m, u, w, dt, velocity_element, myosin, limit):
    """(m on the moved mesh, substeps): limited P1-DG bound myosin carried from `mesh` to its vertices
    moved by dt w, conservatively. The semi-discrete ALE form d/dt (M(t) m) = G(u − w; t) m (the DG
    basis rides the mesh) with SSP-RK2, G taken at each substep's midpoint configuration, where the
    rule is exact for the cells' areas (GCL: a uniform m stays uniform). Per cell M_K = |K| M̂, so a
    stage is m ↦ (|K_a| m + τ |K_mid| M_mid⁻¹ G m) / |K_b|; `limit` (the vertex limiter, which needs the
    topology only) after each stage keeps the means and m ≥ 0. The relative velocity is zero on the
    outline's nodes (:func:`relative_velocity_dofs`): no bound myosin leaves. u: the network's dofs
    (held over the step), of `velocity_element` (a vector P1 or P2)."""
    from femfib.network.fem_myosin import FEMMyosin

    t, p0 = mesh.t, mesh.p
    bfacets = mesh.boundary_facets()
    bverts = np.unique(mesh.facets[:, bfacets])
    m = np.asarray(m, float)

    def stage_operator(pm):
        mid = skfem.MeshTri(np.ascontiguousarray(pm), t, sort_t=False)
        for name in ("_facets", "_t2f", "_f2t"):
            if hasattr(mesh, name):
                object.__setattr__(mid, name, getattr(mesh, name))
        vb = Basis(mid, velocity_element, intorder=4)
        tm = FEMMyosin(mid, myosin, SimpleNamespace(basis=vb), dg_order=1)  # as a network holds its basis
        rel = relative_velocity_dofs(vb, u, w, bverts, bfacets)
        return tm, rel

    tm, rel = stage_operator(p0 + (0.5 * dt) * w.T)
    n = substep_count(dt, ALE_POSITIVITY_FRACTION * tm.mean_positivity_dt(rel), " (FEM, ALE P1-DG)")
    tau = dt / n
    for k in range(n):
        pa, pb = p0 + (k * tau) * w.T, p0 + ((k + 1) * tau) * w.T
        if n > 1:
            tm, rel = stage_operator(p0 + ((k + 0.5) * tau) * w.T)
        Aa, Ab, Am = (np.repeat(_areas(q, t), 3) for q in (pa, pb, p0 + ((k + 0.5) * tau) * w.T))
        m1 = limit((Aa * m + tau * Am * tm.dg1_rate(m, rel)) / Ab)
        m = limit((0.5 * Aa * m + 0.5 * (Ab * m1 + tau * Am * tm.dg1_rate(m1, rel))) / Ab)
    return m, n


def facet_velocities(network, u):
    """(u at each facet's two ends (2, nf, 2), at its midpoint (nf, 2)) of a P1 or P2 FEMNetwork."""
    mesh = network.mesh
    uv = network.velocity_at_vertices(u)
    ends = np.stack([uv[mesh.facets[0]], uv[mesh.facets[1]]])
    fd = network.basis.facet_dofs
    mid = np.asarray(u)[fd.T] if fd.shape[0] == 2 else 0.5 * (ends[0] + ends[1])
    return ends, mid


# ----------------------------------------------------------------------------- free myosin


def _mesh_advection_form(u, v, w):
    # A_w[i, j] = ∫ φ_j w·∇φ_i: trial u = φ_j, test v = φ_i
    return u * (w["wx"] * grad(v)[0] + w["wy"] * grad(v)[1])


_MESH_ADVECTION = BilinearForm(_mesh_advection_form)


def discrete_upwinding(A: sp.csr_matrix) -> sp.csr_matrix:
    """The symmetric, zero-row-sum D (Kuzmin's discrete upwinding) with A − D free of positive
    off-diagonal entries: D_ij = max(A_ij, A_ji, 0) off the diagonal."""
    A = A.tocsr()
    off = (A - sp.diags(A.diagonal())).tocsr()
    D = off.maximum(off.T).maximum(0.0).tocsr()
    return (D - sp.diags(np.asarray(D.sum(axis=1)).ravel())).tocsr()


def m_matrix_solve(A: sp.csr_matrix, rhs: np.ndarray, x0: np.ndarray, rtol: float = 1e-13, max_iterations: int = 60):
    """x with A x = rhs for a column diagonally dominant M-matrix A (positive diagonal, off-diagonal
    entries ≤ 0): Jacobi's iteration from x0, which keeps x ≥ 0 wherever rhs ≥ 0 and x0 ≥ 0 (each
    iterate is D⁻¹(rhs − O x) with −O ≥ 0) and converges at the rate max_j Σ_i |O_ij| / A_jj < 1 (the
    dominance); SuperLU where that rate is too slow for `max_iterations`."""
    A = A.tocsr()
    d = A.diagonal()
    O = A.copy()
    O.setdiag(0.0)
    return _jacobi(O, d, A, rhs, x0, rtol, max_iterations)


def _jacobi(O, d, A, rhs, x0, rtol, max_iterations):
    x = np.asarray(x0, dtype=float).copy()
    for _ in range(max_iterations):
        x_new = (rhs - O @ x) / d
        change = np.abs(x_new - x).max()
        x = x_new
        if change <= rtol * np.abs(x).max():
            return x
    return spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)).solve(rhs)


def ale_free_step(mesh, b, w, dt, mass_old, mass_new, p1=None):
    """b* on the moved mesh: M_L⁺ b* + dt (A_w − D) b* = M_L b (module docstring), A_w at the midpoint
    configuration, lumped masses M_L and the discrete upwinding D of A_w, which make the step's matrix
    an M-matrix: b* ≥ 0 wherever b ≥ 0, however steep the layer a fast-moving membrane makes in a
    slowly diffusing b (mesh Péclet |w| h / d0 well above 1, where the Galerkin form undershoots; the
    price is a diffusion of order |w| h on the mesh motion's part only). P1 b (vertex values). ∫ b*
    over the new mesh equals ∫ b over the old to round-off; a uniform b stays uniform when the outline
    does not move (the lumped masses keep the GCL). ``p1``: the mesh's
    :class:`femfib.network.moving_mesh.MovingP1`, to assemble A_w in closed form (else scikit-fem); the
    M-matrix (column diagonally dominant: its columns of A_w − D sum to zero) is then solved by Jacobi's
    iteration (:func:`m_matrix_solve`)."""
    b = np.asarray(b, float)
    if not np.any(w):
        return b.copy()
    lumped_old = np.asarray(mass_old.sum(axis=1)).ravel()
    lumped_new = np.asarray(mass_new.sum(axis=1)).ravel()
    if p1 is not None:
        from femfib.network.moving_mesh import ElementGeometry

        g = ElementGeometry(mesh.p + (0.5 * dt) * w.T, mesh.t)
        data = p1.mesh_advection(g, w)
        data = dt * (data - p1.discrete_upwinding(data))
        data[p1.diagonal] += lumped_new
        d = data[p1.diagonal]
        off = data.copy()
        off[p1.diagonal] = 0.0
        x = _jacobi(p1.matrix(off), d, p1.matrix(data), lumped_old * b, b, 1e-13, 60)
    else:
        mid = moved_mesh(mesh, w, 0.5 * dt)
        basis = Basis(mid, ElementTriP1(), intorder=2)
        Aw = asm(_MESH_ADVECTION, basis, wx=basis.interpolate(w[:, 0]), wy=basis.interpolate(w[:, 1])).tocsr()
        lhs = (sp.diags(lumped_new) + dt * (Aw - discrete_upwinding(Aw))).tocsc()
        # a diagonal plus a small transport part: diagonally dominant, so the symmetric ordering and the
        # diagonal pivots of SuperLU's symmetric mode serve (a third of the default's time)
        x = spla.splu(lhs, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)).solve(lumped_old * b)
    # the columns of A_w − D sum to zero: the solve keeps ∫ b up to its own round-off, restored here
    defect = float(lumped_old @ b - lumped_new @ x)
    return x + defect / lumped_new.sum()
