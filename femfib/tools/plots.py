"""Pictures of a run. The only module of femfib that imports matplotlib (lazily, Agg backend)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from femfib.io.fields import frame_fields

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


def _fiber_colours(names, n):
    """A colour per fiber, by the name before an ablation suffix ('left.0', 'left.1' -> 'left')."""
    if not names:
        return [FIBER_COLOURS[i % len(FIBER_COLOURS)] for i in range(n)]
    base = [str(nm).rsplit(".", 1)[0] if str(nm).rsplit(".", 1)[-1].isdigit() else str(nm) for nm in names]
    order = list(dict.fromkeys(base))
    return [FIBER_COLOURS[order.index(b) % len(FIBER_COLOURS)] for b in base]


def draw_frame(
    ax, points, cells, point_data, cell_data, fibers=(), title="", quiver_scale=None, fiber_names=(), outline=True
):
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
        ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.07), ncol=min(4, len(seen)), frameon=False)
    ax.set_aspect("equal")
    ax.set_title(title)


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


def _fiber_polylines(path) -> list[np.ndarray]:
    """The fibers of a fibers_*.vtu frame as (n, 2) polylines, one per fiber id."""
    import meshio

    fm = meshio.read(path)
    ids = fm.cell_data["fiber"][0]
    lines = fm.cells[0].data
    out = []
    for i in np.unique(ids):
        seg = lines[ids == i]
        out.append(fm.points[np.concatenate([seg[:, 0], seg[-1:, 1]]), :2])
    return out


def save_figure(fig, path: Path) -> Path:
    path = Path(path)
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    return path


def overview(run, path) -> Path:
    """Final frame (fields, arrows, fibers) beside the time series of a run; PNG at `path`."""

    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    state = run.final
    if run.model.network is not None:
        pts, cells, pdata, cdata = frame_fields(run.model, state)
        draw_frame(
            axes[0],
            pts,
            cells,
            pdata,
            cdata,
            [np.vstack([f.X, f.X[:1]]) if f.closed else f.X for f in state.fibers],
            title=f"t = {state.t:g}",
            fiber_names=[f.name for f in state.fibers],
        )
    else:
        for f in state.fibers:
            axes[0].plot(f.X[:, 0], f.X[:, 1], "-o", ms=2, color="tab:orange")
        axes[0].set_aspect("equal")
        axes[0].set_title(f"isolated fibers, t = {state.t:g}")
    _series_panel(axes[1], run.series)
    fig.suptitle(run.scene.name)
    fig.tight_layout()
    out = save_figure(fig, path)
    plt.close(fig)
    return out


def overview_from_folder(folder: Path) -> Path:
    """The same picture from an output folder alone (last VTU frame, series.csv, fibers.npz)."""
    import xml.etree.ElementTree as ET

    import meshio

    folder = Path(folder)
    if not (folder / "series.csv").exists():
        raise FileNotFoundError(f"'{folder}' is not a femfib output folder (no series.csv)")
    series = read_series(folder)
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.5))
    fields = fibers = None
    if (folder / "fields.pvd").exists():
        for ds in ET.parse(folder / "fields.pvd").getroot().iter("DataSet"):
            if ds.get("part") == "0":
                fields = ds.get("file")
            else:
                fibers = ds.get("file")
    fiber_xy = _fiber_polylines(folder / fibers) if fibers else []
    if fields:
        m = meshio.read(folder / fields)
        kind, conn, cdata = _linear_cells(m.cells[0].type, m.cells[0].data, dict(m.cell_data))
        draw_frame(
            axes[0], m.points, [(kind, conn)], m.point_data, cdata, fiber_xy, title=f"t = {series['time'][-1]:g}"
        )
    _series_panel(axes[1], series)
    fig.tight_layout()
    out = save_figure(fig, folder / "overview.png")
    plt.close(fig)
    return out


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
    t, pts, cells, pdata, cdata, fib = read_frame(folder, frame)
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(6.5, 5.5))
    if pts is not None:
        draw_frame(ax, pts, cells, pdata, cdata, fib, title=f"t = {t:g}", quiver_scale=quiver_scale)
    else:
        for X in fib:
            ax.plot(X[:, 0], X[:, 1], "-", color="tab:orange", lw=2.5)
        ax.set_aspect("equal")
        ax.set_title(f"t = {t:g}")
    draw_outline(ax, _scene_of(folder))
    fig.tight_layout()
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
    s = read_series(folder)
    plt = pyplot()
    fig, (a, b) = plt.subplots(1, 2, figsize=(11, 4.2))
    names = [k.split(":", 1)[1] for k in s if k.startswith("length:")]
    for n in names:
        a.plot(s["time"], s[f"length:{n}"], label=n)
    a.set_xlabel("time")
    a.set_ylabel("length L")
    a.set_title("fiber length")
    if (folder / "fibers.npz").exists():
        with np.load(folder / "fibers.npz") as z:
            for n in names:
                if n in z and f"{n}:time" in z:
                    X, t = z[n], z[f"{n}:time"]
                    b.plot(t, [np.abs(curvature(x)).max() if len(x) > 2 else np.nan for x in X], label=n)
    b.set_xlabel("time")
    b.set_ylabel("max |κ|")
    b.set_title("largest curvature")
    for ax in (a, b):
        ax.grid(alpha=0.3)
        if names:
            ax.legend(fontsize=7)
    fig.tight_layout()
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
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(dist, ux, label="u_x")
    ax.plot(dist, uy, label="u_y")
    ax.plot(dist, np.hypot(ux, uy), "k--", label="|u|")
    ax.axhline(0, color="0.6", lw=0.5)
    ax.set_xlabel(f"distance from ({start[0]:g}, {start[1]:g}) toward ({end[0]:g}, {end[1]:g})")
    ax.set_ylabel("network velocity")
    ax.set_title(f"t = {t:g}")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = save_figure(fig, Path(path) if path else folder / "plot_velocity_line.png")
    plt.close(fig)
    return out


def movie(folder: Path, path: Path | None = None, gif: bool = False, fps: int = 10, log=None) -> Path:
    """Every saved frame (myosin map, arrows, fibers, outline) as an MP4 (imageio-ffmpeg's encoder)
    or a GIF (when asked, or when no MP4 encoder works). Written to a temporary name, then renamed."""
    folder = Path(folder)
    fr = frames(folder)
    if not fr:
        raise FileNotFoundError(f"'{folder}' has no saved frames (fields.pvd): nothing to animate")
    scene = _scene_of(folder)
    plt = pyplot()
    images = []
    # one colour scale and arrow scale for the whole movie, from the last frame
    for i in range(len(fr)):
        t, pts, cells, pdata, cdata, fib = read_frame(folder, i)
        fig, ax = plt.subplots(figsize=(6.4, 5.2), dpi=100)
        if pts is not None:
            draw_frame(ax, pts, cells, pdata, cdata, fib, title=f"{scene.get('name', '')}  t = {t:g}")
        else:
            for X in fib:
                ax.plot(X[:, 0], X[:, 1], "-", color="tab:orange", lw=2.5)
            ax.set_aspect("equal")
            ax.set_title(f"t = {t:g}")
        draw_outline(ax, scene)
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
    import imageio.v2 as imageio

    tmp = target.with_name(f".{target.stem}.tmp.gif")
    imageio.mimsave(tmp, images, duration=1.0 / fps, loop=0)
    tmp.replace(target)
    return target


def compare_figure(fem_folder: Path, fd_folder: Path, path: Path) -> Path:
    """FEM and FD final frames side by side, their time series overlaid, and u_x along the mid-line."""
    import matplotlib.tri as mtri

    plt = pyplot()
    fig, axes = plt.subplots(2, 2, figsize=(12, 9.5))
    mids = {}
    for ax, (label, folder) in zip(axes[0], (("FEM", fem_folder), ("FD", fd_folder))):
        t, pts, cells, pdata, cdata, fib = read_frame(folder, -1)
        draw_frame(ax, pts, cells, pdata, cdata, fib, title=f"{label}, t = {t:g}")
        draw_outline(ax, _scene_of(folder))
        kind, conn = cells[0]
        tris = np.vstack([conn[:, [0, 1, 2]], conn[:, [0, 2, 3]]]) if kind == "quad" else conn
        tri = mtri.Triangulation(pts[:, 0], pts[:, 1], tris)
        y = 0.5 * (pts[:, 1].min() + pts[:, 1].max())
        x = np.linspace(pts[:, 0].min(), pts[:, 0].max(), 201)
        mids[label] = (
            x,
            np.ma.filled(mtri.LinearTriInterpolator(tri, pdata["velocity"][:, 0])(x, np.full_like(x, y)), np.nan),
            y,
        )
    ax = axes[1, 0]
    for label, folder, ls in (("FEM", fem_folder, "-"), ("FD", fd_folder, "--")):
        s = read_series(folder)
        for k, v in s.items():
            if k in ("max_speed", "max_bound_myosin") or k.startswith("length:"):
                ax.plot(s["time"], v, ls, label=f"{label} {k}")
    ax.set_xlabel("time")
    ax.legend(fontsize=7)
    ax.grid(alpha=0.3)
    ax = axes[1, 1]
    for label, ls in (("FEM", "-"), ("FD", "--")):
        x, ux, y = mids[label]
        ax.plot(x, ux, ls, label=f"{label} u_x at y = {y:g}")
    ax.set_xlabel("x")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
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
            ax.plot(
                t,
                yn,
                "--",
                color="C3",
                lw=1.5,
                label=f"naive isolated fit: τ = {nv['tau']:.3g}"
                + (f", apparent F_s/K_E = {nv['Fs_over_KE']:.3g}" if "Fs_over_KE" in nv else ""),
            )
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
