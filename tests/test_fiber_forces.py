"""Discrete fiber forces and fiber state (femfib.fibers): fast unit tests."""

from __future__ import annotations

import numpy as np
import pytest

from femfib.fibers import forces as ff
from femfib.fibers import state as fs
from femfib.scene import Adhesion, Fiber


def _fiber(n=12, closed=False, seed=0, noise=0.02):
    """A perturbed open arc or closed circle of n nodes, with uniform rest spacing near the current one."""
    rng = np.random.default_rng(seed)
    if closed:
        t = np.linspace(0, 2 * np.pi, n, endpoint=False)
        X = np.column_stack([0.5 + 0.3 * np.cos(t), 0.5 + 0.2 * np.sin(t)])
        dq = np.full(n, 2 * np.pi * 0.25 / n)
    else:
        s = np.linspace(0, 1, n)
        X = np.column_stack([0.1 + 0.8 * s, 0.3 + 0.1 * np.sin(3 * s)])
        dq = np.full(n - 1, 0.8 / (n - 1))
    return X + noise * rng.standard_normal(X.shape), dq


def _grad(E, X, h=1e-6):
    """Central finite-difference gradient of E at X, shape of X."""
    g = np.zeros_like(X)
    for idx in np.ndindex(X.shape):
        Xp, Xm = X.copy(), X.copy()
        Xp[idx] += h
        Xm[idx] -= h
        g[idx] = (E(Xp) - E(Xm)) / (2 * h)
    return g


def _torque(X, F):
    return float(np.sum(X[:, 0] * F[:, 1] - X[:, 1] * F[:, 0]))


# ----------------------------------------------------------------------------- conservative forces


@pytest.mark.parametrize("closed", [False, True])
def test_elastic_force_is_minus_energy_gradient_nonuniform_dq(closed):
    X, dq = _fiber(10, closed, seed=1)
    dq = dq * np.random.default_rng(2).uniform(0.7, 1.3, dq.shape)  # non-uniform rest spacings
    F = ff.elastic_force(X, dq, 2.0, closed)
    g = _grad(lambda Y: ff.elastic_energy(Y, dq, 2.0, closed), X)
    np.testing.assert_allclose(F, -g, atol=1e-7, rtol=1e-6)


@pytest.mark.parametrize("closed", [False, True])
def test_bending_force_is_minus_energy_gradient(closed):
    X, dq = _fiber(9, closed, seed=3, noise=0.05)
    F = ff.bending_force(X, dq, 0.3, closed)
    g = _grad(lambda Y: ff.bending_energy(Y, dq, 0.3, closed), X)
    np.testing.assert_allclose(F, -g, atol=1e-6 * np.abs(F).max(), rtol=1e-6)


def test_bending_matches_paper_formula_at_interior():
    X, dq = _fiber(8, False, seed=4, noise=0.05)
    h, KB = dq[0], 0.7
    C = np.zeros_like(X)
    C[1:-1] = (X[2:] - 2 * X[1:-1] + X[:-2]) / h**2
    Cp = np.vstack([np.zeros((1, 2)), C, np.zeros((1, 2))])  # C outside the fiber = 0
    expected = -KB * (Cp[:-2] - 2 * Cp[1:-1] + Cp[2:]) / h
    np.testing.assert_allclose(ff.bending_force(X, dq, KB), expected, rtol=1e-10, atol=1e-8)


@pytest.mark.parametrize("closed", [False, True])
def test_bending_with_unequal_spacings_or_per_segment_KB_is_minus_energy_gradient(closed):
    """Unequal rest spacings (turnover) and K_B per segment: still F^b = −∂E_b/∂X; equal values
    per segment give the number's own matrix, bit for bit."""
    X, dq = _fiber(9, closed, seed=3, noise=0.05)
    rng = np.random.default_rng(8)
    dq = dq * rng.uniform(0.7, 1.3, dq.shape)
    KB = rng.uniform(0.1, 0.5, dq.shape)
    F = ff.bending_force(X, dq, KB, closed)
    g = _grad(lambda Y: ff.bending_energy(Y, dq, KB, closed), X)
    np.testing.assert_allclose(F, -g, atol=1e-6, rtol=1e-6)
    _, dq0 = _fiber(9, closed)
    same = ff.bending_stiffness(9, dq0, np.full(dq0.shape, 0.3), closed)
    assert (same != ff.bending_stiffness(9, dq0, 0.3, closed)).nnz == 0


def test_bending_energy_of_an_unevenly_spaced_arc_is_the_curvature_integral():
    """Nodes on a circle of radius R at uneven angles, at rest (Δq = the chords): the discrete
    curvature |C_k| → 1/R, so E_b → Σ_k K_B,k h_k / (2R²), second order in the spacing; K_B per
    segment weighs node k by the mean of its two segments'."""
    R, n = 0.4, 80
    theta = np.linspace(0.0, 1.5, n) + 0.004 * np.sin(np.arange(n) * 1.7)
    X = R * np.column_stack([np.cos(theta), np.sin(theta)])
    dq = np.linalg.norm(np.diff(X, axis=0), axis=1)
    KB = np.where(np.arange(n - 1) % 2 == 0, 1.0, 3.0)
    h = 0.5 * (dq[:-1] + dq[1:])
    exact = np.sum(0.5 * (KB[:-1] + KB[1:]) * h) / (2 * R**2)
    assert ff.bending_energy(X, dq, KB) == pytest.approx(exact, rel=2e-4)
    assert ff.bending_energy(X, dq, 2.0) == pytest.approx(2.0 * h.sum() / (2 * R**2), rel=2e-4)


@pytest.mark.parametrize("closed", [False, True])
@pytest.mark.parametrize("along", [False, True])
def test_adhesion_force_is_minus_energy_gradient(closed, along):
    X, dq = _fiber(7, closed, seed=5)
    dq = dq * np.random.default_rng(6).uniform(0.8, 1.2, dq.shape)
    nodes = (0, 3, 6)
    Z = X[list(nodes)] + 0.05
    d = dq if along else None
    F = ff.adhesion_force(X, nodes, Z, 50.0, d, closed)
    g = _grad(lambda Y: ff.adhesion_energy(Y, nodes, Z, 50.0, d, closed), X)
    np.testing.assert_allclose(F, -g, atol=1e-6, rtol=1e-6)
    # the paper's formula at node 3: −k (X − Z), divided by the mean adjacent spacing along the length
    scale = 1 / (0.5 * (dq[2] + dq[3])) if along else 1.0
    np.testing.assert_allclose(F[3], -50.0 * scale * (X[3] - Z[1]))
    assert np.all(F[[1, 2, 4, 5]] == 0)


@pytest.mark.parametrize("closed", [False, True])
def test_myosin_stall_force_is_minus_gradient_of_Fs_times_length(closed):
    X, _ = _fiber(8, closed, seed=7)
    F = ff.myosin_stall_force(X, 0.5, closed)
    g = _grad(lambda Y: ff.myosin_stall_energy(Y, 0.5, closed), X)
    np.testing.assert_allclose(F, -g, atol=1e-7)


# ----------------------------------------------------------------------------- balance


@pytest.mark.parametrize("closed", [False, True])
def test_free_fiber_forces_sum_to_zero_with_zero_torque(closed):
    X, dq = _fiber(11, closed, seed=8, noise=0.05)
    U = np.random.default_rng(9).standard_normal(X.shape)
    dq_nu = dq * np.random.default_rng(10).uniform(0.8, 1.2, dq.shape)
    parts = {
        "elastic": ff.elastic_force(X, dq_nu, 3.0, closed),
        "bending": ff.bending_force(X, dq, 0.2, closed),
        "stall": ff.myosin_stall_force(X, 0.5, closed),
        "viscous": ff.viscous_force(X, U, dq_nu, 0.1, closed),
        "myosin_velocity": ff.myosin_velocity_force(X, U, dq_nu, 0.5, 15.0, closed),
    }
    for name, F in parts.items():
        scale = np.abs(F).max()
        assert scale > 0, name
        np.testing.assert_allclose(F.sum(axis=0), 0, atol=1e-10 * scale, err_msg=name)
        assert abs(_torque(X, F)) < 1e-10 * scale, name


def test_straight_uniform_fiber_has_no_bending_force():
    X = np.column_stack([np.linspace(0.1, 0.9, 20), np.linspace(0.2, 0.5, 20)])
    dq = np.full(19, 0.05)
    np.testing.assert_allclose(ff.bending_force(X, dq, 1.0), 0, atol=1e-9)
    t = np.linspace(0, 2 * np.pi, 16, endpoint=False)  # a closed circle bends, uniformly inward
    C = np.column_stack([np.cos(t), np.sin(t)])
    Fb = ff.bending_force(C, np.full(16, 0.4), 1.0, True)
    radial = np.sum(Fb * C, axis=1)
    np.testing.assert_allclose(radial, radial[0], rtol=1e-9)
    np.testing.assert_allclose(Fb - radial[:, None] * C, 0, atol=1e-9)


@pytest.mark.parametrize("closed", [False, True])
def test_fiber_at_rest_length_has_no_elastic_force(closed):
    X, _ = _fiber(10, closed, seed=11, noise=0.03)
    dq = fs.segment_lengths(X, closed)  # non-uniform, exactly the current lengths
    np.testing.assert_allclose(ff.elastic_force(X, dq, 5.0, closed), 0, atol=1e-12)
    T, tau = ff.tension(X, dq * 0.5, 5.0, closed)
    np.testing.assert_allclose(T, 5.0)
    np.testing.assert_allclose(np.linalg.norm(tau, axis=1), 1)


def test_contractile_fiber_pulls_ends_inward():
    X = np.column_stack([np.linspace(0, 1, 5), np.zeros(5)])
    F = ff.myosin_stall_force(X, 0.5)
    np.testing.assert_allclose(F[0], [0.5, 0])
    np.testing.assert_allclose(F[-1], [-0.5, 0])
    np.testing.assert_allclose(F[1:-1], 0, atol=1e-15)


# ----------------------------------------------------------------------------- dashpot


@pytest.mark.parametrize("closed", [False, True])
def test_dashpot_matrix_symmetric_psd_and_matches_paper_formulas(closed):
    X, dq = _fiber(9, closed, seed=12, noise=0.05)
    dq = dq * np.random.default_rng(13).uniform(0.8, 1.2, dq.shape)
    xi, Fs, v0 = 0.018, 0.5, 15.0
    C = ff.dashpot_matrix(X, dq, xi, Fs, v0, closed)
    assert C.shape == (2 * X.shape[0],) * 2
    Cd = C.toarray()
    np.testing.assert_allclose(Cd, Cd.T, atol=1e-14)
    ev = np.linalg.eigvalsh(Cd)
    assert ev.min() > -1e-12 * ev.max()
    # rank = number of elements (each resists only its own stretching rate)
    assert np.sum(ev > 1e-10 * ev.max()) == dq.size
    # rigid motions (translations, rotation about the origin) are in the kernel
    for R in (
        np.tile([1.0, 0.0], (X.shape[0], 1)),
        np.tile([0.0, 1.0], (X.shape[0], 1)),
        np.column_stack([-X[:, 1], X[:, 0]]),
    ):
        np.testing.assert_allclose(C @ R.ravel(), 0, atol=1e-12 * ev.max())
    U = np.random.default_rng(14).standard_normal(X.shape)
    Fvel = ff.viscous_force(X, U, dq, xi, closed) + ff.myosin_velocity_force(X, U, dq, Fs, v0, closed)
    np.testing.assert_allclose(Fvel.ravel(), -C @ U.ravel(), atol=1e-13)
    # the paper's per-element formula at an interior node k
    k = 4
    t1 = (X[k + 1] - X[k]) / np.linalg.norm(X[k + 1] - X[k])
    t0 = (X[k] - X[k - 1]) / np.linalg.norm(X[k] - X[k - 1])
    c1, c0 = (xi + Fs / v0) / dq[k], (xi + Fs / v0) / dq[k - 1]
    Fk = c1 * np.dot(U[k + 1] - U[k], t1) * t1 - c0 * np.dot(U[k] - U[k - 1], t0) * t0
    np.testing.assert_allclose(Fvel[k], Fk, atol=1e-13)
    # myosin_force = stall part + velocity part
    np.testing.assert_allclose(
        ff.myosin_force(X, U, dq, Fs, v0, closed),
        ff.myosin_stall_force(X, Fs, closed) + ff.myosin_velocity_force(X, U, dq, Fs, v0, closed),
    )


def test_dashpot_of_state_and_velocity_dependence():
    s = fs.initial_state(Fiber(n_points=8, xi=0.0, Fs=0.0))
    assert not ff.velocity_dependent(s)
    np.testing.assert_array_equal(ff.velocity_forces(s, np.ones((8, 2))), 0)
    assert ff.dashpot_coefficient(0.0, 0.5, float("inf")) == 0.0  # v0 = ∞: no force-velocity term
    s = fs.initial_state(Fiber(n_points=8, xi=0.1, Fs=0.5, v0=15.0))
    assert ff.velocity_dependent(s)
    U = np.random.default_rng(0).standard_normal((8, 2))
    np.testing.assert_allclose(
        ff.velocity_forces(s, U),
        ff.viscous_force(s.X, U, s.dq, 0.1) + ff.myosin_velocity_force(s.X, U, s.dq, 0.5, 15.0),
    )


# ----------------------------------------------------------------------------- Jacobian


@pytest.mark.parametrize("closed,along", [(False, False), (False, True), (True, False)])
def test_position_force_jacobian_matches_finite_differences(closed, along):
    pts = ((0.2, 0.2), (0.5, 0.35), (0.8, 0.25)) if not closed else ((0.2, 0.2), (0.8, 0.2), (0.6, 0.7))
    fib = Fiber(
        points=pts,
        n_points=9,
        rest_length=0.5,
        KE=2.0,
        KB=0.01,
        Fs=0.5,
        xi=0.1,
        closed=closed,
        adhesion=Adhesion(k=30.0, nodes="all" if along else (0, 4)),
    )
    s = fs.initial_state(fib)
    X = s.X + 0.02 * np.random.default_rng(15).standard_normal(s.X.shape)
    s = fs.with_positions(s, X)
    J = ff.position_force_jacobian(s)
    assert J.shape == (18, 18)
    h = 1e-6
    Jfd = np.zeros((18, 18))
    for c in range(18):
        e = np.zeros(18)
        e[c] = h
        Fp = ff.position_forces(fs.with_positions(s, (X.ravel() + e).reshape(X.shape)))
        Fm = ff.position_forces(fs.with_positions(s, (X.ravel() - e).reshape(X.shape)))
        Jfd[:, c] = (Fp - Fm).ravel() / (2 * h)
    Jd = J.toarray()
    np.testing.assert_allclose(Jd, Jfd, atol=1e-5 * np.abs(Jd).max())
    np.testing.assert_allclose(Jd, Jd.T, atol=1e-10 * np.abs(Jd).max())  # conservative: −Hessian
    # and position_forces is −∇ position_energy
    g = _grad(lambda Y: ff.position_energy(fs.with_positions(s, Y)), X)
    np.testing.assert_allclose(ff.position_forces(s), -g, atol=1e-5)


# ----------------------------------------------------------------------------- state


def test_initial_state_resamples_equal_spacing_and_length():
    fib = Fiber(points=((0.0, 0.0), (0.3, 0.0), (0.9, 0.0)), n_points=7)
    s = fs.initial_state(fib)
    assert s.X.shape == (7, 2) and s.dq.shape == (6,)
    np.testing.assert_allclose(fs.segment_lengths(s.X), 0.15)
    np.testing.assert_allclose(fs.length(s), 0.9)
    np.testing.assert_allclose(s.dq, 0.15)
    assert s.adhesion_nodes == () and s.Z.shape == (0, 2)
    # a bent polyline: nodes equally spaced in arc length along it
    s = fs.initial_state(
        Fiber(points=((0, 0), (1, 0), (1, 1)), n_points=5, rest_length=1.5, adhesion=Adhesion(k=10.0, nodes="ends"))
    )
    np.testing.assert_allclose(s.X, [[0, 0], [0.5, 0], [1, 0], [1, 0.5], [1, 1]], atol=1e-15)
    np.testing.assert_allclose(s.dq, 1.5 / 4)
    assert s.adhesion_nodes == (0, 4) and not s.adhesion_along_length
    np.testing.assert_allclose(s.Z, [[0, 0], [1, 1]])
    # closed square: N nodes, N spacings of rest_length/N
    s = fs.initial_state(
        Fiber(points=((0, 0), (1, 0), (1, 1), (0, 1)), n_points=8, closed=True, adhesion=Adhesion(nodes="all"))
    )
    assert s.closed and s.dq.shape == (8,)
    np.testing.assert_allclose(fs.segment_lengths(s.X, True), 0.5)
    np.testing.assert_allclose(fs.length(s), 4.0)
    np.testing.assert_allclose(s.dq, 0.5)
    assert s.adhesion_along_length and s.adhesion_nodes == tuple(range(8))
    np.testing.assert_allclose(ff.position_forces(s), 0, atol=1e-12)  # at rest, at the targets


def test_with_positions_copies_and_checks_shape():
    s = fs.initial_state(Fiber(n_points=5))
    X = s.X * 2
    s2 = fs.with_positions(s, X)
    np.testing.assert_allclose(s2.X, s.X * 2)
    X[0, 0] = 99.0  # the new state holds its own copy of the positions
    assert s2.X[0, 0] != 99.0
    # the rest is shared, which is safe because it is read-only
    assert np.array_equal(s2.dq, s.dq) and s2.name == s.name and not s2.dq.flags.writeable
    assert not s2.X.flags.writeable
    with pytest.raises(ValueError):
        fs.with_positions(s, np.zeros((4, 2)))
    with pytest.raises(ValueError):
        s.X[0, 0] = 1.0  # read-only


def test_ablate_open_fiber():
    fib = Fiber(
        name="left", points=((0, 0), (1, 0)), n_points=10, rest_length=0.9, adhesion=Adhesion(k=5.0, nodes=(0, 2, 7, 9))
    )
    s = fs.initial_state(fib)
    dq = np.linspace(0.05, 0.15, 9)
    s = fs.FiberState(
        name=s.name, X=s.X, dq=dq, params=s.params, adhesion_nodes=s.adhesion_nodes, Z=s.Z, adhesion_k=s.adhesion_k
    )
    p0, p1 = fs.ablate(s, 3)
    assert (p0.name, p1.name) == ("left.0", "left.1")
    assert (p0.n, p1.n) == (4, 6)
    np.testing.assert_allclose(p0.X, s.X[:4])
    np.testing.assert_allclose(p1.X, s.X[4:])
    np.testing.assert_allclose(p0.dq, dq[:3])
    np.testing.assert_allclose(p1.dq, dq[4:])
    assert p0.adhesion_nodes == (0, 2) and p1.adhesion_nodes == (3, 5)
    np.testing.assert_allclose(p0.Z, s.Z[:2])
    np.testing.assert_allclose(p1.Z, s.Z[2:])
    assert p0.adhesion_k == 5.0 and p0.params.name == "left.0" and not p0.closed
    # a one-node piece at the end is allowed
    q0, q1 = fs.ablate(s, 8)
    assert (q0.n, q1.n) == (9, 1) and q1.dq.shape == (0,) and q1.adhesion_nodes == (0,)
    np.testing.assert_allclose(ff.position_forces(q1), 0)
    with pytest.raises(ValueError):
        fs.ablate(s, 9)


def test_ablate_closed_fiber_opens_it():
    fib = Fiber(
        name="ring",
        points=((0, 0), (1, 0), (1, 1), (0, 1)),
        n_points=8,
        closed=True,
        adhesion=Adhesion(k=5.0, nodes=(1, 5, 6)),
    )
    s = fs.initial_state(fib)
    dq = np.arange(1, 9) * 0.1
    s = dataclasses_replace(s, dq=dq)
    (p,) = fs.ablate(s, 5)
    assert p.name == "ring.0" and not p.closed and p.n == 8 and p.dq.shape == (7,)
    np.testing.assert_allclose(p.X, s.X[[6, 7, 0, 1, 2, 3, 4, 5]])
    np.testing.assert_allclose(p.dq, dq[[6, 7, 0, 1, 2, 3, 4]])  # segment 5 (nodes 5-6) is cut
    assert p.adhesion_nodes == (3, 7, 0)
    np.testing.assert_allclose(p.Z, s.Z)
    (p,) = fs.ablate(s, 7)  # cutting the closing segment keeps the node order
    np.testing.assert_allclose(p.X, s.X)
    np.testing.assert_allclose(p.dq, dq[:7])


def test_ablate_with_remove_takes_nodes_out_of_the_cut():
    fib = Fiber(
        name="left", points=((0, 0), (1, 0)), n_points=10, rest_length=0.9, adhesion=Adhesion(k=5.0, nodes=(0, 4, 5, 9))
    )
    s = fs.initial_state(fib)
    dq = np.linspace(0.05, 0.15, 9)
    s = dataclasses_replace(s, dq=dq)
    p0, p1 = fs.ablate(s, 3, remove=2)  # nodes 4 and 5 go: a gap of three segments, 3 -> 6
    assert (p0.n, p1.n) == (4, 4)
    np.testing.assert_allclose(p0.X, s.X[:4])
    np.testing.assert_allclose(p1.X, s.X[6:])
    np.testing.assert_allclose(p0.dq, dq[:3])
    np.testing.assert_allclose(p1.dq, dq[6:])
    assert p0.adhesion_nodes == (0,) and p1.adhesion_nodes == (3,)  # the removed nodes' adhesions go
    np.testing.assert_allclose(p1.Z, s.Z[3:])
    assert [q.n for q in fs.ablate(s, 3, remove=0)] == [4, 6]  # remove = 0: the plain cut
    assert [q.n for q in fs.ablate(s, 0, remove=8)] == [1, 1]
    for a, r in ((1, 8), (3, -1)):
        with pytest.raises(ValueError):
            fs.ablate(s, a, remove=r)
    ring = fs.initial_state(
        Fiber(
            name="ring",
            points=((0, 0), (1, 0), (1, 1), (0, 1)),
            n_points=8,
            closed=True,
            adhesion=Adhesion(k=5.0, nodes=(1, 6)),
        )
    )
    ring = dataclasses_replace(ring, dq=np.arange(1, 9) * 0.1)
    (p,) = fs.ablate(ring, 5, remove=2)  # nodes 6 and 7 go; the piece runs 0, 1, ..., 5
    assert p.n == 6 and not p.closed
    np.testing.assert_allclose(p.X, ring.X[:6])
    np.testing.assert_allclose(p.dq, ring.dq[:5])
    assert p.adhesion_nodes == (1,)
    (p,) = fs.ablate(ring, 6, remove=3)  # nodes 7, 0, 1 go; the piece runs 2 .. 6
    np.testing.assert_allclose(p.X, ring.X[2:7])
    np.testing.assert_allclose(p.dq, ring.dq[2:6])
    assert p.adhesion_nodes == (4,)


def dataclasses_replace(s, **kw):
    import dataclasses

    return dataclasses.replace(s, **kw)


def test_stacking_helpers():
    a = fs.initial_state(Fiber(name="a", n_points=4))
    b = fs.initial_state(Fiber(name="b", n_points=6, points=((0, 0.5), (1, 0.5))))
    sl = fs.velocity_slices([a, b])
    assert sl == [slice(0, 4), slice(4, 10)]
    assert fs.dof_slices([a, b]) == [slice(0, 8), slice(8, 20)]
    Y = fs.stack_positions([a, b])
    assert Y.shape == (10, 2)
    pa, pb = fs.split_nodes(Y.ravel(), [a, b])
    np.testing.assert_array_equal(pa, a.X)
    np.testing.assert_array_equal(pb, b.X)
