"""The paper's fixed-point iteration (appendix D): converges only while ρ(P A⁻¹ Pᵀ C) < 1."""

from __future__ import annotations

import numpy as np

from femfib.coupling.base import TOL_MEASURES, Coupled, CouplingError, DataState, explicit, fiber_velocity, no_dashpot

__all__ = ["FPI"]


def fpi(
    network,
    base,
    P,
    F_pos,
    C,
    U_prev,
    X=None,
    dt=1.0,
    tol=1e-5,
    max_iterations=200,
    slip=None,
    tol_measure="position",
    **_,
):
    if tol_measure not in TOL_MEASURES:
        raise ValueError(f"unknown tol_measure '{tol_measure}'; known: {', '.join(TOL_MEASURES)}")
    if no_dashpot(C):
        return explicit(network, base, P, F_pos, C, U_prev, slip=slip)
    U = U_prev.copy()
    scale = None
    change = np.inf
    for k in range(1, max_iterations + 1):
        F = F_pos - C @ U
        u = network.solve(base + P.T @ F)
        U_new = fiber_velocity(P, u, F, slip)
        X_new = X + dt * U_new
        X_old = X + dt * U
        if tol_measure == "position":
            change = np.linalg.norm(X_new - X_old) / max(np.linalg.norm(X_old), 1e-300)
        else:  # the authors' code: |U⁽ᵏ⁾ − U⁽ᵏ⁻¹⁾| / |U⁽ᵏ⁾|
            change = np.linalg.norm(U_new - U) / max(np.linalg.norm(U_new), 1e-300)
        U = U_new
        if not np.isfinite(change):
            break
        if change < tol:
            return Coupled(u, U, k)
        scale = change if scale is None else scale
        if k > 5 and change > 1e6 * scale:
            break
    extra = " (the slip law adds 1/γ to the mobility, which makes this worse)" if slip is not None else ""
    raise CouplingError(
        f"fixed-point iteration did not converge: relative change {change:.3g} after {k} iterations "
        f"(tol {tol:g}). FPI converges only when the spectral radius of mobility × dashpot "
        f"(P A⁻¹ Pᵀ C) is below 1, which large ξ + Fs/v0 relative to μ breaks{extra}; "
        f'use coupling = "implicit"'
    )


class FPI(DataState):
    """The paper's fixed-point iteration with a chosen stopping measure (see ``fpi``)."""

    method_used = "fpi"

    def __init__(self, tol_measure: str = "position"):
        if tol_measure not in TOL_MEASURES:
            raise ValueError(f"unknown tol_measure '{tol_measure}'; known: {', '.join(TOL_MEASURES)}")
        self.tol_measure = tol_measure

    def __call__(self, *args, **options):
        options.setdefault("tol_measure", self.tol_measure)
        return fpi(*args, **options)
