"""The edges of the command line a new user finds (issue 24): every case ends in one clear line per
problem and no traceback; warnings are `femfib: warning:` lines, each once; pictures of every kind
are drawn the same way from a folder; a GIF's frame delay is 1/fps."""

import json
import os
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

sys.path.insert(0, str(Path(__file__).parent))
from test_cli import SPOT, femfib, scene_file  # noqa: E402

CUT = (
    SPOT
    + """[[event]]
time = 0.01
ablate = {{ fiber = "f", after_node = 7 }}
"""
)


def one_line(r, *needles, rc=2, stream="stderr"):
    text = getattr(r, stream)
    lines = [ln for ln in text.strip().splitlines() if ln.strip()]
    assert r.returncode == rc, (r.returncode, r.stdout, r.stderr)
    assert "Traceback" not in r.stderr + r.stdout, r.stderr
    assert len(lines) == 1, lines
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_folder_named_like_a_builtin_scene_does_not_hide_it(tmp_path):
    (tmp_path / "default").mkdir()  # as `femfib run --out default` leaves it
    r = femfib("check", "default", cwd=tmp_path)
    assert r.returncode == 0 and 'name = "default"' in r.stdout and "Traceback" not in r.stderr, r.stderr
    r = femfib("validate", "default", cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == r.stderr == "", r.stderr
    one_line(femfib("compare", "default", cwd=tmp_path), "compare needs a rectangle")
    (tmp_path / "results").mkdir()
    one_line(femfib("run", "results", cwd=tmp_path), "'results' is a folder, not a scene file")
    one_line(femfib("validate", "results", cwd=tmp_path), "'results' is a folder, not a scene file")


def test_a_missing_scene_names_the_builtin_scenes_like_it(tmp_path):
    line = one_line(femfib("run", "fig5", cwd=tmp_path), "does not exist")
    assert "fig5-edge" in line and "fig5-centre" in line
    one_line(femfib("validate", "fig5", cwd=tmp_path), "fig5-edge")
    one_line(femfib("run", "nothing-like-it", cwd=tmp_path), "femfib scenes")


def test_an_unreachable_scheduler_is_one_line_at_once(tmp_path):
    p = scene_file(tmp_path, end=0.004, save=0.002)
    sw = tmp_path / "sweep.toml"
    sw.write_text(f'base = "{p.name}"\n[[vary]]\nkey = "fiber.f.KE"\nvalues = [1.0, 2.0]\n')
    t0 = time.time()
    r = femfib("sweep", sw, "--out", tmp_path / "sw", "--scheduler", f"tcp://127.0.0.1:{free_port()}", cwd=tmp_path)
    one_line(r, "cannot reach the dask scheduler")
    assert time.time() - t0 < 25  # not dask's 30 s of retries


BROKEN_FOR_CHECK = [
    ("fiber outside", {"fiber": [{"name": "out", "points": [[2.0, 0.5], [3.0, 0.5]]}]}, "fiber[0].points"),
    ("zero length", {"fiber": [{"name": "dot", "points": [[0.5, 0.5], [0.5, 0.5]]}]}, "fiber[0].points"),
    ("dt > end", {"time": {"dt": 100.0, "end": 1.0}}, "time.dt"),
    ("huge grid", {"solver": {"grid": 100000}}, "solver.grid"),
    ("tiny mesh", {"solver": {"method": "fem", "mesh_size": 1e-5}}, "solver.mesh_size"),
]


@pytest.mark.parametrize("case, over, key", BROKEN_FOR_CHECK, ids=[c[0] for c in BROKEN_FOR_CHECK])
def test_check_refuses_what_validate_refuses(tmp_path, case, over, key):
    from test_scene import spot_scene

    from femfib.scene.toml import to_toml

    p = tmp_path / "broken.toml"
    p.write_text(to_toml(spot_scene(**over)))
    one_line(femfib("check", p, cwd=tmp_path), f"error: scene key '{key}'")
    assert femfib("check", p, cwd=tmp_path).stdout == ""  # no resolved scene for a refused one


def test_warnings_are_femfib_lines_each_once(tmp_path):
    r = femfib("validate", "mask-cell", cwd=tmp_path)
    lines = r.stdout.strip().splitlines()
    assert r.returncode == 0 and r.stderr == "", r.stderr
    assert len(lines) == 2 and all(": warning: mask 'sample-cell-mask.png'" in ln for ln in lines), lines
    r = femfib("check", "mask-cell", cwd=tmp_path)
    warn = r.stderr.strip().splitlines()
    assert r.returncode == 0 and len(warn) == 2 and all(w.startswith("femfib: warning: mask") for w in warn), warn
    assert "UserWarning" not in r.stderr and "scene.py" not in r.stderr and "resolve.py" not in r.stderr
    # a run's own warning (an unresolved cut) in one line, without a source line
    p = tmp_path / "cut.toml"
    p.write_text(CUT.format(name="cut", dt=2e-3, end=0.02, save=0.01))
    r = femfib("run", p, "--out", tmp_path / "cut", "--quiet", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    cut = [ln for ln in r.stderr.splitlines() if "ablation of fiber 'f'" in ln]
    assert len(cut) == 1 and cut[0].startswith("femfib: warning: ") and "Warning:" not in r.stderr, r.stderr


def test_a_sweep_shows_its_workers_warnings_once_and_writes_json(tmp_path):
    p = tmp_path / "cut.toml"
    p.write_text(CUT.format(name="cut", dt=2e-3, end=0.02, save=0.01))
    sw = tmp_path / "sweep.toml"
    sw.write_text(f'base = "{p.name}"\n[[vary]]\nkey = "fiber.f.KE"\nvalues = [1.0, 2.0, 3.0]\n')
    r = femfib("sweep", sw, "--out", tmp_path / "sw", "--workers", 2, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    cut = [ln for ln in r.stderr.splitlines() if "ablation of fiber 'f'" in ln]
    assert len(cut) == 1 and cut[0].startswith("femfib: warning: ") and "UnresolvedCutWarning" not in r.stderr
    for i in range(3):
        text = (tmp_path / "sw" / f"point_{i:04d}" / "point.json").read_text()

        def no_nan(c):
            raise AssertionError(f"point.json holds {c}, which is not JSON")

        row = json.loads(text, parse_constant=no_nan)
        assert row["status"] == "completed" and None in row.values()  # NaN (a τ_L not fitted) as null
    # a rerun reads them back (null as NaN) and skips the points
    r = femfib("sweep", sw, "--out", tmp_path / "sw", "--workers", 1, "--quiet", cwd=tmp_path)
    assert r.returncode == 0 and "3 finished" in r.stdout, r.stderr


def test_sweep_points_are_validated_before_the_sweep_starts(tmp_path):
    p = scene_file(tmp_path, end=0.004, save=0.002)
    sw = tmp_path / "sweep.toml"
    sw.write_text(f'base = "{p.name}"\n[[vary]]\nkey = "solver.grid"\nvalues = [16, 100000]\n')
    r = femfib("sweep", sw, "--out", tmp_path / "sw", "--workers", 1, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    lines = r.stderr.strip().splitlines()
    assert "nothing was run" in lines[0] and len(lines) == 2
    assert "point_0001 (solver.grid = 100000): error: scene key 'solver.grid'" in lines[1]
    assert not (tmp_path / "sw").exists()


def test_completed_runs_drop_the_checkpoint_and_restart_writes_every_file(tmp_path):
    p = scene_file(tmp_path, end=0.02)
    out = tmp_path / "out"
    r = femfib("run", p, "--out", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert not (out / "restart.npz").exists() and (out / "checkpoint.npz").exists()
    assert not (out / "checkpoint.pkl").exists()  # no longer written
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 0 and "already completed: nothing to continue" in r.stdout
    # kept on request; a run killed right after its last state continues to the same files
    r = femfib("run", p, "--out", out, "--quiet", "--keep-checkpoint", cwd=tmp_path)
    assert r.returncode == 0 and (out / "restart.npz").exists(), r.stderr
    (out / "status.txt").write_text("running\n")
    (out / "overview.png").unlink()
    r = femfib("restart", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (out / "overview.png").stat().st_size > 20_000 and "picture of the final state" in r.stdout
    assert (out / "status.txt").read_text() == "completed\n" and not (out / "restart.npz").exists()


def test_run_announces_adaptive_steps_in_time_and_plot_checks_the_frame(tmp_path):
    p = tmp_path / "a.toml"
    p.write_text(SPOT.format(name="a", dt=2e-3, end=0.02, save=0.01) + "")
    text = p.read_text().replace("save_every = 0.01\n", "save_every = 0.01\nadaptive = { tol = 1e-4 }\n")
    p.write_text(text)
    r = femfib("run", p, "--out", tmp_path / "a", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "adaptive steps to t = 0.02" in r.stdout and " 10 steps" not in r.stdout
    one_line(femfib("plot", tmp_path / "a", "--frame", 999, cwd=tmp_path), "no frame 999", "3 frames")
    r = femfib("plot", tmp_path / "a", "--frame", 1, cwd=tmp_path)
    assert r.returncode == 0, r.stderr


def test_validate_predicts_events_after_the_end_and_unstable_explicit_adhesion(tmp_path):
    p = tmp_path / "late.toml"
    p.write_text(CUT.format(name="late", dt=2e-3, end=0.004, save=0.002))
    line = one_line(femfib("validate", p, cwd=tmp_path), "warning: scene key 'event[0].time'", rc=0, stream="stdout")
    assert "never happens" in line
    # explicit stiff forces named (auto would take them implicitly here: dt λ_max(M K) > 1)
    stiff = (
        SPOT.format(name="stiff", dt=1e-3, end=0.05, save=0.01)
        .replace("xi = 0.018\n", 'xi = 0.018\nadhesion = { k = 10000.0, nodes = "ends" }\n')
        .replace('coupling = "implicit"', 'coupling = "implicit"\nstiff_forces = "explicit"')
    )
    p = tmp_path / "stiff.toml"
    p.write_text(stiff)
    line = one_line(femfib("validate", p, cwd=tmp_path), "warning: scene key 'time.dt'", rc=0, stream="stdout")
    assert "adhesion springs" in line and "blow up" in line and "stiff_forces" in line
    # ... and it does: the run fails, and its picture says so
    r = femfib("run", p, "--out", tmp_path / "stiff", "--quiet", cwd=tmp_path)
    assert r.returncode == 3 and "Traceback" not in r.stderr and "marked failed" in r.stdout, r.stderr
    assert (tmp_path / "stiff" / "overview.png").stat().st_size > 20_000
    # the same springs treated implicitly: nothing to say
    p.write_text(stiff.replace('stiff_forces = "explicit"', 'stiff_forces = "implicit"'))
    r = femfib("validate", p, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == "", r.stdout


def test_finite_element_orders_in_a_finite_difference_scene_are_said_to_be_ignored(tmp_path):
    import tomllib

    import femfib
    from femfib.validate import validate

    d = tomllib.loads(SPOT.format(name="fd", dt=2e-3, end=0.004, save=0.002))
    assert not [f for f in validate(d)[1] if f.key.startswith("solver.")]
    d["solver"].update(myosin_order=1, order=1)
    found = {f.key: f for f in validate(d)[1]}
    for key in ("solver.myosin_order", "solver.order"):
        assert found[key].level == "warning" and 'method = "fd" ignores it' in found[key].message
    lines = []
    femfib.simulate(d, progress=False, log=lines.append)  # the run says so too, and runs
    assert sum("solver.myosin_order" in ln and ln.startswith("femfib: warning:") for ln in lines) == 1
    d["solver"]["method"] = "fem"  # where they mean something: nothing to say
    assert not [f for f in validate(d)[1] if f.key in found]


def test_gif_delay_is_one_over_fps_and_run_and_plot_draw_the_same_overview(tmp_path):
    from PIL import Image

    p = scene_file(tmp_path, end=0.02, save=0.005)
    out = tmp_path / "out"
    r = femfib("run", p, "--out", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    drawn_by_run = np.asarray(Image.open(out / "overview.png"))
    r = femfib("plot", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert np.array_equal(np.asarray(Image.open(out / "overview.png")), drawn_by_run)
    r = femfib("movie", out, "--gif", "--fps", 4, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    with Image.open(out / "movie.gif") as im:
        durations = []
        for i in range(im.n_frames):
            im.seek(i)
            durations.append(im.info["duration"])
    from femfib.tools.plots import frames

    assert len(durations) == len(frames(out)) > 2 and all(d == 250 for d in durations), durations  # 1/4 s


def test_mask_help_has_an_example(tmp_path):
    r = femfib("mask", "--help", cwd=tmp_path)
    assert r.returncode == 0 and "example" in r.stdout and "femfib mask " in r.stdout


@pytest.mark.filterwarnings("ignore::UserWarning")  # the sample mask's second region and hole: said on purpose
def test_mask_prints_a_domain_table_whose_file_works_where_it_goes(tmp_path, capsys, monkeypatch):
    import shutil

    from femfib import builtin_scenes, load_scene
    from femfib.cli import main

    monkeypatch.chdir(tmp_path)  # paths on the command line are the user's, from where they stand

    (tmp_path / "data").mkdir()
    (tmp_path / "scenes").mkdir()
    shutil.copy(builtin_scenes()["mask-cell"].parent / "sample-cell-mask.png", tmp_path / "data" / "c.png")
    rest = '[network]\nmu = 0.6\n[myosin]\nbound = [{ uniform = { amplitude = 1.0 } }]\n[solver]\nmethod = "fem"\n'
    for extra, folder in (([], tmp_path / "elsewhere"), (["--scene-dir", "scenes"], tmp_path / "scenes")):
        assert main(["mask", "data/c.png", "--pixel-size", "0.004", "--out", str(tmp_path / "p.png"), *extra]) == 0
        r = capsys.readouterr()
        assert len(r.err.strip().splitlines()) == 2  # two warnings, each once
        table = r.out[r.out.index("[domain]") :].split("femfib: wrote")[0]
        folder.mkdir(exist_ok=True)
        (folder / "cell.toml").write_text(table + rest)
        assert load_scene(folder / "cell.toml").domain.shape == "mask"
    assert 'file = "../data/c.png"' in table


def test_compare_says_what_its_differences_are_relative_to(tmp_path):
    import csv

    p = scene_file(tmp_path, end=0.01)
    r = femfib("compare", p, "--out", tmp_path / "cmp", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "cmp" / "differences.csv")))
    names = [row["quantity"].split(" (")[0] for row in rows]
    assert not {"dt", "myosin_substeps", "iterations"} & set(names), names
    assert all(row["relative_to"] for row in rows)
    assert "max |fd|" in r.stdout
    assert not (tmp_path / "cmp" / "fem" / "restart.npz").exists()


def test_no_traceback_for_an_internal_error(tmp_path):
    """A bug is one line too (the traceback on request)."""
    code = (
        "import femfib.cli as c, sys\n"
        "def boom(args): raise RuntimeError('boom')\n"
        "c._cmd_scenes = boom\n"
        "sys.exit(c.main(['scenes']))\n"
    )
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, cwd=tmp_path)
    one_line(r, "internal error (RuntimeError: boom)", "FEMFIB_TRACEBACK=1", rc=1)


def test_compare_takes_auto_for_the_fem_side_of_an_fpi_scene():
    """FPI diverges on P2 point loads: compare's FEM run of a scene asking for it uses auto, and says so."""
    import femfib
    from femfib.tools.compare import FPI_ON_FEM, method_variants

    said = []
    scene = femfib.load_scene(femfib.builtin_scenes()["square-fiber-fd"])
    assert scene.solver.coupling == "fpi"
    v = method_variants(scene, said.append)
    assert v["fem"].solver.coupling == "auto" and v["fd"].solver.coupling == "fpi"
    assert said == [f"femfib: {FPI_ON_FEM}"]
