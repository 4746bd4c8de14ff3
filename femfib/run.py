"""`simulate`: the time loop wrapped with saving, checkpoints and progress."""

from __future__ import annotations

import sys
from pathlib import Path

from .model import Model, build_model
from .output import Recorder, Run
from .scene import Scene, load_scene
from .simulation import SimulationError, Stepper

__all__ = ["simulate", "default_scene", "builtin_scenes"]


def builtin_scenes() -> dict[str, Path]:
    """Scenes shipped with femfib, by name."""
    folder = Path(__file__).resolve().parent / "scenes"
    return {p.stem: p for p in sorted(folder.glob("*.toml"))}


def default_scene() -> Scene:
    return load_scene(builtin_scenes()["default"])


def _progress(total, enabled: bool | None, desc: str, unit: str = "step"):
    if enabled is None:
        enabled = sys.stderr.isatty()
    if not enabled:
        return None
    from tqdm import tqdm

    return tqdm(total=total, desc=desc, unit=unit, leave=False, dynamic_ncols=True)


def simulate(scene, out: str | Path | None = None, progress: bool | None = None, model: Model | None = None) -> Run:
    """Run a scene (path, dict or Scene); write its output folder when `out` is given.

    Returns the :class:`femfib.output.Run`. If the run stops early, the SimulationError raised
    carries the partial run as ``error.run``; everything saved up to the last good state stays
    in `out`.
    """
    scene = load_scene(scene)
    model = model or build_model(scene)
    rec = Recorder(scene, model, out)
    total, unit = (scene.time.end, "time") if scene.time.adaptive is not None else (scene.time.n_steps, "step")
    bar = _progress(total, progress, scene.name, unit)
    last = None
    try:
        stepper = Stepper(scene, model)
        rec.run.timings = stepper.timings  # wall time per phase of the loop
        for state in stepper:
            if state.save or state.events:
                rec.save(state)
            last = state
            if bar is not None and state.step:
                bar.update(state.dt if scene.time.adaptive is not None else 1)
        rec.finish(last, "steady" if last is not None and last.steady else "completed")
    except SimulationError as e:
        rec.finish(e.state or last, "failed", str(e))
        e.run = rec.run
        raise
    except BaseException as e:
        rec.finish(last, "interrupted" if isinstance(e, KeyboardInterrupt) else "failed", repr(e))
        raise
    finally:
        if bar is not None:
            bar.close()
    return rec.run
