"""The 1D free-disk reference (femfib.reference.free_disk): analytic limits, the fixed-disk BVP,
conservation and the observed orders in space and time.

Measured (studies/free_boundary/radial_reference.txt, contracting_spot_case to t = 1): orders 2.0 for
R(t_end) and 1.9 for max m(t_end) in space, 2.0 for both in time; ∫(m + b) drifts by under 1e-14.
"""

import numpy as np
import pytest

from femfib.reference.free_disk import (
    contracting_spot_case,
    free_disk,
    tension_disk_radius,
    uniform_myosin_edge_speed,
    uniform_myosin_flow,
)
from femfib.reference.radial import gaussian_profile, radial_flow

MU, LAM = 0.6, 0.4


def constant(value):
    return lambda r: np.full_like(np.asarray(r, dtype=float), value)


def areas(nodes):
    return np.pi * (nodes[1:] ** 2 - nodes[:-1] ** 2)


def observed_order(values):
    """log2 of the ratio of successive differences of three values at halved resolution."""
    q = np.asarray(values, dtype=float)
    return float(np.log2(abs(q[0] - q[1]) / abs(q[1] - q[2])))


def case(**changes):
    return {**contracting_spot_case(), **changes}


# ----------------------------------------------------------------------------- analytic and 1D limits


@pytest.mark.parametrize("m0", [1.0, 0.05])
def test_uniform_myosin_contracts_at_the_bessel_rate(m0):
    """Uniform m: u = A I₁(kr) and dR/dt = u(R) in closed form; the P1 velocity is second order."""
    errors = []
    for n in (100, 200):
        sol = free_disk(mu=MU, lam=LAM, m0=constant(m0), b0=constant(m0), t_end=0.01, dt=0.01, n_cells=n)
        exact = uniform_myosin_flow(m0, 0.5, MU, LAM)(sol.nodes[0])
        errors.append(np.max(np.abs(sol.velocity[0] - exact)) / np.max(np.abs(exact)))
        assert sol.edge_speed[0] == pytest.approx(uniform_myosin_edge_speed(m0, 0.5, MU, LAM), rel=2e-6)
    assert uniform_myosin_edge_speed(m0, 0.5, MU, LAM) < 0  # myosin contracts the disk
    assert errors[1] < 2e-7
    assert np.log2(errors[0] / errors[1]) > 1.9


def test_tension_disk_radius_is_its_ode_s_quadrature():
    """The tension disk's R(t) (ODE dR/dt = u(R)) against its quadrature t(R) = ∫_R^R0 dR'/|u(R')|, and
    its short-time limit R0 + u(R0) t with u(R0) the uniform myosin γ/R0's edge speed."""
    from scipy.integrate import quad

    R0, gamma = 0.5, 0.1
    R = tension_disk_radius([0.5, 1.0], R0, gamma, MU, LAM)
    speed = lambda r: -uniform_myosin_edge_speed(gamma / r, r, MU, LAM)
    for t, r in zip((0.5, 1.0), R):
        assert quad(lambda x: 1.0 / speed(x), r, R0, epsabs=1e-14, epsrel=1e-13)[0] == pytest.approx(t, rel=1e-10)
    short = tension_disk_radius([1e-4], R0, gamma, MU, LAM)[0]
    assert (short - R0) / 1e-4 == pytest.approx(-speed(R0), rel=1e-3)


def test_uniform_myosin_edge_speed_over_a_short_time():
    """R(t) = R0 + u(R0) t + O(t²) for uniform myosin."""
    rate = uniform_myosin_edge_speed(0.05, 0.5, MU, LAM)
    sol = free_disk(mu=MU, lam=LAM, m0=constant(0.05), b0=constant(0.05), t_end=1e-3, dt=1e-4, n_cells=200)
    assert (sol.R[-1] - 0.5) / 1e-3 == pytest.approx(rate, rel=1e-3)


def test_fixed_boundary_velocity_matches_radial_bvp():
    """With the outline frozen, the t = 0 velocity is femfib.reference.radial's fixed-disk BVP."""
    m, dm = gaussian_profile(0.1)
    ref = radial_flow(m, dm, 0.5, MU, LAM)
    sol = free_disk(mu=MU, lam=LAM, m0=m, b0=m, t_end=0.2, dt=0.01, n_cells=200, fixed_boundary=True)
    assert np.max(np.abs(sol.velocity[0] - ref(sol.nodes[0]))) < 5e-5 * ref.max_speed
    assert sol.R[-1] == 0.5 and sol.edge_speed[-1] == 0.0 and sol.edge_flow[-1] < 0  # the network flows in
    assert np.ptp(sol.total) < 1e-13 * sol.total[0]  # inflow brings m = 0; b has ∂b/∂r = 0


def test_free_disk_t0_velocity_is_the_same_bvp():
    m, dm = gaussian_profile(0.1)
    ref = radial_flow(m, dm, 0.5, MU, LAM)
    sol = free_disk(mu=MU, lam=LAM, m0=m, b0=m, t_end=0.01, dt=0.01, n_cells=200)
    assert np.max(np.abs(sol.velocity[0] - ref(sol.nodes[0]))) < 5e-5 * ref.max_speed
    assert sol.edge_speed[0] == pytest.approx(float(ref(0.5)), rel=1e-4)


def test_discrete_velocity_satisfies_the_virial_identity():
    """The weak form with v = r (in the P1 space, so exact for the discrete solution):
    2(λ + μ/3) R u(R) + ζ ∫ u r² dr = −2 ∫ m r dr, at every saved frame of a contracting run."""
    sol = free_disk(**case(), n_cells=60, dt=0.05, save_times=[0.0, 1.0])
    for r, u, m in zip(sol.nodes, sol.velocity, sol.bound):
        a, b, h = r[:-1], r[1:], r[1:] - r[:-1]
        moment = np.sum(h / 6 * (u[:-1] * a**2 + 2 * (u[:-1] + u[1:]) * (0.5 * (a + b)) ** 2 + u[1:] * b**2))
        lhs = 2 * (LAM + MU / 3) * r[-1] * u[-1] + moment
        rhs = -2 * np.sum(m * 0.5 * (b**2 - a**2))
        assert lhs == pytest.approx(rhs, rel=1e-12)


def test_no_myosin_no_flow():
    """m ≡ 0 (only free myosin, no binding): the network is at rest and b diffuses towards uniform."""
    sol = free_disk(**case(m0=constant(0.0), alpha=0.0, beta=0.0), n_cells=50, dt=0.05)
    assert np.all(sol.R == 0.5) and np.max(np.abs(sol.velocity[-1])) == 0.0
    assert sol.b_peak[-1] < sol.b_peak[0]
    assert sol.total[-1] == pytest.approx(sol.total[0], rel=1e-13)


# ----------------------------------------------------------------------------- conservation


def test_total_myosin_conserved_to_round_off():
    sol = free_disk(**case(), n_cells=100, dt=0.02, save_times=np.linspace(0, 1, 11))
    assert sol.R[-1] < 0.99 * sol.R[0]  # the disk visibly contracts
    assert np.max(np.abs(sol.total - sol.total[0])) < 1e-13 * sol.total[0]


def test_exchange_totals_follow_the_rate_equation():
    """d∫m/dt = −α∫m + β∫b whatever the flow: ∫m relaxes to β/(α + β) of the total at rate α + β."""
    alpha, beta = 0.3, 0.7
    sol = free_disk(**case(alpha=alpha, beta=beta), n_cells=50, dt=0.01, save_times=[0.0, 0.5, 1.0])
    total, bound0 = sol.total[0], sol.total_bound[0]
    eq = total * beta / (alpha + beta)
    exact = eq + (bound0 - eq) * np.exp(-(alpha + beta) * sol.t)
    np.testing.assert_allclose(sol.total_bound, exact, rtol=1e-5)  # measured 2e-6: O(dt²)


def test_without_exchange_each_population_is_conserved_and_transport_is_lagrangian():
    """α = β = 0: ∫m and ∫b constant, and each annulus keeps its bound myosin exactly."""
    sol = free_disk(**case(alpha=0.0, beta=0.0), n_cells=80, dt=0.02, save_times=[0.0, 0.5, 1.0])
    for k in (1, 2):
        assert sol.total_bound[k] == pytest.approx(sol.total_bound[0], rel=1e-13)
        assert sol.total_free[k] == pytest.approx(sol.total_free[0], rel=1e-13)
        amounts = sol.bound[k] * areas(sol.nodes[k])
        np.testing.assert_allclose(amounts, sol.bound[0] * areas(sol.nodes[0]), rtol=1e-12)


def test_neumann_wall_loses_what_the_receding_outline_sweeps():
    """∂b/∂r = 0 on the moving outline: d∫b/dt = 2πR (dR/dt) b(R) (module docstring), not 0."""
    sol = free_disk(**case(alpha=0.0, beta=0.0, t_end=2e-3), n_cells=200, dt=1e-4, free_wall="neumann")
    rate = (sol.total_free[-1] - sol.total_free[0]) / 2e-3
    expected = 2 * np.pi * 0.5 * sol.edge_speed[0] * sol.free[0][-1]
    assert rate == pytest.approx(expected, rel=2e-2)
    assert sol.total_bound[-1] == pytest.approx(sol.total_bound[0], rel=1e-13)


# ----------------------------------------------------------------------------- convergence


def test_second_order_in_space():
    runs = [free_disk(**case(), n_cells=n, dt=0.01) for n in (50, 100, 200)]
    assert observed_order([s.R[-1] for s in runs]) > 1.8
    assert observed_order([s.m_peak[-1] for s in runs]) > 1.8


def test_second_order_in_time():
    runs = [free_disk(**case(), n_cells=100, dt=dt) for dt in (0.04, 0.02, 0.01)]
    assert observed_order([s.R[-1] for s in runs]) > 1.8
    assert observed_order([s.m_peak[-1] for s in runs]) > 1.8


def test_save_times_must_fall_on_steps():
    with pytest.raises(ValueError, match="multiples"):
        free_disk(**case(), n_cells=20, dt=0.1, save_times=[0.05])
    with pytest.raises(ValueError, match="free_wall"):
        free_disk(**case(), n_cells=20, dt=0.1, free_wall="robin")
