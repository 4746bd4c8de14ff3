"""Fibers that remodel: properties along the length, turnover and other rheologies, reinforcement
under tension, adhesions that let go. Each law against its closed form
(femfib.reference.remodelling), run as a user would run it (femfib.simulate on isolated fibers)."""

from __future__ import annotations

import dataclasses
import pickle

import numpy as np
import pytest

import femfib
from femfib import fibers as fib
from femfib.fibers import forces as ff
from femfib.reference import remodelling as ref
from femfib.scene import SceneError
from femfib.scene.toml import scene_to_dict
from femfib.stepping.stepper import Stepper

N = 21  # nodes of the isolated test fiber, from (0, 0) to (1, 0)
ALTERNATING = [1.0 if k % 2 == 0 else 3.0 for k in range(N - 1)]
BOX = {"shape": "rectangle", "origin": [-1.0, -1.0], "size": [3.0, 2.0]}


def isolated(end=10.0, dt=0.01, save_every=0.1, events=(), **fiber):
    f = {"name": "f", "points": [[0.0, 0.0], [1.0, 0.0]], "n_points": N, "Fs": 0.2, "xi": 0.05, "drag": 0.01}
    f.update(fiber)
    return {
        "domain": BOX,
        "fiber": [f],
        "event": list(events),
        "time": {"dt": dt, "end": end, "save_every": save_every},
    }


def segment_lengths(run, name="f"):
    return np.linalg.norm(np.diff(run.fibers[name], axis=1), axis=2)


def decay_rate(t, y, after):
    m = t > after
    return -np.polyfit(t[m], np.log(y[m]), 1)[0]


# ----------------------------------------------------------------------------- the scene keys


def test_per_segment_lists_are_read_checked_and_written_back():
    s = femfib.load_scene(isolated(KE=ALTERNATING, v0=[15.0] * (N - 1)))
    assert s.fibers[0].KE == tuple(ALTERNATING) and s.fibers[0].per_segment("Fs") == (0.2,) * (N - 1)
    again = femfib.load_scene(scene_to_dict(s))
    assert again.fibers[0] == s.fibers[0]
    one_per_segment = r"'fiber\[0\]\.KE': a list needs one value per segment: 20 \(n_points − 1 = 20\), got 19"
    with pytest.raises(SceneError, match=one_per_segment):
        femfib.load_scene(isolated(KE=ALTERNATING[:-1]))
    closed = {"points": [[0, 0], [1, 0], [1, 1]], "closed": True, "xi": [0.1] * (N - 1)}
    with pytest.raises(SceneError, match=r"'fiber\[0\]\.xi': .*: 21 \(n_points = 21, a closed fiber\), got 20"):
        femfib.load_scene(isolated(**closed))
    with pytest.raises(SceneError, match=r"'fiber\[0\]\.Fs\[3\]': must be >= 0, got -1.0"):
        femfib.load_scene(isolated(Fs=[0.2, 0.2, 0.2, -1.0] + [0.2] * (N - 5)))
    with pytest.raises(SceneError, match=r"'fiber\[0\]\.v0\[1\]': must be > 0 where Fs > 0"):
        femfib.load_scene(isolated(v0=[15.0, 0.0] + [15.0] * (N - 3)))
    with pytest.raises(SceneError, match=r"'fiber\[0\]\.KE': must be >= 0, got -1.0"):
        femfib.load_scene(isolated(KE=-1.0))


@pytest.mark.parametrize(
    "keys, where, words",
    [
        ({"rheology": "maxwell"}, "turnover", "needs the relaxation time"),
        ({"rheology": "kelvin-voigt", "turnover": 2.0}, "turnover", "has no turnover"),
        ({"rheology": "standard-linear-solid", "turnover": 2.0}, "KM", "needs the Maxwell arm"),
        ({"KM": 1.0, "turnover": 2.0}, "KM", "standard-linear-solid"),
        ({"adhesion": {"k": 1.0, "rebinding_rate": 1.0}}, "adhesion.rebinding_rate", "give rupture_force"),
        ({"reinforcement": {"threshold": 1.0, "growth": 1.0, "max_factor": 0.5}}, "reinforcement.max_factor", ">= 1"),
    ],
)
def test_remodelling_keys_that_do_not_fit_together_name_their_key(keys, where, words):
    with pytest.raises(SceneError, match=rf"'fiber\[0\]\.{where}': .*{words}"):
        femfib.load_scene(isolated(**keys))


def test_uniform_lists_run_bit_for_bit_like_numbers():
    numbers = femfib.simulate(isolated(end=1.0, KE=2.0, KB=0.01, xi=0.05), progress=False)
    m = N - 1
    lists = femfib.simulate(isolated(end=1.0, KE=[2.0] * m, KB=[0.01] * m, xi=[0.05] * m), progress=False)
    assert numbers.fibers["f"].tobytes() == lists.fibers["f"].tobytes()


# ----------------------------------------------------------------------------- forces along the length


def _state(**keys):
    scene = femfib.load_scene(isolated(**keys))
    s = fib.initial_state(scene.fibers[0])
    rng = np.random.default_rng(3)
    X = s.X + 0.01 * rng.standard_normal(s.X.shape)
    return fib.with_positions(s, X)


def test_fiber_set_with_per_segment_constants_arms_and_broken_bonds_matches_the_per_fiber_laws():
    rng = np.random.default_rng(1)
    m = N - 1
    s = _state(
        KE=list(rng.uniform(0.5, 2.0, m)),
        KB=list(rng.uniform(0.001, 0.01, m)),
        xi=list(rng.uniform(0.0, 0.1, m)),
        Fs=list(rng.uniform(0.0, 0.3, m)),
        rheology="standard-linear-solid",
        turnover=3.0,
        KM=list(rng.uniform(0.2, 1.0, m)),
        adhesion={"k": 5.0, "nodes": "all", "rupture_force": 1.0},
        reinforcement={"threshold": 0.1, "growth": 1.0},
    )
    s = fib.with_arrays(
        s,
        dq=s.dq * rng.uniform(0.9, 1.1, m),
        dq_arm=s.dq * rng.uniform(0.9, 1.1, m),
        factor=rng.uniform(0.5, 2.0, m),
        bonds=(rng.uniform(size=N) > 0.3).astype(float),
    )
    fs = fib.FiberSet([s])
    np.testing.assert_allclose(fs.position_forces(s.X), ff.position_forces(s).ravel(), rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(fs.dashpot(s.X).toarray(), ff.dashpot(s).toarray(), rtol=1e-12, atol=1e-13)
    J = ff.position_force_jacobian(s).toarray()
    np.testing.assert_allclose(fs.jacobian(s.X).toarray(), J, rtol=1e-10, atol=1e-10)
    # the Jacobian and the energy: finite differences of the forces and of the energy
    h, x = 1e-6, s.X.ravel()
    for k in (0, 7, 2 * N - 1):
        e = np.zeros_like(x)
        e[k] = h
        plus = ff.position_forces(fib.with_positions(s, (x + e).reshape(s.X.shape))).ravel()
        minus = ff.position_forces(fib.with_positions(s, (x - e).reshape(s.X.shape))).ravel()
        np.testing.assert_allclose((plus - minus) / (2 * h), J[:, k], rtol=1e-5, atol=1e-5)
        E = lambda y: ff.position_energy(fib.with_positions(s, y.reshape(s.X.shape)))
        assert -(E(x + e) - E(x - e)) / (2 * h) == pytest.approx(ff.position_forces(s).ravel()[k], rel=1e-5, abs=1e-7)


def test_a_fiber_set_is_made_again_when_any_remodelled_array_changes():
    s = _state(
        adhesion={"k": 1.0, "nodes": "all", "rupture_force": 1.0},
        KM=0.5,
        turnover=2.0,
        rheology="standard-linear-solid",
    )
    fs = fib.FiberSet([s])
    assert fs.matches([fib.with_positions(s, s.X + 0.01)])
    for key in fib.SEGMENT_ARRAYS + ("Z", "bonds"):
        changed = fib.with_arrays(s, **{key: getattr(s, key) * 0.9 + 0.01})
        assert not fs.matches([changed]), key
        assert fs.matches([fib.with_arrays(s, **{key: getattr(s, key).copy()})]), key  # equal values: still valid


@pytest.mark.parametrize("closed", [False, True])
def test_each_piece_of_a_cut_keeps_its_segments_values(closed):
    m = N if closed else N - 1
    pts = [[0, 0], [1, 0], [1, 1], [0, 1]] if closed else [[0, 0], [1, 0]]
    s = _state(
        points=pts,
        closed=closed,
        KE=list(np.arange(1.0, m + 1)),
        Fs=0.1,
        adhesion={"k": 1.0, "nodes": "all", "rupture_force": 5.0},
        reinforcement={"threshold": 1.0, "growth": 1.0},
    )
    s = fib.with_arrays(s, factor=np.arange(m) + 10.0, bonds=np.linspace(0, 1, N))
    pieces = fib.ablate(s, 5, remove=1)
    if closed:  # the loop opens after node 5: segments 7, 8, ... N − 1, 0, ..., 4 stay
        (p,) = pieces
        keep = (np.arange(N - 2) + 7) % N
        np.testing.assert_array_equal(p.KE, s.KE[keep])
        np.testing.assert_array_equal(p.factor, s.factor[keep])
        np.testing.assert_array_equal(np.sort(p.bonds), np.sort(np.delete(s.bonds, 6)))
    else:
        p0, p1 = pieces
        np.testing.assert_array_equal(p0.KE, s.KE[:5])
        np.testing.assert_array_equal(p1.KE, s.KE[7:])
        np.testing.assert_array_equal(p1.factor, s.factor[7:])
        np.testing.assert_array_equal(p0.bonds, s.bonds[:6])
        np.testing.assert_array_equal(p1.bonds, s.bonds[7:])
        assert p1.params.name == "f.1"


# ----------------------------------------------------------------------------- the done-when


def test_alternating_KE_settles_each_segment_at_its_own_length_and_stays_put_without_turnover():
    """An isolated contractile fiber whose K_E alternates 1 and 3 by segment: at rest every
    segment's tension K_E (l/Δq − 1) + F_s vanishes, l = Δq (1 − F_s/K_E), whatever the drag."""
    run = femfib.simulate(isolated(end=10.0, dt=0.02, KE=ALTERNATING), progress=False)
    dq = 1.0 / (N - 1)
    expected = dq * (1.0 - 0.2 / np.array(ALTERNATING))
    assert np.abs(segment_lengths(run)[-1] - expected).max() < 1e-4 * dq
    t, L = run.series["time"], run.series["length:f"]
    assert np.ptp(L[t > 5]) < 1e-10


def test_turnover_shortens_at_the_maxwell_rate():
    """turnover = 5: the length decays as e^{−rt}, r = (F_s/K_E)/τ = 0.04 to first order in
    c/(K_E τ) (c = ξ + F_s/v0); the exact rate of the linear pair (l, Δq) is 0.2 % below. With K_E
    alternating 1 and 3 each segment decays at its own rate, (F_s/K_E)/τ = 0.04 and 0.0133."""
    c = 0.05 + 0.2 / 15.0
    uniform = femfib.simulate(isolated(end=20.0, dt=0.02, KE=1.0, turnover=5.0), progress=False)
    r = decay_rate(uniform.series["time"], uniform.series["length:f"], after=2.0)
    assert r == pytest.approx(0.04, rel=0.03)
    assert r == pytest.approx(ref.maxwell_contraction_rate(1.0, 0.2, c, 5.0), rel=5e-3)
    mixed = femfib.simulate(isolated(end=20.0, dt=0.02, KE=ALTERNATING, turnover=5.0), progress=False)
    t, lengths = mixed.fiber_times["f"], segment_lengths(mixed)
    for k in (0, 1, N // 2):
        KE = ALTERNATING[k]
        assert decay_rate(t, lengths[:, k], after=2.0) == pytest.approx(
            ref.maxwell_contraction_rate(KE, 0.2, c, 5.0), rel=5e-3
        )
        assert decay_rate(t, lengths[:, k], after=2.0) == pytest.approx(0.2 / KE / 5.0, rel=0.03)


# ----------------------------------------------------------------------------- rheologies


@pytest.mark.parametrize("rheology", ["maxwell", "standard-linear-solid"])
def test_three_node_fiber_follows_its_rheology_ode(rheology):
    keys = {"rheology": rheology, "turnover": 2.0, "n_points": 3, "KE": 1.0, "drag": 0.2}
    if rheology == "standard-linear-solid":
        keys["KM"] = 2.0
    run = femfib.simulate(isolated(end=4.0, dt=4e-3, **keys), progress=False)
    t = run.fiber_times["f"]
    x = segment_lengths(run)[:, 1]
    c = 0.05 + 0.2 / 15.0
    exact = ref.three_node_fiber(t, rheology, 0.5, 1.0, 0.2, c, 0.2, tau=2.0, KM=keys.get("KM", 0.0))
    # first order in dt: measured 1.09e-3 (maxwell) and 0.80e-3 at dt = 4e-3, half that at 2e-3
    np.testing.assert_allclose(x, exact, rtol=1.5e-3)


def test_standard_linear_solid_creeps_and_relaxes_as_in_closed_form():
    """Creep: the three-node fiber's stall force is a held load F_s; with little drag and dashpot
    its strain follows ε(t) = −F_s/K_E + F_s K_M/(K_E(K_E + K_M)) e^{−t/τ_c}, τ_c = τ (K_E + K_M)/K_E.
    Relaxation: held at a strain ε (the positions frozen), T(t) = K_E ε + K_M ε e^{−t/τ}, for
    steps of any size (the rest-length law is integrated exactly for a held length)."""
    KE, KM, tau = 1.0, 2.0, 2.0
    keys = dict(rheology="standard-linear-solid", turnover=tau, KM=KM, n_points=3, KE=KE, xi=0.0, drag=1e-3)
    run = femfib.simulate(isolated(end=8.0, dt=5e-3, v0=1e4, **keys), progress=False)
    t = run.fiber_times["f"]
    strain = segment_lengths(run)[:, 1] / 0.5 - 1.0
    late = t > 0.05
    # the strain creeps by 0.133 from −F_s/(K_E + K_M); first order in dt: 1.2e-4 off at dt = 5e-3, 6e-5 at 2.5e-3
    np.testing.assert_allclose(strain[late], ref.sls_creep(t[late], -0.2, KE, KM, tau), atol=2e-4)
    # relaxation
    s = _state(**{**keys, "Fs": 0.0})
    eps = 0.05
    s = fib.with_positions(s, fib.initial_state(s.params).X * (1 + eps))
    times, T = [0.0], [fib.segment_tension(s)]
    for h in (0.3, 1.7, 0.01, 4.0):
        s = fib.evolve(s, h)
        times.append(times[-1] + h)
        T.append(fib.segment_tension(s))
    np.testing.assert_allclose(np.array(T)[:, 0], ref.sls_relaxation(np.array(times), eps, KE, KM, tau), rtol=1e-12)


def test_maxwell_fiber_held_at_a_length_loses_its_tension():
    s = _state(turnover=3.0, Fs=0.0, KE=2.0)
    s = fib.with_positions(s, fib.initial_state(s.params).X * 1.1)
    length = 1.1 / (N - 1)
    times, T = [0.0], [fib.segment_tension(s)[3]]
    for h in (0.5, 2.0, 0.1, 6.0):
        s = fib.evolve(s, h)
        times.append(times[-1] + h)
        T.append(fib.segment_tension(s)[3])
    exact = ref.maxwell_held_tension(np.array(times), length, 1.0 / (N - 1), 2.0, 3.0)
    np.testing.assert_allclose(T, exact, rtol=1e-12)


# ----------------------------------------------------------------------------- reinforcement


@pytest.mark.parametrize("scales", ["cross-section", "stall-force"])
def test_reinforced_fiber_between_springs_reaches_its_steady_state(scales):
    """A contractile fiber stretched between two adhesion springs: the factor settles where each
    unit of it bears the threshold, σ = T/φ = σ*, at the φ*, L* of the closed form."""
    k, Lr, thr = 20.0, 0.8, 0.3
    keys = dict(
        n_points=11,
        KE=1.0,
        Fs=0.2,
        rest_length=Lr,
        adhesion={"k": k, "nodes": "ends"},
        reinforcement={"threshold": thr, "growth": 1.0, "decay": 1.0, "scales": scales},
    )
    run = femfib.simulate(isolated(end=30.0, dt=0.05, save_every=1.0, **keys), progress=False)
    phi, L = ref.reinforced_between_springs(1.0, 0.2, thr, k, 1.0, Lr, scales)
    final = run.final.fiber("f")
    assert phi > 1.8  # it did reinforce (φ* = 4 and 1.82)
    np.testing.assert_allclose(final.factor, phi, rtol=1e-3)
    assert fib.length(final) == pytest.approx(L, rel=1e-3)
    np.testing.assert_allclose(fib.load_per_factor(final), thr, rtol=1e-3)


def test_reinforcement_at_a_held_length_grows_exponentially_and_a_held_load_relaxes_to_its_factor():
    s = _state(Fs=0.2, KE=1.0, reinforcement={"threshold": 0.1, "growth": 0.5})
    s = fib.with_positions(s, fib.initial_state(s.params).X)  # at rest length: σ = F_s = 2σ*
    t = 0.0
    for h in (0.1, 0.7, 1.2):
        s = fib.evolve(s, h)
        t += h
    np.testing.assert_allclose(s.factor, np.exp(0.5 * (0.2 / 0.1 - 1.0) * t), rtol=1e-12)
    # a compressed segment (σ < 0) decays at the rate `decay`, not faster: with a reinforced stall
    # force σ = K_E ε/φ + F_s would run away to −∞ as φ falls
    c = _state(Fs=0.05, KE=1.0, reinforcement={"threshold": 0.1, "growth": 0.5, "decay": 0.3, "scales": "stall-force"})
    c = fib.with_positions(c, fib.initial_state(c.params).X * 0.8)  # ε = −0.2: σ = −0.15 at φ = 1
    t = 0.0
    for h in (0.5, 2.0, 4.0, 10.0):
        c = fib.evolve(c, h)
        t += h
    np.testing.assert_allclose(c.factor, np.exp(-0.3 * t), rtol=1e-12)
    # a held force F is a tension that does not follow φ: σ = F/φ, φ → F/σ* at the growth rate
    force, thr, rate = 0.35, 0.1, 0.8
    phi, t = 1.0, np.arange(0, 2001) * 1e-3
    out = [phi]
    for _ in t[1:]:  # the law's own update, φ exp(h g(σ)), with σ = F/φ
        phi *= np.exp(1e-3 * rate * (force / phi / thr - 1.0))
        out.append(phi)
    np.testing.assert_allclose(out, ref.reinforcement_held_force(t, force, thr, rate), rtol=2e-3)


# ----------------------------------------------------------------------------- bonds


TAPER = 12  # passive segments (F_s = 0) at each end of the peeling fiber


def peeling_scene(rupture_force, n=61, length=1.2):
    Fs = [0.0 if (s < TAPER or s >= n - 1 - TAPER) else 0.2 for s in range(n - 1)]
    return {
        "domain": {"origin": [-1.0, -1.0], "size": [3.2, 2.0]},
        "fiber": [
            {
                "name": "f",
                "points": [[0.0, 0.0], [length, 0.0]],
                "n_points": n,
                "KE": 1.0,
                "Fs": Fs,
                "xi": 0.01,
                "drag": 0.01,
                "adhesion": {"k": 1.0, "nodes": "all", "rupture_force": rupture_force},
            }
        ],
        "event": [{"time": 1.0, "ablate": {"fiber": "f", "after_node": n // 2}}],
        "time": {"dt": 5e-3, "end": 4.0, "save_every": 0.05},
    }


def test_peeling_threshold_of_a_cut_fiber_adhered_along_its_length():
    """The cut's free ends load their bonds with F_0 = F_s k/(k + K_E (1 − r)) (the semi-infinite
    chain's closed form, r = 0.382 at k = K_E); the fiber's passive ends keep its own ends'
    bonds below it (0.72 F_0). At 1.03 F_0 no bond breaks; at 0.97 F_0 the front runs from the cut
    through the contractile part, stopping where the quasi-static chain says."""
    F0, _ = ref.free_end_bond_force(0.2, 1.0, 1.0)
    n = 61
    dq = np.full(n - 1, 1.2 / (n - 1))
    Fs = peeling_scene(1.0)["fiber"][0]["Fs"]
    for factor in (1.03, 0.97):
        before, after, first, cut = ref.quasi_static_peel(np.ones(n - 1), Fs, dq, 1.0, factor * F0, cut_after=n // 2)
        assert cut.max() == pytest.approx(F0, rel=1e-6) and first.max() < 0.75 * F0
        run = femfib.simulate(peeling_scene(factor * F0), progress=False)
        s = run.series
        assert list(s["bonds:f"][s["time"] < 1.0]) == [float(n)] * int(np.sum(s["time"] < 1.0))
        p0, p1 = run.final.fibers
        holding = np.concatenate([p0.bonds, p1.bonds]) > 0.5
        np.testing.assert_array_equal(holding, after)
        if factor > 1:
            assert after.all()
        else:  # the front ran from the cut (node 30/31) into the passive ends' reach
            assert not after[TAPER + 5 : n - TAPER - 5].any() and after[:TAPER].all() and after[-TAPER:].all()
            assert s["bonds:f.0"][-1] + s["bonds:f.1"][-1] == after.sum()


def test_a_broken_bond_rebinds_where_the_node_is_at_the_expected_rate():
    s = _state(Fs=0.0, adhesion={"k": 1.0, "nodes": "ends", "rupture_force": 10.0, "rebinding_rate": 0.5})
    s = fib.with_arrays(s, bonds=np.array([0.0, 1.0]))
    t = 0.0
    for h in (0.2, 1.0, 0.05, 2.0):
        s = fib.evolve(s, h)
        t += h
    assert s.bonds[0] == pytest.approx(1.0 - np.exp(-0.5 * t), rel=1e-12) and s.bonds[1] == 1.0
    np.testing.assert_allclose(s.Z[0], s.X[0], rtol=0, atol=1e-15)  # anchored where the node is


def test_fixed_bonds_add_no_series_column():
    run = femfib.simulate(isolated(end=0.1, adhesion={"k": 1.0, "nodes": "all"}), progress=False)
    assert not any(c.startswith("bonds:") for c in run.series)


# ----------------------------------------------------------------------------- restart


def test_a_remodelling_run_resumes_bit_for_bit():
    scene = femfib.load_scene(
        peeling_scene(0.97 * ref.free_end_bond_force(0.2, 1.0, 1.0)[0])
        | {"time": {"dt": 5e-3, "end": 1.5, "save_every": 0.05}}
    )
    fiber = dataclasses.replace(
        scene.fibers[0],
        turnover=3.0,
        reinforcement=femfib.scene.data.Reinforcement(threshold=0.15, growth=0.5, decay=0.2),
        adhesion=dataclasses.replace(scene.fibers[0].adhesion, rebinding_rate=2.0),
    )
    scene = dataclasses.replace(scene, fibers=(fiber,))
    straight = list(Stepper(scene))
    first = Stepper(scene)
    for state in first:
        if state.step == 250:  # t = 1.25, after the cut at t = 1
            break
    resumed = list(Stepper(scene, resume=pickle.loads(pickle.dumps(first.snapshot()))))  # as a checkpoint
    a, b = straight[-1], resumed[-1]
    assert a.t == b.t and len(a.fibers) == len(b.fibers) == 2
    for fa, fb in zip(a.fibers, b.fibers):
        for key in ("X", "dq", "factor", "bonds", "Z"):
            assert getattr(fa, key).tobytes() == getattr(fb, key).tobytes(), key
    assert not np.all(a.fibers[0].factor == 1.0) and np.any(a.fibers[0].bonds < 1.0)
