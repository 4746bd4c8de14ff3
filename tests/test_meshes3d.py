"""Tetrahedral cell meshes (femfib.meshes3d): shapes, volumes, named faces, refinement, errors."""

import math

import numpy as np
import pytest

from femfib.geometry import mesh3d as meshes3d
from femfib.geometry.mesh3d import CellMesh3D, ball, box, dome_height, extruded, sphere_in_ball, spread_cell
from femfib.scene import Domain
from femfib.scene.checks import SceneError

CELL_FACES = ("basal", "apical", "side")


def face_keys(f):
    return {tuple(sorted(t)) for t in np.asarray(f).tolist()}


def check_faces(mesh: CellMesh3D, names):
    """The named faces partition the topological boundary; 'top' is 'apical'; 'boundary' is all."""
    bnd = face_keys(mesh.topological_boundary())
    assert face_keys(mesh.boundary_faces["boundary"]) == bnd
    parts = [face_keys(mesh.boundary_faces[n]) for n in names]
    assert sum(len(p) for p in parts) == len(bnd)
    assert set().union(*parts) == bnd
    if "apical" in names:
        assert face_keys(mesh.boundary_faces["top"]) == parts[names.index("apical")]


def test_box_volume_faces_and_skfem_boundaries():
    m = box((0.1, -0.2, 0.0), (1.0, 0.5, 0.25), 0.15)
    assert np.all(m.signed_volumes() > 0)
    assert abs(m.volume - 0.125) < 1e-12
    check_faces(m, CELL_FACES)
    assert abs(m.face_area("basal") - 0.5) < 1e-12 and abs(m.face_area("apical") - 0.5) < 1e-12
    assert abs(m.face_area("side") - 2 * (1.0 + 0.5) * 0.25) < 1e-12
    assert np.allclose(m.points[np.unique(m.boundary_faces["basal"]), 2], 0.0)
    assert np.allclose(m.points[np.unique(m.boundary_faces["apical"]), 2], 0.25)
    sk = m.to_skfem()
    for name in ("basal", "apical", "top", "side", "boundary"):
        assert len(sk.boundaries[name]) == len(m.boundary_faces[name])
    assert 0.5 * 0.15 < m.edge_lengths().mean() < 1.2 * 0.15  # gmsh's size is a target, not a bound


def test_ball_volume_and_boundary():
    m = ball((0.2, 0.0, -0.1), 0.5, 0.12)
    assert np.all(m.signed_volumes() > 0)
    exact = 4 / 3 * math.pi * 0.125
    assert 0.97 * exact < m.volume < exact  # inscribed polyhedron
    r = np.linalg.norm(m.points[np.unique(m.boundary_faces["boundary"])] - [0.2, 0.0, -0.1], axis=1)
    assert np.allclose(r, 0.5, atol=1e-9)


def test_extruded_disk_and_polygon():
    m = extruded(Domain(shape="disk", center=(0.0, 0.0), radius=0.5), 0.2, 0.1)
    check_faces(m, CELL_FACES)
    assert 0.98 * math.pi * 0.25 * 0.2 < m.volume < math.pi * 0.25 * 0.2
    tri = Domain(shape="polygon", points=((0, 0), (1, 0), (0.3, 0.8)))
    m = extruded(tri, 0.1, 0.1)
    check_faces(m, CELL_FACES)
    assert abs(m.volume - 0.4 * 0.1) < 1e-12  # flat faces: exact
    assert abs(m.face_area("side") - 0.1 * (1 + math.hypot(0.7, 0.8) + math.hypot(0.3, 0.8))) < 1e-12


def test_spread_cell_dome_on_a_disk_follows_the_membrane_shape():
    R, H = 0.5, 0.1
    m = spread_cell(Domain(shape="disk", center=(0.0, 0.0), radius=R), H, 0.06)
    assert np.all(m.signed_volumes() > 0)
    check_faces(m, CELL_FACES)
    basal = np.unique(m.boundary_faces["basal"])
    assert np.allclose(m.points[basal, 2], 0.0)
    ap = m.points[np.unique(m.boundary_faces["apical"])]
    # −Δφ = 1 on a disk: φ = (R² − r²)/4, so h = h_rim + (H − h_rim)(1 − r²/R²)
    r2 = (ap[:, :2] ** 2).sum(axis=1)
    want = 0.1 * H + 0.9 * H * (1 - r2 / R**2)
    assert np.abs(ap[:, 2] - want).max() < 0.03 * H
    assert abs(ap[:, 2].max() - H) < 1e-12
    side = m.points[np.unique(m.boundary_faces["side"])]
    assert side[:, 2].max() <= 0.1 * H * (1 + 1e-9)  # the rim: h_rim thick
    # volume of the paraboloid dome: π R² (h_rim + (H − h_rim)/2)
    assert abs(m.volume / (math.pi * R**2 * (0.1 * H + 0.45 * H)) - 1) < 0.03


def test_spread_cell_concave_outline_is_valid():
    t = np.linspace(0, 2 * math.pi, 12, endpoint=False)
    r = 0.5 + 0.12 * np.cos(3 * t)  # a three-lobed, concave outline
    dom = Domain(shape="outline", points=tuple(zip(r * np.cos(t), r * np.sin(t))))
    m = spread_cell(dom, 0.1, 0.08, h_rim=0.02, layers=3)
    assert np.all(m.signed_volumes() > 0)
    check_faces(m, CELL_FACES)
    assert abs(m.points[:, 2].max() - 0.1) < 1e-12


def test_dome_height_is_h_rim_on_the_outline():
    p = np.array([[0, 0], [1, 0], [1, 1], [0, 1], [0.5, 0.5]], float)
    t = np.array([[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]])
    h = dome_height(p, t, 1.0, 0.2)
    assert np.allclose(h[:4], 0.2) and abs(h[4] - 1.0) < 1e-12


def test_refinement_near_a_3d_polyline():
    line = np.array([[0.2, 0.5, 0.1], [0.8, 0.5, 0.1]])
    m = box((0, 0, 0), (1, 1, 0.3), 0.2, refine_near=[line], refine_size=0.04)
    coarse = box((0, 0, 0), (1, 1, 0.3), 0.2)
    assert m.n_tets > 3 * coarse.n_tets
    e = m.edges()
    mid = 0.5 * (m.points[e[:, 0]] + m.points[e[:, 1]])
    L = np.linalg.norm(m.points[e[:, 1]] - m.points[e[:, 0]], axis=1)
    near = np.abs(mid[:, 1] - 0.5) + np.abs(mid[:, 2] - 0.1) < 0.04
    near &= (mid[:, 0] > 0.25) & (mid[:, 0] < 0.75)
    far = np.abs(mid[:, 1] - 0.5) > 0.4
    assert L[near].mean() < 0.06 and L[far].mean() > 0.1


def test_sphere_in_ball_faces():
    m = sphere_in_ball(0.2, 1.0, 0.5, 0.08, grading=0.5)
    assert np.all(m.signed_volumes() > 0)
    check_faces(m, ("sphere", "outer"))
    r = np.linalg.norm(m.points[np.unique(m.boundary_faces["sphere"])], axis=1)
    assert np.allclose(r, 0.2, atol=1e-9)
    assert 0.95 < m.face_area("sphere") / (4 * math.pi * 0.04) < 1.0  # inscribed, 2.5 triangles per radius


def test_errors_name_the_key():
    with pytest.raises(SceneError, match=r"'domain.size\[2\]'"):
        box((0, 0, 0), (1, 1, 0), 0.1)
    with pytest.raises(SceneError, match="'domain.size'"):
        box((0, 0, 0), (1, 1), 0.1)
    with pytest.raises(SceneError, match="'solver.mesh_size'"):
        ball((0, 0, 0), 1.0, -0.1)
    with pytest.raises(SceneError, match="'domain.radius'"):
        ball((0, 0, 0), 0.0, 0.1)
    with pytest.raises(SceneError, match="'domain.thickness'"):
        extruded(Domain(shape="rectangle"), 0.0, 0.1)
    with pytest.raises(SceneError, match="'domain.height'"):
        spread_cell(Domain(shape="rectangle"), -1.0, 0.1)
    with pytest.raises(SceneError, match="'domain.rim'"):
        spread_cell(Domain(shape="rectangle"), 0.1, 0.1, h_rim=0.2)
    with pytest.raises(SceneError, match="'solver.fiber_mesh_size'"):
        box((0, 0, 0), (1, 1, 1), 0.3, refine_near=[np.zeros((2, 3))])
    with pytest.raises(ValueError, match=r"refine_near\[0\]"):
        box((0, 0, 0), (1, 1, 1), 0.3, refine_near=[np.zeros((2, 2))], refine_size=0.1)
    with pytest.raises(TypeError):
        extruded("disk", 0.1, 0.1)


def test_cellmesh3d_validates_shapes():
    with pytest.raises(ValueError, match="points"):
        CellMesh3D(np.zeros((4, 2)), np.zeros((1, 4), int))
    with pytest.raises(ValueError, match="tets"):
        CellMesh3D(np.zeros((4, 3)), np.zeros((1, 3), int))
    m = box((0, 0, 0), (1, 1, 1), 0.5)
    with pytest.raises(ValueError, match="read-only"):
        m.points[0, 0] = 1.0
    assert "CellMesh3D(" in repr(m) and meshes3d.__all__
