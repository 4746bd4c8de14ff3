"""One frame on a matplotlib axis: the bound myosin as stored (per cell: FD cells, FEM DG values),
flow arrows on a regular lattice with a scale key, the cell's outline, the fibers in their colours;
and a 3D frame as two plane sections drawn the same way.

The colour range is :func:`~femfib.tools.plots.style.colour_limits`' (robust to one element's
peak, the true maximum on the bar) unless given; arrows are on one scale per run (none below the
solver's noise, none outside the domain, none longer than ARROW_CAP lattice spacings)."""

from __future__ import annotations

import numpy as np

from femfib.tools.plots.style import ColourLimits, base_name, colour_bar, colour_limits, colour_list, nice
from femfib.tools.sections import section

__all__ = ["draw_frame", "draw_outline", "is_3d", "sections_3d", "frame_limits", "fiber_handles", "ARROW_CAP"]

#: flow arrows are at most this many lattice spacings long
ARROW_CAP = 1.6


def outline_segments(tris: np.ndarray, xy: np.ndarray) -> np.ndarray:
    """The domain's outline: the triangulation's edges used by one triangle only, (k, 2, 2)."""
    e = np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]])
    _, inv, cnt = np.unique(np.sort(e, axis=1), axis=0, return_inverse=True, return_counts=True)
    return xy[e[cnt[inv.ravel()] == 1]]


def triangles_of(cells, field=None):
    """(triangles (k, 3), the field per triangle) of a frame's 2D cells: quadrilaterals (FD) split
    in two, their cell values repeated."""
    kind, conn = cells[0]
    conn = np.asarray(conn)
    if kind == "quad":
        tris = np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]])
        if field is not None and len(field) == len(conn):
            field = np.concatenate([field, field])
        return tris, field
    return conn, field


def bound_myosin(point_data, cell_data):
    """(values, per cell?) of a frame's bound myosin, or (None, False)."""
    if "bound_myosin" in cell_data:
        return np.asarray(cell_data["bound_myosin"][0], float), True
    if "bound_myosin" in point_data:
        return np.asarray(point_data["bound_myosin"], float), False
    return None, False


def frame_limits(fr: dict) -> ColourLimits | None:
    """The robust colour range (:func:`colour_limits`) of a frame's bound myosin: cell values
    weighted by their triangles' areas or tetrahedra's volumes (nodal values alike); None without
    myosin. A 3D frame's range is its volume's, so both its sections share one scale."""
    if fr.get("points") is None:
        return None
    field, per_cell = bound_myosin(fr["point_data"], fr["cell_data"])
    if field is None:
        return None
    if not per_cell:
        return colour_limits(field)
    pts = np.asarray(fr["points"], float)
    kind, conn = fr["cells"][0]
    conn = np.asarray(conn)
    if str(kind).startswith("tetra"):
        a, b, c, d = (pts[conn[:, i], :3] for i in range(4))
        w = np.abs(np.einsum("ij,ij->i", b - a, np.cross(c - a, d - a))) / 6.0
    else:
        tris, field = triangles_of(fr["cells"], field)
        p = pts[:, :2]
        a, b, c = p[tris[:, 0]], p[tris[:, 1]], p[tris[:, 2]]
        w = 0.5 * np.abs((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))
    if len(w) != len(field):
        return colour_limits(field)
    n = len(field)
    for m in (4, 2):  # a cell drawn as m triangles (a P2 triangle as 4, an FD square as 2): counted once
        if (
            n % m == 0
            and n >= m
            and all(np.array_equal(field[: n // m], field[i * n // m : (i + 1) * n // m]) for i in range(1, m))
        ):
            field, w = field[: n // m], w.reshape(m, -1).sum(axis=0)
            break
    return colour_limits(field, w)


def fiber_handles(names, order=None, closed_names=()):
    """Legend handles, one per scene fiber among `names` (pieces under their fiber's name), in the
    colours of every picture."""
    from matplotlib.lines import Line2D

    names = [n for n in names if n is not None]
    colours = dict(zip(names, colour_list(names, len(names), order)))
    seen = {}
    for n in names:
        seen.setdefault(base_name(n), colours[n])
    return [Line2D([], [], color=c, lw=2.5, label=b) for b, c in seen.items()]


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
    colorbar=True,
    limits: ColourLimits | None = None,
    legend=True,
    key=True,
    speed_unit: tuple[float, str] | None = None,
):
    """Myosin colour map, velocity arrows, the cell's outline and the fibers (each in its own
    colour, labelled when `fiber_names` are given) of one frame on a matplotlib axis.

    m_range: (lo, hi) colour limits (default: :func:`colour_limits` of the field, robust to one
    element's peak); limits: a :class:`ColourLimits` (with the true maximum the bar says); speed_scale:
    the speed drawn as an arrow of one lattice spacing, and keyed (default: the frame's largest);
    speed_floor: no arrow below this speed; closed: per fiber, drawn closed; fiber_order: the
    scene's fiber names (the colours); colorbar_note: added to the bar's label; speed_unit: (factor,
    unit) the arrows' key is written in (a scene with [units]); colorbar, legend,
    key: draw the colour bar, the fibers' legend (below the axis) and the arrows' key (above it,
    right). `quiver_scale` is matplotlib's own (kept for old callers; speed_scale is preferred).

    Returns {"mappable": the colour map or None, "limits", "quiver", "fibers": the fibers' lines}.
    """
    import matplotlib.tri as mtri
    from matplotlib.collections import LineCollection

    xy = np.asarray(points)[:, :2]
    field, _ = bound_myosin(point_data, cell_data)
    label = "bound myosin m" if field is not None else ""
    tris, field = triangles_of(cells, field)
    tri = mtri.Triangulation(xy[:, 0], xy[:, 1], tris)
    out = {"mappable": None, "limits": None, "quiver": None, "fibers": []}
    if field is not None:
        if limits is None and m_range is not None:
            top = float(np.nanmax(field)) if len(field) else m_range[1]
            limits = ColourLimits(float(m_range[0]), float(m_range[1]), max(top, float(m_range[1])))
        if limits is None:
            limits = frame_limits({"points": points, "cells": cells, "point_data": point_data, "cell_data": cell_data})
        lo, hi = limits.lo, limits.hi if limits.hi > limits.lo else limits.lo + 1.0
        if len(field) == len(tris):
            pc = ax.tripcolor(tri, facecolors=field, cmap="magma", shading="flat", vmin=lo, vmax=hi)
        else:
            pc = ax.tripcolor(tri, field, cmap="magma", shading="gouraud", vmin=lo, vmax=hi)
        out.update(mappable=pc, limits=limits)
        if colorbar:
            colour_bar(ax.figure, pc, ax, limits, label + (f" {colorbar_note}" if colorbar_note else ""))
    else:
        ax.triplot(tri, color="0.85", lw=0.3)
    vel = point_data.get("velocity")
    if vel is not None:
        out["quiver"] = _arrows(ax, tri, xy, np.asarray(vel), speed_scale, speed_floor, quiver_scale, key, speed_unit)
    if outline:
        # light grey: visible on the dark end of the myosin map and on the white page alike
        ax.add_collection(LineCollection(outline_segments(np.asarray(tris), xy), colors="0.65", linewidths=1.5))
    out["fibers"] = draw_fibers(ax, fibers, fiber_names, closed, fiber_order)
    if legend and fiber_names and fibers:
        handles = fiber_handles(list(fiber_names), fiber_order)
        ax.legend(
            handles=handles,
            loc="upper center",
            bbox_to_anchor=(0.5, -0.14),
            ncol=min(4, len(handles)),
            frameon=False,
        )
    ax.set_aspect("equal")
    ax.set_xlabel("x")
    ax.set_ylabel("y")
    # the arrows' key has the line above the axis to itself (on the right): the title goes above it
    ax.set_title(title, loc="left", pad=20 if out["quiver"] is not None and key else 6)
    return out


def _arrows(ax, tri, xy, vel, speed_scale, speed_floor, quiver_scale, key, speed_unit=None):
    """Arrows on a regular 21 × 21 lattice over the domain, interpolated on the triangulation
    (masked outside it); one lattice spacing for `speed_scale`, keyed above the axis on the right."""
    import matplotlib.tri as mtri

    x0, x1, y0, y1 = xy[:, 0].min(), xy[:, 0].max(), xy[:, 1].min(), xy[:, 1].max()
    GX, GY = np.meshgrid(np.linspace(x0, x1, 21), np.linspace(y0, y1, 21))
    U = np.ma.filled(mtri.LinearTriInterpolator(tri, vel[:, 0])(GX, GY), np.nan)
    V = np.ma.filled(mtri.LinearTriInterpolator(tri, vel[:, 1])(GX, GY), np.nan)
    speed = np.hypot(U, V)
    keep = np.isfinite(speed) & (speed > speed_floor)
    ref = speed_scale if speed_scale else float(np.nanmax(speed)) if keep.any() else 0.0
    if not (keep.any() and ref > 0):
        return None
    step = max(x1 - x0, y1 - y0) / 20
    if quiver_scale is not None and speed_scale is None:  # an old caller's own matplotlib scale
        return ax.quiver(GX[keep], GY[keep], U[keep], V[keep], color="tab:cyan", scale=quiver_scale, width=0.003)
    scale = ref / step  # speed per data unit: `ref` is one lattice spacing long
    # an arrow longer than ARROW_CAP spacings (a transient far above the run's typical speed) is
    # drawn at that length, so that none leaves the domain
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
    if key:
        factor, unit = speed_unit if speed_unit is not None else (1.0, "")
        k = nice(ref * factor) / factor  # a round speed in the units the key says
        capped = " (longer ones capped)" if (speed[keep] > cap).any() else ""
        label = f"speed {k * factor:g}{' ' + unit if unit else ''}{capped}"
        # on its own line above the axis, on the right; the title goes above it (draw_frame)
        qk = ax.quiverkey(q, 0.99, 1.035, k, label, labelpos="W", coordinates="axes", labelsep=0.05)
        qk.text.set_fontsize(10)
    return q


def draw_fibers(ax, fibers, names=(), closed=None, order=None) -> list:
    """The fibers on `ax`, each in its fiber's colour: lines with their ends marked (a loop closed,
    no ends); a single point (a fiber crossing a section's plane) as a dot."""
    fibers = [np.asarray(X) for X in fibers]
    names = list(names)
    colours = colour_list(names, len(fibers), order)
    closed = list(closed) if closed is not None else [None] * len(fibers)
    lines = []
    for i, X in enumerate(fibers):
        if not len(X):
            continue
        if len(X) == 1:
            lines += ax.plot(X[:, 0], X[:, 1], "o", color=colours[i], ms=7, mec="white", mew=0.8)
            continue
        c = closed[i] if i < len(closed) and closed[i] is not None else (len(X) > 2 and np.allclose(X[0], X[-1]))
        if c and not np.allclose(X[0], X[-1]):
            X = np.vstack([X, X[:1]])
        lines += ax.plot(X[:, 0], X[:, 1], "-", color=colours[i], lw=2.5)
        if not c:  # a loop has no ends to mark
            ax.plot(X[[0, -1], 0], X[[0, -1], 1], "o", color=colours[i], ms=3.5)
    return lines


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


# ----------------------------------------------------------------------------- 3D


def is_3d(fr: dict) -> bool:
    """True for a frame of a 3D run (tetrahedral cells)."""
    return fr.get("points") is not None and str(fr["cells"][0][0]).startswith("tetra")


#: a fiber within this fraction of the cell's width of a vertical section's plane lies in it: it is
#: drawn as its projection on the plane, not as the points where it crosses
IN_PLANE = 0.03


def sections_3d(fr: dict) -> list[tuple[dict, str, str]]:
    """(2D frame, where, vertical axis label) of the two sections a 3D frame is drawn by: the basal
    plane at the fibers' mean height (a tenth of the cell's height without fibers), and the vertical
    x–z section through the fibers' mean y (the cell's centre without fibers), stretched so that a
    flat cell's section is legible. In the vertical section a fiber crossing the plane is a dot per
    crossing, and one lying in it (within IN_PLANE of the cell's width) its projection."""
    pts = np.asarray(fr["points"])
    fibers = [np.asarray(X) for X in fr["fibers"]]
    z0, z1 = pts[:, 2].min(), pts[:, 2].max()
    nodes = np.vstack([X for X in fibers if len(X)]) if any(len(X) for X in fibers) else None
    z = float(nodes[:, 2].mean()) if nodes is not None else z0 + 0.1 * (z1 - z0)
    y = float(nodes[:, 1].mean()) if nodes is not None else float(pts[:, 1].mean())
    width = np.ptp(pts[:, 0])
    stretch = float(np.clip(0.35 * width / max(z1 - z0, 1e-300), 1.0, 4.0))
    basal = section(fr, 2, z)
    vertical = section(fr, 1, y, stretch=stretch)
    polylines, names = [], []
    for X, n, cut in zip(fibers, fr["names"], vertical["fibers"]):
        if len(X) > 1 and np.abs(X[:, 1] - y).max() <= IN_PLANE * width:  # lying in the plane
            polylines.append(np.column_stack([X[:, 0], stretch * X[:, 2]]))
            names.append(n)
            continue
        for P in np.asarray(cut).reshape(-1, 2):
            polylines.append(P[None, :])
            names.append(n)
    vertical = {**vertical, "fibers": polylines, "names": names}
    zlabel = "z" if stretch == 1.0 else f"z (× {stretch:.2g})"
    at = ", the fibers' height" if nodes is not None else ""
    return [
        (basal, f"basal plane z = {z:.2g}{at}", "y"),
        (vertical, f"vertical section y = {y:.2g} (colours as above)", zlabel),
    ]
