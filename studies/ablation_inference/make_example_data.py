"""The example data of ``femfib fit --help``: ``passive_recoil.csv`` made by ``passive_recoil.toml``.

The scene itself, at its own settings, with the true values K_E = 1.0 and F_s = 0.2, run to the
end; the piece ``fiber.0``'s length at 20 times after the cut (0.1 to 2.0), with Gaussian noise
of 1 % of its retraction (sd = 0.01 (L(0.1) − L(2.0)), seed 2026)::

    python -m studies.ablation_inference.make_example_data          # rewrite passive_recoil.csv

``femfib fit studies/ablation_inference/passive_recoil.toml studies/ablation_inference/passive_recoil.csv
--fit KE,Fs --out fit-out`` then fits the data from the scene's starting values (1.5, 0.1).
"""

from __future__ import annotations

import tomllib
from pathlib import Path

import numpy as np

import femfib
from femfib.tools.fit import model_series

HERE = Path(__file__).resolve().parent
SCENE = HERE / "passive_recoil.toml"
DATA = HERE / "passive_recoil.csv"
TRUTH = {"KE": 1.0, "Fs": 0.2}
TIMES = np.round(np.arange(1, 21) * 0.1, 10)  # after the cut
NOISE = 0.01
SEED = 2026


def make(noise: float = NOISE, seed: int = SEED) -> dict[str, np.ndarray]:
    """The example's columns: ``time`` (after the cut) and ``length:fiber.0``."""
    scene = tomllib.loads(SCENE.read_text())
    scene["fiber"][0].update(TRUTH)
    t_cut = scene["event"][0]["time"]
    run = femfib.simulate(scene, progress=False)
    L = model_series(run, ["length:fiber.0"], TIMES + t_cut)["length:fiber.0"]
    sd = noise * float(L[0] - L[-1])
    return {"time": TIMES, "length:fiber.0": L + np.random.default_rng(seed).normal(0.0, sd, len(L))}


def write(columns: dict[str, np.ndarray], path: Path = DATA) -> Path:
    lines = ["time,length:fiber.0"] + [f"{t:.10g},{v:.8f}" for t, v in zip(columns["time"], columns["length:fiber.0"])]
    path.write_text("\n".join(lines) + "\n")
    return path


if __name__ == "__main__":
    print(f"wrote {write(make())}")
