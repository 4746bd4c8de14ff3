"""Scene loading: defaults, round trips, and one clear error per kind of bad input."""

import dataclasses

import pytest

import femfib
from femfib import load_scene
from femfib.scene.checks import SceneError
from femfib.scene.toml import scene_to_dict


def spot_scene(**over):
    d = {
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}]},
        "time": {"dt": 1e-3, "end": 0.01},
        "solver": {"method": "fd", "grid": 16},
    }
    for k, v in over.items():
        d[k] = v
    return d


def test_defaults_are_filled_in():
    s = load_scene(spot_scene())
    assert s.network.zeta == 1.0
    assert s.myosin.alpha == 1.0 and s.myosin.free == ()
    assert s.domain.shape == "rectangle" and s.domain.size == (1.0, 1.0)
    assert s.solver.coupling == "auto" and s.solver.stiff_forces == "auto" and s.solver.tol == 1e-5
    assert s.network.basal_contact == "friction"  # 2D: no substrate face


def test_round_trip_through_dict_and_toml(tmp_path):
    from femfib.scene.toml import to_toml

    s = load_scene(femfib.default_scene())
    again = load_scene(scene_to_dict(s))
    assert dataclasses.replace(again, source=None) == dataclasses.replace(s, source=None)
    p = tmp_path / "s.toml"
    p.write_text(to_toml(scene_to_dict(s)))
    assert dataclasses.replace(load_scene(p), source=None) == dataclasses.replace(s, source=None)


def test_replace_revalidates():
    s = load_scene(spot_scene())
    with pytest.raises(SceneError, match="network.mu"):
        dataclasses.replace(s.network, mu=-1.0)


@pytest.mark.parametrize(
    "data, key, reason",
    [
        ({"netwrok": {}}, "netwrok", "did you mean 'network'"),
        ({"network": {"muu": 0.6}}, "network.muu", "did you mean 'mu'"),
        ({"network": {"mu": "big"}}, "network.mu", "must be a number"),
        ({"network": {"mu": 0.0}}, "network.mu", "must be > 0"),
        ({"network": {"mu": -0.6}}, "network.mu", "must be > 0"),
        ({"network": {"mu": 0.6, "lam": -0.1}}, "network.lam", "thermodynamics"),
        ({"network": {"mu": 0.6, "zeta": 0.0}}, "network.zeta", "must be > 0"),
        ({"time": {"dt": 0.0}}, "time.dt", "must be > 0"),
        ({"time": {"dt": -1e-3}}, "time.dt", "must be > 0"),
        ({"time": {"end": -1.0}}, "time.end", "must be >= 0"),
        ({"solver": {"grid": 4}}, "solver.grid", ">= 8"),
        ({"solver": {"grid": 32.5}}, "solver.grid", "must be an integer"),
        ({"solver": {"method": "fdm"}}, "solver.method", "did you mean 'fd'"),
        ({"myosin": {"bound": [{"gaussian": {"width": 0.0}}]}}, "myosin.bound[0].gaussian.width", "must be > 0"),
        ({"myosin": {"bound": [{"gaussian": {"width": -0.1}}]}}, "myosin.bound[0].gaussian.width", "must be > 0"),
        ({"myosin": {"bound": [{"gausian": {"width": 0.1}}]}}, "myosin.bound[0]", "did you mean 'gaussian'"),
    ],
)
def test_bad_values_name_their_key(data, key, reason):
    with pytest.raises(SceneError) as e:
        load_scene(spot_scene(**data))
    assert f"'{key}'" in str(e.value)
    assert reason in str(e.value)


def test_nothing_to_simulate():
    with pytest.raises(SceneError, match="nothing to simulate"):
        load_scene({"network": {"mu": 0.6}})


def test_myosin_needs_a_network():
    d = spot_scene()
    del d["network"]
    with pytest.raises(SceneError, match="'myosin'.*needs a \\[network\\]"):
        load_scene(d)


def test_isolated_fiber_needs_drag():
    with pytest.raises(SceneError, match=r"fiber\[0\]\.drag"):
        load_scene({"fiber": [{"points": [[0, 0], [1, 0]]}]})


def test_fiber_key_errors_carry_the_index():
    d = spot_scene(fiber=[{"name": "a"}, {"name": "b", "KE": -1.0}])
    with pytest.raises(SceneError, match=r"'fiber\[1\]\.KE'"):
        load_scene(d)


def test_ablation_of_unknown_fiber():
    d = spot_scene(fiber=[{"name": "left"}], event=[{"time": 1.0, "ablate": {"fiber": "lft", "after_node": 3}}])
    with pytest.raises(SceneError, match="did you mean 'left'"):
        load_scene(d)


def test_ablation_remove_is_checked_and_round_trips():
    from femfib.scene.toml import scene_to_dict

    fiber = {"name": "left", "points": [[0.2, 0.5], [0.8, 0.5]], "n_points": 10}
    ok = load_scene(
        spot_scene(fiber=[fiber], event=[{"time": 0.005, "ablate": {"fiber": "left", "after_node": 3, "remove": 5}}])
    )
    assert ok.events[0].ablate.remove == 5
    again = load_scene(scene_to_dict(ok))
    assert again.events[0].ablate == ok.events[0].ablate
    plain = load_scene(spot_scene(fiber=[fiber], event=[{"time": 0.005, "ablate": {"fiber": "left", "after_node": 3}}]))
    assert plain.events[0].ablate.remove == 0 and "remove" not in scene_to_dict(plain)["event"][0]["ablate"]
    for remove, msg in ((6, r"event\[0\]\.ablate\.remove.*only 5 node"), (-1, r"ablate\.remove.*>= 0")):
        with pytest.raises(SceneError, match=msg):
            load_scene(
                spot_scene(
                    fiber=[fiber],
                    event=[{"time": 0.005, "ablate": {"fiber": "left", "after_node": 3, "remove": remove}}],
                )
            )


def test_fd_needs_a_rectangle():
    d = spot_scene(domain={"shape": "disk", "center": [0.5, 0.5], "radius": 0.5})
    with pytest.raises(SceneError, match="solver.method"):
        load_scene(d)


def test_missing_and_malformed_files(tmp_path):
    with pytest.raises(SceneError, match="does not exist"):
        load_scene(tmp_path / "nope.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("network = {mu = }")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(bad)


def test_physics_lists_only_what_runs():
    s = load_scene(spot_scene())
    assert s.physics["myosin_transport"] and not s.physics["fibers"]
    s = load_scene(femfib.default_scene())
    assert s.physics["velocity_dependent_fiber_forces"] and not s.physics["bending"]


def test_mesh_file_is_read_and_a_missing_one_named(tmp_path):
    from pathlib import Path

    repo = Path(__file__).resolve().parents[1]
    d = spot_scene(
        domain={"shape": "disk", "center": [0.5, 0.5], "radius": 0.5},
        solver={"method": "fem", "mesh_file": str(repo / "meshes" / "disk.msh")},
    )
    run = femfib.simulate(d)
    assert run.model.mesh.n_triangles == 1905
    d["solver"]["mesh_file"] = str(tmp_path / "nope.msh")
    with pytest.raises(SceneError, match="solver.mesh_file"):
        load_scene(d)
