"""The free-outline studies at their coarse presets: the pinned cell's edges stay arcs between the pins
and straighten toward Laplace's law as their tension grows, the ablated edge stops being one; the
motile cell moves toward its front at a steady speed with its myosin behind; ∫(m + b) conserved
through the moves and remeshes; the myosin stays out of the collapse (the compression at its peak
below α) in the pinned cell."""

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


def test_the_study_s_pinned_cell_is_the_built_in_one():
    import tomllib

    import femfib

    sc = pinned_cell.scene(pinned_cell.PRESETS["paper"], pinned_cell.MAIN["gamma"], pinned_cell.MAIN["Fs"], cut=False)
    built_in = tomllib.loads(femfib.builtin_scenes()["pinned-cell"].read_text())
    for table in ("domain", "network", "myosin", "solver", "fiber"):
        assert sc[table] == built_in[table], table


def test_pinned_cell_edges_are_arcs_that_straighten_with_tension_and_the_cut_one_is_not():
    res = pinned_cell.run("coarse")
    main, p = res["main"], res["p"]
    assert main["status"] == "completed" and main["drift"] < 1e-10
    assert main["max_compression"] < pinned_cell.myosin()["alpha"]  # out of the collapse
    rows = main["rows"]
    at = {(round(w["t"], 6), w["edge"]): w for w in rows}
    pre = max(w["t"] for w in rows if w["t"] < p["t_cut"] - 1e-9)
    end = max(w["t"] for w in rows)
    R_pre = [at[(round(pre, 6), e)]["R"] for e in pinned_cell.EDGES]
    for e in pinned_cell.EDGES:
        # the default cell's arcs: chord 0.9, sagitta 0.08, R = (0.45² + 0.08²)/0.16
        assert abs(at[(0.0, e)]["R"] - (0.45**2 + 0.08**2) / 0.16) < 5e-3
        w = at[(round(pre, 6), e)]
        assert w["fit_rms"] < 2e-3 and w["kappa"] > 0 and w["T"] > 0 and w["sigma"] > 0  # an inward arc
        assert w["R"] > at[(0.0, e)]["R"] and w["R"] < w["laplace_R"]  # straightening toward Laplace's
    assert np.ptp(R_pre) < 0.01 * np.mean(R_pre)  # the four edges alike
    stiffer = next(q for q in res["points"] if q["gamma"] > pinned_cell.MAIN["gamma"])
    assert stiffer["R"] > res["points"][0]["R"]  # more tension, straighter edges
    cut = at[(round(end, 6), "left")]
    others = max(at[(round(end, 6), e)]["fit_rms"] for e in ("bottom", "right", "top"))
    assert cut["T"] == 0 and cut["fit_rms"] > 2 * others  # the cut edge is no longer an arc


def test_motile_cell_moves_at_a_steady_speed_with_its_myosin_behind():
    res = motile_cell.run("coarse")
    main = res["main"]
    rows = main["rows"]
    assert main["status"] == "completed" and main["drift"] < 1e-10
    x = np.array([r["centroid_x"] for r in rows])
    assert np.all(np.diff(x) > 0) and x[-1] > 0.1  # toward the front (+x)
    assert all(r["myosin_dx"] < 0 for r in rows[1:])  # the myosin behind the centroid
    late = res["late"][0]
    assert late["speed_spread"] < 0.02 * late["speed"] and 0.9 < late["width_over_length"] < 1.1


def test_the_how_to_s_motile_cell_is_the_study_s():
    """docs/howto/free-outline.md's motile-cell scene is the one the study ran (its quoted numbers are
    that scene's), and it loads."""
    import re
    import tomllib
    from pathlib import Path

    import femfib

    text = (Path(__file__).resolve().parents[1] / "docs" / "howto" / "free-outline.md").read_text()
    blocks = re.findall(r"```toml\n(.*?)```", text, flags=re.S)
    motile = tomllib.loads(next(b for b in blocks if 'name = "motile-disk"' in b))
    femfib.load_scene(motile)
    study = motile_cell.scene(motile_cell.PRESETS["paper"])
    for table in ("domain", "network", "myosin", "time", "solver"):
        assert motile[table] == study[table], table
