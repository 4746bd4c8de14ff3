"""A motile cell: a free disk that protrudes at its front while the contractile network pulls in its
rear. Its shape, its centroid's speed and the position of the myosin relative to the cell over time,
against the qualitative picture of keratocyte models (a steadily moving, crescent-like cell with
myosin at the rear).

The cell is a disk of radius 0.3 about the origin with ``domain.boundary = "free"`` and a
protrusion at its front, ``domain.protrusion = { speed = v_p, center = [0.3, 0], width = w }`` (an
outward normal speed v_p exp(−s²/w²) in the arc length s from the front point). The network is the
paper's (μ = 0.6, λ = 0.4, ζ = 1, α = β = 0.5623, d0 = 0.00178) with a myosin spot toward the rear
(Gaussian, width 0.1, amplitude 1, at (−0.15, 0), bound and free alike), no fibers, no pins.

Measured per saved frame: the area; the centroid (series) and its speed (centred differences); the
front (the outline's largest x) and the rear (where the outline crosses the line y = y_centroid
behind the centroid) and their speeds; the bound-myosin centroid relative to the cell's centroid
(x: along the motion; < 0: behind); the cell's length (extent in x) and width (extent in y); the
solidity (area / area of the convex hull: 1 for a convex cell, < 1 for a crescent) and the rear
indentation (the rear point's x minus the outline's smallest x: > 0 when the rear is concave, as a
crescent's); ∫(m + b) and the remeshes.

Measured (paper preset: mesh 0.035, dt 0.005, v_p = 0.2, w = 0.5, to t = 1.5;
output/paper/motile_cell.txt): the cell moves toward its front at a nearly steady speed (centroid
0.121 → 0.127; front 0.191 → 0.197, the protrusion less the network's inward flow) with its myosin
behind (the bound-myosin centroid 0.146 → 0.274 behind the cell's: the myosin stays where it was
while the cell moves on, at the rear edge, gathering into a peak, max m 0.98 → 5.7), and its rear
turns concave from t ≈ 0.6 (indentation 0.065 at t = 1.5, solidity 0.992). What the keratocyte
picture has and this does not: a steady shape (the rear speeds up, 0.070 → 0.163, but has not caught
the front: the area grows 0.282 → 0.472), the wide crescent (width/length 1.00 → 0.95, a keratocyte's
is 2–3; nothing here — no membrane tension, no protrusion graded by the network — widens the front
or makes lateral wings), a steady myosin band (it collapses into a point, the contractile
instability at d0 = 0.00178, and the rear's notch is the outline drawn into that point). Longer runs
pinch the notch into a cusp: with a uniform myosin background added (0.2, d0 = 0.01, v_p = 0.15,
w = 0.4) its sides pass through each other by t = 1.3 and the run stops there. ∫(m + b) drifts by
5e-15 through 2 remeshes.

    OMP_NUM_THREADS=1 python -m studies.free_boundary.motile_cell --preset paper   # or coarse

Results (``motile_cell.txt``, ``motile_cell.csv``, ``motile_cell.png``) go to
studies/free_boundary/output/<preset>.
"""

from __future__ import annotations

import time

import numpy as np

import femfib
from studies.common import preset_study_main, write_csv

PRESETS = {
    "coarse": dict(mesh_size=0.06, dt=0.01, t_end=1.5, save_every=0.1, speed=0.2, width=0.5),
    "paper": dict(mesh_size=0.035, dt=0.005, t_end=1.5, save_every=0.05, speed=0.2, width=0.5),
}
SPOT = {"gaussian": {"center": [-0.15, 0.0], "width": 0.1, "amplitude": 1.0}}


def scene(p: dict) -> dict:
    """The motile cell as a femfib scene."""
    return {
        "name": "motile-disk",
        "domain": {
            "shape": "disk",
            "center": [0.0, 0.0],
            "radius": 0.3,
            "boundary": "free",
            "protrusion": {"speed": p["speed"], "center": [0.3, 0.0], "width": p["width"]},
        },
        "network": {"mu": 0.6, "lam": 0.4, "zeta": 1.0},
        "myosin": {"alpha": 0.5623, "beta": 0.5623, "d0": 0.00178, "bound": [SPOT], "free": [SPOT]},
        "time": {"dt": p["dt"], "end": p["t_end"], "save_every": p["save_every"]},
        "solver": {"method": "fem", "mesh_size": p["mesh_size"]},
    }


def _rear(xy: np.ndarray, c: np.ndarray) -> float:
    """x where the outline crosses y = c_y behind the centroid (the smallest such crossing's largest x)."""
    a, b = xy, np.roll(xy, -1, axis=0)
    ya, yb = a[:, 1] - c[1], b[:, 1] - c[1]
    cross = (ya * yb <= 0) & (ya != yb)
    s = ya[cross] / (ya[cross] - yb[cross])
    x = a[cross, 0] + s * (b[cross, 0] - a[cross, 0])
    x = x[x < c[0]]
    return float(x.max()) if len(x) else np.nan


def _hull_area(xy: np.ndarray) -> float:
    from scipy.spatial import ConvexHull

    return float(ConvexHull(xy).volume)


def measure(run) -> list[dict]:
    s, t = run.series, run.times
    rows = []
    for k, st in enumerate(run.states):
        xy = run.outline(k)
        c = np.array([s["centroid_x"][k], s["centroid_y"][k]])
        model = run.model.at(st.mesh)
        tr, mesh = model.transport, model.grid
        mc = tr.cell_values(st.m)
        cc = mesh.p[:, mesh.t].mean(axis=1)  # the cells' centroids (2, n)
        w = mc * tr.areas
        myo = (cc * w).sum(axis=1) / w.sum()
        rear = _rear(xy, c)
        rows.append(
            {
                "t": float(t[k]),
                "area": float(s["area"][k]),
                "centroid_x": float(c[0]),
                "centroid_y": float(c[1]),
                "front_x": float(xy[:, 0].max()),
                "rear_x": rear,
                "myosin_dx": float(myo[0] - c[0]),
                "myosin_dy": float(myo[1] - c[1]),
                "length": float(np.ptp(xy[:, 0])),
                "width": float(np.ptp(xy[:, 1])),
                "solidity": float(s["area"][k] / _hull_area(xy)),
                "rear_indentation": float(rear - xy[:, 0].min()),
                "max_m": float(s["max_bound_myosin"][k]),
                "total_myosin": float(s["total_myosin"][k]),
            }
        )
    tt = np.array([r["t"] for r in rows])
    for key, name in (("centroid_x", "speed"), ("front_x", "front_speed"), ("rear_x", "rear_speed")):
        v = np.gradient([r[key] for r in rows], tt)
        for r, x in zip(rows, v):
            r[name] = float(x)
    return rows


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    t0 = time.perf_counter()
    sc = femfib.load_scene(scene(p))
    model = femfib.build_model(sc)
    r = femfib.simulate(sc, model=model, progress=False)
    rows = measure(r)
    total = np.array([w["total_myosin"] for w in rows])
    return {
        "preset": preset,
        "p": p,
        "rows": rows,
        "run": r,
        "status": r.status,
        "remeshes": int(model.motion.remeshes),
        "drift": float(np.abs(total - total[0]).max() / total[0]),
        "wall": time.perf_counter() - t0,
    }


def summary(res: dict) -> str:
    p, rows = res["p"], res["rows"]
    lines = [
        f"motile cell ({res['preset']}): disk R = 0.3, mesh {p['mesh_size']:g}, dt {p['dt']:g}, protrusion "
        f"{p['speed']:g} (width {p['width']:g}) at the front, myosin spot at (−0.15, 0)",
        f"{res['status']}, {res['remeshes']} remeshes, ∫(m + b) drift {res['drift']:.1e}, wall {res['wall']:.1f} s",
        "",
        "(x: along the motion; speeds by centred differences; m_dx: the bound-myosin centroid minus the cell's;",
        " solidity: area / convex hull; indent: rear point minus the outline's smallest x, > 0: concave rear)",
        f"{'t':>5} {'area':>6} {'c_x':>7} {'speed':>6} {'front v':>7} {'rear v':>7} {'m_dx':>7} {'length':>6} "
        f"{'width':>6} {'w/l':>5} {'solid':>6} {'indent':>7} {'max m':>6}",
    ]
    step = max(1, round(0.1 / (rows[1]["t"] - rows[0]["t"]))) if len(rows) > 1 else 1
    for r in rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else []):
        lines.append(
            f"{r['t']:>5.2f} {r['area']:>6.4f} {r['centroid_x']:>7.4f} {r['speed']:>6.3f} {r['front_speed']:>7.3f} "
            f"{r['rear_speed']:>7.3f} {r['myosin_dx']:>7.4f} {r['length']:>6.3f} {r['width']:>6.3f} "
            f"{r['width'] / r['length']:>5.2f} {r['solidity']:>6.4f} {r['rear_indentation']:>7.4f} {r['max_m']:>6.3f}"
        )
    return "\n".join(lines)


def write(res: dict, out) -> None:
    write_csv(out / "motile_cell.csv", res["rows"])
    (out / "motile_cell.txt").write_text(summary(res) + "\n")
    figure(res, out / "motile_cell.png")


def figure(res: dict, path) -> None:
    from femfib.io.fields import frame_fields
    from femfib.tools.plots import draw_frame, pyplot

    plt = pyplot()
    run_, rows = res["run"], res["rows"]
    fig, ax = plt.subplots(1, 3, figsize=(16, 4.8), layout="constrained")
    n = len(run_.times)
    cmap = plt.get_cmap("viridis")
    for k in range(0, n, max(1, n // 10)):
        xy = run_.outline(k)
        ax[0].plot(*np.vstack([xy, xy[:1]]).T, "-", color=cmap(k / max(n - 1, 1)), lw=1)
        r = rows[k]
        ax[0].plot(r["centroid_x"], r["centroid_y"], "k+", ms=6)
        ax[0].plot(r["centroid_x"] + r["myosin_dx"], r["centroid_y"] + r["myosin_dy"], "o", color="tab:red", ms=3)
    sm = plt.cm.ScalarMappable(cmap=cmap, norm=plt.Normalize(0, run_.times[-1]))
    fig.colorbar(sm, ax=ax[0], label="t")
    ax[0].set(aspect="equal", title="outlines; + cell centroid, • myosin centroid")
    st = run_.final
    pts, cells, pdata, cdata = frame_fields(run_.model, st)
    draw_frame(ax[1], pts, cells, pdata, cdata, title=f"bound myosin and flow at t = {st.t:.2f}")
    ax[1].set_aspect("equal")
    t = [r["t"] for r in rows]
    ax[2].plot(t, [r["speed"] for r in rows], "-", label="centroid speed")
    ax[2].plot(t, [r["front_speed"] for r in rows], "--", label="front speed")
    ax[2].plot(t, [r["rear_speed"] for r in rows], ":", label="rear speed")
    ax[2].plot(t, [r["myosin_dx"] for r in rows], "-", color="tab:red", label="myosin x − cell x")
    ax[2].plot(t, [r["rear_indentation"] for r in rows], "-", color="tab:purple", label="rear indentation")
    ax[2].axhline(0, color="k", lw=0.5)
    ax[2].set(xlabel="t", title="speeds and the myosin's position")
    ax[2].legend(fontsize=8)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None) -> dict:
    return preset_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
