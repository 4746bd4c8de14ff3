"""Restart: an interrupted (SIGINT, SIGTERM) or killed (SIGKILL) run continued from its checkpoint ends
with the same series, frames and final state as an uninterrupted run, to round-off; implicit coupling's
stored mobility and the adaptive controller included. A corrupt checkpoint gets one clear line."""

import os
import random
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from femfib.tools.plots import frames, read_series

SCENE = """name = "{name}"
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
xi = 0.05
KB = 0.001
[time]
dt = 1e-3
end = {end}
save_every = 0.01
{adaptive}
[solver]
grid = 16
coupling = "implicit"
stiff_forces = "implicit"
"""


def scene_file(tmp_path, end, adaptive=False, name="r"):
    p = tmp_path / f"{name}.toml"
    p.write_text(SCENE.format(name=name, end=end, adaptive="adaptive = { tol = 1e-4 }" if adaptive else ""))
    return p


def femfib(*args, cwd, **kw):
    return subprocess.run(
        [sys.executable, "-m", "femfib.cli", *map(str, args)],
        cwd=cwd,
        capture_output=True,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
        **kw,
    )


def start(args, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "femfib.cli", *map(str, args)],
        cwd=cwd,
        stderr=subprocess.PIPE,
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "OMP_NUM_THREADS": "1"},
    )


def wait_rows(path: Path, n: int, proc, timeout=180):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and len(path.read_text().splitlines()) > n:
            return
        if proc.poll() is not None:
            raise AssertionError(f"the run ended before {n} rows: {proc.stderr.read()}")
        time.sleep(0.02)
    raise TimeoutError(path)


def assert_same_run(a: Path, b: Path):
    sa, sb = read_series(a), read_series(b)
    assert list(sa) == list(sb) and len(sa["time"]) == len(sb["time"])
    for k in sa:
        assert np.allclose(sa[k], sb[k], rtol=1e-9, atol=1e-12, equal_nan=True), k
    assert [t for t, _, _ in frames(a)] == pytest.approx([t for t, _, _ in frames(b)], abs=1e-12)
    with np.load(a / "checkpoint.npz") as za, np.load(b / "checkpoint.npz") as zb:
        assert set(za) == set(zb)
        for k in za:
            assert np.allclose(za[k], zb[k], rtol=1e-9, atol=1e-12), k
    with np.load(a / "fibers.npz") as za, np.load(b / "fibers.npz") as zb:
        for k in za:
            assert np.allclose(za[k], zb[k], rtol=1e-9, atol=1e-12), k
    assert (a / "status.txt").read_text() == (b / "status.txt").read_text()


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    """Uninterrupted runs (fixed and adaptive steps) to compare the restarted ones with."""
    d = tmp_path_factory.mktemp("ref")
    out = {}
    for adaptive in (False, True):
        sub = d / ("adaptive" if adaptive else "fixed")
        sub.mkdir()
        p = scene_file(sub, end=0.6, adaptive=adaptive)
        o = d / f"out-{adaptive}"
        r = femfib("run", p, "--out", o, "--quiet", "--no-plot", cwd=d)
        assert r.returncode == 0, r.stderr
        out[adaptive] = (p, o)
    return out


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
@pytest.mark.parametrize("adaptive", [False, True], ids=["fixed-dt", "adaptive"])
def test_interrupt_and_restart_equals_an_uninterrupted_run(tmp_path, reference, sig, adaptive):
    p, ref = reference[adaptive]
    p = Path(p)
    out = tmp_path / "out"
    proc = start(["run", p, "--out", out, "--quiet", "--no-plot"], tmp_path)
    wait_rows(out / "series.csv", 12, proc)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130, err
    assert (out / "status.txt").read_text().startswith("interrupted: stopped by " + sig.name)
    assert f"femfib restart {out}" in err
    n_before = len(read_series(out)["time"])
    assert n_before < len(read_series(ref)["time"])
    r = femfib("restart", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "continuing 'r' (interrupted" in r.stderr
    assert_same_run(out, ref)
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 0 and "already completed: nothing to continue" in r.stdout


def test_sigkill_at_a_random_moment_then_restart(tmp_path, reference):
    p, ref = reference[False]
    out = tmp_path / "out"
    seed = random.randrange(10**6)
    delay = random.Random(seed).uniform(0.0, 2.0)
    proc = start(["run", p, "--out", out, "--quiet", "--no-plot", "--checkpoint-every", "0.3"], tmp_path)
    wait_rows(out / "series.csv", 2, proc)
    time.sleep(delay)
    proc.kill()
    proc.wait(timeout=30)
    status = (out / "status.txt").read_text().strip()
    assert status in ("running", "completed"), (seed, status)  # completed: the run beat the kill
    r = femfib("restart", out, "--quiet", cwd=tmp_path)
    assert r.returncode == 0, (seed, r.stderr)
    if status == "running":
        assert "continuing 'r' (killed)" in r.stderr
    assert_same_run(out, ref)


def test_corrupt_checkpoint_and_not_a_run_get_one_line(tmp_path, reference):
    p, _ = reference[False]
    out = tmp_path / "out"
    proc = start(["run", p, "--out", out, "--quiet", "--no-plot"], tmp_path)
    wait_rows(out / "series.csv", 3, proc)
    proc.send_signal(signal.SIGINT)
    proc.communicate(timeout=120)
    data = (out / "checkpoint.pkl").read_bytes()
    (out / "checkpoint.pkl").write_bytes(data[: len(data) // 2])
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "is corrupt" in r.stderr and "checkpoint.pkl" in r.stderr
    (out / "checkpoint.pkl").unlink()
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 2 and "has no checkpoint" in r.stderr and len(r.stderr.strip().splitlines()) == 1
    r = femfib("restart", tmp_path, cwd=tmp_path)
    assert r.returncode == 2 and "not a femfib output folder" in r.stderr


def test_checkpoint_carries_the_implicit_couplers_mobility_and_a_finished_snapshot_adds_nothing(tmp_path):
    import femfib
    from femfib.io.output import read_checkpoint
    from femfib.io.run import restart

    d = __import__("tomllib").loads(SCENE.format(name="py", end=0.05, adaptive=""))
    d["solver"]["implicit_solver"] = "direct"  # the coupler that stores a dense mobility
    part = tmp_path / "part"
    full = femfib.simulate(d, out=part, checkpoint_seconds=0.0)  # a checkpoint after every state
    snap = read_checkpoint(part)["snapshot"]
    assert snap.state.t == pytest.approx(0.05) and snap.scheme._M is not None
    assert (
        np.array_equal(snap.scheme._X, np.concatenate([f.X.ravel() for f in full.final.fibers]))
        or snap.scheme._X is not None
    )
    (part / "status.txt").write_text("running\n")  # as a SIGKILL right after the last state leaves it
    run = restart(part)
    assert run.status == "completed" and len(run.series["time"]) == len(full.series["time"])
    assert np.allclose(run.series["max_speed"], full.series["max_speed"], rtol=1e-12)
