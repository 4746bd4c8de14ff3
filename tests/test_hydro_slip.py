"""Analytic disk drag, measured hydrodynamic radius and the 2D slip law (femfib.hydro, femfib.slip)."""

import math

import numpy as np
import pytest
from scipy.special import k0, k1

from femfib.fibers import drag
from femfib.fibers.slip import RH_RATIO, hydrodynamic_radius, node_slip, slip_coefficient
from femfib.fibers.state import initial_state
from femfib.network.fd import FDNetwork, StaggeredGrid
from femfib.scene import Fiber, Network
from femfib.tools import mobility

MU, LAM, ZETA = 0.6, 0.4, 1.0
NET = Network(MU, LAM, ZETA)
FIBER = np.column_stack([np.linspace(0.125, 0.875, 60), np.full(60, 0.1)])


def fd(n):
    return FDNetwork(StaggeredGrid((0.0, 0.0), (1.0, 1.0), n), NET)


def test_disk_drag_positive_and_increasing():
    a = np.logspace(-8, 1, 40)
    D = drag.disk_drag(a, MU, LAM, ZETA)
    assert np.all(D > 0) and np.all(np.isfinite(D))
    assert np.all(np.diff(D) > 0)


def test_disk_drag_small_radius_limit():
    for a in (1e-6, 1e-4):
        assert drag.disk_drag(a, MU, LAM, ZETA) == pytest.approx(drag.disk_drag_small(a, MU, LAM, ZETA), rel=1e-4)
    # mobility grows like (1 + β) ln(1/a)/(4πμ), β = μ/(λ + 4μ/3)
    beta = MU / (LAM + 4 * MU / 3)
    slope = (1 / drag.disk_drag(1e-7, MU, LAM, ZETA) - 1 / drag.disk_drag(1e-6, MU, LAM, ZETA)) / math.log(10)
    assert slope == pytest.approx((1 + beta) / (4 * math.pi * MU), rel=1e-3)


def test_disk_drag_incompressible_limit_is_brinkman():
    for a in (0.01, 0.3, 2.0):
        x = a / math.sqrt(MU / ZETA)
        brinkman = math.pi * MU * (x**2 + 4 * x * k1(x) / k0(x))
        assert drag.disk_drag(a, MU, 1e9, ZETA) == pytest.approx(brinkman, rel=1e-6)


def test_disk_drag_against_fem_hole():
    # rigid disk in a disk domain of radius 8 (>> screening lengths ~1): FEM matches to 0.3 %
    D = mobility.disk_drag_fem((0.0, 0.0), 0.05, MU, LAM, ZETA, outer=("disk", 0.0, 0.0, 8.0), h_far=0.8)
    assert D == pytest.approx(drag.disk_drag(0.05, MU, LAM, ZETA), rel=3e-3)


def test_radius_from_mobility_inverts():
    for a in (1e-3, 0.02, 0.5):
        assert drag.radius_from_mobility(1 / drag.disk_drag(a, MU, LAM, ZETA), MU, LAM, ZETA) == pytest.approx(
            a, rel=1e-8
        )


def test_fd_hydrodynamic_radius_band():
    delta = mobility.domain_correction((0.5, 0.5), MU, LAM, ZETA, a0=0.01)
    assert delta == pytest.approx(0.760, abs=0.005)
    n = 32
    net = fd(n)
    rng = np.random.default_rng(1)
    X = 0.5 + (rng.random((6, 2)) - 0.5) / n
    m = mobility.point_mobility(net, X, (1.0, 0.0))
    ratio = np.array([drag.radius_from_mobility(mi - delta, MU, LAM, ZETA) * n for mi in m])
    # measured (studies/hydrodynamic_radius, 96 positions, h = 1/32..1/128): 1.038 – 1.061
    assert np.all((ratio > 1.02) & (ratio < 1.08)), ratio
    assert abs(ratio.mean() - RH_RATIO["fd"]) < 0.02


def test_slip_makes_node_mobility_mesh_independent():
    nets = [fd(n) for n in (16, 32, 64)]
    a = 0.5 * RH_RATIO["fd"] / 64
    X = FIBER[20:40:5]
    plain, slipped = [], []
    for net in nets:
        m = np.mean([mobility.point_mobility(net, X, d) for d in ((1.0, 0.0), (0.0, 1.0))])
        inv_gamma = 1 / slip_coefficient(a, hydrodynamic_radius(net, X), MU, LAM, ZETA)
        plain.append(m)
        slipped.append(m + inv_gamma)
    spread = lambda v: (max(v) - min(v)) / np.mean(v)
    assert spread(slipped) < 0.05
    assert spread(plain) > 0.08  # plain IBM: grows like log(1/h)
    assert np.all(np.diff(plain) > 0)


def test_node_slip_matches_slip_coefficient_and_rejects_thick_fibers():
    net = fd(32)
    f = initial_state(Fiber(name="thin", motion="slip", radius=0.005, KE=1.0))
    expected = 1 / drag.disk_drag(0.005, MU, LAM, ZETA) - 1 / drag.disk_drag(1.05 / 32, MU, LAM, ZETA)
    assert node_slip(f, NET, net) == pytest.approx(expected, rel=1e-12)
    thick = initial_state(Fiber(name="thick", motion="slip", radius=0.05, KE=1.0))
    with pytest.raises(ValueError, match="fiber.radius"):
        node_slip(thick, NET, net)
    with pytest.raises(ValueError, match="fiber.radius"):
        slip_coefficient(0.03, 0.03, MU, LAM, ZETA)
