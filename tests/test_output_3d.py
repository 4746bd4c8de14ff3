"""3D frames: a 3D scene's run folder holds tetra10 fields whose edge nodes are the midpoints of
VTK's tetra10 edges, with velocity (3 components), bound and free myosin; series.csv as in 2D."""

import csv

import meshio
import numpy as np

import femfib

VTK_TETRA10_EDGES = ((0, 1), (1, 2), (0, 2), (0, 3), (1, 3), (2, 3))


def test_3d_run_writes_tetra10_frames(tmp_path):
    scene = {
        "domain": {
            "shape": "extruded",
            "footprint": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5},
            "thickness": 0.2,
        },
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {"bound": [{"gaussian": {"center": [0.5, 0.5, 0.1], "width": 0.2}}]},
        "time": {"dt": 0.01, "end": 0.02},
        "solver": {"method": "fem", "mesh_size": 0.25},
    }
    run = femfib.simulate(scene, out=tmp_path / "run")
    assert run.status == "completed"
    m = meshio.read(tmp_path / "run" / "fields_00002.vtu")
    cells = m.cells_dict["tetra10"]
    p = m.points
    for k, (a, b) in enumerate(VTK_TETRA10_EDGES):
        assert np.allclose(p[cells[:, 4 + k]], 0.5 * (p[cells[:, a]] + p[cells[:, b]]))
    assert m.point_data["velocity"].shape == (len(p), 3)
    assert np.abs(m.point_data["velocity"][:, 2]).max() > 0  # a real 3D flow
    assert m.cell_data["bound_myosin"][0].shape == (len(cells),)
    assert m.point_data["free_myosin"].shape == (len(p),)
    rows = list(csv.DictReader(open(tmp_path / "run" / "series.csv")))
    assert len(rows) == 3 and float(rows[-1]["total_myosin"]) > 0
