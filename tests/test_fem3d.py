"""3D FEM network (femfib.network.fem3d): assembly, manufactured solution with asserted orders,
interpolation/spreading adjointness, basal friction, solvers, a ball with a centred spot against the
3D radial reference, and plane strain in a slab against the 2D FEM network.

Coarse levels run by default; finer ones are marked slow (their numbers are in notes/3d.md).
"""

import warnings

import manufactured3d as M3
import numpy as np
import pytest
import skfem

from femfib.geometry.mesh3d import ball, box
from femfib.network import OutsideDomainError
from femfib.network.dg import dg_element_3d
from femfib.network.fem import FEMNetwork, bulk_form, drag_form, viscous_form
from femfib.network.fem3d import FEMNetwork3D, elasticity_matrix
from femfib.reference.radial import gaussian_profile, radial_flow_3d
from femfib.scene import Network

MU, LAM, ZETA = 0.6, 0.4, 1.0
NET = Network(mu=MU, lam=LAM, zeta=ZETA)


def cube(n):
    return skfem.MeshTet.init_tensor(*[np.linspace(0.0, 1.0, n + 1)] * 3)


# ----------------------------------------------------------------------------- assembly


@pytest.mark.parametrize("elem", [skfem.ElementTetP2(), skfem.ElementTetP1()])
def test_elasticity_matrix_equals_the_weak_forms(elem):
    mesh = cube(2)
    sb = skfem.Basis(mesh, elem, intorder=4)
    vb = skfem.Basis(mesh, skfem.ElementVector(elem), intorder=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error", DeprecationWarning)  # no deprecated scikit-fem access (u.value)
        A = elasticity_matrix(sb, vb, MU, LAM, 1.3)
    B = sum(skfem.asm(f, vb) for f in (viscous_form(MU), bulk_form(MU, LAM), drag_form(1.3)))
    assert abs(A - B).max() < 1e-13 * abs(B).max()


def test_manufactured_body_force_matches_finite_differences():
    x = np.array([0.3, 0.7, 0.2])
    h = 1e-4
    ds = np.zeros(3)
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        ds += (M3.stress(*(x + e), MU, LAM)[:, j] - M3.stress(*(x - e), MU, LAM)[:, j]) / (2 * h)
    assert np.allclose(M3.body_force(MU, LAM, ZETA)(*x), ZETA * M3.velocity(*x) - ds, atol=1e-6)


def mms(levels, order=2, solver="direct"):
    hs, e0, e1 = [], [], []
    for n in levels:
        mesh = cube(n)
        net = FEMNetwork3D(mesh, NET, order=order, solver=solver)
        mh = skfem.Basis(mesh, dg_element_3d(1), intorder=4).project(lambda x: M3.myosin(x[0], x[1], x[2]))
        u = net.solve(net.myosin_load(mh) + net.load_from(M3.body_force(MU, LAM, ZETA), M3.traction(MU, LAM)))
        l2, h1 = net.errors(u, M3.velocity, M3.gradient)
        hs.append(1.0 / n)
        e0.append(l2)
        e1.append(h1)
    return np.polyfit(np.log(hs), np.log(e0), 1)[0], np.polyfit(np.log(hs), np.log(e1), 1)[0], e0[-1], e1[-1]


# measured (scikit-fem 12.0.2, unit cube, 6 n³ tetrahedra): P2 n = 2, 3, 4: L2 2.81, H1 1.83, finest
# 1.7e-3 / 5.3e-2; n = 4, 6, 8 (slow): 3.01 / 1.93, finest 2.1e-4 / 1.4e-2. P1 is pre-asymptotic:
# n = 4, 8: 1.66 / 0.99; n = 8, 12: 1.84 / 1.02, finest 1.3e-2 / 0.27.
def test_manufactured_solution_orders_p2():
    r0, r1, e0, e1 = mms((2, 3, 4))
    assert r0 > 2.7 and r1 > 1.7, (r0, r1, e0, e1)
    assert e0 < 2.0e-3 and e1 < 6.0e-2, (e0, e1)


@pytest.mark.slow
def test_manufactured_solution_orders_p2_fine():
    r0, r1, e0, e1 = mms((4, 6, 8), solver="amg-cg")
    assert r0 > 2.85 and r1 > 1.85, (r0, r1, e0, e1)
    assert e0 < 2.5e-4 and e1 < 1.6e-2, (e0, e1)


@pytest.mark.slow
def test_manufactured_solution_orders_p1():
    r0, r1, e0, e1 = mms((8, 12), order=1)
    assert r0 > 1.7 and r1 > 0.9, (r0, r1, e0, e1)
    assert e0 < 1.5e-2 and e1 < 0.3, (e0, e1)


# ----------------------------------------------------------------------------- interpolation


@pytest.fixture(scope="module")
def cube_net():
    return FEMNetwork3D(cube(3), NET, solver="direct")


def random_points(n, seed=0):
    return np.random.default_rng(seed).uniform(0.02, 0.98, (n, 3))


def test_interpolation_reproduces_quadratics(cube_net):
    f = lambda x, y, z: np.array([x * y - z**2, 1 + x + y * z, x**2 - 2 * y])
    u = cube_net.field_dofs(f)
    X = random_points(50)
    assert np.allclose(cube_net.sample(u, X), f(*X.T).T, atol=1e-12)
    P = cube_net.interpolation(X)
    assert P.shape == (150, cube_net.n_dofs)
    assert np.allclose(P.sum(axis=1), 1.0)  # partition of unity per component


def test_spread_is_adjoint_of_interpolation(cube_net):
    rng = np.random.default_rng(1)
    X = random_points(40, seed=2)
    F = rng.normal(size=(40, 3))
    u = rng.normal(size=cube_net.n_dofs)
    lhs = F.ravel() @ (cube_net.interpolation(X) @ u)
    rhs = cube_net.spread(X, F) @ u
    assert abs(lhs - rhs) < 1e-12 * (abs(lhs) + 1)
    # a point force F at X does work F·u(X) on every field u: the spread load of a single force
    # integrates a constant field to F
    b = cube_net.spread(X[:1], F[:1])
    for c in range(3):
        e = np.zeros(cube_net.n_dofs)
        e[cube_net.component_dofs[:, c]] = 1.0
        assert abs(b @ e - F[0, c]) < 1e-12


def test_outside_point_raises_with_index(cube_net):
    X = random_points(5)
    X[3] = (0.5, 0.5, 1.2)
    with pytest.raises(OutsideDomainError) as e:
        cube_net.interpolation(X)
    assert e.value.index == 3 and "point 3" in str(e.value)


def test_myosin_load_shapes_and_uniform_myosin_has_no_interior_load(cube_net):
    nt = cube_net.mesh.t.shape[1]
    b0 = cube_net.myosin_load(np.ones(nt))
    b1 = cube_net.myosin_load(np.ones(4 * nt))
    assert np.allclose(b0, b1)
    # −∫ div v = −∫_∂Ω v·n: only boundary dofs are loaded
    interior = np.setdiff1d(np.arange(cube_net.scalar_basis.N), cube_net.scalar_basis.get_dofs().flatten())
    assert np.abs(b0[cube_net.component_dofs[interior]]).max() < 1e-13
    with pytest.raises(ValueError, match="expected"):
        cube_net.myosin_load(np.ones(nt + 1))


# ----------------------------------------------------------------------------- friction, solvers


def test_basal_friction_acts_on_the_basal_face_only():
    mesh = box((0, 0, 0), (1.0, 0.8, 0.3), 0.25)
    k = 2.5
    net = FEMNetwork3D(mesh, NET, basal_friction=k, solver="direct")
    for c in range(3):
        e = np.zeros(net.n_dofs)
        e[net.component_dofs[:, c]] = 1.0  # rigid translation: no strain, only the drags
        assert abs(e @ net.operator @ e - (ZETA * 0.24 + k * 0.8)) < 1e-10
    rot = net.field_dofs(lambda x, y, z: np.array([-(y - 0.4), x - 0.5, 0 * z]))  # rigid rotation about z
    want = ZETA * (1.0 * 0.8 * 0.3) * (1.0 / 12 + 0.64 / 12) + k * 0.8 * (1.0 / 12 + 0.64 / 12)
    assert abs(rot @ net.operator @ rot - want) < 1e-10
    with pytest.raises(ValueError, match="basal"):
        FEMNetwork3D(ball((0, 0, 0), 1.0, 0.6), NET, basal_friction=1.0)
    with pytest.raises(ValueError, match="basal_friction"):
        FEMNetwork3D(mesh, NET, basal_friction=-1.0)


def test_amg_cg_agrees_with_direct():
    mesh = cube(3)
    d = FEMNetwork3D(mesh, NET, solver="direct")
    a = FEMNetwork3D(mesh, NET, solver="amg-cg")
    assert d.solver_used == "direct" and a.solver_used == "amg-cg"
    b = d.spread(np.array([[0.4, 0.5, 0.45]]), np.array([[1.0, -0.5, 0.3]])) + d.myosin_load(np.ones(mesh.t.shape[1]))
    ud, ua = d.solve(b), a.solve(b)
    assert np.linalg.norm(ua - ud) < 1e-8 * np.linalg.norm(ud)
    assert 0 < a.last_iterations < 100
    with pytest.raises(ValueError, match="solver"):
        FEMNetwork3D(mesh, NET, solver="lu")
    assert FEMNetwork3D(mesh, NET).solver_used == "direct"  # auto: small
    bare = FEMNetwork3D(mesh, NET, solver="none")
    assert abs(bare.operator - d.operator).max() == 0
    with pytest.raises(RuntimeError, match="solver='none'"):
        bare.solve(b)


# ----------------------------------------------------------------------------- ball: radial reference

R_BALL, W_SPOT = 0.5, 0.15


def ball_errors(h, refine_size=None):
    m, dm = gaussian_profile(W_SPOT)
    ref = radial_flow_3d(m, dm, R_BALL, MU, LAM, ZETA)
    refine = (
        dict(refine_near=[np.zeros((1, 3))], refine_size=refine_size, refine_distance=W_SPOT) if refine_size else {}
    )
    net = FEMNetwork3D(ball((0, 0, 0), R_BALL, h, **refine), NET)
    mh = skfem.Basis(net.mesh, dg_element_3d(1), intorder=4).project(lambda x: m(np.sqrt((x**2).sum(axis=0))))
    u = net.solve(net.myosin_load(mh))
    x, v = net.nodes, net.nodal_values(u)
    r = np.linalg.norm(x, axis=1)
    ok = r > 1e-9
    er = x[ok] / r[ok, None]
    ur = (er * v[ok]).sum(axis=1)
    ut = np.linalg.norm(v[ok] - ur[:, None] * er, axis=1)
    rr = np.minimum(r[ok], R_BALL)
    return {
        "profile": np.abs(ur - ref(rr)).max() / ref.max_speed,
        "tangential": ut.max() / ref.max_speed,
        "max_speed": abs(net.max_speed(u) / ref.max_speed - 1),
        "inward": bool(np.all(ur[r[ok] > 0.03] < 0)),
        "n_dofs": net.n_dofs,
    }


# measured (profile = max over P2 nodes of |u_r − u_ref| / max u_ref; tangential = max |u_t| / max u_ref):
#   h = 0.15:              4308 dofs, profile 7.8e-2, tangential 2.9e-2, max speed 7.6e-2
#   h = 0.15, 0.05 near 0: 13035 dofs, profile 1.6e-2, tangential 7.2e-3, max speed 7.0e-3
#   h = 0.12, 0.035:       26217 dofs, profile 1.1e-2, tangential 4.4e-3, max speed 3.2e-3
def test_ball_centred_spot_matches_radial_reference_coarse():
    e = ball_errors(0.15)
    assert e["inward"]
    assert e["profile"] < 0.1 and e["tangential"] < 0.04 and e["max_speed"] < 0.1, e


@pytest.mark.slow
def test_ball_centred_spot_matches_radial_reference_fine():
    e1, e2 = ball_errors(0.15, 0.05), ball_errors(0.12, 0.035)
    assert e2["profile"] < e1["profile"] < 0.02, (e1, e2)
    assert e2["tangential"] < 0.006 and e2["max_speed"] < 0.005, e2


# ----------------------------------------------------------------------------- slab: plane strain


def slab_vs_plane_strain(h):
    """A z-invariant spot in the slab [0,1]² × [0,0.2] with u_z = 0 on basal and apical faces (no
    shear traction there: natural) against the 2D FEM network on the unit square (plane strain)."""
    spot = lambda x, y: np.exp(-((x - 0.45) ** 2 + (y - 0.55) ** 2) / 0.2**2)
    mesh = box((0, 0, 0), (1.0, 1.0, 0.2), h)
    net = FEMNetwork3D(mesh, NET, solver="direct")
    mh = skfem.Basis(net.mesh, dg_element_3d(1), intorder=4).project(lambda x: spot(x[0], x[1]))
    b = net.myosin_load(mh)
    faces = np.concatenate([net.mesh.boundaries["basal"], net.mesh.boundaries["apical"]])
    sd = np.unique(net.scalar_basis.get_dofs(faces).flatten())
    u = skfem.solve(*skfem.condense(net.operator, b, D=net.component_dofs[sd, 2]))

    from femfib.geometry.mesh import build_mesh
    from femfib.scene import Domain

    net2 = FEMNetwork(build_mesh(Domain(shape="rectangle"), 1 / 48).to_skfem(), NET)
    m2 = skfem.Basis(net2.mesh, skfem.ElementTriDG(skfem.ElementTriP1()), intorder=4).project(
        lambda x: spot(x[0], x[1])
    )
    u2 = net2.solve(net2.myosin_load(m2))
    X = np.random.default_rng(3).uniform(0.05, 0.95, (200, 2))
    ref = net2.sample(u2, X)
    scale = np.abs(ref).max()
    out = {}
    for z in (0.0, 0.1, 0.2):
        v = net.sample(u, np.c_[X, np.full(len(X), z)])
        out[z] = (np.abs(v[:, :2] - ref).max() / scale, np.abs(v[:, 2]).max() / scale)
    return out


# measured (in-plane = max |u_xy − u_2D| / max |u_2D| over 200 points; u_z the same for |u_z|; the
# 2D reference is P2 at h = 1/48): the unstructured box mesh is not z-symmetric, so the interior
# u_z and the mid-plane difference are discretisation errors that vanish with h:
#   h = 0.2:  in-plane 2.2e-2 (z = 0), 1.6e-2 (z = 0.1), 2.0e-2 (z = 0.2); u_z(z = 0.1) 8.4e-4
#   h = 0.1:  4.0e-3, 8.1e-3, 2.3e-3; u_z 4.6e-4
#   h = 0.07: 1.1e-3, 2.0e-3, 1.1e-3; u_z 1.3e-4
# u_z on the basal and apical faces is zero to round-off (imposed).
def test_slab_reproduces_plane_strain():
    res = slab_vs_plane_strain(0.1)
    for z, (d_inplane, uz) in res.items():
        assert d_inplane < 1.2e-2, (z, d_inplane)
        assert uz < (1e-12 if z in (0.0, 0.2) else 1e-3), (z, uz)


@pytest.mark.slow
def test_slab_reproduces_plane_strain_fine():
    coarse, fine = slab_vs_plane_strain(0.1), slab_vs_plane_strain(0.07)
    for z in fine:
        assert fine[z][0] < min(3e-3, coarse[z][0]), (z, coarse[z], fine[z])
    assert fine[0.1][1] < 0.5 * coarse[0.1][1]
