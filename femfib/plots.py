"""Pictures of a run. The only module of femfib that imports matplotlib (lazily, Agg backend)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["overview", "overview_from_folder", "draw_frame"]


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def draw_frame(ax, points, cells, point_data, cell_data, fibers=(), title="", quiver_scale=None):
    """Myosin colour map, velocity arrows and fibers of one frame on a matplotlib axis."""
    import matplotlib.tri as mtri

    kind, conn = cells[0]
    xy = points[:, :2]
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
        tris = conn
    tri = mtri.Triangulation(xy[:, 0], xy[:, 1], tris)
    if field is not None:
        if len(field) == len(tris):
            pc = ax.tripcolor(tri, facecolors=field, cmap="magma", shading="flat")
        else:
            pc = ax.tripcolor(tri, field, cmap="magma", shading="gouraud")
        ax.figure.colorbar(pc, ax=ax, shrink=0.8, label=label)
    else:
        ax.triplot(tri, color="0.85", lw=0.3)
    vel = point_data.get("velocity")
    if vel is not None:
        # arrows on a regular 21 × 21 lattice over the domain, interpolated on the triangulation
        gx = np.linspace(xy[:, 0].min(), xy[:, 0].max(), 21)
        gy = np.linspace(xy[:, 1].min(), xy[:, 1].max(), 21)
        GX, GY = np.meshgrid(gx, gy)
        U = mtri.LinearTriInterpolator(tri, vel[:, 0])(GX, GY)
        V = mtri.LinearTriInterpolator(tri, vel[:, 1])(GX, GY)
        ax.quiver(GX, GY, U, V, color="tab:cyan", scale=quiver_scale, width=0.003)
    for X in fibers:
        ax.plot(X[:, 0], X[:, 1], "-", color="tab:orange", lw=2.5)
        ax.plot(X[[0, -1], 0], X[[0, -1], 1], "o", color="tab:orange", ms=3)
    ax.set_aspect("equal")
    ax.set_title(title)


def _series_panel(ax, series: dict):
    t = series["time"]
    ax.plot(t, series["max_speed"], label="max speed")
    for k, v in series.items():
        if k.startswith("length:"):
            ax.plot(t, v, label=k)
    if "max_bound_myosin" in series:
        ax.plot(t, series["max_bound_myosin"], label="max m")
    ax.set_xlabel("time")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)


def _save(fig, path: Path) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    return path


def overview(run, path) -> Path:
    """Final frame (fields, arrows, fibers) beside the time series of a run; PNG at `path`."""
    from .output import _frame_fields

    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    state = run.final
    if run.model.network is not None:
        pts, cells, pdata, cdata = _frame_fields(run.model, state)
        draw_frame(axes[0], pts, cells, pdata, cdata, [f.X for f in state.fibers], title=f"t = {state.t:g}")
    else:
        for f in state.fibers:
            axes[0].plot(f.X[:, 0], f.X[:, 1], "-o", ms=2, color="tab:orange")
        axes[0].set_aspect("equal")
        axes[0].set_title(f"isolated fibers, t = {state.t:g}")
    _series_panel(axes[1], run.series)
    fig.suptitle(run.scene.name)
    fig.tight_layout()
    out = _save(fig, path)
    plt.close(fig)
    return out


def overview_from_folder(folder: Path) -> Path:
    """The same picture from an output folder alone (last VTU frame, series.csv, fibers.npz)."""
    import meshio
    import xml.etree.ElementTree as ET

    folder = Path(folder)
    if not (folder / "series.csv").exists():
        raise FileNotFoundError(f"'{folder}' is not a femfib output folder (no series.csv)")
    with open(folder / "series.csv") as fh:
        rows = list(csv.DictReader(fh))
    series = {k: np.array([float(r[k]) if r[k] not in ("", "nan") else np.nan for r in rows]) for k in rows[0]}
    plt = _pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    fields = fibers = None
    if (folder / "fields.pvd").exists():
        for ds in ET.parse(folder / "fields.pvd").getroot().iter("DataSet"):
            if ds.get("part") == "0":
                fields = ds.get("file")
            else:
                fibers = ds.get("file")
    fiber_xy = []
    if fibers:
        fm = meshio.read(folder / fibers)
        ids = fm.cell_data["fiber"][0]
        lines = fm.cells[0].data
        for i in np.unique(ids):
            seg = lines[ids == i]
            nodes = np.concatenate([seg[:, 0], seg[-1:, 1]])
            fiber_xy.append(fm.points[nodes, :2])
    if fields:
        m = meshio.read(folder / fields)
        cdata = {k: v for k, v in m.cell_data.items()}
        draw_frame(axes[0], m.points, [(m.cells[0].type, m.cells[0].data)], m.point_data, cdata, fiber_xy,
                   title=f"t = {series['time'][-1]:g}")
    _series_panel(axes[1], series)
    fig.tight_layout()
    out = _save(fig, folder / "overview.png")
    plt.close(fig)
    return out
