"""Myosin transport on the FEM mesh, beside :class:`femfib.network.fem.FEMNetwork`.

    ∂m/∂t = −div(u m) − α m + β b,    ∂b/∂t = d0 Δb + α m − β b,
    m = 0 where u·n < 0 (inflow),      ∂b/∂n = 0.

Representation
    ``m`` (bound) is discontinuous: P0, one value per triangle (``dg_order=0``), or P1-DG, three
    values per triangle in scikit-fem's ``ElementTriDG(ElementTriP1())`` ordering
    (``m[3e + k]`` is the value at vertex ``mesh.t[k, e]`` of triangle e; ``dg_order=1``).
    ``b`` (free) is continuous P1 (``free_order=1``, one value per vertex) or P2.
    ``FEMNetwork.myosin_load`` takes ``m`` in exactly this representation.

One step (Lie splitting, first order in dt for the coupling):
    1. advection of m with the velocity u held fixed: upwind DG. The facet fluxes are the exact
       integrals of u·n over each facet (u·n is quadratic along a facet for P2: Simpson's rule
       on the nodal values), so P0 is conservative to round-off. Forward Euler (P0) or SSP-RK2
       (P1-DG, upwinding pointwise at 3 Gauss points per facet), explicit: ``stable_dt(u)``.
    2. exchange and diffusion for (m, b), linear with constant coefficients: Crank–Nicolson on the
       block system with consistent mass matrices, factored once per dt. Its column sums vanish,
       so ∫(m + b) is kept to solver round-off; step 1 changes it only by the outflow.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, asm
from skfem.helpers import dot, grad

from . import CFLError
from .fem import dg_element

__all__ = ["FEMMyosin", "P1DG_CFL_FRACTION"]

#: P1-DG with SSP-RK2 takes this fraction of the P0 (forward Euler) limit |K| / Σ outflow.
P1DG_CFL_FRACTION = 0.3

_GAUSS_S = 0.5 + 0.5 * np.array([-np.sqrt(3 / 5), 0.0, np.sqrt(3 / 5)])
_GAUSS_W = np.array([5 / 18, 8 / 18, 5 / 18])


@BilinearForm
def _mass(u, v, w):
    return u * v


@BilinearForm
def _laplace(u, v, w):
    return dot(grad(u), grad(v))


class FEMMyosin:
    """Bound (DG) and free (continuous) myosin on a skfem.MeshTri.

    ``velocity_basis``: the network's vector CellBasis (or the FEMNetwork itself); the velocity
    ``u`` passed to ``step`` and ``stable_dt`` is a dof vector of that basis (P1 or P2 Lagrange).
    """

    def __init__(self, mesh, myosin, velocity_basis, dg_order: int = 0, free_order: int = 1):
        if dg_order not in (0, 1):
            raise ValueError(f"bound-myosin DG order must be 0 or 1, got {dg_order}")
        if free_order not in (1, 2):
            raise ValueError(f"free-myosin order must be 1 or 2, got {free_order}")
        vb = getattr(velocity_basis, "basis", velocity_basis)
        self.mesh, self.myosin, self.dg_order = mesh, myosin, dg_order
        self.alpha, self.beta, self.d0 = myosin.alpha, myosin.beta, myosin.d0
        p, t, f = mesh.p, mesh.t, mesh.facets
        nt = t.shape[1]
        self.n_cells = nt

        # velocity dofs at vertices and facet midpoints
        self.vertex_vdofs = vb.nodal_dofs.T  # (nv, 2)
        fd = vb.facet_dofs
        self.facet_vdofs = fd.T if fd.shape[0] == 2 else None  # P2: (nf, 2); P1: None
        if self.facet_vdofs is None and vb.elem.elem.__class__ is not ElementTriP1:
            raise ValueError("FEMMyosin needs a P1 or P2 Lagrange vector velocity basis")

        # geometry: facet normals pointing out of f2t[0], lengths, areas
        self.f2t = mesh.f2t
        edge = p[:, f[1]] - p[:, f[0]]
        self.flen = np.linalg.norm(edge, axis=0)
        n = np.array([edge[1], -edge[0]]) / self.flen
        cen = p[:, t].mean(axis=1)
        mid = 0.5 * (p[:, f[0]] + p[:, f[1]])
        flip = ((mid - cen[:, self.f2t[0]]) * n).sum(axis=0) < 0
        n[:, flip] *= -1
        self.normals = n
        self.interior = self.f2t[1] >= 0
        A = 0.5 * np.abs((p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
                         - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]]))
        self.areas = A

        # spaces and matrices
        self.m_basis = Basis(mesh, dg_element(dg_order), intorder=4)
        self.b_basis = Basis(mesh, ElementTriP1() if free_order == 1 else ElementTriP2(), intorder=4)
        self._vq = Basis(mesh, vb.elem, intorder=4)  # velocity at the DG quadrature points
        self.Mm = asm(_mass, self.m_basis).tocsr()
        self.Mb = asm(_mass, self.b_basis).tocsr()
        self.Kb = asm(_laplace, self.b_basis).tocsr()
        self.Cmb = asm(_mass, self.b_basis, self.m_basis).tocsr()  # rows: m tests, cols: b trials
        self.wm = np.asarray(self.Mm.sum(axis=0)).ravel()  # ∫ m = wm · m
        self.wb = np.asarray(self.Mb.sum(axis=0)).ravel()
        self.n_m, self.n_b = self.m_basis.N, self.b_basis.N
        self._cn: dict[float, tuple] = {}

        if dg_order == 1:
            # vertex k of triangle e <-> DG dof 3e + k (checked)
            assert np.array_equal(self.m_basis.element_dofs, np.arange(3 * nt).reshape(nt, 3).T)
            inv = np.array([[3.0, -1, -1], [-1, 3, -1], [-1, -1, 3]])
            self._Minv_local = 3.0 * inv[None] / A[:, None, None]
            # local index of each facet's end vertices in both neighbours
            self._loc = np.full((2, 2, f.shape[1]), -1, dtype=np.int64)  # [side, end, facet]
            for side in range(2):
                e = self.f2t[side]
                ok = e >= 0
                for end in range(2):
                    k = np.argmax(t[:, e[ok]] == f[end, ok], axis=0)
                    self._loc[side, end, ok] = k
            # DG basis values and gradients at the quadrature points
            self._phi = np.array([np.asarray(self.m_basis.basis[k][0]) for k in range(3)])  # (3, nt, nq)
            self._dphi = np.array([self.m_basis.basis[k][0].grad for k in range(3)])  # (3, 2, nt, nq)

    # -- velocity on facets ------------------------------------------------------------------

    def _facet_nodal(self, u):
        """(u at facet start, midpoint, end), each (nf, 2)."""
        u = np.asarray(u)
        uv = u[self.vertex_vdofs]
        ua, ub = uv[self.mesh.facets[0]], uv[self.mesh.facets[1]]
        um = u[self.facet_vdofs] if self.facet_vdofs is not None else 0.5 * (ua + ub)
        return ua, um, ub

    def facet_fluxes(self, u) -> np.ndarray:
        """∫_f u·n ds for every facet, n pointing out of f2t[0] (exact for P1/P2 velocity)."""
        ua, um, ub = self._facet_nodal(u)
        un = ((ua + 4.0 * um + ub) * self.normals.T).sum(axis=1)
        return self.flen * un / 6.0

    def _facet_un_gauss(self, u):
        """u·n at the 3 Gauss points of each facet: (nf, 3)."""
        ua, um, ub = self._facet_nodal(u)
        s = _GAUSS_S[None, :, None]
        uq = (ua[:, None] * (1 - s) * (1 - 2 * s) + um[:, None] * 4 * s * (1 - s) + ub[:, None] * s * (2 * s - 1))
        return (uq * self.normals.T[:, None, :]).sum(axis=2)

    def _outflow(self, u) -> np.ndarray:
        """Σ over the facets of each triangle of its outgoing flux."""
        if self.dg_order == 0:
            phi = self.facet_fluxes(u)
            pos, neg = np.maximum(phi, 0.0), np.maximum(-phi, 0.0)
        else:
            un = self._facet_un_gauss(u)
            pos = self.flen * (np.maximum(un, 0.0) * _GAUSS_W).sum(axis=1)
            neg = self.flen * (np.maximum(-un, 0.0) * _GAUSS_W).sum(axis=1)
        out = np.bincount(self.f2t[0], pos, minlength=self.n_cells)
        out += np.bincount(self.f2t[1][self.interior], neg[self.interior], minlength=self.n_cells)
        return out

    def stable_dt(self, u) -> float:
        """P0: min |K| / Σ outgoing facet fluxes (forward Euler keeps m ≥ 0 and is stable);
        P1-DG: P1DG_CFL_FRACTION of that (SSP-RK2)."""
        out = self._outflow(u)
        with np.errstate(divide="ignore"):
            dt = np.where(out > 0, self.areas / np.where(out > 0, out, 1.0), np.inf).min()
        return float(dt if self.dg_order == 0 else P1DG_CFL_FRACTION * dt)

    # -- advection ---------------------------------------------------------------------------

    def _advect_p0(self, m, u, dt):
        phi = self.facet_fluxes(u)
        t0, t1 = self.f2t
        mup = np.where(phi > 0, m[t0], np.where(self.interior, m[np.maximum(t1, 0)], 0.0))
        F = phi * mup
        dm = -np.bincount(t0, F, minlength=self.n_cells)
        dm += np.bincount(t1[self.interior], F[self.interior], minlength=self.n_cells)
        return m + dt * dm / self.areas

    def advection_matrix(self, u) -> sp.csr_matrix:
        """P1-DG: G with (M dm/dt) = G m for the upwind discretisation of −div(u m)."""
        nt = self.n_cells
        # volume: ∫_K m u·∇φ_i
        uq = np.asarray(self._vq.interpolate(u))  # (2, nt, nq)
        dx = self.m_basis.dx  # (nt, nq)
        udphi = np.einsum("ceq,iceq->ieq", uq, self._dphi)  # u·∇φ_i: (3, nt, nq)
        V = np.einsum("ieq,jeq,eq->eij", udphi, self._phi, dx)  # (nt, 3, 3)
        e = np.arange(nt)
        rows = [np.repeat(3 * e[:, None] + np.arange(3)[None, :], 3, axis=1).ravel()]
        cols = [np.tile(3 * e[:, None] + np.arange(3)[None, :], (1, 3)).ravel()]
        vals = [V.ravel()]
        # facets: −∫_f (u·n_K) m_up φ_i
        un = self._facet_un_gauss(u)  # (nf, 3)
        s = _GAUSS_S
        lin = np.array([1 - s, s])  # (end, q): basis of end vertex along the facet
        wq = self.flen[:, None] * _GAUSS_W[None, :]
        t0, t1 = self.f2t
        for up_side in (0, 1):
            flow = np.where(un > 0, un, 0.0) if up_side == 0 else np.where(un < 0, un, 0.0)
            ok = np.ones_like(self.interior) if up_side == 0 else self.interior
            for test_side, sign in ((0, -1.0), (1, 1.0)):
                okk = ok & (self.interior if test_side == 1 else True)
                eu, et = self.f2t[up_side][okk], self.f2t[test_side][okk]
                for a in range(2):  # test end
                    for bnd in range(2):  # trial end
                        w = sign * (flow[okk] * wq[okk] * lin[a] * lin[bnd]).sum(axis=1)
                        rows.append(3 * et + self._loc[test_side, a, okk])
                        cols.append(3 * eu + self._loc[up_side, bnd, okk])
                        vals.append(w)
        G = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(3 * nt, 3 * nt))
        return G.tocsr()

    def _minv(self, r):
        return np.einsum("eij,ej->ei", self._Minv_local, r.reshape(-1, 3)).ravel()

    def _advect_p1(self, m, u, dt):
        u = np.asarray(u, dtype=float)
        cached = getattr(self, "_G_cache", None)
        if cached is not None and cached[0].shape == u.shape and np.array_equal(cached[0], u):
            G = cached[1]
        else:
            G = self.advection_matrix(u)
            self._G_cache = (u.copy(), G)
        m1 = m + dt * self._minv(G @ m)
        return 0.5 * m + 0.5 * (m1 + dt * self._minv(G @ m1))

    def advect(self, m, u, dt):
        """m after one explicit advection step (no CFL check)."""
        m = np.asarray(m, dtype=float)
        return self._advect_p0(m, u, dt) if self.dg_order == 0 else self._advect_p1(m, u, dt)

    # -- exchange and diffusion --------------------------------------------------------------

    def _cn_system(self, dt):
        key = float(dt)
        if key not in self._cn:
            a, be, d0 = self.alpha, self.beta, self.d0
            L = sp.bmat([[-a * self.Mm, be * self.Cmb], [a * self.Cmb.T, -be * self.Mb - d0 * self.Kb]]).tocsc()
            M = sp.block_diag([self.Mm, self.Mb]).tocsc()
            lhs = (M - 0.5 * dt * L).tocsc()
            rhs = (M + 0.5 * dt * L).tocsr()
            if len(self._cn) > 8:
                self._cn.clear()
            self._cn[key] = (spla.splu(lhs), rhs)
        return self._cn[key]

    def react_diffuse(self, m, b, dt):
        """Crank–Nicolson step of the exchange and the free-myosin diffusion."""
        if self.alpha == 0 and self.beta == 0 and self.d0 == 0:
            return m, b
        lu, rhs = self._cn_system(dt)
        x = lu.solve(rhs @ np.concatenate([m, b]))
        return x[: self.n_m], x[self.n_m:]

    # -- the interface -----------------------------------------------------------------------

    def step(self, m, b, u, dt):
        sdt = self.stable_dt(u)
        if dt > sdt * (1 + 1e-12):
            raise CFLError(dt, sdt, " (FEM, P%d-DG)" % self.dg_order)
        m = self.advect(m, u, dt)
        return self.react_diffuse(m, np.asarray(b, dtype=float), dt)

    def initial(self, myosin=None):
        """(m, b): m the L2 projection of the bound spots onto the DG space (cell averages for
        P0), b the free spots interpolated at the Lagrange nodes; or read from myosin.from_file
        (a femfib checkpoint.npz in this representation)."""
        from femfib.scene import density

        myosin = self.myosin if myosin is None else myosin
        if getattr(myosin, "from_file", None):
            from femfib.network import read_saved_myosin

            return read_saved_myosin(myosin.from_file, (self.n_m,), (self.n_b,))
        m = self.project_bound(lambda x, y: density(myosin.bound, x, y))
        xb = self.b_basis.doflocs
        b = density(myosin.free, xb[0], xb[1]).astype(float)
        return m, b

    def project_bound(self, f) -> np.ndarray:
        """L2 projection of f(x, y) onto the bound-myosin DG space."""
        qb = Basis(self.mesh, self.m_basis.elem, intorder=8)
        x = np.asarray(qb.global_coordinates())
        fx = f(x[0], x[1])
        if self.dg_order == 0:
            return (fx * qb.dx).sum(axis=1) / self.areas
        phi = np.array([np.asarray(qb.basis[k][0]) for k in range(3)])
        r = np.einsum("keq,eq->ek", phi, fx * qb.dx).ravel()
        return self._minv(r)

    def total(self, m, b) -> float:
        return float(self.wm @ m + self.wb @ b)

    def maxima(self, m, b) -> tuple[float, float]:
        return float(np.max(m)), float(np.max(b))

    def cell_values(self, m) -> np.ndarray:
        """m averaged per triangle (n_cells,)."""
        m = np.asarray(m)
        return m if self.dg_order == 0 else m.reshape(-1, 3).mean(axis=1)

    def values_at_vertices(self, m, b) -> tuple[np.ndarray, np.ndarray]:
        """(m, b) at the mesh vertices: m area-weighted over the triangles around each vertex
        (P1-DG: of each triangle's own vertex value), b its nodal values."""
        t = self.mesh.t
        nv = self.mesh.p.shape[1]
        m = np.asarray(m)
        mv = np.broadcast_to(m[None, :], (3, self.n_cells)) if self.dg_order == 0 else m.reshape(-1, 3).T
        w = np.bincount(t.ravel(), np.tile(self.areas, 3), minlength=nv)
        num = np.bincount(t.ravel(), (mv * self.areas[None, :]).ravel(), minlength=nv)
        return num / w, np.asarray(b)[self.b_basis.nodal_dofs[0]]
