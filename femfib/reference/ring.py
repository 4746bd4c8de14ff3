"""Independent 1D reference for a closed Kelvin–Voigt fiber ring contracting in a disk of network.

This module imports nothing of femfib (a reference must not share code with what it checks): the
network flow of a uniform ring is reduced to a radial problem solved in closed form with modified
Bessel functions, checked against ``scipy.integrate.solve_bvp``, and the ring's radius obeys a scalar
ODE integrated with ``scipy.integrate.solve_ivp``.

The flow of a ring line force
-----------------------------
The network (femfib's equations) obeys on the disk r < R_d

    div σ + F = ζ u,    σ = (λ − 2μ/3) div u I + μ (∇u + ∇uᵀ),    σ·n = 0 on r = R_d,

with no myosin. A ring on the circle r = R pulling inward with a uniform line density f (force per unit
length, inward positive) exerts F = −f δ(r − R) e_r on the network. By symmetry u = u(r) e_r and, with
c = λ − 2μ/3 and K = c + 2μ = λ + 4μ/3 (the derivation of :mod:`femfib.reference.radial` with m ≡ 0),

    σ_rr = K u' + c u/r,   σ_θθ = c u' + K u/r,   dσ_rr/dr + (σ_rr − σ_θθ)/r − f δ(r − R) = ζ u.

Away from r = R this is K (u'' + u'/r − u/r²) = ζ u, the modified Bessel equation of order one in
x = k r, k = √(ζ/K): u = A I₁(kr) inside (u(0) = 0 rules out K₁), u = B I₁(kr) + C K₁(kr) outside.
Integrating the force balance over (R − ε, R + ε): u is continuous and u/r bounded, so only the jump of
σ_rr survives, [σ_rr]_R = f, i.e.

    K [u']_R = K (u'(R⁺) − u'(R⁻)) = f.

Sign check: f > 0 (contractile ring) makes u' jump *up*; u has a V-shaped minimum at R and u(R) < 0,
the network flows inward with the ring. The outer no-stress condition is

    σ_rr(R_d) = K u'(R_d) + c u(R_d)/R_d = 0.

Write S_Z = K k Z₁'(kR_d) + c Z₁(kR_d)/R_d for Z = I, K (Z₁' the derivative in x; I₁' = I₀ − I₁/x,
K₁' = −K₀ − K₁/x). The outer solution is φ(r) = S_K I₁(kr) − S_I K₁(kr) up to a factor, the inner
ψ(r) = I₁(kr). Continuity and the jump give u(R) = ψ(R) φ(R) f / (K W) with the Wronskian
W = ψφ' − ψ'φ = −S_I k (I₁K₁' − I₁'K₁)(kR) = S_I / R (since I₁K₁' − I₁'K₁ = −1/x). Hence

    u(R) = −g(R) f,    g(R) = (R/K) I₁(kR) [K₁(kR) − (S_K/S_I) I₁(kR)]                  (1)

the mobility of the line (velocity per unit line density). S_K = −K k K₀ − 2μ K₁/R_d < 0, and
S_I = K k I₀ − 2μ I₁/R_d ≥ k (λ + μ/3) I₀ > 0 (I₁/x = (I₀ − I₂)/2 ≤ I₀/2), so the boundary term adds to
g: a finite free disk is more mobile than the unbounded network.

Limits (checked in tests/test_ring_reference.py):

* unbounded network (R_d → ∞): S_K/S_I ~ e^{−2kR_d} → 0, g∞ = (R/K) I₁(kR) K₁(kR);
  small kR: I₁K₁ → 1/2, g∞ → R/(2K); large kR: I₁K₁ ~ 1/(2kR), g∞ → 1/(2√(ζK)), the mobility of a
  straight line force in 1D (K u'' = ζ u, K [u'] = f ⇒ u(0) = −f/(2kK)).
* no drag (ζ → 0), finite disk: u = A r inside, B r + C/r outside; the jump gives C = −R²/(2K) and the
  outer condition (K + c) B = 2μ C/R_d², so

      g₀ = R/(2K) + μ R³ / (K (K + c) R_d²),   K + c = 2λ + 2μ/3.                          (2)

The ring
--------
A closed ring of N nodes on a circle of radius R (a regular N-gon) with total rest length L0 = 2π R0,
rest spacings Δq = L0/N, chord ℓ = 2R sin(π/N). Per segment femfib (femfib/fibers/forces.py) uses
T = K_E (ℓ/Δq − 1) + ξ ℓ̇/Δq; with the chord factor s = sin(π/N)/(π/N), ℓ/Δq = s R/R0 and
ℓ̇/Δq = s Ṙ/R0, so

    T = K_E (s R/R0 − 1) + ξ s Ṙ/R0.

Each node is pulled inward by 2 T sin(π/N) (its two segments); spread over the arc 2πR/N per node this
is the line density f = s T / R (Laplace's law, f = T/R, for s = 1). The nodes move with the network,
Ṙ = u(R) = −g(R) f, which is linear in Ṙ:

    Ṙ = −g(R) s K_E (s R − R0) / (R R0 + g(R) s² ξ).                                       (3)

For N = 188, 1 − s = 4.7e-5: s changes ΔR = R(0) − R(t) by ~1e-4 relative here (N = None gives the
smooth ring, s = 1). The ring relaxes to R∞ = R0/s. Linearised about R∞ (small strain) it relaxes
exponentially with

    τ = (R∞ R0 + g(R∞) s² ξ) / (g(R∞) s² K_E)  =  ξ/K_E + R0²/(g(R0) K_E)   (s = 1),          (4)

the isolated fiber's τ_L = ξ/K_E of the paper (no myosin) plus the network's resistance R0²/(g K_E).
(3) is separable: t(R) = ∫_R^{R(0)} (R' R0 + g s² ξ)/(g s K_E (s R' − R0)) dR', an independent check of
the integration.

Not modelled here (what a discretisation of the ring adds): the N point loads of a real node ring see a
log-singular 2D self-flow that a continuous line does not (it matters only once the network is resolved
below the node spacing 2πR/N); an immersed-boundary representation smears the line over about a mesh
cell. Both are what the comparison measures.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.integrate import quad, solve_bvp, solve_ivp
from scipy.special import ive, kve

__all__ = [
    "line_mobility",
    "line_mobility_no_drag",
    "line_mobility_bvp",
    "chord_factor",
    "ring_rate",
    "relaxation_time",
    "ring_contraction",
    "ring_contraction_euler",
    "ring_time_of_radius",
    "RingSolution",
]


def _bulk(mu: float, lam: float, zeta: float):
    K = lam + 4.0 * mu / 3.0
    if not (mu > 0 and K > 0 and zeta > 0):
        raise ValueError("the ring reference needs μ > 0, λ + 4μ/3 > 0 and ζ > 0")
    return K, lam - 2.0 * mu / 3.0, float(np.sqrt(zeta / K))


def line_mobility(R, mu: float, lam: float, zeta: float = 1.0, disk_radius: float | None = 0.5):
    """g(R) of eq. (1): the inward speed of the network on the circle r = R per unit inward line density.

    ``disk_radius`` R_d (> R) is the free disk's radius; None is the unbounded network. Vectorised in R.
    Evaluated with exponentially scaled Bessel functions (ive, kve), so large kR_d do not overflow."""
    K, c, k = _bulk(mu, lam, zeta)
    R = np.asarray(R, dtype=float)
    x = k * R
    i1, k1 = ive(1, x), kve(1, x)  # I₁ = i1 eˣ, K₁ = k1 e⁻ˣ
    g = R / K * i1 * k1  # the scale factors cancel in I₁K₁
    if disk_radius is None:
        return g
    Rd = float(disk_radius)
    if np.any(R >= Rd) or np.any(R <= 0):
        raise ValueError(f"line_mobility: the ring radius must lie in (0, {Rd})")
    xd = k * Rd
    # S_I e^{−x_d} and S_K e^{x_d}, from I₁' = I₀ − I₁/x and K₁' = −K₀ − K₁/x
    sI = K * k * (ive(0, xd) - ive(1, xd) / xd) + c * ive(1, xd) / Rd
    sK = K * k * (-kve(0, xd) - kve(1, xd) / xd) + c * kve(1, xd) / Rd
    # (S_K/S_I) I₁(kR)² = (sK/sI) e^{−2 x_d} i1² e^{2x}
    return g - R / K * (sK / sI) * i1**2 * np.exp(2.0 * (x - xd))


def line_mobility_no_drag(R, mu: float, lam: float, disk_radius: float):
    """g₀ of eq. (2), the ζ → 0 limit on a disk of radius R_d (u = A r, B r + C/r)."""
    K, c = lam + 4.0 * mu / 3.0, lam - 2.0 * mu / 3.0
    R = np.asarray(R, dtype=float)
    return R / (2.0 * K) + mu * R**3 / (K * (K + c) * disk_radius**2)


def line_mobility_bvp(R: float, mu: float, lam: float, zeta: float = 1.0, disk_radius: float = 0.5, tol=1e-10):
    """g(R) from a numerical solve of the same two-region BVP (``solve_bvp``), for checking eq. (1).

    Both regions are mapped to s ∈ [0, 1] (inner r = R s, outer r = R + (R_d − R) s) and solved as one
    system of four unknowns y = (u_in, w_in, u_out, w_out), w = div u = u' + u/r, with f = 1:

        u' = w − u/r,   w' = ζ u / K           (each region),
        u_in(0) = 0,  u_in(R) = u_out(R),  K (w_out − w_in)(R) = f,  K w_out(R_d) − 2μ u_out(R_d)/R_d = 0

    ([u'] = [w] since u is continuous; σ_rr = K w − 2μ u/r). The inner u' = w − u/r is singular at the
    centre: it is passed as solve_bvp's S term (S y / s). Returns (g, solution)."""
    K, _, _ = _bulk(mu, lam, zeta)
    Rd = float(disk_radius)
    a, b = R, Rd - R
    S = np.zeros((4, 4))
    S[0, 0] = -1.0  # d u_in/ds = a w_in − u_in/s

    def rhs(s, y):
        r_out = R + b * s
        return np.vstack([a * y[1], a * zeta * y[0] / K, b * (y[3] - y[2] / r_out), b * zeta * y[2] / K])

    def bc(y0, y1):
        return np.array([y0[0], y1[0] - y0[2], K * (y0[3] - y1[1]) - 1.0, K * y1[3] - 2.0 * mu * y1[2] / Rd])

    s = np.linspace(0.0, 1.0, 201)
    sol = solve_bvp(rhs, bc, s, np.zeros((4, s.size)), S=S, tol=tol, max_nodes=500000, bc_tol=1e-13)
    if not sol.success:
        raise RuntimeError(f"line_mobility_bvp: solve_bvp did not converge: {sol.message}")
    return -float(sol.y[0, -1]), sol


def chord_factor(n_nodes: int | None) -> float:
    """s = sin(π/N)/(π/N): chord over rest-arc ratio of a regular N-gon (None: 1, the smooth ring)."""
    if n_nodes is None:
        return 1.0
    a = np.pi / int(n_nodes)
    return float(np.sin(a) / a)


def ring_rate(R, R0, KE, xi, mu, lam, zeta=1.0, disk_radius=0.5, n_nodes=None):
    """dR/dt of eq. (3)."""
    s = chord_factor(n_nodes)
    g = line_mobility(R, mu, lam, zeta, disk_radius)
    return -g * s * KE * (s * R - R0) / (R * R0 + g * s * s * xi)


def relaxation_time(R0, KE, xi, mu, lam, zeta=1.0, disk_radius=0.5, n_nodes=None) -> float:
    """τ of eq. (4): the small-strain relaxation time about the equilibrium R∞ = R0/s."""
    s = chord_factor(n_nodes)
    Rinf = R0 / s
    g = float(line_mobility(Rinf, mu, lam, zeta, disk_radius))
    return (Rinf * R0 + g * s * s * xi) / (g * s * s * KE)


@dataclass(frozen=True)
class RingSolution:
    """R(t) of the ring (callable on times in [0, t_end]); ``dRdt(t)``; the parameters."""

    sol: object
    R_initial: float
    t_end: float
    params: dict

    def __call__(self, t):
        return self.sol.sol(np.asarray(t, dtype=float))[0]

    def dRdt(self, t):
        p = self.params
        return ring_rate(self(t), **p)

    @property
    def contraction(self) -> float:
        """ΔR = R(0) − R(t_end)."""
        return self.R_initial - float(self(self.t_end))


def ring_contraction(
    R_initial,
    t_end,
    R0,
    KE,
    xi,
    mu,
    lam,
    zeta=1.0,
    disk_radius=0.5,
    n_nodes=None,
    rtol=1e-12,
    atol=1e-15,
) -> RingSolution:
    """Integrate eq. (3) from R(0) = R_initial to t_end (DOP853, dense output, rtol 1e-12)."""
    params = dict(R0=R0, KE=KE, xi=xi, mu=mu, lam=lam, zeta=zeta, disk_radius=disk_radius, n_nodes=n_nodes)
    sol = solve_ivp(
        lambda t, y: [ring_rate(y[0], **params)],
        (0.0, float(t_end)),
        [float(R_initial)],
        method="DOP853",
        rtol=rtol,
        atol=atol,
        dense_output=True,
    )
    if not sol.success:
        raise RuntimeError(f"ring_contraction: solve_ivp failed: {sol.message}")
    return RingSolution(sol, float(R_initial), float(t_end), params)


def ring_contraction_euler(R_initial, dt, n_steps, R0, KE, xi, mu, lam, zeta=1.0, disk_radius=0.5, n_nodes=None):
    """Eq. (3) by forward Euler, R_{n+1} = R_n + dt Ṙ(R_n): the time-discretisation error alone of a
    scheme that moves the nodes with the velocity solved at the step's start (shape (n_steps + 1,))."""
    R = np.empty(n_steps + 1)
    R[0] = R_initial
    for n in range(n_steps):
        R[n + 1] = R[n] + dt * ring_rate(R[n], R0, KE, xi, mu, lam, zeta, disk_radius, n_nodes)
    return R


def ring_time_of_radius(R, R_initial, R0, KE, xi, mu, lam, zeta=1.0, disk_radius=0.5, n_nodes=None) -> float:
    """t at which the ring reaches radius R, by quadrature of the separated eq. (3) (an independent
    check of :func:`ring_contraction`'s integration)."""
    p = dict(R0=R0, KE=KE, xi=xi, mu=mu, lam=lam, zeta=zeta, disk_radius=disk_radius, n_nodes=n_nodes)
    return quad(lambda r: -1.0 / ring_rate(r, **p), R, R_initial, epsabs=0.0, epsrel=1e-13, limit=200)[0]
