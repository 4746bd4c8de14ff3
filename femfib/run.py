"""`simulate`: the time loop wrapped with checks, saving, checkpoints, signals and progress."""

from __future__ import annotations

import signal
import sys
import threading
import time as _time
from contextlib import contextmanager
from pathlib import Path

from .model import Model, build_model
from .output import Recorder, Run, prepare_folder
from .scene import Scene, SceneError, load_scene
from .simulation import SimulationError, steps

__all__ = ["simulate", "default_scene", "builtin_scenes", "Interrupted"]


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived during a run; the folder was closed with status 'interrupted'."""


def builtin_scenes() -> dict[str, Path]:
    """Scenes shipped with femfib, by name."""
    folder = Path(__file__).resolve().parent / "scenes"
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def default_scene() -> Scene:
    return load_scene(builtin_scenes()["default"])


class _Progress:
    """A tqdm bar (step rate, t, dt, solves a step) on a terminal; a plain log line every
    `every` seconds otherwise; nothing when disabled."""

    def __init__(self, total: int, enabled: bool | None, desc: str, every: float = 10.0):
        self.bar = None
        self.log = False
        tty = sys.stderr.isatty()
        if enabled is None:
            enabled, self.log = tty, not tty
        if enabled and tty:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit="step", leave=False, dynamic_ncols=True)
        elif enabled:
            self.log = True
        self.total, self.desc, self.every = total, desc, every
        self.t0 = self.last = _time.monotonic()
        self.n = self.solves = 0

    def update(self, state, dt: float):
        self.n += 1
        self.solves += max(int(state.iterations), 1)
        if self.bar is not None:
            self.bar.update(1)
            if self.n % 10 == 0 or self.n == self.total:
                self.bar.set_postfix_str(f"t={state.t:.4g} dt={dt:.2g} solves/step={self.solves / self.n:.2g}", refresh=False)
        elif self.log and _time.monotonic() - self.last >= self.every:
            self.last = now = _time.monotonic()
            rate = self.n / max(now - self.t0, 1e-9)
            print(f"femfib: {self.desc}: step {state.step}/{self.total}, t = {state.t:.6g}, dt = {dt:.3g}, "
                  f"{rate:.3g} steps/s, {self.solves / self.n:.3g} solves/step", file=sys.stderr, flush=True)

    def close(self):
        if self.bar is not None:
            self.bar.close()


@contextmanager
def _signals_raise():
    """SIGTERM (and SIGINT) raise :class:`Interrupted` in the main thread while a run goes on."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    fired = []

    def handler(signum, frame):
        if fired:  # a second signal while the folder is being closed: let the closing finish
            return
        fired.append(signum)
        raise Interrupted(f"stopped by {signal.Signals(signum).name}")

    old = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    for s in old:
        signal.signal(s, handler)
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def check_before_running(scene: Scene, log=None) -> None:
    """Refuse a scene `femfib validate` finds an error in (SceneError with its line); log warnings."""
    from .validate import check_scene

    findings = check_scene(scene)
    errors = [f for f in findings if f.level == "error"]
    if errors:
        e = errors[0]
        raise SceneError(f"scene key '{e.key}': {e.message}" if e.key else e.message)
    if log is not None:
        for f in findings:
            log(f"femfib: {f}")


def _build(scene: Scene) -> Model:
    try:
        return build_model(scene)
    except (RuntimeError, MemoryError, ValueError) as e:
        if isinstance(e, SceneError):
            raise
        raise SimulationError(f"could not build the network operator ({type(e).__name__}: {e}); check "
                              "network.mu, network.zeta and the grid or mesh size") from e


def simulate(scene, out: str | Path | None = None, progress: bool | None = None, model: Model | None = None,
             overwrite: bool = False, log=None, checkpoint_seconds: float = 30.0) -> Run:
    """Run a scene (path, dict or Scene); write its output folder when `out` is given.

    Returns the :class:`femfib.output.Run`. The scene is checked first (:mod:`femfib.validate`:
    a SceneError before any work). A folder holding this scene's earlier run is replaced; one
    holding another scene's run is refused unless `overwrite` (:class:`femfib.output.OutputError`).
    `log(line)` receives one-line notes (warnings, a replaced folder). If the run stops early, the
    SimulationError raised carries the partial run as ``error.run``; everything saved up to the last
    good state stays in `out`. SIGINT/SIGTERM close the folder (status ``interrupted``) and raise
    :class:`Interrupted`.
    """
    scene = load_scene(scene)
    check_before_running(scene, log)
    if out is not None:
        note = prepare_folder(out, scene, overwrite)
        if note and log is not None:
            log(f"femfib: {note}")
    model = model or _build(scene)
    rec = Recorder(scene, model, out, checkpoint_seconds=checkpoint_seconds)
    stride = scene.time.save_stride
    bar = _Progress(scene.time.n_steps, progress, scene.name)
    last = None
    try:
        with _signals_raise():
            try:
                for state in steps(scene, model):
                    if state.step % stride == 0 or state.events:
                        rec.save(state)
                    last = state
                    if state.step:
                        bar.update(state, scene.time.dt)
                rec.finish(last, "steady" if last is not None and last.steady else "completed")
            except SimulationError as e:
                rec.finish(e.state or last, "failed", str(e))
                e.run = rec.run
                raise
            except BaseException as e:
                rec.finish(last, "interrupted" if isinstance(e, KeyboardInterrupt) else "failed", str(e) or repr(e))
                raise
    finally:
        bar.close()
    return rec.run
