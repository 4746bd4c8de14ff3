"""The fiber-in-network studies (Fig 5 / S3, Fig 6): each coarse preset runs and gives the paper's physics.

Coarse grids (32², 24 nodes, T = 0.5) change the time scales by tens of percent from 100², so
the assertions are on signs and orderings the paper states, with margins read off the coarse runs.
"""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # `studies` is a top-level package beside `femfib`, not installed
    sys.path.insert(0, str(ROOT))

from studies.fig5_fiber_in_network import fig5_fiber_in_network as fig5  # noqa: E402
from studies.fig6_bending_in_network import fig6_bending_in_network as fig6  # noqa: E402


@pytest.fixture(scope="module")
def fig5_coarse():
    return fig5.run("coarse")["femfib-fd"]


@pytest.fixture(scope="module")
def fig6_coarse():
    return fig6.run("coarse")["femfib-fd"]


def test_fig5_fiber_shortens_and_tau_falls_with_KE(fig5_coarse):
    for pos in ("edge", "centre"):
        res = fig5_coarse[pos]
        for r in res["runs"]:
            assert r["status"] == "completed", r["message"]
            assert r["L_final"] < fig5.L0 - 0.05, (pos, r["KE"], r["mu"])  # coarse: L(0.5) ≤ 0.66
        rows = res["by_KE"][0.6]
        taus = [r["tau_L"] for r in rows]
        assert all(a > b for a, b in zip(taus, taus[1:])), taus
        assert -1.2 < res["slope_tau_vs_KE"][0.6] < -0.6  # measured −0.89 (edge), −0.87 (centre)
        rows = res["by_mu"][1.0]
        assert rows[0]["tau_L"] < rows[-1]["tau_L"]  # more viscous network, slower contraction


def test_fig5_flow_toward_interior_at_edge_outward_at_centre(fig5_coarse):
    e, c = fig5_coarse["edge"]["flow"], fig5_coarse["centre"]["flow"]
    assert e["above"] > 0 and e["below"] > 0  # both sides flow up, into the domain (measured +0.07)
    assert c["above"] > 0 > c["below"]  # away from the fiber on both sides (measured ±0.01)
    assert fig5_coarse["centre"]["chord_deviation_T"][1.0] < 1e-6  # centre fiber stays straight
    assert fig5_coarse["edge"]["chord_deviation_T"][1.0] > 0.01  # edge fiber bends (measured 0.024)


def test_fig6_tau_C_falls_with_KB_and_implicit_run_is_finite(fig6_coarse):
    assert fig6_coarse["all_finite"]
    rows = fig6_coarse["by_KB"][0.1897]
    assert rows[0]["tau_C"] > rows[-1]["tau_C"]
    assert -1.3 < fig6_coarse["slope_tau_vs_KB"][0.1897] < -0.6
    for r in fig6_coarse["runs"]:
        assert r["C_max_end"] < 0.5 * r["C_max_0"]  # the fiber straightens
        assert r["length_change"] < 0.01  # nearly inextensible (K_E = 100)


def test_fig6_implicit_forces_match_explicit_small_dt(fig6_coarse):
    ts = fig6_coarse["time_stepping"]
    assert ts["runs"]["implicit"]["finite"] and ts["runs"]["explicit_small_dt"]["finite"]
    assert ts["tau_C_rel_diff"] < 0.05
