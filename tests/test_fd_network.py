"""The finite-difference reference solver: convergence, structure, symmetry, spreading."""

import manufactured as ms
import numpy as np
import pytest

import femfib
from femfib.network import OutsideDomainError
from femfib.network.fd import FDNetwork, StaggeredGrid, peskin_phi, peskin_weights
from femfib.scene import Network, Spot


def _mms_errors(N, mu=0.3, lam=0.4, zeta=1.0):
    g = StaggeredGrid((0, 0), (1, 1), N)
    net = FDNetwork(g, Network(mu, lam, zeta))
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    fx = ms.body_force(xu, yu, mu, lam, zeta)[0]
    fy = ms.body_force(xv, yv, mu, lam, zeta)[1]
    load = g.face_weights() * g.join(fx, fy) + net.myosin_load(ms.myosin(xc, yc, mu, lam))
    u, v = g.split(net.solve(load))
    eu, ev = u - ms.velocity(xu, yu)[0], v - ms.velocity(xv, yv)[1]
    emax = max(np.abs(eu).max(), np.abs(ev).max())
    el2 = np.sqrt(((eu**2).sum() + (ev**2).sum()) * g.hx * g.hy)
    return emax, el2


def test_manufactured_solution_converges_at_second_order():
    Ns = [16, 32, 64]
    errs = np.array([_mms_errors(N) for N in Ns])
    h = 1.0 / np.array(Ns)
    for col, finest_bound in ((0, 1e-3), (1, 4e-4)):  # max norm (edges and corners included), L2
        order = np.polyfit(np.log(h), np.log(errs[:, col]), 1)[0]
        assert order > 1.9, order
        assert errs[-1, col] < finest_bound, errs[-1, col]


def test_manufactured_solution_at_lambda_equal_two_thirds_mu():
    e32, _ = _mms_errors(32, mu=0.06, lam=0.04)
    e64, _ = _mms_errors(64, mu=0.06, lam=0.04)
    assert np.log2(e32 / e64) > 1.8


def test_operator_is_symmetric_positive_definite():
    g = StaggeredGrid((0, 0), (1, 0.75), 12)
    A = FDNetwork(g, Network(0.6, 0.0, 1.0)).operator.toarray()
    assert np.abs(A - A.T).max() < 1e-12 * np.abs(A).max()
    assert np.linalg.eigvalsh(A).min() > 0


def _centered_flow(N, mu, lam=None):
    g = StaggeredGrid((0, 0), (1, 1), N)
    net = FDNetwork(g, Network(mu, 2 * mu / 3 if lam is None else lam, 1.0))
    xc, yc = np.meshgrid(*g.cell_centres(), indexing="ij")
    m = Spot(center=(0.5, 0.5), width=0.1)(xc, yc)
    return g, net, net.solve(net.myosin_load(m))


def test_centered_spot_flow_is_symmetric_and_centripetal():
    g, net, w = _centered_flow(32, 0.06)
    u, v = g.split(w)
    assert np.abs(u + u[::-1, :]).max() < 1e-12 * np.abs(u).max()  # u(x) = −u(1 − x)
    assert np.abs(u - u[:, ::-1]).max() < 1e-12 * np.abs(u).max()  # mirror in y
    assert np.abs(u - v.T).max() < 1e-12 * np.abs(u).max()  # diagonal symmetry
    xu, _ = g.u_faces()
    mid = u[:, g.Ny // 2]
    assert np.all(mid[xu > 0.55] < 0) and np.all(mid[xu < 0.45] > 0)  # toward the spot


@pytest.mark.parametrize("mu", [0.006, 0.06, 0.6])
def test_centered_spot_speed_is_resolved_at_128(mu):
    _, net128, w128 = _centered_flow(128, mu)
    _, net256, w256 = _centered_flow(256, mu)
    s128, s256 = net128.max_speed(w128), net256.max_speed(w256)
    assert abs(s128 - s256) / s256 < 0.005


def test_peskin_kernel_moments():
    r = np.linspace(-3, 3, 6001)
    for shift in (0.0, 0.3, 0.77):
        k = np.arange(-3, 4) + shift
        assert abs(peskin_phi(k).sum() - 1) < 1e-12
        assert abs((k * peskin_phi(k)).sum()) < 1e-12
        assert abs((peskin_phi(k) ** 2).sum() - 3 / 8) < 1e-12
    assert peskin_phi(r[np.abs(r) >= 2]).max() == 0


def test_peskin_weights_are_the_kernel_at_the_four_nearest_indices():
    s = np.concatenate([np.random.default_rng(3).uniform(-5, 140, 500), [0.0, 1.0, 2.5, 7.999999999, 3.0]])
    first, w = peskin_weights(s)
    i = first[:, None] + np.arange(4)
    assert np.array_equal(first, np.floor(s).astype(int) - 1)
    assert np.max(np.abs(w - peskin_phi(s[:, None] - i))) < 1e-15
    assert np.max(np.abs(w.sum(axis=1) - 1)) < 1e-14
    assert np.max(np.abs((w * (s[:, None] - i)).sum(axis=1))) < 1e-12


def test_spreading_is_the_adjoint_of_interpolation():
    g = StaggeredGrid((0, 0), (1, 1), 32)
    net = FDNetwork(g, Network(0.6, 0.4, 1.0))
    rng = np.random.default_rng(1)
    X = rng.uniform(0.02, 0.98, size=(40, 2))
    P = net.interpolation(X)
    u = rng.normal(size=net.n_dofs)
    F = rng.normal(size=(40, 2))
    assert abs(F.ravel() @ (P @ u) - (P.T @ F.ravel()) @ u) < 1e-12 * np.abs(F).sum() * np.abs(u).max()


def test_interpolation_reproduces_linear_fields_in_the_interior():
    g = StaggeredGrid((0, 0), (1, 1), 32)
    net = FDNetwork(g, Network(0.6, 0.4, 1.0))
    xu, yu = np.meshgrid(*g.u_faces(), indexing="ij")
    xv, yv = np.meshgrid(*g.v_faces(), indexing="ij")
    w = g.join(1 + 2 * xu - yu, 3 - xv + 0.5 * yv)
    X = np.random.default_rng(2).uniform(0.15, 0.85, size=(30, 2))
    U = (net.interpolation(X) @ w).reshape(-1, 2)
    assert np.allclose(U[:, 0], 1 + 2 * X[:, 0] - X[:, 1], atol=1e-12)
    assert np.allclose(U[:, 1], 3 - X[:, 0] + 0.5 * X[:, 1], atol=1e-12)


def test_point_outside_the_grid_is_refused():
    g = StaggeredGrid((0, 0), (1, 1), 16)
    net = FDNetwork(g, Network(0.6, 0.4, 1.0))
    with pytest.raises(OutsideDomainError) as e:
        net.interpolation(np.array([[0.5, 0.5], [1.2, 0.5]]))
    assert e.value.index == 1


def test_velocity_at_nodes_is_the_bilinear_sample_at_the_nodes():
    """The output frames' node velocities (done by slicing) are the bilinear interpolation of
    each component (sample), on a non-square grid with unequal spacings."""
    s = femfib.load_scene(
        {
            "network": {"mu": 0.6, "lam": 0.4},
            "domain": {"shape": "rectangle", "size": [1.3, 0.9]},
            "fiber": [{"points": [[0.2, 0.5], [0.8, 0.5]], "n_points": 30}],
            "solver": {"method": "fd", "grid": 37},
        }
    )
    net = femfib.build_model(s).network
    w = np.random.default_rng(0).standard_normal(net.n_dofs)
    x, y = net.grid.nodes()
    X, Y = np.meshgrid(x, y, indexing="ij")
    ref = net.sample(w, np.column_stack([X.ravel(), Y.ravel()])).reshape(len(x), len(y), 2)
    assert np.abs(net.velocity_at_nodes(w) - ref).max() < 1e-12 * np.abs(ref).max()


def _rectangle_grid_and_point_sets(seed):
    """An FD network on a non-square grid, its velocity unknowns' positions, and ten random sets of
    points (some outside the grid) each with a distance d of a fraction to many spacings."""
    s = femfib.load_scene(
        {
            "network": {"mu": 0.6, "lam": 0.4},
            "domain": {"shape": "rectangle", "size": [1.3, 0.9]},
            "fiber": [{"points": [[0.2, 0.5], [0.8, 0.5]], "n_points": 30}],
            "solver": {"method": "fd", "grid": 37},
        }
    )
    net = femfib.build_model(s).network
    xy, _ = net.node_speeds(np.zeros(net.n_dofs))
    rng = np.random.default_rng(seed)
    sets = []
    for _ in range(10):
        pts = rng.uniform([-0.1, -0.1], [1.4, 1.0], size=(int(rng.integers(1, 40)), 2))
        sets.append((pts, float(rng.uniform(0.3, 5.0)) * net.spacing))
    return net, xy, rng, sets


def test_near_mask_is_the_set_within_d_of_the_points():
    """The network-speed series' exclusion zone by index arithmetic equals the brute-force set of
    velocity unknowns within d of the points (a non-square grid, points outside it included)."""
    net, xy, _, sets = _rectangle_grid_and_point_sets(3)
    for pts, d in sets:
        brute = (((xy[:, None, :] - pts[None, :, :]) ** 2).sum(-1) <= d * d).any(axis=1)
        mask = net.near_mask(pts, d)
        assert brute.any() and (mask == brute).all()


def test_fd_network_speed_by_the_fastest_unknowns_equals_the_masked_maximum():
    """On FD, network_speed tests only the fastest unknowns' distance (the grid's ``near``); that
    answers as ``near_mask`` does for every unknown, so the series value is the masked maximum
    exactly (a non-square grid, points outside it, distances of a fraction to many spacings)."""
    from femfib.stepping.diagnostics import fastest_where

    net, xy, rng, sets = _rectangle_grid_and_point_sets(5)
    for pts, d in sets:
        mask = net.near_mask(pts, d)
        idx = rng.permutation(len(xy))[:500]
        assert (net.near(pts, d, idx) == mask[idx]).all()
        speed = rng.random(len(xy))
        speed[mask] += 1.0  # the fastest unknowns near the points
        ref = float(speed[~mask].max()) if (~mask).any() else np.nan
        got = fastest_where(speed, lambda top: ~net.near(pts, d, top))
        assert (np.isnan(ref) and np.isnan(got)) or got == ref
