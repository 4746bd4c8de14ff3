"""What every coupling scheme shares: its result, its error, the lagged explicit step, the slip law's
fiber velocity and the stored mobility."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["CouplingError", "Coupled", "solve_isolated", "TOL_MEASURES"]


class CouplingError(RuntimeError):
    """The velocity of the coupled fiber–network system could not be found (e.g. FPI diverged)."""


@dataclass
class Coupled:
    u: np.ndarray | None  # network velocity dofs (None for isolated fibers)
    U: np.ndarray  # fiber node velocities, flat (2N,) in X.ravel() order
    iterations: int


def no_dashpot(C) -> bool:
    """The fibers' velocity does not enter their forces: no dashpot, or one whose entries are all
    zero (passive fibers keep the pattern with zeros in it). Then one network solve is exact, and
    the iterative schemes have nothing to iterate on (the Krylov preconditioner's load-shape block
    P A Pᵀ may even be singular, when nodes crowd closer than the grid resolves)."""
    return C is None or C.nnz == 0 or not np.any(C.data)


def solve_isolated(F_pos: np.ndarray, C: sp.spmatrix, drag: np.ndarray) -> Coupled:
    """(ν I + C) U = F_pos for fibers with linear drag ν per node (drag: (2N,) array)."""
    if no_dashpot(C):
        return Coupled(None, F_pos / drag, 0)
    U = spla.spsolve((sp.diags(drag) + C).tocsc(), F_pos)
    return Coupled(None, np.asarray(U), 1)


def explicit(network, base, P, F_pos, C, U_prev, slip=None, **_):
    F = F_pos - (C @ U_prev if C is not None else 0.0)
    u = network.solve(base + P.T @ F)
    return Coupled(u, fiber_velocity(P, u, F, slip), 1)


def fiber_velocity(P, u, F, slip):
    """No slip: U = P u. Slip law (paper's modified IBM): U = P u + F/γ, slip = 1/γ per dof."""
    return P @ u if slip is None else P @ u + slip * F


TOL_MEASURES = ("position", "velocity")


def mobility(network, P: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """Z = A⁻¹ Pᵀ (n × 2N) and the mobility M = P Z (2N × 2N): 2N solves with the factored A."""
    Z = network.solve(P.T.toarray())
    return Z, np.asarray(P @ Z)
