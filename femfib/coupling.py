"""Coupling of the fibers to the network: one solve of the fiber velocity per time step.

The force a fiber exerts on the network splits into a part that depends on positions only,
F_pos(X) (elastic, bending, myosin stall part, adhesion), and a part linear in the fiber
velocity U, F_vel = −C(X) U (Kelvin–Voigt and the force–velocity term; C is the symmetric
positive semidefinite dashpot matrix). With P = P(Xⁿ) the interpolation matrix, the network
velocity solves

    A u = b_m + Pᵀ (F_pos − C U),      U = P u,

where b_m is the myosin load. The schemes differ in how they treat U:

explicit   U lagged from the previous step: one network solve (the traditional IBM when C = 0).
fpi        the paper's fixed-point iteration U⁽ᵏ⁺¹⁾ = P A⁻¹ (b_m + Pᵀ(F_pos − C U⁽ᵏ⁾)), stopped when
           the relative change of Xⁿ⁺¹ = Xⁿ + dt U is below tol. It converges only when the
           spectral radius of P A⁻¹ Pᵀ C (mobility × dashpot) is below one.
implicit   the linear system solved exactly: (I + M C) U = P A⁻¹ b_m + M F_pos with the mobility
           M = P A⁻¹ Pᵀ, then u = A⁻¹(b_m + Pᵀ(F_pos − C U)). No condition on ξ/μ.

Isolated fibers (no network) have a linear drag ν per node instead: (ν I + C) U = F_pos,
solved directly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["CouplingError", "Coupled", "solve_isolated", "solve_coupled", "COUPLING_SCHEMES"]


class CouplingError(RuntimeError):
    """The velocity of the coupled fiber–network system could not be found (e.g. FPI diverged)."""


@dataclass
class Coupled:
    u: np.ndarray | None  # network velocity dofs (None for isolated fibers)
    U: np.ndarray  # fiber node velocities, flat (2N,) in X.ravel() order
    iterations: int


def solve_isolated(F_pos: np.ndarray, C: sp.spmatrix, drag: np.ndarray) -> Coupled:
    """(ν I + C) U = F_pos for fibers with linear drag ν per node (drag: (2N,) array)."""
    if C is None or C.nnz == 0:
        return Coupled(None, F_pos / drag, 0)
    U = spla.spsolve((sp.diags(drag) + C).tocsc(), F_pos)
    return Coupled(None, np.asarray(U), 1)


def _explicit(network, base, P, F_pos, C, U_prev, **_):
    load = base + P.T @ (F_pos - (C @ U_prev if C is not None else 0.0))
    u = network.solve(load)
    return Coupled(u, P @ u, 1)


def _fpi(network, base, P, F_pos, C, U_prev, X=None, dt=1.0, tol=1e-5, max_iterations=200, **_):
    if C is None or C.nnz == 0:
        return _explicit(network, base, P, F_pos, C, U_prev)
    U = U_prev.copy()
    scale = None
    change = np.inf
    for k in range(1, max_iterations + 1):
        u = network.solve(base + P.T @ (F_pos - C @ U))
        U_new = P @ u
        X_new = X + dt * U_new
        X_old = X + dt * U
        change = np.linalg.norm(X_new - X_old) / max(np.linalg.norm(X_old), 1e-300)
        U = U_new
        if not np.isfinite(change):
            break
        if change < tol:
            return Coupled(u, U, k)
        scale = change if scale is None else scale
        if k > 5 and change > 1e6 * scale:
            break
    raise CouplingError(
        f"fixed-point iteration did not converge: relative change {change:.3g} after {k} iterations "
        f"(tol {tol:g}). FPI converges only when the spectral radius of mobility × dashpot "
        f"(P A⁻¹ Pᵀ C) is below 1, which large ξ + Fs/v0 relative to μ breaks; use coupling = \"implicit\"")


def mobility(network, P: sp.spmatrix) -> tuple[np.ndarray, np.ndarray]:
    """Z = A⁻¹ Pᵀ (n × 2N) and the mobility M = P Z (2N × 2N)."""
    Pt = P.T.tocsc()
    Z = network.solve(Pt.toarray())
    return Z, np.asarray(P @ Z)


def _implicit(network, base, P, F_pos, C, U_prev, **_):
    if C is None or C.nnz == 0:
        return _explicit(network, base, P, F_pos, C, U_prev)
    u_b = network.solve(base)
    Z, M = mobility(network, P)
    rhs = P @ u_b + M @ F_pos
    Cd = C.toarray()
    U = np.linalg.solve(np.eye(len(F_pos)) + M @ Cd, rhs)
    u = u_b + Z @ (F_pos - Cd @ U)
    return Coupled(u, U, 1)


COUPLING_SCHEMES = {"explicit": _explicit, "fpi": _fpi, "implicit": _implicit}


def solve_coupled(scheme: str, network, base, P, F_pos, C, U_prev, **options) -> Coupled:
    """Network and fiber velocities at one time level by the named coupling scheme."""
    try:
        method = COUPLING_SCHEMES[scheme]
    except KeyError:
        raise ValueError(f"unknown coupling scheme '{scheme}'; known: {', '.join(COUPLING_SCHEMES)}") from None
    return method(network, base, P, F_pos, C, U_prev, **options)
