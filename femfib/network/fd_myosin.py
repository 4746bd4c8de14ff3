"""Myosin transport on the staggered grid (the paper's appendix B).

    ∂m/∂t = −div(u m) − α m + β b,      m = 0 where u·n < 0 (inflow),
    ∂b/∂t = d0 Δb + α m − β b,           ∂b/∂n = 0.

Each step is split: the bound myosin is advected by the first-order corner-transport-upwind
(CTU) finite-volume scheme with the face velocities of the C grid (stable for
max(|u| dt/hx, |v| dt/hy) ≤ 1), then the linear reaction–diffusion system for (m, b) is advanced
by Crank–Nicolson with the no-flux five-point Laplacian. Both parts conserve Σ (m + b) hx hy
exactly when no myosin leaves through the boundary; the Crank–Nicolson matrix is factored once
per time step size.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from . import CFLError, read_saved_myosin
from .fd import StaggeredGrid
from ..scene import density

__all__ = ["FDMyosin"]


def _neumann_laplacian_1d(n: int, h: float) -> sp.csr_matrix:
    main = -2.0 * np.ones(n)
    main[0] = main[-1] = -1.0
    return sp.diags([np.ones(n - 1), main, np.ones(n - 1)], [-1, 0, 1]) / h**2


class FDMyosin:
    def __init__(self, grid: StaggeredGrid, myosin):
        self.grid = grid
        self.myosin = myosin
        g = grid
        self.laplacian = (sp.kron(_neumann_laplacian_1d(g.Nx, g.hx), sp.identity(g.Ny))
                          + sp.kron(sp.identity(g.Nx), _neumann_laplacian_1d(g.Ny, g.hy))).tocsr()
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
    def stable_dt(self, w: np.ndarray) -> float:
        u, v = self.grid.split(w)
        rate = max(np.abs(u).max() / self.grid.hx, np.abs(v).max() / self.grid.hy)
        return np.inf if rate == 0 else 1.0 / rate

    def advect(self, m: np.ndarray, w: np.ndarray, dt: float) -> np.ndarray:
        """One CTU step of ∂m/∂t + div(u m) = 0 with inflow m = 0."""
        g = self.grid
        u, v = g.split(w)
        hx, hy = g.hx, g.hy
        mp = np.pad(m, 1)  # zero ghost cells: inflow brings no myosin
        # donor-cell fluxes through every face
        left, right = mp[:-1, 1:-1], mp[1:, 1:-1]  # cells either side of each x-face, (Nx+1, Ny)
        below, above = mp[1:-1, :-1], mp[1:-1, 1:]  # cells either side of each y-face, (Nx, Ny+1)
        F = np.maximum(u, 0) * left + np.minimum(u, 0) * right
        G = np.maximum(v, 0) * below + np.minimum(v, 0) * above
        # transverse (corner) corrections: the upwind state moved by half the transverse flux difference
        dGy = np.pad((G[:, 1:] - G[:, :-1]) / hy, 1)  # per cell, zero in ghosts
        dFx = np.pad((F[1:, :] - F[:-1, :]) / hx, 1)
        left_t, right_t = dGy[:-1, 1:-1], dGy[1:, 1:-1]
        below_t, above_t = dFx[1:-1, :-1], dFx[1:-1, 1:]
        F = (np.maximum(u, 0) * (left - 0.5 * dt * left_t) + np.minimum(u, 0) * (right - 0.5 * dt * right_t))
        G = (np.maximum(v, 0) * (below - 0.5 * dt * below_t) + np.minimum(v, 0) * (above - 0.5 * dt * above_t))
        return m - dt * ((F[1:, :] - F[:-1, :]) / hx + (G[:, 1:] - G[:, :-1]) / hy)

    def _crank_nicolson(self, dt: float):
        if self._cn_dt != dt:
            my = self.myosin
            n = self.grid.n_cells
            I = sp.identity(n)
            K = sp.bmat([[-my.alpha * I, my.beta * I],
                         [my.alpha * I, my.d0 * self.laplacian - my.beta * I]]).tocsc()
            E = sp.identity(2 * n, format="csc")
            self._cn = (spla.splu((E - 0.5 * dt * K).tocsc()), (E + 0.5 * dt * K).tocsr())
            self._cn_dt = dt
        return self._cn

    def react_diffuse(self, m: np.ndarray, b: np.ndarray, dt: float):
        lu, rhs = self._crank_nicolson(dt)
        y = lu.solve(rhs @ np.concatenate([m.ravel(), b.ravel()]))
        n = self.grid.n_cells
        return y[:n].reshape(m.shape), y[n:].reshape(b.shape)

    def step(self, m, b, w, dt):
        limit = self.stable_dt(w)
        if dt > limit:
            raise CFLError(dt, limit, " (corner transport upwind, max(|u|dt/hx, |v|dt/hy) ≤ 1)")
        return self.react_diffuse(self.advect(m, w, dt), b, dt)

    # diagnostics ---------------------------------------------------------------------------
    def total(self, m, b) -> float:
        return float((np.sum(m) + np.sum(b)) * self.grid.hx * self.grid.hy)

    def maxima(self, m, b):
        return float(np.max(m)), float(np.max(b))
