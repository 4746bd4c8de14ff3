"""The overview of a run (the picture ``femfib run`` writes as overview.png and ``femfib plot DIR``
draws from the folder alone) and the map of one frame (``femfib plot DIR --kind myosin``, each
frame of a movie).

The overview is one 16:9 figure (1920 × 1080 px): on the left the frame's map, a 3D frame's two
sections one above the other on one colour scale; on the right the series, one panel per kind,
the lengths panel's legend naming the fibers (no second fiber legend). The map's title is on the
left of its top edge, the arrows' key on the right; the colour bar beside the map; nothing crosses
anything else at the gallery's size or a slide's."""

from __future__ import annotations

import textwrap
from pathlib import Path

import numpy as np

from femfib.io.folder import frames
from femfib.tools.plots.frame import (
    draw_fibers,
    draw_frame,
    draw_outline,
    fiber_handles,
    frame_limits,
    is_3d,
    sections_3d,
)
from femfib.tools.plots.series import panel_kinds, series_panels
from femfib.tools.plots.style import colour_bar, pyplot, save_figure, styled
from femfib.tools.plots.units import LENGTH, VELOCITY, label_axes, time_text
from femfib.tools.plots.view import RunView, frame_of_folder, frame_of_run, last_fibers_of_folder

__all__ = [
    "overview",
    "overview_from_folder",
    "myosin_map",
    "draw_maps",
    "draw_view_frame",
    "map_figure",
    "mark_failed",
    "OVERVIEW_SIZE",
]

#: inches: at 144 dpi, 1920 × 1080 px (a slide's 16:9); the gallery shows it scaled to its page
OVERVIEW_SIZE = (13.33, 7.5)


def draw_maps(fig, fr: dict, view: RunView, title: str = "", limits=None, speed_scale=None, legend=False, note=""):
    """The frame's map on `fig` (a figure or subfigure): one axis (2D) or its two sections (3D, the
    basal plane above the vertical section, one colour scale); one colour bar beside them; the
    fibers' legend below when `legend`. Returns the map axes."""
    names = [n if n is not None else f"fiber {i}" for i, n in enumerate(fr["names"])]
    speed = speed_scale if speed_scale is not None else view.speed_ref
    if fr["points"] is None:  # isolated fibers: no network to draw
        ax = fig.subplots()
        draw_fibers(ax, fr["fibers"], names, view.closed(names), view.order)
        draw_outline(ax, view.scene)
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
        label_axes(ax, view, x=(LENGTH, "x"), y=(LENGTH, "y"))
        ax.set_title(title, loc="left")
        axes = [ax]
    else:
        limits = limits or frame_limits(fr)
        if is_3d(fr):
            parts = sections_3d(fr)
            heights = [np.ptp(p["points"][:, 1]) for p, _, _ in parts]
            axes = list(fig.subplots(2, 1, height_ratios=[max(h, 1e-9) for h in heights]))
        else:
            parts = [(fr, "", "y")]
            axes = [fig.subplots()]
        mappable = None
        for k, (ax, (part, where, ylabel)) in enumerate(zip(axes, parts)):
            head = ", ".join(x for x in (title if k == 0 else "", where) if x)
            if view.initial_outline is not None and not is_3d(fr):
                head += " (dashed: the outline at t = 0)"
            out = draw_view_frame(ax, part, view, head, limits, speed)
            mappable = mappable or out["mappable"]
            ax.set_ylabel(ylabel)
            label_axes(ax, view, x=(LENGTH, "x"), y=(LENGTH, ylabel))
            if view.initial_outline is not None and not is_3d(fr):  # a free outline: where it started
                xy = np.vstack([view.initial_outline, view.initial_outline[:1]])
                ax.plot(xy[:, 0], xy[:, 1], "--", color="0.55", lw=0.9)
        if mappable is not None:  # one bar, beside the first map (a 3D frame's section shares its scale)
            colour_bar(fig, mappable, axes[0], limits, "bound myosin m" + (f" {note}" if note else ""))
    if legend and fr["fibers"]:
        handles = fiber_handles(names, view.order)
        fig.legend(handles=handles, loc="outside lower center", ncol=min(6, len(handles)), frameon=False)
    return axes


def draw_view_frame(ax, fr: dict, view: RunView, title: str, limits, speed: float) -> dict:
    """One 2D frame of a run on `ax` in the house style (:func:`draw_frame` with the run's arrow
    scale, noise floor, fiber colours and loops; no colour bar or legend of its own)."""
    names = [n if n is not None else f"fiber {i}" for i, n in enumerate(fr["names"])]
    return draw_frame(
        ax,
        fr["points"],
        fr["cells"],
        fr["point_data"],
        fr["cell_data"],
        fr["fibers"],
        title=title,
        fiber_names=names,
        limits=limits,
        speed_scale=speed if speed > 0 else None,
        speed_floor=view.tol * speed,
        closed=view.closed(names),
        fiber_order=view.order,
        colorbar=False,
        legend=False,
        speed_unit=view.units.factor(VELOCITY) if view.units is not None else None,
    )


def mark_failed(axes, view: RunView):
    if not view.failed:
        return
    for ax in axes:
        for sp in ax.spines.values():
            sp.set_edgecolor("tab:red")
            sp.set_linewidth(2)


def suptitle(fig, view: RunView, t: float):
    head = f"{view.name}: {time_text(view, t)}"
    if view.failed:
        fig.suptitle(textwrap.fill(f"{head}: {view.status_line()}", 130), color="tab:red")
    else:
        fig.suptitle(f"{head} ({view.status_word})")


@styled
def overview_figure(fr: dict, view: RunView, path):
    """The overview of frame `fr`: a PNG at `path`, or the open matplotlib figure when `path` is None."""
    plt = pyplot()
    kinds = panel_kinds(view.series)
    fig = plt.figure(figsize=OVERVIEW_SIZE, layout="constrained")
    # a 3D frame's two sections share the height: narrower maps, wider series
    left, right = fig.subfigures(1, 2, width_ratios=[1, 1.1] if is_3d(fr) else [1.2, 1], wspace=0.03)
    map_axes = draw_maps(left, fr, view, time_text(view, fr["t"]))
    axes = list(np.atleast_1d(right.subplots(len(kinds), 1, sharex=True)))
    series_panels(axes, view, t_now=fr["t"])
    suptitle(fig, view, fr["t"])
    mark_failed(map_axes, view)
    if path is None:
        return fig
    out = save_figure(fig, path)
    plt.close(fig)
    return out


def overview(run, path=None):
    """The final frame (myosin map, arrows, fibers) beside the time series of a run; PNG at `path`
    (its path returned), or without one the matplotlib figure (to show, or save as one likes).
    The same picture :func:`overview_from_folder` draws from the run's folder."""
    return overview_figure(frame_of_run(run, -1), RunView.of_run(run), path)


def overview_from_folder(folder: Path, frame: int = -1, path: Path | None = None) -> Path:
    """The overview of an output folder's saved frame (default: the last) from its files alone;
    FOLDER/overview.png unless `path`."""
    folder = Path(folder)
    if not (folder / "series.csv").exists():
        raise FileNotFoundError(f"'{folder}' is not a femfib output folder (no series.csv)")
    view = RunView.of_folder(folder)
    fr = frame_of_folder(folder, frame) if frames(folder) else last_fibers_of_folder(folder, view)
    return overview_figure(fr, view, Path(path) if path else folder / "overview.png")


def map_figure(fr: dict, view: RunView, title: str, limits=None, note: str = "", dpi_size=None):
    """A figure of one frame's map alone (a movie's frame, ``--kind myosin``): the map, its colour
    bar, the fibers' legend below."""
    plt = pyplot()
    size = dpi_size or ((7.2, 8.4) if is_3d(fr) else (7.2, 6.8))
    fig = plt.figure(figsize=size, layout="constrained")
    axes = draw_maps(fig, fr, view, title, limits=limits, legend=True, note=note)
    return fig, axes


@styled
def myosin_map(folder: Path, path: Path | None = None, frame: int = -1, quiver_scale=None) -> Path:
    """Bound-myosin map with flow arrows, the fibers and the domain outline of one saved frame (a 3D
    frame: its basal plane and its vertical section, on one colour scale)."""
    folder = Path(folder)
    view = RunView.of_folder(folder)
    fr = frame_of_folder(folder, frame)
    plt = pyplot()
    fig, axes = map_figure(fr, view, f"{view.name}: t = {fr['t']:g}")
    mark_failed(axes, view)
    if view.failed:
        axes[0].set_title(f"{view.name}: t = {fr['t']:g} ({view.status_word})", color="tab:red", loc="left")
    out = save_figure(fig, Path(path) if path else folder / "plot_myosin.png")
    plt.close(fig)
    return out
