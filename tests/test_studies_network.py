"""The network-only studies (Fig 2, S1, S2, 3b): each coarse preset runs and gives the paper's physics.

Bands are wide enough for the 32² coarse grid (its exponents are within 0.01 of 128², measured)
and narrow enough to catch a wrong sign, a wrong boundary condition or a broken sweep.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # `studies` is a top-level package beside `femfib`, not installed
    sys.path.insert(0, str(ROOT))

from studies.fig2_spot_flow import fig2_spot_flow  # noqa: E402
from studies.fig3b_steady_myosin import fig3b_steady_myosin  # noqa: E402
from studies.figS1_corner_spot import figS1_corner_spot  # noqa: E402
from studies.figS2_lambda_sweep import figS2_lambda_sweep  # noqa: E402


def test_fig2_centered_spot_exponents_and_centripetal_flow():
    res = fig2_spot_flow.run("coarse")
    fd, paper = res["femfib-fd"], res["paper"]
    assert abs(fd["speed_exponent"] - paper["speed_exponent"]) < 0.05  # measured −0.878 at 32²
    assert abs(fd["gradient_exponent"] - paper["gradient_exponent"]) < 0.05  # measured −0.908
    assert fd["centripetal"]


def test_fig2_main_writes_csv_and_png(tmp_path):
    fig2_spot_flow.main(["--preset", "coarse", "--out", str(tmp_path)])
    for name in ("sweep.csv", "profiles.csv", "fig2_spot_flow.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_figS1_corner_spot_slower_speed_decay_and_boundary_side_faster():
    res = figS1_corner_spot.run("coarse")
    fd, paper = res["femfib-fd"], res["paper"]
    assert abs(fd["speed_exponent"] - paper["speed_exponent"]) < 0.05  # measured −0.751
    assert abs(fd["gradient_exponent"] - paper["gradient_exponent"]) < 0.05  # measured −0.892
    assert fd["faster_toward_boundary"]
    assert fd["speed_exponent"] > fig2_spot_flow.run("coarse")["femfib-fd"]["speed_exponent"] + 0.08


def test_figS2_lambda_slows_flow_without_a_clean_power_law():
    for mu, fd in figS2_lambda_sweep.run("coarse")["femfib-fd"].items():
        assert fd["slower_as_lambda_grows"], mu
        slopes = fd["max_speed_local_slopes"]
        assert slopes.max() - slopes.min() > 0.3, (mu, slopes)  # measured spread ≈ 0.5


def test_fig3b_smaller_diffusion_keeps_the_more_peaked_bound_myosin():
    cases = {c["d0"]: c for c in fig3b_steady_myosin.run("coarse")["femfib-fd"]}
    small, large = cases[0.00178], cases[0.00562]
    for c in (small, large):
        assert c["status"] in ("steady", "cap"), c["message"]
        assert np.isfinite(c["bound_amplitude"]) and np.isfinite(c["free_amplitude"])
        assert 0 < c["bound_half_width"] <= 1.0
    assert small["bound_amplitude"] > 1.2 * large["bound_amplitude"]  # measured 2.79 vs 1.81 at t = 3
    assert small["free_amplitude"] > large["free_amplitude"]


@pytest.mark.slow
def test_fig2_and_S1_paper_grid_exponents():
    fd2 = fig2_spot_flow.run("paper")["femfib-fd"]
    fd1 = figS1_corner_spot.run("paper")["femfib-fd"]
    assert abs(fd2["speed_exponent"] + 0.9) < 0.05 and abs(fd2["gradient_exponent"] + 0.9) < 0.05
    assert abs(fd1["speed_exponent"] + 0.75) < 0.05 and abs(fd1["gradient_exponent"] + 0.9) < 0.05
