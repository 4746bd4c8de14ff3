"""Hydrodynamics of an immersed point or fiber: analytic disk drag and measured mobilities.

The network force balance with no myosin, div σ = ζ u, is

    μ Δu + (λ + μ/3) ∇ div u = ζ u        (σ = (λ − 2μ/3) div u I + μ(∇u + ∇uᵀ)).

Drag of a rigid disk (the 2D counterpart of the paper's sphere, appendix "Modified IBM")
---------------------------------------------------------------------------------------
A disk of radius a translates with velocity U in the unbounded plane; u = U on r = a (no slip),
u → 0 at infinity. Write u = ∇φ + (solenoidal part). For a gradient field the operator is
(λ + 4μ/3) Δ, for a divergence-free one μ Δ, so both parts solve modified Helmholtz equations with
the screening lengths

    ℓ_c = sqrt((λ + 4μ/3)/ζ)   (compressional),      ℓ_s = sqrt(μ/ζ)   (shear).

With κ = 1/ℓ and g_κ(r) = K0(κ r), the fields  ∇(U·∇g_κc)  (a gradient) and
∇(U·∇g_κs) − κs² g_κs U  (= curl curl (g U), divergence-free) decay and solve the two equations, and

    ∇(U·∇K0(κ r)) = −(κ K1(κr)/r) U + κ² K2(κr) (U·r̂) r̂.

So u = C_c ∇(U·∇g_κc) + C_s [∇(U·∇g_κs) − κs² g_κs U]. No slip at r = a for every direction r̂
gives two conditions (coefficients of U and of (U·r̂) r̂):

    −C_c κc K1(κc a)/a − C_s [κs K1(κs a)/a + κs² K0(κs a)] = 1,
     C_c κc² K2(κc a) + C_s κs² K2(κs a) = 0.

The force of the disk on the medium balances the drag the medium feels, D U = ζ ∫_{r>a} u dA
(integrate div σ = ζ u outside the disk; the stress decays exponentially). The integrals are
boundary terms, ∫ ∇(U·∇K0(κr)) dA = π a κ K1(κa) U and ∫ K0(κs r) dA = 2π a K1(κs a)/κs, giving
D = ζ π a (C_c κc K1(κc a) − C_s κs K1(κs a)). Eliminating C_c, C_s, with x_c = a/ℓ_c,
x_s = a/ℓ_s and R(x) = x K2(x)/K1(x) = 2 + x K0(x)/K1(x):

    D(a) = π μ x_s² (R_c + R_s) / (R_c R_s − R_c − R_s),      F_drag = D(a) U.

Checks: λ → ∞ (x_c → 0, R_c → 2) gives the incompressible Brinkman cylinder
D = π μ [x_s² + 4 x_s K1(x_s)/K0(x_s)]; for a ≪ ℓ_s, ℓ_c (R − 2 ≈ x² (ln(2/x) − γ_E))

    D(a) ≈ 4π μ / { ln(2ℓ_s/a) − γ_E + β [ln(2ℓ_c/a) − γ_E] },     β = μ/(λ + 4μ/3),

so the mobility 1/D grows like (1 + β) ln(1/a)/(4π μ): in 2D the self-mobility of a point force
diverges logarithmically as the radius shrinks (tests/test_hydro_slip.py; the FEM disk-hole solve
:func:`disk_drag_fem` reproduces D to < 0.5% in a domain much larger than ℓ).

Measured mobilities
-------------------
:func:`point_mobility` is the diagonal entry of M = P A⁻¹ Pᵀ: the velocity at x per unit point
force at x, for the network solver's own P (4-point delta for FD, basis functions for FEM). Its
hydrodynamic radius r_h solves 1/D(r_h) = m − Δ(x), with Δ(x) the finite-domain correction (the
regular part of the domain's Green's function at x, from :func:`domain_correction`: with free
no-stress edges at distance ~ ℓ it is not small). :func:`line_mobility` is the mean velocity of a
straight fiber's nodes per unit uniform force density, tangential and normal.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.special import k0e, k1e

__all__ = ["screening_lengths", "disk_drag", "disk_drag_small", "radius_from_mobility"]


EULER_GAMMA = 0.5772156649015329


def screening_lengths(mu: float, lam: float, zeta: float) -> tuple[float, float]:
    """(ℓ_c, ℓ_s) = (sqrt((λ + 4μ/3)/ζ), sqrt(μ/ζ))."""
    return math.sqrt((lam + 4.0 * mu / 3.0) / zeta), math.sqrt(mu / zeta)


def _e(x):
    # R(x) − 2 = x K0(x)/K1(x), with exponentially scaled Bessel functions (no under/overflow and
    # no cancellation for small x, where it is ≈ x² (ln(2/x) − γ_E))
    return x * k0e(x) / k1e(x)


def disk_drag(a, mu: float, lam: float, zeta: float):
    """D(a): drag per unit velocity of a rigid disk of radius a in the unbounded medium (module docstring)."""
    a = np.asarray(a, dtype=float)
    if np.any(a <= 0):
        raise ValueError(f"disk radius must be > 0, got {a}")
    lc, ls = screening_lengths(mu, lam, zeta)
    xs = a / ls
    ec, es = _e(a / lc), _e(xs)
    Rc, Rs = 2.0 + ec, 2.0 + es
    # R_c R_s − R_c − R_s = (R_c − 1)(R_s − 1) − 1 = e_c + e_s + e_c e_s (no cancellation for small a)
    den = ec + es + ec * es
    out = math.pi * mu * xs**2 * (Rc + Rs) / den
    return float(out) if out.ndim == 0 else out


def disk_drag_small(a, mu: float, lam: float, zeta: float):
    """The a ≪ ℓ limit 4πμ / {ln(2ℓ_s/a) − γ_E + β[ln(2ℓ_c/a) − γ_E]}, β = μ/(λ + 4μ/3)."""
    lc, ls = screening_lengths(mu, lam, zeta)
    beta = mu / (lam + 4.0 * mu / 3.0)
    a = np.asarray(a, dtype=float)
    return 4.0 * math.pi * mu / (np.log(2 * ls / a) - EULER_GAMMA + beta * (np.log(2 * lc / a) - EULER_GAMMA))


def radius_from_mobility(m: float, mu: float, lam: float, zeta: float) -> float:
    """The radius r with 1/D(r) = m (the hydrodynamic radius of a measured self-mobility m)."""
    m = float(m)
    if not (m > 0 and math.isfinite(m)):
        raise ValueError(f"mobility must be positive and finite, got {m}")
    from scipy.optimize import brentq  # here: scipy.optimize takes 0.2 s to import, and a run needs it only here

    f = lambda lr: 1.0 / disk_drag(math.exp(lr), mu, lam, zeta) - m  # decreasing in r
    lo, hi = math.log(1e-12), math.log(1e3)
    return math.exp(brentq(f, lo, hi, xtol=1e-12))
