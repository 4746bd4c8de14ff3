"""The flagship study (Figs 7/8/S4) at its coarse preset: it runs end to end and shows the paper's
physics that survive a 24² grid — the cut pieces shorten, the fibers keep the network from the
edges (inward midline flow next to the left and right fibers before the cut) — and the adaptive
step gives the same coarse run as the fixed one."""

from __future__ import annotations

import dataclasses
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from studies.fig7_fig8_peripheral_fibers import fig7_fig8_peripheral_fibers as flag  # noqa: E402


def test_flagship_coarse_preset_runs_and_pieces_retract(tmp_path):
    res = flag.run("coarse", out=tmp_path)["femfib-fd"]
    assert res["myosin_start"]["status"] in ("completed", "steady")
    act = res["active"]
    assert act["piece_length_at_end"] < act["piece_rest_length"]
    assert act["midline_u_near_left_max"] > 0 > act["midline_u_near_right_min"]  # inward flow at both sides
    for case in ("passive_one_fiber", "passive_four_fibers"):
        assert res[case]["length_at_end"] < res[case]["rest_length"]
    assert (tmp_path / "summary.csv").exists()


def test_flagship_coarse_adaptive_matches_fixed_step():
    p = dataclasses.replace(flag.PRESETS["coarse"], adaptive=1e-5, dt=1e-3, t_cut=0.5, end=2.0, myosin_cap=0.5)
    q = dataclasses.replace(p, adaptive=None, dt=5e-4)
    out = {
        key: flag.femfib.simulate(
            flag._fiber_scene(
                preset, "fd", key, flag.peripheral_fibers(preset.n_points), None, preset.t_cut, preset.end
            )
        )
        for key, preset in (("adaptive", p), ("fixed", q))
    }
    a, f = out["adaptive"].series, out["fixed"].series
    for col in ("length:bottom", "length:left.0", "length:left.1"):
        assert abs(a[col][-1] - f[col][-1]) < 2e-3 * f[col][-1], col
    assert out["adaptive"].final.step < out["fixed"].final.step / 2
