"""3D scenes (issue 12): box, ball, spread-cell and extruded domains, three-coordinate points,
network.basal_friction; every bad input names its key; a 2D scene is unchanged."""

import dataclasses

import pytest

from femfib import load_scene
from femfib.scene import Domain
from femfib.scene.checks import SceneError
from femfib.scene.toml import scene_to_dict

SQUARE = {"shape": "polygon", "points": [[0, 0], [1, 0], [1, 1], [0, 1]]}


def scene3d(domain, **over):
    d = {
        "domain": domain,
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.05], "width": 0.1}}]},
        "time": {"dt": 1e-3, "end": 0.01},
        "solver": {"method": "fem", "mesh_size": 0.2},
    }
    d.update(over)
    return d


@pytest.mark.parametrize(
    "domain",
    [
        {"shape": "box", "origin": [0, 0, 0], "size": [1, 1, 0.1]},
        {"shape": "box", "size": [1, 1, 0.1]},
        {"shape": "ball", "center": [0.5, 0.5, 0.05], "radius": 0.5},
        {"shape": "spread-cell", "footprint": SQUARE, "height": 0.1},
        {
            "shape": "spread-cell",
            "footprint": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5},
            "height": 0.1,
            "rim": 0.02,
            "layers": 3,
        },
        {"shape": "extruded", "footprint": {"shape": "rectangle", "size": [1, 1]}, "thickness": 0.1},
    ],
)
def test_3d_domains_load_and_round_trip(domain):
    net = {"basal_friction": 2.0, "basal_contact": "no-penetration"} if domain["shape"] != "ball" else {}
    s = load_scene(scene3d(domain, network=net))
    assert s.dimension == 3 and s.domain.dimension == 3
    again = load_scene(scene_to_dict(s))
    assert dataclasses.replace(again, source=None) == dataclasses.replace(s, source=None)
    if s.domain.shape == "box":
        assert s.domain.origin == (0.0, 0.0, 0.0)


def test_spread_and_extruded_cells_sit_on_an_impenetrable_substrate_by_default():
    """network.basal_contact: "no-penetration" for spread-cell and extruded domains unless the scene
    says otherwise; "friction" (the natural condition) for a ball or box; what is written reloads."""
    for domain, contact in (
        ({"shape": "spread-cell", "footprint": SQUARE, "height": 0.1}, "no-penetration"),
        ({"shape": "extruded", "footprint": SQUARE, "thickness": 0.1}, "no-penetration"),
        ({"shape": "ball", "center": [0.5, 0.5, 0.5], "radius": 0.5}, "friction"),
    ):
        s = load_scene(scene3d(domain))
        assert s.network.basal_contact == contact, domain["shape"]
        assert load_scene(scene_to_dict(s)).network.basal_contact == contact
    chosen = load_scene(
        scene3d({"shape": "spread-cell", "footprint": SQUARE, "height": 0.1}, network={"basal_contact": "friction"})
    )
    assert chosen.network.basal_contact == "friction"
    assert load_scene(scene_to_dict(chosen)).network.basal_contact == "friction"


def test_2d_scene_unchanged():
    d = scene3d({"shape": "rectangle"}, myosin={"bound": [{"gaussian": {"center": [0.5, 0.5]}}]})
    s = load_scene(d)
    assert s.dimension == 2 and s.network.basal_friction == 0.0
    assert "basal_friction" not in scene_to_dict(s)["network"] and "basal_contact" not in scene_to_dict(s)["network"]
    assert scene_to_dict(s)["domain"] == {"shape": "rectangle", "origin": [0.0, 0.0], "size": [1.0, 1.0]}


def test_3d_fiber_points():
    f = {"points": [[0.2, 0.5, 0.05], [0.8, 0.5, 0.05]], "n_points": 10, "KE": 1.0}
    s = load_scene(scene3d({"shape": "box", "size": [1, 1, 0.1]}, fiber=[f]))
    assert s.fibers[0].points[0] == (0.2, 0.5, 0.05)


@pytest.mark.parametrize(
    "domain, over, key, reason",
    [
        ({"shape": "box", "size": [1, 1]}, {}, "domain.size", "three"),
        ({"shape": "box", "size": [1, 1, 0]}, {}, "domain.size[2]", "> 0"),
        ({"shape": "box", "origin": [0, 0], "size": [1, 1, 1]}, {}, "domain.origin", "three"),
        ({"shape": "ball", "radius": 0.5}, {}, "domain.center", "centre"),
        ({"shape": "ball", "center": [0, 0, 0], "radius": -1}, {}, "domain.radius", "> 0"),
        ({"shape": "spread-cell", "height": 0.1}, {}, "domain.footprint", "footprint"),
        ({"shape": "spread-cell", "footprint": SQUARE}, {}, "domain.height", "height"),
        ({"shape": "spread-cell", "footprint": SQUARE, "height": -0.1}, {}, "domain.height", "> 0"),
        ({"shape": "spread-cell", "footprint": SQUARE, "height": 0.1, "rim": 0.2}, {}, "domain.rim", "<= height"),
        ({"shape": "spread-cell", "footprint": SQUARE, "height": 0.1, "layers": 0}, {}, "domain.layers", ">= 1"),
        (
            {"shape": "spread-cell", "footprint": {"shape": "polygon", "points": [[0, 0], [1, 0]]}, "height": 0.1},
            {},
            "domain.footprint.points",
            "at least 3",
        ),
        (
            {"shape": "spread-cell", "footprint": {"shape": "ball", "center": [0, 0, 0]}, "height": 0.1},
            {},
            "domain.footprint.shape",
            "2D shape",
        ),
        ({"shape": "spread-cell", "footprint": "square", "height": 0.1}, {}, "domain.footprint", "table"),
        (
            {"shape": "spread-cell", "footprint": {"shape": "mask", "file": "nope.png"}, "height": 0.1},
            {},
            "domain.footprint.file",
            "does not exist",
        ),
        ({"shape": "extruded", "footprint": SQUARE}, {}, "domain.thickness", "thickness"),
        ({"shape": "extruded", "footprint": SQUARE, "thickness": 0}, {}, "domain.thickness", "> 0"),
        ({"shape": "extruded", "footprint": SQUARE, "thickness": 0.1, "height": 1}, {}, "domain.height", "unknown key"),
        (
            {"shape": "box", "size": [1, 1, 0.1]},
            {"myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5]}}]}},
            "myosin.bound[0].gaussian.center",
            "3 coordinates",
        ),
        (
            {"shape": "box", "size": [1, 1, 0.1]},
            {"fiber": [{"points": [[0.2, 0.5], [0.8, 0.5]]}]},
            "fiber[0].points[0]",
            "3 coordinates",
        ),
        (
            {"shape": "box", "size": [1, 1, 0.1]},
            {"fiber": [{"points": [[0.2, 0.5, 0.1, 0], [0.8, 0.5, 0]]}]},
            "fiber[0].points[0]",
            "[x, y, z]",
        ),
        (
            {"shape": "box", "size": [1, 1, 0.1]},
            {"fiber": [{"boundary": {"offset": 0.05}}]},
            "fiber[0].boundary",
            "2D only",
        ),
        ({"shape": "box", "size": [1, 1, 0.1]}, {"solver": {"method": "fd"}}, "solver.method", "fem"),
        ({"shape": "box", "size": [1, 1, 0.1]}, {"network": {"basal_friction": -1}}, "network.basal_friction", ">= 0"),
        (
            {"shape": "ball", "center": [0, 0, 0], "radius": 1},
            {"network": {"basal_friction": 1}},
            "network.basal_friction",
            "basal face",
        ),
        (
            {"shape": "box", "size": [1, 1, 0.1]},
            {"network": {"basal_contact": "glue"}},
            "network.basal_contact",
            "must be one of",
        ),
        (
            {"shape": "ball", "center": [0, 0, 0], "radius": 1},
            {"network": {"basal_contact": "no-penetration"}},
            "network.basal_contact",
            "basal face",
        ),
    ],
)
def test_3d_errors_name_their_key(domain, over, key, reason):
    with pytest.raises(SceneError) as e:
        load_scene(scene3d(domain, **over))
    msg = str(e.value)
    assert f"scene key '{key}'" in msg and reason in msg, msg


@pytest.mark.parametrize(
    "over, key",
    [
        ({"myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.1]}}]}}, "myosin.bound[0].gaussian.center"),
        ({"fiber": [{"points": [[0.2, 0.5], [0.8, 0.5, 0.0]]}]}, "fiber[0].points[1]"),
        ({"network": {"basal_friction": 1.0}}, "network.basal_friction"),
    ],
)
def test_3d_input_in_a_2d_scene(over, key):
    d = scene3d({"shape": "rectangle"}, myosin={"bound": [{"gaussian": {"center": [0.5, 0.5]}}]})
    d.update(over)
    with pytest.raises(SceneError) as e:
        load_scene(d)
    assert f"scene key '{key}'" in str(e.value) and ("2 coordinates" in str(e.value) or "basal" in str(e.value))


def test_domain_dataclass_checks_3d():
    with pytest.raises(SceneError, match="domain.height"):
        Domain(shape="spread-cell", footprint=Domain())
    assert Domain(shape="extruded", footprint=Domain(), thickness=0.2).has_basal_face
