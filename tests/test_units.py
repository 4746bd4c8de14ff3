"""Quantities with units in scenes and the [units] table (femfib.scene.units), the outputs' units."""

from __future__ import annotations

import ast
import dataclasses
import math
import tomllib
from pathlib import Path
from typing import get_args

import numpy as np
import pytest

import femfib
from femfib.scene import SceneError, parse_scene, scene_to_dict
from femfib.scene.schema import SceneFile, Table
from femfib.scene.units import DIMENSIONLESS, DIMENSIONS, MYOSIN_KEYS, apply_units

EXAMPLE = Path(__file__).resolve().parents[1] / "docs" / "examples" / "plot_19_physical_units.py"


def example_scenes() -> tuple[dict, dict]:
    """The gallery example's two scenes (its PHYSICAL and TWIN strings), read without running it."""
    found = {}
    for node in ast.parse(EXAMPLE.read_text()).body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            if node.targets[0].id in ("PHYSICAL", "TWIN"):
                found[node.targets[0].id] = tomllib.loads(ast.literal_eval(node.value))
    return found["PHYSICAL"], found["TWIN"]


def model_values(scene) -> dict:
    d = scene_to_dict(scene)
    d.pop("units", None)
    d.pop("name")
    return d


def test_the_physical_example_is_its_dimensionless_twin():
    physical, twin = example_scenes()
    a, b = parse_scene(physical), parse_scene(twin)
    assert a.units is not None and b.units is None
    assert model_values(a) == model_values(b)  # exactly: the conversions are rounded to 15 digits


def test_the_physical_example_runs_to_the_same_series_as_its_twin_on_a_tiny_grid():
    physical, twin = example_scenes()
    physical["solver"]["mesh_size"], twin["solver"]["mesh_size"] = "12.5 um", 0.25
    physical["time"]["end"], twin["time"]["end"] = "0.2 s", 0.02
    physical["time"]["save_every"], twin["time"]["save_every"] = "0.1 s", 0.01
    a = femfib.simulate(femfib.load_scene(physical), progress=False)
    b = femfib.simulate(femfib.load_scene(twin), progress=False)
    assert list(a.series) == list(b.series) and len(a.series["time"]) == 3
    for k in a.series:
        np.testing.assert_array_equal(a.series[k], b.series[k], err_msg=k)


def _scene(**tables):
    base = {
        "units": {"length": "50 um", "time": "10 s", "force": "1 nN"},
        "network": {"mu": 0.6},
        "fiber": [{"name": "f", "points": [[0.2, 0.5], [0.8, 0.5]]}],
    }
    for k, v in tables.items():
        if v is None:
            base.pop(k, None)
        elif isinstance(v, dict) and isinstance(base.get(k), dict) and k != "units":
            base[k] = {**base[k], **v}
        else:
            base[k] = v
    return base


@pytest.mark.parametrize(
    "key, value, expected",
    [
        (("domain", "size"), ["50 um", "25 um"], (1.0, 0.5)),
        (("network", "mu"), "0.12 nN*s/um", 0.6),  # μ / (f0 T / R) = μ / (ζ R²) with ζ = f0 T / R³
        (("network", "zeta"), "8e-5 nN*s/um^3", 1.0),
        (("time", "dt"), "20 ms", 0.002),
        (("fiber", "KB"), "2.5 nN*um^2", 0.001),  # K_B / (f0 R²)
        (("fiber", "xi"), "0.35 nN*s", 0.035),  # ξ / (ζ R³) = ξ / (f0 T)
        (("fiber", "v0"), "1.5 1/s", 15.0),  # v0 T
        (("fiber", "Fs"), "50 pN", 0.05),
        (("fiber", "adhesion"), {"k": "2 nN/um", "nodes": "ends"}, 100.0),  # k R / f0
        (("fiber", "adhesion"), {"k": "2 nN", "nodes": "all"}, 2.0),  # along the length: k / f0
        (("myosin", "d0"), "0.25 um^2/s", 0.001),  # d0 T / R²
    ],
)
def test_each_kind_of_quantity_takes_the_papers_scale(key, value, expected):
    data = _scene(myosin={"bound": [{"uniform": {"amplitude": 1.0}}]})
    table, name = key
    if table == "fiber":
        data["fiber"][0][name] = value
    else:
        data.setdefault(table, {})[name] = value
    s = parse_scene(data)
    got = getattr(s.fibers[0] if table == "fiber" else getattr(s, table), name)
    if name == "adhesion":
        got = got.k
    assert got == pytest.approx(expected, rel=1e-14)


def test_a_quantity_of_the_wrong_dimension_is_refused_naming_the_key():
    with pytest.raises(SceneError) as e:
        parse_scene(_scene(network={"mu": "2 s"}))
    assert str(e.value) == (
        "scene key 'network.mu': 2 s has the dimension [time], a 2D viscosity needs [force·time/length]"
    )
    with pytest.raises(SceneError) as e:  # a 3D viscosity in a 2D scene: the thickness is missing
        parse_scene(_scene(network={"lam": "1e3 Pa*s"}))
    assert "network.lam" in str(e.value) and "[force·time/length²]" in str(e.value)


def test_quantities_with_units_need_the_units_table_in_one_line():
    data = _scene(units=None, network={"mu": "0.12 nN*s/um", "lam": "0.1 nN*s/um"})
    with pytest.raises(SceneError) as e:
        parse_scene(data)
    assert e.value.problems == (
        (
            "units",
            "the scene gives quantities with units (network.mu = 0.12 nN*s/um, and 1 more) but no [units] table "
            'of the reference scales to convert them by: add one, e.g. [units] length = "50 um", time = "10 s", '
            'force = "1 nN"',
        ),
    )


@pytest.mark.parametrize(
    "table, key, words",
    [
        ({"length": "50 um", "time": "10 s"}, "units", "give three reference scales"),
        ({"length": "50 um", "force": "1 nN", "stress": "1 nN/um"}, "units", "do not fix"),
        ({"length": "50 s", "time": "10 s", "force": "1 nN"}, "units.length", "a length needs [length]"),
        ({"length": "50 um", "time": "10 s", "force": "1 nN", "speed": "1 um/s"}, "units.speed", "unknown key"),
        ({"length": "50 um", "time": "10 s", "force": "-1 nN"}, "units.force", "must be > 0"),
        ({"length": 50, "time": "10 s", "force": "1 nN"}, "units.length", "quantity with units"),
    ],
)
def test_a_bad_units_table_is_refused(table, key, words):
    with pytest.raises(SceneError) as e:
        parse_scene(_scene(units=table))
    assert e.value.problems[0][0] == key and words in e.value.problems[0][1]


def test_the_scales_follow_from_the_physical_drag_and_contractile_stress():
    s = parse_scene(_scene(units={"length": "50 um", "zeta": "8e-5 nN*s/um^3", "stress": "0.02 nN/um"}))
    sc = s.units.scales
    assert sc["T"].to("s").magnitude == pytest.approx(10.0, rel=1e-12)  # ζR²/(M m0)
    assert sc["f0"].to("nN").magnitude == pytest.approx(1.0, rel=1e-12)  # M m0 R


def test_angles_and_myosin_densities():
    data = _scene(
        units={"length": "50 um", "time": "10 s", "force": "1 nN", "myosin": "100 1/um^2"},
        domain={"shape": "ellipse", "center": [0.5, 0.5], "semi_axes": [0.5, 0.3], "angle": "30 deg"},
        solver={"method": "fem"},
        myosin={"bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1, "amplitude": "250 1/um^2"}}]},
    )
    s = parse_scene(data)
    assert s.domain.angle == pytest.approx(math.pi / 6, rel=1e-14)
    assert s.myosin.bound[0].amplitude == pytest.approx(2.5, rel=1e-14)
    del data["units"]["myosin"]
    with pytest.raises(SceneError, match="myosin.bound\\[0\\].gaussian.amplitude.*give the density scale m0"):
        parse_scene(data)


def test_a_scene_without_units_is_read_as_before():
    data = tomllib.loads(femfib.builtin_scenes()["default"].read_text())
    assert apply_units(data) == (data, None, [], set())
    assert apply_units(data)[0] is data  # not even copied
    scene = femfib.load_scene(femfib.builtin_scenes()["default"])
    assert scene.units is None and "units" not in scene_to_dict(scene)


def test_the_resolved_scene_reads_back_to_the_same_scene_and_check_says_each_conversion(tmp_path, capsys):
    from femfib.cli import main
    from femfib.io.output import resolved_toml

    physical, _ = example_scenes()
    scene = parse_scene(physical)
    again = parse_scene(tomllib.loads(resolved_toml(scene)))
    assert dataclasses.replace(again, source=None) == dataclasses.replace(scene, source=None)
    path = tmp_path / "cell.toml"
    path.write_text(EXAMPLE.read_text().split('PHYSICAL = """')[1].split('"""')[0])
    assert main(["check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "# units: network.mu = 0.12 nN*s/um -> 0.6 (÷ f0·T/R)" in out
    assert "# units: fiber[0].points = [12.5 um, 15 um, 37.5 um, 15 um] -> [0.25, 0.3, 0.75, 0.3] (÷ R)" in out
    assert tomllib.loads(out)["network"]["mu"] == 0.6


def test_a_run_in_physical_units_writes_series_units_and_draws_in_them(tmp_path):
    from femfib.io.units import read_series_units
    from femfib.tools import plots

    physical, _ = example_scenes()
    physical["solver"]["mesh_size"] = "12.5 um"
    physical["time"].update(end="0.1 s", save_every="0.1 s")
    run = femfib.simulate(femfib.load_scene(physical), out=tmp_path / "run", progress=False)
    units = read_series_units(tmp_path / "run")
    assert units["time"] == ("s", 10.0) and units["length:fiber"] == ("µm", 50.0)
    assert units["max_speed"] == ("µm/s", 5.0) and units["iterations"] == ("1", 1.0)
    assert units["total_myosin"] == ("m0·µm²", 2500.0)
    fig = plots.overview(run)
    labels = {ax.get_xlabel() for ax in fig.axes} | {ax.get_ylabel() for ax in fig.axes}
    assert {"x (µm)", "y (µm)", "time t (s)", "fiber length L (µm)", "speed (µm/s)"} <= labels
    import matplotlib.pyplot as plt

    plt.close(fig)


def _number_keys(cls: type[Table], prefix: str):
    """The dotted names of a table's keys that hold numbers (floats), nested tables walked."""
    for name, f in cls.model_fields.items():
        key = f"{prefix}.{f.alias or name}" if prefix else (f.alias or name)
        if cls is SceneFile and name in ("fibers", "events"):  # older spellings of fiber, event
            continue
        stack, types = [f.annotation], set()
        while stack:
            t = stack.pop()
            args = get_args(t)
            stack.extend(args) if args else types.add(t)
        for t in types:
            if isinstance(t, type) and issubclass(t, Table) and t is not cls and name != "footprint":
                yield from _number_keys(t, key)
        if float in types:
            yield key


def test_every_number_key_of_the_schema_has_its_dimension_declared():
    keys = set(_number_keys(SceneFile, ""))
    assert keys  # the walk found the schema's keys
    undeclared = sorted(k for k in keys if k not in DIMENSIONS and k not in DIMENSIONLESS and k not in MYOSIN_KEYS)
    assert not undeclared, f"declare these keys' dimensions in femfib.scene.units.DIMENSIONS: {undeclared}"
