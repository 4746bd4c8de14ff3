"""Spectral estimates the automatic choices are made from, a few network solves each.

FPI converges only when the spectral radius ρ(M̃ C) of mobility × dashpot is below one (DESIGN.md;
studies/implicit_coupling), with M̃ = P A⁻¹ Pᵀ + S the fibers' mobility (S = diag(1/γ), the slip
law's, or zero). M̃ is symmetric positive semidefinite and so is C, hence M̃ C has real
eigenvalues ≥ 0 and plain power iteration finds the largest: each product M̃ C v is one network
solve.

Explicit stiff forces (elastic, bending, adhesion) are stable only while dt λ_max(M̃ K) stays below
2, K = −∂F_pos/∂X the fibers' stiffness: the same power iteration on M̃ K (K may be indefinite
under compression; the iteration then finds the largest |λ|, which bounds the growth rate).
"""

from __future__ import annotations

import numpy as np

__all__ = ["POWER_ITERATIONS", "POWER_RTOL", "spectral_radius", "mobility_times", "drag_mobility"]

#: at most this many products (network solves) per estimate
POWER_ITERATIONS = 30
#: the estimate stops when two successive ones agree to this
POWER_RTOL = 1e-3
#: a choice's estimate may stop once it changes by less than this, far below the threshold
SETTLED_RTOL = 0.05


def mobility_times(network, P, slip=None):
    """v ↦ M̃ v = P A⁻¹ Pᵀ v + S v (one network solve)."""

    def apply(v):
        w = P @ network.solve(P.T @ v)
        return w + slip * v if slip is not None else w

    return apply


def drag_mobility(drag):
    """v ↦ v / ν: isolated fibers, a linear drag ν per node (no network solve)."""
    return lambda v: v / drag


def spectral_radius(
    mobility, B, seed: int = 0, stop_above: float = np.inf, stop_below: float = 0.0
) -> tuple[float, int]:
    """The largest |λ| of M̃ B (B = C, the dashpot, or K, the stiffness; M̃ applied by ``mobility``,
    e.g. :func:`mobility_times`), and the products it took (network solves). Zero when B is zero.

    M̃ B is self-adjoint in the inner product ⟨x, y⟩_B = xᵀ B y when B is positive semidefinite:
    Lanczos in that inner product (:func:`_lanczos`) then gives λ₁ from below, its top Ritz value
    converging far faster than power iteration. Where ⟨v, v⟩_B ≤ 0 turns up (a stiffness under
    compression is indefinite), plain power iteration's growth ‖M̃ B v‖ is the estimate instead.
    The estimates rise toward λ₁, so a choice that only asks whether λ₁ exceeds a threshold stops
    as soon as one does (``stop_above``); and one that the estimate has settled far below (under
    ``stop_below``, changing by at most SETTLED_RTOL) is made then too: a choice against a threshold
    T passes stop_above = T, stop_below = T/2, and does not pay for digits it does not use."""
    if B is None or B.nnz == 0 or not np.any(B.data):
        return 0.0, 0
    v = np.random.default_rng(seed).standard_normal(B.shape[0])
    found = _lanczos(mobility, B, v, stop_above, stop_below)
    if found is not None:
        return found
    return _power(mobility, B, v / np.linalg.norm(v), stop_above, stop_below)


def _settled(new: float, old: float, stop_below: float) -> bool:
    """The estimate converged to POWER_RTOL, or settled to SETTLED_RTOL far below the threshold."""
    change = abs(new - old)
    return old > 0 and (change <= POWER_RTOL * abs(new) or (new < stop_below and change <= SETTLED_RTOL * abs(new)))


def _lanczos(mobility, B, v, stop_above, stop_below=0.0):
    """(λ₁, solves) by Lanczos with full reorthogonalisation in ⟨·,·⟩_B; None where B turns out not
    to be positive semidefinite on the Krylov space."""
    q = mobility(B @ v)  # a start in M̃'s range: ⟨q, q⟩_B > 0 unless B q = 0
    solves = 1
    Bq = B @ q
    norm2 = float(q @ Bq)
    if norm2 <= 0:
        return None if norm2 < 0 else (0.0, solves)
    Q, BQ = [q / np.sqrt(norm2)], [Bq / np.sqrt(norm2)]
    alphas, betas, top = [], [], 0.0
    for _ in range(POWER_ITERATIONS):
        w = mobility(BQ[-1])  # A q_j, A = M̃ B
        solves += 1
        alphas.append(float(BQ[-1] @ w))
        for _ in range(2):  # ⟨·,·⟩_B-orthogonal to the basis (twice, against round-off)
            for qi, Bqi in zip(Q, BQ):
                w = w - float(Bqi @ w) * qi
        Bw = B @ w
        beta2 = float(w @ Bw)
        T = np.diag(alphas) + np.diag(betas, 1) + np.diag(betas, -1)
        estimate = float(np.linalg.eigvalsh(T)[-1])
        if beta2 < -1e-10 * max(abs(estimate), 1e-300) ** 2:
            return None
        done = _settled(estimate, top, stop_below)
        top = estimate
        if done or estimate > stop_above or beta2 <= 1e-24 * max(estimate, 1e-300) ** 2:
            break
        beta = float(np.sqrt(beta2))
        betas.append(beta)
        Q.append(w / beta)
        BQ.append(Bw / beta)
    return top, solves


def _power(mobility, B, v, stop_above, stop_below=0.0):
    """(max |λ|, solves) by power iteration: the growth ‖M̃ B v‖ of a unit iterate."""
    rho, solves = 0.0, 0
    for _ in range(POWER_ITERATIONS):
        w = mobility(B @ v)
        solves += 1
        norm = float(np.linalg.norm(w))
        if norm == 0.0:
            return 0.0, solves
        done = _settled(norm, rho, stop_below)
        rho, v = norm, w / norm
        if done or norm > stop_above:
            break
    return rho, solves
