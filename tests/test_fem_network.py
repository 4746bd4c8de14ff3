"""FEM network (femfib.network.fem): manufactured solutions with asserted orders, the
interpolation/spreading pair, point location, symmetry and radial flow."""

import numpy as np
import pytest
import skfem

from femfib import load_scene
from femfib.network import OutsideDomainError
from femfib.network.dg import dg_element
from femfib.network.fem import FEMNetwork, build_fem
from femfib.scene import Network, Spot

MU, LAM, ZETA = 0.6, 0.4, 1.0
C = LAM - 2 * MU / 3
NET = Network(mu=MU, lam=LAM, zeta=ZETA)


# ----------------------------------------------------------------------------- manufactured solution
# u = (sin(2x + y), cos(x − 3y)), m = x² + sin y; f = ζu − div σ(u, m), g = σ(u, m)·n with the
# discrete (polygon) normal, so the discrete problem on the polygonal mesh has u as exact solution
# and the orders are not limited by the geometry of the disk.


def exact(x, y):
    return np.array([np.sin(2 * x + y), np.cos(x - 3 * y)])


def grad_exact(x, y):
    p, q = 2 * x + y, x - 3 * y
    return np.array([[2 * np.cos(p), np.cos(p)], [-np.sin(q), 3 * np.sin(q)]])


def m_exact(x, y):
    return x**2 + np.sin(y)


def stress(x, y):
    g = grad_exact(x, y)
    d = g[0, 0] + g[1, 1]
    m = m_exact(x, y)
    s = np.empty_like(g)
    for i in range(2):
        for j in range(2):
            s[i, j] = MU * (g[i, j] + g[j, i]) + (i == j) * (m + C * d)
    return s


def body(x, y):
    p, q = 2 * x + y, x - 3 * y
    u1xx, u1xy, u1yy = -4 * np.sin(p), -2 * np.sin(p), -np.sin(p)
    u2xx, u2xy, u2yy = -np.cos(q), 3 * np.cos(q), -9 * np.cos(q)
    divx, divy = u1xx + u2xy, u1xy + u2yy
    ds1 = 2 * x + C * divx + MU * (u1xx + u1yy + divx)
    ds2 = np.cos(y) + C * divy + MU * (u2xx + u2yy + divy)
    u = exact(x, y)
    return np.array([ZETA * u[0] - ds1, ZETA * u[1] - ds2])


def traction(x, y, nx, ny):
    s = stress(x, y)
    return np.array([s[0, 0] * nx + s[0, 1] * ny, s[1, 0] * nx + s[1, 1] * ny])


def test_body_force_matches_finite_differences():
    x, y, h = 0.3, 0.7, 1e-4
    dsig = np.array(
        [
            (stress(x + h, y)[i, 0] - stress(x - h, y)[i, 0]) / (2 * h)
            + (stress(x, y + h)[i, 1] - stress(x, y - h)[i, 1]) / (2 * h)
            for i in range(2)
        ]
    )
    assert np.allclose(body(x, y), ZETA * exact(x, y) - dsig, atol=1e-6)


def mms_errors(meshes, order):
    hs, e0, e1 = [], [], []
    for mesh in meshes:
        net = FEMNetwork(mesh, NET, order=order)
        mh = skfem.Basis(mesh, dg_element(1), intorder=net.intorder).project(lambda x: m_exact(x[0], x[1]))
        u = net.solve(net.myosin_load(mh) + net.load_from(body, traction))
        l2, h1 = net.errors(u, exact, grad_exact)
        hs.append(net.spacing)
        e0.append(l2)
        e1.append(h1)
    r0 = np.polyfit(np.log(hs), np.log(e0), 1)[0]
    r1 = np.polyfit(np.log(hs), np.log(e1), 1)[0]
    return r0, r1, e0[-1], e1[-1]


# measured (scikit-fem 12.0.2): square P2 L2 3.03 / H1 1.99, finest 4.2e-6 / 9.4e-4 (8450 dofs);
# square P1 1.90 / 1.01, finest 3.1e-4 / 4.1e-2; disk (init_circle(1..4), each its own polygon)
# P2 2.84 / 1.90, finest 1.2e-4 / 9.9e-3; disk P1 (init_circle(2..5)) 1.93 / 0.98, 1.7e-3 / 0.156.
CASES = {
    ("square", 2): ([skfem.MeshTri.init_sqsymmetric().refined(r) for r in range(1, 5)], (3, 2), (6e-6, 1.2e-3)),
    ("square", 1): ([skfem.MeshTri.init_sqsymmetric().refined(r) for r in range(2, 6)], (2, 1), (4e-4, 5e-2)),
    ("disk", 2): ([skfem.MeshTri.init_circle(r) for r in range(1, 5)], (3, 2), (1.5e-4, 1.2e-2)),
    ("disk", 1): ([skfem.MeshTri.init_circle(r) for r in range(2, 6)], (2, 1), (2.2e-3, 0.2)),
}


@pytest.mark.parametrize("domain,order", list(CASES))
def test_manufactured_solution_orders(domain, order):
    meshes, (n0, n1), (b0, b1) = CASES[(domain, order)]
    r0, r1, e0, e1 = mms_errors(meshes, order)
    assert r0 > n0 - 0.3, (r0, r1, e0, e1)
    assert r1 > n1 - 0.3, (r0, r1, e0, e1)
    assert e0 < b0 and e1 < b1, (e0, e1)


# ----------------------------------------------------------------------------- interpolation


@pytest.fixture(scope="module")
def square_net():
    return FEMNetwork(skfem.MeshTri.init_sqsymmetric().refined(3), NET, order=2)


def field_dofs(net, f):
    u = np.zeros(net.n_dofs)
    v = f(net.nodes[:, 0], net.nodes[:, 1])
    u[net.component_dofs[:, 0]], u[net.component_dofs[:, 1]] = v
    return u


def quad(x, y):
    return np.array([1 + 2 * x - y + 3 * x * y - x**2, 0.5 * y**2 - x + 2 * x * y])


def lin(x, y):
    return np.array([0.3 + 2 * x - y, -1 + 0.5 * x + 4 * y])


def random_points(n, seed=0):
    rng = np.random.default_rng(seed)
    X = rng.random((n, 2))
    # plus vertices, edge points and corners of the square
    return np.vstack([X, [[0, 0], [1, 1], [0.5, 0.5], [0.0, 0.37], [1.0, 0.123], [0.25, 0.0]]])


def test_vector_dof_layout(square_net):
    # interleaved by scikit-fem (2j, 2j+1); we only rely on component_dofs, but check it
    assert np.array_equal(square_net.component_dofs, 2 * np.arange(square_net.n_dofs // 2)[:, None] + [0, 1])


@pytest.mark.parametrize("order,f", [(2, quad), (2, lin), (1, lin)])
def test_interpolation_reproduces_polynomials(order, f):
    net = FEMNetwork(skfem.MeshTri.init_sqsymmetric().refined(2), NET, order=order)
    X = random_points(200)
    P = net.interpolation(X)
    assert P.shape == (2 * len(X), net.n_dofs)
    got = (P @ field_dofs(net, f)).reshape(-1, 2)
    assert np.abs(got - f(X[:, 0], X[:, 1]).T).max() < 1e-13
    assert np.abs(net.sample(field_dofs(net, f), X) - got).max() == 0


def test_spread_is_adjoint_of_interpolation(square_net):
    rng = np.random.default_rng(1)
    X = random_points(60, seed=2)
    F = rng.standard_normal((len(X), 2))
    u = rng.standard_normal(square_net.n_dofs)
    P = square_net.interpolation(X)
    lhs = F.ravel() @ (P @ u)
    rhs = (P.T @ F.ravel()) @ u
    assert abs(lhs - rhs) < 1e-12 * (1 + abs(lhs))
    assert np.allclose(square_net.spread(X, F), P.T @ F.ravel(), rtol=0, atol=1e-15)
    # a point force is a partition of unity: total spread force = F
    load = square_net.spread(X[:1], F[:1])
    assert np.allclose([load[square_net.component_dofs[:, c]].sum() for c in range(2)], F[0])


def test_outside_point_raises_with_index(square_net):
    X = np.array([[0.5, 0.5], [0.2, 0.9], [1.05, 0.5], [-1, -1]])
    with pytest.raises(OutsideDomainError) as ei:
        square_net.interpolation(X)
    assert ei.value.index == 2 and ei.value.point == (1.05, 0.5)
    assert "point 2" in str(ei.value)
    with pytest.raises(OutsideDomainError):
        square_net.interpolation(np.array([[np.nan, 0.5]]))
    # on the boundary up to round-off is inside
    square_net.interpolation(np.array([[1.0 + 1e-14, 0.5], [0.3, -1e-14]]))


def test_output_helpers(square_net):
    u = field_dofs(square_net, lin)
    g = np.array([[2, -1], [0.5, 4]])
    assert abs(square_net.gradient_max(u) - np.linalg.norm(g)) < 1e-12
    vv = square_net.velocity_at_vertices(u)
    p = square_net.mesh.p
    assert np.abs(vv - lin(p[0], p[1]).T).max() < 1e-14
    speeds = np.linalg.norm(lin(square_net.nodes[:, 0], square_net.nodes[:, 1]), axis=0)
    assert square_net.max_speed(u) == pytest.approx(speeds.max())
    assert 0 < square_net.spacing_near(np.array([[0.5, 0.5]])) < 0.2
    assert square_net.spacing == pytest.approx(square_net.edge_lengths.mean())


def test_myosin_load_p0_and_p1dg_agree_on_piecewise_constant(square_net):
    nt = square_net.mesh.t.shape[1]
    m0 = np.random.default_rng(3).random(nt)
    assert np.allclose(square_net.myosin_load(m0), square_net.myosin_load(np.repeat(m0, 3)), atol=1e-14)
    with pytest.raises(ValueError):
        square_net.myosin_load(np.ones(nt + 1))


# ----------------------------------------------------------------------------- physics


def spot_flow(net, spot):
    mb = skfem.Basis(net.mesh, dg_element(1), intorder=net.intorder)
    m = mb.project(lambda x: spot(x[0], x[1]))
    return net.solve(net.myosin_load(m))


def test_square_symmetry_and_flow_toward_spot():
    net = FEMNetwork(skfem.MeshTri.init_sqsymmetric().refined(4), NET)
    u = spot_flow(net, Spot(center=(0.5, 0.35), width=0.1))
    rng = np.random.default_rng(4)
    X = rng.random((100, 2))
    a = net.sample(u, X)
    b = net.sample(u, np.c_[1 - X[:, 0], X[:, 1]])
    umax = net.max_speed(u)
    assert np.abs(a[:, 0] + b[:, 0]).max() < 1e-10 * umax
    assert np.abs(a[:, 1] - b[:, 1]).max() < 1e-10 * umax
    # contractile: the network next to the spot flows toward it
    near = np.array([[0.6, 0.35], [0.4, 0.35], [0.5, 0.45], [0.5, 0.25]])
    v = net.sample(u, near)
    assert np.all(((near - [0.5, 0.35]) * v).sum(axis=1) < 0)


def test_disk_centered_spot_radial_flow():
    mesh = skfem.MeshTri.init_circle(4)  # unit disk centred at 0
    net = FEMNetwork(mesh, NET)
    u = spot_flow(net, Spot(center=(0.0, 0.0), width=0.3))
    x = net.nodes
    v = net.nodal_values(u)
    r = np.linalg.norm(x, axis=1)
    ok = r > 1e-12
    er = x[ok] / r[ok, None]
    tangential = np.abs(er[:, 0] * v[ok, 1] - er[:, 1] * v[ok, 0])
    radial = (er * v[ok]).sum(axis=1)
    umax = net.max_speed(u)
    assert tangential.max() < 1e-3 * umax
    assert np.all(radial[r[ok] > 0.05] < 0)  # inward, toward the spot


def test_build_fem_from_scene():
    scene = load_scene(
        {
            "domain": {"shape": "rectangle"},
            "network": {"mu": 0.6, "lam": 0.4, "zeta": 1.0},
            "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]},
            "solver": {"method": "fem", "order": 2, "myosin_order": 1},
        }
    )
    net, myo = build_fem(skfem.MeshTri.init_sqsymmetric().refined(2), scene)
    m, b = myo.initial()
    u = net.solve(net.myosin_load(m))
    assert m.shape == (3 * net.mesh.t.shape[1],) and net.max_speed(u) > 0


def test_reference_basis_in_closed_form_is_scikit_fems():
    from skfem import ElementTriP1, ElementTriP2

    from femfib.network.fem import reference_basis

    xi = np.random.default_rng(4).dirichlet(np.ones(3), size=50)[:, :2]
    for element, nloc in ((ElementTriP1(), 3), (ElementTriP2(), 6)):
        ref = np.array([element.lbasis(xi.T, k)[0] for k in range(nloc)])
        assert np.max(np.abs(reference_basis(element, xi, nloc) - ref)) < 1e-14
