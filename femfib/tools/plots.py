"""Pictures of a run. The only module of femfib that imports matplotlib (lazily, Agg backend).

One figure style for every picture, drawn from what the output folder holds (the overview a run
draws is the one `femfib plot` draws from its folder):

- the myosin map shows the field as stored: per cell (FD cells, FEM DG values) with the colour
  range of the true field, or a range fixed over a run (movies, compare) and said so;
- flow arrows on one scale per run (the run's largest speed), with a scale key; none where the
  speed is below the solver's tolerance times that speed (solver noise), none outside the domain;
- one colour per fiber in every picture (by its place in the scene; an ablation's pieces keep it),
  closed fibers drawn closed, the legend listing the fibers the frame holds;
- the time series on separate, labelled axes (lengths; speeds; myosin), with the events marked;
- a run that failed or was interrupted says so in red.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from femfib.tools.sections import section

__all__ = [
    "overview",
    "overview_from_folder",
    "draw_frame",
    "mask_preview",
    "FIBER_COLOURS",
    "myosin_map",
    "lengths_and_curvature",
    "velocity_along_line",
    "movie",
    "compare_figure",
    "fit_figure",
    "read_series",
    "read_frame",
    "frames",
]

# one colour per fiber (the pieces of an ablated fiber keep its colour); none of them is close to
# the magma myosin map or the cyan flow arrows
FIBER_COLOURS = (
    "tab:orange",
    "tab:green",
    "tab:red",
    "tab:purple",
    "tab:pink",
    "tab:olive",
    "tab:brown",
    "tab:blue",
    "gold",
    "lime",
)


def pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _outline_segments(tris: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The domain's outline: the triangulation's edges used by one triangle only, (k, 2, 2)."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    _, inv, cnt = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True, return_counts=True)
    return xy[e[cnt[inv.ravel()] == 1]]


def base_name(name) -> str:
    """The scene fiber a piece comes from ('left.0', 'left.1' -> 'left')."""
    head, _, tail = str(name).rpartition(".")
    return head if head and tail.isdigit() else str(name)


def _fiber_colours(names, n, order=None):
    """A colour per fiber, by the place of its scene fiber in `order` (the scene's fibers; default:
    the order of first appearance in `names`): the same fiber has the same colour in every picture."""
    if not names:
        return [FIBER_COLOURS[i % len(FIBER_COLOURS)] for i in range(n)]
    base = [base_name(nm) for nm in names]
    order = list(order) if order else []
    order += [b for b in dict.fromkeys(base) if b not in order]
    return [FIBER_COLOURS[order.index(b) % len(FIBER_COLOURS)] for b in base]


#: flow arrows are at most this many lattice spacings long
ARROW_CAP = 1.6


def _nice(x: float) -> float:
    """A round number (1, 2 or 5 × 10^k) at most x."""
    if not (x > 0 and np.isfinite(x)):
        return 0.0
    e = 10.0 ** np.floor(np.log10(x))
    return float(max(c for c in (1.0, 2.0, 5.0) if c * e <= x * (1 + 1e-12)) * e)


def draw_frame(
    ax,
    points,
    cells,
    point_data,
    cell_data,
    fibers=(),
    title="",
    quiver_scale=None,
    fiber_names=(),
    outline=True,
    *,
    m_range=None,
    speed_scale=None,
    speed_floor=0.0,
    closed=None,
    fiber_order=None,
    colorbar_note="",
):
    """Myosin colour map, velocity arrows, the cell's outline and the fibers (each in its own
    colour, labelled when `fiber_names` are given) of one frame on a matplotlib axis.

    m_range: (lo, hi) colour limits (default: the frame's own range of the stored values);
    speed_scale: the speed drawn as an arrow of one lattice spacing, and keyed (default:
    the frame's largest); speed_floor: no arrow below this speed; closed: per fiber, drawn closed;
    fiber_order: the scene's fiber names (the colours); colorbar_note: added to the bar's label.
    `quiver_scale` is matplotlib's own (kept for old callers; speed_scale is preferred)."""
    import matplotlib.tri as mtri
    from matplotlib.collections import LineCollection

    kind, conn = cells[0]
    xy = np.asarray(points)[:, :2]
    field, label = None, ""
    if "bound_myosin" in cell_data:
        field, label = np.asarray(cell_data["bound_myosin"][0]), "bound myosin m"
    elif "bound_myosin" in point_data:
        field, label = np.asarray(point_data["bound_myosin"]), "bound myosin m"
    if kind == "quad":
        tris = np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]])
        if field is not None and len(field) == len(conn):
            field = np.concatenate([field, field])
    else:
        tris = np.asarray(conn)
    tri = mtri.Triangulation(xy[:, 0], xy[:, 1], tris)
    if field is not None:
        lo, hi = m_range if m_range is not None else (min(0.0, float(np.min(field))), float(np.max(field)))
        hi = hi if hi > lo else lo + 1.0
        if len(field) == len(tris):
            pc = ax.tripcolor(tri, facecolors=field, cmap="magma", shading="flat", vmin=lo, vmax=hi)
        else:
            pc = ax.tripcolor(tri, field, cmap="magma", shading="gouraud", vmin=lo, vmax=hi)
        ax.figure.colorbar(pc, ax=ax, shrink=0.8, label=label + (f" {colorbar_note}" if colorbar_note else ""))
    else:
        ax.triplot(tri, color="0.85", lw=0.3)
    vel = point_data.get("velocity")
    if vel is not None:
        # arrows on a regular 21 × 21 lattice over the domain, interpolated on the triangulation
        # (masked outside it); one spacing for `speed_scale`
        x0, x1, y0, y1 = xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max()
        gx, gy = np.linspace(x0, x1, 21), np.linspace(y0, y1, 21)
        GX, GY = np.meshgrid(gx, gy)
        U = np.ma.filled(mtri.LinearTriInterpolator(tri, vel[:, 0])(GX, GY), np.nan)
        V = np.ma.filled(mtri.LinearTriInterpolator(tri, vel[:, 1])(GX, GY), np.nan)
        speed = np.hypot(U, V)
        keep = np.isfinite(speed) & (speed > speed_floor)
        ref = speed_scale if speed_scale else float(np.nanmax(speed)) if keep.any() else 0.0
        if keep.any() and ref > 0:
            step = max(x1 - x0, y1 - y0) / 20
            if quiver_scale is not None and speed_scale is None:  # an old caller's own matplotlib scale
                ax.quiver(GX[keep], GY[keep], U[keep], V[keep], color="tab:cyan", scale=quiver_scale, width=0.003)
            else:
                scale = ref / step  # speed per data unit: `ref` is one lattice spacing long
                # an arrow longer than ARROW_CAP spacings (a transient far above the run's typical
                # speed) is drawn at that length, so that none leaves the domain
                cap = ARROW_CAP * step * scale
                shrink = np.minimum(1.0, cap / np.maximum(speed, 1e-300))
                q = ax.quiver(
                    GX[keep],
                    GY[keep],
                    (U * shrink)[keep],
                    (V * shrink)[keep],
                    color="tab:cyan",
                    angles="xy",
                    scale_units="xy",
                    scale=scale,
                    width=0.003,
                )
                key = _nice(ref)
                capped = " (longer arrows capped)" if (speed[keep] > cap).any() else ""
                ax.quiverkey(
                    q,
                    0.97,
                    1.025,
                    key,
                    f"speed {key:g}{capped}",
                    labelpos="W",
                    coordinates="axes",
                    fontproperties={"size": 7},
                )
    if outline:
        # light grey: visible on the dark end of the myosin map and on the white page alike
        ax.add_collection(LineCollection(_outline_segments(np.asarray(tris), xy), colors="0.65", linewidths=1.5))
    fibers = [np.asarray(X) for X in fibers]
    names = list(fiber_names)
    colours = _fiber_colours(names, len(fibers), fiber_order)
    closed = list(closed) if closed is not None else [None] * len(fibers)
    seen = []
    for i, X in enumerate(fibers):
        is_closed = (
            closed[i] if i < len(closed) and closed[i] is not None else (len(X) > 2 and np.allclose(X[0], X[-1]))
        )
        if is_closed and not np.allclose(X[0], X[-1]):
            X = np.vstack([X, X[:1]])
        label = None
        if i < len(names):
            b = base_name(names[i])
            label = None if b in seen else b
            if b not in seen:
                seen.append(b)
        ax.plot(X[:, 0], X[:, 1], "-", color=colours[i], lw=2.5, label=label)
        if not is_closed:  # a loop has no ends to mark
            ax.plot(X[[0, -1], 0], X[[0, -1], 1], "o", color=colours[i], ms=3)
    if names and fibers:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=min(4, len(seen)), frameon=False)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.set_title(title, loc="left")  # the arrows' key sits on the right


def mask_preview(image, traced, outline, path, extent, title="") -> Path:
    """The mask image with its traced outline (raw, sub-pixel) and the smoothed, resampled one the
    mesh goes through, in scene coordinates; PNG at `path`. extent: (x_min, x_max, y_min, y_max)."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6, 6))
    ax.imshow(image, cmap="gray", extent=extent, origin="upper", interpolation="nearest", vmin=0, vmax=1)
    T = np.vstack([traced, traced[:1]])
    O = np.vstack([outline, outline[:1]])
    ax.plot(T[:, 0], T[:, 1], "-", color="tab:cyan", lw=1.0, label="traced (sub-pixel)")
    ax.plot(O[:, 0], O[:, 1], "-", color="tab:orange", lw=1.5, label=f"meshed outline ({len(outline)} points)")
    ax.plot(O[:, 0], O[:, 1], ".", color="tab:orange", ms=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    ax.legend(fontsize=8, loc="upper right")
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    out = save_figure(fig, path)
    plt.close(fig)
    return out


# ----------------------------------------------------------------------------- a run, as the pictures see it


class _RunView:
    """What every picture of one run shares: the resolved scene, the series, the status, the
    fibers' order (their colours) and which are closed, the run's speed and myosin ranges."""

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
        # the arrows' scale: the run's typical largest speed (the median over the saved frames; the
        # maximum would be a transient such as the first solve's, and shrink every later arrow)
        self.speed_ref = _finite_median(series.get("max_speed"))
        self.m_max = _finite_max(series.get("max_bound_myosin"))
        events = scene.get("event", [])
        self.events = [
            (float(e["time"]), f"cut '{e['ablate']['fiber']}'" if "ablate" in e else "event")
            for e in ([events] if isinstance(events, dict) else events)
            if "time" in e
        ]
        #: a free outline's vertices at t = 0 (drawn dashed under every frame), None for a fixed one
        self.initial_outline = None

    @property
    def failed(self) -> bool:
        return not self.status.startswith(("completed", "steady", "running"))

    def closed(self, names) -> list[bool]:
        return [n in self.closed_names for n in names]  # a cut piece ('ring.0') is open

    def status_line(self) -> str:
        s = self.status
        return s if len(s) <= 110 else s[:107] + "…"

    @classmethod
    def of_folder(cls, folder: Path) -> _RunView:
        folder = Path(folder)
        st = folder / "status.txt"
        view = cls(_scene_of(folder), read_series(folder), st.read_text() if st.exists() else "running")
        if (folder / "outline.npz").exists():
            with np.load(folder / "outline.npz") as o:
                if len(o["offsets"]) > 1:
                    view.initial_outline = o["points"][o["offsets"][0] : o["offsets"][1]]
        return view

    @classmethod
    def of_run(cls, run) -> _RunView:
        from femfib.scene.toml import scene_to_dict

        status = run.status if run.error is None else f"{run.status}: {run.error}"
        view = cls(scene_to_dict(run.scene), run.series, status)
        if run.scene.domain.free and run.states:
            view.initial_outline = run.outline(0)
        return view


def _finite_median(v) -> float:
    if v is None:
        return 0.0
    v = np.asarray(v, float)
    v = v[np.isfinite(v) & (v > 0)]
    return float(np.median(v)) if len(v) else 0.0


def _finite_max(v) -> float:
    if v is None:
        return 0.0
    v = np.asarray(v, float)
    v = v[np.isfinite(v)]
    return float(v.max()) if len(v) else 0.0


def _fiber_names_at(folder: Path, t: float, polylines) -> list[str | None]:
    """The names of a frame's fiber polylines: matched against fibers.npz at the frame's time."""
    path = Path(folder) / "fibers.npz"
    names: list[str | None] = [None] * len(polylines)
    if not path.exists():
        return names
    with np.load(path) as z:
        cand = []
        for k in z.files:
            if k.endswith(":time"):
                continue
            times = z.get(f"{k}:time")
            if times is None:
                continue
            hit = np.flatnonzero(np.abs(np.asarray(times) - t) <= 1e-9 * max(1.0, abs(t)))
            if len(hit):
                cand.append((k, np.asarray(z[k][hit[-1]])))
    for i, X in enumerate(polylines):
        for k, Y in cand:
            if Y.shape[0] == X.shape[0] and np.allclose(Y[:, :2], X[:, :2], atol=1e-9):
                names[i] = k
                break
    return names


def _frame_of_run(run, index: int = -1) -> dict:
    """A frame of an in-memory run as the folder would hold it (the fields of its VTU file)."""
    from femfib.io.fields import frame_fields_p2

    state = run.states[index]
    fibers = [np.asarray(f.X) for f in state.fibers]
    names = [f.name for f in state.fibers]
    if run.model.network is None:
        return {"t": state.t, "points": None, "fibers": fibers, "names": names}
    pts, cells, pdata, cdata = frame_fields_p2(run.model, state)
    kind, conn, cdata = _linear_cells(cells[0][0], cells[0][1], cdata)
    return {
        "t": state.t,
        "points": pts,
        "cells": [(kind, conn)],
        "point_data": pdata,
        "cell_data": cdata,
        "fibers": fibers,
        "names": names,
    }


def _frame_of_folder(folder: Path, index: int = -1) -> dict:
    t, pts, cells, pdata, cdata, fib = read_frame(folder, index)
    return {
        "t": t,
        "points": pts,
        "cells": cells,
        "point_data": pdata,
        "cell_data": cdata,
        "fibers": fib,
        "names": _fiber_names_at(folder, t, fib),
    }


def _draw_map(ax, fr: dict, view: _RunView, title: str, m_range=None, speed_scale=None, note=""):
    """One frame's map in the house style (arrows on the run's scale, fibers in their colours)."""
    names = [n if n is not None else f"fiber {i}" for i, n in enumerate(fr["names"])]
    speed = speed_scale if speed_scale is not None else view.speed_ref
    if fr["points"] is None:  # isolated fibers: no network to draw
        colours = _fiber_colours(names, len(fr["fibers"]), view.order)
        for X, c, nm, cl in zip(fr["fibers"], colours, names, view.closed(names)):
            X = np.vstack([X, X[:1]]) if cl else X
            ax.plot(X[:, 0], X[:, 1], "-o", ms=2, color=c, label=nm)
        if names:
            ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.1), frameon=False)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        ax.set_title(title)
        return
    cd = fr["cell_data"]
    if m_range is None and "bound_myosin" in cd:
        # the stored field's own range: FEM DG values per cell (P1-DG: their cell means), FD cells
        shown = float(np.max(cd["bound_myosin"][0]))
        row = _series_at(view.series, fr["t"], "max_bound_myosin")
        if np.isfinite(row) and row > shown * (1 + 1e-3):
            note = note or f"(cell means; the field's max is {row:.3g})"
    draw_frame(
        ax,
        fr["points"],
        fr["cells"],
        fr["point_data"],
        cd,
        fr["fibers"],
        title=title,
        fiber_names=names,
        m_range=m_range,
        speed_scale=speed if speed > 0 else None,
        speed_floor=view.tol * speed,
        closed=view.closed(names),
        fiber_order=view.order,
        colorbar_note=note,
    )
    if view.initial_outline is not None:  # a free outline: where it started
        xy = np.vstack([view.initial_outline, view.initial_outline[:1]])
        ax.plot(xy[:, 0], xy[:, 1], "--", color="0.55", lw=0.9, label="outline at t = 0")


def _series_at(series: dict, t: float, key: str) -> float:
    if key not in series or "time" not in series or not len(series["time"]):
        return float("nan")
    i = int(np.argmin(np.abs(np.asarray(series["time"]) - t)))
    return float(series[key][i])


def _series_panels(axes, view: _RunView, t_now: float | None = None, style="-", label_prefix="", colour=None):
    """Time series on separate labelled axes: fiber lengths; speeds; myosin (those that apply)."""
    s = view.series
    t = s.get("time", np.array([]))
    panels = dict(zip(_panel_kinds(s), axes))
    if "lengths" in panels:
        ax = panels["lengths"]
        cols = [k for k in s if k.startswith("length:") and np.isfinite(s[k]).any()]  # pieces that exist
        names = [k.split(":", 1)[1] for k in cols]
        colours = _fiber_colours(names, len(names), view.order)
        for k, nm, c in zip(cols, names, colours):
            ls = "--" if nm != base_name(nm) and nm.endswith(".1") else style
            ax.plot(t, s[k], ls, color=colour or c, label=label_prefix + nm)
        ax.set_ylabel("fiber length L")
    if "speeds" in panels:
        ax = panels["speeds"]
        for k, lab, c in (
            ("max_speed", "max |u| (network)", "k"),
            ("fiber_speed", "fiber speed", "tab:blue"),
            ("network_speed", "network speed", "tab:gray"),
        ):
            if k in s:
                ax.plot(t, s[k], style, color=colour or c, lw=1.2, label=label_prefix + lab)
        ax.set_ylabel("speed")
        sp = np.asarray(s.get("max_speed", []), float)
        sp = sp[np.isfinite(sp) & (sp > 0)]
        if len(sp) and sp.max() > 100 * sp.min():  # decades apart (a flow that dies out): a log axis
            ax.set_yscale("log")
    if "myosin" in panels:
        ax = panels["myosin"]
        ax.plot(t, s["max_bound_myosin"], style, color=colour or "tab:purple", label=label_prefix + "max m (bound)")
        if "max_free_myosin" in s:
            ax.plot(t, s["max_free_myosin"], style, color=colour or "tab:olive", label=label_prefix + "max b (free)")
        ax.set_ylabel("myosin")
    if "outline" in panels:  # a free outline: its area and perimeter against their initial values
        ax = panels["outline"]
        for k, lab, c in (("area", "area", "tab:green"), ("perimeter", "perimeter", "tab:brown")):
            v = np.asarray(s[k], float)
            ax.plot(t, v / v[0], style, color=colour or c, label=label_prefix + f"{lab} / its t = 0 value")
        ax.set_ylabel("outline")
    for ax in axes:
        for te, lab in view.events:
            if len(t) and te <= t[-1] + 1e-12:
                ax.axvline(te, color="tab:red", lw=0.8, ls=":")
                if ax is axes[0]:
                    ax.annotate(
                        lab,
                        (te, 1.0),
                        xycoords=("data", "axes fraction"),
                        fontsize=7,
                        color="tab:red",
                        ha="left",
                        va="bottom",
                    )
        if t_now is not None:
            ax.axvline(t_now, color="0.5", lw=0.6)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    if axes:
        axes[-1].set_xlabel("time t")
    if view.failed and len(t):
        axes[-1].annotate(
            view.status_line().split(":")[0],
            (t[-1], 0.05),
            xycoords=("data", "axes fraction"),
            color="tab:red",
            fontsize=8,
            ha="right",
        )


def _panel_kinds(series: dict) -> list[str]:
    kinds = []
    if any(k.startswith("length:") and np.isfinite(v).any() for k, v in series.items()):
        kinds.append("lengths")
    kinds.append("speeds")
    if "max_bound_myosin" in series:
        kinds.append("myosin")
    if "area" in series and len(series["area"]):
        kinds.append("outline")
    return kinds


def _mark_failed(fig, axes, view: _RunView):
    if not view.failed:
        return
    for ax in axes:
        for sp in ax.spines.values():
            sp.set_edgecolor("tab:red")
            sp.set_linewidth(2)


def _suptitle(fig, view: _RunView, t: float):
    import textwrap

    head = f"{view.name}: t = {t:g}"
    if view.failed:
        fig.suptitle(textwrap.fill(f"{head}: {view.status_line()}", 110), color="tab:red", fontsize=10)
    else:
        fig.suptitle(f"{head} ({view.status.split(':')[0]})", fontsize=11)


def is_3d(fr: dict) -> bool:
    """True for a frame of a 3D run (tetrahedral cells)."""
    return fr.get("points") is not None and str(fr["cells"][0][0]).startswith("tetra")


def _fiber_points_as_polylines(fr: dict) -> dict:
    """A section's fiber crossings as one-point polylines each (named after their fiber), so that
    no line joins two crossings of one fiber; fibers that do not cross are left out."""
    fibers, names = [], []
    for X, n in zip(fr["fibers"], fr["names"]):
        for P in np.asarray(X).reshape(-1, 2):
            fibers.append(P[None, :])
            names.append(n)
    return {**fr, "fibers": fibers, "names": names}


def sections_3d(fr: dict) -> list[tuple[dict, str, str]]:
    """(2D frame, title, vertical axis label) of the two sections a 3D frame is drawn by: the basal
    plane at the fibers' mean height (a tenth of the cell's height without fibers), and the vertical
    x–z section through the fibers' mean y (the cell's centre without fibers), stretched so that a
    flat cell's section is legible."""
    pts = np.asarray(fr["points"])
    fibers = [np.asarray(X) for X in fr["fibers"] if len(X)]
    z0, z1 = pts[:, 2].min(), pts[:, 2].max()
    nodes = np.vstack(fibers) if fibers else None
    z = float(nodes[:, 2].mean()) if nodes is not None else z0 + 0.1 * (z1 - z0)
    y = float(nodes[:, 1].mean()) if nodes is not None else float(pts[:, 1].mean())
    width = np.ptp(pts[:, 0])
    stretch = float(np.clip(0.35 * width / max(z1 - z0, 1e-300), 1.0, 4.0))
    basal = section(fr, 2, z)
    vertical = _fiber_points_as_polylines(section(fr, 1, y, stretch=stretch))
    zlabel = "z" if stretch == 1.0 else f"z (× {stretch:.2g})"
    at_fibers = ", the fibers' height" if nodes is not None else ""
    return [
        (basal, f"z = {z:.3g} (basal plane{at_fibers})", "y"),
        (vertical, f"y = {y:.3g} (vertical section)", zlabel),
    ]


def _draw_maps(axes, fr: dict, view: _RunView, title: str, **kw):
    """The frame's map on one axis (2D), or its two sections on two axes (3D)."""
    if not is_3d(fr):
        _draw_map(axes[0], fr, view, title, **kw)
        return
    for ax, (part, where, ylabel) in zip(axes, sections_3d(fr)):
        _draw_map(ax, part, view, f"{title}, {where}", **kw)
        ax.set_ylabel(ylabel)


def _overview_figure(fr: dict, view: _RunView, path) -> Path:
    plt = pyplot()
    kinds = _panel_kinds(view.series)
    three = is_3d(fr)
    fig = plt.figure(figsize=(12, 7.5 if three else 5.8), layout="constrained")
    rows = max(len(kinds), 2) if three else len(kinds)
    gs = fig.add_gridspec(rows, 2, width_ratios=[1.15, 1])
    if three:
        split = rows - rows // 3  # the basal plane above, the flat vertical section below
        map_axes = [fig.add_subplot(gs[:split, 0]), fig.add_subplot(gs[split:, 0])]
    else:
        map_axes = [fig.add_subplot(gs[:, 0])]
    axes = [fig.add_subplot(gs[i * rows // len(kinds) : (i + 1) * rows // len(kinds), 1]) for i in range(len(kinds))]
    for a in axes[1:]:
        a.sharex(axes[0])
    for a in axes[:-1]:
        a.tick_params(labelbottom=False)
    _draw_maps(map_axes, fr, view, f"t = {fr['t']:g}")
    _series_panels(axes, view, t_now=fr["t"])
    _suptitle(fig, view, fr["t"])
    _mark_failed(fig, map_axes, view)
    out = save_figure(fig, path)
    plt.close(fig)
    return out


def _fiber_polylines(path) -> list[np.ndarray]:
    """The fibers of a fibers_*.vtu frame as polylines, one per fiber id: (n, 2), or (n, 3) for the
    fibers of a 3D run (VTU points always have three coordinates; a planar run's z are 0)."""
    import meshio

    fm = meshio.read(path)
    ids = fm.cell_data["fiber"][0]
    lines = fm.cells[0].data
    dim = 3 if np.any(fm.points[:, 2] != 0) else 2
    out = []
    for i in np.unique(ids):
        seg = lines[ids == i]
        out.append(fm.points[np.concatenate([seg[:, 0], seg[-1:, 1]]), :dim])
    return out


def save_figure(fig, path: Path) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    return path


def overview(run, path) -> Path:
    """The final frame (myosin map, arrows, fibers) beside the time series of a run; PNG at `path`.
    The same picture :func:`overview_from_folder` draws from the run's folder."""
    return _overview_figure(_frame_of_run(run, -1), _RunView.of_run(run), path)


def overview_from_folder(folder: Path, frame: int = -1, path: Path | None = None) -> Path:
    """The overview of an output folder's saved frame (default: the last) from its files alone;
    FOLDER/overview.png unless `path`."""
    folder = Path(folder)
    if not (folder / "series.csv").exists():
        raise FileNotFoundError(f"'{folder}' is not a femfib output folder (no series.csv)")
    view = _RunView.of_folder(folder)
    if frames(folder):
        fr = _frame_of_folder(folder, frame)
    else:  # an isolated-fiber run without fields: the last positions from fibers.npz
        fr = {"t": float(view.series["time"][-1]), "points": None, "fibers": [], "names": []}
        if (folder / "fibers.npz").exists():
            with np.load(folder / "fibers.npz") as z:
                for k in z.files:
                    if not k.endswith(":time") and abs(float(z[f"{k}:time"][-1]) - fr["t"]) < 1e-9:
                        fr["fibers"].append(np.asarray(z[k][-1]))
                        fr["names"].append(k)
    return _overview_figure(fr, view, Path(path) if path else folder / "overview.png")


# ----------------------------------------------------------------------------- from a folder: the paper's figure kinds


def read_series(folder: Path) -> dict[str, np.ndarray]:
    """series.csv of an output folder as arrays (an incomplete last line, left by a kill, is dropped)."""
    with open(Path(folder) / "series.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    head, body = rows[0], [r for r in rows[1:] if len(r) == len(rows[0])]

    def num(x):
        try:
            return float(x)
        except ValueError:
            return np.nan

    return {k: np.array([num(r[i]) for r in body]) for i, k in enumerate(head)}


def frames(folder: Path) -> list[tuple[float, str | None, str | None]]:
    """(time, fields VTU, fibers VTU) of every saved frame listed in fields.pvd."""
    import xml.etree.ElementTree as ET

    folder = Path(folder)
    if not (folder / "fields.pvd").exists():
        return []
    by_t: dict[float, list] = {}
    for ds in ET.parse(folder / "fields.pvd").getroot().iter("DataSet"):
        t = float(ds.get("timestep"))
        slot = by_t.setdefault(t, [None, None])
        slot[0 if ds.get("part") == "0" else 1] = ds.get("file")
    return [(t, a, b) for t, (a, b) in sorted(by_t.items())]


def _linear_cells(kind: str, conn: np.ndarray, cell_data: dict):
    """Quadratic triangles ("triangle6") as 4 linear triangles each, cell data repeated to match."""
    if kind != "triangle6":
        return kind, conn, cell_data
    c = conn
    tris = np.vstack([c[:, [0, 3, 5]], c[:, [3, 1, 4]], c[:, [5, 4, 2]], c[:, [3, 4, 5]]])
    return "triangle", tris, {k: [np.tile(np.asarray(v[0]), 4)] for k, v in cell_data.items()}


def read_frame(folder: Path, index: int = -1):
    """(time, points, [(kind, cells)], point_data, cell_data, [fiber polylines]) of one saved frame."""
    import meshio

    folder = Path(folder)
    fr = frames(folder)
    if not fr:
        raise FileNotFoundError(f"'{folder}' has no saved frames (fields.pvd)")
    if not -len(fr) <= index < len(fr):
        raise IndexError(f"'{folder}' has no frame {index}: it saved {len(fr)} frames (0 to {len(fr) - 1})")
    t, fields, fibers = fr[index]
    fiber_xy = _fiber_polylines(folder / fibers) if fibers else []
    if fields is None:
        return t, None, None, {}, {}, fiber_xy
    m = meshio.read(folder / fields)
    kind, conn, cdata = _linear_cells(m.cells[0].type, m.cells[0].data, dict(m.cell_data))
    return t, m.points, [(kind, conn)], dict(m.point_data), cdata, fiber_xy


def _scene_of(folder: Path) -> dict:
    import tomllib

    p = Path(folder) / "scene.toml"
    return tomllib.loads(p.read_text()) if p.exists() else {}


def draw_outline(ax, scene: dict):
    """The domain's outline from a resolved scene dict (rectangle, disk, ellipse, polygon)."""
    d = scene.get("domain", {"shape": "rectangle"})
    shape = d.get("shape", "rectangle")
    if shape == "rectangle":
        (x0, y0), (w, h) = d.get("origin", [0, 0]), d.get("size", [1, 1])
        xy = np.array([[x0, y0], [x0 + w, y0], [x0 + w, y0 + h], [x0, y0 + h], [x0, y0]])
    elif shape in ("disk", "ellipse"):
        s = np.linspace(0, 2 * np.pi, 200)
        a, b = (d["radius"], d["radius"]) if shape == "disk" else d["semi_axes"]
        ang = d.get("angle", 0.0)
        x, y = a * np.cos(s), b * np.sin(s)
        c = d["center"]
        xy = np.column_stack([c[0] + np.cos(ang) * x - np.sin(ang) * y, c[1] + np.sin(ang) * x + np.cos(ang) * y])
    elif d.get("points"):
        xy = np.array(d["points"] + d["points"][:1], float)
    else:
        return
    ax.plot(xy[:, 0], xy[:, 1], "-", color="0.3", lw=1.2)


def myosin_map(folder: Path, path: Path | None = None, frame: int = -1, quiver_scale=None) -> Path:
    """Bound-myosin map with flow arrows, the fibers and the domain outline of one saved frame."""
    folder = Path(folder)
    view = _RunView.of_folder(folder)
    fr = _frame_of_folder(folder, frame)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 6.0), layout="constrained")
    if is_3d(fr):  # the basal plane (the overview shows the vertical section too)
        part, where, _ = sections_3d(fr)[0]
        _draw_map(ax, part, view, f"{view.name}: t = {fr['t']:g}, {where}")
    else:
        _draw_map(ax, fr, view, f"{view.name}: t = {fr['t']:g}")
    if fr["points"] is None:
        draw_outline(ax, view.scene)
    _mark_failed(fig, [ax], view)
    if view.failed:
        ax.set_title(f"{view.name}: t = {fr['t']:g} ({view.status.split(':')[0]})", color="tab:red", loc="left")
    out = save_figure(fig, Path(path) if path else folder / "plot_myosin.png")
    plt.close(fig)
    return out


def curvature(X: np.ndarray) -> np.ndarray:
    """Discrete curvature at the interior nodes of a polyline: turning angle over the mean adjacent length."""
    d = np.diff(X, axis=0)
    ang = np.arctan2(d[:, 1], d[:, 0])
    turn = np.angle(np.exp(1j * np.diff(ang)))
    ell = np.linalg.norm(d, axis=1)
    return turn / (0.5 * (ell[:-1] + ell[1:]))


def lengths_and_curvature(folder: Path, path: Path | None = None) -> Path:
    """Each fiber's length L(t) (series.csv) and its largest |curvature| over time (fibers.npz)."""
    folder = Path(folder)
    view = _RunView.of_folder(folder)
    s = view.series
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2), layout="constrained")
    names = [k.split(":", 1)[1] for k in s if k.startswith("length:") and np.isfinite(s[k]).any()]
    colours = _fiber_colours(names, len(names), view.order)
    for n, c in zip(names, colours):
        a.plot(s["time"], s[f"length:{n}"], "--" if n.endswith(".1") else "-", color=c, label=n)
    a.set_xlabel("time t")
    a.set_ylabel("length L")
    a.set_title("fiber length")
    if (folder / "fibers.npz").exists():
        with np.load(folder / "fibers.npz") as z:
            for n, c in zip(names, colours):
                if n in z and f"{n}:time" in z:
                    X, t = z[n], z[f"{n}:time"]
                    closed = view.closed([n])[0]
                    k = [
                        np.abs(curvature(np.vstack([x[-1:], x, x[:1]]) if closed else x)).max()
                        if len(x) > 2
                        else np.nan
                        for x in X
                    ]
                    b.plot(t, k, "--" if n.endswith(".1") else "-", color=c, label=n)
    b.set_xlabel("time t")
    b.set_ylabel("max |κ| (1 / length)")
    b.set_title("largest curvature")
    for ax in (a, b):
        for te, _ in view.events:
            ax.axvline(te, color="tab:red", lw=0.8, ls=":")
        ax.grid(alpha=0.3)
        if names:
            ax.legend(fontsize=7)
    fig.suptitle(
        view.name + ("" if not view.failed else f": {view.status_line()}"), color="tab:red" if view.failed else "k"
    )
    out = save_figure(fig, Path(path) if path else folder / "plot_lengths.png")
    plt.close(fig)
    return out


def velocity_along_line(folder: Path, start, end, path: Path | None = None, frame: int = -1, n: int = 201) -> Path:
    """u_x, u_y and |u| along the segment start → end in one saved frame (linear interpolation)."""
    import matplotlib.tri as mtri

    folder = Path(folder)
    t, pts, cells, pdata, cdata, _ = read_frame(folder, frame)
    if pts is None or "velocity" not in pdata:
        raise ValueError(f"'{folder}' has no network velocity to sample")
    kind, conn = cells[0]
    tris = np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]]) if kind == "quad" else conn
    tri = mtri.Triangulation(pts[:, 0], pts[:, 1], tris)
    s = np.linspace(0, 1, n)
    P = np.asarray(start, float)[None, :] + s[:, None] * (np.asarray(end, float) - np.asarray(start, float))[None, :]
    vel = pdata["velocity"]
    ux = np.ma.filled(mtri.LinearTriInterpolator(tri, vel[:, 0])(P[:, 0], P[:, 1]), np.nan)
    uy = np.ma.filled(mtri.LinearTriInterpolator(tri, vel[:, 1])(P[:, 0], P[:, 1]), np.nan)
    dist = s * float(np.linalg.norm(np.subtract(end, start)))
    view = _RunView.of_folder(folder)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), layout="constrained")
    ax.plot(dist, ux, label="u_x")
    ax.plot(dist, uy, label="u_y")
    ax.plot(dist, np.hypot(ux, uy), "k--", label="|u|")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlabel(f"distance from ({start[0]:g}, {start[1]:g}) toward ({end[0]:g}, {end[1]:g})")
    ax.set_ylabel("network velocity")
    ax.set_title(
        f"{view.name}: t = {t:g}" + ("" if not view.failed else f" ({view.status.split(':')[0]})"),
        color="tab:red" if view.failed else "k",
    )
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    out = save_figure(fig, Path(path) if path else folder / "plot_velocity_line.png")
    plt.close(fig)
    return out


def movie(folder: Path, path: Path | None = None, gif: bool = False, fps: int = 10, log=None) -> Path:
    """Every saved frame (myosin map, arrows, fibers, outline) as an MP4 (imageio-ffmpeg's encoder)
    or a GIF (when asked, or when no MP4 encoder works; 1/fps s a frame). One colour range and one
    arrow scale for the whole movie: the run's largest bound myosin and speed (series.csv).
    Written to a temporary name, then renamed."""
    folder = Path(folder)
    fr = frames(folder)
    if not fr:
        raise FileNotFoundError(f"'{folder}' has no saved frames (fields.pvd): nothing to animate")
    if fps <= 0:
        raise ValueError(f"--fps must be positive, got {fps}")
    view = _RunView.of_folder(folder)
    plt = pyplot()
    images = []
    m_range = (0.0, view.m_max) if view.m_max > 0 else None
    note = f"(0 to {view.m_max:.3g}, the run's max, in every frame)" if m_range else ""
    for i in range(len(fr)):
        f = _frame_of_folder(folder, i)
        if is_3d(f):  # a 3D run's movie: its basal plane (the overview shows the vertical section too)
            part, where, _ = sections_3d(f)[0]
            f = {**part, "where": where}
        fig, ax = plt.subplots(figsize=(6.4, 6.0), dpi=100, layout="constrained")
        title = f"{view.name}   t = {f['t']:.4g}" + (f", {f['where']}" if "where" in f else "")
        _draw_map(ax, f, view, title, m_range=m_range, note=note)
        if f["points"] is None:
            draw_outline(ax, view.scene)
        if view.failed and i == len(fr) - 1:
            ax.set_title(f"{title} ({view.status.split(':')[0]})", color="tab:red", loc="left")
            _mark_failed(fig, [ax], view)
        fig.canvas.draw()
        img = np.asarray(fig.canvas.buffer_rgba())[..., :3].copy()
        plt.close(fig)
        images.append(img[: img.shape[0] // 2 * 2, : img.shape[1] // 2 * 2])  # even sizes for yuv420p
    target = Path(path) if path else folder / ("movie.gif" if gif else "movie.mp4")
    if not gif and target.suffix.lower() != ".gif":
        try:
            import imageio_ffmpeg

            tmp = target.with_name(f".{target.stem}.tmp{target.suffix}")
            h, w = images[0].shape[:2]
            writer = imageio_ffmpeg.write_frames(
                str(tmp),
                (w, h),
                fps=fps,
                codec="libx264",
                pix_fmt_out="yuv420p",
                macro_block_size=2,
                ffmpeg_log_level="error",
            )
            writer.send(None)
            for img in images:
                writer.send(np.ascontiguousarray(img))
            writer.close()
            tmp.replace(target)
            return target
        except Exception as e:  # no working encoder: fall back to a GIF beside it
            if log is not None:
                log(f"femfib: no MP4 encoder worked ({type(e).__name__}: {e}); writing a GIF instead")
            target = target.with_suffix(".gif")
    write_gif(target, images, fps)
    return target


def write_gif(target: Path, images, fps: float) -> Path:
    """A looping GIF of RGB frames at `fps` (Pillow's frame duration is in milliseconds)."""
    from PIL import Image

    target = Path(target)
    tmp = target.with_name(f".{target.stem}.tmp.gif")
    ims = [Image.fromarray(np.asarray(im, dtype=np.uint8)) for im in images]
    ims[0].save(tmp, save_all=True, append_images=ims[1:], duration=round(1000.0 / fps), loop=0, format="GIF")
    tmp.replace(target)
    return target


def compare_figure(fem_folder: Path, fd_folder: Path, path: Path) -> Path:
    """FEM and FD final frames on one colour scale and one arrow scale, their difference in bound
    myosin (relative to the FD field's maximum), the time series (FEM solid blue, FD dashed orange)
    and u_x along the mid-line."""
    import matplotlib.tri as mtri

    plt = pyplot()
    views = {"FEM": _RunView.of_folder(fem_folder), "FD": _RunView.of_folder(fd_folder)}
    colour = {"FEM": "tab:blue", "FD": "tab:orange"}
    style = {"FEM": "-", "FD": "--"}
    fr = {"FEM": _frame_of_folder(fem_folder, -1), "FD": _frame_of_folder(fd_folder, -1)}
    m_hi = max(
        (float(np.max(f["cell_data"]["bound_myosin"][0])) for f in fr.values() if "bound_myosin" in f["cell_data"]),
        default=0.0,
    )
    m_range = (0.0, m_hi) if m_hi > 0 else None
    speed = max(v.speed_ref for v in views.values())
    fig = plt.figure(figsize=(16, 10), layout="constrained")
    gs = fig.add_gridspec(2, 3)
    tri, mids = {}, {}
    for j, label in enumerate(("FEM", "FD")):
        ax = fig.add_subplot(gs[0, j])
        f = fr[label]
        _draw_map(
            ax,
            f,
            views[label],
            f"{label}, t = {f['t']:g}",
            m_range=m_range,
            speed_scale=speed,
            note="(one scale for both)",
        )
        kind, conn = f["cells"][0]
        tris = np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]]) if kind == "quad" else conn
        pts = f["points"]
        tri[label] = mtri.Triangulation(pts[:, 0], pts[:, 1], tris)
        y = 0.5 * (pts[:, 1].min() + pts[:, 1].max())
        x = np.linspace(pts[:, 0].min(), pts[:, 0].max(), 201)
        mids[label] = (
            x,
            np.ma.filled(
                mtri.LinearTriInterpolator(tri[label], f["point_data"]["velocity"][:, 0])(x, np.full_like(x, y)), np.nan
            ),
            y,
        )
    # the difference of the bound myosin, FEM − FD, on a lattice (each field constant per cell)
    ax = fig.add_subplot(gs[0, 2])
    if m_range is not None and all("bound_myosin" in f["cell_data"] for f in fr.values()):
        pts = fr["FD"]["points"]
        gx = np.linspace(pts[:, 0].min(), pts[:, 0].max(), 161)
        gy = np.linspace(pts[:, 1].min(), pts[:, 1].max(), 161)
        GX, GY = np.meshgrid(0.5 * (gx[1:] + gx[:-1]), 0.5 * (gy[1:] + gy[:-1]))
        vals = {}
        for label, f in fr.items():
            finder = tri[label].get_trifinder()
            k = finder(GX, GY)
            cm = np.asarray(f["cell_data"]["bound_myosin"][0])
            kind = f["cells"][0][0]
            if kind == "quad":
                cm = np.concatenate([cm, cm])
            vals[label] = np.where(k >= 0, cm[np.clip(k, 0, None)], np.nan)
        ref = float(np.nanmax(np.abs(vals["FD"])))
        D = (vals["FEM"] - vals["FD"]) / max(ref, 1e-300)
        lim = float(np.nanmax(np.abs(D))) or 1.0
        im = ax.pcolormesh(gx, gy, D, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat")
        fig.colorbar(im, ax=ax, shrink=0.8, label="(m_FEM − m_FD) / max m_FD")
        ax.set_title(f"bound myosin, FEM − FD, t = {fr['FD']['t']:g} (max |diff| {lim:.2g} of max m_FD)")
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    else:
        ax.axis("off")
    # the series: one colour per method, one panel per kind
    kinds = [k for k in ("lengths", "speeds", "myosin") if k in _panel_kinds(views["FD"].series)]
    sub = gs[1, :2].subgridspec(1, len(kinds))
    axes = [fig.add_subplot(sub[0, i]) for i in range(len(kinds))]
    for label in ("FEM", "FD"):
        v = views[label]
        s = v.series
        t = s["time"]
        for kind, a in zip(kinds, axes):
            if kind == "lengths":
                for k in s:
                    if k.startswith("length:") and np.isfinite(s[k]).any():
                        a.plot(t, s[k], style[label], color=colour[label], label=f"{label} {k.split(':', 1)[1]}")
                a.set_ylabel("fiber length L")
            elif kind == "speeds":
                a.plot(t, s["max_speed"], style[label], color=colour[label], label=f"{label} max |u|")
                a.set_ylabel("max speed")
            else:
                a.plot(t, s["max_bound_myosin"], style[label], color=colour[label], label=f"{label} max m")
                a.set_ylabel("max bound myosin m")
    for a in axes:
        a.set_xlabel("time t")
        a.grid(alpha=0.3)
        a.legend(fontsize=7)
    ax = fig.add_subplot(gs[1, 2])
    for label in ("FEM", "FD"):
        x, ux, y = mids[label]
        ax.plot(x, ux, style[label], color=colour[label], label=f"{label} u_x at y = {y:g}")
    ax.set_xlabel("x")
    ax.set_ylabel("network velocity u_x")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.suptitle(f"{views['FD'].name.removesuffix('-fd')}: FEM (solid, blue) and FD (dashed, orange)")
    out = save_figure(fig, Path(path))
    plt.close(fig)
    return out


def fit_figure(result, path, title: str | None = None, truth: dict | None = None) -> Path:
    """A fit (femfib.fit.FitResult): each data column with the network fit and, for lengths, the naive
    isolated-fiber fit; residuals below; the fitted values (± stderr) and the naive ones in the title."""
    from femfib.tools.fit import naive_model

    plt = pyplot()
    cols = list(result.data.columns)
    fig, axes = plt.subplots(
        2, len(cols), figsize=(5.5 * len(cols), 6.5), squeeze=False, gridspec_kw={"height_ratios": [3, 1]}
    )
    t = result.data.time
    for j, c in enumerate(cols):
        ax, axr = axes[0, j], axes[1, j]
        y, m = result.data.columns[c], result.best[c]
        ax.plot(t, y, "o", ms=3, color="0.35", label="data")
        ax.plot(t, m, "-", color="C0", lw=2, label="femfib fit (with the network)")
        axr.plot(t, m - y, "o", ms=2.5, color="C0", label="femfib fit")
        nv = result.naive.get(c, {})
        if "tau" in nv:
            yn = naive_model(t, nv)
            label = (
                "naive isolated fit: does not fit (" + nv["problem"].split(" (")[0].split(";")[0] + ")"
                if nv.get("problem")
                else f"naive isolated fit: τ = {nv['tau']:.3g}"
                + (f", apparent F_s/K_E = {nv['Fs_over_KE']:.3g}" if "Fs_over_KE" in nv else "")
            )
            ax.plot(t, yn, ":" if nv.get("problem") else "--", color="C3", lw=1.5, label=label)
            axr.plot(t, yn - y, "x", ms=3, color="C3", label="naive fit")
        ax.set_ylabel(c)
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
        axr.axhline(0, color="k", lw=0.5)
        axr.set_xlabel("time since the cut" if result.t_offset else "time")
        axr.set_ylabel("residual")
        axr.grid(alpha=0.3)
    parts = []
    for i, q in enumerate(result.parameters):
        s = f"{q.name} = {result.value[i]:.4g}"
        s += f" ± {result.stderr[i]:.2g}" if result.determined[i] else " (not determined)"
        if truth and q.name in truth:
            s += f" (true {truth[q.name]:.4g})"
        parts.append(s)
    head = title + "\n" if title else ""
    fig.suptitle(head + "; ".join(parts), fontsize=9)
    fig.tight_layout()
    out = save_figure(fig, Path(path))
    plt.close(fig)
    return out
