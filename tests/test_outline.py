"""Fibers along the outline: `[[fiber]] boundary = { from, to, offset }` on every domain shape.

Geometry is checked against exact offsets (rectangle, disk, ellipse by distance), the node layout
against arc length, the scene contract by round trips, and every error names its key.
"""

import dataclasses
import math
import re
import tomllib
from pathlib import Path

import numpy as np
import pytest

import femfib
from femfib import load_scene
from femfib.fibers.state import initial_state, segment_lengths
from femfib.geometry.mesh import mesh_for_scene
from femfib.geometry.outline import _distance_to_polyline, boundary_curve, boundary_fiber, signed_area
from femfib.scene import Domain
from femfib.scene.checks import SceneError
from femfib.scene.toml import scene_to_dict

REPO = Path(__file__).resolve().parents[1]
CONCAVE = tuple(map(tuple, tomllib.loads((REPO / "meshes" / "concave-cell.toml").read_text())["domain"]["points"]))
MOTILE = tuple(map(tuple, tomllib.loads((REPO / "meshes" / "motile-cell.toml").read_text())["domain"]["points"]))

DOMAINS = {
    "rectangle": {"shape": "rectangle", "origin": [0.0, 0.0], "size": [1.0, 0.8]},
    "disk": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.45},
    "ellipse": {"shape": "ellipse", "center": [0.5, 0.5], "semi_axes": [0.45, 0.3], "angle": 0.4},
    "polygon": {"shape": "polygon", "points": [list(p) for p in CONCAVE]},
    "outline": {"shape": "outline", "points": [list(p) for p in MOTILE]},
}


def arc_positions(X, curve):
    """Arc-length coordinate along the closed polyline `curve` of each point of X (lying on it)."""
    from femfib.geometry.outline import arc_length, project

    s = arc_length(curve)
    out = []
    for x in X:
        k, t, dist = project(curve, x)
        assert dist < 1e-9
        out.append(s[k] + t * (s[k + 1] - s[k]))
    return np.asarray(out), s[-1]


def fiber_scene(domain, boundary, method="fem", **fiber):
    return {
        "name": "outline-fiber",
        "domain": domain,
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [{"name": "f", "boundary": boundary, "n_points": 50, "KE": 1.0, **fiber}],
        "time": {"dt": 1e-3, "end": 0.003},
        "solver": {"method": method, "mesh_size": 0.08, "fiber_mesh_size": 0.03, "coupling": "implicit"},
    }


@pytest.mark.parametrize("shape", sorted(DOMAINS))
def test_closed_fiber_lies_at_the_offset_with_nodes_uniform_in_arc_length(shape):
    d = 0.05
    s = load_scene(fiber_scene(DOMAINS[shape], {"offset": d}))
    f = s.fibers[0]
    assert f.closed and f.boundary.offset == d and f.boundary.start is None
    st = initial_state(f)
    seg = segment_lengths(st.X, closed=True)
    s_nodes, L = arc_positions(st.X, np.asarray(f.points))
    gaps = np.diff(np.concatenate([s_nodes, [s_nodes[0] + L]]))
    assert np.allclose(gaps, L / f.n_points, rtol=1e-9)  # uniform in arc length along the offset curve
    P = boundary_curve(s.domain, n=8192)
    dist = _distance_to_polyline(st.X, P)
    assert np.all(dist > d * (1 - 1e-3)) and np.all(dist < d * 1.3)  # at d (more only at a reflex corner)
    assert np.median(np.abs(dist - d)) < 1e-3 * d
    assert signed_area(st.X) > 0  # counter-clockwise like the outline
    assert st.rest_length == pytest.approx(seg.sum())  # rest length = initial length
    mesh = mesh_for_scene(s)
    assert np.all(mesh.contains(st.X))


def test_exact_offsets_of_rectangle_and_disk():
    r = load_scene(fiber_scene(DOMAINS["rectangle"], {"offset": 0.1})).fibers[0]
    X = np.asarray(r.points)
    assert X[:, 0].min() == pytest.approx(0.1) and X[:, 0].max() == pytest.approx(0.9)
    assert X[:, 1].min() == pytest.approx(0.1) and X[:, 1].max() == pytest.approx(0.7)
    L = segment_lengths(X, closed=True).sum()
    assert L == pytest.approx(2 * (0.8 + 0.6), rel=1e-9)  # sharp corners kept
    disk = load_scene(fiber_scene(DOMAINS["disk"], {"offset": 0.05})).fibers[0]
    R = np.hypot(*(np.asarray(disk.points) - 0.5).T)
    assert np.allclose(R, 0.40, atol=1e-5)
    # rest length = the initial length of the node polygon: 50 chords of the circle of radius 0.4
    # (to the sagitta of the 1024-gon the offset curve is sampled as, 5e-6 of R)
    assert initial_state(disk).rest_length == pytest.approx(50 * 2 * 0.40 * math.sin(math.pi / 50), rel=1e-5)


def test_open_fiber_runs_counter_clockwise_between_the_nearest_boundary_points():
    rect = DOMAINS["rectangle"]
    f = load_scene(fiber_scene(rect, {"from": [0.2, -0.3], "to": [0.8, 0.01], "offset": 0.1})).fibers[0]
    X = initial_state(f).X
    assert not f.closed
    assert np.allclose(X[0], [0.2, 0.1]) and np.allclose(X[-1], [0.8, 0.1])
    assert np.allclose(X[:, 1], 0.1)
    # swapped: counter-clockwise from 0.8 round the other three sides back to 0.2
    g = load_scene(fiber_scene(rect, {"from": [0.8, 0.0], "to": [0.2, 0.0], "offset": 0.1})).fibers[0]
    Y = initial_state(g).X
    assert np.allclose(Y[0], [0.8, 0.1]) and np.allclose(Y[-1], [0.2, 0.1])
    assert segment_lengths(np.asarray(g.points)).sum() == pytest.approx(2 * (0.8 + 0.6) - 0.6, rel=1e-9)
    assert Y[:, 1].max() == pytest.approx(0.7)


def test_fibers_lining_the_concave_cell_arcs():
    dom = DOMAINS["polygon"]
    s = load_scene(fiber_scene(dom, {"from": [0.2, 0.09], "to": [0.8, 0.09], "offset": 0.05}, rest_length=0.5))
    f = s.fibers[0]
    st = initial_state(f)
    assert st.rest_length == pytest.approx(0.5)  # given rest length kept
    # the arc bows inward: the fiber's middle is higher than its ends, by the arc's own sagitta
    mid = st.X[len(st.X) // 2]
    assert mid[0] == pytest.approx(0.5, abs=0.01) and mid[1] == pytest.approx(0.13 + 0.05, abs=1e-3)


def test_fd_rectangle_runs_a_boundary_fiber():
    d = fiber_scene({"shape": "rectangle"}, {"offset": 0.1}, method="fd", Fs=0.5, v0=15.0)
    d["solver"] = {"method": "fd", "grid": 16, "coupling": "implicit"}
    run = femfib.simulate(d)
    L = run.series["length:f"]
    # 50 nodes on the 0.8 × 0.6 inner rectangle (perimeter 3.2; the nodes cut its corners)
    assert L[0] == pytest.approx(initial_state(run.scene.fibers[0]).rest_length) and 3.1 < L[0] < 3.2
    assert L[-1] < L[0]  # the contractile ring shortens


def test_mesh_is_refined_near_a_boundary_fiber():
    s = load_scene(fiber_scene(DOMAINS["disk"], {"offset": 0.05}))
    mesh = mesh_for_scene(s)
    p, e = mesh.points, mesh.edges()
    mid = 0.5 * (p[e[:, 0]] + p[e[:, 1]])
    r = np.hypot(*(mid - 0.5).T)
    length = np.linalg.norm(p[e[:, 1]] - p[e[:, 0]], axis=1)
    near, far = np.abs(r - 0.40) < 0.02, r < 0.15
    assert length[near].mean() < 0.04 < 0.06 < length[far].mean()


def test_round_trip_keeps_the_boundary_table(tmp_path):
    from femfib.scene.toml import to_toml

    d = fiber_scene(DOMAINS["outline"], {"from": [0.85, 0.6], "to": [0.15, 0.62], "offset": 0.08})
    d["fiber"].append({"name": "ring", "boundary": {"offset": 0.03}, "n_points": 40})
    s = load_scene(d)
    out = scene_to_dict(s)
    assert out["fiber"][0]["boundary"] == {"offset": 0.08, "from": [0.85, 0.6], "to": [0.15, 0.62]}
    assert "points" not in out["fiber"][0] and out["fiber"][1]["boundary"] == {"offset": 0.03}
    again = load_scene(out)
    assert dataclasses.replace(again, source=None) == dataclasses.replace(s, source=None)
    (tmp_path / "s.toml").write_text(to_toml(out))
    assert dataclasses.replace(load_scene(tmp_path / "s.toml"), source=None) == dataclasses.replace(s, source=None)


@pytest.mark.parametrize(
    "domain, boundary, extra, key, reason",
    [
        (DOMAINS["disk"], {"offset": 0.0}, {}, "fiber[0].boundary.offset", "must be > 0"),
        (DOMAINS["disk"], {"offset": -0.1}, {}, "fiber[0].boundary.offset", "must be > 0"),
        (DOMAINS["disk"], {}, {}, "fiber[0].boundary.offset", "missing"),
        (DOMAINS["disk"], {"offset": "far"}, {}, "fiber[0].boundary.offset", "must be a number"),
        (DOMAINS["disk"], {"offset": 0.5}, {}, "fiber[0].boundary.offset", "cell is smaller"),
        (DOMAINS["rectangle"], {"offset": 0.45}, {}, "fiber[0].boundary.offset", "cell is smaller"),
        (
            DOMAINS["disk"],
            {"offset": 0.05, "from": [0.9, 0.5], "to": [1.0, 0.5]},
            {},
            "fiber[0].boundary.to",
            "same boundary point",
        ),
        (DOMAINS["disk"], {"offset": 0.05, "from": [0.9, 0.5]}, {}, "fiber[0].boundary.to", "give both from and to"),
        (DOMAINS["disk"], {"offset": 0.05, "to": [0.9, 0.5]}, {}, "fiber[0].boundary.from", "give both from and to"),
        (DOMAINS["disk"], {"offset": 0.05, "form": [0.9, 0.5]}, {}, "fiber[0].boundary.form", "did you mean 'from'"),
        (DOMAINS["disk"], {"offset": 0.05, "from": [0.9], "to": [0.1, 0.5]}, {}, "fiber[0].boundary.from", "pair"),
        (DOMAINS["disk"], {"offset": 0.05}, {"points": [[0.2, 0.5], [0.8, 0.5]]}, "fiber[0].boundary", "not both"),
        (DOMAINS["disk"], {"offset": 0.05}, {"closed": False}, "fiber[0].closed", "closed"),
    ],
)
def test_errors_name_the_key(domain, boundary, extra, key, reason):
    with pytest.raises(SceneError, match=rf"'{re.escape(key)}'.*{reason}"):
        load_scene(fiber_scene(domain, boundary, **extra))


def test_a_narrow_neck_or_a_tight_tip_is_reported():
    # a dumbbell: two 0.4 squares joined by a neck 0.06 wide; an offset of 0.05 cannot pass the neck
    dumbbell = [
        [0, 0],
        [0.4, 0],
        [0.4, 0.17],
        [0.6, 0.17],
        [0.6, 0],
        [1, 0],
        [1, 0.4],
        [0.6, 0.4],
        [0.6, 0.23],
        [0.4, 0.23],
        [0.4, 0.4],
        [0, 0.4],
    ]
    with pytest.raises(SceneError, match=r"'fiber\[0\].boundary.offset'.*narrower than 0.1"):
        load_scene(fiber_scene({"shape": "polygon", "points": dumbbell}, {"offset": 0.05}))
    # the same offset along one lobe only, away from the neck, is fine
    s = load_scene(
        fiber_scene({"shape": "polygon", "points": dumbbell}, {"from": [0.0, 0.2], "to": [0.2, 0.0], "offset": 0.05})
    )
    assert np.all(np.asarray(s.fibers[0].points)[:, 0] < 0.4)
    # a thin ellipse (semi-minor 0.04): offset 0.05 has no room at all
    with pytest.raises(SceneError, match=r"'fiber\[0\].boundary.offset'"):
        load_scene(fiber_scene({"shape": "ellipse", "center": [0.5, 0.5], "semi_axes": [0.4, 0.04]}, {"offset": 0.05}))


def test_boundary_fiber_function_directly():
    X, closed = boundary_fiber(
        Domain(shape="disk", center=(0.0, 0.0), radius=1.0), 0.25, start=(0.0, -2.0), end=(0.0, 2.0)
    )
    assert not closed
    assert np.allclose(X[0], [0, -0.75]) and np.allclose(X[-1], [0, 0.75])
    assert np.all(X[1:-1, 0] > 0)  # counter-clockwise from the bottom: through the right half
