"""`simulate`: the time loop wrapped with checks, saving, checkpoints, signals and progress."""

from __future__ import annotations

import collections
import signal
import sys
import threading
import time as _time
from pathlib import Path

from femfib.io.output import OutputError, Recorder, Run, prepare_folder, read_checkpoint
from femfib.model import Model, build_model, load_scene
from femfib.scene.checks import SceneError
from femfib.scene.data import Scene
from femfib.scene.library import builtin_scenes
from femfib.stepping.stepper import SimulationError, Stepper

__all__ = ["simulate", "restart", "default_scene", "builtin_scenes", "Interrupted", "NothingToDo"]


class Interrupted(KeyboardInterrupt):
    """SIGINT or SIGTERM arrived during a run; the folder was closed with status 'interrupted'."""


def default_scene() -> Scene:
    """The built-in ``default`` scene, loaded (what ``femfib run`` runs without an argument)."""
    return load_scene(builtin_scenes()["default"])


class _Progress:
    """A tqdm bar on a terminal (steps, or simulated time under adaptive steps; with t, dt, steps/s
    and solves a step); a plain log line every `every` seconds otherwise; nothing when disabled."""

    def __init__(self, scene: Scene, enabled: bool | None, every: float = 10.0, start=None):
        self.bar = None
        self.log = False
        tty = sys.stderr.isatty()
        if enabled is None:
            enabled, self.log = tty, not tty
        self.adaptive = scene.time.adaptive is not None
        self.total = scene.time.end if self.adaptive else scene.time.n_steps
        if enabled and tty:
            from tqdm import tqdm

            self.bar = tqdm(
                total=self.total,
                desc=scene.name,
                unit="time" if self.adaptive else "step",
                leave=False,
                dynamic_ncols=True,
                initial=(start.t if self.adaptive else start.step) if start else 0,
            )
        elif enabled:
            self.log = True
        self.desc, self.every = scene.name, every
        self.t0 = self.last = _time.monotonic()
        self.n = self.solves = 0

    def update(self, state):
        if not state.step:
            return
        self.n += 1
        self.solves += max(int(state.iterations), 1)
        if self.bar is not None:
            self.bar.update(state.dt if self.adaptive else 1)
            if self.n % 10 == 0:
                rate = self.n / max(_time.monotonic() - self.t0, 1e-9)
                self.bar.set_postfix_str(
                    f"t={state.t:.4g} dt={state.dt:.2g} {rate:.3g} steps/s solves/step={self.solves / self.n:.2g}",
                    refresh=False,
                )
        elif self.log and _time.monotonic() - self.last >= self.every:
            self.last = now = _time.monotonic()
            rate = self.n / max(now - self.t0, 1e-9)
            where = (
                f"t = {state.t:.6g}/{self.total:g}"
                if self.adaptive
                else f"step {state.step}/{self.total}, t = {state.t:.6g}"
            )
            print(
                f"femfib: {self.desc}: {where}, dt = {state.dt:.3g}, {rate:.3g} steps/s, "
                f"{self.solves / self.n:.3g} solves/step",
                file=sys.stderr,
                flush=True,
            )

    def close(self):
        if self.bar is not None:
            self.bar.close()


class _Signals:
    """SIGINT and SIGTERM, in the main thread, set a flag that the loop checks after each state, so a
    signal never lands inside a step (the checkpoint then is exactly the last state); a second signal
    raises at once."""

    def __init__(self):
        self.received: str | None = None
        self._old = {}

    def __enter__(self):
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.getsignal(sig)
                signal.signal(sig, self._handler)
        return self

    def _handler(self, signum, frame):
        name = signal.Signals(signum).name
        if self.received is not None:
            raise Interrupted(f"stopped by a second {name}")
        self.received = name

    def check(self):
        if self.received is not None:
            raise Interrupted(f"stopped by {self.received}")

    def __exit__(self, *exc):
        for sig, h in self._old.items():
            signal.signal(sig, h)
        return False


def check_before_running(scene: Scene, log=None) -> None:
    """Refuse a scene `femfib validate` finds an error in (SceneError with its line); log warnings."""
    from femfib.validate import check_scene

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
        raise SimulationError(
            f"could not build the network operator ({type(e).__name__}: {e}); check "
            "network.mu, network.zeta and the grid or mesh size"
        ) from e


def _unsaid(lines: list[str], said: list[str]) -> list[str]:
    """The lines not among those said (each said line stands for one occurrence)."""
    left = collections.Counter(said)
    out = []
    for line in lines:
        if left[line]:
            left[line] -= 1
        else:
            out.append(line)
    return out


def _loop(scene: Scene, stepper: Stepper, rec: Recorder, progress, log=None, verbose: bool = False) -> Run:
    """Iterate the stepper, saving frames, checkpointing, answering signals; close the folder.
    What the automatic choices decide is recorded (:meth:`Recorder.note`: the estimates behind each
    choice) and logged as it happens: in words, each decision once; with `verbose`, as recorded."""
    if rec.folder is not None:
        rec.folder.snapshot = lambda: stepper.snapshot(copy_state=False)  # serialised at once
    rec.run.timings = stepper.timings  # wall time per phase of the loop
    rows = rec.run._rows
    if (
        stepper.state is not None
        and rows
        and abs(rows[-1]["time"] - stepper.state.t) <= 1e-12 * max(1.0, abs(stepper.state.t))
    ):
        rec._last_saved = stepper.state  # resumed at a saved frame: do not save it twice
    said = []  # the plain lines logged so far
    if stepper.state is not None:  # resumed: what was chosen before is recorded (and was said) already
        rec.run.choices = stepper.choices()
        said = stepper.choices(plain=True)
    bar = _Progress(scene, progress, start=stepper.state)
    last = stepper.state
    try:
        with _Signals() as sig:
            try:
                for state in stepper:
                    notes = stepper.choices()
                    if len(notes) > len(rec.run.choices):  # a choice made, or a switch, in this step
                        when = "" if state.step == 0 else f"at t = {state.t:.6g}: "
                        seen = {c.split(": ", 1)[-1] if c.startswith("at t = ") else c for c in rec.run.choices}
                        new = [when + line for line in notes if line not in seen]
                        plain = stepper.choices(plain=True)
                        fresh = [when + line for line in _unsaid(plain, said)]
                        said = plain
                        if log is not None:
                            for line in new if verbose else fresh:
                                log(f"femfib: {line}")
                        rec.note(rec.run.choices + new)
                    if state.save or state.events:
                        rec.save(state)
                    last = state
                    rec.tick(state)
                    bar.update(state)
                    sig.check()
                rec.finish(last, "steady" if last is not None and last.steady else "completed")
            except SimulationError as e:
                rec.finish(e.state or last, "failed", str(e))
                e.run = rec.run
                raise
            except Interrupted as e:
                # a second signal may have landed inside a step: then keep the last periodic checkpoint
                rec.finish(last, "interrupted", str(e), checkpoint="second" not in str(e))
                raise
            except BaseException as e:
                rec.finish(
                    last,
                    "interrupted" if isinstance(e, KeyboardInterrupt) else "failed",
                    str(e) or repr(e),
                    checkpoint=False,
                )
                raise
    finally:
        bar.close()
    return rec.run


def simulate(
    scene,
    out: str | Path | None = None,
    progress: bool | None = None,
    model: Model | None = None,
    overwrite: bool = False,
    log=None,
    checkpoint_seconds: float = 30.0,
    keep_checkpoint: bool = True,
    verbose: bool = False,
) -> Run:
    """Run a scene (path, dict or Scene); write its output folder when `out` is given.

    Returns the :class:`femfib.Run`. The scene is checked first (:mod:`femfib.validate`:
    a SceneError before any work). A folder holding this scene's earlier run is replaced; one
    holding another scene's run is refused unless `overwrite` (:class:`femfib.io.output.OutputError`).
    `log(line)` receives one-line notes (warnings, a replaced folder, what the automatic choices
    chose: in words, each decision once, or with `verbose` with the estimates behind them, as
    ``run.choices`` and scene.toml's comments record them). The folder gets a checkpoint
    at the first saved frame, then at least every `checkpoint_seconds` of wall time, at the end and
    on SIGINT/SIGTERM (status ``interrupted``, then :class:`Interrupted` is raised; continue with
    :func:`restart`). A completed run keeps its restart.npz only with `keep_checkpoint` (the
    command line's ``--keep-checkpoint``; the default here keeps it). If the run stops early, the
    SimulationError raised carries the partial run as ``error.run``; everything saved up to the last
    good state stays in `out`.
    """
    scene = load_scene(scene)
    check_before_running(scene, log)
    if out is not None:
        note = prepare_folder(out, scene, overwrite)
        if note and log is not None:
            log(f"femfib: {note}")
    model = model or _build(scene)
    rec = Recorder(scene, model, out, checkpoint_seconds=checkpoint_seconds, keep_checkpoint=keep_checkpoint)
    return _loop(scene, Stepper(scene, model), rec, progress, log, verbose)


class NothingToDo(Exception):
    """restart on a run that already finished."""


def restart(
    folder: str | Path,
    progress: bool | None = None,
    log=None,
    checkpoint_seconds: float = 30.0,
    keep_checkpoint: bool = True,
    verbose: bool = False,
) -> Run:
    """Continue an interrupted or killed run from its folder's checkpoint; returns the whole run's Run
    (series from the start; states in memory only from the restart on).

    The series and frames saved after the checkpoint are recomputed, so the folder ends as an
    uninterrupted run's would. The checkpoint is ``restart.npz``, read as data (nothing in it can run
    code; :mod:`femfib.io.checkpoint`). Raises :class:`NothingToDo` for a finished run and
    :class:`femfib.io.output.OutputError` (one line) for a folder that is not a run, a corrupt checkpoint,
    or one that holds only an older femfib's checkpoint.pkl (which is never opened).
    """
    folder = Path(folder)
    if not (folder / "scene.toml").exists():
        raise OutputError(f"'{folder}' is not a femfib output folder (no scene.toml)")
    status = (
        (folder / "status.txt").read_text().strip().split("\n")[0] if (folder / "status.txt").exists() else "running"
    )
    if status in ("completed", "steady"):
        raise NothingToDo(f"the run in '{folder}' is already {status}: nothing to continue")
    if status.startswith("failed"):
        raise OutputError(
            f"the run in '{folder}' {status}; continuing would fail again: change the scene and run it anew"
        )
    data = read_checkpoint(folder)
    scene = data["scene"]
    if log is not None:
        snap = data["snapshot"]
        log(
            f"femfib: continuing '{scene.name}' ({'killed' if status == 'running' else status}) from its checkpoint "
            f"at t = {snap.state.t:g} (step {snap.state.step})"
        )
    model = _build(scene)
    rec = Recorder(
        scene, model, folder, checkpoint_seconds=checkpoint_seconds, resume=data, keep_checkpoint=keep_checkpoint
    )
    rec.folder._status("running")
    return _loop(scene, Stepper(scene, model, resume=data["snapshot"]), rec, progress, log, verbose)
