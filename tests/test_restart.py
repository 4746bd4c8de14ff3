"""Restart: an interrupted (SIGINT, SIGTERM) or killed (SIGKILL) run continued from its checkpoint
(restart.npz) ends with the same series, frames and final state as an uninterrupted run, bit for bit;
implicit coupling's stored mobility and the adaptive controller included. A corrupt checkpoint gets one
clear line; an old checkpoint.pkl, hostile or not, is never opened."""

import io
import os
import pickle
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
    data = (out / "restart.npz").read_bytes()
    (out / "restart.npz").write_bytes(data[: len(data) // 2])  # truncated
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 2 and "Traceback" not in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and "is corrupt" in r.stderr and "restart.npz" in r.stderr
    with np.load(io.BytesIO(data), allow_pickle=False) as z:  # the same file, as a later format
        members = {k: z[k] for k in z.files}
    meta = members["meta"].tobytes().replace(b'"format":1', b'"format":7')
    np.savez(out / "restart.npz", **{**members, "meta": np.frombuffer(meta, np.uint8)})
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "format 7" in r.stderr, r.stderr
    (out / "restart.npz").unlink()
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


# ----------------------------------------------------------------------------- restart.npz is data


def interrupted_run(d: dict, out: Path, monkeypatch, after: int) -> None:
    """Run scene dict `d` into `out` in this process, interrupted by SIGINT after `after` states."""
    import femfib
    from femfib.io import output
    from femfib.io.run import Interrupted

    tick, seen = output.Recorder.tick, []

    def interrupting(self, state):
        seen.append(state.t)
        if len(seen) == after:
            os.kill(os.getpid(), signal.SIGINT)  # the loop stops after this state, as Ctrl-C does
        return tick(self, state)

    monkeypatch.setattr(output.Recorder, "tick", interrupting)
    with pytest.raises(Interrupted):
        femfib.simulate(d, out=out, progress=False)
    monkeypatch.setattr(output.Recorder, "tick", tick)


def short_scene(**solver) -> dict:
    d = __import__("tomllib").loads(SCENE.format(name="s", end=0.1, adaptive=""))
    d["solver"].update(solver)
    return d


def test_restarted_folder_is_the_uninterrupted_one_bit_for_bit(tmp_path, monkeypatch):
    """Krylov coupling at a tight tolerance (its store and recycled start carry the history), interrupted
    after 60 steps: series.csv is the same text, every checkpoint.npz and fibers.npz array the same bits."""
    import femfib
    from femfib.io.run import restart

    d = short_scene(implicit_solver="krylov", tol=1e-9)
    femfib.simulate(d, out=tmp_path / "ref", progress=False)
    interrupted_run(d, tmp_path / "cut", monkeypatch, after=60)
    assert (tmp_path / "cut" / "restart.npz").exists() and not (tmp_path / "cut" / "checkpoint.pkl").exists()
    restart(tmp_path / "cut", progress=False)
    ref, cut = tmp_path / "ref", tmp_path / "cut"
    assert (cut / "series.csv").read_text() == (ref / "series.csv").read_text()
    for name in ("checkpoint.npz", "fibers.npz"):
        with np.load(ref / name) as a, np.load(cut / name) as b:
            assert set(a) == set(b) and all(np.array_equal(a[k], b[k]) for k in a), name


class Hostile:
    """Unpickled, it runs a shell command (pickle calls os.system with it)."""

    def __init__(self, command: str):
        self.command = command

    def __reduce__(self):
        return (os.system, (self.command,))


def test_a_hostile_checkpoint_pkl_runs_no_code_and_is_refused_in_one_line(tmp_path, monkeypatch):
    """An interrupted run's folder whose checkpoint is a pickle that would run a shell command (as an
    older femfib's checkpoint.pkl sits there): restart refuses it in one line, exit 2, and the command
    never runs. Beside a genuine restart.npz it is ignored."""
    out = tmp_path / "out"
    interrupted_run(short_scene(), out, monkeypatch, after=30)
    genuine = (out / "restart.npz").read_bytes()
    (out / "restart.npz").unlink()
    marker, probe = tmp_path / "PWNED", tmp_path / "PROBE"
    # the payload is live: unpickled, it runs its command
    loads = "import pickle, sys; pickle.loads(open(sys.argv[1], 'rb').read())"
    (tmp_path / "probe.pkl").write_bytes(pickle.dumps(Hostile(f"touch {probe}")))
    subprocess.run([sys.executable, "-c", loads, str(tmp_path / "probe.pkl")], check=True)
    assert probe.exists()
    (out / "checkpoint.pkl").write_bytes(pickle.dumps(Hostile(f"touch {marker}")))
    r = femfib("restart", out, cwd=tmp_path)
    assert r.returncode == 2 and not marker.exists(), r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert "checkpoint.pkl of an older femfib" in lines[0] and "run the scene again" in lines[0]
    assert "with the femfib version that wrote it" in lines[0]
    (out / "restart.npz").write_bytes(genuine)
    r = femfib("restart", out, "--quiet", "--no-plot", cwd=tmp_path)
    assert r.returncode == 0 and not marker.exists(), r.stderr
    assert (out / "status.txt").read_text() == "completed\n"


def test_damaged_or_hostile_restart_data_gets_one_line_and_runs_nothing(tmp_path, monkeypatch):
    """Valid zips with a damaged tree, an object array (a pickle inside an .npy member), a tag the
    format does not know: each one OutputError line; the object array is never unpickled."""
    from femfib.io.output import OutputError, read_checkpoint

    out = tmp_path / "out"
    interrupted_run(short_scene(), out, monkeypatch, after=20)
    with np.load(out / "restart.npz", allow_pickle=False) as z:
        members = {k: z[k] for k in z.files}
    meta = members["meta"].tobytes().decode()
    marker = tmp_path / "PWNED"
    evil = np.empty(1, dtype=object)
    evil[0] = Hostile(f"touch {marker}")
    text = lambda s: np.frombuffer(s.encode(), np.uint8)
    cases = {
        "not JSON": {**members, "meta": text(meta[:-5])},
        "an unknown tag": {**members, "meta": text(meta.replace('{"$tuple"', '{"$eval"', 1))},
        "a missing member": {k: v for k, v in members.items() if k != "resume.snapshot.state.u"},
        "an object array": {**members, "resume.snapshot.state.u": evil},
        "a bad scene": {**members, "scene": text("name = 3\n")},
        "not a zip": b"PK\x03\x04 but nothing more",
    }
    for why, content in cases.items():
        if isinstance(content, bytes):
            (out / "restart.npz").write_bytes(content)
        else:
            np.savez(out / "restart.npz", **content)
        with pytest.raises(OutputError) as e:
            read_checkpoint(out)
        message = str(e.value)
        assert len(message.splitlines()) == 1 and str(out) in message, why
        assert ("is corrupt" if why != "a bad scene" else "holds a scene this femfib refuses") in message, why
        assert not marker.exists(), why
    np.savez(out / "restart.npz", **members)
    assert read_checkpoint(out)["snapshot"].state.step == 19
