"""A run as its pictures see it, from memory (a :class:`~femfib.io.output.Run`) or from its output
folder, the same either way: the resolved scene, the series, the status, the fibers' order (their
colours) and which are closed, the arrows' scale, the events, a free outline's first shape; and its
frames as the dicts the drawing takes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femfib.io.folder import fiber_names_at, frames, initial_outline, linear_cells, read_frame, read_scene, read_series
from femfib.scene.units import units_of_table

__all__ = ["RunView", "frame_of_run", "frame_of_folder", "series_at"]


class RunView:
    """What every picture of one run shares: the resolved scene, the series, the status, the
    fibers' order (their colours) and which are closed, the run's typical speed (the arrows' scale)."""

    def __init__(self, scene: dict, series: dict, status: str):
        self.scene, self.series, self.status = scene, series, status.strip() or "running"
        self.name = scene.get("name", "")
        fibers = scene.get("fiber", [])
        fibers = [fibers] if isinstance(fibers, dict) else fibers
        self.order = [f.get("name", f"fiber{i}") for i, f in enumerate(fibers)]
        # a fiber along the whole outline (boundary without from/to) or one given closed is a loop
        self.closed_names = {
            f.get("name", f"fiber{i}")
            for i, f in enumerate(fibers)
            if f.get("closed") or (isinstance(f.get("boundary"), dict) and "from" not in f["boundary"])
        }
        self.tol = float(scene.get("solver", {}).get("tol", 1e-5))
        self.network = "network" in scene  # isolated fibers: max_speed is the fibers' nodes' speed
        # the arrows' scale: the run's typical largest speed (the median over the saved frames; the
        # maximum would be a transient such as the first solve's, and shrink every later arrow)
        self.speed_ref = finite_median(series.get("max_speed"))
        events = scene.get("event", [])
        self.events = [
            (float(e["time"]), f"cut '{e['ablate']['fiber']}'" if "ablate" in e else "event")
            for e in ([events] if isinstance(events, dict) else events)
            if "time" in e
        ]
        #: a free outline's vertices at t = 0 (drawn dashed under every frame), None for a fixed one
        self.initial_outline = None
        #: seconds between saved rows (the series' sampling), when regular
        self.save_every = float(scene.get("time", {}).get("save_every", np.nan))
        #: the scene's reference scales ([units]): its pictures' axes are in the user's units
        self.units = units_of_table(scene)

    @property
    def failed(self) -> bool:
        return not self.status.startswith(("completed", "steady", "running"))

    @property
    def status_word(self) -> str:
        return self.status.split(":")[0].split("\n")[0]

    def closed(self, names) -> list[bool]:
        return [n in self.closed_names for n in names]  # a cut piece ('ring.0') is open

    def status_line(self) -> str:
        s = self.status
        return s if len(s) <= 110 else s[:107] + "…"

    @classmethod
    def of_folder(cls, folder: Path) -> RunView:
        folder = Path(folder)
        st = folder / "status.txt"
        view = cls(read_scene(folder), read_series(folder), st.read_text() if st.exists() else "running")
        view.initial_outline = initial_outline(folder)
        return view

    @classmethod
    def of_run(cls, run) -> RunView:
        from femfib.scene.toml import scene_to_dict

        status = run.status if run.error is None else f"{run.status}: {run.error}"
        view = cls(scene_to_dict(run.scene), run.series, status)
        if run.scene.domain.free and run.states:
            view.initial_outline = run.outline(0)
        return view


def finite_median(v) -> float:
    if v is None:
        return 0.0
    v = np.asarray(v, float)
    v = v[np.isfinite(v) & (v > 0)]
    return float(np.median(v)) if len(v) else 0.0


def series_at(series: dict, t: float, key: str) -> float:
    if key not in series or "time" not in series or not len(series["time"]):
        return float("nan")
    i = int(np.argmin(np.abs(np.asarray(series["time"]) - t)))
    return float(series[key][i])


def frame_of_run(run, index: int = -1) -> dict:
    """A frame of an in-memory run as the folder would hold it (the fields of its VTU file)."""
    from femfib.io.fields import frame_fields_p2

    state = run.states[index]
    fibers = [np.asarray(f.X) for f in state.fibers]
    names = [f.name for f in state.fibers]
    if run.model.network is None:
        return {"t": state.t, "points": None, "fibers": fibers, "names": names}
    pts, cells, pdata, cdata = frame_fields_p2(run.model, state)
    kind, conn, cdata = linear_cells(cells[0][0], cells[0][1], cdata)
    return {
        "t": state.t,
        "points": pts,
        "cells": [(kind, conn)],
        "point_data": pdata,
        "cell_data": cdata,
        "fibers": fibers,
        "names": names,
    }


def frame_of_folder(folder: Path, index: int = -1) -> dict:
    t, pts, cells, pdata, cdata, fib = read_frame(folder, index)
    return {
        "t": t,
        "points": pts,
        "cells": cells,
        "point_data": pdata,
        "cell_data": cdata,
        "fibers": fib,
        "names": fiber_names_at(folder, t, fib),
    }


def last_fibers_of_folder(folder: Path, view: RunView) -> dict:
    """An isolated-fiber run without fields: its last positions from fibers.npz, as a frame."""
    fr = {"t": float(view.series["time"][-1]), "points": None, "fibers": [], "names": []}
    if (Path(folder) / "fibers.npz").exists():
        with np.load(Path(folder) / "fibers.npz", allow_pickle=False) as z:
            for k in z.files:
                if not k.endswith(":time") and abs(float(z[f"{k}:time"][-1]) - fr["t"]) < 1e-9:
                    fr["fibers"].append(np.asarray(z[k][-1]))
                    fr["names"].append(k)
    return fr


def has_frames(folder: Path) -> bool:
    return bool(frames(folder))
