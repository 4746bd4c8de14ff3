"""``run.velocity(points, frame, outside=np.nan)``: a lattice over a cell's bounding box sampled in
one call, NaN where it leaves the cell, for finite differences, FEM in 2D and 3D and a free outline
(on the frame's own moved mesh). Inside, the values are the plain sampling's, bit for bit; which
points count as outside is the domain's own inside test; without `outside` nothing changes."""

import numpy as np
import pytest

import femfib
from femfib.network import OutsideDomainError
from femfib.network.fem import PointLocator, locate_or_mark

SPOT = {"bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.15}}]}


def lattice(lo, hi, n):
    g = [np.linspace(a, b, n) for a, b in zip(lo, hi)]
    return np.stack(np.meshgrid(*g, indexing="ij"), axis=-1).reshape(-1, len(lo))


def check(run, P, inside, frame=-1):
    U = run.velocity(P, frame, outside=np.nan)
    assert U.shape == P.shape
    assert np.array_equal(np.isfinite(U).all(axis=1), inside)
    assert np.isnan(U[~inside]).all() and (~inside).any() and inside.any()
    assert np.array_equal(U[inside], run.velocity(P[inside], frame))  # the plain sampling's values
    assert np.array_equal(run.velocity(P[inside], frame, outside=0.0), U[inside])
    return U


def test_finite_differences():
    run = femfib.simulate(
        {"network": {"mu": 0.6}, "myosin": SPOT, "time": {"dt": 0.01, "end": 0.01}, "solver": {"grid": 16}},
        progress=False,
    )
    P = lattice((-0.1, -0.1), (1.1, 1.1), 25)
    inside = (P >= 0).all(axis=1) & (P <= 1).all(axis=1)
    check(run, P, inside)
    assert np.isfinite(run.velocity([[1.05, 0.5]])).all()  # without `outside`: extrapolated, as before
    assert np.isnan(run.velocity([[np.nan, 0.5]], outside=np.nan)).all()


def test_fem_2d_disk_and_the_plain_sampling_still_refuses():
    run = femfib.simulate(
        {
            "domain": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.4},
            "network": {"mu": 0.6},
            "myosin": SPOT,
            "time": {"dt": 0.01, "end": 0.01},
            "solver": {"method": "fem", "mesh_size": 0.1},
        },
        progress=False,
    )
    P = lattice((0.013, 0.007), (0.991, 0.987), 40)  # no point on the outline (an exact tie)
    check(run, P, run.model.mesh.contains(P))
    with pytest.raises(OutsideDomainError):
        run.velocity([[0.5, 0.5], [0.99, 0.99]])


def test_fem_3d_box():
    run = femfib.simulate(
        {
            "domain": {"shape": "box", "size": [1.0, 1.0, 0.2]},
            "network": {"mu": 0.6, "lam": 0.4},
            "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.1], "width": 0.2}}]},
            "time": {"dt": 0.01, "end": 0.01},
            "solver": {"method": "fem", "mesh_size": 0.25},
        },
        progress=False,
    )
    P = lattice((-0.05, -0.05, -0.03), (1.05, 1.05, 0.23), 12)
    inside = (P >= 0).all(axis=1) & (P <= [1.0, 1.0, 0.2]).all(axis=1)
    U = check(run, P, inside)
    assert U.shape[1] == 3


def test_a_free_outline_is_sampled_on_its_frames_own_mesh():
    from femfib.geometry.curves import inside_polygon

    run = femfib.simulate(
        {
            "domain": {
                "shape": "disk",
                "center": [0.0, 0.0],
                "radius": 1.0,
                "boundary": "free",
                "protrusion": {"speed": 1.0},  # uniform: the disk grows
            },
            "network": {"mu": 0.6, "lam": 0.4},
            "myosin": {"bound": [{"gaussian": {"center": [0.0, 0.0], "width": 0.4}}]},
            "time": {"dt": 0.02, "end": 0.1},
            "solver": {"method": "fem", "mesh_size": 0.2},
        },
        progress=False,
    )
    P = lattice((-1.31, -1.29), (1.33, 1.27), 41)
    for frame in (0, -1):
        xy = run.outline(frame)
        n = len(xy)
        edges = np.column_stack([np.arange(n), (np.arange(n) + 1) % n])
        check(run, P, inside_polygon(P, xy, edges), frame)
    grown = np.hypot(P[:, 0], P[:, 1])
    ring = (grown > 1.02) & (grown < 1.04)  # outside the first frame's disk, inside the last frame's
    assert np.isfinite(run.velocity(P[ring], -1, outside=np.nan)).all()
    assert np.isnan(run.velocity(P[ring], 0, outside=np.nan)).all()


def test_locate_or_mark_matches_the_locator_inside_and_is_exact_at_the_edge():
    import skfem

    mesh = skfem.MeshTri.init_circle(3)
    loc = PointLocator(mesh)
    P = lattice((-1.2, -1.2), (1.2, 1.2), 61)
    cells, xi, inside = locate_or_mark(loc, P)
    c2, x2 = loc(P[inside])
    assert np.array_equal(cells[inside], c2) and np.allclose(xi[inside], x2)
    for p in P[~inside][:50]:
        with pytest.raises(OutsideDomainError):
            loc(p[None])
