"""3D myosin transport (femfib.network.fem3d_myosin): ∫(m + b) conserved to round-off with
subcycled advection and exchange–diffusion, the positivity bound is sharp, the exchange follows
its exact solution, CG agrees with the direct Crank–Nicolson solve, and a 3D scene builds it."""

import numpy as np
import pytest

from femfib.geometry import mesh3d as meshes3d
from femfib.network.fem3d import FEMNetwork3D
from femfib.network.fem3d_myosin import FEMMyosin3D
from femfib.scene import Myosin, Network, Spot

SIZE = (1.0, 1.0, 0.3)


@pytest.fixture(scope="module")
def net():
    mesh = meshes3d.box((0, 0, 0), SIZE, 0.2).to_skfem()
    return FEMNetwork3D(mesh, Network(), order=2, solver="none")


def swirl(net):
    """A P2 field vanishing on the box's faces (all face nodes zero): no flux through ∂Ω."""

    def f(x, y, z):
        phi = 16 * x * (1 - x) * y * (1 - y) * z * (SIZE[2] - z) / SIZE[2] ** 2
        return np.array([-(y - 0.5) * phi + 0.3 * phi, (x - 0.5) * phi, 0.2 * np.sin(np.pi * x) * phi])

    return net.field_dofs(f)


def spots():
    return Myosin(
        alpha=2.0,
        beta=1.0,
        d0=0.01,
        bound=(Spot(center=(0.4, 0.5, 0.15), width=0.2),),
        free=(Spot(center=(0.6, 0.4, 0.1), width=0.3, amplitude=0.5),),
    )


def test_total_myosin_conserved_to_round_off(net):
    tr = FEMMyosin3D(net.mesh, spots(), net)
    m, b = tr.initial()
    u = 5.0 * swirl(net)
    total0 = tr.total(m, b)
    dt = 3.0 * tr.stable_dt(u)
    for _ in range(5):
        m, b = tr.step(m, b, u, dt)
        assert tr.last_substeps >= 3
    assert abs(tr.total(m, b) - total0) < 1e-12 * total0
    assert m.min() >= -1e-14


def test_advection_alone_conserves_and_stays_positive(net):
    tr = FEMMyosin3D(net.mesh, Myosin(alpha=0, beta=0, d0=0, bound=(Spot(center=(0.5, 0.5, 0.15)),)), net)
    m, b = tr.initial()
    u = swirl(net)
    w0 = tr.wm @ m
    m1 = tr.advect_subcycled(m, u, 10 * tr.stable_dt(u))
    assert tr.last_substeps == 10
    assert abs(tr.wm @ m1 - w0) < 1e-13 * w0 and m1.min() >= 0
    assert np.abs(m1 - m).max() > 1e-3 * m.max()  # it moved


def test_positivity_bound_is_sharp(net):
    tr = FEMMyosin3D(net.mesh, Myosin(alpha=0, beta=0, d0=0, bound=(Spot(),)), net)
    u = swirl(net)
    phi = tr.facet_fluxes(u)
    dt = tr.stable_dt(u)
    k = int(np.argmin(np.where(tr._outflow(phi) > 0, tr.volumes / np.maximum(tr._outflow(phi), 1e-300), np.inf)))
    ind = np.zeros(tr.n_cells)
    ind[k] = 1.0
    assert tr.advect(ind, u, dt).min() >= -1e-12
    assert tr.advect(ind, u, 1.05 * dt)[k] < 0


def test_exchange_matches_exact_solution(net):
    a, be = 2.0, 1.0
    myo = Myosin(alpha=a, beta=be, d0=0.05, bound=(Spot(kind="uniform", amplitude=1.0),))
    tr = FEMMyosin3D(net.mesh, myo, net)
    m, b = tr.initial()
    u = np.zeros(net.n_dofs)
    dt, T = 0.01, 0.5
    for _ in range(int(round(T / dt))):
        m, b = tr.step(m, b, u, dt)
    # uniform: m' = −a m + be b, b' = a m − be b, m + b = 1
    m_exact = be / (a + be) + (1 - be / (a + be)) * np.exp(-(a + be) * T)
    assert np.abs(m - m_exact).max() < 1e-4
    assert np.abs(b - (1 - m_exact)).max() < 1e-4


def test_cg_agrees_with_direct(net):
    tr = FEMMyosin3D(net.mesh, spots(), net)
    m, b = tr.initial()
    for dt in (0.01, 1.0):
        m1, b1 = tr.react_diffuse(m, b, dt)
        m2, b2 = tr._direct(m, b, dt)
        assert np.abs(m1 - m2).max() < 1e-8 * m.max()
        assert np.abs(b1 - b2).max() < 1e-8 * b.max()


def test_3d_scene_builds_fem3d_model_and_runs():
    import femfib
    from femfib.model import build_model

    scene = {
        "domain": {"shape": "box", "size": [1.0, 1.0, 0.2]},
        "network": {"mu": 0.6, "lam": 0.4, "basal_friction": 1.0},
        "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.1], "width": 0.2}}]},
        "time": {"dt": 0.01, "end": 0.05},
        "solver": {"method": "fem", "mesh_size": 0.25},
    }
    model = build_model(femfib.load_scene(scene))
    assert model.dimension == 3 and isinstance(model.network, FEMNetwork3D)
    assert isinstance(model.transport, FEMMyosin3D) and model.network.basal_friction == 1.0
    m, b = model.transport.initial()
    u = model.network.solve(model.network.myosin_load(m))
    # contraction: the flow points toward the spot's axis
    X = np.array([[0.3, 0.5, 0.1], [0.7, 0.5, 0.1]])
    v = model.network.sample(u, X)
    assert v[0, 0] > 0 > v[1, 0]


def test_no_penetration_basal_contact():
    """network.basal_contact = "no-penetration": u_z = 0 on the substrate, the tangential flow free
    up to the friction; "friction" lets the network flow through the basal face."""
    mesh = meshes3d.box((0, 0, 0), (1.0, 1.0, 0.2), 0.2).to_skfem()
    myo = Myosin(bound=(Spot(center=(0.5, 0.5, 0.05), width=0.2),))
    out = {}
    for contact in ("friction", "no-penetration"):
        net = FEMNetwork3D(mesh, Network(), order=2, basal_friction=0.5, solver="direct", basal_contact=contact)
        tr = FEMMyosin3D(mesh, myo, net)
        u = net.solve(net.myosin_load(tr.initial()[0]))
        nodes = net.nodal_values(u)
        basal = np.abs(net.nodes[:, 2]) < 1e-12
        out[contact] = (np.abs(nodes[basal, 2]).max(), np.abs(nodes[basal, :2]).max())
    assert out["friction"][0] > 1e-3 * out["friction"][1]
    assert out["no-penetration"][0] < 1e-5 * out["no-penetration"][1]
    assert out["no-penetration"][1] > 0.1 * out["friction"][1]


def test_advection_rate_is_the_rate_of_the_upwind_step(net):
    """``advection_rate`` (read by the adaptive step's myosin error estimate) is the rate the forward
    Euler upwind step takes for any dt; with no flux through the boundary it integrates to zero."""
    tr = FEMMyosin3D(net.mesh, spots(), net)
    m, _ = tr.initial()
    u = swirl(net)
    rate = tr.advection_rate(m, u)
    assert np.abs(rate).max() > 0
    for d in (1e-2, 1e-4):
        assert np.abs((tr.advect(m, u, d) - m) / d - rate).max() < 1e-9 * np.abs(rate).max()
    assert abs(rate @ tr.volumes) < 1e-12 * np.abs(rate) @ tr.volumes
