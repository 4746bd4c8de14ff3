"""Limited P1-DG bound myosin (femfib.network.dg_limiter, dg_upwind, dg_advection) in 2D and 3D:
the limiter keeps the cell means and makes m ≥ 0; the stable dt is the sharp mean-positivity bound;
second order in L2 on an exact compaction (tests/manufactured_myosin.py); m ≥ 0 and ∫(m + b) to
round-off when the flow compacts the myosin with exchange and diffusion; the P2 flow of the
advected myosin second order again; the 3D ball through the scene API against the radial solution."""

import functools

import manufactured_myosin as mm
import numpy as np
import pytest
import skfem
from skfem import LinearForm, asm
from skfem.helpers import div

from femfib.network.dg_limiter import VertexLimiter
from femfib.network.fem import FEMNetwork
from femfib.network.fem3d import FEMNetwork3D
from femfib.network.fem3d_myosin import FEMMyosin3D
from femfib.network.fem_myosin import FEMMyosin, mass
from femfib.scene import Myosin, Network, Spot

PASSIVE = Myosin(alpha=0.0, beta=0.0, d0=0.0)


def square(r):
    return FEMNetwork(skfem.MeshTri.init_sqsymmetric().refined(r), Network(), order=2)


def cube(n):
    mesh = skfem.MeshTet.init_tensor(*(np.linspace(0, 1, n + 1),) * 3)
    return FEMNetwork3D(mesh, Network(), order=2, solver="none")


def velocity_dofs(net, f):
    if isinstance(net, FEMNetwork3D):
        return net.field_dofs(f)
    u = np.zeros(net.n_dofs)
    u[net.component_dofs] = f(net.nodes[:, 0], net.nodes[:, 1]).T
    return u


def transport(net, myosin=PASSIVE, limiter="vertex", dg=1):
    if isinstance(net, FEMNetwork3D):
        return FEMMyosin3D(net.mesh, myosin, net, dg_order=dg, limiter=limiter)
    return FEMMyosin(net.mesh, myosin, net, dg_order=dg, limiter=limiter)


def mass_matrix(tr):
    return asm(mass, tr.m_basis)


# ----------------------------------------------------------------------------- the limiter


@pytest.mark.parametrize("dim", [2, 3])
def test_limiter_keeps_means_and_bounds_and_makes_m_positive(dim):
    mesh = skfem.MeshTri.init_sqsymmetric().refined(3) if dim == 2 else cube(4).mesh
    k = dim + 1
    lim = VertexLimiter(mesh.t)
    rng = np.random.default_rng(1)
    m = rng.normal(0.5, 1.0, k * mesh.t.shape[1])
    means = m.reshape(-1, k).mean(axis=1)
    means = np.abs(means)  # positive means, vertex values of either sign
    m = (m.reshape(-1, k) - m.reshape(-1, k).mean(axis=1, keepdims=True) + means[:, None]).ravel()
    out = lim.limit(m)
    assert np.abs(out.reshape(-1, k).mean(axis=1) - means).max() < 1e-15 * means.max()
    assert out.min() >= -1e-15 * means.max()
    low, high = lim.vertex_bounds(means)
    values = out.reshape(-1, k).T
    assert np.all(values >= low - 1e-14) and np.all(values <= high + 1e-14)
    pos = lim.limit(m, slopes=False)  # the scaling alone: positive, means kept, fewer cells touched
    assert pos.min() >= -1e-15 * means.max()
    assert np.abs(pos.reshape(-1, k).mean(axis=1) - means).max() < 1e-15 * means.max()
    smooth = np.repeat(means, k)  # constants per cell: nothing to limit
    assert np.array_equal(lim.limit(smooth), smooth) and lim.last_limited == 0


# ----------------------------------------------------------------------------- the stable step


@pytest.mark.parametrize("dim", [2, 3])
def test_stable_dt_is_the_sharp_mean_positivity_bound(dim):
    # one forward Euler stage at the bound keeps every cell mean of a field ≥ 0 non-negative;
    # 1 % above it the hat function of the limiting vertex has a negative mean in its cell
    net = square(3) if dim == 2 else cube(4)
    c = (0.4, 0.55) if dim == 2 else (0.4, 0.55, 0.5)
    A = mm.flow_matrix(dim, 0.6, 1.0)
    u = velocity_dofs(net, mm.velocity(A, c))
    tr = transport(net)
    k = dim + 1
    dt = tr.stable_dt(u)
    per_dof = tr.vertex_positivity_dt(u)
    assert dt == per_dof.min()
    mean_after = lambda m, h: (m + h * tr.advection_rate(m, u)).reshape(-1, k).mean(axis=1)
    rng = np.random.default_rng(0)
    for _ in range(5):
        assert mean_after(rng.random(tr.n_m), dt).min() >= -1e-15
    j = int(np.argmin(per_dof))
    hat = np.zeros(tr.n_m)
    hat[j] = 1.0
    assert mean_after(hat, dt).min() >= -1e-15
    assert mean_after(hat, 1.01 * dt)[j // k] < 0
    # against P0's bound |K| / Σ outflow on the same flow: measured 0.65 (2D), 0.72 (3D)
    p0 = transport(net, dg=0).stable_dt(u)
    assert 0.5 * p0 < dt < p0, (dt, p0)


# ----------------------------------------------------------------------------- order


def compaction_errors(dim, levels, W, kappa, T, limiter="vertex"):
    """L2 errors of P1-DG on the exact rotating compaction (tests/manufactured_myosin.py), at 0.9 of
    the stable dt: (h, error) per level, and the smallest m met."""
    c = (0.5,) * dim
    A = mm.flow_matrix(dim, kappa, 1.0)
    m0 = mm.bump((0.5, 0.35) if dim == 2 else (0.5, 0.4, 0.5), W)
    hs, errs, low = [], [], 0.0
    for r in levels:
        net = square(r) if dim == 2 else cube(r)
        u = velocity_dofs(net, mm.velocity(A, c))
        tr = transport(net, limiter=limiter)
        m = tr.limit(tr.project_bound(m0), slopes=False)
        n = int(np.ceil(T / (0.9 * tr.stable_dt(u))))
        for _ in range(n):
            m = tr.advect(m, u, T / n)
            low = min(low, m.min())
        d = m - tr.project_bound(mm.exact(A, c, m0, T))
        hs.append(net.spacing if dim == 2 else 1.0 / r)
        errs.append(np.sqrt(d @ (mass_matrix(tr) @ d)))
    return np.array(hs), np.array(errs), low


def order_of(hs, errs):
    return np.polyfit(np.log(hs), np.log(errs), 1)[0]


def test_compaction_second_order_2d():
    # measured: L2 errors 2.16e-2, 5.08e-3, 1.26e-3 at levels 3-5 (order 2.06; pairwise 2.10, 2.02);
    # the smallest m met is a round-off −3e-20
    hs, errs, low = compaction_errors(2, (3, 4, 5), W=0.3, kappa=0.5, T=0.6)
    assert order_of(hs, errs) > 1.8, errs
    assert errs[-1] < 1.4e-3, errs
    assert low > -1e-15


@pytest.mark.slow
def test_compaction_second_order_2d_fine():
    # measured: levels 4-6: 5.08e-3, 1.26e-3, 2.95e-4 (order 2.05; pairwise 2.02, 2.09)
    hs, errs, low = compaction_errors(2, (4, 5, 6), W=0.3, kappa=0.5, T=0.6)
    assert order_of(hs, errs) > 1.95, errs
    assert errs[-1] < 3.3e-4, errs
    assert low > -1e-15


def test_compaction_second_order_3d():
    # measured: cubes of 6, 9, 12 cells a side (6 tetrahedra each): 2.65e-2, 1.16e-2, 6.97e-3
    # (order 1.93; pairwise 2.04, 1.76)
    hs, errs, low = compaction_errors(3, (6, 9, 12), W=0.45, kappa=0.3, T=0.5)
    assert order_of(hs, errs) > 1.8, errs
    assert errs[-1] < 7.7e-3, errs
    assert low > -1e-15


@pytest.mark.slow
def test_compaction_second_order_3d_fine():
    # measured: 12, 16, 24 cells a side: 6.97e-3, 3.36e-3, 1.34e-3 (order 2.38; pairwise 2.54, 2.27)
    hs, errs, low = compaction_errors(3, (12, 16, 24), W=0.45, kappa=0.3, T=0.5)
    assert order_of(hs, errs) > 2.0, errs
    assert errs[-1] < 1.5e-3, errs
    assert low > -1e-15


# ----------------------------------------------------------------------------- positivity and ∫(m + b)


def inward_flow(net, dim):
    """A flow toward the centre that vanishes on ∂Ω (no boundary flux): it piles m up at a point."""
    c = (0.5,) * dim
    bump = lambda *x: 16 ** (dim / 2) * np.prod([xi * (1 - xi) for xi in x], axis=0)
    return velocity_dofs(net, lambda *x: -np.array([(xi - ci) * bump(*x) for xi, ci in zip(x, c)]))


@pytest.mark.parametrize("dim", [2, 3])
def test_compacting_flow_keeps_m_positive_and_total_to_round_off(dim):
    # the Fig 3b exchange (α = β = 0.5623, d0 = 0.00178) while an inward flow piles the bound
    # myosin up, in steps of 10× the stable dt (subcycled). The transport keeps m ≥ 0 at every
    # vertex (hence at every quadrature point) exactly; the exchange adds β b, and the free myosin
    # (continuous P1, Crank–Nicolson: not positivity-preserving) dips below 0 in the spot's tails on
    # these coarse meshes (measured −3e-5 in 2D, −3e-2 in 3D), so after a whole step
    # m ≥ dt β min(0, b) / (1 + dt α / 2) — P0 alike. ∫(m + b) is kept to round-off throughout.
    net = square(3) if dim == 2 else cube(5)
    u = inward_flow(net, dim)
    spot = Spot(center=(0.45,) * dim, width=0.15)
    myo = Myosin(alpha=0.5623, beta=0.5623, d0=0.00178, bound=(spot,), free=(spot,))
    tr, alone = transport(net, myo), transport(net)
    m, b = tr.initial()
    assert m.min() >= 0.0
    total0, peak0 = tr.total(m, b), m.max()
    dt = 10 * tr.stable_dt(u)
    moved = m
    for _ in range(8):
        moved = alone.advect_subcycled(moved, u, dt)
        assert alone.last_substeps == 10 and moved.min() >= 0.0
        b_before = b
        m, b = tr.step(m, b, u, dt)
        assert tr.last_substeps == 10
        floor = dt * myo.beta * min(0.0, b_before.min(), b.min()) / (1 + 0.5 * dt * myo.alpha)
        assert m.min() >= floor - 1e-15, (m.min(), floor)
    assert abs(tr.total(m, b) / total0 - 1) < 1e-13
    assert moved.max() > 1.5 * peak0  # the flow alone compacts (measured 1.8× in 3D)
    assert abs(alone.wm @ moved / (alone.wm @ tr.initial()[0]) - 1) < 1e-13


# ----------------------------------------------------------------------------- the flow


ROTATED = dict(m0=mm.bump((0.5, 0.3), 0.25), A=np.array([[0.0, -1.0], [1.0, 0.0]]), T=np.pi / 4)


@functools.lru_cache(maxsize=2)
def reference_flow(level):
    """(network, u) on the square refined `level` times: the P2 flow of the exact rotated myosin,
    its load integrated from the exact field."""
    fine = square(level)
    mT = mm.exact(ROTATED["A"], (0.5, 0.5), ROTATED["m0"], ROTATED["T"])

    @LinearForm
    def exact_load(v, w):
        return -mT(w.x[0], w.x[1]) * div(v)

    return fine, fine.solve(asm(exact_load, skfem.Basis(fine.mesh, fine.basis.elem, intorder=8)))


def flow_errors(dg, levels, reference_level=5):
    """L2 error of the P2 flow driven by the bound myosin after a rigid rotation by T about the
    centre (exact: the bump turned), against the flow of the exact myosin on a finer mesh."""
    rotation = lambda x, y: np.array([-(y - 0.5), x - 0.5])
    m0, T = ROTATED["m0"], ROTATED["T"]
    fine, u_ref = reference_flow(reference_level)
    hs, errs = [], []
    for r in levels:
        net = square(r)
        w = velocity_dofs(net, rotation)
        tr = transport(net, dg=dg)
        m = tr.project_bound(m0)
        if dg == 1:
            m = tr.limit(m, slopes=False)
        n = int(np.ceil(T / (0.9 * tr.stable_dt(w))))
        for _ in range(n):
            m = tr.advect(m, w, T / n)
        u = net.solve(net.myosin_load(m))

        def reference(x, y):
            p = np.stack([x.ravel(), y.ravel()], axis=1)
            return fine.sample(u_ref, p).T.reshape(2, *x.shape)

        hs.append(net.spacing)
        errs.append(net.errors(u, reference, lambda x, y: np.zeros((2, 2, *x.shape)))[0])
    return np.array(hs), np.array(errs)


def test_flow_second_order_where_myosin_moves():
    # measured, levels 2-4 against level 5 (level 6 gives the same errors to 4 digits):
    #   limited P1-DG 2.58e-3, 6.32e-4, 8.02e-5: order 2.52 (pairwise 2.04, 2.99)
    #   P0            4.52e-3, 2.66e-3, 1.48e-3: order 0.81 (pairwise 0.77, 0.85)
    hs, e1 = flow_errors(1, (2, 3, 4))
    _, e0 = flow_errors(0, (2, 3, 4))
    assert order_of(hs, e1) >= 2.0, e1
    assert e1[-1] < 8.9e-5, e1
    assert order_of(hs, e0) < 1.2, e0  # the P0 myosin makes the flow first order


@pytest.mark.slow
def test_flow_second_order_where_myosin_moves_fine():
    # measured, levels 3-5 against level 6: 6.32e-4, 8.03e-5, 1.00e-5 (order 3.00; pairwise 2.99, 3.01)
    hs, e1 = flow_errors(1, (3, 4, 5), reference_level=6)
    assert order_of(hs, e1) >= 2.0, e1
    assert e1[-1] < 1.1e-5, e1


# ----------------------------------------------------------------------------- the 3D ball


def ball_max_speed_error(mesh_size, mu, myosin_order=1):
    """|max |u| / max u_ref − 1| for a ball (radius 0.5) with a centred spot (width 0.2), built
    through the scene API, against the independent radial solution (femfib.reference.radial)."""
    import femfib
    from femfib.model import build_model
    from femfib.reference.radial import gaussian_profile, radial_flow_3d

    lam = 2 * mu / 3
    scene = femfib.load_scene(
        {
            "domain": {"shape": "ball", "center": [0.0, 0.0, 0.0], "radius": 0.5},
            "network": {"mu": mu, "lam": lam},
            "myosin": {"bound": [{"gaussian": {"center": [0.0, 0.0, 0.0], "width": 0.2}}]},
            "time": {"dt": 0.01, "end": 0.01},
            "solver": {"method": "fem", "mesh_size": mesh_size, "myosin_order": myosin_order},
        }
    )
    model = build_model(scene)
    m, _ = model.transport.initial()
    assert m.size == (4 if myosin_order else 1) * model.network.mesh.t.shape[1]
    u = model.network.solve(model.network.myosin_load(m))
    ref = radial_flow_3d(*gaussian_profile(0.2), 0.5, mu, lam, 1.0)
    return abs(model.network.max_speed(u) / ref.max_speed - 1)


# measured (max |u| against the radial solution's):
#                  μ = 0.6              μ = 0.06
#   mesh 0.1:   P1-DG 0.91 %, P0 4.4 %   P1-DG 1.15 %, P0 4.4 %
#   mesh 0.05:  P1-DG 0.16 %, P0 1.7 %   P1-DG 0.17 %, P0 1.7 %
def test_ball_through_the_scene_api_coarse():
    assert ball_max_speed_error(0.1, 0.6) < 0.01


@pytest.mark.slow
@pytest.mark.parametrize("mu", [0.6, 0.06])
def test_ball_through_the_scene_api_within_one_percent(mu):
    assert ball_max_speed_error(0.05, mu) < 0.0025
