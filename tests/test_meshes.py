"""femfib.meshes: gmsh meshes of cell-shaped domains (fast: coarse meshes only)."""

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from femfib.geometry.mesh import CellMesh, build_mesh, mesh_for_scene, read_mesh, write_mesh
from femfib.scene import Domain, Fiber, Network, Scene, Solver
from femfib.scene.checks import SceneError

ROOT = Path(__file__).resolve().parents[1]
H = 1 / 16

CIRCLE24 = tuple(
    (0.5 + 0.4 * math.cos(t), 0.5 + 0.4 * math.sin(t)) for t in np.linspace(0, 2 * math.pi, 24, endpoint=False)
)
LSHAPE = ((0, 0), (1, 0), (1, 0.4), (0.4, 0.4), (0.4, 1), (0, 1))


def shoelace(pts):
    p = np.asarray(pts, float)
    return 0.5 * abs(np.sum(p[:, 0] * np.roll(p[:, 1], -1) - np.roll(p[:, 0], -1) * p[:, 1]))


def dist_to_polygon(q, pts):
    p = np.asarray(pts, float)
    a, b = p, np.roll(p, -1, axis=0)
    ab = b - a
    t = np.clip(np.einsum("qij,ij->qi", q[:, None, :] - a[None], ab) / np.sum(ab * ab, axis=1), 0, 1)
    proj = a[None] + t[..., None] * ab[None]
    return np.min(np.linalg.norm(q[:, None, :] - proj, axis=2), axis=1)


# (domain, exact area, curvature max, perimeter, on-outline residual function)
CASES = {
    "rectangle": (
        Domain(shape="rectangle", origin=(0.1, 0.2), size=(1.0, 0.5)),
        0.5,
        0.0,
        3.0,
        lambda q: np.minimum.reduce([abs(q[:, 0] - 0.1), abs(q[:, 0] - 1.1), abs(q[:, 1] - 0.2), abs(q[:, 1] - 0.7)]),
    ),
    "disk": (
        Domain(shape="disk", center=(0.5, 0.5), radius=0.5),
        math.pi * 0.25,
        2.0,
        math.pi,
        lambda q: abs(np.hypot(q[:, 0] - 0.5, q[:, 1] - 0.5) - 0.5),
    ),
    "ellipse": (
        Domain(shape="ellipse", center=(0.5, 0.5), semi_axes=(0.3, 0.5), angle=0.4),
        math.pi * 0.15,
        0.5 / 0.09,
        2.55,
        None,
    ),
    "polygon": (
        Domain(shape="polygon", points=LSHAPE),
        shoelace(LSHAPE),
        0.0,
        4.0,
        lambda q: dist_to_polygon(q, LSHAPE),
    ),
    "outline": (
        Domain(shape="outline", points=CIRCLE24),
        math.pi * 0.16,
        2.5,
        0.8 * math.pi,
        lambda q: abs(np.hypot(q[:, 0] - 0.5, q[:, 1] - 0.5) - 0.4),
    ),
}


def ellipse_residual(q, c=(0.5, 0.5), ab=(0.3, 0.5), angle=0.4):
    d = q - np.asarray(c)
    cs, sn = math.cos(angle), math.sin(angle)
    u, v = d[:, 0] * cs + d[:, 1] * sn, -d[:, 0] * sn + d[:, 1] * cs
    return abs(np.sqrt((u / ab[0]) ** 2 + (v / ab[1]) ** 2) - 1) * min(ab)


@pytest.fixture(scope="module")
def meshes():
    return {name: build_mesh(c[0], H) for name, c in CASES.items()}


def single_loop(edges):
    """True when the edges form one closed loop (every node degree 2, one connected cycle)."""
    nodes, deg = np.unique(edges, return_counts=True)
    if not np.all(deg == 2):
        return False
    nbr = {int(n): [] for n in nodes}
    for a, b in edges:
        nbr[int(a)].append(int(b))
        nbr[int(b)].append(int(a))
    start = prev = int(edges[0, 0])
    cur, steps = int(edges[0, 1]), 1
    while cur != start:
        nxt = nbr[cur][0] if nbr[cur][0] != prev else nbr[cur][1]
        prev, cur, steps = cur, nxt, steps + 1
        if steps > len(edges):
            return False
    return steps == len(edges)


@pytest.mark.parametrize("name", list(CASES))
def test_shape_builds_with_area_orientation_and_boundary(meshes, name):
    domain, exact, kappa, perimeter, residual = CASES[name]
    m = meshes[name]
    assert isinstance(m, CellMesh) and m.domain_name == "cell"
    # area: exact for straight edges; chord deficit ~ perimeter h^2 kappa / 12 for curved ones
    tol = 1e-12 + perimeter * m.h_max**2 * kappa / 4 + (1e-4 if name == "outline" else 0)
    assert abs(m.area - exact) <= tol, (m.area, exact, tol)
    assert np.all(m.signed_areas() > 0)  # counter-clockwise
    assert m.h_max < 1.6 * H and m.h_min > 0.3 * H
    b = m.boundary_edges["boundary"]
    assert single_loop(b)
    assert set(map(tuple, np.sort(b, axis=1))) == set(map(tuple, np.sort(m.topological_boundary(), axis=1)))
    q = m.points[np.unique(b)]
    res = ellipse_residual(q) if residual is None else residual(q)
    assert res.max() < (2e-4 if name == "outline" else 1e-9)


def test_rectangle_named_sides(meshes):
    m = meshes["rectangle"]
    assert set(m.boundary_edges) == {"boundary", "left", "right", "bottom", "top"}
    p = m.points
    for name, coord, value in [("left", 0, 0.1), ("right", 0, 1.1), ("bottom", 1, 0.2), ("top", 1, 0.7)]:
        e = m.boundary_edges[name]
        assert len(e) > 0 and np.allclose(p[e.ravel(), coord], value)
    assert sum(len(m.boundary_edges[s]) for s in ("left", "right", "bottom", "top")) == len(
        m.boundary_edges["boundary"]
    )


def test_to_skfem_boundaries(meshes):
    m = meshes["rectangle"]
    sk = m.to_skfem()
    assert sk.p.shape == (2, m.n_points) and sk.t.shape == (3, m.n_triangles)
    assert set(sk.boundaries) == set(m.boundary_edges)
    bf = set(sk.boundary_facets().tolist())
    for name, e in m.boundary_edges.items():
        assert len(sk.boundaries[name]) == len(e) and set(sk.boundaries[name].tolist()) <= bf
    assert np.allclose(sk.p[0, sk.facets[:, sk.boundaries["left"]]], 0.1)


def test_refinement_near_polyline():
    line = np.array([[0.2, 0.3], [0.8, 0.3], [0.8, 0.7]])
    m = build_mesh(Domain(), 0.08, refine_near=[line], refine_size=0.01, refine_distance=0.02)
    e = m.edges()
    mid = 0.5 * (m.points[e[:, 0]] + m.points[e[:, 1]])
    length = np.linalg.norm(m.points[e[:, 1]] - m.points[e[:, 0]], axis=1)
    d = np.min(
        [
            np.linalg.norm(
                mid - (a + np.clip((mid - a) @ (b - a) / ((b - a) @ (b - a)), 0, 1)[:, None] * (b - a)), axis=1
            )
            for a, b in zip(line[:-1], line[1:])
        ],
        axis=0,
    )
    near, far = length[d < 0.015], length[d > 0.3]
    assert len(near) > 50 and len(far) > 10
    assert near.mean() < 0.015 and far.mean() > 0.05
    coarse = build_mesh(Domain(), 0.08)
    assert m.n_points > 3 * coarse.n_points


def test_refinement_outside_domain_warns():
    with pytest.warns(UserWarning, match="outside the domain"):
        build_mesh(Domain(), 0.1, refine_near=[[(0.5, 0.5), (1.5, 0.5)]], refine_size=0.05)


@pytest.mark.parametrize(
    "domain, key, match",
    [
        (Domain(shape="polygon", points=((0, 0), (1, 1), (1, 0), (0, 1))), "domain.points", "intersects itself"),
        (
            Domain(shape="polygon", points=((0, 0), (1, 0), (1, 1), (0.6, 1), (0.6, -0.2), (0, 1))),
            "domain.points",
            "intersects itself",
        ),
        (
            Domain(shape="outline", points=((0, 0), (1, 0), (1, 1), (0.52, 1), (0.5, 0.1), (0.48, 1), (0, 1))),
            "domain.points",
            "crosses itself",
        ),
        (Domain(shape="polygon", points=((0, 0), (1, 0), (0, 0))), "domain.points", "at least 3 distinct"),
        (Domain(shape="outline", file="/nonexistent/cell.csv"), "domain.file", "does not exist"),
    ],
)
def test_bad_geometry_raises_naming_key(domain, key, match):
    with pytest.raises(SceneError, match=match) as err:
        build_mesh(domain, 0.1)
    assert f"'{key}'" in str(err.value)


def test_fewer_than_three_points_rejected_by_domain():
    with pytest.raises(SceneError, match="domain.points"):
        Domain(shape="polygon", points=((0, 0), (1, 0)))


@pytest.mark.parametrize("h", [0.0, -0.1, float("nan")])
def test_bad_mesh_size(h):
    with pytest.raises(SceneError, match="solver.mesh_size"):
        build_mesh(Domain(), h)
    with pytest.raises(SceneError, match="solver.fiber_mesh_size"):
        build_mesh(Domain(), 0.1, refine_near=[[(0.2, 0.5), (0.8, 0.5)]], refine_size=h)


def test_outline_from_csv_and_npy(tmp_path):
    pts = np.array(CIRCLE24)
    csv, npy, bad = tmp_path / "cell.csv", tmp_path / "cell.npy", tmp_path / "bad.csv"
    np.savetxt(csv, pts, delimiter=",", header="x,y", comments="")
    np.save(npy, pts)
    bad.write_text("x,y,z\n1,2,3\n4,5,6\n7,8,9\n")
    a = build_mesh(Domain(shape="outline", file=str(csv)), 0.1)
    b = build_mesh(Domain(shape="outline", file=str(npy)), 0.1)
    assert a.n_points == b.n_points and abs(a.area - b.area) < 1e-12
    with pytest.raises(SceneError, match="'domain.file'.*x, y"):
        build_mesh(Domain(shape="outline", file=str(bad)), 0.1)


def test_write_read_round_trip(meshes, tmp_path):
    for name in ("rectangle", "ellipse"):
        m = meshes[name]
        path = write_mesh(m, tmp_path / f"{name}.msh")
        r = read_mesh(path)
        assert np.array_equal(r.points, m.points) and np.array_equal(r.triangles, m.triangles)
        assert set(r.boundary_edges) == set(m.boundary_edges)
        for k in m.boundary_edges:
            assert np.array_equal(
                np.sort(np.sort(r.boundary_edges[k], axis=1), axis=0),
                np.sort(np.sort(m.boundary_edges[k], axis=1), axis=0),
            )


def test_read_missing_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="nope.msh"):
        read_mesh(tmp_path / "nope.msh")


def test_mesh_for_scene_refines_and_caches():
    fiber = Fiber(name="f", points=((0.2, 0.3), (0.8, 0.3)))
    scene = Scene(network=Network(), fibers=(fiber,), solver=Solver(method="fem", mesh_size=0.1, fiber_mesh_size=0.02))
    m1 = mesh_for_scene(scene)
    m2 = mesh_for_scene(Scene(network=Network(mu=1.0), fibers=(fiber,), solver=scene.solver))
    assert m1 is m2  # physics changes don't remesh
    plain = mesh_for_scene(Scene(network=Network(), fibers=(fiber,), solver=Solver(method="fem", mesh_size=0.1)))
    assert m1.n_points > 2 * plain.n_points
    outside = Fiber(name="g", points=((0.2, 0.3), (1.3, 0.3)))
    with pytest.raises(SceneError, match=r"fiber\[0\].points"):
        mesh_for_scene(Scene(network=Network(), fibers=(outside,), solver=scene.solver))


def test_committed_meshes_regenerate():
    env = dict(os.environ, OMP_NUM_THREADS="1")
    r = subprocess.run(
        [sys.executable, str(ROOT / "meshes" / "generate.py"), "--check"],
        capture_output=True,
        text=True,
        env=env,
        timeout=120,
    )
    assert r.returncode == 0, r.stdout + r.stderr
    for name in ("square", "disk", "ellipse", "concave-cell", "motile-cell"):
        m = read_mesh(ROOT / "meshes" / f"{name}.msh")
        assert {"boundary"} <= set(m.boundary_edges) and np.all(m.signed_areas() > 0)
    assert set(read_mesh(ROOT / "meshes" / "square.msh").boundary_edges) == {
        "boundary",
        "left",
        "right",
        "bottom",
        "top",
    }
