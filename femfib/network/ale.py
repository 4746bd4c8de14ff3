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
    "ALE_POSITIVITY_FRACTION",
    "MovingOperator",
    "WarmFactor",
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
    non-adjacent edges that cross, or None for a simple polygon. (A mesh whose outline's two sides
    pass through each other at a cusp can keep every triangle's orientation.)"""
    a = np.asarray(xy, float)
    d = np.roll(a, -1, axis=0) - a
    k = len(a)

    def cross(u, v):
        return u[..., 0] * v[..., 1] - u[..., 1] * v[..., 0]

    r = a[None, :, :] - a[:, None, :]  # r[i, j] = a_j − a_i
    den = cross(d[:, None, :], d[None, :, :])
    with np.errstate(divide="ignore", invalid="ignore"):
        s = cross(r, d[None, :, :]) / den  # along edge i
        u = cross(r, d[:, None, :]) / den  # along edge j
    i, j = np.triu_indices(k, 2)
    keep = ~((i == 0) & (j == k - 1))  # the last edge and the first share a vertex
    i, j = i[keep], j[keep]
    hit = (den[i, j] != 0) & (s[i, j] > 0) & (s[i, j] < 1) & (u[i, j] > 0) & (u[i, j] < 1)
    if not hit.any():
        return None
    n = int(np.argmax(hit))
    return a[i[n]] + s[i[n], j[n]] * d[i[n]]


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


# ----------------------------------------------------------------------------- the moved network


class MovingOperator:
    """The network operator A (viscous + bulk + drag, :class:`femfib.network.fem.FEMNetwork`) reassembled
    on moved vertex positions of one mesh (same triangles) in closed form: every local matrix is a
    combination of the reference element's integrals R[c, i, d, j] = ∫ ∂_c φ̂_i ∂_d φ̂_j and M̂ = ∫ φ̂_i φ̂_j
    with the element's inverse Jacobian, scattered onto the pattern found once. For the local pair
    (test φ_i e_b, trial φ_j e_a), with D[x, i, y, j] = ∫_K ∂_x φ_i ∂_y φ_j and c = λ − 2μ/3:

        μ (δ_ab Σ_x D[x, i, x, j] + D[a, i, b, j]) + c D[b, i, a, j] + ζ δ_ab ∫_K φ_i φ_j.

    The same matrix as scikit-fem's assembly to round-off (tests), in a tenth of its time."""

    def __init__(self, network):
        from skfem import ElementTriP1, ElementTriP2, MeshTri

        self.mesh, self.order = network.mesh, network.order
        nw = network.network
        self.mu, self.c, self.zeta = nw.mu, nw.lam - 2.0 * nw.mu / 3.0, nw.zeta
        ref = MeshTri(np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]), np.array([[0], [1], [2]]))
        elem = ElementTriP2() if self.order == 2 else ElementTriP1()
        rb = Basis(ref, elem, intorder=2 * self.order)
        local = rb.element_dofs[:, 0]
        phi = np.array([np.asarray(rb.basis[k][0])[0] for k in range(len(local))])  # (nloc, nq)
        dphi = np.array([np.asarray(rb.basis[k][0].grad)[:, 0] for k in range(len(local))])  # (nloc, 2, nq)
        wq = np.asarray(rb.dx)[0]  # quadrature weights × |det J| of the reference (1)
        nloc = len(local)
        R = np.einsum("icq,jdq,q->cdij", dphi, dphi, wq)  # (2, 2, nloc, nloc): ∫ ∂_c φ̂_i ∂_d φ̂_j
        self.R = R.reshape(4, nloc * nloc)
        self.Mhat = np.einsum("iq,jq,q->ij", phi, phi, wq)
        vd = network.basis.element_dofs  # (2 nloc, ne), rows 2k + component
        ne = vd.shape[1]
        rows = np.broadcast_to(vd[:, None, :], (2 * nloc, 2 * nloc, ne))
        cols = np.broadcast_to(vd[None, :, :], (2 * nloc, 2 * nloc, ne))
        n = network.n_dofs
        keys = (rows.astype(np.int64) * n + cols).transpose(2, 0, 1).ravel()
        uniq, self._inverse = np.unique(keys, return_inverse=True)
        r, cc = np.divmod(uniq, n)
        self._indptr = np.concatenate([[0], np.cumsum(np.bincount(r, minlength=n))])
        self._indices = cc
        self._shape = (n, n)
        self.nloc = nloc

    def __call__(self, p: np.ndarray):
        """A (CSR) on the vertex positions p (2, nv) of the same triangles."""
        t = self.mesh.t
        J = np.stack([p[:, t[1]] - p[:, t[0]], p[:, t[2]] - p[:, t[0]]], axis=-1)  # (2, ne, 2): J[x, e, c]
        J = np.moveaxis(J, 1, 0)  # (ne, 2, 2)
        det = np.abs(J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0])
        Jinv = np.linalg.inv(J)  # (ne, 2 ref, 2 physical): ∂_x = Σ_c Jinv[c, x] ∂̂_c
        nl = self.nloc
        # B[e, (x, y), (c, d)] = |det J| Jinv[c, x] Jinv[d, y]; D[e, x, y, i, j] = B R
        B = det[:, None, None, None, None] * Jinv[:, :, :, None, None] * Jinv[:, None, None, :, :]  # e c x d y
        B = B.transpose(0, 2, 4, 1, 3).reshape(-1, 4, 4)
        D = (B @ self.R).reshape(-1, 2, 2, nl, nl)  # D[e, x, y, i, j] = ∫ ∂_x φ_i ∂_y φ_j
        K = np.empty((len(det), nl, 2, nl, 2))  # local (test i, b; trial j, a)
        G = D[:, 0, 0] + D[:, 1, 1]
        Mk = det[:, None, None] * self.Mhat[None]
        for b in range(2):
            for a in range(2):
                blk = self.mu * D[:, a, b] + self.c * D[:, b, a]
                if a == b:
                    blk = blk + self.mu * G + self.zeta * Mk
                K[:, :, b, :, a] = blk
        data = np.bincount(self._inverse, K.reshape(-1, 2 * nl, 2 * nl).ravel(), minlength=len(self._indices))
        return sp.csr_matrix((data, self._indices, self._indptr), shape=self._shape)


class WarmFactor:
    """Solves with an operator A through conjugate gradients preconditioned by the factorisation of an
    earlier one (the same mesh a few steps of motion ago): a few iterations while the mesh has moved
    little; refactored (``refactors`` counts) once CG needs more than ``max_iterations``. ``rtol``:
    CG's relative residual, near the direct solve's own round-off."""

    def __init__(self, A, lu=None, rtol: float = 1e-12, max_iterations: int = 12):
        self.A = A.tocsr()
        self.rtol, self.max_iterations = rtol, max_iterations
        self.refactors = 0
        self.iterations = 0
        self.lu = lu if lu is not None else self._factor()

    def _factor(self):
        self.refactors += 1
        return spla.splu(self.A.tocsc(), permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True))

    def with_operator(self, A) -> WarmFactor:
        """The solver of a new operator A, preconditioned by this one's factorisation."""
        out = WarmFactor(A, lu=self.lu, rtol=self.rtol, max_iterations=self.max_iterations)
        out.refactors = self.refactors
        return out

    def solve(self, b):
        b = np.asarray(b, dtype=float)
        if b.ndim == 2:
            return np.column_stack([self.solve(b[:, k]) for k in range(b.shape[1])])
        x = self.lu.solve(b)
        r = b - self.A @ x
        target = self.rtol * np.linalg.norm(b)
        if np.linalg.norm(r) <= target:
            return x
        z = self.lu.solve(r)
        d = z.copy()
        rz = r @ z
        for _ in range(self.max_iterations):
            q = self.A @ d
            step = rz / (d @ q)
            x += step * d
            r -= step * q
            self.iterations += 1
            if np.linalg.norm(r) <= target:
                return x
            z = self.lu.solve(r)
            rz, rz_old = r @ z, rz
            d = z + (rz / rz_old) * d
        self.lu = self._factor()  # the mesh has moved too far from the factored one
        return self.lu.solve(b)


# ----------------------------------------------------------------------------- bound myosin


def _areas(p, t):
    return np.abs(signed_areas(p, t))


def _facet_normals(p, mesh):
    """Outward normal × length (2, nf) of each facet at the positions p, out of its first cell f2t[0]."""
    f, t = mesh.facets, mesh.t
    edge = p[:, f[1]] - p[:, f[0]]
    n = np.array([edge[1], -edge[0]])
    cen = p[:, t].mean(axis=1)
    mid = 0.5 * (p[:, f[0]] + p[:, f[1]])
    flip = ((mid - cen[:, mesh.f2t[0]]) * n).sum(axis=0) < 0
    n[:, flip] *= -1
    return n


def relative_fluxes(mesh, p, u_ends, u_mid, w):
    """∫_f (u − w)·n per facet at positions p (n out of f2t[0]): u by Simpson's rule on its values at
    the facet's ends (2, nf, 2) and midpoint (nf, 2), w (nv, 2) linear along the facet. Zero on the
    outline, where the membrane moves with the network (the protrusion's inflow carries m = 0)."""
    f = mesh.facets
    n = _facet_normals(p, mesh)
    u_f = (u_ends[0] + 4.0 * u_mid + u_ends[1]) / 6.0
    w_f = 0.5 * (w[f[0]] + w[f[1]])
    phi = ((u_f - w_f) * n.T).sum(axis=1)
    phi[mesh.f2t[1] < 0] = 0.0
    return phi


def ale_bound_step(mesh, m, u_ends, u_mid, w, dt):
    """(m on the moved mesh, substeps): P0 bound myosin carried from `mesh` to its vertices moved by
    dt w, conservatively (module docstring). u_ends (2, nf, 2), u_mid (nf, 2): the network velocity at
    each facet's ends and midpoint (its dofs held fixed over the step)."""
    t = mesh.t
    interior = mesh.f2t[1] >= 0
    p0 = mesh.p
    m = np.asarray(m, float)
    # the number of substeps from the start's geometry (the positivity bound |K| / Σ outflow)
    phi0 = relative_fluxes(mesh, p0, u_ends, u_mid, w)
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
        phi = relative_fluxes(mesh, pm, u_ends, u_mid, w)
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


def ale_free_step(mesh, b, w, dt, mass_old, mass_new):
    """b* on the moved mesh: M_L⁺ b* + dt (A_w − D) b* = M_L b (module docstring), A_w at the midpoint
    configuration, lumped masses M_L and the discrete upwinding D of A_w, which make the step's matrix
    an M-matrix: b* ≥ 0 wherever b ≥ 0, however steep the layer a fast-moving membrane makes in a
    slowly diffusing b (mesh Péclet |w| h / d0 well above 1, where the Galerkin form undershoots; the
    price is a diffusion of order |w| h on the mesh motion's part only). P1 b (vertex values). ∫ b*
    over the new mesh equals ∫ b over the old to round-off; a uniform b stays uniform when the outline
    does not move (the lumped masses keep the GCL)."""
    b = np.asarray(b, float)
    if not np.any(w):
        return b.copy()
    mid = moved_mesh(mesh, w, 0.5 * dt)
    basis = Basis(mid, ElementTriP1(), intorder=2)
    Aw = asm(_MESH_ADVECTION, basis, wx=basis.interpolate(w[:, 0]), wy=basis.interpolate(w[:, 1])).tocsr()
    lumped_old = np.asarray(mass_old.sum(axis=1)).ravel()
    lumped_new = np.asarray(mass_new.sum(axis=1)).ravel()
    lhs = (sp.diags(lumped_new) + dt * (Aw - discrete_upwinding(Aw))).tocsc()
    # a diagonal plus a small transport part: diagonally dominant, so the symmetric ordering and the
    # diagonal pivots of SuperLU's symmetric mode serve (a third of the default's time)
    x = spla.splu(lhs, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True)).solve(lumped_old * b)
    # the columns of A_w − D sum to zero: the solve keeps ∫ b up to its own round-off, restored here
    defect = float(lumped_old @ b - lumped_new @ x)
    return x + defect / lumped_new.sum()
