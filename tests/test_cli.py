"""Every command end to end on small scenes, as a user runs them: validate, run, plot, movie, compare,
sweep (see test_sweep.py for the scheduler), a SIGKILL at a random moment, folder rules."""

import csv
import os
import random
import signal
import subprocess
import sys
import time
import tomllib
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
COMMANDS = ("run", "check", "scenes", "plot", "validate", "sweep", "movie", "compare", "restart")

SPOT = """name = "{name}"
[network]
mu = 0.6
lam = 0.4
[myosin]
d0 = 0.002
bound = [{{ gaussian = {{ center = [0.5, 0.5], width = 0.1 }} }}]
free = [{{ gaussian = {{ center = [0.5, 0.5], width = 0.1 }} }}]
[[fiber]]
name = "f"
points = [[0.2, 0.2], [0.8, 0.2]]
n_points = 16
Fs = 0.5
xi = 0.018
[time]
dt = {dt}
end = {end}
save_every = {save}
[solver]
grid = 16
mesh_size = 0.1
coupling = "implicit"
"""


def femfib(*args, cwd, timeout=600):
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.run(
        [sys.executable, "-m", "femfib.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=timeout,
        env=env,
    )


def scene_file(tmp_path, name="spot", dt=2e-3, end=0.04, save=0.01):
    p = tmp_path / f"{name}.toml"
    p.write_text(SPOT.format(name=name, dt=dt, end=end, save=save))
    return p


@pytest.mark.parametrize("command", COMMANDS)
def test_every_command_has_help_with_an_example(command, tmp_path):
    r = femfib(command, "--help", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "example" in r.stdout and "femfib " + command in r.stdout


# the broken scenes of the test suite (tests/test_scene.py, tests/test_fuzz.py): one clear line each
sys.path.insert(0, str(Path(__file__).parent))
from test_scene import spot_scene  # noqa: E402

BROKEN = [
    ({"netwrok": {}}, "netwrok"),
    ({"network": {"muu": 0.6}}, "network.muu"),
    ({"network": {"mu": "big"}}, "network.mu"),
    ({"network": {"mu": 0.0}}, "network.mu"),
    ({"network": {"mu": 0.6, "lam": -0.1}}, "network.lam"),
    ({"network": {"mu": 0.6, "zeta": 0.0}}, "network.zeta"),
    ({"time": {"dt": 0.0}}, "time.dt"),
    ({"time": {"end": -1.0}}, "time.end"),
    ({"solver": {"grid": 4}}, "solver.grid"),
    ({"solver": {"grid": 32.5}}, "solver.grid"),
    ({"solver": {"method": "fdm"}}, "solver.method"),
    ({"myosin": {"bound": [{"gaussian": {"width": 0.0}}]}}, "myosin.bound[0].gaussian.width"),
    ({"myosin": {"bound": [{"gausian": {"width": 0.1}}]}}, "myosin.bound[0]"),
    ({"domain": {"shape": "disk", "center": [0.5, 0.5], "radius": 0.5}}, "solver.method"),
    ({"fiber": [{"name": "a"}, {"name": "b", "KE": -1.0}]}, "fiber[1].KE"),
    (
        {"fiber": [{"name": "left"}], "event": [{"time": 1.0, "ablate": {"fiber": "lft", "after_node": 3}}]},
        "event[0].ablate.fiber",
    ),
    ({"fiber": [{"name": "out", "points": [[2.0, 0.5], [3.0, 0.5]]}]}, "fiber[0].points"),
    ({"fiber": [{"name": "dot", "points": [[0.5, 0.5], [0.5, 0.5]]}]}, "fiber[0].points"),
    ({"solver": {"grid": 100000}}, "solver.grid"),
    ({"time": {"dt": 100.0, "end": 1.0}}, "time.dt"),
    ({"network": {"mu": 0.6, "zeta": 1e-300}}, "network.zeta"),
]


def test_validate_prints_one_clear_line_per_broken_scene(tmp_path):
    from femfib.scene.toml import to_toml

    for i, (over, key) in enumerate(BROKEN):
        p = tmp_path / f"broken{i}.toml"
        p.write_text(to_toml(spot_scene(**over)))
        r = femfib("validate", p, cwd=tmp_path)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and r.stdout == "", (over, r.stderr, r.stdout)
        assert lines[0].startswith(f"{p}: error: scene key '{key}'"), lines[0]
    ok = scene_file(tmp_path)
    r = femfib("validate", ok, cwd=tmp_path)
    assert r.returncode == 0 and r.stdout == r.stderr == ""
    big = scene_file(tmp_path, "long", end=1e9)
    r = femfib("validate", big, cwd=tmp_path)
    assert r.returncode == 0 and "warning: scene key 'time.end'" in r.stdout and "estimated wall time" in r.stdout
    # run refuses before any work, with the same line
    r = femfib("run", tmp_path / "broken18.toml", "--out", tmp_path / "never", cwd=tmp_path)
    assert r.returncode == 2 and "solver.grid" in r.stderr and "GiB" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "never").exists()


def test_run_plot_movie_and_the_folder_rules(tmp_path):
    p = scene_file(tmp_path)
    out = tmp_path / "out"
    r = femfib("run", p, "--out", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (out / "status.txt").read_text() == "completed\n"
    r = femfib("plot", out, "--kind", "all", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    for name in ("overview.png", "plot_myosin.png", "plot_lengths.png", "plot_velocity_line.png"):
        assert (out / name).stat().st_size > 5000, name
    r = femfib("movie", out, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    mp4 = out / "movie.mp4"
    assert mp4.stat().st_size > 1000 and mp4.read_bytes()[4:8] == b"ftyp"
    r = femfib("movie", out, "--gif", cwd=tmp_path)
    assert r.returncode == 0 and (out / "movie.gif").read_bytes()[:3] == b"GIF"
    # the same scene again: replaced, said in one line
    r = femfib("run", p, "--out", out, "--quiet", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0 and r.stderr.count("replacing the earlier run of this scene") == 1
    assert not (out / "movie.mp4").exists()  # the old run's files went with it
    # another scene into it: refused, unless --overwrite
    q = scene_file(tmp_path, "other", end=0.02)
    r = femfib("run", q, "--out", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 2 and "holds the run of a different scene ('spot')" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1
    r = femfib("run", q, "--out", out, "--quiet", "--overwrite", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0 and tomllib.loads((out / "scene.toml").read_text())["name"] == "other"
    # an unwritable folder: one clear line
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    try:
        if os.access(locked, os.W_OK):  # root ignores permissions
            target = Path("/proc/femfib-cannot-write-here")
        else:
            target = locked / "run"
        r = femfib("run", p, "--out", target, "--quiet", cwd=tmp_path)
        assert (
            r.returncode == 2 and r.stderr.strip().startswith("femfib: cannot write to") and "Traceback" not in r.stderr
        )
        assert len(r.stderr.strip().splitlines()) == 1
    finally:
        locked.chmod(0o700)


def test_the_completion_line_names_the_pieces_of_a_cut_fiber_and_no_nan(tmp_path):
    p = scene_file(tmp_path, end=0.02)
    p.write_text(p.read_text() + '[[event]]\ntime = 0.01\nablate = { fiber = "f", after_node = 7 }\n')
    r = femfib("run", p, "--out", tmp_path / "out", "--quiet", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("femfib: completed"))
    assert "length:f.0" in line and "length:f.1" in line and "length:f " not in line and "nan" not in line


def test_fem_frames_hold_the_full_p2_field(tmp_path):
    import meshio

    import femfib

    d = tomllib.loads(SPOT.format(name="p2", dt=2e-3, end=0.004, save=0.002))
    d["solver"]["method"] = "fem"
    run = femfib.simulate(d, out=tmp_path)
    m = meshio.read(tmp_path / "fields_00001.vtu")
    net = run.model.network
    assert m.cells[0].type == "triangle6" and len(m.points) == net.scalar_basis.N
    assert np.allclose(m.point_data["velocity"][:, :2], net.nodal_values(run.states[1].u))
    # the midpoint values are the P2 field's own, not the mean of the ends
    c = m.cells[0].data
    mid = m.point_data["velocity"][c[:, 3], :2]
    ends = 0.5 * (m.point_data["velocity"][c[:, 0], :2] + m.point_data["velocity"][c[:, 1], :2])
    assert np.abs(mid - ends).max() > 1e-6
    assert np.allclose(run.velocity(m.points[c[:10, 3], :2], frame=1), mid[:10], atol=1e-12)


def test_compare_writes_a_figure_and_a_table(tmp_path):
    p = scene_file(tmp_path, end=0.02)
    r = femfib("compare", p, "--out", tmp_path / "cmp", "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert (tmp_path / "cmp" / "compare.png").stat().st_size > 10000
    rows = list(csv.DictReader(open(tmp_path / "cmp" / "differences.csv")))
    q = {row["quantity"].split(" (")[0]: row for row in rows}
    # the FEM-vs-FD differences at this coarse resolution are small but not zero
    assert 0 < float(q["total_myosin"]["rel_diff"]) < 1e-3  # both conserve ∫ m + b
    assert 0 < float(q["final velocity on a 21x21 lattice"]["rel_diff"]) < 0.3
    assert "max_speed" in r.stdout and "|fem - fd|" in r.stdout
    assert "final position of fiber 'f'" in r.stdout and "nan" not in r.stdout  # a distance only: blanks
    r = femfib("compare", tmp_path / "nope.toml", cwd=tmp_path)
    assert r.returncode == 2 and "does not exist" in r.stderr


def test_sweep_command_on_two_local_workers(tmp_path):
    p = scene_file(tmp_path, end=0.02)
    sw = tmp_path / "sweep.toml"
    sw.write_text(
        f'base = "{p.name}"\n[[vary]]\nkey = "fiber.f.KE"\nvalues = [1.0, 4.0]\n'
        '[[vary]]\nkey = "myosin.d0"\nvalues = [0.001, 0.002]\n'
    )
    r = femfib("sweep", sw, "--out", tmp_path / "sw", "--workers", 2, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    rows = list(csv.DictReader(open(tmp_path / "sw" / "summary.csv")))
    assert len(rows) == 4 and {"fiber.f.KE", "myosin.d0", "final_length:f", "tau_L:f"} <= set(rows[0])
    assert float(rows[2]["final_length:f"]) > float(rows[0]["final_length:f"])  # stiffer: shortens less
    bad = tmp_path / "bad.toml"
    bad.write_text(f'base = "{p.name}"\n[[vary]]\nkey = "fiber.g.KE"\nvalues = [1.0]\n')
    r = femfib("sweep", bad, "--out", tmp_path / "sw2", cwd=tmp_path)
    assert r.returncode == 2 and "no fiber named 'g'" in r.stderr and len(r.stderr.strip().splitlines()) == 1


def _wait_rows(path: Path, n: int, proc, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and len(path.read_text().splitlines()) > n:
            return
        if proc.poll() is not None:
            raise AssertionError(f"run ended early: {proc.stderr.read()}")
        time.sleep(0.05)
    raise TimeoutError(path)


def check_folder_readable(out: Path):
    """Every file of a killed run's folder reads; series and frames agree up to the last saved frame."""
    import meshio

    from femfib.tools.plots import frames, read_series

    s = read_series(out)
    fr = frames(out)
    assert len(fr) >= 1 and len(s["time"]) >= len(fr)
    assert np.allclose(s["time"][: len(fr)], [t for t, _, _ in fr], rtol=0, atol=1e-12)
    for _, a, b in fr:
        for name in (a, b):
            if name:
                meshio.read(out / name)
    with np.load(out / "fibers.npz") as z:
        assert z["f"].shape[1:] == (16, 2) and len(z["f:time"]) >= 1
    with np.load(out / "checkpoint.npz") as z:
        assert float(z["time"]) <= s["time"][-1] + 1e-12
    tomllib.loads((out / "scene.toml").read_text())
    return s, fr


def test_sigkill_at_a_random_moment_leaves_a_readable_folder(tmp_path):
    p = scene_file(tmp_path, dt=1e-3, end=50.0, save=0.002)
    out = tmp_path / "out"
    rng = random.Random()
    seed = rng.randrange(10**6)
    delay = random.Random(seed).uniform(0.0, 1.5)
    proc = subprocess.Popen(
        [sys.executable, "-m", "femfib.cli", "run", str(p), "--out", str(out), "--quiet", "--checkpoint-every", "0.5"],
        cwd=tmp_path,
        stderr=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )
    try:
        _wait_rows(out / "series.csv", 2, proc)
        time.sleep(delay)
        killed_at = time.time()
        proc.send_signal(signal.SIGKILL)
        proc.wait(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
    s, fr = check_folder_readable(out)
    assert (out / "status.txt").read_text().strip() == "running", seed
    # checkpoints every 0.5 s of wall time here (30 s by default): the last one is at most that old,
    # plus the time to the next saved frame (2 steps) and some slack for a loaded machine
    assert killed_at - (out / "checkpoint.npz").stat().st_mtime < 0.5 + 2.0, seed
    assert killed_at - (out / "fibers.npz").stat().st_mtime < 0.5 + 2.0, seed
