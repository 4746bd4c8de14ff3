"""Fig S1: the Fig 2 sweep with the spot at (0.25, 0.25), near the lower-left corner.

Same equations and measures as Fig 2 (see ``studies.fig2_spot_flow``). The paper's point: the
max gradient (at the spot) still falls like μ^−0.9, the max speed only like μ^−0.75, because the
no-stress boundary lets the thin strip of network between the spot and the near boundary
(0 < x < 0.25 along y = 0.25) flow faster than the network on the far side. Reported here as
the max |u| on each side of the spot along y = 0.25, per μ.

    python -m studies.figS1_corner_spot.figS1_corner_spot --preset paper
"""

from __future__ import annotations

import numpy as np

from studies.common import fd_study_main, paper_numbers, write_csv
from studies.fig2_spot_flow.fig2_spot_flow import PRESETS, mu_sweep, plot_mu_sweep, profile_rows, sweep_rows

CENTER = (0.25, 0.25)


def side_speeds(res: dict) -> tuple[np.ndarray, np.ndarray]:
    """Max |u(x, y0)| on the boundary side (x < x0) and on the far side (x > x0), per μ."""
    x, x0 = res["profile_x"], res["center"][0]
    near, far = x < x0, x > x0
    return np.abs(res["profile_u"][:, near]).max(axis=1), np.abs(res["profile_u"][:, far]).max(axis=1)


def run(preset: str = "coarse") -> dict:
    p = PRESETS[preset]
    res = mu_sweep(CENTER, p["grid"], p["n_mu"])
    res["near_side_speed"], res["far_side_speed"] = side_speeds(res)
    res["faster_toward_boundary"] = bool(np.all(res["near_side_speed"] > res["far_side_speed"]))
    return {"paper": paper_numbers(__file__), "femfib-fd": res}


def write(results: dict, out):
    res, paper = results["femfib-fd"], results["paper"]
    rows = sweep_rows(res)
    for r, near, far in zip(rows, res["near_side_speed"], res["far_side_speed"]):
        r.update(max_speed_x_below_0_25=float(near), max_speed_x_above_0_25=float(far))
    write_csv(out / "sweep.csv", rows)
    write_csv(out / "profiles.csv", profile_rows(res))
    plot_mu_sweep(res, paper, "Fig S1: spot at (0.25, 0.25)", out / "figS1_corner_spot.png", "u(x, y = 0.25)")


def summary(results: dict) -> str:
    res, paper = results["femfib-fd"], results["paper"]
    ratio = res["near_side_speed"] / res["far_side_speed"]
    return (
        f"Fig S1 ({res['grid']}²): speed exponent {res['speed_exponent']:+.3f} (paper ≈ {paper['speed_exponent']:+.2f}), "
        f"gradient exponent {res['gradient_exponent']:+.3f} (paper ≈ {paper['gradient_exponent']:+.2f}); "
        f"max |u| along y = 0.25, x < 0.25 over x > 0.25: {ratio.min():.2f}–{ratio.max():.2f} "
        f"(μ = {res['mu'][0]:.3g}: {res['near_side_speed'][0]:.3f} vs {res['far_side_speed'][0]:.3f}); "
        f"faster toward the boundary for every μ: {res['faster_toward_boundary']}; the line's flow converges at "
        f"x = {res['stagnation_x'].min():.4f}–{res['stagnation_x'].max():.4f} (spot at x0 = 0.25"
        + (
            "; right of it: the network at the spot moves away from the near boundary)"
            if res["stagnation_x"].min() > 0.25
            else ")"
        )
    )


def main(argv=None):
    return fd_study_main(__file__, __doc__, PRESETS, run, write, summary, argv)


if __name__ == "__main__":
    main()
