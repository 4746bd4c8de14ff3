"""Myosin transport on the staggered grid: orders, conservation, the positivity bound, subcycling,
the cosine-transform Crank–Nicolson solve against the direct one."""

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


def test_step_subcycles_above_the_stable_dt():
    g = StaggeredGrid((0, 0), (1, 1), 16)
    tr = FDMyosin(g, Myosin())
    w = _uniform_velocity(g, (2.0, 0.5))
    m = np.zeros((g.Nx, g.Ny))
    assert tr.stable_dt(w) == pytest.approx(g.hx / 2.0)
    assert tr.last_substeps == 1
    tr.step(m, m, w, g.hx / 2.0)
    assert tr.last_substeps == 1
    tr.step(m, m, w, 0.1)  # the step that used to raise CFLError
    assert tr.last_substeps == int(np.ceil(0.1 / (g.hx / 2.0)))
    with pytest.raises(CFLError) as e:  # a blown-up velocity still stops the run, naming the stable dt
        tr.step(m, m, w * 1e9, 0.1)
    assert e.value.stable_dt == pytest.approx(g.hx / 2e9)
    assert f"{g.hx / 2e9:.4g}" in str(e.value)


def _ctu_matrix(tr, w, dt):
    n = tr.grid.n_cells
    cols = []
    for k in range(n):
        e = np.zeros(n)
        e[k] = 1.0
        cols.append(tr.advect(e.reshape(tr.grid.Nx, tr.grid.Ny), w, dt).ravel())
    return np.array(cols).T


def _random_flow(g, seed, kind):
    rng = np.random.default_rng(seed)
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    s = -1.0 if kind == "converging" else 1.0  # toward or away from a random point, plus noise
    c = rng.uniform(0.3, 0.7, 2)
    u = s * (xu - c[0]) + 0.3 * rng.standard_normal(xu.shape)
    v = s * (yv - c[1]) + 0.3 * rng.standard_normal(xv.shape)
    return g.join(u, v)


@pytest.mark.parametrize("kind", ["converging", "diverging"])
def test_stable_dt_is_the_sharp_positivity_bound(kind):
    # the CTU update matrix is entrywise ≥ 0 at dt = stable_dt (every m ≥ 0 stays ≥ 0) and has a
    # negative entry 1 % above it
    g = StaggeredGrid((0, 0), (1, 1), 12)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=0))
    for seed in range(3):
        w = _random_flow(g, seed, kind)
        dt = tr.stable_dt(w)
        assert _ctu_matrix(tr, w, dt).min() >= -1e-13
        assert _ctu_matrix(tr, w, 1.01 * dt).min() < -1e-6
    # where the flow diverges the paper's max(|u| dt/hx, |v| dt/hy) ≤ 1 is not enough for positivity
    if kind == "diverging":
        u, v = g.split(w)
        paper = 1.0 / max(np.abs(u).max() / g.hx, np.abs(v).max() / g.hy)
        assert paper > dt and _ctu_matrix(tr, w, paper).min() < -1e-6


def _rotation(g, omega=1.0):
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    return g.join(-omega * (yu - 0.5), omega * (xv - 0.5))


def _rotating_exchange(N, dt_factor, T=0.6):
    g = StaggeredGrid((0, 0), (1, 1), N)
    tr = FDMyosin(g, Myosin(alpha=0.8, beta=0.5, d0=0.003))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    m = Spot(center=(0.5, 0.3), width=0.08)(xc, yc)
    b = 0.5 * Spot(center=(0.5, 0.6), width=0.1)(xc, yc)
    w = _rotation(g)
    n = int(np.ceil(T / (dt_factor * tr.stable_dt(w))))
    low, subs = 0.0, set()
    for _ in range(n):
        m, b = tr.step(m, b, w, T / n)
        low = min(low, m.min())
        subs.add(tr.last_substeps)
    return m, b, low, subs, g


def test_subcycled_step_keeps_m_positive_and_converges_to_the_fine_dt_result():
    # dt = 10× the stable dt (10 CTU substeps, one CN step) against dt = stable dt / 4 on the same
    # grid: both errors (Lie splitting, CTU at another Courant number) are O(h) with dt ∝ h
    errs = []
    for N in (32, 64, 128):
        m, b, low, subs, g = _rotating_exchange(N, 10.0)
        mf, bf, lowf, subsf, _ = _rotating_exchange(N, 0.25)
        assert subs == {10} and subsf == {1}
        assert low >= -1e-15 and lowf >= -1e-15  # ≥ 0 up to the cosine transform's round-off
        errs.append(np.sqrt(np.mean((m - mf) ** 2 + (b - bf) ** 2)))
    order = np.polyfit(np.log([32, 64, 128]), np.log(errs), 1)[0]
    # measured 0.89 (pairwise 0.90, 0.89; 0.93 from 128² to 256²): first order, approached from below
    assert -order > 0.85, (order, errs)
    assert errs[-1] < 0.01 * np.abs(mf).max(), errs  # measured rms 3.8e-3 = 0.67 % of max m


def test_subcycled_contraction_conserves_total_myosin():
    g = StaggeredGrid((0, 0), (1, 1), 32)
    tr = FDMyosin(g, Myosin(alpha=0.7, beta=0.4, d0=0.003))
    net = FDNetwork(g, Network(0.06, 0.04, 1.0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    m = Spot(center=(0.5, 0.5), width=0.1)(xc, yc)
    b = 0.5 * Spot(center=(0.4, 0.6), width=0.15)(xc, yc)
    total0 = tr.total(m, b)
    for _ in range(20):
        w = net.solve(net.myosin_load(m))  # contractile: inflow everywhere on the boundary
        m, b = tr.step(m, b, w, 10 * tr.stable_dt(w))
        assert tr.last_substeps == 10 and m.min() >= -1e-15
    assert abs(tr.total(m, b) - total0) < 1e-13 * total0
    assert m.max() > 2.0  # the spot did contract


@pytest.mark.parametrize("dt", [1e-3, 0.05, 2.0])
def test_dct_crank_nicolson_equals_the_direct_solve(dt):
    g = StaggeredGrid((0, 0), (1.0, 0.7), 40)  # hx ≠ hy, Nx ≠ Ny
    my = Myosin(alpha=0.5623, beta=0.3, d0=0.01)
    fast, direct = FDMyosin(g, my), FDMyosin(g, my, free_solver="direct")
    rng = np.random.default_rng(1)
    m, b = rng.random((g.Nx, g.Ny)), rng.random((g.Nx, g.Ny))
    for _ in range(3):
        (m1, b1), (m2, b2) = fast.react_diffuse(m, b, dt), direct.react_diffuse(m, b, dt)
        assert np.abs(m1 - m2).max() < 1e-13 and np.abs(b1 - b2).max() < 1e-13
        assert abs(fast.total(m1, b1) / fast.total(m, b) - 1) < 1e-14
        m, b = m1, b1


def test_unknown_free_solver_is_refused():
    g = StaggeredGrid((0, 0), (1, 1), 8)
    with pytest.raises(ValueError, match="dct, direct"):
        FDMyosin(g, Myosin(), free_solver="lu")


def test_advection_rate_is_the_limit_of_the_ctu_step():
    """The adaptive step's myosin error estimate uses the donor-cell rate −div(u m): the CTU step's
    (advect(m, u, δ) − m)/δ tends to it linearly in δ (its corner terms are O(δ)), in a flow that
    leaves through part of the boundary (inflow m = 0 elsewhere)."""
    g = StaggeredGrid((0, 0), (1, 1), 40)
    tr = FDMyosin(g, Myosin(alpha=0, beta=0, d0=0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    m = Spot(center=(0.45, 0.55), width=0.2)(xc, yc) + 0.1
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    w = g.join(np.sin(3 * xu + yu), np.cos(2 * yv - xv))
    rate = tr.advection_rate(m, w)
    gaps = [np.abs((tr.advect(m, w, d) - m) / d - rate).max() for d in (1e-3, 1e-4)]
    assert gaps[0] > 1e-6 * np.abs(rate).max()  # the corner terms are there
    assert 9.0 < gaps[0] / gaps[1] < 11.0  # and first order in δ
    # the total changes only by what the boundary fluxes carry out
    u, v = g.split(w)
    out = (np.maximum(u[-1], 0) * m[-1] - np.minimum(u[0], 0) * m[0]).sum() * g.hy + (
        np.maximum(v[:, -1], 0) * m[:, -1] - np.minimum(v[:, 0], 0) * m[:, 0]
    ).sum() * g.hx
    assert abs(rate.sum() * g.hx * g.hy + out) < 1e-12 * np.abs(rate).sum() * g.hx * g.hy
