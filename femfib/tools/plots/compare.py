"""``femfib compare``'s figure: the FEM and FD final frames on one colour range and one arrow scale,
their difference in bound myosin, the time series (FEM solid, FD dashed; fibers in their colours)
and u_x along the mid-line."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from femfib.tools.plots.frame import frame_limits
from femfib.tools.plots.overview import draw_view_frame
from femfib.tools.plots.series import draw_lines, panel_kinds
from femfib.tools.plots.style import LINE_COLOURS, colour_bar, colour_list, pooled_limits, pyplot, save_figure, styled
from femfib.tools.plots.view import RunView, frame_of_folder

__all__ = ["compare_figure"]

STYLE = {"FEM": "-", "FD": "--"}


@styled
def compare_figure(fem_folder: Path, fd_folder: Path, path: Path) -> Path:
    """FEM and FD final frames on one colour scale and one arrow scale, their difference in bound
    myosin (relative to the FD field's maximum), the time series (FEM solid, FD dashed) and u_x
    along the mid-line."""
    import matplotlib.tri as mtri

    plt = pyplot()
    views = {"FEM": RunView.of_folder(fem_folder), "FD": RunView.of_folder(fd_folder)}
    fr = {"FEM": frame_of_folder(fem_folder, -1), "FD": frame_of_folder(fd_folder, -1)}
    limits = pooled_limits(frame_limits(f) for f in fr.values())
    speed = max(v.speed_ref for v in views.values())
    fig = plt.figure(figsize=(18, 10.5), layout="constrained")
    gs = fig.add_gridspec(2, 3)
    tri, mids, maps = {}, {}, []
    for j, label in enumerate(("FEM", "FD")):
        ax = fig.add_subplot(gs[0, j])
        f = fr[label]
        out = draw_view_frame(ax, f, views[label], f"{label}, t = {f['t']:g}", limits, speed)
        maps.append((ax, out["mappable"]))
        kind, conn = f["cells"][0]
        tris = np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]]) if kind == "quad" else conn
        pts = f["points"]
        tri[label] = mtri.Triangulation(pts[:, 0], pts[:, 1], tris)
        y = 0.5 * (pts[:, 1].min() + pts[:, 1].max())
        x = np.linspace(pts[:, 0].min(), pts[:, 0].max(), 201)
        ux = mtri.LinearTriInterpolator(tri[label], f["point_data"]["velocity"][:, 0])(x, np.full_like(x, y))
        mids[label] = (x, np.ma.filled(ux, np.nan), y)
    if limits is not None and maps[1][1] is not None:  # beside the FD map: one range for both
        colour_bar(fig, maps[1][1], maps[1][0], limits, "bound myosin m (one range for both)")
    # the difference of the bound myosin, FEM − FD, on a lattice (each field constant per cell)
    ax = fig.add_subplot(gs[0, 2])
    if limits is not None and all("bound_myosin" in f["cell_data"] for f in fr.values()):
        pts = fr["FD"]["points"]
        gx = np.linspace(pts[:, 0].min(), pts[:, 0].max(), 161)
        gy = np.linspace(pts[:, 1].min(), pts[:, 1].max(), 161)
        GX, GY = np.meshgrid(0.5 * (gx[1:] + gx[:-1]), 0.5 * (gy[1:] + gy[:-1]))
        vals = {}
        for label, f in fr.items():
            k = tri[label].get_trifinder()(GX, GY)
            cm = np.asarray(f["cell_data"]["bound_myosin"][0])
            if f["cells"][0][0] == "quad":
                cm = np.concatenate([cm, cm])
            vals[label] = np.where(k >= 0, cm[np.clip(k, 0, None)], np.nan)
        ref = float(np.nanmax(np.abs(vals["FD"])))
        D = (vals["FEM"] - vals["FD"]) / max(ref, 1e-300)
        lim = float(np.nanmax(np.abs(D))) or 1.0
        im = ax.pcolormesh(gx, gy, D, cmap="RdBu_r", vmin=-lim, vmax=lim, shading="flat")
        fig.colorbar(im, ax=ax, shrink=0.85, label="(m_FEM − m_FD) / max m_FD")
        ax.set_title(f"bound myosin, FEM − FD (max |diff| {lim:.2g} of max m_FD)", loc="left")
        ax.set_aspect("equal")
        ax.set_xlabel("x")
        ax.set_ylabel("y")
    else:
        ax.axis("off")
    # the series: one panel per kind; fibers in their colours, the rest black; FEM solid, FD dashed
    kinds = [k for k in ("lengths", "speeds", "myosin") if k in panel_kinds(views["FD"].series)]
    sub = gs[1, :2].subgridspec(1, len(kinds))
    axes = [fig.add_subplot(sub[0, i]) for i in range(len(kinds))]
    if "lengths" in kinds:  # fibers in their colours; lines that coincide interleaved and labelled
        a = axes[kinds.index("lengths")]
        curves = []
        for label in ("FEM", "FD"):
            v = views[label]
            s = v.series
            cols = [k for k in s if k.startswith("length:") and np.isfinite(s[k]).any()]
            names = [k.split(":", 1)[1] for k in cols]
            for k, nm, c in zip(cols, names, colour_list(names, len(names), v.order)):
                curves.append({"label": f"{label} {nm}", "y": s[k], "colour": c, "style": STYLE[label]})
        n = min(len(views["FEM"].series["time"]), len(views["FD"].series["time"]))
        draw_lines(a, views["FD"].series["time"][:n], [{**c, "y": np.asarray(c["y"])[:n]} for c in curves])
        a.set_ylabel("fiber length L")
    for label in ("FEM", "FD"):
        v = views[label]
        s = v.series
        t = s["time"]
        for kind, a in zip(kinds, axes):
            if kind == "lengths":
                continue
            elif kind == "speeds":
                a.plot(t, s["max_speed"], STYLE[label], color=LINE_COLOURS["max_speed"], label=f"{label} max |u|")
                a.set_ylabel("max speed")
            else:
                a.plot(t, s["max_bound_myosin"], STYLE[label], color="k", label=f"{label} max m")
                a.set_ylabel("max bound myosin m")
    for kind, a in zip(kinds, axes):
        a.set_xlabel("time t")
        a.grid(alpha=0.3)
        if kind != "lengths":
            a.legend()
    ax = fig.add_subplot(gs[1, 2])
    for label in ("FEM", "FD"):
        x, ux, y = mids[label]
        ax.plot(x, ux, STYLE[label], color="k", label=f"{label} u_x at y = {y:g}")
    ax.set_xlabel("x")
    ax.set_ylabel("network velocity u_x")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.suptitle(f"{views['FD'].name.removesuffix('-fd')}: FEM (solid) and FD (dashed)")
    out = save_figure(fig, Path(path), dpi=110)
    plt.close(fig)
    return out
