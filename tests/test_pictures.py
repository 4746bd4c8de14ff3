"""The pictures' rules, on made-up data (no run): colour limits robust to one element with the true
maximum on the bar, series that coincide drawn interleaved and labelled, a fiber lying in a 3D
section's plane drawn as a line, one colour per fiber for one's own plots."""

import numpy as np
import pytest

matplotlib = pytest.importorskip("matplotlib")
matplotlib.use("Agg")

from femfib.tools.plots import colour_limits, draw_frame, fiber_colours, pyplot  # noqa: E402
from femfib.tools.plots.series import draw_lines  # noqa: E402


def square_mesh(n=20):
    """The unit square in 2 n² triangles: points (k, 3), triangles, and each triangle's centroid."""
    g = np.linspace(0, 1, n + 1)
    X, Y = np.meshgrid(g, g, indexing="ij")
    pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
    idx = np.arange(X.size).reshape(X.shape)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()
    tris = np.vstack([np.column_stack([a, b, c]), np.column_stack([a, c, d])])
    return pts, tris, pts[tris, :2].mean(axis=1)


def test_one_elements_peak_does_not_set_the_scale_and_the_bar_says_the_maximum():
    pts, tris, mid = square_mesh()
    m = 0.3 * np.exp(-((mid - 0.5) ** 2).sum(axis=1) / 0.1)  # a 0.3 background field
    m[17] = 12.0  # one element's peak
    lim = colour_limits(m, np.full(len(m), 1.0 / len(m)))
    assert lim.hi <= 0.3 + 1e-12 and lim.max == 12.0 and lim.clipped
    plt = pyplot()
    fig, ax = plt.subplots()
    out = draw_frame(ax, pts, [("triangle", tris)], {}, {"bound_myosin": [m]})
    assert out["limits"].hi == lim.hi and out["mappable"].get_clim()[1] == lim.hi
    fig.canvas.draw()
    (bar,) = ax.child_axes  # the colour bar: an inset beside the map
    labels = [t.get_text() for t in bar.get_yticklabels()]
    assert labels[-1] == f"≥ {lim.hi:.3g}\nmax 12"
    plt.close(fig)
    # a peak several cells resolve keeps its top; a field without a peak is not clipped
    m[[17, 18, 19, 20]] = 12.0
    assert colour_limits(m).hi == 12.0 and not colour_limits(m).clipped
    assert not colour_limits(np.linspace(0, 1, 100)).clipped
    near = np.r_[np.linspace(0, 1, 1000), 1.05]  # a peak 5 % above the range: drawn to it, not clipped
    assert colour_limits(near).hi == 1.05 and not colour_limits(near).clipped
    # area-weighted: the same values in large cells are not a detail to set aside
    w = np.ones(len(m))
    w[[17, 18, 19, 20]] = 100.0
    assert colour_limits(m, w).hi == 12.0


def test_series_that_coincide_are_one_interleaved_line_and_the_legend_says_so():
    t = np.linspace(0, 1, 50)
    L = 0.6 + 0.05 * np.exp(-t)
    curves = [{"label": n, "y": L, "colour": c} for n, c in zip(("bottom", "right", "top", "left"), "rgby")]
    curves.append({"label": "other", "y": 0.5 + 0.1 * t, "colour": "k"})
    cut = L.copy()
    cut[30:] = np.nan  # a fiber up to its cut, equal to the others until then
    curves.append({"label": "cut", "y": cut, "colour": "m"})
    plt = pyplot()
    fig, ax = plt.subplots()
    draw_lines(ax, t, curves)
    texts = [x.get_text() for x in ax.get_legend().get_texts()]
    assert texts == ["bottom = right = top = left = cut", "other"]
    styles = [ln.get_linestyle() for ln in ax.get_lines() if len(ln.get_xdata())]
    assert styles.count("-") == 2 and styles.count("--") == 4  # a solid base, four dashed over it; other
    plt.close(fig)
    # close, not equal: "≈"; apart: two entries
    fig, ax = plt.subplots()
    draw_lines(ax, t, [{"label": "a", "y": L, "colour": "r"}, {"label": "b", "y": L + 1e-5, "colour": "g"}])
    assert [x.get_text() for x in ax.get_legend().get_texts()] == ["a ≈ b"]
    plt.close(fig)
    fig, ax = plt.subplots()
    draw_lines(ax, t, [{"label": "a", "y": L, "colour": "r"}, {"label": "b", "y": L + 0.01, "colour": "g"}])
    assert [x.get_text() for x in ax.get_legend().get_texts()] == ["a", "b"]
    plt.close(fig)


def test_a_fiber_lying_in_a_vertical_section_is_its_projection_and_a_crossing_one_a_dot():
    import skfem

    from femfib.tools.plots import sections_3d

    mesh = skfem.MeshTet.init_tensor(np.linspace(0, 1, 4), np.linspace(0, 1, 4), np.linspace(0, 0.2, 3))
    p = mesh.p.T
    fr = {
        "t": 0.0,
        "points": p,
        "cells": [("tetra", mesh.t.T)],
        "point_data": {"velocity": np.zeros((len(p), 3))},
        "cell_data": {"bound_myosin": [np.ones(mesh.t.shape[1])]},
        # one along x at y = 0.5 (and nearly so: 0.003 off in y), one crossing y = 0.5
        "fibers": [
            np.column_stack([np.linspace(0.2, 0.8, 7), 0.5 + 0.003 * np.sin(np.arange(7)), np.full(7, 0.05)]),
            np.array([[0.7, 0.3, 0.05], [0.7, 0.7, 0.05]]),
        ],
        "names": ["along", "across"],
    }
    _, (vertical, where, _) = sections_3d(fr)
    shapes = {n: np.asarray(X).shape for X, n in zip(vertical["fibers"], vertical["names"])}
    assert shapes == {"along": (7, 2), "across": (1, 2)}, shapes
    assert "y = 0.5" in where


def test_ones_own_plots_get_the_fibers_colours():
    from types import SimpleNamespace

    from femfib.tools.plots import FIBER_COLOURS

    run = SimpleNamespace(
        scene=SimpleNamespace(fibers=[SimpleNamespace(name=n) for n in ("bottom", "left")]),
        fibers={"bottom": None, "left": None, "left.0": None, "left.1": None},
    )
    c = fiber_colours(run)
    left = FIBER_COLOURS[1]
    assert c == {"bottom": FIBER_COLOURS[0], "left": left, "left.0": left, "left.1": left}
    assert fiber_colours(["a", "b", "b.0"]) == {"a": FIBER_COLOURS[0], "b": FIBER_COLOURS[1], "b.0": FIBER_COLOURS[1]}
