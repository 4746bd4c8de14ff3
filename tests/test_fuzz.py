"""Malformed scenes never crash: `load_scene` raises only SceneError and `validate` never raises; every
error names its key. Property-based (hypothesis): wrong types, missing and unknown keys, extreme and
non-finite numbers, degenerate geometry, mutated from valid scenes of every kind."""

import copy

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from femfib import load_scene
from femfib.scene.checks import SceneError
from femfib.validate import validate

SPOT = {"gaussian": {"center": [0.5, 0.5], "width": 0.1, "amplitude": 1.0}}
BASES = [
    {
        "name": "spot",
        "network": {"mu": 0.6, "lam": 0.4, "zeta": 1.0},
        "myosin": {"alpha": 1.0, "beta": 1.0, "d0": 0.001, "bound": [SPOT], "free": [SPOT]},
        "time": {"dt": 1e-3, "end": 0.01, "save_every": 0.005, "steady_tol": 1e-4, "steady_window": 0.2},
        "solver": {"method": "fd", "grid": 16, "coupling": "fpi", "tol": 1e-5, "max_iterations": 50},
    },
    {
        "name": "fiber",
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [
            {
                "name": "a",
                "points": [[0.125, 0.1], [0.875, 0.1]],
                "n_points": 20,
                "rest_length": 0.75,
                "KE": 2.0,
                "KB": 0.01,
                "xi": 0.018,
                "Fs": 0.5,
                "v0": 15.0,
                "adhesion": {"k": 100.0, "nodes": "ends"},
            }
        ],
        "event": [{"time": 0.005, "ablate": {"fiber": "a", "after_node": 9, "remove": 1}}],
        "time": {"dt": 1e-3, "end": 0.01},
        "solver": {"method": "fd", "grid": 16, "coupling": "implicit", "stiff_forces": "implicit"},
    },
    {
        "name": "isolated",
        "fiber": [
            {
                "name": "b",
                "points": [[0.2, 0.5], [0.5, 0.6], [0.8, 0.5]],
                "n_points": 12,
                "drag": 0.01,
                "KE": 4.0,
                "closed": False,
            }
        ],
        "time": {"dt": 1e-4, "end": 0.001},
    },
    {
        "name": "fem-poly",
        "domain": {"shape": "polygon", "points": [[0, 0], [1, 0], [1, 1], [0, 1]]},
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [SPOT]},
        "solver": {"method": "fem", "mesh_size": 0.1, "order": 2, "myosin_order": 0},
        "time": {"dt": 1e-3, "end": 0.002},
    },
    {
        "name": "disk",
        "domain": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5},
        "network": {"mu": 0.6},
        "fiber": [{"name": "c", "points": [[0.3, 0.5], [0.7, 0.5]], "n_points": 10, "motion": "slip", "radius": 0.01}],
        "solver": {"method": "fem", "mesh_size": 0.1},
        "time": {"dt": 1e-3, "end": 0.002},
    },
    {
        "name": "adaptive",
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [SPOT], "free": [SPOT]},
        "fiber": [{"name": "d", "points": [[0.2, 0.2], [0.8, 0.2]], "n_points": 12, "Fs": 0.5}],
        "time": {
            "dt": 1e-3,
            "end": 0.01,
            "save_every": 0.005,
            "adaptive": {"tol": 1e-3, "dt_min": 1e-5, "dt_max": 0.01},
        },
        "solver": {"method": "fd", "grid": 16, "coupling": "implicit"},
    },
    {
        "name": "ellipse",
        "domain": {"shape": "ellipse", "center": [0.5, 0.5], "semi_axes": [0.5, 0.3], "angle": 0.3},
        "network": {"mu": 0.6},
        "myosin": {"bound": {"uniform": {"amplitude": 1.0}}},
        "solver": {"method": "fem", "mesh_size": 0.1},
        "time": {"dt": 1e-3, "end": 0.002},
    },
]

numbers = st.one_of(
    st.integers(min_value=-(10**20), max_value=10**20),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0, 0.0, -0.0, 1e-300, -1e-300, 1e300, 1e308, 5e-324, 1e9, 1e-9, 100000, 10**8, 2**63]),
)
points = st.lists(st.lists(numbers, min_size=0, max_size=3), min_size=0, max_size=5)
degenerate = st.sampled_from(
    [
        [[0.5, 0.5], [0.5, 0.5]],
        [[0.1, 0.1], [0.1, 0.1], [0.1, 0.1]],
        [[0, 0], [1, 1], [2, 2]],
        [[0, 0], [1, 0], [0, 1], [1, 1]],
        [[2.0, 2.0], [3.0, 3.0]],
        [[0.5, 0.5], [0.5 + 1e-17, 0.5]],
        [[-1, 0.5], [0.5, 0.5]],
        [[0, 0], [1e-13, 0], [0, 1e-13]],
    ]
)
leaves = st.one_of(
    numbers,
    st.booleans(),
    st.text(max_size=8),
    points,
    degenerate,
    st.none(),
    st.builds(dict),
    st.builds(list),
    st.dictionaries(st.text(max_size=4), numbers, max_size=2),
    st.lists(numbers, max_size=3),
)


def _paths(d, prefix=()):
    out = []
    if isinstance(d, dict):
        for k, v in d.items():
            out.append(prefix + (k,))
            out += _paths(v, prefix + (k,))
    elif isinstance(d, list):
        for i, v in enumerate(d):
            out.append(prefix + (i,))
            out += _paths(v, prefix + (i,))
    return out


def _get_parent(d, path):
    for p in path[:-1]:
        d = d[p]
    return d


@st.composite
def mutated_scenes(draw):
    scene = copy.deepcopy(draw(st.sampled_from(BASES)))
    for _ in range(draw(st.integers(1, 4))):
        paths = _paths(scene)
        action = draw(st.sampled_from(["replace", "replace", "replace", "delete", "unknown"]))
        if not paths or not isinstance(scene, dict):
            break
        path = draw(st.sampled_from(paths))
        parent = _get_parent(scene, path)
        if action == "replace":
            parent[path[-1]] = copy.deepcopy(draw(leaves))
        elif action == "delete":
            if isinstance(parent, dict):
                del parent[path[-1]]
            else:
                parent.pop(path[-1])
        elif isinstance(parent, dict):
            parent[draw(st.sampled_from(["mu ", "Mu", "size2", "wdith", "shape", "bogus"]))] = copy.deepcopy(
                draw(leaves)
            )
    return scene


def _names_a_key(message: str) -> bool:
    return "scene key '" in message


@settings(max_examples=1200, deadline=None, suppress_health_check=list(HealthCheck), derandomize=True)
@given(mutated_scenes())
def test_malformed_scenes_never_crash(scene):
    try:
        load_scene(copy.deepcopy(scene))
    except SceneError as e:
        assert _names_a_key(str(e)), str(e)
    loaded, findings = validate(copy.deepcopy(scene))
    for f in findings:
        assert f.key, str(f)
        assert "\n" not in str(f)
    if loaded is None:
        assert any(f.level == "error" for f in findings)


@pytest.mark.parametrize(
    "over, key",
    [
        ({"fiber": [{"name": "a", "points": [[2.0, 0.5], [3.0, 0.5]], "n_points": 10}]}, "fiber[0].points"),
        ({"fiber": [{"name": "a", "points": [[0.5, 0.5], [0.5, 0.5]], "n_points": 10}]}, "fiber[0].points"),
        ({"fiber": [{"name": "a", "points": [[0.5, 0.5], [0.5 + 1e-9, 0.5]], "n_points": 1000}]}, "fiber[0].n_points"),
        ({"solver": {"method": "fd", "grid": 100000}}, "solver.grid"),
        ({"solver": {"method": "fem", "mesh_size": 1e-5}}, "solver.mesh_size"),
        ({"time": {"dt": 100.0, "end": 1.0}}, "time.dt"),
        ({"network": {"mu": 0.6, "zeta": 1e-300}}, "network.zeta"),
    ],
)
def test_validate_catches_what_used_to_crash(over, key):
    scene = copy.deepcopy(BASES[0])
    scene.update(over)
    _, findings = validate(scene)
    errors = [f for f in findings if f.level == "error"]
    assert [f.key for f in errors] == [key], findings
    if key.startswith("solver."):
        assert "GiB" in errors[0].message and "this machine has" in errors[0].message


def test_huge_step_count_is_a_warning_with_an_estimated_wall_time():
    scene = copy.deepcopy(BASES[0])
    scene["time"] = {"dt": 1e-3, "end": 1e9}
    _, findings = validate(scene)
    assert [f.level for f in findings] == ["warning"] and findings[0].key == "time.end"
    assert "1e+12 steps" in findings[0].message and "estimated wall time" in findings[0].message


def test_a_good_scene_has_no_findings():
    for base in BASES:
        scene, findings = validate(copy.deepcopy(base))
        assert scene is not None and findings == [], (base["name"], findings)


SUBSTITUTES = [
    3,
    2.5,
    -1,
    10**30,
    1e308,
    float("nan"),
    float("inf"),
    True,
    None,
    "x",
    [],
    [1, 2],
    [[1, 2]],
    {},
    {"a": 1},
    [[0.5, 0.5], [0.5, 0.5]],
]


@pytest.mark.parametrize("base", BASES, ids=[b["name"] for b in BASES])
def test_every_key_replaced_by_every_kind_of_value(base):
    """Exhaustive single substitutions: each key (at every depth) of each base scene by each value."""
    for path in _paths(base):
        for v in SUBSTITUTES:
            scene = copy.deepcopy(base)
            _get_parent(scene, path)[path[-1]] = copy.deepcopy(v)
            try:
                load_scene(copy.deepcopy(scene))
            except SceneError as e:
                assert _names_a_key(str(e)), (path, v, str(e))
            _, findings = validate(scene)
            assert all(f.key for f in findings), (path, v, findings)
