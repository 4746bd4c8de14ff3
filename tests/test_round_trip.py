"""A resolved scene reruns as it is: the scene.toml a run writes, and what `femfib check` prints,
load, validate and run again to the same series, for every built-in scene (shortened to a few
steps at coarse resolution) and a 3D cell. Derived information (the physics switched on, the
package versions) is written as comments, so nothing in the file is refused on reading."""

import csv
import dataclasses
import tomllib

import numpy as np
import pytest

import femfib
from femfib.cli import main
from femfib.validate import validate

SPREAD_CELL = {
    "name": "spread-cell-3d",
    "domain": {
        "shape": "spread-cell",
        "footprint": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.45},
        "height": 0.15,
    },
    "network": {"mu": 0.6, "lam": 0.4},
    "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.05], "width": 0.15}}]},
    "fiber": [{"name": "basal", "points": [[0.3, 0.5, 0.02], [0.7, 0.5, 0.02]], "n_points": 8, "KE": 1.0, "Fs": 0.1}],
    "time": {"dt": 0.01, "end": 0.02},
    "solver": {"method": "fem", "mesh_size": 0.2, "fiber_mesh_size": 0.1, "coupling": "implicit"},
}


def shortened(name: str) -> dict:
    """A built-in scene cut to three steps, on a coarse grid or mesh."""
    d = tomllib.loads(femfib.builtin_scenes()[name].read_text())
    d.pop("event", None)
    dt = d.get("time", {}).get("dt", 1e-3)
    d["time"] = {**d.get("time", {}), "end": 3 * dt, "save_every": dt}
    d["time"].pop("adaptive", None)
    d["time"].pop("steady_tol", None)
    solver = d.setdefault("solver", {})
    if solver.get("method", "fem") == "fd":
        solver["grid"] = 16
    else:
        solver.update(mesh_size=max(solver.get("mesh_size", 0.1), 0.1))
        solver.pop("fiber_mesh_size", None)
    if "file" in d.get("domain", {}):
        d["domain"]["file"] = str(femfib.builtin_scenes()[name].parent / d["domain"]["file"])
    return d


def series(folder) -> dict[str, np.ndarray]:
    rows = list(csv.DictReader(open(folder / "series.csv")))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


SCENES = [*sorted(femfib.builtin_scenes()), "spread-cell-3d"]


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("name", SCENES)
def test_written_scene_reruns_to_the_same_series(name, tmp_path):
    scene = SPREAD_CELL if name == "spread-cell-3d" else shortened(name)
    first = femfib.simulate(scene, out=tmp_path / "first", progress=False)
    assert first.status == "completed"
    written = tmp_path / "first" / "scene.toml"
    loaded, findings = validate(str(written))
    assert loaded is not None, [f.message for f in findings]
    assert not [f for f in findings if f.level == "error"]
    again = femfib.simulate(femfib.load_scene(written), out=tmp_path / "again", progress=False)
    assert again.status == "completed"
    a, b = series(tmp_path / "first"), series(tmp_path / "again")
    assert a.keys() == b.keys()
    for k in a:
        np.testing.assert_array_equal(a[k], b[k], err_msg=k)
    # the resolved scene of the rerun is the same file (up to the versions comment)
    strip = lambda p: [ln for ln in p.read_text().splitlines() if not ln.startswith("# python")]
    assert strip(written) == strip(tmp_path / "again" / "scene.toml")


def test_check_prints_a_scene_that_loads_as_it_is(tmp_path, capsys):
    assert main(["check", "default"]) == 0
    text = capsys.readouterr().out
    assert text.startswith("# the scene 'default'")
    (tmp_path / "checked.toml").write_text(text)
    checked = femfib.load_scene(tmp_path / "checked.toml")
    builtin = femfib.load_scene(femfib.builtin_scenes()["default"])
    assert dataclasses.replace(checked, source=None) == dataclasses.replace(builtin, source=None)


def test_a_folder_written_by_an_older_femfib_is_still_the_same_scene(tmp_path):
    """Folders from before this change hold [physics] and [versions] tables: rerunning the same
    scene into them replaces the run instead of asking for --overwrite."""
    scene = shortened("square-fiber-fd")
    femfib.simulate(scene, out=tmp_path / "o", progress=False)
    path = tmp_path / "o" / "scene.toml"
    s = femfib.load_scene(path)
    path.write_text(path.read_text() + '\n[physics]\nnetwork = true\n\n[versions]\nfemfib = "0.1.0"\n')
    run = femfib.simulate(s, out=tmp_path / "o", progress=False)
    assert run.status == "completed"


@pytest.mark.filterwarnings("ignore::UserWarning")
@pytest.mark.parametrize("name", sorted(femfib.builtin_scenes()))
def test_written_scene_files_read_like_hand_written_ones(name):
    """Pairs and short arrays inline, long lists of points wrapped several to a line within the
    width, small tables inline, [[fiber]] tables: and tomllib reads back exactly the data."""
    import re

    from femfib.scene.toml import WIDTH, scene_to_dict, to_toml

    data = scene_to_dict(femfib.load_scene(femfib.builtin_scenes()[name]))
    text = to_toml(data)
    assert tomllib.loads(text) == tomllib.loads(to_toml(tomllib.loads(text)))
    assert femfib.load_scene(tomllib.loads(text)) == femfib.load_scene(data)
    assert max(len(line) for line in text.splitlines()) <= WIDTH
    assert not re.search(r"^\s+-?[\d.e+-]+,$", text, re.M)  # no number alone on a line
    assert ("[[fiber]]" in text) == bool(data.get("fiber")) and "\n[network]\n" in text
    if "points" in text:
        wrapped = [ln for ln in text.splitlines() if ln.startswith("    [")]
        assert not wrapped or max(ln.count("], [") for ln in wrapped) >= 1  # several pairs a line
    assert text.count("\n") < 200


def test_the_writer_keeps_every_value_exactly():
    from femfib.scene.toml import to_toml

    data = {
        "name": 'a "quoted"\tname\nwith a newline, ünïcode and \x7f',
        "origin": [0.0, -0.0],
        "numbers": [1e-300, 1.5e300, float("inf"), -float("inf"), 0.1, 3, -7, True, False],
        "words": ["x" * 60, "y" * 60],
        "table": {"empty": {}, "key with space": 1, "list": [], "nested": {"deep": [[1, 2], [3, 4]]}},
        "long_table": {f"k{i}": float(i) for i in range(30)},
        "spots": [{"gaussian": {"center": [0.1 * i, 0.2], "width": 0.1}} for i in range(4)],
        "fiber": [{"name": "a", "points": [[0.1 * i, 0.5] for i in range(40)]}, {"name": "b"}],
    }
    text = to_toml(data)
    back = tomllib.loads(text)
    assert back == data
    nan = tomllib.loads(to_toml({"x": float("nan")}))["x"]
    assert nan != nan
