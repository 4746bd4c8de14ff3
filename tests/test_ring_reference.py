"""The 1D reference of a contracting Kelvin–Voigt ring (femfib.reference.ring) and femfib's FEM/FD against it.

Measured numbers behind the tolerances are from studies/ring_contraction (output/ring.md)."""

import numpy as np
import pytest

import femfib
from femfib.fibers.forces import elastic_force, viscous_force
from femfib.reference.ring import (
    chord_factor,
    line_mobility,
    line_mobility_bvp,
    line_mobility_no_drag,
    relaxation_time,
    ring_contraction,
    ring_contraction_euler,
    ring_rate,
    ring_time_of_radius,
)
from studies.ring_contraction import study

BENCH = dict(mu=0.6, lam=0.4, zeta=1.0)
RING = dict(R0=0.2, KE=1.0, xi=0.5, **BENCH)


@pytest.mark.parametrize(
    "R, mu, lam, zeta, Rd",
    [(0.1, 0.6, 0.4, 1.0, 0.5), (0.3, 0.6, 0.4, 1.0, 0.5), (0.45, 0.6, 0.4, 1.0, 0.5), (0.6, 1.0, 0.0, 4.0, 1.0)],
)
def test_bessel_mobility_matches_a_numerical_bvp_solve(R, mu, lam, zeta, Rd):
    # measured: 1e-14 relative (the last case has λ − 2μ/3 < 0 and kR_d = 1.7)
    g_bvp, sol = line_mobility_bvp(R, mu, lam, zeta, Rd)
    assert float(line_mobility(R, mu, lam, zeta, Rd)) == pytest.approx(g_bvp, rel=1e-9)
    assert g_bvp > 0  # an inward line force moves the network inward (the sign of the jump)


def test_mobility_limits():
    K = BENCH["lam"] + 4 * BENCH["mu"] / 3
    # no drag on the disk: eq. (2), an independent derivation with r and 1/r (measured 5.0e-8 at ζ = 1e-6)
    g0 = float(line_mobility_no_drag(0.3, BENCH["mu"], BENCH["lam"], 0.5))
    assert float(line_mobility(0.3, BENCH["mu"], BENCH["lam"], 1e-6, 0.5)) == pytest.approx(g0, rel=2e-7)
    assert float(line_mobility(0.3, BENCH["mu"], BENCH["lam"], 1e-4, 0.5)) == pytest.approx(g0, rel=2e-5)
    # a large disk is the unbounded network
    g_inf = float(line_mobility(0.3, **BENCH, disk_radius=None))
    assert float(line_mobility(0.3, **BENCH, disk_radius=30.0)) == pytest.approx(g_inf, rel=1e-13)
    # unbounded: a small ring R/(2K); a large one the straight line's 1/(2√(ζK)) (I₁K₁ ≈ (1 − 3/(8x²))/(2x))
    assert float(line_mobility(1e-3, **BENCH, disk_radius=None)) == pytest.approx(1e-3 / (2 * K), rel=1e-5)
    assert float(line_mobility(50.0, **BENCH, disk_radius=None)) == pytest.approx(1 / (2 * np.sqrt(K)), rel=3e-4)
    # a smaller free disk is more mobile (the variational bracket the study uses for FD)
    g = [float(line_mobility(0.3, **BENCH, disk_radius=Rd)) for Rd in (0.35, 0.5, np.sqrt(0.5), 2.0)]
    assert g == sorted(g, reverse=True) and g[-1] > g_inf


@pytest.mark.parametrize("xi", [0.0, 0.5])
def test_ring_without_drag_in_an_unbounded_network_relaxes_exponentially(xi):
    # ζ → 0, R_d → ∞: g = R/(2K), so Ṙ = −K_E (R − R0)/(2K R0 + ξ), τ = ξ/K_E + 2K R0/K_E exactly
    K = BENCH["lam"] + 4 * BENCH["mu"] / 3
    p = dict(R0=0.2, KE=1.5, xi=xi, mu=BENCH["mu"], lam=BENCH["lam"], zeta=1e-12, disk_radius=None)
    sol = ring_contraction(0.3, 0.5, **p)
    t = np.linspace(0, 0.5, 11)
    tau = (2 * K * 0.2 + xi) / 1.5
    assert sol(t) == pytest.approx(0.2 + 0.1 * np.exp(-t / tau), rel=1e-10)
    assert relaxation_time(**p) == pytest.approx(tau, rel=1e-10)


def test_small_strain_relaxation_time():
    # about R∞ = R0/s (N = 188 nodes), the benchmark disk: the ODE decays at 1/τ of eq. (4)
    s = chord_factor(188)
    tau = relaxation_time(**RING, n_nodes=188)
    assert tau == pytest.approx(RING["xi"] / RING["KE"] + 0.2**2 / float(line_mobility(0.2, **BENCH)), rel=1e-4)
    Rinf, eps = 0.2 / s, 1e-7
    sol = ring_contraction(Rinf * (1 + eps), tau, **RING, n_nodes=188)
    assert (sol(tau) - Rinf) / (Rinf * eps) == pytest.approx(np.exp(-1.0), rel=1e-5)


def test_ring_ode_integration_against_quadrature_and_euler():
    sol = ring_contraction(0.3, 0.1, **RING, n_nodes=188)
    R_end = float(sol(0.1))
    assert ring_time_of_radius(R_end, 0.3, **RING, n_nodes=188) == pytest.approx(0.1, rel=1e-10)
    assert sol.contraction == pytest.approx(0.01081081, rel=1e-6)  # the benchmark's ΔR from R = 0.3
    # forward Euler converges to it at first order (its error at dt = 1e-3: +5.7e-4 of ΔR)
    e = [0.3 - ring_contraction_euler(0.3, dt, round(0.1 / dt), **RING, n_nodes=188)[-1] for dt in (2e-3, 1e-3)]
    err = np.array(e) / sol.contraction - 1
    assert err[1] == pytest.approx(5.74e-4, rel=0.01)
    assert err[0] / err[1] == pytest.approx(2.0, rel=0.01)


def test_line_density_is_femfib_s_node_forces_on_a_regular_polygon():
    # the reference's reading of femfib/fibers/forces.py: on a regular N-gon each node is pulled inward by
    # f·(2πR/N) with f = s T/R, T = K_E (s R/R0 − 1) + ξ s Ṙ/R0 (s the chord factor)
    N, R, Rdot = 188, 0.3, -0.1
    th = 2 * np.pi * np.arange(N) / N
    er = np.column_stack([np.cos(th), np.sin(th)])
    dq = np.full(N, 2 * np.pi * RING["R0"] / N)
    F = elastic_force(R * er, dq, RING["KE"]) + viscous_force(R * er, Rdot * er, dq, RING["xi"])
    s = chord_factor(N)
    T = RING["KE"] * (s * R / RING["R0"] - 1) + RING["xi"] * s * Rdot / RING["R0"]
    inward = -np.einsum("ij,ij->i", F, er)
    assert inward == pytest.approx(np.full(N, s * T / R * 2 * np.pi * R / N), rel=1e-12)
    tangential = np.einsum("ij,ij->i", F, er[:, ::-1] * [-1, 1])
    assert np.abs(tangential).max() < 1e-10 * np.abs(inward).max()  # round-off: measured 5e-12
    # and eq. (3) is u(R) = −g f with that f
    Rd = float(ring_rate(R, **RING, n_nodes=N))
    Tr = RING["KE"] * (s * R / RING["R0"] - 1) + RING["xi"] * s * Rd / RING["R0"]
    assert Rd == pytest.approx(-float(line_mobility(R, **BENCH)) * s * Tr / R, rel=1e-13)


def test_study_scene_is_the_benchmark_ring_scene():
    from studies.bench_coupling import ring_scene

    ours, bench = study.scene(save_every=None), ring_scene()
    assert femfib.load_scene(ours) == femfib.load_scene(bench)


def _against_reference(method, res, n, dt, t_end, tol):
    r = study.femfib_run(method, res, n, dt, t_end, tol, save_every=0.01)
    r["method"] = method
    r.update(study.compare(r, n, dt, t_end))
    return r


def test_coarse_fem_ring_against_the_reference():
    # P2 at h = 0.04, 30 steps: measured err_space −0.445 %, err −0.385 % (the smeared line contracts too
    # little, first order in h); the window is ±0.15 % about it
    r = _against_reference("fem", 0.04, 188, 1e-3, 0.03, 1e-7)
    assert r["R_initial"] == pytest.approx(0.29999383, abs=1e-8)
    assert -6e-3 < r["err_space"] < -3e-3
    assert abs(r["err"]) < 6e-3
    assert r["curve_err_space_spread"] < 5e-4  # the ΔR(t) error is nearly constant in t (measured 1.5e-4)


def test_coarse_fd_ring_inside_the_square_bracket():
    # FD 64² on the unit square, 30 steps: ΔR measured 0.0032867 in [0.0031574, 0.0033847]
    r = _against_reference("fd", 64, 188, 1e-3, 0.03, 1e-7)
    assert r["dR_bracket_low"] < r["dR"] < r["dR_bracket_high"]
    assert r["dR"] == pytest.approx(0.0032867, rel=2e-3)


def test_study_coarse_preset(tmp_path):
    res = study.main(["--preset", "coarse", "--out", str(tmp_path)])
    text = (tmp_path / "ring.md").read_text()
    assert "| benchmark | 0.04 | 188 |" in text and "| 64² | 188 |" in text
    # measured: err_space −0.923 % (h = 0.08) and −0.445 % (0.04), order 1.05
    assert res["orders"]["benchmark"][0] == pytest.approx(1.05, abs=0.2)


@pytest.mark.slow
def test_benchmark_ring_within_half_a_percent():
    # bench_coupling's ring_scene (P2 h = 0.02, N = 188, tol 1e-9, dt = 1e-3, t = 0.1): measured ΔR
    # 0.01079221 against the reference's 0.01081010, err −0.165 %, err_space −0.223 %
    r = _against_reference("fem", 0.02, 188, 1e-3, 0.1, 1e-9)
    assert r["R_end"] == pytest.approx(0.28920162, abs=1e-7)  # bench_coupling/output/part6.csv
    assert abs(r["err"]) < 5e-3
    assert -3e-3 < r["err_space"] < -1.5e-3


@pytest.mark.slow
def test_line_resolved_ring_converges_at_first_order():
    # N ∝ 1/h (node spacing h/4): measured err_space −0.449 %, −0.232 %, −0.118 % at h = 0.04, 0.02, 0.01
    errs = [_against_reference("fem", h, n, 1e-3, 0.1, 1e-9)["err_space"] for h, n in ((0.04, 188), (0.02, 376))]
    errs.append(_against_reference("fem", 0.01, 752, 1e-3, 0.1, 1e-9)["err_space"])
    orders = np.log2(np.array(errs[:-1]) / np.array(errs[1:]))
    assert np.all((orders > 0.8) & (orders < 1.2))
    assert -1.5e-3 < errs[-1] < 0
