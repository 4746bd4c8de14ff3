"""Adaptive, error-controlled time steps and the resumable stepper (femfib.stepping.stepper.Stepper)."""

from __future__ import annotations

import numpy as np
import pytest

import femfib
from femfib.io.checkpoint import read_restart, restart_bytes
from femfib.io.output import resolved_toml
from femfib.scene.checks import SceneError
from femfib.stepping.stepper import Stepper
from femfib.tools.analysis import exponential_fit

TAU = (0.3 + 1.0 / 15.0) / 4.0  # Fig 4a: (ξ + F_s/v0)/K_E


def isolated(adaptive=None, end=1.0, save_every=0.01, dt=1e-3):
    t = {"dt": dt, "end": end, "save_every": save_every}
    if adaptive is not None:
        t["adaptive"] = adaptive
    return {
        "fiber": [
            {
                "name": "f",
                "points": [[0.25, 0.5], [0.75, 0.5]],
                "n_points": 30,
                "KE": 4.0,
                "xi": 0.3,
                "Fs": 1.0,
                "v0": 15.0,
                "drag": 1e-4,
            }
        ],
        "time": t,
        "solver": {"stiff_forces": "explicit"},  # the scheme these tests measure (the default is "auto")
    }


def analytic_length(t):
    L0, Linf = 0.5, 0.5 * (1 - 1.0 / 4.0)
    return Linf + (L0 - Linf) * np.exp(-t / TAU)


def network_scene(adaptive=None, end=0.6, dt=1e-3, cut=0.2, stiff="implicit", coupling="implicit", save_every=0.05):
    fibers = []
    for name, pts in (("bottom", [[0.125, 0.15], [0.875, 0.15]]), ("left", [[0.15, 0.125], [0.15, 0.875]])):
        fibers.append(
            {
                "name": name,
                "points": pts,
                "n_points": 16,
                "KE": 0.5,
                "KB": 0.001,
                "xi": 0.035,
                "Fs": 0.1,
                "v0": 15.0,
                "adhesion": {"k": 100.0, "nodes": "ends"},
            }
        )
    t = {"dt": dt, "end": end, "save_every": save_every}
    if adaptive is not None:
        t["adaptive"] = adaptive
    return {
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {
            "alpha": 0.5623,
            "beta": 0.5623,
            "d0": 0.00178,
            "bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
            "free": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
        },
        "fiber": fibers,
        "event": [{"time": cut, "ablate": {"fiber": "left", "after_node": 7}}],
        "time": t,
        "solver": {"method": "fd", "grid": 24, "coupling": coupling, "stiff_forces": stiff},
    }


def test_adaptive_error_falls_with_tol_at_first_order_and_steps_grow():
    errs, steps = [], []
    for tol in (1e-3, 1e-4, 1e-5):
        run = femfib.simulate(isolated({"tol": tol}, save_every=0.05))
        s = run.series
        errs.append(np.abs(s["length:f"] - analytic_length(s["time"])).max())
        steps.append(run.final.step)
        assert s["dt"][1:].max() > 5 * s["dt"][1]  # the step grows as the recoil slows
    order = np.polyfit(np.log([1e-3, 1e-4, 1e-5]), np.log(errs), 1)[0]
    assert 0.35 < order < 0.7, (errs, order)  # first order: error ∝ tol^½
    assert steps[0] < steps[1] < steps[2]
    assert errs[-1] < 5e-4
    # far fewer steps than the fixed dt = 1e-3 for the same accuracy
    fixed = femfib.simulate(isolated(None, save_every=0.05))
    e_fixed = np.abs(fixed.series["length:f"] - analytic_length(fixed.series["time"])).max()
    assert errs[-1] < 2 * e_fixed and steps[-1] < fixed.final.step / 3


def test_saved_frames_and_events_land_exactly_on_their_times():
    run = femfib.simulate(network_scene({"tol": 1e-4}, end=0.5, cut=0.23, save_every=0.05))
    s = run.series
    saved = np.array([st.t for st in run.states if not st.events])
    np.testing.assert_allclose(saved, np.arange(11) * 0.05, rtol=0, atol=1e-14)
    cut = [st for st in run.states if st.events]
    assert len(cut) == 1 and cut[0].t == pytest.approx(0.23, abs=1e-12)
    assert np.isnan(s["length:left"][-1]) and np.isfinite(s["length:left.0"][-1])
    assert s["dt"][1:].min() < s["dt"][1:].max()  # the step changed


def test_adaptive_network_run_agrees_with_a_fine_fixed_step():
    fine = femfib.simulate(network_scene(None, dt=2.5e-4))
    ad = femfib.simulate(network_scene({"tol": 1e-5}))
    for col in ("length:bottom", "length:left.0", "length:left.1", "max_bound_myosin", "total_myosin"):
        a, b = ad.series[col][-1], fine.series[col][-1]
        assert abs(a - b) <= 2e-3 * abs(b), (col, a, b)
    steps = ad.final.step
    assert steps < 0.6 / 2.5e-4 / 4


def test_explicit_coupling_with_velocity_dependent_forces_is_refused():
    with pytest.raises(SceneError, match="time.adaptive"):
        femfib.load_scene(network_scene({"tol": 1e-4}, coupling="explicit"))


def test_adaptive_keys_errors():
    for bad, key in (
        ({"tol": 0}, "time.adaptive.tol"),
        ({"dt_min": -1}, "time.adaptive.dt_min"),
        ({"dt_min": 1.0}, "time.adaptive.dt_min"),
        ({"dt_max": 1e-5}, "time.adaptive.dt_max"),
        ({"tolerance": 1}, "time.adaptive.tolerance"),
        ("yes", "time.adaptive"),
    ):
        with pytest.raises(SceneError, match=key.replace(".", r"\.")):
            femfib.load_scene(isolated(bad))
    s = femfib.load_scene(isolated(True))
    assert s.time.adaptive is not None and s.time.dt_min == pytest.approx(1e-9) and s.time.dt_max == 0.1
    assert femfib.load_scene(isolated(False)).time.adaptive is None
    # the resolved scene reads back
    back = femfib.load_scene(femfib.scene_to_dict(s))
    assert (back.time.adaptive.tol, back.time.dt_min, back.time.dt_max) == (
        s.time.adaptive.tol,
        s.time.dt_min,
        s.time.dt_max,
    )


def test_adaptive_step_gives_up_below_dt_min_with_a_clear_message():
    d = network_scene({"tol": 1e-12, "dt_min": 5e-4}, end=0.05)
    with pytest.raises(femfib.SimulationError, match="dt_min"):
        femfib.simulate(d)


@pytest.mark.parametrize("adaptive", [None, {"tol": 1e-4}])
def test_stepper_resumed_from_a_snapshot_continues_exactly(adaptive):
    scene = femfib.load_scene(network_scene(adaptive, end=0.4, cut=0.15))
    model = femfib.build_model(scene)
    whole = [(s.t, np.concatenate([f.X.ravel() for f in s.fibers]), s.m.copy()) for s in Stepper(scene, model)]
    first = Stepper(scene, model)
    it = iter(first)
    for _ in range(len(whole) // 2):
        next(it)
    # through restart.npz's bytes, as femfib restart reads them
    raw = restart_bytes({"snapshot": first.snapshot()}, scene, resolved_toml(scene))
    snap = read_restart(raw)[1]["snapshot"]
    rest = [
        (s.t, np.concatenate([f.X.ravel() for f in s.fibers]), s.m.copy()) for s in Stepper(scene, model, resume=snap)
    ]
    assert len(rest) == len(whole) - len(whole) // 2
    for (t1, X1, m1), (t2, X2, m2) in zip(whole[len(whole) // 2 :], rest):
        assert t1 == t2
        np.testing.assert_allclose(X2, X1, rtol=0, atol=1e-12)
        np.testing.assert_allclose(m2, m1, rtol=1e-12, atol=1e-12)


def test_fixed_step_is_unchanged_by_the_stepper():
    """The fixed-step loop reproduces the analytic isolated recoil as before (τ within 0.5 %)."""
    run = femfib.simulate(isolated(None))
    tau, _, _ = exponential_fit(run.series["time"], run.series["length:f"])
    assert abs(tau / TAU - 1) < 0.006
    assert np.all(run.series["dt"] == 1e-3)


def test_a_rejected_step_tightens_the_coupling_and_acceptance_relaxes_it():
    """The coupling's own error in ΔU does not shrink with the step: after each rejection the
    coupling tolerance is tightened (×0.3), after each accepted step relaxed (×2, up to 1)."""
    from femfib.stepping import stepper as sim

    s = femfib.load_scene(network_scene({"tol": 1e-5}, end=0.1, dt=0.05, cut=0.5))
    stepper = Stepper(s, femfib.build_model(s))
    boosts = []
    for state in stepper:
        boosts.append((state.step, state.rejected, stepper.coupling_boost))
    assert stepper.rejected > 0  # the first step (dt = 0.05) is far too long for tol 1e-5
    # after the first accepted step the boost is what the rejections and acceptances before it made
    first = next(b for b in boosts if b[0] == 1)
    expected = min(1.0, 2.0 * max(sim.COUPLING_BOOST_MIN, sim.COUPLING_BOOST_STEP ** first[1]))
    assert first[2] == pytest.approx(expected)
    assert boosts[-1][2] == 1.0  # relaxed again


def test_shortened_steps_reuse_the_velocity_solved_for_a_longer_one(monkeypatch):
    """With θ-method stiff forces the velocity depends on the step it is solved for. A landing on a
    saved frame, the even split before one and a retry after a rejection are shorter than the
    step the velocity was taken for: they reuse it (a dashpot for a longer step damps at least as
    strongly) when at least half as long; only a step longer than that one, or less than half as
    long, solves the velocity again. So with a frame every
    few steps the re-solves stay far fewer than the landings, and the run still agrees with a fine
    fixed step."""
    calls = []
    orig = Stepper._velocity
    monkeypatch.setattr(Stepper, "_velocity", lambda self, *a: calls.append(1) or orig(self, *a))
    s = femfib.load_scene(network_scene({"tol": 1e-5}, save_every=0.01))
    stepper = Stepper(s, femfib.build_model(s))
    states = list(stepper)
    landings = 0.6 / 0.01
    resolves = len(calls) - 1 - stepper.accepted - stepper.rejected
    assert stepper.accepted > 2 * landings  # several steps between frames
    assert 0 <= resolves < 0.25 * landings, (resolves, landings)
    # each re-solve is for a step longer than the one the last velocity was taken for, or less than
    # half as long (or a retry)
    from femfib.stepping.stepper import REUSE_VELOCITY_RATIO

    solved = lambda a: a.dt_solved or a.dt
    other = sum(
        not solved(a) / REUSE_VELOCITY_RATIO <= b.dt <= solved(a) * (1 + 1e-12) for a, b in zip(states, states[1:])
    )
    assert resolves <= other + stepper.rejected
    assert all(st.dt_solved >= st.dt for st in states[1:])
    fine = femfib.simulate(network_scene(None, dt=2.5e-4))
    for col in ("length:bottom", "length:left.0", "length:left.1"):
        a, b = states[-1].fiber(col.split(":")[1]).X, fine.final.fiber(col.split(":")[1]).X
        assert np.abs(a - b).max() < 2e-3, col
