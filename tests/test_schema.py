"""The declarative scene schema (femfib/scene/schema.py): the JSON Schema of a scene file, every error of
a scene at once, and the dataclasses' defaults agreeing with the declarations key by key."""

import dataclasses
import json
import os
import subprocess
import sys
import tomllib

import jsonschema
import pytest

import femfib
from femfib.scene import data, json_schema, schema
from femfib.scene.checks import SceneError
from femfib.validate import validate

SCENE_3D = {
    "name": "spread",
    "domain": {
        "shape": "spread-cell",
        "footprint": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5},
        "height": 0.1,
        "rim": 0.02,
        "layers": 3,
    },
    "network": {"mu": 0.6, "lam": 0.4, "basal_friction": 2.0, "basal_contact": "no-penetration"},
    "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.05], "width": 0.1}}]},
    "fiber": [{"name": "f", "points": [[0.2, 0.5, 0.05], [0.8, 0.5, 0.05]], "n_points": 10}],
    "time": {"dt": 1e-3, "end": 0.01, "adaptive": {"tol": 1e-3}},
    "solver": {"method": "fem", "mesh_size": 0.2, "coupling": "implicit"},
}

TWO_ERRORS = {
    "network": {"mu": -1.0},
    "fiber": [{"name": "a", "points": [[0.2, 0.5], [0.8, 0.5]], "KEE": 2.0}],
}


@pytest.fixture(scope="module")
def validator():
    s = json_schema()
    jsonschema.Draft202012Validator.check_schema(s)
    return jsonschema.Draft202012Validator(s)


@pytest.mark.parametrize("name", sorted(femfib.builtin_scenes()))
def test_json_schema_accepts_every_builtin_scene(validator, name):
    d = tomllib.loads(femfib.builtin_scenes()[name].read_text())
    assert list(validator.iter_errors(d)) == []


def test_json_schema_accepts_a_3d_scene_and_the_scene_is_valid(validator):
    assert list(validator.iter_errors(SCENE_3D)) == []
    assert femfib.load_scene(SCENE_3D).dimension == 3


@pytest.mark.parametrize(
    "table, key, value",
    [
        ("network", "mu", "fast"),
        ("network", "muu", 0.6),
        ("time", "dt", -1.0),
        ("solver", "method", "fdm"),
        ("solver", "grid", 32.5),
    ],
)
def test_json_schema_rejects_wrong_types_values_and_misspelt_keys(validator, table, key, value):
    d = tomllib.loads(femfib.builtin_scenes()["fig2-spot-flow"].read_text())
    d[table][key] = value
    assert list(validator.iter_errors(d)), (table, key, value)
    with pytest.raises(SceneError, match=rf"scene key '{table}\.{key}'"):  # the reader agrees
        femfib.load_scene(d)


def test_every_table_refuses_unknown_keys_and_every_key_is_described():
    s = json_schema()
    tables = [s, *s["$defs"].values()]
    for t in tables:
        assert t["type"] == "object" and t["additionalProperties"] is False, t.get("title")
        assert t.get("description"), t.get("title")
        for name, prop in t["properties"].items():
            desc = prop.get("description", "")
            assert desc and "\n" not in desc, (t.get("title"), name)
    # the TOML names, not the Python ones
    assert {"fiber", "event"} <= set(s["properties"])
    assert {"from", "to", "offset"} == set(s["$defs"]["BoundaryTable"]["properties"])
    assert s["$defs"]["BoundaryTable"]["required"] == ["offset"]
    # the shapes the docs renderer reads: nested tables by $ref, arrays of tables, bounds, choices
    assert s["properties"]["fiber"]["items"] == {"$ref": "#/$defs/FiberTable"}
    net = s["$defs"]["NetworkTable"]["properties"]
    assert net["mu"]["exclusiveMinimum"] == 0 and net["mu"]["default"] == 0.6 and net["lam"]["minimum"] == 0
    assert net["basal_contact"]["enum"] == ["friction", "no-penetration"]
    assert {"$ref": "#/$defs/NetworkTable"} in s["properties"]["network"]["anyOf"]
    assert s["$defs"]["SolverTable"]["properties"]["coupling"]["default"] == "auto"


def test_dataclass_defaults_are_the_declared_ones_key_by_key():
    renamed = {data.Scene: {"fibers": "fiber", "events": "event"}}
    python_only = {data.Scene: {"source"}}
    # keys a scene file must give, which Python code may leave out (the dataclass's own default)
    required_in_files = {(data.BoundaryPath, "offset"), (data.Ablation, "fiber"), (data.Ablation, "after_node")}
    required_in_files |= {(data.Event, "time"), (data.Protrusion, "speed")}
    required_in_files |= {(data.Reinforcement, "threshold"), (data.Reinforcement, "growth")}
    pairs = [(cls, table) for table, cls in data.DATACLASSES.items() if table is not schema.FootprintTable]
    pairs += [(data.Scene, schema.SceneFile)]
    assert {cls for cls, _ in pairs} >= {
        data.Domain,
        data.Network,
        data.Myosin,
        data.Adhesion,
        data.BoundaryPath,
        data.Fiber,
        data.Ablation,
        data.Event,
        data.Adaptive,
        data.Time,
        data.Solver,
    }
    for cls, table in pairs:
        names = renamed.get(cls, {})
        fields = [f for f in dataclasses.fields(cls) if f.name not in python_only.get(cls, set())]
        declared = [n for n in table.model_fields if n not in ("fibers", "events")]
        assert [names.get(f.name, f.name) for f in fields] == declared, cls
        for f in fields:
            decl = table.model_fields[names.get(f.name, f.name)]
            if decl.is_required():
                assert (cls, f.name) in required_in_files, (cls, f.name)
                continue
            got = f.default_factory() if f.default is dataclasses.MISSING else f.default
            want = decl.get_default(call_default_factory=True)
            if isinstance(want, schema.Table):
                want = data.DATACLASSES[type(want)]()
            assert got == want, (cls.__name__, f.name, got, want)
    spot = schema.GaussianTable.model_fields
    assert data.Spot().center == spot["center"].default and data.Spot().width == spot["width"].default


def test_every_error_at_once():
    with pytest.raises(SceneError) as e:
        femfib.load_scene(TWO_ERRORS)
    lines = str(e.value).splitlines()
    assert lines == [
        "scene key 'network.mu': must be > 0, got -1.0",
        "scene key 'fiber[0].KEE': unknown key (did you mean 'KE'?); known keys here: name, points, n_points, "
        "rest_length, KE, KB, xi, Fs, v0, adhesion, drag, closed, motion, radius, boundary, rheology, turnover, "
        "KM, reinforcement",
    ]
    assert [k for k, _ in e.value.problems] == ["network.mu", "fiber[0].KEE"]
    scene, findings = validate(TWO_ERRORS)
    assert scene is None and [(f.level, f.key) for f in findings] == [
        ("error", "network.mu"),
        ("error", "fiber[0].KEE"),
    ]


def test_errors_in_nested_tables_and_array_items_name_their_keys():
    d = {
        "network": {"mu": 0.6},
        "fiber": [
            {"name": "a", "points": [[0.2, 0.5], [0.8, "x"]]},
            {"name": "b", "boundary": {"from": [0.1, 0.1, 0.1], "to": [0.9, 0.9], "offset": -1}},
            {"name": "c", "adhesion": {"nodes": [0, "last"]}},
        ],
        "event": [{"time": 1.0, "ablate": {"fiber": 3, "after_node": 1}}, {"time": -1.0}],
        "time": {"adaptive": {"tol": 0}},
    }
    _, findings = validate(d)
    assert [f.key for f in findings] == [
        "fiber[0].points[1][1]",
        "fiber[1].boundary.offset",
        "fiber[1].boundary.from",
        "fiber[2].adhesion.nodes[1]",
        "event[0].ablate.fiber",
        "event[1].time",
        "time.adaptive.tol",
    ]
    assert all("\n" not in str(f) for f in findings)


def test_replace_lists_every_error_of_the_dataclass():
    with pytest.raises(SceneError) as e:
        dataclasses.replace(femfib.load_scene(SCENE_3D).network, mu=0.0, zeta="a")
    assert [k for k, _ in e.value.problems] == ["network.mu", "network.zeta"]


def femfib_cli(*args, cwd):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "femfib.cli", *map(str, args)], cwd=cwd, capture_output=True, text=True, env=env
    )


def test_validate_command_prints_every_error(tmp_path):
    from femfib.scene.toml import to_toml

    p = tmp_path / "two.toml"
    p.write_text(to_toml(TWO_ERRORS))
    r = femfib_cli("validate", p, cwd=tmp_path)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and r.stdout == "" and len(lines) == 2, r.stderr
    assert lines[0].startswith(f"{p}: error: scene key 'network.mu': must be > 0")
    assert lines[1].startswith(f"{p}: error: scene key 'fiber[0].KEE': unknown key (did you mean 'KE'?)")


def test_schema_command_prints_the_json_schema(tmp_path):
    r = femfib_cli("schema", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr == ""
    assert json.loads(r.stdout) == json_schema()
    assert r.stdout.startswith('{\n  "$schema"')  # indent 2
    r = femfib_cli("schema", "--help", cwd=tmp_path)
    assert r.returncode == 0 and "example" in r.stdout and "femfib schema" in r.stdout
