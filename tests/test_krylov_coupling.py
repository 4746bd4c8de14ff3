"""The Krylov solver of the implicit coupling against the direct one; the auto choice; the new solver keys."""

import pickle

import numpy as np
import pytest
import scipy.sparse as sp

import femfib
from femfib import fibers as fib
from femfib.coupling import coupler, solve_coupled
from femfib.coupling.auto import AutoImplicit
from femfib.coupling.base import CouplingError
from femfib.coupling.direct import Implicit
from femfib.coupling.fpi import FPI
from femfib.coupling.krylov import Krylov
from femfib.fibers.slip import node_slip
from femfib.io.checkpoint import data_bytes, read_data
from femfib.scene.checks import SceneError
from femfib.stepping.stepper import STIFF_THETA


def straight(name="f", y=0.3, n=24, **extra):
    return {
        "name": name,
        "points": [[0.2, y], [0.8, y]],
        "n_points": n,
        "KE": 2.0,
        "xi": 0.05,
        "Fs": 0.5,
        "v0": 15.0,
        "rest_length": 0.5,
        **extra,
    }


def ring(n=40):
    th = np.linspace(0, 2 * np.pi, 200, endpoint=False)
    return {
        "name": "ring",
        "points": [[0.5 + 0.3 * np.cos(t), 0.5 + 0.3 * np.sin(t)] for t in th],
        "closed": True,
        "n_points": n,
        "KE": 1.0,
        "xi": 0.5,
        "rest_length": 2 * np.pi * 0.2,
    }


def scene(fibers, method="fd", stiff="explicit", disk=False):
    d = {
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": fibers,
        "time": {"dt": 1e-3, "end": 0.01},
        "solver": {
            "method": method,
            "grid": 32,
            "mesh_size": 0.08,
            "fiber_mesh_size": 0.04,
            "coupling": "implicit",
            "stiff_forces": stiff,
        },
    }
    if disk:
        d["domain"] = {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5}
    return femfib.load_scene(d)


def pieces(s, dt=1e-3):
    """What the time loop hands a coupler at t = 0 (as femfib.simulation._velocity builds it)."""
    model = femfib.build_model(s)
    net = model.network
    states = [fib.initial_state(f) for f in s.fibers]
    X = np.concatenate([st.X for st in states]).ravel()
    theta = STIFF_THETA[s.solver.stiff_forces]
    C = sp.block_diag([fib.dashpot(st) - theta * dt * fib.position_force_jacobian(st) for st in states], format="csr")
    F = np.concatenate([fib.position_forces(st) for st in states]).ravel()
    slip = None
    if any(st.params.motion == "slip" for st in states):
        slip = np.concatenate([np.full(2 * st.n, node_slip(st, s.network, net)) for st in states])
    return dict(
        network=net,
        base=np.zeros(net.n_dofs),
        P=net.interpolation(X.reshape(-1, 2)),
        F_pos=F,
        C=C,
        U_prev=np.zeros_like(F),
    ), dict(X=X, dt=dt, slip=slip)


def exact(args, opts):
    """The direct (Woodbury) solution, exact to round-off."""
    return Implicit()._direct(
        args["network"], args["base"], args["P"], args["F_pos"], args["C"], opts["X"], opts["slip"]
    )


CASES = {
    "fd": scene([straight()]),
    "fem": scene([straight()], method="fem"),
    "fd stiff implicit": scene([straight(KB=0.01, adhesion={"k": 50.0, "nodes": "ends"})], stiff="implicit"),
    "fem stiff trapezoidal": scene([straight(KB=0.01)], method="fem", stiff="trapezoidal"),
    "fd slip": scene([straight(motion="slip", radius=0.003)]),
    "fem slip": scene([straight(motion="slip", radius=0.003)], method="fem"),
    "fem closed ring": scene([ring()], method="fem", disk=True),
    "fd two fibers": scene([straight(), straight("g", y=0.6)]),
}


@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("tol", [1e-6, 1e-10])
def test_krylov_agrees_with_the_direct_solve_to_the_tolerance(case, tol):
    args, opts = pieces(CASES[case])
    ref = exact(args, opts)
    out = Krylov()(**args, **opts, tol=tol)
    # the tolerance is on dt |ΔU| / |Xⁿ⁺¹|: the error of the answer is of that size
    err = opts["dt"] * np.linalg.norm(out.U - ref.U) / np.linalg.norm(opts["X"] + opts["dt"] * ref.U)
    assert err < 10 * tol, err
    # the answer is consistent: U = P u (+ the slip term, with the forces at the last iterate)
    slip = opts["slip"]
    F = args["F_pos"] - args["C"] @ out.U
    scale = np.linalg.norm(opts["X"]) / opts["dt"]
    if slip is None:
        assert np.array_equal(out.U, args["P"] @ out.u)
    else:
        assert np.linalg.norm(out.U - args["P"] @ out.u - slip * F) < 10 * tol * scale
    assert out.iterations < 2 * len(opts["X"]) + 1  # fewer solves than one mobility


def copies(obj):
    """`obj` through a pickle (as copy.deepcopy takes it) and through restart.npz's data: its
    state_arrays() written and read back as data, loaded into a fresh object of its kind."""
    fresh = type(obj).from_state if hasattr(type(obj), "from_state") else None
    data = read_data(data_bytes(obj.state_arrays()))
    if fresh is None:
        fresh = type(obj)()
        fresh.load_state(data)
    else:
        fresh = fresh(data)
    return [pickle.loads(pickle.dumps(obj)), fresh]


def _run(s, method, steps=6, base=None):
    """Set-up and per-step solves of a coupler over a few steps of a fiber moving with its velocity
    (``base``: the network's myosin load, zero by default)."""
    args, opts = pieces(s)
    if base is not None:
        args["base"] = base
    states = [fib.initial_state(f) for f in s.fibers]
    U = np.zeros(2 * sum(st.n for st in states))
    counts = []
    for _ in range(steps + 1):
        X = np.concatenate([st.X for st in states]).ravel()
        C = sp.block_diag([fib.dashpot(st) for st in states], format="csr")
        F = np.concatenate([fib.position_forces(st) for st in states]).ravel()
        out = method(
            args["network"],
            args["base"],
            args["network"].interpolation(X.reshape(-1, 2)),
            F,
            C,
            U,
            X=X,
            dt=1e-3,
            tol=1e-9,
        )
        U = out.U
        counts.append(out.iterations)
        off = 0
        for i, st in enumerate(states):
            states[i] = fib.with_positions(st, st.X + 1e-3 * U[off : off + 2 * st.n].reshape(-1, 2))
            off += 2 * st.n
    return counts[0], np.mean(counts[1:])


def test_krylov_solves_per_step_do_not_grow_with_the_number_of_fiber_nodes():
    ys = (0.2, 0.35, 0.5, 0.65, 0.8)
    results = {}
    for k in (1, 2, 5):  # 1, 2 and 5 fibers of 24 nodes: 48 to 240 unknowns
        s = scene([straight(f"f{i}", y=ys[i]) for i in range(k)])
        results[k] = _run(s, Krylov())
    setups = [r[0] for r in results.values()]
    per_step = [r[1] for r in results.values()]
    assert max(setups) <= 20, results  # the direct solver's set-up is 2N + 1 = 97 to 481 solves
    assert max(per_step) <= 1.5 * per_step[0] + 1, results


def test_auto_chooses_by_measured_cost():
    # cost in units of one network solve; solve_flops so large that the dense terms vanish
    auto = AutoImplicit(trial=3)
    auto.solve_flops, auto.n_unknowns = 1e30, 99  # the direct set-up: 99 columns, 49.5 solves' worth
    auto.cost = {"krylov": [30.0, 3, 30], "direct": [0.0, 0, 0]}
    auto._decide()
    assert auto.method_used == "direct" and not auto.decided  # its set-up is cheap enough to try
    auto.cost["direct"] = [400.0, 3, 400]
    auto._decide()
    assert auto.method_used == "krylov" and auto.decided  # direct 133 solves a step against 10
    won = AutoImplicit(trial=3)
    won.solve_flops, won.n_unknowns = 1e30, 99
    won.cost = {"krylov": [30.0, 3, 30], "direct": [0.0, 0, 0]}
    won._decide()
    won.cost["direct"] = [27.0, 3, 27]
    won._decide()
    assert won.method_used == "direct" and won.decided
    big = AutoImplicit(trial=3)
    big.solve_flops, big.n_unknowns = 1e30, 2048  # 1024 solves' worth of set-up against a 3-solve trial
    big.cost = {"krylov": [3.0, 3, 3], "direct": [0.0, 0, 0]}
    big._decide()
    assert big.method_used == "krylov" and big.decided  # never tried
    # the set-up's 2048 columns alone (1024 solves' worth) would be tried against a gain of at most
    # 15 × 89 = 1335 solves; with the dense LU (572 solves' worth at 1e6 flops a solve), not
    dense = AutoImplicit(trial=3)
    dense.solve_flops, dense.n_unknowns = 1e6, 2048
    dense.cost = {"krylov": [270.0, 3, 270], "direct": [0.0, 0, 0]}
    dense._decide()
    assert dense.method_used == "krylov" and dense.decided


def test_auto_choice_is_the_same_in_two_runs_and_does_not_time_anything():
    s = scene([straight()])
    a, b = AutoImplicit(trial=2, horizon=1e9), AutoImplicit(trial=2, horizon=1e9)
    _run(s, a, steps=6)
    _run(s, b, steps=6)
    assert a.method_used == b.method_used and a.cost == b.cost


def test_auto_runs_both_trials_and_keeps_its_state_through_pickle_and_restart_data():
    s = scene([straight()])
    auto = AutoImplicit(trial=2, horizon=1e9)  # always try the direct solver too
    _run(s, auto, steps=5)
    assert auto.decided and auto.method_used in ("krylov", "direct")
    assert auto.cost["krylov"][1] == 2 and auto.cost["direct"][1] == 2
    for again in copies(auto):
        assert again.method_used == auto.method_used and again.krylov.kept == auto.krylov.kept > 0
        assert again.cost == auto.cost and again.direct.history is again.krylov.history
        k = auto.krylov.kept
        assert np.array_equal(again.krylov._Y[:, :k], auto.krylov._Y[:, :k])


def test_coupler_reads_the_scene_solver_keys():
    base = {"network": {"mu": 0.6, "lam": 0.4}, "fiber": [straight()]}
    pick = lambda **kw: coupler(femfib.load_scene({**base, "solver": kw}).solver)
    assert isinstance(pick(coupling="implicit"), AutoImplicit)
    assert pick(coupling="implicit", implicit_solver="krylov").method_used == "krylov"
    assert pick(coupling="implicit", implicit_solver="direct").method_used == "direct"
    assert isinstance(pick(coupling="fpi", tol_measure="velocity"), FPI)
    assert pick(coupling="implicit", implicit_solver="krylov", tol=1e-8).tol == 1e-8
    with pytest.raises(ValueError, match="implicit solver 'gmres'"):
        coupler("implicit", implicit_solver="gmres")


@pytest.mark.parametrize(
    "key, value, message",
    [
        ("implicit_solver", "gmres", "scene key 'solver.implicit_solver': must be one of auto, direct, krylov"),
        ("implicit_solver", 3, "scene key 'solver.implicit_solver'"),
        ("tol_measure", "displacement", "scene key 'solver.tol_measure': must be one of position, velocity"),
    ],
)
def test_new_solver_keys_name_themselves_in_errors(key, value, message):
    with pytest.raises(SceneError, match=message):
        femfib.load_scene({"network": {"mu": 0.6, "lam": 0.4}, "fiber": [straight()], "solver": {key: value}})


def test_fpi_velocity_measure_is_the_authors_test_and_stricter():
    s = scene([{**straight(), "xi": 0.018}])  # FPI converges here
    args, opts = pieces(s)
    ref = exact(args, opts)
    pos = solve_coupled("fpi", **args, **opts, tol=1e-5)
    vel = solve_coupled(FPI("velocity"), **args, **opts, tol=1e-5)
    assert vel.iterations > pos.iterations
    err = lambda o: np.linalg.norm(o.U - ref.U) / np.linalg.norm(ref.U)
    assert err(vel) < err(pos)
    # the velocity test stops at the first k with |U⁽ᵏ⁾ − U⁽ᵏ⁻¹⁾| / |U⁽ᵏ⁾| < tol: one iteration less misses it
    with pytest.raises(CouplingError, match="did not converge"):
        solve_coupled(FPI("velocity"), **args, **opts, tol=1e-5, max_iterations=vel.iterations - 1)
    with pytest.raises(ValueError, match="tol_measure"):
        FPI("displacement")


def test_krylov_keeps_its_store_when_the_number_of_nodes_changes():
    """After an ablation (or any change of the fiber set) the kept network velocities y = A⁻¹ ℓ are
    still exact (A does not change with the fibers): the store carries over, and the answer is
    still exact."""
    k = Krylov()
    kept = []
    for case in ("fd", "fd two fibers", "fd"):
        args, opts = pieces(CASES[case])
        ref = exact(args, opts)
        out = k(**args, **opts, tol=1e-10)
        kept.append(k.kept)
        err = opts["dt"] * np.linalg.norm(out.U - ref.U) / np.linalg.norm(opts["X"] + opts["dt"] * ref.U)
        assert err < 1e-9
    assert kept[0] > 0 and kept[1] > kept[0] and kept[2] >= kept[1]  # nothing was thrown away


def test_krylov_store_stays_consistent_when_it_wraps_around():
    """A small store (rank 5) over many steps at a tight tolerance: the slots are overwritten
    oldest first, and the kept Gram matrix stays the energy Gram Yᵀ A Y of the kept velocities,
    with the loads L = A Y."""
    s = scene([straight(n=12)])
    k = Krylov(rank=5)
    _run(s, k, steps=40)
    assert k.kept == 5 and k._harvested > 5  # the store is full and has wrapped around
    k._flush()  # the newest columns may still wait to be written into the store
    A = femfib.build_model(s).network.operator
    Y, L, G = k._Y, k._L, k._G
    assert np.abs(A @ Y - L).max() < 1e-10 * np.abs(L).max()
    assert np.abs(G - Y.T @ L).max() < 1e-9 * np.abs(G).max()


@pytest.mark.parametrize("myosin", [False, True])
def test_krylov_keeps_the_first_solve_as_a_pair_where_no_myosin_loads_the_network(myosin):
    """At a tight tolerance the initial residual's solve u = A⁻¹ Pᵀ F is itself a pair (Pᵀ F, u) for
    the store where the network carries no myosin load: every solve is then kept, and the store is
    still exact (L = A Y, G = Yᵀ L). With a myosin load b_m it is A⁻¹ (b_m + Pᵀ F), not a pair of the
    store's kind: only the GMRES solves are kept, and the store is exact as before."""
    s = scene([straight(n=12)])
    net = pieces(s)[0]["network"]
    base = 0.05 * np.random.default_rng(1).normal(size=net.n_dofs) if myosin else None
    k = Krylov()
    _run(s, k, steps=12, base=base)
    gmres = k.solves - k.calls  # one initial residual a call
    assert k._harvested == (gmres if myosin else k.solves) and k.kept > 0
    k._flush()
    A, n = net.operator, k.kept
    Y, L, G = k._Y[:, :n], k._L[:, :n], k._G[:n, :n]
    assert np.abs(A @ Y - L).max() < 1e-10 * np.abs(L).max()
    assert np.abs(G - Y.T @ L).max() < 1e-9 * np.abs(G).max()


def test_the_recycled_model_uses_the_most_recent_columns_its_work_allows():
    """The model of the recycled start takes the m most recent kept columns with 2N m² ≤ MODEL_WORK
    (all of them where that allows), also once the store has wrapped around, and still starts the
    solver close: the answer is the direct solve's to the tolerance."""
    s = scene([straight(n=12)])
    k = Krylov(rank=8)
    n2 = 24
    k.MODEL_WORK = 3.5**2 * n2  # m = 3
    _run(s, k, steps=30)
    assert k.kept == 8 and k._harvested > 8  # wrapped around
    cap = k._Y.shape[1]
    recent = {(k._next - 1 - i) % cap for i in range(3)}
    assert set(k._model_columns(n2).tolist()) <= recent
    k.MODEL_WORK = 1e12
    assert np.array_equal(k._model_columns(n2), k._independent_columns())
    k.MODEL_WORK = 3.5**2 * n2
    args, opts = pieces(s)
    ref, out = exact(args, opts), k(**args, **opts, tol=1e-10)
    assert opts["dt"] * np.linalg.norm(out.U - ref.U) / np.linalg.norm(opts["X"] + opts["dt"] * ref.U) < 1e-9


def test_krylov_store_grows_as_it_fills_with_the_same_answers():
    """The store starts narrow and doubles as GMRES columns are harvested (P Y then costs only the
    width in use): bit for bit the run of a store preallocated at its capacity, through a pickle
    and restart data too. Where the first solves are kept as well (no myosin load), a column comes every call, and
    the store is made whole at once."""
    s = scene([straight(n=12)])
    net = pieces(s)[0]["network"]
    myosin = 1e-6 * np.random.default_rng(1).normal(size=net.n_dofs)  # a myosin load: only GMRES columns kept
    narrow, wide = Krylov(rank=30), Krylov(rank=30)
    narrow.FIRST_WIDTH, wide.FIRST_WIDTH = 2, 30
    a, b = _run(s, narrow, steps=12, base=myosin), _run(s, wide, steps=12, base=myosin)
    assert a == b and narrow.kept == wide.kept > 2
    assert narrow.kept <= narrow._Y.shape[1] < 30 == wide._Y.shape[1]  # grown to what it holds, not further
    args, opts = pieces(s)
    x, y, *z = (k(**args, **opts, tol=1e-10) for k in (narrow, wide, *copies(narrow)))
    assert np.array_equal(x.U, y.U) and x.iterations == y.iterations
    assert all(np.array_equal(x.U, c.U) and x.iterations == c.iterations for c in z)
    assert narrow._Y.shape[1] == 30  # the first solve kept: the store made whole


def test_krylov_with_a_full_store_pickles_and_continues_identically():
    """A checkpoint of a full store (every slot in use, written without a copy) resumes bit for bit,
    through a pickle and through restart data."""
    s = scene([straight(n=12)])
    k = Krylov(rank=5)
    _run(s, k, steps=60)  # the recycled start leaves most steps without a GMRES step
    assert k.kept == 5
    args, opts = pieces(s)
    for again in copies(k):
        assert again._Y is not k._Y and np.array_equal(again._Y, k._Y) and np.array_equal(again._G, k._G)
    a, *others = (c(**args, **opts, tol=1e-10) for c in (k, *copies(k)))
    assert all(np.array_equal(a.U, b.U) and a.iterations == b.iterations for b in others)


def test_krylov_preconditioner_pickles_and_refactors_identically():
    s = scene([straight(motion="slip", radius=0.003)])
    k = Krylov()
    _run(s, k, steps=6)
    pre = k._cache["apply"]
    x = np.random.default_rng(0).normal(size=pre.C.shape[0])
    for again in copies(pre):
        assert np.array_equal(again(x), pre(x))


def test_passive_fibers_take_one_network_solve_in_every_scheme():
    """Fibers without forces keep a dashpot pattern full of zeros (here with implicit stiff forces
    and the slip law, as a cell-outline study's myosin pre-run has them): one solve is exact."""
    passive = dict(KE=0.0, xi=0.0, Fs=0.0, adhesion={"k": 0.0, "nodes": "ends"})
    for fibers in ([straight(), straight("g", y=0.31)], [straight(motion="slip", radius=0.003)]):
        args, opts = pieces(scene([{**f, **passive} for f in fibers], stiff="implicit"))
        # the time loop's dashpot keeps the active fibers' pattern (femfib.fibers.FiberSet)
        C = pieces(scene(fibers, stiff="implicit"))[0]["C"].copy()
        C.data[:] = 0.0
        args["C"] = C
        assert C.nnz > 0
        # the network flows (a myosin load stands in): the fibers move with it
        args["base"] = np.random.default_rng(1).normal(size=args["network"].n_dofs)
        u = args["network"].solve(args["base"] + args["P"].T @ args["F_pos"])
        U = args["P"] @ u + (0.0 if opts["slip"] is None else opts["slip"] * args["F_pos"])
        for method in (FPI(), Implicit(), Krylov()):
            out = method(**args, **opts, tol=1e-10)
            assert out.iterations == 1, type(method).__name__
            assert np.abs(U).max() > 1e-3 and np.allclose(out.U, U, rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("slip", [False, True])
def test_krylov_shape_block_with_crowded_nodes(slip):
    """Two fibers on top of each other: P has repeated rows, so P A Pᵀ and P Pᵀ are singular. The
    load-shape block still factors and gives a finite preconditioner, and the coupling agrees with
    the direct solve in fewer solves than one mobility."""
    from femfib.coupling.krylov import _shape_block

    extra = dict(motion="slip", radius=0.003) if slip else {}
    s = scene([straight(**extra), straight("g", **extra)])
    args, opts = pieces(s)
    P, C, net = args["P"], args["C"], args["network"]
    E = (P @ P.T).tocsr()
    F = ((P @ net.operator) @ P.T).tocsr()
    assert np.linalg.matrix_rank(F.toarray()) < F.shape[0]
    a = np.random.default_rng(0).normal(size=P.shape[0])
    x, w = _shape_block(E, F, C, opts["slip"])(a)
    assert np.all(np.isfinite(x)) and np.all(np.isfinite(w))
    ref = exact(args, opts)
    out = Krylov()(**args, **opts, tol=1e-10)
    err = opts["dt"] * np.linalg.norm(out.U - ref.U) / np.linalg.norm(opts["X"] + opts["dt"] * ref.U)
    assert err < 1e-9, err
    assert out.iterations < 2 * len(opts["X"]) + 1


def test_velocity_history_extrapolates_quadratically_where_that_has_been_closer():
    from femfib.coupling.base import EXTRAPOLATE_TOL, VelocityHistory

    history = VelocityHistory()
    velocity = lambda t: np.array([1.0 + 2.0 * t + 3.0 * t**2, -t * t])  # quadratic in time
    assert np.array_equal(history.start(velocity(0.0), 1e-9, 1.0), velocity(0.0))  # nothing known yet
    for t in (0.0, 1.0):
        history.remember(velocity(t), 1.0)
    assert np.allclose(history.start(velocity(1.0), 1e-9, 1.0), 2 * velocity(1.0) - velocity(0.0))  # linear
    history.remember(velocity(2.0), 1.0)
    linear = 2 * velocity(2.0) - velocity(1.0)
    assert np.allclose(history.start(velocity(2.0), 1e-9, 1.0), linear)  # quadratic not yet compared
    history.remember(velocity(3.0), 1.0)  # the quadratic one would have hit it, the linear one not
    assert np.allclose(history.start(velocity(3.0), EXTRAPOLATE_TOL, 1.0), velocity(4.0))  # exact for a quadratic
    assert np.allclose(history.start(velocity(3.0), 1e-9, 2.0), 2 * velocity(3.0) - velocity(2.0))  # uneven: linear
    assert np.array_equal(history.start(velocity(3.0), 10 * EXTRAPOLATE_TOL, 1.0), velocity(3.0))  # loose: none
    assert np.array_equal(history.start(np.zeros(4), 1e-9, 1.0), np.zeros(4))  # a new node count (an ablation)
    history.remember(np.ones(4), 1.0)
    assert np.array_equal(history.start(np.ones(4), 1e-9, 1.0), np.ones(4))  # older levels of another shape unused
    for again in copies(history):
        assert [U.tolist() for U in again.levels] == [U.tolist() for U in history.levels]
        assert again.misses == history.misses and again.steps == history.steps


def test_velocity_history_keeps_the_linear_start_where_the_quadratic_one_missed_more():
    from femfib.coupling.base import VelocityHistory

    history = VelocityHistory()
    noise = np.array([1e-3, -1e-3])  # velocities linear in time with alternating errors (accepted iterates)
    for n in range(8):
        history.remember(np.array([1.0 + n, 2.0]) + (-1) ** n * noise, 1.0)
    U = history.levels[0]
    assert np.allclose(history.start(U, 1e-9, 1.0), 2 * U - history.levels[1])


def test_a_coupler_pickled_before_the_velocity_history_resumes_with_its_last_velocities():
    for method in (Krylov(), Implicit()):
        state = dict(method.__dict__)
        del state["history"]
        state["U_last"], state["U_older"] = np.ones(2), np.zeros(2)
        old = type(method).__new__(type(method))
        old.__setstate__(state)
        assert np.array_equal(old.history.start(np.ones(2), 1e-9, 1e-3), 2 * np.ones(2))  # linear from the two


def test_quadratic_start_meets_a_tight_tolerance_with_one_solve_on_some_steps():
    # measured on this fiber at tol 1e-9 over 30 steps: 2.03 solves a step from the linear start, 1.57
    # from the quadratic one
    s = scene([straight(n=40)])
    method = Krylov()
    _, per_step = _run(s, method, steps=30)
    assert per_step < 1.9, per_step


def test_recycled_start_leaves_most_tight_steps_at_one_solve():
    # measured on this fiber at tol 1e-9 over 30 steps: 1.63 solves a step from the extrapolated
    # start, 1.17 from the recycled Galerkin model's (the first three steps have no model yet)
    s = scene([straight(n=40)])
    _, extrapolated = _run(s, Krylov(recycled_start=False), steps=30)
    _, recycled = _run(s, Krylov(), steps=30)
    assert recycled < 1.3 < extrapolated, (recycled, extrapolated)


def test_recycled_start_takes_whichever_start_has_been_closest():
    """Of the extrapolated velocity and the model's with its defect extrapolated quadratically or
    linearly, the start is the one whose misses over the last levels sum to the least; a level
    kept before the linear model was compared (two misses) counts as a miss of the linear one."""
    from femfib.coupling.krylov import RecycledStart

    n2 = 4
    ext, quad, lin = np.full(n2, 1.0), np.full(n2, 2.0), np.full(n2, 3.0)
    r = RecycledStart()
    r._model_start = lambda *a: np.column_stack([quad, lin])

    def take(misses):
        r.misses = misses
        return r.start(None, None, None, None, None, None, ext)

    assert np.array_equal(take(()), quad)  # nothing compared yet: the quadratic model
    assert np.array_equal(take(((1.0, 2.0, 3.0), (1.0, 2.0, 3.0))), ext)
    assert np.array_equal(take(((3.0, 1.0, 2.0), (3.0, 1.0, 2.0))), quad)
    assert np.array_equal(take(((3.0, 2.0, 1.0), (3.0, 1.0, 1.5))), lin)
    assert np.array_equal(take(((3.0, 1.0, 1.0),)), quad)  # a tie: the quadratic one
    assert np.array_equal(take(((3.0, 1.0), (3.0, 1.0, 0.1))), quad)  # a two-miss level: no linear one then
    assert np.array_equal(take(((1.0, 3.0), (1.0, 3.0))), ext)
    # and the misses of the next level are measured for all three starts
    r.misses = ()
    r.start(None, None, None, None, None, None, ext)
    r.remember(None, np.zeros(n2), lin, None, 1.0, radius=1.0)
    assert r.misses == ((4.0, 2.0, 0.0),)


def test_recycled_start_solves_the_model_with_slip_as_a_dense_solve_does():
    from femfib.coupling.krylov import _model_solve

    rng = np.random.default_rng(3)
    n2, k = 12, 4
    Q = rng.normal(size=(n2, k))
    Y = rng.normal(size=(k, k))
    G = Y @ Y.T + k * np.eye(k)
    D = sp.diags(rng.uniform(0.5, 1.0, n2 - 1))
    Dm = sp.diags([np.ones(n2 - 1), -np.ones(n2 - 1)], [0, 1], shape=(n2 - 1, n2))
    C = (Dm.T @ D @ Dm).tocsr()
    rhs = rng.normal(size=n2)
    for slip in (None, rng.uniform(0.1, 0.3, n2)):
        M = Q @ np.linalg.solve(G, Q.T) + (0 if slip is None else np.diag(slip))
        want = np.linalg.solve(np.eye(n2) + M @ C.toarray(), rhs)
        assert np.allclose(_model_solve(Q, G, C, slip, rhs), want, rtol=1e-10, atol=1e-12)


def test_auto_skips_the_direct_trial_where_krylov_mostly_takes_one_solve():
    # 20 Krylov calls of 1.75 solves (15 of them past their first solve), 180 calls left, a
    # 60-solve set-up: the direct solver could win back nothing (it too needs two solves where
    # the Krylov solver's first one missed, 1.75 a step at best), so it is not tried
    auto = AutoImplicit(trial=20)
    auto.solve_flops, auto.n_unknowns, auto.expected_calls, auto._calls = 1e30, 120, 201, 21
    auto.cost = {"krylov": [35.0, 20, 35], "direct": [0.0, 0, 0]}
    auto.krylov_repeats = 15
    auto._decide()
    assert auto.method_used == "krylov" and auto.decided
    many = AutoImplicit(trial=20)  # the same trial with most first solves missing by far (3 GMRES steps)
    many.solve_flops, many.n_unknowns, many.expected_calls, many._calls = 1e30, 120, 201, 21
    many.cost = {"krylov": [80.0, 20, 80], "direct": [0.0, 0, 0]}
    many.krylov_repeats = 20
    many._decide()
    assert many.method_used == "direct" and not many.decided  # 180 × (4 − 2) = 360 > 60: worth a trial


def test_auto_counts_the_direct_set_up_again_for_each_refresh_the_nodes_force():
    # the trial of the issue-26 ring: 4.5 solves a step against at best 2, 80 steps left, 376 columns
    # (188 solves' worth): tried while the nodes stand still, not where they would move the 4 spacings
    # after which the direct solver's mobility is stale in 40 steps (two more set-ups)
    def decided(step):
        auto = AutoImplicit(trial=20)
        auto.solve_flops, auto.n_unknowns, auto.expected_calls, auto._calls = 1e30, 376, 101, 21
        auto.cost, auto.krylov_repeats = {"krylov": [90.0, 20, 90], "direct": [0.0, 0, 0]}, 20
        X0 = np.zeros(376)
        auto.trial_drift = (X0, X0 + 19 * step, 0.01)
        auto._decide()
        return auto.method_used

    assert decided(0.0) == "direct"
    assert decided(1e-3) == "krylov"


@pytest.mark.parametrize("case", list(CASES))
def test_krylov_keeps_a_newton_step_past_the_accepted_iterate_at_a_tight_tol(case):
    """The next starts are extrapolated from the kept levels: at a tight tol (≤ 1e-6) the level kept
    is one preconditioned Newton step past the accepted iterate, closer to the exact solution than the
    returned Picard image G(U) (measured: 3–16× closer on these cases at tol 1e-7); at a loose tol it
    is G(U) itself, as before."""
    args, opts = pieces(CASES[case])
    ref = exact(args, opts)
    tight = Krylov()
    out = tight(**args, **opts, tol=1e-7)
    kept = tight.history.levels[0]
    assert np.linalg.norm(kept - ref.U) < 0.5 * np.linalg.norm(out.U - ref.U)
    loose = Krylov()
    out = loose(**args, **opts, tol=1e-5)
    assert np.array_equal(loose.history.levels[0], out.U)
