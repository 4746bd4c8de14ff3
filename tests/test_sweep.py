"""Sweeps: the file format and its errors, points on 2 local dask workers and on a separately started
scheduler, failed points recorded, reruns skipping finished points, FEM meshes shipped, Fig 3a coarse."""

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from femfib.tools.sweep import SweepError, load_sweep, read_summary, run_sweep, set_key

ROOT = Path(__file__).resolve().parents[1]
BASE = {
    "name": "spot",
    "network": {"mu": 0.6, "lam": 0.4},
    "myosin": {
        "alpha": 1.0,
        "beta": 1.0,
        "d0": 0.001,
        "bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
        "free": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
    },
    "time": {"dt": 1e-3, "end": 0.02, "save_every": 0.01},
    "solver": {"method": "fd", "grid": 16},
}


def four_points(tmp_path, mu=(0.06, 0.6)):
    (tmp_path / "base.toml").write_text(
        'name = "spot"\n[network]\nmu = 0.6\nlam = 0.4\n[myosin]\nd0 = 0.001\n'
        "bound = [{ gaussian = { center = [0.5, 0.5], width = 0.1 } }]\n"
        "free = [{ gaussian = { center = [0.5, 0.5], width = 0.1 } }]\n"
        '[time]\ndt = 1e-3\nend = 0.02\nsave_every = 0.01\n[solver]\nmethod = "fd"\ngrid = 16\n'
    )
    p = tmp_path / "sweep.toml"
    p.write_text(
        'base = "base.toml"\ncombine = "grid"\n[[vary]]\nkey = "network.mu"\n'
        f'values = [{mu[0]}, {mu[1]}]\n[[vary]]\nkey = "myosin.d0"\nvalues = [0.001, 0.002]\n'
    )
    return p


def test_points_of_grid_and_zip_and_key_paths():
    sw = load_sweep(
        {
            "base": BASE,
            "vary": [
                {"key": "network.mu", "values": [0.1, 0.2, 0.3]},
                {"key": ["myosin.alpha", "myosin.beta"], "values": [0.5, 1.0]},
            ],
        }
    )
    pts = sw.points()
    assert len(pts) == 6 and sw.keys == ["network.mu", "myosin.alpha", "myosin.beta"]
    assert pts[1].values == {"network.mu": 0.1, "myosin.alpha": 1.0, "myosin.beta": 1.0}
    assert pts[1].scene["myosin"]["beta"] == 1.0 and pts[5].scene["network"]["mu"] == 0.3
    z = load_sweep(
        {
            "base": BASE,
            "combine": "zip",
            "vary": [
                {"key": "network.mu", "values": [0.1, 0.2]},
                {"key": ["network.lam", "myosin.d0"], "values": [[0.5, 0.01], [0.6, 0.02]]},
            ],
        }
    )
    assert [p.values for p in z.points()] == [
        {"network.mu": 0.1, "network.lam": 0.5, "myosin.d0": 0.01},
        {"network.mu": 0.2, "network.lam": 0.6, "myosin.d0": 0.02},
    ]
    scene = {"fiber": [{"name": "a", "KE": 1.0}, {"name": "b", "KE": 2.0, "adhesion": {"k": 1.0}}]}
    set_key(scene, "fiber.b.KE", 5.0)
    set_key(scene, "fiber.b.adhesion.k", 50.0)
    assert (
        scene["fiber"][1]["KE"] == 5.0 and scene["fiber"][1]["adhesion"]["k"] == 50.0 and scene["fiber"][0]["KE"] == 1.0
    )


@pytest.mark.parametrize(
    "data, match",
    [
        ({"vary": []}, "sweep key 'base': missing"),
        ({"base": BASE, "combine": "cross"}, "sweep key 'combine'"),
        ({"base": BASE, "vary": [{"key": "network.mu", "values": [1]}], "extra": 1}, "sweep key 'extra': unknown"),
        ({"base": BASE, "vary": [{"key": "network.mux", "values": [1.0]}]}, r"sweep key 'vary\[0\].key'.*network.mux"),
        ({"base": BASE, "vary": [{"key": "fiber.top.KE", "values": [1.0]}]}, r"vary\[0\].key.*no fiber named 'top'"),
        ({"base": BASE, "vary": [{"key": "network.mu", "values": 0.6}]}, r"vary\[0\].values.*non-empty list"),
        (
            {
                "base": BASE,
                "combine": "zip",
                "vary": [{"key": "network.mu", "values": [1.0, 2.0]}, {"key": "myosin.d0", "values": [0.1]}],
            },
            "same number of values",
        ),
        ({"base": {**BASE, "network": {"mu": -1}}, "vary": []}, "sweep key 'base'.*network.mu"),
    ],
)
def test_sweep_file_errors_name_the_key(data, match):
    with pytest.raises(SweepError, match=match):
        load_sweep(data)


def test_four_points_on_two_local_workers_failed_point_and_rerun(tmp_path):
    p = four_points(tmp_path, mu=(0.06, -1.0))  # μ = −1: two points fail, the other two run
    out = tmp_path / "out"
    rows = run_sweep(p, out, workers=2, progress=False)
    assert [r["status"] for r in rows] == ["completed", "completed", "failed", "failed"]
    assert "network.mu" in rows[2]["error"]
    summary = read_summary(out / "summary.csv")
    assert len(summary) == 4
    cols = list(summary[0])
    for c in (
        "point",
        "network.mu",
        "myosin.d0",
        "status",
        "wall_time",
        "final_max_speed",
        "m_peak",
        "m_halfwidth",
        "b_peak",
        "b_halfwidth",
        "error",
    ):
        assert c in cols, c
    assert summary[0]["network.mu"] == 0.06 and summary[1]["myosin.d0"] == 0.002
    assert 0.1 < summary[0]["m_halfwidth"] < 0.25 and summary[0]["m_peak"] > 0.5
    assert (out / "point_0000" / "series.csv").exists() and (
        out / "point_0001" / "status.txt"
    ).read_text() == "completed\n"
    # a larger d0 spreads the free myosin more
    assert summary[1]["b_halfwidth"] > summary[0]["b_halfwidth"]
    # rerun: finished points are read back, failed ones run again
    stamp = (out / "point_0000" / "series.csv").stat().st_mtime_ns
    rows2 = run_sweep(p, out, workers=1, progress=False)
    assert rows2[0].get("skipped") and not rows2[2].get("skipped")
    assert (out / "point_0000" / "series.csv").stat().st_mtime_ns == stamp
    assert rows2[0]["m_peak"] == rows[0]["m_peak"]


def _wait_for(path: Path, timeout=60):
    t0 = time.time()
    while not path.exists():
        if time.time() - t0 > timeout:
            raise TimeoutError(path)
        time.sleep(0.2)


def test_four_points_on_a_separately_started_scheduler(tmp_path):
    dask = Path(sys.executable).with_name("dask")
    sf = tmp_path / "scheduler.json"
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    procs = [
        subprocess.Popen(
            [
                str(dask),
                "scheduler",
                "--host",
                "127.0.0.1",
                "--port",
                "0",
                "--no-dashboard",
                "--scheduler-file",
                str(sf),
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    ]
    try:
        _wait_for(sf)
        address = json.loads(sf.read_text())["address"]
        procs.append(
            subprocess.Popen(
                [str(dask), "worker", address, "--nworkers", "2", "--nthreads", "1", "--no-dashboard"],
                env=env,
                stdout=subprocess.DEVNULL,
                stderr=subprocess.DEVNULL,
            )
        )
        p = four_points(tmp_path)
        r = subprocess.run(
            [
                sys.executable,
                "-m",
                "femfib.cli",
                "sweep",
                str(p),
                "--out",
                str(tmp_path / "out"),
                "--scheduler",
                address,
                "--quiet",
            ],
            capture_output=True,
            text=True,
            timeout=300,
            env=env,
        )
        assert r.returncode == 0, r.stderr
        assert "4 points, 4 finished, 0 failed" in r.stdout
        rows = read_summary(tmp_path / "out" / "summary.csv")
        assert [x["status"] for x in rows] == ["completed"] * 4
        # the same numbers as a local run of the same points
        local = run_sweep(p, tmp_path / "local", workers=2, progress=False)
        assert np.allclose([x["final_max_speed"] for x in rows], [x["final_max_speed"] for x in local], rtol=1e-12)
    finally:
        for pr in reversed(procs):
            pr.terminate()
        for pr in procs:
            try:
                pr.wait(timeout=20)
            except subprocess.TimeoutExpired:
                pr.kill()


def test_fem_points_get_their_mesh_from_the_main_process(tmp_path):
    import femfib.geometry.mesh as meshes

    base = {**BASE, "solver": {"method": "fem", "mesh_size": 0.15}}
    sw = load_sweep({"base": base, "vary": [{"key": "network.mu", "values": [0.3, 0.6]}]})
    meshes.mesh_for_scene.cache_clear()
    rows = run_sweep(sw, tmp_path, workers=2, progress=False)
    assert [r["status"] for r in rows] == ["completed", "completed"], rows
    assert meshes.mesh_for_scene.cache_info().misses == 1  # one mesh, built here, for both points
    assert rows[0]["final_max_speed"] > rows[1]["final_max_speed"]  # less viscous: faster


def test_fig3a_coarse_on_two_workers(tmp_path):
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    from studies.fig3a_myosin_sweep import fig3a_myosin_sweep as study

    res = study.run("coarse", workers=2, out=tmp_path)
    top, bottom = res["femfib-fd"]["top"]["rows"], res["femfib-fd"]["bottom"]["rows"]
    assert len(top) == len(bottom) == 4 and all(r["status"] in ("completed", "steady") for r in top + bottom)
    by = {(r["myosin.d0"], r["network.mu"]): r for r in bottom}
    # a less viscous network contracts the spot faster: higher, narrower bound myosin
    assert by[(0.001, 0.06)]["m_peak"] > by[(0.001, 0.6)]["m_peak"]
    assert by[(0.001, 0.06)]["m_halfwidth"] < by[(0.001, 0.6)]["m_halfwidth"]
    tb = {(r["myosin.d0"], r["myosin.alpha"]): r for r in top}
    # fast exchange lets diffusion pull bound myosin down; slow exchange keeps it on the network
    assert tb[(0.01, 1.0)]["m_peak"] < tb[(0.01, 0.1)]["m_peak"]
    png = study.draw(res, tmp_path / "maps.png")
    assert png.stat().st_size > 10000
    assert (tmp_path / "top_summary.csv").exists() and (tmp_path / "bottom_summary.csv").exists()
