"""FEM myosin transport (femfib.network.fem_myosin): DG advection orders, conservation of
∫(m + b), the positivity bound and subcycling, exchange against its exact solution, the CG
Crank–Nicolson solve against the direct one."""

import numpy as np
import pytest
import skfem

from femfib.network import CFLError
from femfib.network.dg_upwind import EDGE_GAUSS_RULE
from femfib.network.fem import FEMNetwork
from femfib.network.fem_myosin import FEMMyosin
from femfib.scene import Myosin, Network, Spot

PASSIVE = Myosin(alpha=0.0, beta=0.0, d0=0.0)


def network(r):
    return FEMNetwork(skfem.MeshTri.init_sqsymmetric().refined(r), Network(), order=2)


def p2_field(net, f):
    u = np.zeros(net.n_dofs)
    u[net.component_dofs] = f(net.nodes[:, 0], net.nodes[:, 1]).T
    return u


def rotation(x, y):
    return np.array([-(y - 0.5), x - 0.5])


W = 0.25  # compact C³ bump of radius W, centred 0.2 from the rotation centre: stays inside r < 0.45


def bump(x, y, c):
    r = np.sqrt((x - c[0]) ** 2 + (y - c[1]) ** 2)
    return np.where(r < W, np.cos(np.pi * np.minimum(r, W) / (2 * W)) ** 4, 0.0)


def rotation_errors(dg, levels, T=np.pi / 4, cfl=0.9, limiter="vertex"):
    hs, e1, e2 = [], [], []
    for r in levels:
        net = network(r)
        u = p2_field(net, rotation)
        my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=dg, limiter=limiter)
        m = my.project_bound(lambda x, y: bump(x, y, (0.5, 0.3)))
        b = np.zeros(my.n_b)
        n = int(np.ceil(T / (cfl * my.stable_dt(u))))
        for _ in range(n):
            m, b = my.step(m, b, u, T / n)
        c = (0.5 + 0.2 * np.sin(T), 0.5 - 0.2 * np.cos(T))
        d = m - my.project_bound(lambda x, y: bump(x, y, c))
        hs.append(net.spacing)
        e1.append(my.wm @ np.abs(d) if dg == 0 else np.abs(d).reshape(-1, 3).mean(axis=1) @ my.areas)
        e2.append(np.sqrt(d @ (my.Mm @ d)))
    return np.polyfit(np.log(hs), np.log(e1), 1)[0], np.polyfit(np.log(hs), np.log(e2), 1)[0], e1[-1], e2[-1]


def test_p0_rotation_order():
    # measured: L1 0.74 over levels 3-5 (pre-asymptotic: pairwise 0.67, 0.81, 0.89, 0.94 up to level 7)
    r1, r2, e1, e2 = rotation_errors(0, (3, 4, 5))
    assert r1 > 0.7 and r2 > 0.6, (r1, r2)
    assert e1 < 5.5e-3 and e2 < 1.8e-2, (e1, e2)


@pytest.mark.slow
def test_p0_rotation_order_fine():
    r1, r2, e1, e2 = rotation_errors(0, (5, 6, 7))  # measured 0.91 / 0.88, finest 1.3e-3 / 4.7e-3
    assert r1 > 0.85 and r2 > 0.8, (r1, r2)


def test_limited_p1dg_rotation_order():
    # the limited scheme (vertex-based slopes, Zhang–Shu positivity) at 0.9 of its stable dt:
    # measured L1 2.41, L2 2.10 over levels 3-5 (L2 finest 1.0e-3; 1.79 over 2-4, pre-asymptotic)
    r1, r2, e1, e2 = rotation_errors(1, (3, 4, 5))
    assert r1 > 1.8 and r2 > 1.8, (r1, r2)
    assert e2 < 1.1e-3, e2


def test_unlimited_p1dg_rotation_order():
    # measured: L2 2.02 over levels 2-5 (finest 3.3e-4); 2-4 here to stay fast
    r1, r2, e1, e2 = rotation_errors(1, (2, 3, 4), limiter="none")
    assert r1 > 1.7 and r2 > 1.7, (r1, r2)
    assert e2 < 1.6e-3, e2


@pytest.mark.parametrize("dg,limiter,err_max", [(0, "vertex", 0.15), (1, "none", 0.01), (1, "vertex", 0.012)])
def test_compression_against_exact(dg, limiter, err_max):
    # measured at level 4: P0 7 %, unlimited P1-DG < 1 %, limited 1.11 %
    # u = −c (x − ½): m(x, t) = e^{2ct} m0(½ + (x − ½) e^{ct}); the div u term is exercised
    cc, T = 0.5, 0.4
    errs = []
    for r in (3, 4):
        net = network(r)
        u = p2_field(net, lambda x, y: -cc * np.array([x - 0.5, y - 0.5]))
        my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=dg, limiter=limiter)
        g = lambda x, y: np.exp(-((x - 0.5) ** 2 + (y - 0.5) ** 2) / 0.15**2)
        m, b = my.project_bound(g), np.zeros(my.n_b)
        n = int(np.ceil(T / (0.9 * my.stable_dt(u))))
        for _ in range(n):
            m, b = my.step(m, b, u, T / n)
        s = np.exp(cc * T)
        ex = my.project_bound(lambda x, y: s**2 * g(0.5 + (x - 0.5) * s, 0.5 + (y - 0.5) * s))
        errs.append(np.sqrt((m - ex) @ (my.Mm @ (m - ex))) / np.sqrt(ex @ (my.Mm @ ex)))
    assert errs[1] < errs[0] and errs[1] < err_max, errs


@pytest.mark.parametrize("dg,free_order", [(0, 1), (0, 2), (1, 1), (1, 2)])
def test_total_myosin_conserved_with_inward_flow(dg, free_order):
    net = network(3)
    u = p2_field(net, lambda x, y: -np.array([x - 0.5, y - 0.5]) * (1 + np.array([y, x])))
    myo = Myosin(alpha=1.0, beta=0.5, d0=0.01, bound=(Spot(center=(0.4, 0.6)),), free=(Spot(width=0.2),))
    my = FEMMyosin(net.mesh, myo, net, dg_order=dg, free_order=free_order)
    m, b = my.initial()
    t0 = my.total(m, b)
    dt = my.stable_dt(u)
    for _ in range(60):
        m, b = my.step(m, b, u, dt)
    assert abs(my.total(m, b) / t0 - 1) < 1e-12
    assert my.maxima(m, b)[0] > my.maxima(*my.initial())[0]  # contraction concentrates m


def test_step_subcycles_above_stable_dt():
    net = network(2)
    u = p2_field(net, rotation)
    for dg in (0, 1):
        my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=dg)
        m, b = my.initial()
        sdt = my.stable_dt(u)
        assert my.last_substeps == 1
        my.step(m, b, u, sdt)  # at the limit: one step
        assert my.last_substeps == 1
        my.step(m, b, u, 1.5 * sdt)  # used to raise CFLError
        assert my.last_substeps == 2
        with pytest.raises(CFLError) as ei:  # a blown-up velocity still stops the run, naming the stable dt
            my.step(m, b, u * 1e9, 1.5 * sdt)
        assert ei.value.stable_dt == pytest.approx(sdt / 1e9)
        assert f"{sdt / 1e9:.4g}" in str(ei.value)
    assert FEMMyosin(net.mesh, PASSIVE, net).stable_dt(np.zeros(net.n_dofs)) == np.inf


def test_p0_stable_dt_is_the_sharp_positivity_bound():
    # one P0 step at the bound keeps every m ≥ 0 non-negative (random fields and each cell's
    # indicator); 1 % above it the indicator of the limiting cell goes negative
    net = network(3)
    u = p2_field(net, lambda x, y: rotation(x, y) - 0.6 * np.array([x - 0.4, y - 0.55]))  # converging
    my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=0)
    dt = my.stable_dt(u)
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert my.advect(rng.random(my.n_m), u, dt).min() >= 0
    k = np.argmin(my.areas / np.maximum(my._outflow(u), 1e-300))
    e = np.zeros(my.n_m)
    e[k] = 1.0
    assert my.advect(e, u, dt).min() >= -1e-15
    assert my.advect(e, u, 1.01 * dt)[k] < 0


def _rotating_exchange(net, dg, factor, T, limiter="vertex"):
    u = p2_field(net, rotation)
    my = FEMMyosin(net.mesh, Myosin(alpha=0.8, beta=0.5, d0=0.003), net, dg_order=dg, limiter=limiter)
    m = my.project_bound(lambda x, y: bump(x, y, (0.5, 0.3)))
    xb = my.b_basis.doflocs
    b = 0.5 * Spot(center=(0.5, 0.6), width=0.1)(xb[0], xb[1])
    n = int(np.ceil(T / (factor * my.stable_dt(u))))
    subs = set()
    for _ in range(n):
        m, b = my.step(m, b, u, T / n)
        subs.add(my.last_substeps)
    return my, m, b, subs, net.spacing


@pytest.mark.parametrize(
    "dg,limiter,levels,T,order_min,err_max",
    [
        (0, "vertex", (3, 4, 5), 0.3, 0.85, 0.02),  # measured 0.90 (pairwise 0.87, 0.92), finest 1.6 % of ‖m‖
        (1, "none", (3, 4), 0.6, 0.95, 0.02),  # measured 1.07 (0.99 from level 4 to 5), finest 1.2 %
        (1, "vertex", (3, 4, 5), 0.6, 0.95, 0.02),  # limited: measured 0.99 (pairwise 0.99, 0.99), finest 1.6 %
    ],
)
def test_subcycled_step_converges_to_the_fine_dt_result(dg, limiter, levels, T, order_min, err_max):
    # dt ≈ 10× the stable dt (9–10 substeps, one CN step) against dt = stable dt / 4 on the same
    # mesh: first order with dt ∝ h (Lie splitting; P0 upwind at another Courant number)
    hs, errs = [], []
    for r in levels:
        net = network(r)
        my, m, b, subs, h = _rotating_exchange(net, dg, 10.0, T, limiter)
        _, mf, bf, subsf, _ = _rotating_exchange(net, dg, 0.25, T, limiter)
        assert min(subs) >= 9 and subsf == {1}
        dm, db = m - mf, b - bf
        hs.append(h)
        errs.append(np.sqrt(dm @ (my.Mm @ dm) + db @ (my.Mb @ db)))
    order = np.polyfit(np.log(hs), np.log(errs), 1)[0]
    assert order > order_min, (order, errs)
    assert errs[-1] < err_max * np.sqrt(mf @ (my.Mm @ mf)), errs


@pytest.mark.parametrize("dg,free_order", [(0, 1), (0, 2), (1, 1), (1, 2)])
def test_subcycled_contraction_conserves_total_myosin(dg, free_order):
    net = network(3)
    u = p2_field(net, lambda x, y: -np.array([x - 0.5, y - 0.5]) * (1 + np.array([y, x])))
    myo = Myosin(alpha=1.0, beta=0.5, d0=0.01, bound=(Spot(center=(0.4, 0.6)),), free=(Spot(width=0.2),))
    my = FEMMyosin(net.mesh, myo, net, dg_order=dg, free_order=free_order)
    passive = FEMMyosin(net.mesh, PASSIVE, net, dg_order=dg, free_order=free_order)
    m, b = my.initial()
    t0 = my.total(m, b)
    dt = 10 * my.stable_dt(u)
    for _ in range(6):
        m, b = my.step(m, b, u, dt)
        assert my.last_substeps == 10
    assert abs(my.total(m, b) / t0 - 1) < 1e-12
    assert my.maxima(m, b)[0] > my.maxima(*my.initial())[0]  # contraction concentrates m
    if dg == 0:  # the subcycled P0 transport alone keeps m ≥ 0
        m0 = my.initial()[0]
        assert passive.advect_subcycled(m0, u, dt).min() >= 0 and passive.last_substeps == 10


@pytest.mark.parametrize("dg,free_order", [(0, 1), (0, 2), (1, 1), (1, 2)])
def test_cg_crank_nicolson_agrees_with_the_direct_solve(dg, free_order):
    # CG to the default rtol 1e-10 against the sparse LU, over steps with dt changing every step
    net = network(3)
    myo = Myosin(alpha=0.5623, beta=0.3, d0=0.01, bound=(Spot(center=(0.4, 0.6)),), free=(Spot(width=0.2),))
    cg = FEMMyosin(net.mesh, myo, net, dg_order=dg, free_order=free_order)
    lu = FEMMyosin(net.mesh, myo, net, dg_order=dg, free_order=free_order, free_solver="direct")
    m, b = cg.initial()
    rng = np.random.default_rng(2)
    m, b = m + 0.2 * rng.random(m.shape), b + 0.2 * rng.random(b.shape)
    m2, b2 = m.copy(), b.copy()
    t0 = cg.total(m, b)
    for dt in (1e-3, 3e-3, 2e-2, 0.1, 1.0, 1e-4):
        m, b = cg.react_diffuse(m, b, dt)
        m2, b2 = lu.react_diffuse(m2, b2, dt)
        scale = max(np.abs(m2).max(), np.abs(b2).max())
        assert np.abs(m - m2).max() < 1e-9 * scale and np.abs(b - b2).max() < 1e-9 * scale
        assert abs(cg.total(m, b) / t0 - 1) < 1e-14
        assert 0 < cg.last_cg_iterations < 100


def test_jacobi_cg_is_scipys_preconditioned_cg():
    """The free-myosin CG (femfib's loop, no LinearOperator) takes scipy's iterations to scipy's answer."""
    import scipy.sparse as sp
    import scipy.sparse.linalg as spla

    from femfib.network.fem_myosin import jacobi_cg

    rng = np.random.default_rng(4)
    n = 300
    B = sp.random(n, n, density=0.02, random_state=5)
    S = (B @ B.T + sp.diags(rng.uniform(0.5, 2.0, n))).tocsr()
    g, x0 = rng.standard_normal(n), rng.standard_normal(n)
    dinv = 1.0 / S.diagonal()
    x, k, ok = jacobi_cg(S, g, x0, dinv, 1e-10, 500)
    count = [0]
    pre = spla.LinearOperator(S.shape, matvec=lambda v: dinv * v, dtype=float)
    y, info = spla.cg(
        S, g, x0=x0, rtol=1e-10, atol=0.0, M=pre, maxiter=500, callback=lambda _: count.__setitem__(0, count[0] + 1)
    )
    assert ok and info == 0 and k == count[0] > 5
    assert np.linalg.norm(g - S @ x) <= 1e-10 * np.linalg.norm(g)
    assert np.abs(x - y).max() <= 1e-12 * np.abs(y).max()
    assert jacobi_cg(S, g, x0, dinv, 1e-10, 3)[1:] == (3, False)  # out of iterations: reported


def test_unknown_free_solver_and_bad_tolerance_are_refused():
    net = network(1)
    with pytest.raises(ValueError, match="cg, direct"):
        FEMMyosin(net.mesh, PASSIVE, net, free_solver="lu")
    with pytest.raises(ValueError, match="tolerance"):
        FEMMyosin(net.mesh, PASSIVE, net, free_tol=0.0)


def test_p0_positive_and_p1dg_stable_at_cfl_limit():
    net = network(3)
    u = p2_field(net, rotation)
    for dg in (0, 1):
        my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=dg)
        m = my.project_bound(lambda x, y: bump(x, y, (0.5, 0.3)))
        b = np.zeros(my.n_b)
        dt = my.stable_dt(u)
        norm0 = np.sqrt(m @ (my.Mm @ m))
        for _ in range(300):
            m, b = my.step(m, b, u, dt)
        assert np.sqrt(m @ (my.Mm @ m)) <= norm0 * (1 + 1e-12)
        if dg == 0:
            assert m.min() >= 0


def test_exchange_matches_exact_ode():
    net = network(2)
    a, be, m0, b0, T = 1.0, 0.5, 2.0, 0.3, 1.0
    myo = Myosin(
        alpha=a,
        beta=be,
        d0=0.05,
        bound=(Spot(kind="uniform", amplitude=m0),),
        free=(Spot(kind="uniform", amplitude=b0),),
    )
    my = FEMMyosin(net.mesh, myo, net)
    m, b = my.initial()
    assert my.total(m, b) == pytest.approx(m0 + b0, rel=1e-13)  # unit square
    u, n = np.zeros(net.n_dofs), 50
    for _ in range(n):
        m, b = my.step(m, b, u, T / n)
    minf = be * (m0 + b0) / (a + be)
    ex = minf + (m0 - minf) * np.exp(-(a + be) * T)
    assert np.abs(m - ex).max() < 1e-4 and np.abs(b - (m0 + b0 - ex)).max() < 1e-4


def test_initial_and_output_shapes():
    net = network(2)
    myo = Myosin(bound=(Spot(center=(0.5, 0.5), width=0.1),), free=(Spot(width=0.2),))
    for dg in (0, 1):
        my = FEMMyosin(net.mesh, myo, net, dg_order=dg)
        m, b = my.initial()
        nt, nv = net.mesh.t.shape[1], net.mesh.p.shape[1]
        assert m.shape == ((1 + 2 * dg) * nt,) and b.shape == (nv,)
        mv, bv = my.values_at_vertices(m, b)
        assert mv.shape == (nv,) and bv.shape == (nv,)
        assert my.cell_values(m).shape == (nt,)
        # ∫ of the projected gaussian ≈ π w² (nearly all inside the square)
        assert my.wm @ m == pytest.approx(np.pi * 0.1**2, rel=2e-3)
        # the network load takes m as is
        assert net.myosin_load(m).shape == (net.n_dofs,)


def test_cg_that_stalls_falls_back_to_the_direct_solve(monkeypatch):
    import femfib.network.fem_myosin as fem_myosin

    net = network(2)
    myo = Myosin(alpha=0.5623, beta=0.3, d0=0.01, bound=(Spot(center=(0.4, 0.6)),), free=(Spot(width=0.2),))
    cg = FEMMyosin(net.mesh, myo, net, free_order=2)
    lu = FEMMyosin(net.mesh, myo, net, free_order=2, free_solver="direct")
    m, b = cg.initial()
    monkeypatch.setattr(fem_myosin, "CG_MAX_ITERATIONS", 2)
    (m1, b1), (m2, b2) = cg.react_diffuse(m, b, 50.0), lu.react_diffuse(m, b, 50.0)
    assert cg.last_cg_iterations == 2
    assert np.abs(m1 - m2).max() < 1e-12 and np.abs(b1 - b2).max() < 1e-12
    assert abs(cg.total(m1, b1) / cg.total(m, b) - 1) < 1e-14


@pytest.mark.parametrize("method", ["fem", "fd"])
def test_a_scene_with_dt_above_the_myosin_limit_runs(method):
    # fast contraction (μ = 0.006): dt = 0.05 is about twice the bound-myosin limit; this used to
    # stop on CFLError at the first step
    import femfib
    from femfib.model import build_model

    spot = [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]
    scene = femfib.load_scene(
        {
            "name": "above-cfl",
            "network": {"mu": 0.006, "lam": 0.004},
            "myosin": {"alpha": 0.5, "beta": 0.5, "d0": 0.002, "bound": spot, "free": spot},
            "time": {"dt": 0.05, "end": 0.2, "save_every": 0.05},
            "solver": {"method": method, "mesh_size": 1 / 12, "grid": 24},
        }
    )
    model = build_model(scene)
    m, _ = model.transport.initial()
    assert model.transport.stable_dt(model.network.solve(model.network.myosin_load(m))) < scene.time.dt / 1.5
    run = femfib.simulate(scene, progress=False)
    s = run.series
    assert s["time"][-1] == pytest.approx(0.2)
    assert np.abs(s["total_myosin"] / s["total_myosin"][0] - 1).max() < 1e-12
    assert s["max_bound_myosin"][-1] > 4 * s["max_bound_myosin"][0]  # it contracted
    assert run.model.transport.last_substeps >= 2


def test_p0_advection_rate_is_the_rate_of_the_upwind_step():
    """The adaptive step's myosin error estimate reads −div(u m) from ``advection_rate`` (P0 only):
    the forward Euler upwind step is linear in dt, so (advect(m, u, δ) − m)/δ is that rate for any δ;
    it integrates to minus the outflow (here the flow leaves through part of the boundary)."""
    net = network(3)
    u = p2_field(net, lambda x, y: np.array([np.sin(3 * x + y), np.cos(2 * y - x)]))
    my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=0)
    m = my.project_bound(lambda x, y: bump(x, y, (0.45, 0.55)) + 0.1)
    rate = my.advection_rate(m, u)
    for d in (1e-2, 1e-4):
        assert np.abs((my.advect(m, u, d) - m) / d - rate).max() < 1e-9 * np.abs(rate).max()
    phi = my.facet_fluxes(u)
    boundary = ~my.interior
    outflow = (np.maximum(phi[boundary], 0) * m[my.f2t[0][boundary]]).sum()
    assert outflow > 0
    assert abs(rate @ my.areas + outflow) < 1e-12 * np.abs(rate) @ my.areas


def test_p1dg_advection_rate_is_the_semi_discrete_rate():
    """P1-DG: advection_rate is M⁻¹ G(u) m, the rate the unlimited SSP-RK2 step takes as its step
    shrinks; it integrates to minus the outflow."""
    net = network(3)
    u = p2_field(net, lambda x, y: np.array([np.sin(3 * x + y), np.cos(2 * y - x)]))
    my = FEMMyosin(net.mesh, PASSIVE, net, dg_order=1, limiter="none")
    m = my.project_bound(lambda x, y: bump(x, y, (0.45, 0.55)) + 0.1)
    rate = my.advection_rate(m, u)
    d = 1e-6
    assert np.abs((my.advect(m, u, d) - m) / d - rate).max() < 1e-4 * np.abs(rate).max()
    un, wq = my.facet_rule(u)
    boundary = ~my.interior
    lam = EDGE_GAUSS_RULE[0]  # (3 points, 2 ends)
    ends = [m[3 * my.f2t[0] + my.facet_slots[0, a]] for a in range(2)]
    mq = ends[0][:, None] * lam[None, :, 0] + ends[1][:, None] * lam[None, :, 1]  # inner trace (nf, 3)
    outflow = (np.maximum(un, 0) * wq * mq)[boundary].sum()
    assert outflow > 0
    assert abs(my.wm @ rate + outflow) < 1e-12 * np.abs(my.wm @ np.abs(rate))
    limited = FEMMyosin(net.mesh, PASSIVE, net, dg_order=1)
    assert np.array_equal(limited.advection_rate(m, u), rate)
