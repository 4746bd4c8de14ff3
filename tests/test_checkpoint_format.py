"""restart.npz is data: every field of State, Snapshot and FiberState round-trips through it (a field
added without support fails here), a value it cannot carry is refused when written, naming the field,
every coupler comes back with every attribute and continues bit for bit, and nothing in femfib reads a
pickle."""

from __future__ import annotations

import ast
import dataclasses
import io
import math
import zipfile
from pathlib import Path

import numpy as np
import pytest
import scipy.sparse as sp
import skfem

import femfib
from femfib import fibers as fib
from femfib.coupling import coupler_kind
from femfib.fibers.state import FiberState
from femfib.io.checkpoint import RestartDataError, data_bytes, read_data, read_restart, restart_bytes
from femfib.io.output import resolved_toml
from femfib.scene.data import Fiber
from femfib.stepping.stepper import Snapshot, State, Stepper

PACKAGE = Path(femfib.__file__).resolve().parent


def scene_dict(**solver) -> dict:
    return {
        "name": "data",
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"d0": 0.002, "bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]},
        "fiber": [
            {
                "name": "f",
                "points": [[0.2, 0.2], [0.8, 0.2]],
                "n_points": 12,
                "Fs": 0.5,
                "xi": 0.05,
                "KB": 0.001,
                "adhesion": {"k": 50.0, "nodes": "ends"},
            },
            # a ring, cut open by the event: its piece's constants replace the name and closed
            dict(name="ring", points=[[0.5, 0.6], [0.65, 0.75], [0.5, 0.9], [0.35, 0.75]], closed=True, n_points=12)
            | {"Fs": 0.5, "xi": 0.05},
        ],
        "event": [{"time": 0.01, "ablate": {"fiber": "ring", "after_node": 3, "remove": 2}}],
        "time": {"dt": 1e-3, "end": 0.04, "save_every": 0.01},
        "solver": {"grid": 16, "coupling": "implicit", "stiff_forces": "implicit", **solver},
    }


def through_restart_file(snapshot: Snapshot, scene) -> Snapshot:
    """A snapshot written to restart.npz's bytes and read back as femfib restart reads it."""
    raw = restart_bytes({"snapshot": snapshot}, scene, resolved_toml(scene))
    _, resume = read_restart(raw)
    return resume["snapshot"]


def assert_same(a, b, path="value"):
    """Equal in type and value, all the way down (arrays bit for bit, NaN equal to NaN)."""
    if coupler_kind(a) is not None:
        assert coupler_kind(a) == coupler_kind(b), path
        if hasattr(a, "state_arrays"):
            assert_same(a.state_arrays(), b.state_arrays(), f"{path}.state")
        return
    assert type(a) is type(b), f"{path}: {type(a).__name__} came back as {type(b).__name__}"
    if isinstance(a, np.ndarray):
        assert a.dtype == b.dtype and a.shape == b.shape, path
        assert np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"), path
    elif sp.issparse(a):
        assert a.shape == b.shape, path
        for k in ("data", "indices", "indptr"):
            assert np.array_equal(getattr(a, k), getattr(b, k)), f"{path}.{k}"
    elif isinstance(a, skfem.Mesh):
        for k in ("doflocs", "t", "_boundaries", "_subdomains"):
            assert_same(getattr(a, k), getattr(b, k), f"{path}.{k}")
    elif isinstance(a, Fiber):
        assert a == b, path
    elif dataclasses.is_dataclass(a):
        for f in dataclasses.fields(a):
            assert_same(getattr(a, f.name), getattr(b, f.name), f"{path}.{f.name}")
    elif isinstance(a, dict):
        assert list(a) == list(b), path
        for k in a:
            assert_same(a[k], b[k], f"{path}[{k!r}]")
    elif isinstance(a, (tuple, list)):
        assert len(a) == len(b), path
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, f"{path}[{i}]")
    elif isinstance(a, (float, np.floating)) and math.isnan(a):
        assert math.isnan(b), path
    else:
        assert a == b, f"{path}: {a!r} came back as {b!r}"


def assert_every_field_set(obj):
    """Every field with a default holds another value here, so that the round trip covers it."""
    for f in dataclasses.fields(obj):
        if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
            continue
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        value = getattr(obj, f.name)
        same = np.array_equal(value, default) if isinstance(value, np.ndarray) else value == default
        assert not same, (
            f"{type(obj).__name__}.{f.name} keeps its default in this test: give it another value, so that "
            "restart.npz is shown to carry it"
        )


def every_field_snapshot():
    """A Snapshot of a run of the scene (its coupler used), whose State and fibers set every field."""
    scene = femfib.load_scene(scene_dict(implicit_solver="krylov", tol=1e-9))
    stepper = Stepper(scene)
    for state in stepper:
        if state.step == 20:
            break
    ring = fib.initial_state(scene.fibers[1])
    piece = fib.ablate(ring, 3)[0]  # params: the ring's, with name "ring.0" and closed = False
    X = piece.X
    fiber = FiberState(
        name="ring.0",
        X=X,
        dq=np.full(len(X), 0.01),
        params=piece.params,
        adhesion_nodes=(0, 2),
        Z=X[[0, 2]] + 0.001,
        adhesion_k=25.0,
        adhesion_along_length=True,
        closed=True,
    )
    mesh = skfem.MeshTri().refined(2).with_boundaries({"left": lambda x: x[0] < 1e-12})
    full = State(
        t=0.125,
        step=7,
        u=state.u,
        m=state.m,
        b=state.b,
        fibers=(state.fibers[0], fiber),
        U=(np.ones_like(state.fibers[0].X), np.full_like(X, -0.5)),
        iterations=3,
        steady=True,
        events=("ablate ring after node 3",),
        dt=2.5e-3,
        substeps=2,
        save=False,
        rejected=4,
        outflow=1e-7,
        dt_solved=5e-3,
        mesh=mesh,
        outline={"remeshes": 2, "after_remesh": np.float64(0.61)},
    )
    snap = dataclasses.replace(
        stepper.snapshot(),
        state=full,
        applied={0, 3},
        h=1.5e-3,
        m_ref=state.m * 0.5,
        t_ref=0.1,
        accepted=11,
        rejected=2,
        coupling_boost=0.3,
        theta=0.5,
        stiff_choice={"choice": "implicit", "rate": math.nan, "reason": "adaptive", "solves": 0},
    )
    return scene, snap


def test_every_field_of_state_snapshot_and_fiber_state_round_trips():
    scene, snap = every_field_snapshot()
    for obj in (snap, snap.state, snap.state.fibers[1]):  # (fibers[0] is as the run left it)
        assert_every_field_set(obj)
    assert snap.state.fibers[1].params.name == "ring.0" and scene.fibers[1].closed  # a piece's constants
    back = through_restart_file(snap, scene)
    assert_same(snap, back, "snapshot")
    assert back.state.fibers[1].params == dataclasses.replace(scene.fibers[1], name="ring.0", closed=False)
    assert back.state.fibers[0].params is not None and not back.state.fibers[0].X.flags.writeable


def test_a_value_restart_data_cannot_carry_is_refused_when_written_naming_it():
    scene, snap = every_field_snapshot()
    cases = [
        (dataclasses.replace(snap.state, outline={"record": object()}), r"snapshot\.state\.outline\.record"),
        (dataclasses.replace(snap.state, mesh=lambda: None), r"snapshot\.state\.mesh"),
        (
            dataclasses.replace(snap.state, events=(np.array([None]),)),
            r"snapshot\.state\.events\[0\]: an array of object",
        ),
        (dataclasses.replace(snap.state, u=np.ma.masked_array(np.ones(2))), r"snapshot\.state\.u"),
    ]
    for state, where in cases:
        with pytest.raises(RestartDataError, match=where):
            restart_bytes({"snapshot": dataclasses.replace(snap, state=state)}, scene, resolved_toml(scene))
    stranger = dataclasses.replace(snap.state.fibers[0], params=dataclasses.replace(scene.fibers[0], KE=9.0))
    state = dataclasses.replace(snap.state, fibers=(stranger,))
    with pytest.raises(RestartDataError, match=r"fibers\[0\]\.params: the constants of fiber 'f'"):
        restart_bytes({"snapshot": dataclasses.replace(snap, state=state)}, scene, resolved_toml(scene))


COUPLINGS = {
    "explicit": dict(coupling="explicit", stiff_forces="explicit"),
    "fpi": dict(coupling="fpi", stiff_forces="explicit"),
    "fpi-velocity": dict(coupling="fpi", stiff_forces="explicit", tol_measure="velocity"),
    "direct": dict(implicit_solver="direct"),
    "krylov-tight": dict(implicit_solver="krylov", tol=1e-9),
    "auto-implicit": dict(implicit_solver="auto"),
    "auto": dict(coupling="auto", stiff_forces="auto"),
}


@pytest.mark.parametrize("name", list(COUPLINGS))
def test_every_coupler_comes_back_whole_and_continues_bit_for_bit(name):
    """Stopped halfway (after the ring's cut), written and read as restart does, each coupler holds
    every attribute it had and the run goes on to the same states, bit for bit."""
    d = scene_dict(**COUPLINGS[name])
    if name.startswith("fpi") or name == "explicit":
        for f in d["fiber"]:
            f.update(xi=0.0, Fs=0.05)  # within FPI's reach
    scene = femfib.load_scene(d)
    whole = list(Stepper(scene))
    first = Stepper(scene)
    for state in first:
        if state.step == len(whole) // 2:
            break
    snap = first.snapshot()
    back = through_restart_file(snap, scene)
    assert_same(snap.scheme, back.scheme, name)
    assert coupler_kind(back.scheme) == coupler_kind(first.scheme)
    rest = list(Stepper(scene, resume=back))
    assert len(rest) == len(whole) - len(whole) // 2 - 1
    for a, b in zip(whole[len(whole) // 2 + 1 :], rest):
        assert a.t == b.t and a.iterations == b.iterations
        assert np.array_equal(a.u, b.u) and np.array_equal(a.m, b.m)
        for fa, fb in zip(a.fibers, b.fibers):
            assert fa.name == fb.name and np.array_equal(fa.X, fb.X)


def test_the_file_is_plain_npz_with_json_and_toml_inside():
    """What the restart how-to says: members meta (JSON), scene (TOML), arrays named by their place."""
    import json
    import tomllib

    scene, snap = every_field_snapshot()
    raw = restart_bytes({"snapshot": snap}, scene, resolved_toml(scene))
    with zipfile.ZipFile(io.BytesIO(raw)) as z:
        names = z.namelist()
    assert names[:2] == ["meta.npy", "scene.npy"] and "resume.snapshot.state.u.npy" in names
    with np.load(io.BytesIO(raw), allow_pickle=False) as z:
        meta = json.loads(z["meta"].tobytes())
        assert meta["format"] == 1 and "snapshot" in meta["data"]
        assert meta["data"]["snapshot"]["$dataclass"][0] == "Snapshot"
        assert tomllib.loads(z["scene"].tobytes().decode())["name"] == "data"
        assert all(z[k].dtype != object for k in z.files)
    tree = {"a": (1, 2.5, np.float32(0.1)), 3: {"$x": None}, "s": {1, 2}, "m": sp.csr_matrix(np.eye(3))}
    assert_same(tree, read_data(data_bytes(tree)))


def test_nothing_in_femfib_unpickles():
    """No module imports pickle (or its relatives) and every np.load says allow_pickle=False."""
    banned = {"pickle", "cPickle", "dill", "cloudpickle", "shelve", "marshal", "joblib"}
    for path in PACKAGE.rglob("*.py"):
        tree = ast.parse(path.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                assert not {a.name.split(".")[0] for a in node.names} & banned, path
            elif isinstance(node, ast.ImportFrom) and node.module:
                assert node.module.split(".")[0] not in banned, path
            elif isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute) and node.func.attr == "load":
                base = node.func.value
                if isinstance(base, ast.Name) and base.id in ("np", "numpy"):
                    kw = {k.arg: k.value for k in node.keywords}
                    flag = kw.get("allow_pickle")
                    assert isinstance(flag, ast.Constant) and flag.value is False, f"{path}:{node.lineno}"
