"""Myosin transport on the staggered grid (the paper's appendix B).

    ∂m/∂t = −div(u m) − α m + β b,      m = 0 where u·n < 0 (inflow),
    ∂b/∂t = d0 Δb + α m − β b,           ∂b/∂n = 0.

Each step is split (Lie, first order, the splitting the FD reference was validated with):

1. the bound myosin is advected by the first-order corner-transport-upwind (CTU) finite-volume
   scheme with the face velocities of the C grid, u held fixed. ``stable_dt(u)`` is the largest
   step that keeps m ≥ 0 for every m ≥ 0 (positivity, see :meth:`FDMyosin.stable_dt`); a longer
   step dt is taken as n = ⌈dt / stable_dt⌉ equal substeps (``last_substeps`` = n);
2. the linear exchange–diffusion system for (m, b) is advanced over the whole dt by one
   Crank–Nicolson step with the no-flux five-point Laplacian. That Laplacian is diagonalised by
   the orthonormal DCT-II, and the exchange is pointwise: the bound row gives m¹ cell by cell from
   b¹, which leaves one diagonal system per cosine mode for b¹, solved exactly for any dt in
   O(N log N) with one transform each way (``free_solver="dct"``);
   ``free_solver="direct"`` keeps the sparse LU of the block system, factored per dt value, for
   comparison.

Both parts conserve Σ (m + b) hx hy when no myosin leaves through the boundary: CTU exactly, the
CN step because the constant cosine mode carries the total and its 2×2 matrix has zero column
sums (the transforms' round-off in the total, about 1e-16 per step, is put back into b).
"""

from __future__ import annotations

import numpy as np
import scipy.fft
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femfib.network import read_saved_myosin, substep_count
from femfib.network.fd import StaggeredGrid
from femfib.scene.data import density

__all__ = ["FDMyosin", "FREE_SOLVERS"]

#: how the Crank–Nicolson exchange–diffusion system is solved
FREE_SOLVERS = ("dct", "direct")


def _donor_fluxes(plus: np.ndarray, minus: np.ndarray, c: np.ndarray, axis: int) -> np.ndarray:
    """Upwind fluxes u⁺ c_left + u⁻ c_right through the faces normal to `axis` (one more face than
    cells along it), with c = 0 beyond the boundary: plus, minus the face velocity's parts."""
    if axis == 0:
        F = minus * np.vstack([c, np.zeros((1, c.shape[1]))])
        F[1:] += plus[1:] * c
    else:
        F = minus * np.hstack([c, np.zeros((c.shape[0], 1))])
        F[:, 1:] += plus[:, 1:] * c
    return F


def _neumann_laplacian_1d(n: int, h: float) -> sp.csr_matrix:
    main = -2.0 * np.ones(n)
    main[0] = main[-1] = -1.0
    return sp.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1]) / h**2


def _neumann_eigenvalues_1d(n: int, h: float) -> np.ndarray:
    """Eigenvalues of :func:`_neumann_laplacian_1d`, in DCT-II order (eigenvector k: cos(πk(i + ½)/n))."""
    return -4.0 / h**2 * np.sin(0.5 * np.pi * np.arange(n) / n) ** 2


class FDMyosin:
    """Bound and free myosin on the cells of a :class:`StaggeredGrid`.

    ``free_solver``: "dct" (exact per-mode solve, any dt, the default) or "direct" (sparse LU of
    the block CN system, refactored whenever dt changes). ``last_substeps``: the number of CTU
    substeps the last ``step`` took (1 before any step and whenever dt ≤ ``stable_dt(u)``).
    """

    def __init__(self, grid: StaggeredGrid, myosin, free_solver: str = "dct"):
        if free_solver not in FREE_SOLVERS:
            raise ValueError(f"free-myosin solver must be one of {', '.join(FREE_SOLVERS)}, got {free_solver!r}")
        self.grid = grid
        self.myosin = myosin
        self.free_solver = free_solver
        g = grid
        self.laplacian = (
            sp.kron(_neumann_laplacian_1d(g.Nx, g.hx), sp.identity(g.Ny))
            + sp.kron(sp.identity(g.Nx), _neumann_laplacian_1d(g.Ny, g.hy))
        ).tocsr()
        # eigenvalues of the five-point Laplacian on the 2D DCT-II modes, shape (Nx, Ny)
        self.laplacian_eigenvalues = (
            _neumann_eigenvalues_1d(g.Nx, g.hx)[:, None] + _neumann_eigenvalues_1d(g.Ny, g.hy)[None, :]
        )
        self.last_substeps = 1
        self.last_outflow = 0.0  # bound myosin that left through the boundary in the last step
        self._cn_dt = None
        self._cn = None

    # initial data ---------------------------------------------------------------------
    def initial(self, myosin=None):
        myosin = myosin or self.myosin
        x, y = np.meshgrid(*self.grid.cell_centres(), indexing="ij")
        if myosin.from_file:
            return read_saved_myosin(myosin.from_file, x.shape, x.shape)
        return density(myosin.bound, x, y), density(myosin.free, x, y)

    # transport --------------------------------------------------------------------------
    def outflow_rates(self, w: np.ndarray, parts=None) -> tuple[np.ndarray, np.ndarray]:
        """Per cell, the x- and y-outflow rates (u⁺ on its right face + u⁻ on its left face)/hx
        and the same in y: shapes (Nx, Ny) (``parts``: ``_upwind_parts(w)``, if at hand)."""
        up, um, vp, vm = self._upwind_parts(w) if parts is None else parts
        ox = (up[1:, :] - um[:-1, :]) / self.grid.hx
        oy = (vp[:, 1:] - vm[:, :-1]) / self.grid.hy
        return ox, oy

    def stable_dt(self, w: np.ndarray, parts=None) -> float:
        """The largest dt for which one CTU step keeps every m ≥ 0 non-negative:

            dt · max over cells of max(out_x, out_y) ≤ 1,

        with out_x the cell's x-outflow rate (``outflow_rates``). Written out, the CTU update of
        cell (i, j) has the coefficient (1 − dt out_x)(1 − dt out_y) on its own value, coefficients
        in_x (1 − dt (out_y + out_y of the upwind neighbour)/2) (and the same with x, y swapped) on
        its side neighbours and products of inflow rates on its corners: all are ≥ 0 under this
        bound, and the first is < 0 just above it, so the bound is sharp for positivity. For a
        uniform velocity it is the paper's max(|u| dt/hx, |v| dt/hy) ≤ 1; it is looser where the
        flow converges (contraction) and tighter where it diverges, where the paper's bound lets
        donor cells go negative.
        """
        ox, oy = self.outflow_rates(w, parts)
        rate = max(ox.max(), oy.max())
        return np.inf if rate == 0 else 1.0 / rate

    def _upwind_parts(self, w: np.ndarray):
        u, v = self.grid.split(w)
        return np.maximum(u, 0), np.minimum(u, 0), np.maximum(v, 0), np.minimum(v, 0)

    def advect(self, m: np.ndarray, w: np.ndarray, dt: float, parts=None) -> np.ndarray:
        """One CTU step of ∂m/∂t + div(u m) = 0 with inflow m = 0 (``parts``: ``_upwind_parts(w)``)."""
        return self.advect_outflow(m, w, dt, parts)[0]

    def advect_outflow(self, m: np.ndarray, w: np.ndarray, dt: float, parts=None) -> tuple[np.ndarray, float]:
        """(m after one CTU step, the amount of myosin that left through the grid's edges in it: dt
        times the fluxes through the boundary faces, corner corrections included)."""
        g = self.grid
        up, um, vp, vm = self._upwind_parts(w) if parts is None else parts
        hx, hy = g.hx, g.hy
        # donor-cell fluxes through every face; the cell beyond a boundary face holds m = 0
        F = _donor_fluxes(up, um, m, axis=0)  # (Nx+1, Ny)
        G = _donor_fluxes(vp, vm, m, axis=1)  # (Nx, Ny+1)
        # transverse (corner) corrections: the upwind state moved by half the transverse flux
        # difference of its cell (zero beyond the boundary)
        dGy = np.diff(G, axis=1) * (0.5 * dt / hy)
        dFx = np.diff(F, axis=0) * (0.5 * dt / hx)
        F -= _donor_fluxes(up, um, dGy, axis=0)
        G -= _donor_fluxes(vp, vm, dFx, axis=1)
        lost = dt * (hy * (F[-1].sum() - F[0].sum()) + hx * (G[:, -1].sum() - G[:, 0].sum()))
        out = np.diff(F, axis=0)
        out *= -dt / hx
        out -= np.diff(G, axis=1) * (dt / hy)
        out += m
        return out, float(lost)

    def advection_rate(self, m: np.ndarray, w: np.ndarray) -> np.ndarray:
        """−div(u m) of the donor-cell fluxes (inflow m = 0): the rate of change the CTU step tends to
        as dt → 0 (its corner corrections are O(dt))."""
        up, um, vp, vm = self._upwind_parts(w)
        F = _donor_fluxes(up, um, m, axis=0)
        G = _donor_fluxes(vp, vm, m, axis=1)
        return -(np.diff(F, axis=0) / self.grid.hx + np.diff(G, axis=1) / self.grid.hy)

    def advect_subcycled(self, m: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
        """m after time dt of CTU advection in n = ⌈dt / stable_dt(w)⌉ equal substeps (``last_substeps``)."""
        parts = self._upwind_parts(w)
        n = substep_count(dt, self.stable_dt(w, parts), " (corner transport upwind, dt · cell outflow rate ≤ 1)")
        self.last_substeps = n
        self.last_outflow = 0.0
        for _ in range(n):
            m, lost = self.advect_outflow(m, w, dt / n, parts)
            self.last_outflow += lost
        return m

    # exchange and diffusion -----------------------------------------------------------------
    def _crank_nicolson(self, dt: float):
        if self._cn_dt != dt:
            my = self.myosin
            n = self.grid.n_cells
            I = sp.identity(n)
            K = sp.bmat([[-my.alpha * I, my.beta * I], [my.alpha * I, my.d0 * self.laplacian - my.beta * I]]).tocsc()
            E = sp.identity(2 * n, format="csc")
            self._cn = (spla.splu((E - 0.5 * dt * K).tocsc()), (E + 0.5 * dt * K).tocsr())
            self._cn_dt = dt
        return self._cn

    def _cn_free_modes(self, dt: float):
        """The coefficients of the CN step written for b alone (see :meth:`react_diffuse`), with
        h = dt/2 and c = 1/(1 + hα): those of m and b in b¹'s right-hand side (2hαc, 1 − hβc),
        of its Laplacian (h d0), the per-mode divisor 1 + hβc − h d0 λ, and those of m and b + b¹
        in m¹ (c(1 − hα), c hβ)."""
        if self._cn_dt != dt:
            my = self.myosin
            h = 0.5 * dt
            c = 1.0 / (1.0 + h * my.alpha)
            self._cn = (
                2.0 * h * my.alpha * c,
                1.0 - h * my.beta * c,
                h * my.d0,
                1.0 + h * my.beta * c - h * my.d0 * self.laplacian_eigenvalues,
                c * (1.0 - h * my.alpha),
                c * h * my.beta,
            )
            self._cn_dt = dt
        return self._cn

    def react_diffuse(self, m: np.ndarray, b: np.ndarray, dt: float):
        """One Crank–Nicolson step of the exchange and the free-myosin diffusion.

        The bound row of the CN system, (1 + hα) m¹ − hβ b¹ = (1 − hα) m + hβ b (h = dt/2), holds
        cell by cell: m¹ = c((1 − hα) m + hβ (b + b¹)) with c = 1/(1 + hα). Put into the free row
        it leaves one equation for b¹,

            (1 + hβc − h d0 Δ) b¹ = 2hαc m + (1 − hβc) b + h d0 Δb,

        diagonal on the cosine modes: one transform there and one back (the 2×2 per-mode system
        it replaces took four), then m¹ cell by cell. The same CN step, to round-off."""
        if self.free_solver == "direct":
            lu, rhs = self._crank_nicolson(dt)
            y = lu.solve(rhs @ np.concatenate([m.ravel(), b.ravel()]))
            n = self.grid.n_cells
            return y[:n].reshape(m.shape), y[n:].reshape(b.shape)
        r_m, r_b, r_lap, divisor, keep_m, gain_m = self._cn_free_modes(dt)
        rhs = r_m * m + r_b * b + r_lap * (self.laplacian @ b.ravel()).reshape(b.shape)
        b1 = scipy.fft.idctn(scipy.fft.dctn(rhs, type=2, norm="ortho") / divisor, type=2, norm="ortho")
        m1 = keep_m * m + gain_m * (b + b1)
        # the constant mode keeps Σ (m + b) exactly; remove the transforms' round-off from it
        b1 += (np.sum(m) + np.sum(b) - np.sum(m1) - np.sum(b1)) / b1.size
        return m1, b1

    def step(self, m, b, w, dt):
        """(m, b) after dt: CTU advection with w held fixed (subcycled), then one CN step of dt."""
        return self.react_diffuse(self.advect_subcycled(m, w, dt), b, dt)

    # diagnostics ---------------------------------------------------------------------------
    def total(self, m, b) -> float:
        return float((np.sum(m) + np.sum(b)) * self.grid.hx * self.grid.hy)

    def maxima(self, m, b):
        return float(np.max(m)), float(np.max(b))
