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
       (P1-DG, upwinding pointwise at 3 Gauss points per facet, conservative likewise), explicit.
       P1-DG is limited after each stage (``limiter="vertex"``, :mod:`femfib.network.dg_advection`:
       a vertex-based slope limiter and Zhang–Shu's positivity scaling about the cell means), so
       m ≥ 0 everywhere; ``limiter="none"`` keeps the unlimited scheme. ``stable_dt(u)``: P0 the
       positivity bound |K| / Σ outflow (sharp: every m ≥ 0 stays ≥ 0, and not above it); limited
       P1-DG the sharp bound that keeps every cell mean ≥ 0 under one forward Euler stage
       (0.65–0.72 of P0's on the tests' flows; on the tests' rotated bump, level 4, the L2 error
       is 4.51e-3 from 0.5× to 1.5× it, 6.7e-3 at 2×, and the scheme is unstable at 3×);
       unlimited P1-DG 0.3 of P0's. A longer step dt is taken as n = ⌈dt / stable_dt(u)⌉ equal
       substeps (``last_substeps`` = n).
    2. exchange and diffusion for (m, b) over the whole dt, linear with constant coefficients:
       Crank–Nicolson on the block system with consistent mass matrices. The bound block is
       Mm (block diagonal), so m⁺ is eliminated exactly and the free myosin solves the SPD Schur
       complement S b⁺ = g, S = (1 + dtβ/2) Mb + (dt d0/2) Kb − c Cᵀ Mm⁻¹ C (c < dtβ/2), a small
       perturbation of the mass matrix: Jacobi-preconditioned CG warm-started from b, to a
       relative residual ``free_tol`` (``free_solver="cg"``, no factorisation, any dt; S is
       refilled on a fixed sparsity pattern when dt changes). The CN matrix has zero column sums,
       so the exact solution keeps ∫(m + b); the CG residual r changes it by Σ r, which a final
       correction along the constant mode removes (the S-orthogonal projection of the error on
       the constants: it lowers the error's S-norm and restores ∫(m + b) to round-off).
       ``free_solver="direct"`` keeps the sparse LU of the block system, factored per dt value.
       Limited P1-DG: the exchange brings b's vertex values into m, and the CN free myosin (not
       positivity-preserving) can dip below 0 in a steep spot's tails; m then passes through the
       positivity scaling (each cell mean kept), which restores m ≥ 0 wherever the mean is ≥ 0.
       Step 1 changes ∫(m + b) only by the outflow.
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
from skfem import Basis, BilinearForm, ElementTriP1, ElementTriP2, asm
from skfem.helpers import dot, grad

from femfib.network import substep_count
from femfib.network.dg import dg_element
from femfib.network.dg_advection import LIMITERS, DG1Advection
from femfib.network.dg_upwind import EDGE_GAUSS_RULE

__all__ = ["FEMMyosin", "P1DG_CFL_FRACTION", "P1DG_POSITIVITY_FRACTION", "FREE_SOLVERS", "LIMITERS"]

#: how the Crank–Nicolson exchange–diffusion system is solved
FREE_SOLVERS = ("cg", "direct")
#: CG iterations after which a step's exchange–diffusion system is solved directly instead
CG_MAX_ITERATIONS = 500

#: P1-DG without a limiter (``limiter="none"``): this fraction of the P0 (forward Euler) limit |K| / Σ outflow.
P1DG_CFL_FRACTION = 0.3
#: limited P1-DG: this fraction of the sharp mean-positivity bound (dg_upwind.UpwindDG1.mean_positivity_dt)
P1DG_POSITIVITY_FRACTION = 1.0

_GAUSS_S = 0.5 + 0.5 * np.array([-np.sqrt(3 / 5), 0.0, np.sqrt(3 / 5)])
_GAUSS_W = np.array([5 / 18, 8 / 18, 5 / 18])


@BilinearForm
def mass(u, v, w):
    return u * v


@BilinearForm
def laplace(u, v, w):
    return dot(grad(u), grad(v))


def jacobi_cg(S, g, x0, dinv, rtol, maxiter):
    """Jacobi-preconditioned CG on the symmetric positive definite S from x0, until
    ‖g − S x‖ ≤ rtol ‖g‖ (scipy's test): (x, iterations, converged)."""
    x = np.array(x0, dtype=float)
    r = g - S @ x
    target = rtol * np.linalg.norm(g)
    if np.linalg.norm(r) <= target:
        return x, 0, True
    z = dinv * r
    p = z.copy()
    rz = r @ z
    for k in range(1, maxiter + 1):
        q = S @ p
        step = rz / (p @ q)
        x += step * p
        r -= step * q
        if np.linalg.norm(r) <= target:
            return x, k, True
        z = dinv * r
        rz, rz_old = r @ z, rz
        p *= rz / rz_old
        p += z
    return x, maxiter, False


def schur_cn_operators(cache, pattern, dM, dK, dQ, diag, dt, alpha, beta, d0):
    """The Crank–Nicolson step's Schur complement on the free myosin and its right-hand side
    operator, with a = dt α/2, β' = dt β/2, d' = dt d0/2, c = a β'/(1 + a):

        S = (1 + β') Mb + d' Kb − c Q,     T = (1 − β') Mb − d' Kb + c Q,

    on one sparsity pattern (data dM, dK, dQ), and S's inverse diagonal (entries `diag`):
    (S, T, 1/diag S), kept in `cache` per dt."""
    key = float(dt)
    if key not in cache:
        a, be, dd = 0.5 * dt * alpha, 0.5 * dt * beta, 0.5 * dt * d0
        c = a * be / (1 + a)
        S = sp.csr_matrix(((1 + be) * dM + dd * dK - c * dQ, pattern.indices, pattern.indptr), shape=pattern.shape)
        T = sp.csr_matrix(((1 - be) * dM - dd * dK + c * dQ, pattern.indices, pattern.indptr), shape=pattern.shape)
        if len(cache) > 8:
            cache.clear()
        cache[key] = (S, T, 1.0 / S.data[diag])
    return cache[key]


def _upwind_p0_change(m, phi, f2t, interior, measure):
    """Σ over a cell's facets of the upwind fluxes into it (facet fluxes phi outward from the facet's
    first cell f2t[0]; f2t[1] the second, < 0 on the boundary, where nothing flows in)."""
    t0, t1 = f2t
    mup = np.where(phi > 0, m[t0], np.where(interior, m[np.maximum(t1, 0)], 0.0))
    F = phi * mup
    dm = -np.bincount(t0, F, minlength=len(measure))
    dm += np.bincount(t1[interior], F[interior], minlength=len(measure))
    return dm


def upwind_p0_outflow(m, phi, f2t, interior) -> float:
    """The rate at which P0 myosin leaves through the boundary facets: Σ over them of the outgoing
    flux times the inside cell's m (nothing flows in) — what the upwind step loses per unit time."""
    boundary = ~interior
    return float(np.dot(np.maximum(phi[boundary], 0.0), m[f2t[0][boundary]]))


def upwind_p0_step(m, phi, f2t, interior, measure, dt):
    """m after one forward Euler upwind step of P0 myosin (2D or 3D): facet fluxes phi (outward from
    the facet's first cell f2t[0]; f2t[1] the second, < 0 on the boundary, where nothing flows in),
    cell areas or volumes ``measure``."""
    return m + dt * _upwind_p0_change(m, phi, f2t, interior, measure) / measure


def upwind_p0_rate(m, phi, f2t, interior, measure):
    """−div(u m) of the upwind P0 fluxes per unit area or volume: the rate of change the forward
    Euler step takes (exactly: the step is linear in dt)."""
    return _upwind_p0_change(m, phi, f2t, interior, measure) / measure


class FEMMyosin(DG1Advection):
    """Bound (DG) and free (continuous) myosin on a skfem.MeshTri.

    ``velocity_basis``: the network's vector CellBasis (or the FEMNetwork itself); the velocity
    ``u`` passed to ``step`` and ``stable_dt`` is a dof vector of that basis (P1 or P2 Lagrange).
    ``free_solver``: "cg" (the default) or "direct"; ``free_tol``: CG's relative residual.
    ``last_substeps``: advection substeps of the last ``step``; ``last_cg_iterations``: CG
    iterations of its exchange–diffusion solve.

    The default ``free_tol`` = 1e-10 keeps the solver error per step 1e-10 relative: over the
    5·10⁴ steps of the longest runs (the flagship at dt = 1e-3) at most 5·10⁻⁶, far below the
    splitting's own O(dt) error.
    """

    def __init__(
        self,
        mesh,
        myosin,
        velocity_basis,
        dg_order: int = 0,
        free_order: int = 1,
        free_solver: str = "cg",
        free_tol: float = 1e-10,
        limiter: str = "vertex",
    ):
        if limiter not in LIMITERS:
            raise ValueError(f"P1-DG limiter must be one of {', '.join(LIMITERS)}, got {limiter!r}")
        if free_solver not in FREE_SOLVERS:
            raise ValueError(f"free-myosin solver must be one of {', '.join(FREE_SOLVERS)}, got {free_solver!r}")
        if not 0 < free_tol < 1:
            raise ValueError(f"free-myosin solver tolerance must be in (0, 1), got {free_tol!r}")
        self.free_solver, self.free_tol = free_solver, float(free_tol)
        self.last_substeps = 1
        self.last_outflow = 0.0  # bound myosin that left through the boundary in the last step
        self.last_cg_iterations = 0
        self._schur = None
        self._schur_ops = {}  # dt -> (S, T, 1/diag S) of the CN Schur complement
        if dg_order not in (0, 1):
            raise ValueError(f"bound-myosin DG order must be 0 or 1, got {dg_order}")
        if free_order not in (1, 2):
            raise ValueError(f"free-myosin order must be 1 or 2, got {free_order}")
        vb = getattr(velocity_basis, "basis", velocity_basis)
        self.mesh, self.myosin, self.dg_order = mesh, myosin, dg_order
        self.alpha, self.beta, self.d0 = myosin.alpha, myosin.beta, myosin.d0
        nt = mesh.t.shape[1]
        self.n_cells = nt

        # velocity dofs at vertices and facet midpoints
        self.vertex_vdofs = vb.nodal_dofs.T  # (nv, 2)
        self._n_udofs = vb.N
        self._flux_op = self._gauss_ops = None  # sparse u ↦ facet fluxes, built on first use
        fd = vb.facet_dofs
        self.facet_vdofs = fd.T if fd.shape[0] == 2 else None  # P2: (nf, 2); P1: None
        if self.facet_vdofs is None and vb.elem.elem.__class__ is not ElementTriP1:
            raise ValueError("FEMMyosin needs a P1 or P2 Lagrange vector velocity basis")

        # geometry: facet normals pointing out of f2t[0], lengths, areas
        self.f2t = mesh.f2t
        self.interior = self.f2t[1] >= 0
        self._facet_geometry(mesh)
        A = self.areas

        # spaces and matrices
        self.free_order, self.velocity_element = free_order, vb.elem
        self.Mm = asm(mass, self.m_basis).tocsr()
        self.Mb = asm(mass, self.b_basis).tocsr()
        self.Kb = asm(laplace, self.b_basis).tocsr()
        self.Cmb = asm(mass, self.b_basis, self.m_basis).tocsr()  # rows: m tests, cols: b trials
        self._CmbT = self.Cmb.T.tocsr()  # b tests, m trials: used every step
        self.wm = np.asarray(self.Mm.sum(axis=0)).ravel()  # ∫ m = wm · m
        self.wb = np.asarray(self.Mb.sum(axis=0)).ravel()
        self.n_m, self.n_b = self.m_basis.N, self.b_basis.N
        self._cn: dict[float, tuple] = {}

        self.limiter = limiter
        if dg_order == 1:  # vertex k of triangle e <-> DG dof 3e + k (checked there)
            self.setup_dg1(mesh, A, EDGE_GAUSS_RULE[0], self._vq, self.m_basis, limiter)

    @functools.cached_property
    def m_basis(self):
        return Basis(self.mesh, dg_element(self.dg_order), intorder=4)

    @functools.cached_property
    def b_basis(self):
        return Basis(self.mesh, ElementTriP1() if self.free_order == 1 else ElementTriP2(), intorder=4)

    @functools.cached_property
    def _vq(self):
        """The velocity basis at the DG quadrature points."""
        return Basis(self.mesh, self.velocity_element, intorder=4)

    def on_moved_mesh(self, mesh, Mb, Kb, Cmb, schur) -> FEMMyosin:
        """This P0 transport (free myosin P1) on `mesh`, the same triangles with their vertices moved: the
        topology shared, the facet geometry and the areas recomputed, the free myosin's mass Mb and
        stiffness Kb, the coupling Cmb and the Schur complement's parts ``schur`` (pattern, data of Mb,
        Kb, Q, diagonal positions) assembled elsewhere (:class:`femfib.network.moving_mesh.MovingP1`)."""
        if self.dg_order != 0 or self.free_order != 1:
            raise ValueError("a transport is moved in closed form for P0 bound and P1 free myosin only")
        new = object.__new__(FEMMyosin)
        keep = ("free_solver", "free_tol", "dg_order", "free_order", "velocity_element", "myosin", "alpha")
        keep += ("beta", "d0", "n_cells", "vertex_vdofs", "_n_udofs", "facet_vdofs", "f2t", "interior", "limiter")
        keep += ("n_m", "n_b", "_flip")
        new.__dict__.update({k: self.__dict__[k] for k in keep})
        new.mesh = mesh
        new.last_substeps, new.last_outflow, new.last_cg_iterations = 1, 0.0, 0
        new._schur_ops, new._cn = {}, {}
        new._flux_op = new._gauss_ops = None
        new._facet_geometry(mesh)
        new.Mm = sp.diags(new.areas).tocsr()
        new.Mb, new.Kb, new.Cmb = Mb, Kb, Cmb
        new._CmbT = Cmb.T.tocsr()
        new.wm = new.areas.copy()
        new.wb = np.asarray(Mb.sum(axis=0)).ravel()
        new._schur = schur
        return new

    def _facet_geometry(self, mesh) -> None:
        """The facets' lengths and unit normals (out of f2t[0]) and the triangles' areas at the mesh's
        vertex positions."""
        p, t, f = mesh.p, mesh.t, mesh.facets
        edge = p[:, f[1]] - p[:, f[0]]
        self.flen = np.linalg.norm(edge, axis=0)
        n = np.array([edge[1], -edge[0]]) / self.flen
        if getattr(self, "_flip", None) is None:  # which normals to turn: the triangles' property
            cen = p[:, t].mean(axis=1)
            mid = 0.5 * (p[:, f[0]] + p[:, f[1]])
            self._flip = ((mid - cen[:, self.f2t[0]]) * n).sum(axis=0) < 0
        n[:, self._flip] *= -1
        self.normals = n
        self.areas = 0.5 * np.abs(
            (p[0, t[1]] - p[0, t[0]]) * (p[1, t[2]] - p[1, t[0]])
            - (p[0, t[2]] - p[0, t[0]]) * (p[1, t[1]] - p[1, t[0]])
        )

    # -- velocity on facets ------------------------------------------------------------------

    def _normal_velocity_operator(self, wa, wm, wb) -> sp.csr_matrix:
        """Sparse (nf × velocity dofs) map u ↦ Σ_node w_node (u_node · n) per facet, the nodes being
        its start vertex, midpoint and end vertex (P1 velocity: the midpoint is the mean of the ends)."""
        nf = self.mesh.facets.shape[1]
        dofs_v = self.vertex_vdofs
        nodes = [(dofs_v[self.mesh.facets[0]], wa), (dofs_v[self.mesh.facets[1]], wb)]
        if self.facet_vdofs is not None:
            nodes.append((self.facet_vdofs, wm))
        else:
            nodes = [(d, w + 0.5 * wm) for d, w in nodes]
        rows, cols, vals = [], [], []
        for dofs, w in nodes:
            for c in range(2):
                rows.append(np.arange(nf))
                cols.append(dofs[:, c])
                vals.append(w * self.normals[c])
        return sp.csr_matrix(
            (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(nf, self._n_udofs)
        )

    def facet_fluxes(self, u) -> np.ndarray:
        """∫_f u·n ds for every facet, n pointing out of f2t[0] (exact for P1/P2 velocity: Simpson)."""
        if self._flux_op is None:
            self._flux_op = self._normal_velocity_operator(self.flen / 6, 4 * self.flen / 6, self.flen / 6)
        return self._flux_op @ np.asarray(u)

    def _facet_un_gauss(self, u):
        """u·n at the 3 Gauss points of each facet: (nf, 3)."""
        if self._gauss_ops is None:
            self._gauss_ops = [
                self._normal_velocity_operator(
                    np.full_like(self.flen, (1 - s) * (1 - 2 * s)),
                    np.full_like(self.flen, 4 * s * (1 - s)),
                    np.full_like(self.flen, s * (2 * s - 1)),
                )
                for s in _GAUSS_S
            ]
        u = np.asarray(u)
        return np.stack([op @ u for op in self._gauss_ops], axis=1)

    def _outflow(self, u, phi=None) -> np.ndarray:
        """Σ over the facets of each triangle of its outgoing flux (``phi``: P0 facet fluxes, if known)."""
        if self.dg_order == 0:
            phi = self.facet_fluxes(u) if phi is None else phi
            pos, neg = np.maximum(phi, 0.0), np.maximum(-phi, 0.0)
        else:
            un = self._facet_un_gauss(u)
            pos = self.flen * (np.maximum(un, 0.0) * _GAUSS_W).sum(axis=1)
            neg = self.flen * (np.maximum(-un, 0.0) * _GAUSS_W).sum(axis=1)
        out = np.bincount(self.f2t[0], pos, minlength=self.n_cells)
        out += np.bincount(self.f2t[1][self.interior], neg[self.interior], minlength=self.n_cells)
        return out

    def stable_dt(self, u, phi=None) -> float:
        """P0: min |K| / Σ outgoing facet fluxes. This is the positivity bound of the forward Euler
        upwind step, and sharp: the step's coefficient of m_K on itself is 1 − dt Σ out / |K|, its
        others are inflows (≥ 0), so every m ≥ 0 stays ≥ 0 up to this dt and the indicator of the
        limiting triangle goes negative above it (bounded, smooth data stay stable up to 1.88× it,
        measured in studies/stability_maps, but not m ≥ 0).
        Limited P1-DG: P1DG_POSITIVITY_FRACTION of the sharp bound that keeps every cell mean ≥ 0
        under one forward Euler stage (:meth:`femfib.network.dg_upwind.UpwindDG1.mean_positivity_dt`); the
        SSP-RK2 step keeps it, the limiter then makes every vertex value ≥ 0.
        Unlimited P1-DG: P1DG_CFL_FRACTION of the P0 bound (SSP-RK2; no positivity claim, L2-stable)."""
        if self.dg_order == 1 and self.limiter != "none":
            return P1DG_POSITIVITY_FRACTION * self.mean_positivity_dt(u)
        out = self._outflow(u, phi)
        with np.errstate(divide="ignore"):
            dt = np.where(out > 0, self.areas / np.where(out > 0, out, 1.0), np.inf).min()
        return float(dt if self.dg_order == 0 else P1DG_CFL_FRACTION * dt)

    # -- advection ---------------------------------------------------------------------------

    def _advect_p0(self, m, u, dt, phi=None):
        phi = self.facet_fluxes(u) if phi is None else phi
        return upwind_p0_step(m, phi, self.f2t, self.interior, self.areas, dt)

    def facet_rule(self, u):
        """(u·n at the facets' Gauss points (nf, 3), their weights times the facet length (nf, 3))."""
        return self._facet_un_gauss(u), self.flen[:, None] * _GAUSS_W[None, :]

    def _advect_p1(self, m, u, dt):
        """One SSP-RK2 (Heun) step of the upwind P1-DG scheme, limited after each stage (unless
        ``limiter="none"``)."""
        return self.ssp_rk2_step(m, u, dt)

    @property
    def advection_rate(self):
        """(m, u) ↦ −div(u m) of the semi-discrete upwind scheme: P0 per unit area
        (:func:`upwind_p0_rate`; the forward Euler step's exact rate), P1-DG M⁻¹ G(u) m (the
        unlimited rate; the limiter acts only where the solution is not smooth)."""
        if self.dg_order != 0:
            return self.dg1_rate
        return lambda m, u: upwind_p0_rate(
            np.asarray(m, float), self.facet_fluxes(u), self.f2t, self.interior, self.areas
        )

    def advect(self, m, u, dt):
        """m after one explicit advection step (no CFL check)."""
        m = np.asarray(m, dtype=float)
        return self._advect_p0(m, u, dt) if self.dg_order == 0 else self._advect_p1(m, u, dt)

    def advect_subcycled(self, m, u, dt):
        """m after time dt of advection in n = ⌈dt / stable_dt(u)⌉ equal substeps (``last_substeps``)."""
        m = np.asarray(m, dtype=float)
        phi = self.facet_fluxes(u) if self.dg_order == 0 else None
        n = substep_count(dt, self.stable_dt(u, phi), f" (FEM, P{self.dg_order}-DG)")
        self.last_substeps = n
        out = 0.0
        for _ in range(n):
            if self.dg_order == 0:
                out += dt / n * upwind_p0_outflow(m, phi, self.f2t, self.interior)
                m = self._advect_p0(m, u, dt / n, phi)
            else:
                m, lost = self.ssp_rk2_step_outflow(m, u, dt / n)
                out += lost
        self.last_outflow = out
        return m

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

    def _mm_inverse(self, r):
        """Mm⁻¹ r (Mm diagonal for P0, 3×3 blocks for P1-DG)."""
        return r / self.areas if self.dg_order == 0 else self.apply_mass_inverse(r)

    def _schur_parts(self):
        """Mb, Kb and Q = Cᵀ Mm⁻¹ C on one sparsity pattern: (pattern, data of Mb, Kb, Q, diagonal positions)."""
        if self._schur is None:
            Q = (self.Cmb.T @ (self._mm_inverse_matrix() @ self.Cmb)).tocsr()
            parts = [X.tocsr() for X in (self.Mb, self.Kb, Q)]
            for X in parts:
                X.sum_duplicates()
            ones = [sp.csr_matrix((np.ones(X.nnz), X.indices, X.indptr), shape=X.shape) for X in parts]
            pattern = (ones[0] + ones[1] + ones[2]).tocsr()  # positive data: no cancellation
            pattern.sum_duplicates()
            pattern.sort_indices()
            n = pattern.shape[0]
            keys = np.repeat(np.arange(n), np.diff(pattern.indptr)) * n + pattern.indices
            data = []
            for X in parts:
                xk = np.repeat(np.arange(n), np.diff(X.indptr)) * n + X.indices
                d = np.zeros(pattern.nnz)
                d[np.searchsorted(keys, xk)] = X.data
                data.append(d)
            diag = np.searchsorted(keys, np.arange(n) * n + np.arange(n))
            self._schur = (pattern, *data, diag)
        return self._schur

    def _mm_inverse_matrix(self) -> sp.csr_matrix:
        return sp.diags(1.0 / self.areas).tocsr() if self.dg_order == 0 else self.mass_inverse_matrix()

    def _react_diffuse_cg(self, m, b, dt):
        a, be = 0.5 * dt * self.alpha, 0.5 * dt * self.beta
        S, T, dinv = schur_cn_operators(self._schur_ops, *self._schur_parts(), dt, self.alpha, self.beta, self.d0)
        g = T @ b + (2 * a / (1 + a)) * (self._CmbT @ m)
        b1, self.last_cg_iterations, ok = jacobi_cg(S, g, b, dinv, self.free_tol, CG_MAX_ITERATIONS)
        if ok:
            m1 = ((1 - a) * m + be * self._mm_inverse(self.Cmb @ (b + b1))) / (1 + a)
        else:  # only for dt d0 / h² in the hundreds: solve that step directly
            lu, rhs = self._cn_system(dt)
            x = lu.solve(rhs @ np.concatenate([m, b]))
            m1, b1 = x[: self.n_m], x[self.n_m :]
        # conservative correction along the constants: b1 += δ, m1 += κ δ changes ∫(m + b) by (1 + κ)|Ω| δ
        kappa = be / (1 + a)
        defect = self.total(m, b) - self.total(m1, b1)
        delta = defect / ((1 + kappa) * self.wb.sum())
        return self.bound_positive(m1 + kappa * delta), b1 + delta

    def react_diffuse(self, m, b, dt):
        """Crank–Nicolson step of the exchange and the free-myosin diffusion."""
        if self.alpha == 0 and self.beta == 0 and self.d0 == 0:
            return m, b
        m, b = np.asarray(m, dtype=float), np.asarray(b, dtype=float)
        if self.free_solver == "cg":
            return self._react_diffuse_cg(m, b, dt)
        lu, rhs = self._cn_system(dt)
        x = lu.solve(rhs @ np.concatenate([m, b]))
        return self.bound_positive(x[: self.n_m]), x[self.n_m :]

    # -- the interface -----------------------------------------------------------------------

    def step(self, m, b, u, dt):
        """(m, b) after dt: advection with u held fixed (subcycled), then one CN step of dt."""
        m = self.advect_subcycled(m, u, dt)
        return self.react_diffuse(m, np.asarray(b, dtype=float), dt)

    def initial(self, myosin=None):
        """(m, b): m the L2 projection of the bound spots onto the DG space (cell averages for
        P0), b the free spots interpolated at the Lagrange nodes; or read from myosin.from_file
        (a femfib checkpoint.npz in this representation)."""
        from femfib.scene.data import density

        myosin = self.myosin if myosin is None else myosin
        if getattr(myosin, "from_file", None):
            from femfib.network import read_saved_myosin

            return read_saved_myosin(myosin.from_file, (self.n_m,), (self.n_b,))
        m = self.project_bound(lambda x, y: density(myosin.bound, x, y))
        if self.dg_order == 1 and self.limiter != "none":
            m = self.limit(m, slopes=False)  # the projection of a spot ≥ 0 may dip below 0 at a vertex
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
        return self.apply_mass_inverse(r)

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
