"""Space-curve fibers (issue 12): the force laws in 3D are the plane ones rotated, conservative
(F = −∂E/∂X, J = ∂F/∂X by finite differences), FiberSet agrees with the per-fiber laws, ablation
keeps 3D adhesions, and a 3D isolated fiber's recoil time is τ_L = (ξ + F_s/v0)/K_E."""

import dataclasses

import numpy as np
import pytest

import femfib
from femfib import fibers as fib
from femfib.fibers.assembly import FiberSet
from femfib.scene import Fiber
from femfib.tools.analysis import exponential_fit


def rotation(seed=0):
    q, r = np.linalg.qr(np.random.default_rng(seed).normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def helix(n=14):
    s = np.linspace(0, 1.5, n)
    return np.column_stack([0.3 * np.cos(2 * s), 0.3 * np.sin(2 * s), 0.2 * s])


def state(X, closed=False, **params):
    base = dict(
        name="f", points=tuple(map(tuple, X[:2])), n_points=len(X), KE=3.0, KB=0.05, xi=0.2, Fs=0.7, v0=10.0, drag=1.0
    )
    base.update(params)
    f = Fiber(**base)
    n_seg = len(X) if closed else len(X) - 1
    L = np.linalg.norm(np.diff(np.vstack([X, X[:1]]) if closed else X, axis=0), axis=1).sum()
    dq = np.full(n_seg, 0.9 * L / n_seg)
    nodes = (0, len(X) - 1) if not closed else (0,)
    return fib.FiberState(
        name="f", X=X, dq=dq, params=f, adhesion_nodes=nodes, Z=X[list(nodes)] + 0.01, adhesion_k=5.0, closed=closed
    )


@pytest.mark.parametrize("closed", [False, True])
def test_planar_fiber_in_3d_is_the_2d_one_rotated(closed):
    X2 = helix()[:, :2]
    s2 = state(X2, closed)
    R = rotation()
    X3 = np.column_stack([X2, np.zeros(len(X2))]) @ R.T
    Z3 = np.column_stack([s2.Z, np.zeros(len(s2.Z))]) @ R.T
    s3 = dataclasses.replace(state(X3, closed), Z=Z3)
    F2 = np.column_stack([fib.position_forces(s2), np.zeros(s2.n)]) @ R.T
    assert np.allclose(fib.position_forces(s3), F2, atol=1e-12)
    U2 = np.random.default_rng(1).normal(size=X2.shape)
    U3 = np.column_stack([U2, np.zeros(len(U2))]) @ R.T
    V2 = np.column_stack([fib.velocity_forces(s2, U2), np.zeros(s2.n)]) @ R.T
    assert np.allclose(fib.velocity_forces(s3, U3), V2, atol=1e-12)


@pytest.mark.parametrize("closed", [False, True])
def test_space_curve_forces_are_conservative_and_jacobian_matches(closed):
    s = state(helix(), closed)
    X = s.X.copy()
    F = fib.position_forces(s)
    J = fib.position_force_jacobian(s).toarray()
    assert J.shape == (3 * s.n, 3 * s.n) and np.allclose(J, J.T, atol=1e-10)
    eps = 1e-6
    rng = np.random.default_rng(2)
    for _ in range(4):
        V = rng.normal(size=X.shape)
        Ep = fib.position_energy(fib.with_positions(s, X + eps * V))
        Em = fib.position_energy(fib.with_positions(s, X - eps * V))
        assert (Ep - Em) / (2 * eps) == pytest.approx(-np.sum(F * V), rel=1e-6)
        Fp = fib.position_forces(fib.with_positions(s, X + eps * V))
        Fm = fib.position_forces(fib.with_positions(s, X - eps * V))
        assert np.allclose((Fp - Fm).ravel() / (2 * eps), J @ V.ravel(), rtol=1e-5, atol=1e-6)


def test_fiberset_in_3d_matches_the_per_fiber_laws():
    s1, s2 = state(helix(12)), state(helix(9) + 0.1, closed=True)
    fs = FiberSet((s1, s2))
    assert fs.d == 3
    X = fs.positions()
    F = fs.position_forces(X)
    assert np.allclose(F, np.concatenate([fib.position_forces(s).ravel() for s in (s1, s2)]), atol=1e-12)
    C = fs.dashpot(X).toarray()
    Cref = np.zeros_like(C)
    for s, sl in zip((s1, s2), fib.dof_slices((s1, s2))):
        Cref[sl, sl] = fib.dashpot(s).toarray()
    assert np.allclose(C, Cref, atol=1e-12)
    J = fs.jacobian(X).toarray()
    for s, sl in zip((s1, s2), fib.dof_slices((s1, s2))):
        assert np.allclose(J[sl, sl], fib.position_force_jacobian(s).toarray(), atol=1e-12)
    parts = fs.split(F)
    assert [p.shape for p in parts] == [(12, 3), (9, 3)]


def test_ablation_of_a_3d_fiber_keeps_its_adhesions():
    s = state(helix(10))
    a, b = fib.ablate(s, 4)
    assert a.X.shape == (5, 3) and b.X.shape == (5, 3)
    assert a.Z.shape == (1, 3) and b.Z.shape == (1, 3)
    assert np.allclose(b.Z[0], s.Z[1])


def isolated_3d(KE=4.0, xi=0.3, Fs=1.0, v0=15.0, n=12, L0=0.5, nu=0.01):
    d = np.array([1.0, 2.0, 2.0]) / 3.0  # a direction off every axis
    c = np.array([0.5, 0.5, 0.5])
    tau = (xi + Fs / v0) / KE
    dt = tau / 100
    return {
        "domain": {"shape": "box", "size": [1.0, 1.0, 1.0]},
        "fiber": [
            {
                "name": "f",
                "points": [list(c - 0.5 * L0 * d), list(c + 0.5 * L0 * d)],
                "n_points": n,
                "KE": KE,
                "xi": xi,
                "Fs": Fs,
                "v0": v0,
                "drag": nu * L0 / (n - 1),
            }
        ],
        "time": {"dt": dt, "end": 6 * tau, "save_every": dt},
    }, tau


@pytest.mark.parametrize("KE, xi", [(4.0, 0.3), (10.0, 0.05)])
def test_isolated_3d_fiber_recoil_time(KE, xi):
    scene, tau_th = isolated_3d(KE=KE, xi=xi)
    run = femfib.simulate(scene, progress=False)
    t, L = run.series["time"], run.series["length:f"]
    tau, L_inf, _ = exponential_fit(t, L)
    assert tau == pytest.approx(tau_th, rel=0.02)
    assert L[-1] == pytest.approx(0.5 * (1 - 1.0 / KE), rel=0.01)
    X = run.fibers["f"][-1]
    assert X.shape == (12, 3)
    # it contracts along its own line, about its centre
    d = np.array([1.0, 2.0, 2.0]) / 3.0
    off = (X - 0.5) - np.outer((X - 0.5) @ d, d)
    assert np.abs(off).max() < 1e-12 and np.allclose(X.mean(axis=0), 0.5, atol=1e-12)


def network_fiber_3d(end=0.004, **solver):
    return {
        "domain": {"shape": "box", "size": [1.0, 1.0, 0.2]},
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [
            {
                "name": "f",
                "points": [[0.125, 0.5, 0.1], [0.875, 0.5, 0.1]],
                "n_points": 16,
                "KE": 2.0,
                "xi": 0.018,
                "Fs": 0.5,
                "v0": 15.0,
            }
        ],
        "time": {"dt": 1e-3, "end": end},
        "solver": {
            "method": "fem",
            "mesh_size": 0.2,
            "fiber_mesh_size": 0.1,
            "coupling": "implicit",
            "implicit_solver": "krylov",
            "tol": 1e-8,
            **solver,
        },
    }


def test_fiber_in_3d_network_contracts_and_drags_the_network():
    run = femfib.simulate(network_fiber_3d(), progress=False)
    L = run.series["length:f"]
    assert L[-1] < L[0] and np.all(np.diff(L) < 0)
    v = run.velocity([[0.7, 0.5, 0.12], [0.3, 0.5, 0.12]], frame=1)
    assert v.shape == (2, 3) and v[0, 0] < 0 < v[1, 0]
    # Krylov (matrix-free) and the direct dense-mobility Newton agree
    Ld = femfib.simulate(network_fiber_3d(implicit_solver="direct"), progress=False).series["length:f"]
    assert np.abs(Ld - L).max() < 1e-6 * L[0]


def test_3d_slip_law_adds_F_over_gamma():
    from femfib.fibers.slip import node_slip, rh_ratio_3d, slip_coefficient_3d, sphere_drag_3d
    from femfib.model import build_model

    d = network_fiber_3d()
    d["fiber"][0].update(motion="slip", radius=0.005)
    scene = femfib.load_scene(d)
    model = build_model(scene)
    s = fib.initial_state(scene.fibers[0])
    r_h = rh_ratio_3d(0.6, 0.4) * model.network.spacing_near(s.X)
    g = node_slip(s, scene.network, model.network)
    assert g == pytest.approx(1 / sphere_drag_3d(0.6, 0.4, 0.005) - 1 / sphere_drag_3d(0.6, 0.4, r_h), rel=1e-12)
    assert g == pytest.approx(1 / slip_coefficient_3d(0.005, r_h, 0.6, 0.4), rel=1e-12)
    # slipping nodes are more mobile: the fiber shortens faster than without slip
    Ls = femfib.simulate(d, model=model, progress=False).series["length:f"]
    Ln = femfib.simulate(network_fiber_3d(), progress=False).series["length:f"]
    assert Ls[-1] < Ln[-1] < Ln[0]


def test_3d_node_mobility_with_slip_is_mesh_independent():
    from studies.slip_mobility_3d import slip_mobility_3d as study

    rows = {h: study.mobilities(h, 3, 0.005, femfib.scene.Network()) for h in (0.16, 0.1)}
    m = {h: np.mean([r["mobility"] for r in v]) for h, v in rows.items()}
    ms = {h: np.mean([r["mobility_slip"] for r in v]) for h, v in rows.items()}
    assert m[0.1] > 1.15 * m[0.16]  # the unslipped point mobility grows as the mesh is refined
    assert abs(ms[0.1] - ms[0.16]) < 0.05 * ms[0.16]  # with slip it is the fiber's, whatever the mesh


def test_ablated_3d_fiber_pieces_retract_and_are_written(tmp_path):
    scene, tau = isolated_3d(KE=4.0, xi=0.3)
    scene["event"] = [{"time": 0.05, "ablate": {"fiber": "f", "after_node": 5}}]
    scene["time"]["end"] = 0.3
    run = femfib.simulate(scene, out=tmp_path / "run", progress=False)
    for piece in ("f.0", "f.1"):
        L = run.series[f"length:{piece}"]
        L = L[np.isfinite(L)]
        assert len(L) > 10 and L[-1] < L[0]
        assert run.fibers[piece].shape[-1] == 3
    import meshio

    m = meshio.read(sorted((tmp_path / "run").glob("fibers_*.vtu"))[-1])
    assert m.points.shape[1] == 3 and np.ptp(m.points[:, 2]) > 0.1  # real z, not padded zeros


def test_3d_implicit_coupling_defaults_to_krylov():
    from femfib.coupling.krylov import Krylov
    from femfib.stepping.stepper import Stepper

    d = network_fiber_3d()
    del d["solver"]["implicit_solver"]  # "auto"
    assert isinstance(Stepper(femfib.load_scene(d)).scheme, Krylov)
