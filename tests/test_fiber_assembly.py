"""FiberSet (all fibers on fixed sparsity patterns) equals the per-fiber force laws to round-off."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import scipy.sparse as sp

from femfib import fibers as fib
from femfib.fibers import FiberSet
from femfib.scene import Adhesion, Fiber


def _fibers(seed=0):
    rng = np.random.default_rng(seed)
    specs = [
        Fiber(
            name="arc",
            points=((0.1, 0.2), (0.5, 0.35), (0.9, 0.2)),
            n_points=11,
            KE=2.0,
            KB=0.01,
            xi=0.3,
            Fs=0.5,
            v0=15.0,
            adhesion=Adhesion(k=100.0, nodes="ends"),
        ),
        Fiber(
            name="ring",
            points=((0.5, 0.3), (0.7, 0.5), (0.5, 0.7), (0.3, 0.5)),
            n_points=9,
            closed=True,
            KE=1.0,
            KB=0.002,
            xi=0.0,
            Fs=0.2,
            v0=10.0,
            rest_length=0.6,
        ),
        Fiber(
            name="glued",
            points=((0.2, 0.8), (0.8, 0.8)),
            n_points=7,
            KE=0.5,
            KB=0.0,
            xi=0.05,
            adhesion=Adhesion(k=3.0, nodes="all"),
        ),
        Fiber(name="passive", points=((0.2, 0.1), (0.4, 0.1)), n_points=5, KE=0.0, KB=0.0),
    ]
    states = []
    for f in specs:
        s = fib.initial_state(f)
        states.append(fib.with_positions(s, s.X + 0.01 * rng.standard_normal(s.X.shape)))
    return states


def test_position_forces_match_per_fiber_functions():
    states = _fibers()
    fs = FiberSet(states)
    F = fs.position_forces(fs.positions())
    ref = np.concatenate([fib.position_forces(s) for s in states]).ravel()
    np.testing.assert_allclose(F, ref, rtol=1e-13, atol=1e-13 * np.abs(ref).max())


@pytest.mark.parametrize("theta_dt", [0.0, 0.5e-3, 2e-2])
def test_dashpot_and_stiff_dashpot_match_per_fiber_matrices(theta_dt):
    states = _fibers(1)
    fs = FiberSet(states)
    C = fs.dashpot(fs.positions(), theta_dt)
    blocks = []
    for s in states:
        d = fib.dashpot(s) if fib.velocity_dependent(s) else sp.csr_matrix((2 * s.n, 2 * s.n))
        if theta_dt:
            d = d - theta_dt * fib.position_force_jacobian(s)
        blocks.append(d)
    ref = sp.block_diag(blocks).toarray()
    np.testing.assert_allclose(C.toarray(), ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    assert np.allclose(C.toarray(), C.toarray().T, atol=1e-12 * np.abs(ref).max())


def test_jacobian_matches_per_fiber_jacobians_and_finite_differences():
    states = _fibers(2)
    fs = FiberSet(states)
    X = fs.positions()
    J = fs.jacobian(X).toarray()
    ref = sp.block_diag([fib.position_force_jacobian(s) for s in states]).toarray()
    np.testing.assert_allclose(J, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    # and against central differences of the vectorised forces themselves
    h = 1e-6
    x = X.ravel()
    k = np.arange(0, x.size, 7)
    for col in k:
        e = np.zeros_like(x)
        e[col] = h
        d = (fs.position_forces((x + e).reshape(-1, 2)) - fs.position_forces((x - e).reshape(-1, 2))) / (2 * h)
        np.testing.assert_allclose(J[:, col], d, atol=1e-5 * max(1.0, np.abs(J).max()))


def test_no_dashpot_without_velocity_dependent_forces_or_stiff_treatment():
    s = fib.initial_state(Fiber(name="elastic", KE=1.0, xi=0.0, Fs=0.0))
    fs = FiberSet([s])
    assert fs.dashpot(fs.positions()) is None
    assert fs.dashpot(fs.positions(), 1e-3) is not None


def test_matches_detects_an_ablation_and_split_restores_fibers():
    states = _fibers(3)
    fs = FiberSet(states)
    moved = [fib.with_positions(s, s.X + 0.001) for s in states]
    assert fs.matches(moved)
    pieces = list(fib.ablate(states[0], 4)) + states[1:]
    assert not fs.matches(pieces)
    parts = fs.split(fs.positions().ravel())
    for p, s in zip(parts, states):
        np.testing.assert_array_equal(p, s.X)
    changed = [dataclasses.replace(states[0], params=dataclasses.replace(states[0].params, KE=3.0))] + states[1:]
    assert not fs.matches(changed)
