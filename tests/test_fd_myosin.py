"""Myosin transport on the staggered grid: orders, conservation, the CFL refusal."""

import numpy as np
import pytest

from femfib.network import CFLError
from femfib.network.fd import FDNetwork, StaggeredGrid
from femfib.network.fd_myosin import FDMyosin
from femfib.scene import Myosin, Network, Spot


def _uniform_velocity(g, c):
    xu, _ = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, _ = np.meshgrid(*g.v_faces(), indexing="ij")
    return g.join(np.full(xu.shape, c[0]), np.full(xv.shape, c[1]))


def _advection_error(N, T=0.3, cfl=0.5):
    g = StaggeredGrid((0, 0), (1, 1), N)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    c = np.array([1.0, 0.5])
    bump = Spot(center=(0.3, 0.35), width=0.1)
    w = _uniform_velocity(g, c)
    n = int(np.ceil(T / (cfl * g.hx)))
    m = bump(xc, yc)
    for _ in range(n):
        m = tr.advect(m, w, T / n)
    return np.sqrt(np.mean((m - bump(xc - c[0] * T, yc - c[1] * T)) ** 2))


def test_ctu_advection_is_first_order():
    Ns = [64, 128, 256]
    e = np.array([_advection_error(N) for N in Ns])
    order = np.polyfit(np.log(1.0 / np.array(Ns)), np.log(e), 1)[0]
    assert order > 0.75, order  # first order, approached from below on a bump of width 0.1
    assert np.log2(e[-2] / e[-1]) > 0.85
    assert e[-1] < 0.01


def test_ctu_is_stable_up_to_cfl_one_in_each_direction():
    g = StaggeredGrid((0, 0), (1, 1), 32)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    m0 = Spot(center=(0.3, 0.3), width=0.1)(xc, yc)
    w = _uniform_velocity(g, (1.0, 1.0))
    m = m0.copy()
    for _ in range(12):  # |u| dt/h = |v| dt/h = 0.95: donor cell alone would be unstable here
        m = tr.advect(m, w, 0.95 * g.hx)
    assert m.max() <= m0.max() + 1e-12 and m.min() >= -1e-12


def _diffusion_error(N, d0=0.01, T=0.5):
    g = StaggeredGrid((0, 0), (1, 1), N)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=d0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    mode = np.cos(np.pi * xc) * np.cos(2 * np.pi * yc)
    b = mode.copy()
    m = np.zeros_like(b)
    n = N // 2  # dt ∝ h
    for _ in range(n):
        m, b = tr.react_diffuse(m, b, T / n)
    exact = mode * np.exp(-5 * np.pi**2 * d0 * T)
    return np.abs(b - exact).max()


def test_crank_nicolson_diffusion_is_second_order():
    Ns = [16, 32, 64]
    e = np.array([_diffusion_error(N) for N in Ns])
    order = np.polyfit(np.log(1.0 / np.array(Ns)), np.log(e), 1)[0]
    assert order > 1.9, order
    assert e[-1] < 2e-4


def test_total_myosin_is_conserved_when_none_leaves():
    g = StaggeredGrid((0, 0), (1, 1), 32)
    my = Myosin(alpha=0.7, beta=0.4, d0=0.003)
    tr = FDMyosin(g, my)
    net = FDNetwork(g, Network(0.06, 0.04, 1.0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    m = Spot(center=(0.5, 0.5), width=0.1)(xc, yc)
    b = 0.5 * Spot(center=(0.4, 0.6), width=0.15)(xc, yc)
    total0 = tr.total(m, b)
    for _ in range(50):
        w = net.solve(net.myosin_load(m))  # contractile: inflow everywhere on the boundary
        m, b = tr.step(m, b, w, 2e-3)
    assert abs(tr.total(m, b) - total0) < 1e-13 * total0
    assert m.max() > 1.0  # the spot did contract


def test_cfl_violation_names_the_largest_stable_dt():
    g = StaggeredGrid((0, 0), (1, 1), 16)
    tr = FDMyosin(g, Myosin())
    w = _uniform_velocity(g, (2.0, 0.5))
    m = np.zeros((g.Nx, g.Ny))
    with pytest.raises(CFLError) as e:
        tr.step(m, m, w, 0.1)
    assert e.value.stable_dt == pytest.approx(g.hx / 2.0)
    assert f"{g.hx / 2.0:.4g}" in str(e.value)
