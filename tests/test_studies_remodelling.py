"""The remodelling studies' coarse presets: the adhered fiber's recoil profile against its resting
closed form, and the peripheral fibers' cut piece under turnover and reinforcement."""

from __future__ import annotations

import pytest

from studies.adhered_ablation import adhered_ablation as adhered
from studies.peripheral_remodelling import peripheral_remodelling as peripheral


def test_adhered_ablation_coarse_recoil_is_the_resting_chain_and_the_front_stops_where_it_should(tmp_path):
    res = adhered.run("coarse", out=tmp_path)["femfib-fd"]
    rows = {s["case"]: s for s in res["summary"]}
    assert all(s["status"] == "completed" for s in rows.values())
    stiff = rows["along, k = 1, cut at 0.5"]
    # the recoil 8 after the cut is the resting chain's (the network has let go), and the decay
    # length that of the semi-infinite chain, ℓ = Δq/ln(1/r)
    assert stiff["end_recoil"] == pytest.approx(stiff["end_recoil_at_rest"], rel=0.02)
    assert stiff["profile_max_error_over_end_recoil"] < 0.02
    assert stiff["decay_length"] == pytest.approx(stiff["decay_length_semi_infinite"], rel=0.02)
    soft = rows["along, k = 0.1, cut at 0.5"]
    assert soft["end_recoil"] == pytest.approx(soft["end_recoil_at_rest"], rel=0.02)
    assert soft["decay_length"] > 2.5 * stiff["decay_length"]  # softer bonds: the recoil reaches further
    ends = rows["ends only, cut at 0.5"]
    assert ends["end_recoil"] == pytest.approx(ends["end_recoil_at_rest"], rel=0.02)
    peel = next(s for c, s in rows.items() if "rupture" in c)
    assert peel["bonds_before_cut"] == adhered.PRESETS["coarse"].n_points  # its ends held until the cut
    assert peel["bonds_left"] == peel["bonds_left_quasi_static"] < peel["bonds_before_cut"] - 4
    for name in ("summary.csv", "profiles.csv", "profiles.png"):
        assert (tmp_path / name).stat().st_size > 0


def test_peripheral_remodelling_coarse_moves_the_apparent_stall_ratio(tmp_path):
    res = peripheral.run("coarse", out=tmp_path)["femfib-fd"]
    rows = {s["model"]: s for s in res["summary"]}
    assert res["start"] == "passive network" and all(s["status"] == "completed" for s in rows.values())
    kv = rows["kelvin-voigt"]
    assert kv["apparent_Fs_over_KE"] == pytest.approx(0.2, abs=0.02) and kv["factor_at_cut"] == 1.0
    # turnover: the piece keeps shortening, so the fitted L∞ falls and F_s/K_E seems larger
    assert rows["maxwell"]["apparent_Fs_over_KE"] > kv["apparent_Fs_over_KE"] + 0.03
    # a reinforced stall force doubled by the cut: F_s/K_E seems larger; a reinforced cross-section
    # keeps F_s/K_E but stiffens the fiber against the network: a faster recoil
    stall, section = rows["reinforced stall force"], rows["reinforced cross-section"]
    assert stall["factor_at_cut"] == pytest.approx(2.0, rel=0.01)
    assert stall["apparent_Fs_over_KE"] > kv["apparent_Fs_over_KE"] + 0.05
    assert section["tau_L"] < 0.7 * kv["tau_L"]
    assert abs(section["apparent_Fs_over_KE"] - 0.2) < 0.03
    for name in ("summary.csv", "recoil.csv", "recoil.png"):
        assert (tmp_path / name).stat().st_size > 0


@pytest.mark.slow
def test_peripheral_remodelling_fits_what_a_recoil_tells_apart(tmp_path):
    """(About 10 minutes on the shared machine.) With 1 % noise on the coarse recoil: the
    Kelvin–Voigt fit of a reinforced stall force's recoil is rejected (χ²/dof well above its own
    model's), while those of a turnover's and a reinforced cross-section's are not — yet they
    misread K_E (a turnover read as a softer fiber, a doubled cross-section as a doubled K_E)."""
    res = peripheral.run("coarse-fit", out=tmp_path)["femfib-fd"]
    fits = {(f["data"], f["fitted_with"]): f for f in res["fits"]}
    assert fits[("kelvin-voigt", "kelvin-voigt")]["chi2_per_dof"] < 2
    stall = fits[("reinforced stall force", "kelvin-voigt")]
    assert stall["chi2_per_dof"] > 2 * fits[("reinforced stall force", "reinforced stall force")]["chi2_per_dof"]
    for data in ("maxwell", "reinforced cross-section"):
        kv = fits[(data, "kelvin-voigt")]
        assert kv["chi2_per_dof"] < 2 and abs(kv["KE"] / 0.25 - 1) > 0.15
    assert (tmp_path / "fits.csv").stat().st_size > 0
