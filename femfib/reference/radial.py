"""Independent 1D reference for a radially symmetric myosin m(r) on a disk of radius R.

This module does not use femfib's network solvers: it reduces the force balance to a radial
two-point boundary-value problem and solves it with ``scipy.integrate.solve_bvp``.

Derivation
----------
The force balance (no fibers) is

    div σ = ζ u,    σ = [m + (λ − 2μ/3) div u] I + μ (∇u + ∇uᵀ),    σ·n = 0 on r = R.

For a radially symmetric myosin field m(r) the flow is radial, u = u(r) e_r, and in polar
coordinates

    div u = u' + u/r,        ε_rr = u',        ε_θθ = u/r,        ε_rθ = 0,

so, with c = λ − 2μ/3,

    σ_rr = m + c (u' + u/r) + 2μ u',        σ_θθ = m + c (u' + u/r) + 2μ u/r,    σ_rθ = 0.

The θ-component of div σ vanishes identically; the radial component is

    dσ_rr/dr + (σ_rr − σ_θθ)/r = ζ u.

Insert σ: dσ_rr/dr = m' + c (u'' + u'/r − u/r²) + 2μ u'' and (σ_rr − σ_θθ)/r = 2μ (u'/r − u/r²),
hence, with K = c + 2μ = λ + 4μ/3,

    K (u'' + u'/r − u/r²) + m'(r) = ζ u,             0 < r < R,
    u(0) = 0                                          (regularity / symmetry),
    σ_rr(R) = m(R) + (λ + 4μ/3) u'(R) + (λ − 2μ/3) u(R)/R = 0   (no stress).

Because u'' + u'/r − u/r² = (u' + u/r)' = w', with w = div u, the ODE is the first-order system

    u' = w − u/r,       w' = (ζ u − m')/K,

i.e. y' = S y / r + f(r, y) with y = (u, w), S = [[−1, 0], [0, 0]] — the singular form that
``solve_bvp`` handles at r = 0 (it needs S y(0) = 0, which is u(0) = 0). The stress condition
reads K w(R) − 2μ u(R)/R + m(R) = 0 (since σ_rr = m + c w + 2μ u' = m + K w − 2μ u/r).

The homogeneous equation is the modified Bessel equation of order one in k r, k = √(ζ/K), so
``radial_flow_bessel`` gives a second, semi-analytic solution by variation of parameters
(quadrature only), used in the tests to check the BVP solution to ~1e-9.

A contractile spot (m decreasing in r, m' < 0) gives u < 0: the network flows toward the spot.
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import quad, solve_bvp
from scipy.interpolate import CubicHermiteSpline
from scipy.special import i1, ive, k1, kve

__all__ = ["radial_flow", "radial_flow_bessel", "gaussian_profile", "radial_flow_3d", "radial_flow_3d_bessel"]


def gaussian_profile(width: float = 0.1, amplitude: float = 1.0):
    """(m, dm) for m(r) = amplitude · exp(−r²/width²)."""

    def m(r):
        return amplitude * np.exp(-(np.asarray(r, dtype=float) ** 2) / width**2)

    def dm(r):
        r = np.asarray(r, dtype=float)
        return -2.0 * r / width**2 * m(r)

    return m, dm


class RadialFlow:
    """u(r) of the radial BVP (callable); attributes ``du`` (u'), ``div`` (u' + (d − 1) u/r in d
    dimensions), ``sigma_rr``, ``max_speed`` (max |u| over [0, R]), ``r_max`` (where),
    ``solution`` (the solve_bvp result) and the parameters."""

    dim = 2
    _name = "radial_flow"

    def __init__(self, sol, m, R, mu, lam, zeta):
        self.solution, self.m, self.R = sol, m, float(R)
        self.mu, self.lam, self.zeta = float(mu), float(lam), float(zeta)
        self.K = lam + 4.0 * mu / 3.0
        # u is interpolated by the C¹ Hermite spline of (u, u') on the solver's mesh: u' = w − (d − 1)u/r
        # there (at r = 0, u'(0) = w(0)/d since u ≈ u'(0) r), so that the interpolant keeps the
        # BVP's accuracy (solve_bvp's own sol() is a cubic of the same order).
        x, y = sol.x, sol.y
        du = np.empty_like(x)
        du[1:] = y[1, 1:] - (self.dim - 1) * y[0, 1:] / x[1:]
        du[0] = y[1, 0] / self.dim if x[0] == 0 else y[1, 0] - (self.dim - 1) * y[0, 0] / x[0]
        self._u = CubicHermiteSpline(x, y[0], du)
        self._du = self._u.derivative()
        rr = np.linspace(0.0, self.R, 20001)
        uu = np.abs(self(rr))
        k = int(np.argmax(uu))
        self.r_max, self.max_speed = float(rr[k]), float(uu[k])

    def __call__(self, r):
        r = np.asarray(r, dtype=float)
        if np.any(r < 0) or np.any(r > self.R * (1 + 1e-12)):
            raise ValueError(f"{self._name}: r must lie in [0, {self.R}]")
        return self._u(np.minimum(r, self.R))

    def du(self, r):
        return self._du(np.asarray(r, dtype=float))

    def div(self, r):
        r = np.asarray(r, dtype=float)
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(
                r > 0, self.du(r) + (self.dim - 1) * self(r) / np.where(r > 0, r, 1.0), self.dim * self.du(r)
            )

    def sigma_rr(self, r):
        r = np.asarray(r, dtype=float)
        return self.m(r) + (self.lam - 2 * self.mu / 3) * self.div(r) + 2 * self.mu * self.du(r)


def radial_flow(
    m, dm, R: float, mu: float, lam: float, zeta: float = 1.0, tol: float = 1e-9, n_initial: int = 401
) -> RadialFlow:
    """u(r) for K(u'' + u'/r − u/r²) + m'(r) = ζu, u(0) = 0, σ_rr(R) = 0 (module docstring).

    m, dm: vectorised callables m(r), m'(r). Solved by ``solve_bvp`` in the singular form with
    residual tolerance ``tol`` (the returned u is accurate to about 1e-9 of its maximum for the
    width-0.1 Gaussian spot on R = 0.5, checked against :func:`radial_flow_bessel`).
    Returns a callable ``RadialFlow``.
    """
    K = lam + 4.0 * mu / 3.0
    if not (K > 0 and zeta > 0 and R > 0):
        raise ValueError("radial_flow needs λ + 4μ/3 > 0, ζ > 0 and R > 0")
    S = np.array([[-1.0, 0.0], [0.0, 0.0]])

    def f(r, y):
        return np.vstack([y[1], (zeta * y[0] - dm(r)) / K])

    def bc(ya, yb):
        return np.array([ya[0], K * yb[1] - 2.0 * mu * yb[0] / R + m(R)])

    # initial mesh, denser at small r where the spot varies (solve_bvp refines it further)
    x = R * np.linspace(0.0, 1.0, n_initial) ** 1.5
    y0 = np.zeros((2, x.size))
    sol = solve_bvp(f, bc, x, y0, S=S, tol=tol, max_nodes=200000, bc_tol=1e-12)
    if not sol.success:
        raise RuntimeError(f"radial_flow: solve_bvp did not converge: {sol.message}")
    return RadialFlow(sol, m, R, mu, lam, zeta)


def radial_flow_bessel(m, dm, R: float, mu: float, lam: float, zeta: float = 1.0):
    """The same BVP by variation of parameters with I₁(kr), K₁(kr), k = √(ζ/K) (quadrature only).

    u = u_p + A I₁(kr), u_p(r) = I₁(kr) ∫₀^r K₁(ks) g(s) s ds − K₁(kr) ∫₀^r I₁(ks) g(s) s ds,
    g = −m'/K (Wronskian of I₁(kr), K₁(kr) in r is −1/r); A from σ_rr(R) = 0. Returns u(r) for a
    scalar or array r (slow: one pair of quad calls per point)."""
    K = lam + 4.0 * mu / 3.0
    k = np.sqrt(zeta / K)
    g = lambda s: -dm(s) / K

    # exponentially scaled Bessel functions keep the products well conditioned
    def up_and_dup(r):
        if r == 0.0:
            return 0.0, 0.0
        a = quad(lambda s: kve(1, k * s) * np.exp(-k * s) * g(s) * s, 0.0, r, epsabs=0, epsrel=1e-13, limit=200)[0]
        b = quad(lambda s: ive(1, k * s) * np.exp(k * s) * g(s) * s, 0.0, r, epsabs=0, epsrel=1e-13, limit=200)[0]
        I, Kb = i1(k * r), k1(k * r)
        dI = k * (ive(0, k * r) * np.exp(k * r) - I / (k * r))  # I1' = I0 − I1/x
        dK = k * (-kve(0, k * r) * np.exp(-k * r) - Kb / (k * r))  # K1' = −K0 − K1/x
        return I * a - Kb * b, dI * a - dK * b  # the boundary terms of d/dr cancel (Wronskian)

    upR, dupR = up_and_dup(R)
    IR = i1(k * R)
    dIR = k * (ive(0, k * R) * np.exp(k * R) - IR / (k * R))
    c = lam - 2 * mu / 3
    # σ_rr(R) = m(R) + (c + 2μ) u'(R) + c u(R)/R = 0 with u = u_p + A I1
    A = -(m(R) + (c + 2 * mu) * dupR + c * upR / R) / ((c + 2 * mu) * dIR + c * IR / R)

    def u(r):
        r = np.atleast_1d(np.asarray(r, dtype=float))
        out = np.array([up_and_dup(float(s))[0] + A * i1(k * s) for s in r])
        return out

    return u


# ----------------------------------------------------------------------------- three dimensions
#
# In a ball of radius R with a spherically symmetric m(r), u = u(r) e_r and
#
#     div u = w = u' + 2u/r,   ε_rr = u',   ε_θθ = ε_φφ = u/r,
#     σ_rr = m + c w + 2μ u',  σ_θθ = σ_φφ = m + c w + 2μ u/r    (c = λ − 2μ/3),
#     dσ_rr/dr + 2(σ_rr − σ_θθ)/r = ζ u   ⇒   K (u'' + 2u'/r − 2u/r²) + m' = ζ u,   K = λ + 4μ/3,
#
# since u'' + 2u'/r − 2u/r² = w'. First-order singular system: u' = w − 2u/r, w' = (ζu − m')/K,
# S = [[−2, 0], [0, 0]]; u(0) = 0; σ_rr(R) = m(R) + K w(R) − 4μ u(R)/R = 0. The homogeneous
# equation is the modified spherical Bessel equation of order one in kr (k = √(ζ/K)):
# i₁(x) = (x cosh x − sinh x)/x², k₁(x) ∝ e^{−x}(1 + 1/x)/x (radial_flow_3d_bessel).


class RadialFlow3D(RadialFlow):
    """u(r) of the 3D radial BVP (callable); ``du``, ``div`` (u' + 2u/r), ``sigma_rr``,
    ``max_speed``, ``r_max``, ``solution`` and the parameters."""

    dim = 3
    _name = "radial_flow_3d"


def radial_flow_3d(
    m, dm, R: float, mu: float, lam: float, zeta: float = 1.0, tol: float = 1e-9, n_initial: int = 401
) -> RadialFlow3D:
    """u(r) in a ball: K(u'' + 2u'/r − 2u/r²) + m'(r) = ζu, u(0) = 0, σ_rr(R) = 0 (see above)."""
    K = lam + 4.0 * mu / 3.0
    if not (K > 0 and zeta > 0 and R > 0):
        raise ValueError("radial_flow_3d needs λ + 4μ/3 > 0, ζ > 0 and R > 0")
    S = np.array([[-2.0, 0.0], [0.0, 0.0]])

    def f(r, y):
        return np.vstack([y[1], (zeta * y[0] - dm(r)) / K])

    def bc(ya, yb):
        return np.array([ya[0], K * yb[1] - 4.0 * mu * yb[0] / R + m(R)])

    x = R * np.linspace(0.0, 1.0, n_initial) ** 1.5
    sol = solve_bvp(f, bc, x, np.zeros((2, x.size)), S=S, tol=tol, max_nodes=200000, bc_tol=1e-12)
    if not sol.success:
        raise RuntimeError(f"radial_flow_3d: solve_bvp did not converge: {sol.message}")
    return RadialFlow3D(sol, m, R, mu, lam, zeta)


def radial_flow_3d_bessel(m, dm, R: float, mu: float, lam: float, zeta: float = 1.0):
    """The same BVP by variation of parameters with y₁ = i₁(kr), y₂ = k₁(kr) (quadrature only).

    Wronskian W = y₁y₂' − y₁'y₂ = −c/r² for y₂ = e^{−x}(1 + 1/x)/x, x = kr: with c = 1/k (checked
    numerically below); u_p(r) = ∫₀^r G(r, s) g(s) ds, g = −m'/K, G = [y₁(s) y₂(r) − y₁(r) y₂(s)]/W(s)
    for s < r; A y₁ added for σ_rr(R) = 0. Returns u(r) for an array r (slow)."""
    K = lam + 4.0 * mu / 3.0
    k = np.sqrt(zeta / K)
    g = lambda s: -dm(s) / K

    def y1(r):
        x = k * r
        return (x * np.cosh(x) - np.sinh(x)) / x**2 if x > 1e-3 else x / 3 + x**3 / 30

    def dy1(r):
        x = k * r
        if x <= 1e-3:
            return k * (1 / 3 + x**2 / 10)
        return k * (np.sinh(x) / x - 2 * (x * np.cosh(x) - np.sinh(x)) / x**3)

    def y2(r):
        x = k * r
        return np.exp(-x) * (1 + 1 / x) / x

    def dy2(r):
        x = k * r
        return -k * np.exp(-x) * (1 / x + 2 / x**2 + 2 / x**3)

    def wr(r):
        return y1(r) * dy2(r) - dy1(r) * y2(r)

    def up_and_dup(r):
        if r == 0.0:
            return 0.0, 0.0
        a = quad(lambda s: y1(s) * g(s) / wr(s), 0.0, r, epsabs=0, epsrel=1e-12, limit=200)[0]
        b = quad(lambda s: y2(s) * g(s) / wr(s), 0.0, r, epsabs=0, epsrel=1e-12, limit=200)[0]
        return y2(r) * a - y1(r) * b, dy2(r) * a - dy1(r) * b

    upR, dupR = up_and_dup(R)
    c = lam - 2 * mu / 3
    # σ_rr(R) = m(R) + K u'(R) + 2c u(R)/R = 0
    A = -(m(R) + K * dupR + 2 * c * upR / R) / (K * dy1(R) + 2 * c * y1(R) / R)

    def u(r):
        r = np.atleast_1d(np.asarray(r, dtype=float))
        return np.array([up_and_dup(float(s))[0] + A * y1(s) for s in r])

    return u
