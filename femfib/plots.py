"""Pictures of a run. The only module of femfib that imports matplotlib (lazily, Agg backend)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

__all__ = ["overview", "overview_from_folder", "draw_frame", "mask_preview", "FIBER_COLOURS"]

# one colour per fiber (the pieces of an ablated fiber keep its colour); none of them is close to
# the magma myosin map or the cyan flow arrows
FIBER_COLOURS = ("tab:orange", "tab:green", "tab:red", "tab:purple", "tab:pink", "tab:olive", "tab:brown",
                 "tab:blue", "gold", "lime")


def _pyplot():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _outline_segments(tris: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The domain's outline: the triangulation's edges used by one triangle only, (k, 2, 2)."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    _, inv, cnt = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True, return_counts=True)
    return xy[e[cnt[inv.ravel()] == 1]]


def _fiber_colours(names, n):
    """A colour per fiber, by the name before an ablation suffix ('left.0', 'left.1' -> 'left')."""
    if not names:
        return [FIBER_COLOURS[i % len(FIBER_COLOURS)] for i in range(n)]
    base = [str(nm).rsplit(".", 1)[0] if str(nm).rsplit(".", 1)[-1].isdigit() else str(nm) for nm in names]
    order = list(dict.fromkeys(base))
    return [FIBER_COLOURS[order.index(b) % len(FIBER_COLOURS)] for b in base]


def draw_frame(ax, points, cells, point_data, cell_data, fibers=(), title="", quiver_scale=None,
               fiber_names=(), outline=True):
    """Myosin colour map, velocity arrows, the cell's outline and the fibers (each in its own
    colour, labelled when `fiber_names` are given) of one frame on a matplotlib axis."""
    import matplotlib.tri as mtri
    from matplotlib.collections import LineCollection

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
    if outline:
        # light grey: visible on the dark end of the myosin map and on the white page alike
        ax.add_collection(LineCollection(_outline_segments(np.asarray(tris), xy), colors="0.65", linewidths=1.5))
    fibers = list(fibers)
    names = list(fiber_names)
    colours = _fiber_colours(names, len(fibers))
    seen = set()
    for i, X in enumerate(fibers):
        X = np.asarray(X)
        closed = len(X) > 2 and np.allclose(X[0], X[-1])  # a loop, drawn closed: no end markers
        label = None
        if i < len(names):
            base = names[i].rsplit(".", 1)[0] if names[i].rsplit(".", 1)[-1].isdigit() else names[i]
            label = None if base in seen else base
            seen.add(base)
        ax.plot(X[:, 0], X[:, 1], "-", color=colours[i], lw=2.5, label=label)
        if not closed:
            ax.plot(X[[0, -1], 0], X[[0, -1], 1], "o", color=colours[i], ms=3)
    if names and fibers:
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=min(4, len(seen)),
                  frameon=False)
    ax.set_aspect("equal")
    ax.set_title(title)


def mask_preview(image, traced, outline, path, extent, title="") -> Path:
    """The mask image with its traced outline (raw, sub-pixel) and the smoothed, resampled one the
    mesh goes through, in scene coordinates; PNG at `path`. extent: (x_min, x_max, y_min, y_max)."""
    plt = _pyplot()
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
    out = _save(fig, path)
    plt.close(fig)
    return out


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
        draw_frame(axes[0], pts, cells, pdata, cdata, [np.vstack([f.X, f.X[:1]]) if f.closed else f.X
                                                       for f in state.fibers],
                   title=f"t = {state.t:g}", fiber_names=[f.name for f in state.fibers])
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
