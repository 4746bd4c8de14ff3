"""Do femfib fit's 95 % intervals cover the truth? The passive recoil (FD 16², K_E = 1, F_s = 0.2,
its own default tolerances, fixed dt) generates both pieces' lengths at 20 times after the cut;
each seed adds Gaussian noise of 1 % of each length (given to the fit as ``sigma:`` columns) and fits
K_E and F_s from 50 % off. Printed: per seed the estimates, their intervals and whether each covers
the truth; then the coverage count (a 95 % interval should cover in about 19 of 20, and in at
least 17 with probability 0.98). ``--three`` fits ξ as well, noise-free (recovered to 1e-3 where the
data determine it).

    OMP_NUM_THREADS=1 python -m studies.ablation_inference.coverage [--seeds 20] [--noise 0.01] [--three]
"""

from __future__ import annotations

import argparse
import time
import tomllib
from pathlib import Path

import numpy as np

import femfib
from femfib.tools.fit import fit, model_series
from femfib.tools.sweep import dask_client

SCENE = Path(__file__).resolve().parent / "passive_recoil.toml"  # the `femfib fit --help` example
TRUTH = {"KE": 1.0, "Fs": 0.2, "xi": 0.035}
COLUMNS = ["length:fiber.0", "length:fiber.1"]


def recoil_data(fixed_dt: bool = True):
    """(scene dict, noise-free data at 20 times after the cut (t = 0.5))."""
    d = tomllib.loads(SCENE.read_text())  # the fit example's scene, started off: set to the truth
    d["fiber"][0].update(TRUTH)
    if fixed_dt:
        d["time"].pop("adaptive", None)
    run = femfib.simulate(d, progress=False)
    t = np.round(np.arange(1, 21) * 0.1, 10)
    return d, {"time": t, **model_series(run, COLUMNS, t + 0.5)}


def started_off(d: dict, names) -> dict:
    start = {**d, "fiber": [dict(f) for f in d["fiber"]]}
    start["fiber"][0].update({n: (1.5 if i % 2 == 0 else 0.5) * TRUTH[n] for i, n in enumerate(names)})
    return start


def coverage(seeds: int = 20, noise: float = 0.01, client=None, log=print) -> list[dict]:
    """One row per seed: values, 95 % intervals and whether each covers the truth."""
    d, clean = recoil_data()
    names = ["KE", "Fs"]
    rows = []
    for seed in range(seeds):
        rng = np.random.default_rng(seed)
        data = {"time": clean["time"]}
        for c in COLUMNS:
            sd = noise * np.abs(clean[c])
            data[c] = clean[c] + sd * rng.standard_normal(len(sd))
            data[f"sigma:{c}"] = sd
        t0 = time.perf_counter()
        res = fit(started_off(d, names), data, ",".join(names), client=client, progress=False)
        row = {"seed": seed, "wall": time.perf_counter() - t0, "runs": res.forward_runs}
        for i, n in enumerate(names):
            lo, hi = res.ci95[i]
            row[n] = (float(res.value[i]), float(lo), float(hi), bool(lo <= TRUTH[n] <= hi))
        rows.append(row)
        if log:
            log(
                f"seed {seed:2d}: "
                + "  ".join(
                    f"{n} {row[n][0]:.4f} [{row[n][1]:.4f}, {row[n][2]:.4f}] {'covers' if row[n][3] else 'MISSES'}"
                    for n in names
                )
                + f"  ({row['runs']} runs, {row['wall']:.0f} s)",
                flush=True,
            )
    return rows


def three_parameters(client=None) -> dict:
    """K_E, F_s and ξ from noise-free data, each started off (±50 %)."""
    d, data = recoil_data()
    names = ["KE", "Fs", "xi"]
    res = fit(started_off(d, names), data, ",".join(names), client=client, progress=False)
    return {
        "value": dict(zip(names, map(float, res.value))),
        "determined": dict(zip(names, map(bool, res.determined))),
        "stderr": dict(zip(names, map(float, res.stderr))),
        "message": res.message,
        "runs": res.forward_runs,
    }


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=20)
    ap.add_argument("--noise", type=float, default=0.01)
    ap.add_argument("--three", action="store_true")
    args = ap.parse_args(argv)
    client, cluster = dask_client(2, None)
    try:
        if args.three:
            r = three_parameters(client)
            print(r)
            for n, v in r["value"].items():
                print(f"{n}: {v:.6g} (truth {TRUTH[n]}, relative error {abs(v / TRUTH[n] - 1):.1e})")
            return
        rows = coverage(args.seeds, args.noise, client)
        for n in ("KE", "Fs"):
            print(f"{n}: the 95 % interval covers the truth in {sum(r[n][3] for r in rows)} of {len(rows)} seeds")
    finally:
        client.close()
        cluster.close()


if __name__ == "__main__":
    main()
