"""simulate() and `femfib run`: the output contract, early stops that keep their data, the CLI."""

import csv
import subprocess
import sys

import numpy as np
import pytest

import femfib
from femfib.stepping.stepper import SimulationError


def spot_scene(end=0.02, **solver):
    return {
        "name": "spot",
        "network": {"mu": 0.6, "lam": 0.4},
        "myosin": {
            "alpha": 0.5,
            "beta": 0.5,
            "d0": 0.002,
            "bound": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
            "free": [{"gaussian": {"center": [0.5, 0.5], "width": 0.1}}],
        },
        "time": {"dt": 1e-3, "end": end, "save_every": 0.005},
        "solver": {"method": "fd", "grid": 16, **solver},
    }


def test_series_contract_and_output_folder(tmp_path):
    run = femfib.simulate(spot_scene(), out=tmp_path)
    s = run.series
    assert list(s) == [
        "time",
        "max_speed",
        "iterations",
        "max_bound_myosin",
        "max_free_myosin",
        "total_myosin",
        "dt",
        "myosin_substeps",
        "myosin_outflow",  # added in 0.2 after the others, as every new column is
    ]
    assert np.all(s["dt"] == 1e-3) and np.all(s["myosin_substeps"][1:] == 1)
    assert np.allclose(s["time"], [0, 0.005, 0.01, 0.015, 0.02])
    assert s["max_speed"][0] > 0  # row 0: velocity solved from the initial myosin
    for f in ("series.csv", "fields.pvd", "scene.toml", "checkpoint.npz", "status.txt", "fields_00000.vtu"):
        assert (tmp_path / f).exists(), f
    rows = list(csv.DictReader(open(tmp_path / "series.csv")))
    assert len(rows) == 5 and float(rows[-1]["time"]) == pytest.approx(0.02)
    assert (tmp_path / "status.txt").read_text().strip() == "completed"
    resolved = femfib.load_scene(
        {
            k: v
            for k, v in __import__("tomllib").loads((tmp_path / "scene.toml").read_text()).items()
            if k not in ("physics", "versions")
        }
    )
    assert resolved.myosin.alpha == 0.5 and resolved.time.save_every == 0.005
    sample = run.velocity([[0.7, 0.5]])
    assert sample.shape == (1, 2) and sample[0, 0] < 0  # toward the spot


def test_fields_open_in_meshio(tmp_path):
    import meshio

    femfib.simulate(spot_scene(end=0.005), out=tmp_path)
    m = meshio.read(tmp_path / "fields_00001.vtu")
    assert set(m.point_data) == {"velocity"} and "bound_myosin" in m.cell_data
    assert m.point_data["velocity"].shape == (17 * 17, 3)


def test_steady_state_stop():
    d = spot_scene(end=50.0)
    d["myosin"]["d0"] = 0.05
    d["myosin"]["alpha"] = d["myosin"]["beta"] = 2.0
    d["time"] = {"dt": 5e-3, "end": 50.0, "save_every": 0.5, "steady_tol": 1e-3, "steady_window": 0.2}
    run = femfib.simulate(d)
    assert run.status == "steady"
    assert run.series["time"][-1] < 50.0


def test_a_fiber_leaving_the_domain_stops_the_run_and_keeps_the_data(tmp_path):
    d = {
        "name": "escape",
        "network": {"mu": 0.6, "lam": 0.4},
        "fiber": [{"name": "f", "points": [[0.2, 0.01], [0.8, 0.01]], "n_points": 12, "rest_length": 2.0, "KE": 50.0}],
        "time": {"dt": 0.02, "end": 2.0},
        "solver": {"method": "fd", "grid": 16, "coupling": "explicit"},
    }
    with pytest.raises(SimulationError) as e:
        femfib.simulate(d, out=tmp_path)
    assert "fiber 'f'" in str(e.value) and "outside the domain" in str(e.value)
    assert len(e.value.run.series["time"]) >= 1
    assert (tmp_path / "status.txt").read_text().startswith("failed")
    rows = list(csv.DictReader(open(tmp_path / "series.csv")))
    assert len(rows) == len(e.value.run.series["time"])
    assert np.load(tmp_path / "fibers.npz")["f"].shape[1:] == (12, 2)


def _femfib(*args, cwd):
    return subprocess.run([sys.executable, "-m", "femfib.cli", *args], cwd=cwd, capture_output=True, text=True)


def test_cli_runs_the_default_scene(tmp_path):
    r = _femfib("run", "--quiet", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "output written to" in r.stdout
    assert (tmp_path / "femfib-output" / "default" / "series.csv").exists()


def test_cli_reports_a_bad_scene_by_key(tmp_path):
    (tmp_path / "bad.toml").write_text("[network]\nmu = -1\n[myosin]\nbound = [{ gaussian = { width = 0.1 } }]\n")
    r = _femfib("run", "bad.toml", cwd=tmp_path)
    assert r.returncode == 2
    assert "network.mu" in r.stderr
    assert not (tmp_path / "femfib-output").exists()  # nothing written before validation


def test_package_does_not_import_matplotlib():
    """Every module of femfib imports (and a run runs) without matplotlib: only femfib.tools.plots draws."""
    code = (
        "import sys, pkgutil, importlib, femfib\n"
        "for m in pkgutil.walk_packages(femfib.__path__, 'femfib.'):\n"
        "    if m.name != 'femfib.__main__':  # the command line itself, run on import\n"
        "        importlib.import_module(m.name)\n"
        "assert 'femfib.tools.plots' in sys.modules\n"
        "print('matplotlib' in sys.modules)\n"
        "femfib.simulate({'network': {'mu': 0.6}, 'myosin': {'bound': [{'gaussian': {'width': 0.1}}]}, "
        "'time': {'end': 0.002}, 'solver': {'grid': 8}}); print('matplotlib' in sys.modules)"
    )
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stdout.split() == ["False", "False"]


def test_frames_written_at_the_fast_zlib_level_read_back_exactly(tmp_path):
    import zlib

    import meshio
    import meshio.vtu._vtu as vtu

    from femfib.io.output import _vtu_zlib_level

    pts = np.random.default_rng(0).random((50, 3))
    cells = [("triangle", np.array([[0, 1, 2], [2, 3, 4]]))]
    vel = np.random.default_rng(1).standard_normal((50, 3))
    with _vtu_zlib_level(1):
        assert vtu.zlib is not zlib
        meshio.write_points_cells(tmp_path / "a.vtu", pts, cells, point_data={"velocity": vel})
    assert vtu.zlib is zlib  # restored
    back = meshio.read(tmp_path / "a.vtu")
    assert np.array_equal(back.points, pts) and np.array_equal(back.point_data["velocity"], vel)


def test_frame_writer_keeps_order_and_raises_a_failed_write_in_the_caller():
    from femfib.io.output import _FrameWriter

    w, done = _FrameWriter(depth=2), []
    for i in range(5):
        w.submit(done.append, i)
    w.drain()
    assert done == [0, 1, 2, 3, 4]

    def fail():
        raise OSError("disk full")

    w.submit(fail)
    with pytest.raises(OSError, match="disk full"):
        w.drain()
    w.close()


def test_frame_checkpoints_wait_until_they_fit_their_time_budget(tmp_path, monkeypatch):
    """Every checkpoint_every (20) frames a checkpoint is due, at least a third of checkpoint_seconds
    (here 90 s) after the last — and not before its own cost fits in CHECKPOINT_BUDGET (2 %) of the
    time since: on a fake clock where a frame takes 0.5 s and a checkpoint 1 s, frame checkpoints come
    50 s apart (frames 120, 220, 320) instead of 30 s (80, 140, ...)."""
    import time as real_time

    from femfib.io import output

    class Clock:
        t = 0.0

        def monotonic(self):
            return self.t

        def perf_counter(self):
            return real_time.perf_counter()

    clock = Clock()
    monkeypatch.setattr(output, "_time", clock)
    done = []
    orig_write, orig_checkpoint, orig_npz = output.OutputFolder.write, output.OutputFolder.checkpoint, output.npz_bytes

    def write(self, state, row, run):
        clock.t += 0.5
        orig_write(self, state, row, run)

    def checkpoint(self, state, run):
        done.append(self._frame)
        orig_checkpoint(self, state, run)

    def npz(**arrays):  # twice inside checkpoint() (checkpoint.npz, fibers.npz): it takes 1 s
        clock.t += 0.5
        return orig_npz(**arrays)

    monkeypatch.setattr(output.OutputFolder, "write", write)
    monkeypatch.setattr(output.OutputFolder, "checkpoint", checkpoint)
    monkeypatch.setattr(output, "npz_bytes", npz)
    orig_files = output.OutputFolder._write_checkpoint

    def write_files(self, files):  # on the frame thread; no time on the fake clock
        orig_files(self, files)
        self._checkpoint_write_cost = 0.0

    monkeypatch.setattr(output.OutputFolder, "_write_checkpoint", write_files)
    scene = spot_scene(grid=8)
    scene["time"] = {"dt": 1e-3, "end": 0.4, "save_every": 0.001}
    femfib.simulate(scene, out=tmp_path, checkpoint_seconds=90.0, progress=False)
    assert output.CHECKPOINT_BUDGET == 0.02
    assert done[0] == 1 and done[-1] == 401 and done[1:-1] == [120, 220, 320], done


def test_a_wide_cut_opens_a_ring_without_the_removed_nodes():
    """ablate.remove on a closed fiber, through the time loop: the piece keeps the other nodes, starting
    after the removed ones, with their velocities (nodes 19, 0, 1 of 20 go when cutting after 18)."""
    d = {
        "name": "ring-cut",
        "fiber": [
            {
                "name": "r",
                "points": [[0.3, 0.3], [0.7, 0.3], [0.7, 0.7], [0.3, 0.7]],
                "n_points": 20,
                "closed": True,
                "drag": 1.0,
                "KE": 0.1,
                "rest_length": 1.5,
            }
        ],
        "event": [{"time": 0.002, "ablate": {"fiber": "r", "after_node": 18, "remove": 3}}],
        "time": {"dt": 1e-3, "end": 0.004, "save_every": 0.001},
    }
    run = femfib.simulate(d, progress=False)
    ring, piece = run.fibers["r"], run.fibers["r.0"]
    assert piece.shape[1] == 17 and ring.shape[1] == 20
    # the piece's first frame is the cut's, one step after the ring's last: the ring's nodes 2..18
    assert run.fiber_times["r.0"][0] == pytest.approx(run.fiber_times["r"][-1] + 1e-3)
    assert np.abs(piece[0] - ring[-1][2:19]).max() < 0.01
    assert np.abs(piece[0] - ring[-1][np.r_[3:20, 0:0]]).max() > 0.01  # (not shifted by one node)
    assert any("removing 3 node(s)" in e for st in run.states for e in st.events)


def _blas_threads_now() -> int:
    from threadpoolctl import threadpool_info

    return max(i["num_threads"] for i in threadpool_info() if i["user_api"] == "blas")


@pytest.mark.parametrize("scene_threads, caller_threads", [(1, 2), (2, 1)])
def test_steps_are_computed_with_the_scenes_blas_threads_and_the_caller_keeps_its_own(scene_threads, caller_threads):
    from threadpoolctl import threadpool_limits

    scene = femfib.load_scene(spot_scene(end=0.005, blas_threads=scene_threads))
    model = femfib.build_model(scene)
    inner, inside = model.network.solve, []

    def solve(load):
        inside.append(_blas_threads_now())
        return inner(load)

    model.network.solve = solve
    with threadpool_limits(limits=caller_threads, user_api="blas"):
        between = [_blas_threads_now() for _ in femfib.steps(scene, model)]
    assert len(inside) >= 5 and set(inside) == {scene_threads}
    assert len(between) == 6 and set(between) == {caller_threads}


def test_blas_threads_below_one_is_a_scene_error_naming_the_key():
    with pytest.raises(femfib.SceneError, match="solver.blas_threads"):
        femfib.load_scene(spot_scene(blas_threads=0))


def test_a_folder_from_an_older_femfib_is_the_same_scene_when_only_new_keys_are_missing(tmp_path):
    """scene.toml written before a key existed (here solver.blas_threads): the same scene, read
    with that key's default; a real change is still another scene."""
    import tomllib

    import tomli_w

    from femfib.io.output import OutputError, prepare_folder

    scene = femfib.load_scene(spot_scene(end=0.004))
    femfib.simulate(scene, out=tmp_path / "o", progress=False)
    toml = tmp_path / "o" / "scene.toml"
    old = tomllib.loads(toml.read_text())
    del old["solver"]["blas_threads"]
    toml.write_text(tomli_w.dumps(old))
    assert "replacing the earlier run" in prepare_folder(tmp_path / "o", scene)
    femfib.simulate(scene, out=tmp_path / "o", progress=False)
    old = tomllib.loads(toml.read_text())
    del old["solver"]["blas_threads"]
    old["solver"]["grid"] = 24
    toml.write_text(tomli_w.dumps(old))
    with pytest.raises(OutputError, match="different scene"):
        prepare_folder(tmp_path / "o", scene)


def test_checkpoints_are_written_on_the_frame_thread_and_are_on_disk_when_the_run_ends(tmp_path, monkeypatch):
    """The steps do not wait for a checkpoint's files: they are written on the frame thread, after
    the frames queued before them, and the folder is complete when simulate returns."""
    import threading

    from femfib.io import output
    from femfib.io.output import read_checkpoint

    writers = []
    orig = output.atomic_savez

    def write(path, **members):
        if path.name == "restart.npz":
            writers.append(threading.current_thread().name)
        orig(path, **members)

    monkeypatch.setattr(output, "atomic_savez", write)
    run = femfib.simulate(spot_scene(end=0.02), out=tmp_path / "o", progress=False)
    assert len(writers) >= 2 and all(w.startswith("femfib-frames") for w in writers), writers
    data = read_checkpoint(tmp_path / "o")
    assert data["snapshot"].state.step == run.final.step
    assert (tmp_path / "o" / "status.txt").read_text().strip() == "completed"
