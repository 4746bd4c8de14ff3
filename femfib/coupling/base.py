"""What every coupling scheme shares: its result, its error, the lagged explicit step, the slip law's
fiber velocity and the stored mobility."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["CouplingError", "Coupled", "solve_isolated", "TOL_MEASURES", "VelocityHistory"]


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


#: the iterative implicit solvers start from an extrapolation of the last velocities only when the
#: tolerance is at least this tight: at a loose tol the accepted iterates carry errors of order tol
#: that extrapolation amplifies (measured: 1.0 vs 1.3 solves a step at tol 1e-5)
EXTRAPOLATE_TOL = 1e-7


class VelocityHistory:
    """The fiber velocities of the last three solved levels, newest first, and the start they give
    the next solve: the last velocity at a loose tolerance; at a tight one (tol ≤ EXTRAPOLATE_TOL)
    its quadratic extrapolation 3U⁰ − 3U¹ + U² when three levels of the same shape, solved for the
    same step, are known, else the linear 2U⁰ − U¹ (as before this class). On the Fig 5 run
    (FD 101², dt = 1e-3, tol 1e-9) the quadratic start's residual is a median 1.3 tolerances
    against 21 for the linear one (from the exact velocities, steps 5–100); in the run 57 of the
    200 steps then take one solve (1.75 a step against 2.04). Plain arrays: it pickles with the
    coupler."""

    def __init__(self):
        self.levels: tuple = ()  # velocities, newest first
        self.steps: tuple = ()  # the step each was solved for (the coupler's dt)

    @classmethod
    def of_state(cls, state: dict) -> VelocityHistory:
        """The history in a coupler's pickled state; one from before this class (U_last, U_older) too."""
        if "history" in state:
            return state["history"]
        history = cls()
        history.levels = tuple(U.copy() for U in (state.get("U_last"), state.get("U_older")) if U is not None)
        return history

    def remember(self, U: np.ndarray, dt: float | None = None) -> None:
        """Keep U, the velocity of the level just solved for a step dt."""
        self.levels = (U.copy(),) + self.levels[:2]
        self.steps = (dt,) + self.steps[:2]

    def start(self, U_prev: np.ndarray, tol: float, dt: float | None = None) -> np.ndarray:
        """The first iterate for the level after the newest kept one. The quadratic extrapolation
        assumes equally spaced levels: it is taken only when the last three were solved for this
        same step dt (fixed steps; adaptive steps while they hold), the linear one otherwise."""
        U_prev = np.asarray(U_prev, dtype=float)
        if tol > EXTRAPOLATE_TOL or not self.levels or self.levels[0].shape != U_prev.shape:
            return U_prev.copy()
        older = []
        for U in self.levels[1:]:
            if U.shape != U_prev.shape:
                break
            older.append(U)
        even = len(self.steps) == 3 and all(h is not None and abs(h - dt) <= 1e-12 * abs(dt) for h in self.steps)
        if len(older) == 2 and dt is not None and even:
            return 3.0 * U_prev - 3.0 * older[0] + older[1]
        if older:
            return 2.0 * U_prev - older[0]
        return U_prev.copy()
