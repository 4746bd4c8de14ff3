"""Independent 1D reference for a radially symmetric myosin spot on a FREE disk whose outline moves with the network.

This module does not use femfib's network or myosin solvers (nor :mod:`femfib.reference.radial`): it
discretises the radial problem on its own grid.

Model
-----
A disk 0 ≤ r ≤ R(t) without fibers carries bound myosin m(r, t) and free myosin b(r, t). At each time the
network velocity u(r) e_r solves the radial force balance of :mod:`femfib.reference.radial`,

    K (u'' + u'/r − u/r²) + m' = ζ u,   u(0) = 0,   σ_rr(R) = m + (λ + 4μ/3) u' + (λ − 2μ/3) u/R = 0,

(K = λ + 4μ/3), and the outline moves with the network,  dR/dt = u(R). The myosin obeys
(femfib.network.fem_myosin: α unbinds, β binds)

    ∂m/∂t + ∇·(m u) = −α m + β b,        ∂b/∂t = d0 Δb + α m − β b.

Bound myosin moves with the network, so nothing of it crosses the outline (which moves with the
network too). Free myosin is not advected by u; its domain [0, R(t)] moves with the outline. With a
mesh that moves with velocity w(r, t) (w(R) = dR/dt), the free-myosin equation in ALE form is

    ∂b/∂t|_mesh − w ∂b/∂r = d0 Δb + α m − β b,

and the outline is a moving no-flux wall: the flux of b relative to the wall vanishes,

    −d0 ∂b/∂r − w(R) b = 0   at r = R(t),   i.e.  d0 ∂b/∂r = −(dR/dt) b,

so that d/dt ∫_0^R b 2πr dr = ∫ (α m − β b) 2πr dr exactly. On a fixed outline (dR/dt = 0) this is the
usual ∂b/∂r = 0. Note: the plain Neumann condition ∂b/∂r = 0 on a MOVING outline is not no-flux: the
receding wall then sweeps free myosin out of the cell at the rate 2πR |dR/dt| b(R), and ∫(m + b) is not
conserved. That variant is available as ``free_wall="neumann"`` (for comparison with a discretisation
that uses it); the default ``free_wall="no-flux"`` is the conservative condition above.

Discretisation (method of lines, second order in space and time)
-----------------------------------------------------------------
Grid: nodes 0 = r_0 < r_1 < … < r_N = R, uniform at t = 0, moving with the network (Lagrangian):
dr_j/dt = w_j = u(r_j). Cell i is the annulus [r_i, r_{i+1}], area A_i = π(r_{i+1}² − r_i²).

* Bound myosin: the cell amounts M_i = ∫_cell m dA. Because the faces move with u, transport moves no
  bound myosin between cells: dM_i/dt = −α M_i + β B_i exactly, and ∫m changes only by exchange. The
  density is the cell mean m_i = M_i / A_i (second order at the cell centroid).
* Free myosin: the cell amounts B_i = ∫_cell b dA, a conservative finite-volume scheme on the moving
  cells (Reynolds transport theorem):

      dB_i/dt = G_{i+1} − G_i + α M_i − β B_i,      G_j = 2π r_j (d0 ∂b/∂r + w_j b)(r_j),

  G_0 = 0 at the centre and G_N = 0 at the outline (the no-flux wall above), so Σ(M_i + B_i) changes
  only by round-off. At interior faces ∂b/∂r is the difference of the neighbouring cell means over the
  distance of their centroids and b is interpolated linearly between them.
* Velocity: P1 finite elements on the same nodes for the weak form (v(0) = 0, no-stress natural)

      ∫_0^R [(λ − 2μ/3)(u' + u/r)(v' + v/r) + 2μ (u'v' + uv/r²) + ζ uv] r dr = −∫_0^R m (rv)' dr,

  integrated exactly (the 1/r terms by a logarithm recurrence near the centre, 10-point Gauss–Legendre
  elsewhere). With m the piecewise-constant cell mean, the right-hand side is r_j (m_j − m_{j−1}) at
  node j and −R m_{N−1} at the outline. The matrix is tridiagonal and symmetric positive definite.
* Time: the IMEX Runge–Kutta scheme ARS(2,2,2) (Ascher, Ruuth & Spiteri 1997, L-stable, second order):
  diffusion of b implicit (a tridiagonal solve on the stage's grid), everything else explicit (the
  velocity solved at each stage). The grid and the myosin amounts advance together as one ODE system.

Fixed outline (``fixed_boundary=True``): the outer node stays at R0 (w_N = 0) while the interior nodes
move with u; the network then flows in (u(R) < 0) bringing m = 0 (inflow condition) or out carrying the
outer cell's mean, and b obeys ∂b/∂r = 0 at R0. The t = 0 velocity is the fixed-disk BVP of
:mod:`femfib.reference.radial`.

Uniform myosin m ≡ m0 (``uniform_myosin_flow``): m' = 0, so u = A I₁(kr), k = √(ζ/K), and the no-stress
condition gives A = −m0 / [K k I₁'(kR) + (λ − 2μ/3) I₁(kR)/R] with I₁' (x) = I₀(x) − I₁(x)/x; the
outline moves at dR/dt = A I₁(kR) < 0 (contraction) for m0 > 0.

Line tension alone (``tension_disk_radius``): a passive disk (no myosin) whose outline carries a line
tension γ has the traction σ_rr(R) = −γ κ = −γ/R on its outline, the same condition as a uniform myosin
m0 = γ/R on a stress-free one: u = C I₁(kr) with C = −(γ/R) / [K k I₁'(kR) + (λ − 2μ/3) I₁(kR)/R], and
the radius obeys the ODE dR/dt = C(R) I₁(kR), integrated here to round-off (an adaptive Runge–Kutta at
rtol 1e-12). The flow stays radial and uniform in time along its radius: nothing else has a time scale.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import solve_banded
from scipy.special import i0, i1

__all__ = [
    "free_disk",
    "FreeDiskSolution",
    "contracting_spot_case",
    "uniform_myosin_flow",
    "uniform_myosin_edge_speed",
    "tension_disk_radius",
    "FREE_WALLS",
]

#: boundary conditions for the free myosin on a moving outline (module docstring)
FREE_WALLS = ("no-flux", "neumann")

# ARS(2,2,2): explicit and implicit tableaus (Ascher, Ruuth & Spiteri 1997, section 2.6)
_GAMMA = 1.0 - 1.0 / np.sqrt(2.0)
_DELTA = 1.0 - 1.0 / (2.0 * _GAMMA)
_GAUSS_X, _GAUSS_W = np.polynomial.legendre.leggauss(10)
_GAUSS_T, _GAUSS_WT = 0.5 * (_GAUSS_X + 1.0), 0.5 * _GAUSS_W
_NEAR_CENTRE = 10.0  # cells with r_inner / h below this integrate 1/r by the exact recurrence


# ----------------------------------------------------------------------------- the test case


def contracting_spot_case() -> dict:
    """Keyword arguments of :func:`free_disk` for the tests' and the study's contracting disk.

    The paper's network and rates (μ = 0.6, λ = 0.4, ζ = 1, α = β = 0.5623) on R0 = 0.5, with
    m0 = b0 = 0.5 exp(−r²/0.1²) + 0.02 and d0 = 0.01, to t_end = 1. Measured: R falls from 0.5 to 0.484
    (3.2%: half from the spot's far field, half from the uniform 0.02 background, which also keeps b ≠ 0
    at the moving wall) while max m rises smoothly from 0.52 to 0.63. A spot of amplitude 1 without
    background (d0 = 0.00178 or 0.01) raises max m 2.6–3.4× by t = 1, amplitude 2 collapses before t = 1
    (compression at the centre outruns unbinding: no diffusion acts on m).
    """

    def spot(r):
        return 0.5 * np.exp(-(np.asarray(r, dtype=float) ** 2) / 0.1**2) + 0.02

    return dict(R0=0.5, mu=0.6, lam=0.4, zeta=1.0, alpha=0.5623, beta=0.5623, d0=0.01, m0=spot, b0=spot, t_end=1.0)


# ----------------------------------------------------------------------------- analytic: uniform myosin


def uniform_myosin_flow(m0: float, R: float, mu: float, lam: float, zeta: float = 1.0):
    """u(r) = A I₁(kr) for a uniform bound myosin m0 on a disk of radius R (module docstring)."""
    K = lam + 4.0 * mu / 3.0
    k = np.sqrt(zeta / K)
    x = k * R
    dI = i0(x) - i1(x) / x
    A = -m0 / (K * k * dI + (lam - 2.0 * mu / 3.0) * i1(x) / R)
    return lambda r: A * i1(k * np.asarray(r, dtype=float))


def uniform_myosin_edge_speed(m0: float, R: float, mu: float, lam: float, zeta: float = 1.0) -> float:
    """dR/dt = u(R) of a free disk of radius R with uniform bound myosin m0 (negative: it contracts)."""
    return float(uniform_myosin_flow(m0, R, mu, lam, zeta)(R))


def tension_disk_radius(times, R0: float, gamma: float, mu: float, lam: float, zeta: float = 1.0) -> np.ndarray:
    """R(t) at `times` of a passive free disk of initial radius R0 under the line tension γ alone (module
    docstring): dR/dt = u(R), u the radial flow of the traction −γ/R."""
    from scipy.integrate import solve_ivp

    times = np.atleast_1d(np.asarray(times, dtype=float))
    rate = lambda t, R: [uniform_myosin_edge_speed(gamma / R[0], R[0], mu, lam, zeta)]
    sol = solve_ivp(rate, (0.0, float(times.max())), [R0], method="DOP853", rtol=1e-12, atol=1e-15, dense_output=True)
    return sol.sol(times)[0]


# ----------------------------------------------------------------------------- grid geometry


def annulus_areas(r):
    """Areas π(r_{i+1}² − r_i²) of the cells between consecutive nodes r."""
    return np.pi * (r[1:] ** 2 - r[:-1] ** 2)


def annulus_centroids(r):
    """Centroids (2/3)(b³ − a³)/(b² − a²) of the annuli [a, b] between consecutive nodes."""
    a, b = r[:-1], r[1:]
    return 2.0 / 3.0 * (a * a + a * b + b * b) / (a + b)


def cell_amounts(density, r, n_gauss: int = 8):
    """∫_cell density(r) 2πr dr over each annulus (Gauss–Legendre, n_gauss points per cell)."""
    x, wq = np.polynomial.legendre.leggauss(n_gauss)
    a, h = r[:-1, None], (r[1:] - r[:-1])[:, None]
    rq = a + 0.5 * h * (x + 1.0)
    return (np.asarray(density(rq), dtype=float) * 2.0 * np.pi * rq * 0.5 * h * wq).sum(axis=1)


# ----------------------------------------------------------------------------- network velocity (P1 FEM)


def inverse_r_integrals(a, h):
    """∫_a^{a+h} φ_p φ_q / r dr for the P1 hat functions of the cell, as (pp, pq, qq), φ_p = 1 − t,
    φ_q = t, t = (r − a)/h. Near the centre (a/h < 10) exactly by J_n = ∫_0^1 t^n/(s + t) dt,
    J_0 = log(1 + 1/s), J_n = 1/n − s J_{n−1}; elsewhere by 10-point Gauss–Legendre (error ~ (2s)^−20)."""
    s = a / h
    far = s >= _NEAR_CENTRE
    t, wt = _GAUSS_T, _GAUSS_WT
    inv = 1.0 / (s[far, None] + t)
    out = np.empty((3, a.size))
    out[0, far] = (inv * (1 - t) ** 2) @ wt
    out[1, far] = (inv * t * (1 - t)) @ wt
    out[2, far] = (inv * t * t) @ wt
    near = ~far
    sn = s[near]
    with np.errstate(divide="ignore", invalid="ignore"):
        j0 = np.where(sn > 0, np.log1p(1.0 / np.where(sn > 0, sn, 1.0)), np.inf)
        j1 = np.where(sn > 0, 1.0 - sn * j0, 1.0)
        j2 = np.where(sn > 0, 0.5 - sn * j1, 0.5)
    # (1 − t)² = 1 − 2t + t²; t(1 − t) = t − t²;  the centre cell (s = 0) has only a finite qq entry
    out[0, near] = j0 - 2 * j1 + j2
    out[1, near] = j1 - j2
    out[2, near] = j2
    return out  # ∫_a^{a+h} φφ/r dr = ∫_0^1 φφ/(s + t) dt: h cancels


def network_matrix(r, mu: float, lam: float, zeta: float):
    """The tridiagonal P1 stiffness of the radial weak form (module docstring) on the nodes r_1 … r_N
    (u(r_0 = 0) = 0 eliminated), in solve_banded's (1, 1) layout."""
    c = lam - 2.0 * mu / 3.0
    a, h = r[:-1], r[1:] - r[:-1]
    rm = 0.5 * (r[:-1] + r[1:])
    # per cell, with φ_p = 1 − t, φ_q = t (t = (r − a)/h): ∫ φ'ψ' r dr = ±rm/h; ∫ (φ'ψ + φψ') dr = −1 (pp),
    # +1 (qq), 0 (pq); ∫ φψ r dr = h ∫ φψ (a + ht) dt; ∫ φψ/r dr from inverse_r_integrals. The weak form's
    # (φ' + φ/r)(ψ' + ψ/r) r = φ'ψ' r + (φ'ψ + φψ') + φψ/r and (φ'ψ' + φψ/r²) r = φ'ψ' r + φψ/r.
    grad = rm / h
    mass_pp = h * (a / 3 + h / 12)
    mass_pq = h * (a / 6 + h / 12)
    mass_qq = h * (a / 3 + h / 4)
    inv_pp, inv_pq, inv_qq = inverse_r_integrals(a, h)
    k_pp = c * (grad - 1.0 + inv_pp) + 2 * mu * (grad + inv_pp) + zeta * mass_pp
    k_qq = c * (grad + 1.0 + inv_qq) + 2 * mu * (grad + inv_qq) + zeta * mass_qq
    k_pq = c * (-grad + inv_pq) + 2 * mu * (-grad + inv_pq) + zeta * mass_pq
    n = r.size - 1  # unknowns u_1 … u_N
    diag = np.zeros(n)
    diag += k_qq  # node i + 1 is the q-end of cell i
    diag[:-1] += k_pp[1:]  # node j is the p-end of cell j (j ≥ 1)
    ab = np.zeros((3, n))
    ab[1] = diag
    ab[0, 1:] = k_pq[1:]
    ab[2, :-1] = k_pq[1:]
    return ab


def myosin_load(r, m):
    """−∫ m (rv)' dr for v = φ_j, j = 1 … N, with m the piecewise-constant cell means."""
    load = np.empty(r.size - 1)
    load[:-1] = r[1:-1] * (m[1:] - m[:-1])
    load[-1] = -r[-1] * m[-1]
    return load


def network_velocity(r, m, mu: float, lam: float, zeta: float):
    """Nodal u(r_j), j = 0 … N (u_0 = 0), of the radial force balance for cell means m."""
    u = np.zeros(r.size)
    u[1:] = solve_banded((1, 1), network_matrix(r, mu, lam, zeta), myosin_load(r, m))
    return u


# ----------------------------------------------------------------------------- free myosin fluxes


def free_myosin_diffusion(r, d0: float):
    """The tridiagonal operator L (solve_banded (1, 1) layout) with (L B)_i = D_{i+1} − D_i,
    D_j = 2π r_j d0 ∂b/∂r(r_j), b the cell means B/A; D_0 = D_N = 0."""
    A, rho = annulus_areas(r), annulus_centroids(r)
    g = 2.0 * np.pi * r[1:-1] * d0 / (rho[1:] - rho[:-1])  # interior faces j = 1 … N−1
    n = A.size
    ab = np.zeros((3, n))
    # D_j = g_j (B_j/A_j − B_{j−1}/A_{j−1});  cell i gets +D_{i+1} − D_i
    ab[1, :-1] -= g / A[:-1]  # from +D_{i+1}: −g_{i+1} B_i / A_i
    ab[1, 1:] -= g / A[1:]  # from −D_i: −g_i B_i / A_i
    ab[0, 1:] = g / A[1:]  # (i, i+1): +g_{i+1} / A_{i+1}
    ab[2, :-1] = g / A[:-1]  # (i+1, i): +g_{i+1} / A_i
    return ab


def banded_apply(ab, x):
    """y = L x for a tridiagonal L in solve_banded's (1, 1) layout."""
    y = ab[1] * x
    y[:-1] += ab[0, 1:] * x[1:]
    y[1:] += ab[2, :-1] * x[:-1]
    return y


def free_myosin_sweep(r, w, b, free_wall: str):
    """(W_{i+1} − W_i) per cell, W_j = 2π r_j w_j b(r_j): the free myosin a moving face sweeps past.
    W_0 = 0; at the outline W_N = 0 for the no-flux wall, or 2πR w_N b(R) for ∂b/∂r = 0 (b(R) ≈ the outer
    cell mean, second order since the slope vanishes there)."""
    rho = annulus_centroids(r)
    theta = (r[1:-1] - rho[:-1]) / (rho[1:] - rho[:-1])
    face_b = np.empty(r.size)
    face_b[0] = 0.0
    face_b[1:-1] = (1 - theta) * b[:-1] + theta * b[1:]
    face_b[-1] = b[-1] if free_wall == "neumann" else 0.0
    W = 2.0 * np.pi * r * w * face_b
    return W[1:] - W[:-1]


# ----------------------------------------------------------------------------- the ODE system


@dataclass
class DiskModel:
    """Parameters of the free-disk problem and the explicit/implicit halves of its ODE system."""

    mu: float
    lam: float
    zeta: float
    alpha: float
    beta: float
    d0: float
    fixed_boundary: bool = False
    free_wall: str = "no-flux"

    def velocity(self, r, M):
        """Nodal network velocity for the cell amounts M on nodes r."""
        return network_velocity(r, M / annulus_areas(r), self.mu, self.lam, self.zeta)

    def mesh_velocity(self, u):
        """Node velocities: the network's, but the outer node stays put on a fixed outline."""
        w = u.copy()
        if self.fixed_boundary:
            w[-1] = 0.0
        return w

    def explicit_rate(self, r, M, B):
        """(dr/dt, dM/dt, dB/dt) of transport and exchange (everything but the diffusion of b)."""
        A = annulus_areas(r)
        u = self.velocity(r, M)
        w = self.mesh_velocity(u)
        exchange = -self.alpha * M + self.beta * B
        dM = exchange.copy()
        # outflow of bound myosin through a fixed outline (relative velocity u − w; inflow brings m = 0)
        dM[-1] -= 2.0 * np.pi * r[-1] * max(u[-1] - w[-1], 0.0) * M[-1] / A[-1]
        dB = -exchange + free_myosin_sweep(r, w, B / A, self.free_wall)
        return w, dM, dB

    def diffusion(self, r):
        """The implicit half: tridiagonal L(r) with dB/dt = L B."""
        return free_myosin_diffusion(r, self.d0)


def imex_step(model: DiskModel, r, M, B, dt: float):
    """One ARS(2,2,2) step of the grid r and the amounts M, B (explicit transport/exchange, implicit
    diffusion). Returns (r, M, B)."""
    g, d = _GAMMA, _DELTA
    # stage 1 is the old state (explicit rate only: the implicit tableau's first column is 0)
    k1 = model.explicit_rate(r, M, B)
    # stage 2: Y2 = y + dt γ E1 + dt γ I(Y2)
    r2, M2 = r + dt * g * k1[0], M + dt * g * k1[1]
    L2 = model.diffusion(r2)
    B2 = implicit_solve(L2, B + dt * g * k1[2], dt * g)
    i2 = banded_apply(L2, B2)
    k2 = model.explicit_rate(r2, M2, B2)
    # stage 3: Y3 = y + dt (δ E1 + (1 − δ) E2) + dt ((1 − γ) I2 + γ I(Y3));  stiffly accurate: y⁺ = Y3
    r3 = r + dt * (d * k1[0] + (1 - d) * k2[0])
    M3 = M + dt * (d * k1[1] + (1 - d) * k2[1])
    L3 = model.diffusion(r3)
    B3 = implicit_solve(L3, B + dt * (d * k1[2] + (1 - d) * k2[2]) + dt * (1 - g) * i2, dt * g)
    return r3, M3, B3


def implicit_solve(L, rhs, h: float):
    """x with (I − h L) x = rhs, L tridiagonal in solve_banded's layout."""
    ab = -h * L
    ab[1] += 1.0
    return solve_banded((1, 1), ab, rhs)


# ----------------------------------------------------------------------------- driver and result


@dataclass
class FreeDiskSolution:
    """The saved frames of :func:`free_disk`.

    Arrays over the saved times: ``t``, ``R`` (outline radius), ``m_peak`` and ``b_peak`` (largest cell
    mean), ``total_bound`` (∫m), ``total_free`` (∫b), ``total`` (∫(m + b)), ``edge_speed`` (dR/dt = u(R);
    0 on a fixed outline, where ``edge_flow`` still gives u(R)). Per frame k: ``nodes[k]`` (r_0 … r_N),
    ``velocity[k]`` (u at the nodes), ``bound[k]`` and ``free[k]`` (cell means), ``centroids[k]``.
    ``profile(k)`` gives (centroids, m, b) of frame k; ``steps`` and ``dt`` the time stepping."""

    t: np.ndarray
    R: np.ndarray
    m_peak: np.ndarray
    b_peak: np.ndarray
    total_bound: np.ndarray
    total_free: np.ndarray
    total: np.ndarray
    edge_speed: np.ndarray
    edge_flow: np.ndarray
    nodes: list = field(repr=False)
    velocity: list = field(repr=False)
    bound: list = field(repr=False)
    free: list = field(repr=False)
    centroids: list = field(repr=False)
    steps: int = 0
    dt: float = 0.0

    def profile(self, k: int = -1):
        """(cell centroids, bound myosin m, free myosin b) of saved frame k."""
        return self.centroids[k], self.bound[k], self.free[k]


def save_steps(save_times, t_end: float, n_steps: int):
    """The step index of each save time (each must be a multiple of the step, to 1e-9 of it)."""
    times = np.array([0.0, t_end] if save_times is None else sorted(save_times), dtype=float)
    if np.any(times < 0) or np.any(times > t_end * (1 + 1e-12)):
        raise ValueError(f"free_disk: save times must lie in [0, {t_end}]")
    k = times / t_end * n_steps
    steps = np.rint(k).astype(int)
    if np.any(np.abs(k - steps) > 1e-9 * max(1, n_steps)):
        raise ValueError("free_disk: save times must be multiples of the time step t_end / ceil(t_end / dt)")
    return steps


def free_disk(
    R0: float = 0.5,
    mu: float = 0.6,
    lam: float = 0.4,
    zeta: float = 1.0,
    alpha: float = 0.5623,
    beta: float = 0.5623,
    d0: float = 0.00178,
    m0=None,
    b0=None,
    t_end: float = 1.0,
    n_cells: int = 200,
    dt: float = 1e-2,
    save_times=None,
    fixed_boundary: bool = False,
    free_wall: str = "no-flux",
) -> FreeDiskSolution:
    """Run the free-disk reference (module docstring) from m0(r), b0(r) to t_end.

    Defaults are the paper's spot scenes (μ = 0.6, λ = 2μ/3, ζ = 1, α = β = 0.5623, d0 = 0.00178, a
    Gaussian of width 0.1 and amplitude 1 for both m0 and b0 at the centre of a disk of radius 0.5).
    ``n_cells`` uniform annuli at t = 0; steps of t_end / ceil(t_end / dt); ``save_times`` (default
    [0, t_end]) must be multiples of that step. ``fixed_boundary``: keep R = R0 (module docstring).
    ``free_wall``: "no-flux" (conservative, default) or "neumann" (∂b/∂r = 0 on the moving outline)."""
    if free_wall not in FREE_WALLS:
        raise ValueError(f"free_disk: free_wall must be one of {', '.join(FREE_WALLS)}, got {free_wall!r}")
    if not (R0 > 0 and n_cells >= 2 and dt > 0 and t_end > 0 and d0 >= 0 and zeta > 0 and lam + 4 * mu / 3 > 0):
        raise ValueError("free_disk needs R0, dt, t_end, ζ, λ + 4μ/3 > 0, d0 ≥ 0 and n_cells ≥ 2")
    spot = lambda r: np.exp(-(r**2) / 0.1**2)
    model = DiskModel(mu, lam, zeta, alpha, beta, d0, fixed_boundary, free_wall)
    r = np.linspace(0.0, R0, n_cells + 1)
    M = cell_amounts(spot if m0 is None else m0, r)
    B = cell_amounts(spot if b0 is None else b0, r)
    n_steps = int(np.ceil(t_end / dt - 1e-9))
    h = t_end / n_steps
    saves = save_steps(save_times, t_end, n_steps)
    frames = []
    for step in range(n_steps + 1):
        while len(frames) < saves.size and saves[len(frames)] == step:
            frames.append(frame_record(model, step * h, r, M, B))
        if step < n_steps:
            r, M, B = imex_step(model, r, M, B, h)
    return collect_frames(frames, n_steps, h)


def frame_record(model: DiskModel, t: float, r, M, B) -> dict:
    """One saved frame: the grid, the cell means and the velocity."""
    A = annulus_areas(r)
    u = model.velocity(r, M)
    w = model.mesh_velocity(u)
    return dict(
        t=t,
        R=r[-1],
        m_peak=np.max(M / A),
        b_peak=np.max(B / A),
        total_bound=M.sum(),
        total_free=B.sum(),
        total=M.sum() + B.sum(),
        edge_speed=w[-1],
        edge_flow=u[-1],
        nodes=r.copy(),
        velocity=u,
        bound=M / A,
        free=B / A,
        centroids=annulus_centroids(r),
    )


def collect_frames(frames, n_steps: int, dt: float) -> FreeDiskSolution:
    """The frames as a FreeDiskSolution (scalars stacked into arrays, profiles kept as lists)."""
    scalars = ("t", "R", "m_peak", "b_peak", "total_bound", "total_free", "total", "edge_speed", "edge_flow")
    profiles = ("nodes", "velocity", "bound", "free", "centroids")
    data = {k: np.array([f[k] for f in frames]) for k in scalars}
    data.update({k: [f[k] for f in frames] for k in profiles})
    return FreeDiskSolution(**data, steps=n_steps, dt=dt)
