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


def cube_frame(n=3):
    """A unit cube of 6 n³ tetrahedra (Kuhn's split), with f = x + 2y + 3z at the vertices."""
    import skfem

    mesh = skfem.MeshTet.init_tensor(*(np.linspace(0, 1, n + 1),) * 3)
    p = mesh.p.T
    f = p @ [1.0, 2.0, 3.0]
    return {
        "t": 0.0,
        "points": p,
        "cells": [("tetra", mesh.t.T)],
        "point_data": {"f": f, "velocity": np.tile([1.0, 2.0, 3.0], (len(p), 1))},
        "cell_data": {"bound_myosin": [np.arange(mesh.t.shape[1], dtype=float)]},
        "fibers": [np.array([[0.2, 0.1, 0.3], [0.2, 0.9, 0.3], [0.8, 0.9, 0.7], [0.8, 0.1, 0.5]])],
        "names": ["f"],
    }


def test_a_plane_section_of_tetrahedra_is_exact_for_linear_fields():
    from femfib.tools.sections import section

    fr = cube_frame()
    for axis, value in [(2, 0.3), (1, 0.5), (0, 1 / 3)]:  # the last through a layer of vertices
        s = section(fr, axis, value, stretch=2.0)
        P, T = s["points"], s["cells"][0][1]
        a = P[T[:, 1]] - P[T[:, 0]]
        b = P[T[:, 2]] - P[T[:, 0]]
        assert np.isclose(0.5 * np.abs(a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]).sum(), 2.0)  # 1 × 1, stretched 2
        i, j = {2: (0, 1), 1: (0, 2), 0: (1, 2)}[axis]
        x = np.zeros((len(P), 3))
        x[:, axis], x[:, i], x[:, j] = value, P[:, 0], P[:, 1] / 2.0
        assert np.allclose(s["point_data"]["f"], x @ [1.0, 2.0, 3.0])
        assert np.allclose(s["point_data"]["velocity"], [[(1.0, 2.0, 3.0)[i], 2.0 * (1.0, 2.0, 3.0)[j]]])
        assert len(s["cell_data"]["bound_myosin"][0]) == len(T)
    # fibers: the (x, y) polyline on a horizontal plane, its crossings on a vertical one
    assert np.allclose(section(fr, 2, 0.3)["fibers"][0], fr["fibers"][0][:, :2])
    assert np.allclose(section(fr, 1, 0.5)["fibers"][0], [[0.2, 0.3], [0.8, 0.6]])


def test_a_3d_run_draws_its_overview_plot_and_movie(tmp_path, capsys):
    import subprocess
    import sys

    import tomli_w

    d = femfib.scene_to_dict(femfib.load_scene(femfib.builtin_scenes()["spread-cell"]))
    d["time"].update(end=0.02, save_every=0.01)
    d["event"] = []
    (tmp_path / "cell.toml").write_text(tomli_w.dumps(d))
    cli = [sys.executable, "-m", "femfib"]
    run = lambda *a: subprocess.run(cli + list(a), capture_output=True, text=True, cwd=tmp_path)
    r = run("run", "cell.toml", "--out", "out", "--quiet")
    assert r.returncode == 0 and "no overview" not in r.stderr, r.stderr
    first = (tmp_path / "out" / "overview.png").read_bytes()
    assert len(first) > 50_000
    r = run("plot", "out", "--kind", "all")
    assert r.returncode == 0 and r.stderr == "", r.stderr  # every kind drawn, none left out
    assert (tmp_path / "out" / "overview.png").read_bytes() == first  # the run's and plot's pictures agree
    for kind in ("myosin", "lengths", "velocity_line"):
        assert (tmp_path / "out" / f"plot_{kind}.png").stat().st_size > 20_000, kind
    from femfib.cli import main

    out = str(tmp_path / "out")
    assert main(["plot", out, "--kind", "line", "--line", "0.2", "0.5", "0.01", "0.8", "0.5", "0.01"]) == 0
    assert main(["plot", out, "--kind", "line", "--line", "0.2", "0.5", "0.8", "0.5"]) == 2
    err = capsys.readouterr().err
    assert "3D run's line needs 3 coordinates" in err and len(err.splitlines()) == 1
    r = run("movie", "out", "--gif")
    assert r.returncode == 0 and (tmp_path / "out" / "movie.gif").stat().st_size > 20_000, r.stderr
