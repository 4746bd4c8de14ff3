"""The free-outline studies (issue 25, part 4 b, c) at their coarse presets: the pinned cell's edges
curve inward between the pins and the ablated edge more; the motile cell moves toward its front
with its myosin behind; ∫(m + b) conserved through the moves and remeshes."""

from __future__ import annotations

import numpy as np

from studies.free_boundary import motile_cell, pinned_cell


def test_fit_circle_recovers_an_arc_and_a_line():
    th = np.linspace(0.3, 1.1, 15)
    xy = np.column_stack([0.2 + 1.7 * np.cos(th), -0.4 + 1.7 * np.sin(th)])
    c, R = pinned_cell.fit_circle(xy)
    assert abs(R - 1.7) < 1e-10 and np.allclose(c, [0.2, -0.4], atol=1e-10)
    line = np.column_stack([np.linspace(0, 1, 9), np.full(9, 0.3)])
    assert pinned_cell.fit_circle(line)[1] == np.inf


def test_pinned_cell_edges_curve_inward_and_the_cut_edge_more():
    res = pinned_cell.run("coarse", sweep=False)
    main, p = res["main"], res["p"]
    assert main["status"] == "completed" and main["drift"] < 1e-10
    rows = main["rows"]
    at = {(round(w["t"], 6), w["edge"]): w for w in rows}
    t0 = 0.0
    pre = max(w["t"] for w in rows if w["t"] < p["t_cut"] - 1e-9)
    end = max(w["t"] for w in rows)
    for e in pinned_cell.EDGES:
        # the default cell's arcs: chord 0.9, sagitta 0.08, R = (0.45² + 0.08²)/0.16
        assert abs(at[(t0, e)]["R"] - (0.45**2 + 0.08**2) / 0.16) < 5e-3
        w = at[(round(pre, 6), e)]
        assert np.isfinite(w["R"]) and w["kappa"] > 0 and w["sagitta"] > 0.08  # inward, more than at t = 0
        assert w["T"] > 0 and w["sigma"] > 0
    grow = {e: at[(round(end, 6), e)]["sagitta"] - at[(round(pre, 6), e)]["sagitta"] for e in pinned_cell.EDGES}
    assert grow["left"] > 0 and grow["left"] > 2 * abs(grow["right"])  # the cut edge moves in


def test_motile_cell_moves_toward_its_front_with_its_myosin_behind():
    res = motile_cell.run("coarse")
    rows = res["rows"]
    assert res["status"] == "completed" and res["drift"] < 1e-10
    x = np.array([r["centroid_x"] for r in rows])
    assert np.all(np.diff(x) > 0) and x[-1] > 0.1  # toward the front (+x)
    assert all(r["myosin_dx"] < -0.1 for r in rows)  # the myosin behind the centroid
    assert rows[-1]["rear_indentation"] > 0.01 and rows[-1]["solidity"] < 1  # a concave rear
