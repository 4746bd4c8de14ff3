"""Numbers the studies read off a run: fitted time scales, power laws, spot widths.

Pure numerics (NumPy/SciPy); no plotting.
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import curve_fit

__all__ = ["power_law_exponent", "exponential_fit", "full_width_half_max", "relative_change"]


def power_law_exponent(x, y) -> float:
    """Slope p of log y against log x (y ∝ x^p), least squares."""
    x, y = np.asarray(x, float), np.asarray(y, float)
    return float(np.polyfit(np.log(x), np.log(y), 1)[0])


def exponential_fit(t, y, t_start: float | None = None):
    """Fit y(t) = y_inf + (y_0 − y_inf) exp(−(t − t_0)/τ) for t ≥ t_start (MATLAB's `fit` with 'exp' analogue).

    Returns (τ, y_inf, y_0) with t_0 the first fitted time.
    """
    t, y = np.asarray(t, float), np.asarray(y, float)
    keep = np.isfinite(y) & (t >= (t[0] if t_start is None else t_start))
    t, y = t[keep], y[keep]
    t0 = t[0]
    s = t - t0
    y0, yinf = y[0], y[-1]
    # initial guess of τ from where the curve has covered 1 − 1/e of its change
    target = yinf + (y0 - yinf) / np.e
    idx = np.argmin(np.abs(y - target))
    tau0 = max(s[idx], (s[-1] - s[0]) / 50 if len(s) > 1 else 1.0, 1e-12)

    def model(s, tau, a, b):
        return a + (b - a) * np.exp(-s / tau)

    popt, _ = curve_fit(model, s, y, p0=(tau0, yinf, y0), maxfev=20000)
    return float(popt[0]), float(popt[1]), float(popt[2])


def full_width_half_max(x, profile) -> float:
    """Width of the region where a sampled 1D profile is above half its maximum (linear interpolation)."""
    x, f = np.asarray(x, float), np.asarray(profile, float)
    k = int(np.argmax(f))
    half = 0.5 * f[k]
    left = k
    while left > 0 and f[left - 1] > half:
        left -= 1
    right = k
    while right < len(f) - 1 and f[right + 1] > half:
        right += 1
    xl = x[0] if left == 0 else np.interp(half, [f[left - 1], f[left]], [x[left - 1], x[left]])
    xr = x[-1] if right == len(f) - 1 else np.interp(half, [f[right + 1], f[right]], [x[right + 1], x[right]])
    return float(xr - xl)


def relative_change(new, old) -> float:
    """max |new − old| / max |new|: the paper's steady-state measure."""
    new, old = np.asarray(new), np.asarray(old)
    return float(np.abs(new - old).max() / max(np.abs(new).max(), 1e-300))
