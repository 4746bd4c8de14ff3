"""Limiting of P1-DG bound myosin on triangles and tetrahedra: conservative and positivity-preserving.

A P1-DG field is stored by its values at the k = d + 1 vertices of every cell (dof k·e + i is the
value at vertex ``t[i, e]`` of cell e). On a simplex its cell mean is the mean of those values and
its minimum and maximum over the cell are at the vertices, so

- a limiter that replaces the vertex values by m̄ + θ (m_i − m̄), θ ∈ [0, 1] per cell, keeps every
  cell mean and hence ∫ m exactly (to round-off);
- m ≥ 0 at the vertices is m ≥ 0 at every point of the cell, in particular at every quadrature
  point of the facet fluxes and of the integrals.

Two factors θ, the smaller taken per cell:

``slope_factor`` (vertex-based, Kuzmin 2010; a multidimensional Barth–Jespersen): every vertex value
    must lie between the smallest and the largest mean of the cells that share the vertex. It acts
    only where the solution is not smooth (a new extremum of the vertex values, an overshoot at a
    steep front), and at smooth extrema of the means, where it flattens the slope of the extremal cell.
``positivity_factor`` (Zhang & Shu 2010): the largest θ with every vertex value ≥ 0, given a cell
    mean ≥ 0 (θ = m̄ / (m̄ − min m_i) where a vertex value is negative).

The cell means themselves stay ≥ 0 under the upwind forward Euler step below the bound of
:meth:`femfib.network.dg_upwind.UpwindDG1.mean_positivity_dt`; the SSP Runge–Kutta stages are convex
combinations of such steps, so limiting after every stage keeps m ≥ 0 throughout.
"""

from __future__ import annotations

import numpy as np

__all__ = ["VertexLimiter", "cell_means", "positivity_factor", "slope_factor"]


def cell_means(m: np.ndarray, k: int) -> np.ndarray:
    """The cell means of a P1-DG field with k vertex values per cell."""
    return np.asarray(m).reshape(-1, k).mean(axis=1)


def slope_factor(deviation: np.ndarray, means: np.ndarray, low: np.ndarray, high: np.ndarray) -> np.ndarray:
    """θ per cell with m̄ + θ d_i between low_i and high_i at every vertex i, d_i = m_i − m̄ the
    ``deviation`` (deviation, low, high: (k, cells); means: (cells,)): the vertex-based slope
    limiter's factor."""
    room = np.where(deviation > 0, high, low) - means
    ratio = np.divide(room, deviation, out=np.ones_like(deviation), where=deviation != 0)
    return np.clip(ratio.min(axis=0), 0.0, 1.0)


def positivity_factor(deviation: np.ndarray, means: np.ndarray) -> np.ndarray:
    """θ per cell, the largest in [0, 1] with m̄ + θ d_i ≥ 0 at every vertex (deviation d: (k, cells);
    Zhang–Shu's scaling; 0 where the mean itself is not positive)."""
    drop = -deviation.min(axis=0)
    room = np.maximum(means, 0.0)
    theta = np.divide(room, drop, out=np.ones_like(means), where=drop > room)
    return np.clip(theta, 0.0, 1.0)


class VertexLimiter:
    """The limiter of a P1-DG field on a simplicial mesh with cells ``t`` (k × cells vertex indices).

    ``limit(m)`` returns m with the slopes of each cell scaled by min(slope factor, positivity
    factor) about its mean (``slopes=False``: the positivity factor alone). ``last_limited`` is the
    number of cells whose slope the last call changed."""

    def __init__(self, t: np.ndarray):
        t = np.asarray(t)
        self.k, self.n_cells = t.shape
        flat = t.T.ravel()  # the vertex of every dof
        order = np.argsort(flat, kind="stable")
        sorted_vertices = flat[order]
        self._starts = np.flatnonzero(np.r_[True, sorted_vertices[1:] != sorted_vertices[:-1]])
        self._cells_by_vertex = order // self.k  # the cell of every dof, grouped by vertex
        group = np.repeat(np.arange(self._starts.size), np.diff(np.r_[self._starts, flat.size]))
        group_of_dof = np.empty_like(group)
        group_of_dof[order] = group
        self._group = group_of_dof.reshape(self.n_cells, self.k).T.copy()  # (k, cells)
        self.last_limited = 0

    def vertex_bounds(self, means: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(low, high), each (k, cells): the smallest and largest mean around each vertex of each cell."""
        around = means[self._cells_by_vertex]
        low = np.minimum.reduceat(around, self._starts)[self._group]
        high = np.maximum.reduceat(around, self._starts)[self._group]
        return low, high

    def limit(self, m: np.ndarray, slopes: bool = True) -> np.ndarray:
        values = np.asarray(m, dtype=float).reshape(self.n_cells, self.k).T.copy()  # (k, cells)
        means = values.sum(axis=0) / self.k
        deviation = values - means
        theta = positivity_factor(deviation, means)
        if slopes:
            theta = np.minimum(theta, slope_factor(deviation, means, *self.vertex_bounds(means)))
        self.last_limited = int(np.count_nonzero(theta < 1.0))
        out = means + theta * deviation
        # where θ put a vertex value at 0, rounding can leave it an ulp of the mean below: 0 then
        # (∫ m changes by that ulp, round-off)
        np.maximum(out, 0.0, out=out, where=means >= 0)
        return out.T.ravel()
