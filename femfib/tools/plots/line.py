"""The network velocity along a segment of one saved frame (``femfib plot DIR --kind line``), in 2D
and in 3D: the velocity at the frame's nodes interpolated linearly in the triangle or tetrahedron
holding each point of the segment (the corners of a quadratic cell), NaN where the segment leaves
the cell."""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np

from femfib.io.folder import read_frame
from femfib.tools.plots.style import pyplot, save_figure, styled
from femfib.tools.plots.units import LENGTH, VELOCITY, label_axes, time_text
from femfib.tools.plots.view import RunView

__all__ = ["velocity_along_line", "default_line"]

#: the velocity's components and speed: black and greys, never a fiber's colour
_STYLES = {"|u|": ("k", "-", 2.2), "u_x": ("0.3", "--", 1.5), "u_y": ("0.55", "-.", 1.5), "u_z": ("0.7", ":", 1.8)}


def _cells(points, cells):
    """(dimension, linear cells) of a frame: triangles (quadrilaterals split), or tetrahedra by their corners."""
    kind, conn = cells[0]
    conn = np.asarray(conn)
    if str(kind).startswith("tetra"):
        return 3, conn[:, :4]
    if kind == "quad":
        return 2, np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]])
    return 2, conn[:, :3]


def sample_nodes(points, cells, values, P) -> np.ndarray:
    """Values (n_nodes, c) interpolated linearly at the points P (m, d) of a frame's cells; NaN outside."""
    from femfib.network.fem import PointLocator, locate_or_mark
    from femfib.network.fem3d import PointLocator3D

    d, conn = _cells(points, cells)
    mesh = SimpleNamespace(p=np.ascontiguousarray(np.asarray(points, float)[:, :d].T), t=conn.T)
    loc = (PointLocator3D if d == 3 else PointLocator)(mesh)
    c, xi, inside = locate_or_mark(loc, np.asarray(P, float)[:, :d])
    lam = np.column_stack([1.0 - xi.sum(axis=1), xi])  # barycentric: the cell's corners in order
    v = np.asarray(values, float)
    v = v[:, None] if v.ndim == 1 else v
    out = np.einsum("mk,mkc->mc", lam, v[conn[np.clip(c, 0, None)]])
    out[~inside] = np.nan
    return out


def default_line(points, fibers=()) -> tuple[list[float], list[float]]:
    """The horizontal line through the middle of the frame's bounding box, in 3D at the fibers' mean
    height (a tenth of the cell's height without fibers)."""
    pts = np.asarray(points, float)
    y = 0.5 * (pts[:, 1].min() + pts[:, 1].max())
    x0, x1 = float(pts[:, 0].min()), float(pts[:, 0].max())
    if pts.shape[1] < 3 or np.ptp(pts[:, 2]) == 0:
        return [x0, y], [x1, y]
    nodes = [np.asarray(X) for X in fibers if len(X) and np.asarray(X).shape[1] == 3]
    z0, z1 = pts[:, 2].min(), pts[:, 2].max()
    z = float(np.vstack(nodes)[:, 2].mean()) if nodes else float(z0 + 0.1 * (z1 - z0))
    return [x0, y, z], [x1, y, z]


@styled
def velocity_along_line(
    folder: Path, start=None, end=None, path: Path | None = None, frame: int = -1, n: int = 201
) -> Path:
    """u_x, u_y (u_z in 3D) and |u| along the segment start → end (default :func:`default_line`) in
    one saved frame."""
    folder = Path(folder)
    t, pts, cells, pdata, cdata, fibers = read_frame(folder, frame)
    if pts is None or "velocity" not in pdata:
        raise ValueError(f"'{folder}' has no network velocity to sample")
    three = str(cells[0][0]).startswith("tetra")
    if start is None or end is None:
        start, end = default_line(pts if three else pts[:, :2], fibers)
    d = 3 if three else 2
    a, b = np.asarray(start, float), np.asarray(end, float)
    if len(a) != d or len(b) != d:
        raise ValueError(
            f"a {d}D run's line needs {d} coordinates at each end (--line {' '.join(['X0', 'Y0', 'Z0'][:d])} "
            f"{' '.join(['X1', 'Y1', 'Z1'][:d])}), got {len(a)} and {len(b)}"
        )
    s = np.linspace(0, 1, n)
    P = a[None, :] + s[:, None] * (b - a)[None, :]
    vel = sample_nodes(pts, cells, np.asarray(pdata["velocity"], float)[:, :d], P)
    if not np.isfinite(vel).any():
        raise ValueError(f"the segment from {tuple(a)} to {tuple(b)} does not cross the cell")
    dist = s * float(np.linalg.norm(b - a))
    view = RunView.of_folder(folder)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(9, 5), layout="constrained")
    comps = {"|u|": np.linalg.norm(vel, axis=1), "u_x": vel[:, 0], "u_y": vel[:, 1]}
    if three:
        comps["u_z"] = vel[:, 2]
    for lab, y in comps.items():
        colour, ls, lw = _STYLES[lab]
        ax.plot(dist, y, ls, color=colour, lw=lw, label=lab)
    ax.axhline(0, color="0.6", lw=0.5)
    scale = view.units.factor(LENGTH)[0] if view.units is not None else 1.0  # the ends in the run's units
    fmt = lambda p: "(" + ", ".join(f"{v * scale:.3g}" for v in p) + ")"
    ax.set_xlabel(f"distance from {fmt(a)} toward {fmt(b)}")
    ax.set_ylabel("network velocity")
    label_axes(ax, view, x=(LENGTH, ax.get_xlabel()), y=(VELOCITY, "network velocity"))
    ax.set_title(
        f"{view.name}: {time_text(view, t)}" + ("" if not view.failed else f" ({view.status_word})"),
        color="tab:red" if view.failed else "k",
    )
    ax.legend()
    ax.grid(alpha=0.3)
    out = save_figure(fig, Path(path) if path else folder / "plot_velocity_line.png")
    plt.close(fig)
    return out
