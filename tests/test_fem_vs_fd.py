"""FEM (P2, gmsh mesh) against the FD staggered-grid reference: the centred-spot flow on the unit
square (m = exp(−|x − c|²/0.1²), λ = 2μ/3, ζ = 1).

FEM myosin load: ``FEMMyosin.project_bound`` of the spot onto the P1-DG bound-myosin space.
With the P0 space (the default transport) the load is only first-order accurate and P2 loses its
order: at h = 1/32 the P0 max speed is 1.1% off FD 128² for μ = 0.006 (0.4% for μ = 0.6), at
h = 1/64 0.3% off FD 256² (``test_p0_myosin_is_first_order``, slow).

Max speed: FD's ``max_speed`` is the largest |u| at the velocity unknowns (faces, the other
component averaged), FEM's at the P2 nodes; both are also compared as the max of |u| over a common
201 × 201 lattice. The L2 difference is ‖u_FD − u_FEM‖ / ‖u_FEM‖ over a 50 × 50 lattice
x_i = 0.01 + 0.98 i / 49 (each solver's own ``sample``).

Measured (FD N², FEM P2/DG-P1 h = 4/N; L2 difference):
    N, h        μ = 0.006   μ = 0.06    μ = 0.6
    32, 1/8     2.93e-02    1.50e-02    1.04e-02
    64, 1/16    5.13e-03    2.49e-03    1.73e-03
    128, 1/32   1.11e-03    5.33e-04    3.70e-04
    256, 1/64   1.87e-04    9.03e-05    6.34e-05
Both converge to the same field (against FEM P2 h = 1/128: FD second order, 1.0e-3 → 1.8e-4 from
128² to 256² at μ = 0.006; FEM third order, 5.3e-4 → 7.0e-5 from 1/32 to 1/64), so the difference
is dominated by the FD error on the finer levels. The full table runs with ``-m slow``.
"""

import numpy as np
import pytest

from studies.bench_speed_accuracy import fd_flow, fem_flow, lattice, rel_l2

MUS = (0.006, 0.06, 0.6)


def _lattice_max(net, u):
    return float(np.linalg.norm(net.sample(u, lattice(201, 0.0)), axis=1).max())


@pytest.mark.parametrize("mu", MUS)
def test_max_speed_fem_p2_vs_fd_128(mu):
    fn, fu = fd_flow(128, mu)
    en, eu = fem_flow(1 / 32, mu, order=2, dg_order=1)
    s_fd, s_fem = fn.max_speed(fu), en.max_speed(eu)
    print(f"μ = {mu}: FD 128² {s_fd:.6g}, FEM P2 h = 1/32 {s_fem:.6g}, rel. diff {(s_fem - s_fd) / s_fd:+.2e}")
    assert abs(s_fem - s_fd) / s_fd < 0.01  # measured: 2e-4 (μ = 0.006), 4e-4, 4e-4
    l_fd, l_fem = _lattice_max(fn, fu), _lattice_max(en, eu)
    assert abs(l_fem - l_fd) / l_fd < 0.01
    X = lattice()
    assert rel_l2(fn.sample(fu, X), en.sample(eu, X)) < 3e-3  # measured 1.1e-3, 5.3e-4, 3.7e-4


def test_l2_difference_decreases_coarse():
    mu = 0.06
    X = lattice()
    diffs = []
    for N, h in ((32, 1 / 8), (64, 1 / 16), (128, 1 / 32)):
        fn, fu = fd_flow(N, mu)
        en, eu = fem_flow(h, mu, order=2, dg_order=1)
        diffs.append(rel_l2(fn.sample(fu, X), en.sample(eu, X)))
    print("L2 difference FD N² vs FEM P2 h = 4/N (N = 32, 64, 128):", " ".join(f"{d:.2e}" for d in diffs))
    assert diffs[0] > 3 * diffs[1] > 9 * diffs[2]  # roughly second order (measured ratios 6.0, 4.7)


@pytest.mark.slow
def test_l2_difference_table():
    X = lattice()
    table = {}
    for mu in MUS:
        for N, h in ((32, 1 / 8), (64, 1 / 16), (128, 1 / 32), (256, 1 / 64)):
            fn, fu = fd_flow(N, mu)
            en, eu = fem_flow(h, mu, order=2, dg_order=1)
            table[mu, N] = rel_l2(fn.sample(fu, X), en.sample(eu, X))
            if N == 256:
                assert abs(en.max_speed(eu) - fn.max_speed(fu)) / fn.max_speed(fu) < 1e-3
    print("\n| FD N² | FEM h | " + " | ".join(f"μ = {mu}" for mu in MUS) + " |\n|---|---|---|---|---|")
    for N in (32, 64, 128, 256):
        print(f"| {N} | 1/{N // 4} | " + " | ".join(f"{table[mu, N]:.2e}" for mu in MUS) + " |")
    for mu in MUS:
        d = [table[mu, N] for N in (32, 64, 128, 256)]
        assert all(a > 2.5 * b for a, b in zip(d, d[1:])), (mu, d)


@pytest.mark.slow
def test_p0_myosin_is_first_order():
    """P2 with the P0 bound-myosin load: the max speed still agrees with FD within 1% at h = 1/64."""
    for mu in MUS:
        fn, fu = fd_flow(256, mu)
        en, eu = fem_flow(1 / 64, mu, order=2, dg_order=0)
        assert abs(en.max_speed(eu) - fn.max_speed(fu)) / fn.max_speed(fu) < 0.01  # measured 2.8e-3 max
