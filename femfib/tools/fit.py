"""Fitting scene parameters to a measured recoil: from an ablation experiment to fiber parameters,
corrected for the network and the cell's geometry.

The data are series ``y_j(t_i)`` (columns named like femfib's series: ``length:<piece>``, and the
node positions ``x:<fiber>:<node>``, ``y:<fiber>:<node>`` of tracked cut ends, which
:func:`model_series` computes from ``run.fibers``), with optional standard deviations
``sigma:<column>``. The estimate is weighted least squares in the fitted parameters θ,

    θ̂ = argmin Σ_ij r_ij²,   r_ij = (model_j(t_i; θ) − y_j(t_i)) / σ_j(t_i)

(σ = 1 without ``sigma:`` columns; then the noise variance is estimated as s² = Σ r²/(n − p)),
the model series interpolated linearly at the data times, solved by
:func:`scipy.optimize.least_squares` (trust-region reflective, bounds) with the Jacobian by forward
differences, its p + 1 forward runs (θ and θ + h_k e_k) evaluated in parallel on the sweep engine
(:func:`femfib.tools.sweep.run_points`). Covariance s² (JᵀJ)⁻¹ on the determined directions.

What the data determine: the singular values σ_k of the scaled Jacobian J_s = J diag(θ) (the
sensitivity to log θ) and its right singular vectors v_k. A combination Π θ_i^{v_ki} is
*determined* when σ_k ≥ RCOND σ_1 (above the forward-difference noise) and its relative standard
error s/σ_k is below 1; a parameter is determined when its loading on the undetermined directions
Σ_k∉det v_ki² is below LOADING. Intervals are refused for the others.

The naive fit beside it is the experimentalists' isolated Kelvin–Voigt analysis (the paper's
eq. (tauL) and studies/fig4_isolated_fiber): L(t) = L∞ + (L0 − L∞) e^{−t/τ} with

    τ = (ξ + F_s/v0)/K_E,   L∞ = L_rest (1 − F_s/K_E),

so that F_s/K_E = 1 − L∞/L_rest and (ξ + F_s/v0)/K_E = τ; with K_E (or F_s) taken as the network
fit's value, the other two follow.

What a fit assumes, and how it keeps its answer honest:

- The model is the scene: everything not fitted (network, geometry, the other fiber parameters,
  the cut) is taken as known, and the data's noise is independent between points (Gaussian, of
  the given ``sigma:`` or of one unknown size per fit).
- The forward model must be smooth in θ: the coupling's own error (up to ``solver.tol`` ‖X‖ per
  step) changes with every parameter step and would bias both the forward-difference Jacobian and
  the optimum. Forward runs are therefore solved to :func:`forward_tolerance`, a coupling
  tolerance chosen with the forward-difference step h: ``min(solver.tol, FORWARD_ACCURACY h² / n)``
  for n steps, so that the accumulated coupling error stays far below h² (the derivative's own
  truncation error).
- The answer must not depend on the step: at the optimum a second Jacobian is taken with steps 2h
  and the Gauss–Newton step it implies, δ₂ = −J₂⁺ r, is the estimate's numerical uncertainty. It is
  added to the statistical standard error (in quadrature) and, where it exceeds STEP_SHIFT of
  that error, a warning names the scene keys to tighten (``solver.tol``, ``time.dt`` or
  ``time.adaptive.tol``).
"""

from __future__ import annotations

import copy
import csv
import functools
import math
import time as _time
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from femfib.model import load_scene
from femfib.scene.checks import SceneError
from femfib.scene.toml import scene_to_dict
from femfib.tools.sweep import dask_client, model_for

__all__ = [
    "FitError",
    "Data",
    "Parameter",
    "FitResult",
    "fit",
    "read_data",
    "resolve_parameters",
    "model_series",
    "naive_fit",
    "naive_fit_problem",
    "RCOND",
    "LOADING",
    "forward_tolerance",
]


#: singular values below RCOND × the largest are taken as forward-difference noise
RCOND = 1e-3
#: a parameter whose squared loading on undetermined directions exceeds this is not determined
LOADING = 0.01
MIN_POINTS = 3
#: forward runs' coupling tolerance: FORWARD_ACCURACY h² / (number of steps), h the relative step
FORWARD_ACCURACY = 1e-3
#: the tightest coupling tolerance a forward run is given (round-off in the coupling's own test)
FORWARD_TOL_MIN = 1e-13
#: a second-step shift of the estimate above this fraction of its standard error is warned about
STEP_SHIFT = 0.2


class FitError(ValueError):
    """Data, parameters or bounds a fit cannot use; the message is one line naming the culprit."""


# ----------------------------------------------------------------------------- data


@dataclass(frozen=True)
class Data:
    """Measured series: times (from the first cut unless absolute) and columns; sigma per column
    (None: unweighted)."""

    time: np.ndarray
    columns: dict
    sigma: dict = field(default_factory=dict)
    source: str = "data"

    @property
    def n_values(self) -> int:
        return int(sum(len(v) for v in self.columns.values()))


def _where(src: str) -> str:
    return f"{src}: "


def read_data(source, where: str | None = None) -> Data:
    """DATA.csv (a path) or a dict {column: values}: a ``time`` column, series columns and optional
    ``sigma:<column>`` columns. Raises :class:`FitError` for NaN values, missing times, bad sigma."""
    if isinstance(source, Data):
        return source
    if isinstance(source, (str, Path)):
        path = Path(source)
        where = where or str(path)
        if not path.exists():
            raise FitError(f"data file '{path}' does not exist")
        try:
            with open(path, newline="") as fh:
                rows = list(csv.reader(fh))
        except (OSError, UnicodeDecodeError) as e:
            raise FitError(f"data file '{path}' cannot be read: {e}") from None
        rows = [r for r in rows if r and not r[0].lstrip().startswith("#")]
        if not rows:
            raise FitError(f"{_where(where)}empty file: expected a header with a 'time' column")
        head = [h.strip() for h in rows[0]]
        cols: dict[str, list] = {h: [] for h in head}
        for i, r in enumerate(rows[1:], start=2):
            if len(r) != len(head):
                raise FitError(f"{_where(where)}line {i}: {len(r)} values for {len(head)} columns")
            for h, v in zip(head, r):
                try:
                    cols[h].append(float(v) if v.strip() else math.nan)
                except ValueError:
                    raise FitError(f"{_where(where)}column '{h}', line {i}: '{v}' is not a number") from None
        raw = {h: np.array(v, float) for h, v in cols.items()}
    elif isinstance(source, Mapping):
        where = where or "data"
        raw = {str(k): np.asarray(v, float).ravel() for k, v in source.items()}
    else:
        raise FitError(f"data must be a CSV path or a dict of columns, got {type(source).__name__}")
    if "time" not in raw:
        raise FitError(f"{_where(where)}no 'time' column (columns: {', '.join(raw) or 'none'})")
    t = raw.pop("time")
    if len({len(v) for v in raw.values()} | {len(t)}) > 1:
        raise FitError(f"{_where(where)}columns of different lengths")
    if not np.all(np.isfinite(t)):
        i = int(np.flatnonzero(~np.isfinite(t))[0])
        raise FitError(f"{_where(where)}column 'time', row {i + 1}: NaN or infinite time")
    sigma = {k[len("sigma:") :]: v for k, v in raw.items() if k.startswith("sigma:")}
    columns = {k: v for k, v in raw.items() if not k.startswith("sigma:")}
    for k, v in columns.items():
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.flatnonzero(bad)[0])
            raise FitError(
                f"{_where(where)}column '{k}', row {i + 1} (time {t[i]:g}): NaN value"
                f"{' (and ' + str(int(bad.sum()) - 1) + ' more)' if bad.sum() > 1 else ''}; "
                "drop the row or fill it"
            )
    for k, s in sigma.items():
        if k not in columns:
            raise FitError(f"{_where(where)}column 'sigma:{k}': no column '{k}' to go with it")
        if not (np.all(np.isfinite(s)) and np.all(s > 0)):
            raise FitError(f"{_where(where)}column 'sigma:{k}': every value must be a positive number")
    return Data(time=t, columns=columns, sigma=sigma, source=where)


# ----------------------------------------------------------------------------- model series


def _node_column(name: str):
    """('x' | 'y', fiber, node) of a node-position column, else None."""
    parts = name.split(":")
    if len(parts) == 3 and parts[0] in ("x", "y"):
        try:
            return parts[0], parts[1], int(parts[2])
        except ValueError:
            return None
    return None


def available_columns(scene) -> list[str]:
    """The series a fit can use for this scene: series.csv's columns and x/y node columns."""
    from femfib.io.output import series_columns

    return list(series_columns(scene)) + ["x:<fiber>:<node>", "y:<fiber>:<node>"]


def _node_counts(scene) -> dict[str, int]:
    """Nodes of every fiber (and piece) a run of the scene can have."""
    counts = {f.name: f.n_points for f in scene.fibers}
    for ev in scene.events:
        if ev.ablate is not None and ev.ablate.fiber in counts:
            n, a, r = counts[ev.ablate.fiber], ev.ablate.after_node, ev.ablate.remove
            closed = next((f.closed for f in scene.fibers if f.name == ev.ablate.fiber), False)
            if closed:
                counts[f"{ev.ablate.fiber}.0"] = n - r
            else:
                counts[f"{ev.ablate.fiber}.0"], counts[f"{ev.ablate.fiber}.1"] = a + 1, n - a - 1 - r
    return counts


def check_columns(scene, data: Data) -> None:
    from femfib.io.output import series_columns

    known = set(series_columns(scene)) - {"time"}
    counts = _node_counts(scene)
    where = _where(data.source)
    matched = 0
    for k in data.columns:
        node = _node_column(k)
        if node is not None:
            _, fiber, i = node
            if fiber not in counts:
                raise FitError(
                    f"{where}column '{k}': no fiber or piece '{fiber}' in this scene "
                    f"(fibers and pieces: {', '.join(counts)})"
                )
            if not -counts[fiber] <= i < counts[fiber]:
                raise FitError(
                    f"{where}column '{k}': fiber '{fiber}' has nodes 0..{counts[fiber] - 1} "
                    "(negative indices count from the end)"
                )
            matched += 1
        elif k in known:
            matched += 1
        else:
            raise FitError(
                f"{where}column '{k}': no such series in this scene's run (series: "
                f"{', '.join(sorted(known))}, and x:<fiber>:<node>, y:<fiber>:<node>)"
            )
    if not matched:
        raise FitError(
            f"{where}no column to fit besides 'time': give one of "
            f"{', '.join(sorted(c for c in known if c.startswith('length:')))} or x:/y:<fiber>:<node>"
        )


def model_series(run, columns, times) -> dict[str, np.ndarray]:
    """The run's series at the given (absolute) times, linearly interpolated: series.csv columns from
    ``run.series``, node positions ``x:<fiber>:<node>``/``y:<fiber>:<node>`` from ``run.fibers``.
    NaN where the series does not exist (a piece before its cut) or outside the saved times."""
    out = {}
    s = run.series
    fibers, ftimes = run.fibers, run.fiber_times
    times = np.asarray(times, float)
    for c in columns:
        node = _node_column(c)
        if node is not None:
            axis, name, i = node
            if name not in fibers:
                out[c] = np.full(len(times), np.nan)
                continue
            tt, vv = ftimes[name], fibers[name][:, i, 0 if axis == "x" else 1]
        else:
            tt, vv = s["time"], s[c]
        keep = np.isfinite(vv)
        tt, vv = tt[keep], vv[keep]
        if len(tt) == 0:
            out[c] = np.full(len(times), np.nan)
            continue
        tol = 1e-9 * max(1.0, float(abs(tt[-1])))
        y = np.interp(times, tt, vv) if len(tt) > 1 else np.full(len(times), vv[0])
        y[(times < tt[0] - tol) | (times > tt[-1] + tol)] = np.nan
        out[c] = y
    return out


def forward_task(scene_dict, out, mesh, digest, *, columns, times):
    """What a worker runs for one parameter set: the run, then its series at the data times (the
    warnings it raised returned in the row, for the calling process to show once)."""
    import warnings

    from femfib.io.run import simulate
    from femfib.stepping.stepper import SimulationError
    from femfib.tools.sweep import captured_warnings

    t0 = _time.perf_counter()
    row: dict[str, Any] = {"status": "failed", "error": "", "digest": digest}
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            scene = load_scene(scene_dict)
            run = simulate(scene, out=None, progress=False, model=model_for(scene, mesh))
            row["values"] = model_series(run, columns, times)
            row["status"] = run.status
        except SimulationError as e:
            row["error"] = str(e)
        except Exception as e:  # a failed forward run is the optimiser's to handle, never a crash here
            row["error"] = f"{type(e).__name__}: {e}"
    if caught:
        row["warnings"] = captured_warnings(caught)
    row["wall_time"] = _time.perf_counter() - t0
    return row


# ----------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class Parameter:
    name: str  # as given on the command line
    keys: tuple[str, ...]  # the scene key paths it sets (all fibers sharing it)
    start: float
    lower: float
    upper: float


def _get_key(scene: dict, path: str):
    parts = path.split(".")
    node: Any = scene
    if parts[0] in ("fiber", "fibers"):
        fibers = scene.get("fiber", [])
        match = [f for f in fibers if f.get("name") == parts[1]]
        if len(parts) < 3 or not match:
            raise KeyError(path)
        node, parts = match[0], parts[2:]
    for p in parts:
        if not isinstance(node, Mapping) or p not in node:
            raise KeyError(path)
        node = node[p]
    return node


def _short_name_keys(base: dict, name: str) -> list[str]:
    keys = [f"fiber.{f['name']}.{name}" for f in base.get("fiber", []) if name in f]
    tables = [
        t
        for t in ("network", "myosin", "time", "solver", "domain")
        if isinstance(base.get(t), Mapping) and name in base[t]
    ]
    if keys and tables:
        raise FitError(
            f"fitted key '{name}': ambiguous (a fiber key and {', '.join(t + '.' + name for t in tables)}); "
            f"give the full path, e.g. fiber.{base['fiber'][0]['name']}.{name} or {tables[0]}.{name}"
        )
    if len(tables) > 1:
        raise FitError(
            f"fitted key '{name}': ambiguous ({', '.join(t + '.' + name for t in tables)}); give the full path"
        )
    if keys:
        return keys
    return [f"{tables[0]}.{name}"] if tables else []


def parse_bounds(text) -> dict[str, tuple[float, float]]:
    """'KE=0.01:10,xi=0:1' (or a list of such items, or a dict) → {name: (lo, hi)}; empty sides are ±inf."""
    if text is None:
        return {}
    if isinstance(text, Mapping):
        return {str(k): (float(v[0]), float(v[1])) for k, v in text.items()}
    items = [text] if isinstance(text, str) else list(text)
    out = {}
    for item in (i for t in items for i in str(t).split(",") if i.strip()):
        name, eq, rng = item.partition("=")
        lo, colon, hi = rng.partition(":")
        try:
            if not eq or not colon:
                raise ValueError
            out[name.strip()] = (float(lo) if lo.strip() else -math.inf, float(hi) if hi.strip() else math.inf)
        except ValueError:
            raise FitError(f"--bounds '{item}': expected NAME=LO:HI, e.g. KE=0.01:10") from None
    return out


def resolve_parameters(base: dict, names, bounds=None, start=None) -> list[Parameter]:
    """The fitted parameters: each name a scene key path (``fiber.left.KE``, ``network.mu``) or a short
    name (``KE``: every fiber's KE, the pieces inheriting it). The start is the scene's value (or
    `start[name]`); default bounds (0, ∞) for a positive start, (−∞, ∞) otherwise."""
    names = [n.strip() for n in (names.split(",") if isinstance(names, str) else names) if n.strip()]
    if not names:
        raise FitError("--fit: no parameter to fit; give e.g. --fit KE,xi,Fs")
    if len(set(names)) != len(names):
        raise FitError(f"--fit: a parameter is named twice ({', '.join(names)})")
    bounds = dict(bounds or {})
    start = dict(start or {})
    for b in list(bounds) + list(start):
        if b not in names:
            raise FitError(f"--bounds/start '{b}': not among the fitted parameters ({', '.join(names)})")
    out, seen = [], {}
    for name in names:
        keys = [name] if "." in name else _short_name_keys(base, name)
        if not keys:
            raise FitError(
                f"fitted key '{name}': no such key in the scene (a fiber key like KE, xi, Fs, or a "
                "key path like fiber.<name>.KE, network.mu)"
            )
        values = []
        for k in keys:
            try:
                v = _get_key(base, k)
            except KeyError:
                raise FitError(
                    f"fitted key '{name}': the scene has no key '{k}'"
                    + (
                        f" (fibers: {', '.join(f['name'] for f in base.get('fiber', []))})"
                        if k.startswith("fiber.")
                        else ""
                    )
                ) from None
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise FitError(f"fitted key '{name}': scene key '{k}' is {v!r}, not a number")
            values.append(float(v))
            if k in seen:
                raise FitError(f"fitted key '{name}': scene key '{k}' is fitted already as '{seen[k]}'")
            seen[k] = name
        x0 = float(start.get(name, values[0]))
        if len(set(values)) > 1 and name not in start:
            raise FitError(
                f"fitted key '{name}': the fibers sharing it start from different values "
                f"({', '.join(f'{k} = {v:g}' for k, v in zip(keys, values))}); fit them one by one"
            )
        lo, hi = bounds.get(name, (0.0, math.inf) if x0 > 0 else (-math.inf, math.inf))
        if not lo < hi:
            raise FitError(f"--bounds {name}: lower bound {lo:g} is not below upper bound {hi:g}")
        if not lo <= x0 <= hi:
            raise FitError(f"fitted key '{name}': start {x0:g} is outside its bounds [{lo:g}, {hi:g}]")
        if x0 == 0:
            raise FitError(
                f"fitted key '{name}': starts at 0; the fit steps relative to the start, give a "
                "non-zero starting value in the scene"
            )
        out.append(Parameter(name, tuple(keys), x0, lo, hi))
    return out


def _scene_with(base: dict, params: list[Parameter], x) -> dict:
    from femfib.tools.sweep import set_key

    d = copy.deepcopy(base)
    for p, v in zip(params, x):
        for k in p.keys:
            set_key(d, k, float(v))
    return d


# ----------------------------------------------------------------------------- the naive fit


def rest_length(scene, piece: str) -> float | None:
    """Rest length of a fiber or ablation piece of the scene (None when unknown)."""
    from femfib import fibers as fib

    states = {f.name: fib.initial_state(f) for f in scene.fibers}
    for ev in scene.events:
        if ev.ablate is not None and ev.ablate.fiber in states:
            for p in fib.ablate(states[ev.ablate.fiber], ev.ablate.after_node, ev.ablate.remove):
                states[p.name] = p
    s = states.get(piece)
    return float(s.rest_length) if s is not None else None


def naive_fit(t, L, rest: float | None, v0: float | None = None, anchor: dict | None = None) -> dict:
    """The isolated Kelvin–Voigt recoil fit L(t) = L∞ + (L0 − L∞) e^{−t/τ} and what it implies:
    F_s/K_E = 1 − L∞/L_rest, (ξ + F_s/v0)/K_E = τ; with `anchor` {"KE": value} (or {"Fs": value})
    the implied K_E, ξ, F_s."""
    from femfib.tools.analysis import exponential_fit

    t, L = np.asarray(t, float), np.asarray(L, float)
    out: dict[str, Any] = {}
    try:
        tau, L_inf, L0 = exponential_fit(t, L)
    except Exception as e:
        return {"error": f"no exponential fits the data ({type(e).__name__})"}
    out.update(tau=tau, L_inf=L_inf, L0=L0, t0=float(t[0]))
    problem = naive_fit_problem(t, L, out)
    if problem:
        out["problem"] = problem  # its τ and L∞ (and what they imply) are then not readings of the data
    if rest:
        r = 1.0 - L_inf / rest
        out.update(rest_length=rest, Fs_over_KE=r, xi_eff_over_KE=tau)
        if v0 and anchor:
            if "KE" in anchor:
                KE = anchor["KE"]
                Fs = r * KE
            elif "Fs" in anchor:
                Fs = anchor["Fs"]
                KE = Fs / r if r else math.nan
            else:
                return out
            out.update(KE=KE, Fs=Fs, xi=tau * KE - Fs / v0, anchored_on=next(iter(anchor)))
    return out


def naive_model(t, naive: dict) -> np.ndarray:
    t = np.asarray(t, float)
    return naive["L_inf"] + (naive["L0"] - naive["L_inf"]) * np.exp(-(t - naive["t0"]) / naive["tau"])


#: the naive fit reads the data only if they cover at least this many of its τ (1 − e^(−½): 39 % of
#: the decay seen; below, τ and L∞ are an extrapolation of a nearly straight line), and if its rms
#: residual is at most this fraction of the data's change
NAIVE_MIN_SPAN_OVER_TAU = 0.5
NAIVE_MAX_RESIDUAL = 0.1


def naive_fit_problem(t, L, naive: dict) -> str | None:
    """Why the exponential L∞ + (L0 − L∞) e^(−t/τ) does not describe the data, or None when it does:
    no decay within the data's span, an L∞ below zero, or a residual large beside the change."""
    t, L = np.asarray(t, float), np.asarray(L, float)
    ok = np.isfinite(t) & np.isfinite(L)
    t, L = t[ok], L[ok]
    span, change = float(t.max() - t.min()), float(np.ptp(L))
    out = []
    tau = naive["tau"]
    if not (np.isfinite(tau) and tau > 0) or span < NAIVE_MIN_SPAN_OVER_TAU * tau:
        ratio = tau / max(span, 1e-300)
        out.append(f"the data show no decay to a length (τ = {tau:.2g}, {ratio:.2g} times their span)")
    if naive["L_inf"] < 0:
        out.append(f"L∞ = {naive['L_inf']:.3g} is not a length")
    rms = float(np.sqrt(np.mean((naive_model(t, naive) - L) ** 2)))
    if rms > NAIVE_MAX_RESIDUAL * change:
        out.append(f"its rms residual {rms:.2g} is {rms / max(change, 1e-300):.0%} of the data's change")
    return "; ".join(out) or None


# ----------------------------------------------------------------------------- the fit


@dataclass
class FitResult:
    parameters: list  # Parameter
    value: np.ndarray
    stderr: np.ndarray  # NaN where not determined
    ci95: np.ndarray  # (p, 2), NaN where not determined
    determined: np.ndarray  # bool per parameter
    correlation: np.ndarray
    singular_values: np.ndarray  # of the scaled Jacobian (log-parameter sensitivities)
    combinations: list  # dicts: {exponents, name, relative_stderr, determined}
    residual_norm: float
    noise_sd: float  # s (estimated, or 1 when sigma was given)
    forward_runs: int
    wall_time: float
    data: Data
    t_offset: float  # absolute time of data time 0 (the first cut)
    best: dict  # column → model at the data times
    naive: dict  # column → naive_fit dict
    message: str = ""
    optimizer: dict = field(default_factory=dict)
    profile: dict = field(default_factory=dict)  # name → {ci95, values, chi2}
    #: the estimate's shift under a Gauss–Newton step with a Jacobian of steps 2h (its numerical
    #: uncertainty, included in stderr and ci95)
    step_shift: np.ndarray | None = None

    def as_dict(self) -> dict:
        pars = {}
        for i, p in enumerate(self.parameters):
            d = {
                "value": float(self.value[i]),
                "start": p.start,
                "keys": list(p.keys),
                "determined": bool(self.determined[i]),
            }
            if self.determined[i]:
                d["stderr"] = float(self.stderr[i])
                d["ci95"] = [float(self.ci95[i, 0]), float(self.ci95[i, 1])]
            if p.lower > -math.inf or p.upper < math.inf:
                d["bounds"] = [p.lower if p.lower > -math.inf else -1e308, p.upper if p.upper < math.inf else 1e308]
            if self.step_shift is not None and self.determined[i]:
                d["step_shift"] = float(self.step_shift[i])
            if p.name in self.profile:
                d["profile_ci95"] = [float(v) for v in self.profile[p.name]["ci95"]]
            pars[p.name] = d
        names = [p.name for p in self.parameters]
        out = {
            "parameters": pars,
            "correlation": {"names": names, "matrix": [[float(v) for v in r] for r in self.correlation]},
            "identifiability": {
                "singular_values": [float(v) for v in self.singular_values],
                "rcond": RCOND,
                "combinations": [{k: v for k, v in c.items()} for c in self.combinations],
            },
            "residual_norm": float(self.residual_norm),
            "noise_sd": float(self.noise_sd),
            "weighted": bool(self.data.sigma),
            "n_data": self.data.n_values,
            "forward_runs": int(self.forward_runs),
            "wall_time": float(self.wall_time),
            "time_offset": float(self.t_offset),
            "optimizer": self.optimizer,
        }
        if self.message:
            out["message"] = self.message
        if self.naive:
            out["naive"] = {
                k: {kk: (float(vv) if isinstance(vv, (int, float, np.floating)) else vv) for kk, vv in v.items()}
                for k, v in self.naive.items()
            }
        return out


def warning_kind(text: str) -> str:
    """A warning's text with its numbers masked: the forward runs of a fit differ only in their
    parameters, so a warning that recurs with other numbers (a cut's gap of 0.0541, of 0.0544) is
    shown once, as first raised."""
    import re

    return re.sub(r"[-+]?\d+(\.\d*)?([eE][-+]?\d+)?", "#", text)


class _Forward:
    """Forward runs through the sweep engine, cached by parameter vector, with a bar of runs."""

    def __init__(self, base, params, data, t_offset, client, progress, out=None):
        self.base, self.params, self.data = base, params, data
        self.columns = list(data.columns)
        self.times = data.time + t_offset
        self.client, self.out = client, out
        self.cache: dict[tuple, dict] = {}
        self.runs = 0
        import uuid

        # dask keys are the point names and scenes: two fits on one client must never share a key
        # (the same scene with other data times would return the other fit's series)
        self.tag = uuid.uuid4().hex[:10]
        self.warned: set[str] = set()  # the forward runs' warnings shown so far, by kind (warning_kind)
        self.bar = None
        self.task = functools.partial(forward_task, columns=self.columns, times=self.times)
        if progress is not False:
            import sys

            from tqdm import tqdm

            self.bar = tqdm(
                desc="femfib fit", unit="run", dynamic_ncols=True, disable=progress is None and not sys.stderr.isatty()
            )
        w = [np.asarray(data.sigma.get(c, np.ones(len(data.time))), float) for c in self.columns]
        self.weights = [1.0 / s for s in w]

    @staticmethod
    def _key(x):
        return tuple(float(f"{v:.15g}") for v in x)

    def evaluate(self, xs) -> list[dict]:
        from femfib.tools.sweep import Point, run_points

        todo = []
        for x in xs:
            k = self._key(x)
            if k not in self.cache and k not in [self._key(t) for t in todo]:
                todo.append(np.asarray(x, float))
        if todo:
            pts = []
            for x in todo:
                sc = _scene_with(self.base, self.params, x)
                sc["name"] = f"{self.base.get('name', 'scene')}-fit-{self.runs + len(pts):05d}"
                pts.append(Point(self.runs + len(pts), f"fit-{self.tag}-{self.runs + len(pts):05d}", {}, sc))

            def done(p, row):
                if self.bar is not None:
                    self.bar.update(1)
                    self.bar.set_postfix_str(row["status"])

            rows = run_points(
                pts,
                None,
                client=self.client,
                progress=False,
                task=self.task,
                on_result=done,
                warned=self.warned,
                warning_kind=warning_kind,
            )
            self.runs += len(pts)
            for x, row in zip(todo, rows):
                self.cache[self._key(x)] = row
        return [self.cache[self._key(x)] for x in xs]

    def residual_of(self, row) -> np.ndarray | None:
        if row.get("status") not in ("completed", "steady") or "values" not in row:
            return None
        r = np.concatenate([(row["values"][c] - self.data.columns[c]) * w for c, w in zip(self.columns, self.weights)])
        return r if np.all(np.isfinite(r)) else None

    def close(self):
        if self.bar is not None:
            self.bar.close()


def forward_tolerance(scene, rel_step: float) -> float:
    """The coupling tolerance of a fit's forward runs: the scene's ``solver.tol`` or tighter.

    The coupling's error per step is up to tol ‖X‖ (its test is on the relative change of Xⁿ⁺¹); over
    n steps it is at most n tol. A forward difference of relative step h divides that by h, and its
    truncation error is O(h): the tolerance FORWARD_ACCURACY h² / n keeps the noise a thousandth of
    the truncation. n is the run's length over its (first) step."""
    n = max(1.0, min(scene.time.end / scene.time.dt, 1e6))
    return float(min(scene.solver.tol, max(FORWARD_ACCURACY * rel_step**2 / n, FORWARD_TOL_MIN)))


def _steps(x, params, rel_step):
    h = []
    for v, p in zip(x, params):
        s = rel_step * max(abs(v), 1e-12)
        h.append(-s if v + s > p.upper else s)  # backward at an upper bound
    return np.array(h)


def _combination_name(v, names) -> str:
    k = int(np.argmax(np.abs(v)))
    e = v / v[k]
    terms = []
    for n, c in zip(names, e):
        if abs(c) < 0.05:
            continue
        terms.append(n if abs(c - 1) < 0.025 else f"{n}^{c:.2g}")
    return " · ".join(terms)


def _analyse(J, x, r, n, p, weighted, names):
    """stderr, determined flags, correlation, singular values and named combinations."""
    rss = float(r @ r)
    s2 = 1.0 if weighted else rss / max(n - p, 1)
    s = math.sqrt(s2)
    Js = J * x[None, :]
    U, S, Vt = np.linalg.svd(Js, full_matrices=False)
    smax = S[0] if len(S) and S[0] > 0 else 1.0
    combos, det_dirs = [], []
    for k in range(len(S)):
        rel = s / S[k] if S[k] > 0 else math.inf
        ok = bool(S[k] >= RCOND * smax and rel < 1.0)
        det_dirs.append(ok)
        combos.append(
            {
                "name": _combination_name(Vt[k], names),
                "exponents": [float(v / Vt[k][np.argmax(np.abs(Vt[k]))]) for v in Vt[k]],
                "singular_value": float(S[k]),
                "relative_stderr": float(rel),
                "determined": ok,
            }
        )
    det_dirs = np.array(det_dirs, bool)
    loading = (Vt[~det_dirs] ** 2).sum(axis=0) if (~det_dirs).any() else np.zeros(p)
    determined = loading < LOADING
    # covariance of log θ on the determined directions: s² V S⁻² Vᵀ
    Vd, Sd = Vt[det_dirs].T, S[det_dirs]
    cov_log = s2 * (Vd / Sd**2) @ Vd.T if det_dirs.any() else np.zeros((p, p))
    cov = cov_log * np.outer(x, x)
    sd = np.sqrt(np.maximum(np.diag(cov), 0))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, [1.0 if d else np.nan for d in determined])
    return sd, determined, corr, S, combos, s


def _second_step_shift(fw, x, r, params, rel_step, determined) -> np.ndarray:
    """|δ₂|: how far a Gauss–Newton step taken with a forward-difference Jacobian of steps 2h would
    move the estimate (p more forward runs). Zero for a smooth model at its optimum, up to O(h)
    times the residual; large when the forward model's noise, divided by h, dominates J."""
    p = len(params)
    h = 2.0 * _steps(x, params, rel_step)
    h = np.where(x + h > np.array([q.upper for q in params]), -np.abs(h), h)
    rows = fw.evaluate([x + h[k] * np.eye(p)[k] for k in range(p)])
    J2 = np.zeros((len(r), p))
    for k, row in enumerate(rows):
        rk = fw.residual_of(row)
        if rk is None:
            return np.full(p, np.inf)
        J2[:, k] = (rk - r) / h[k]
    cols = np.flatnonzero(determined)
    shift = np.zeros(p)
    if len(cols):
        delta, *_ = np.linalg.lstsq(J2[:, cols], -r, rcond=None)
        shift[cols] = np.abs(delta)
    return shift


def _step_warning(scene, names, shift, sd, determined) -> str:
    """A warning when the second-step shift exceeds STEP_SHIFT of a determined parameter's stderr."""
    bad = [k for k in range(len(names)) if determined[k] and shift[k] > STEP_SHIFT * sd[k]]
    if not bad:
        return ""
    keys = ["solver.tol"] + (["time.adaptive.tol"] if scene.time.adaptive is not None else ["time.dt"])
    what = ", ".join(f"{names[k]} by {shift[k]:.3g} ({shift[k] / sd[k]:.3g}× its stderr)" for k in bad)
    return (
        f"the estimate depends on the finite-difference step: a Jacobian of twice the step moves {what}; "
        f"its interval includes that shift, but the forward runs are not smooth enough in the parameters "
        f"— tighten {' and '.join(keys)} in the scene (or fit with a larger --step)"
    )


def _suggestion(names, determined, combos, data: Data) -> str:
    bad = [n for n, d in zip(names, determined) if not d]
    fixed = [c["name"] for c in combos if c["determined"]]
    pieces = [c for c in data.columns if c.startswith("length:")]
    other = ""
    if pieces:
        pc = pieces[0][len("length:") :]
        if pc.endswith(".0") or pc.endswith(".1"):
            twin = pc[:-1] + ("1" if pc.endswith(".0") else "0")
            if f"length:{twin}" not in data.columns:
                other = f" the other piece (length:{twin}) or the cut ends (x:{pc}:-1, y:{pc}:-1),"
    return (
        f"the data do not determine {', '.join(bad)} (they fix only "
        f"{'; '.join(fixed) if fixed else 'no combination'}): no interval is reported for "
        f"{'it' if len(bad) == 1 else 'them'}. Fix {'it' if len(bad) == 1 else 'one of them'} in the scene "
        f"(drop it from --fit), or add{other or ' more series (another piece, the cut ends),'} "
        "or the early-time recoil velocity (dense data just after the cut)"
    )


def fit(
    scene,
    data,
    params,
    *,
    bounds=None,
    start=None,
    absolute_time: bool = False,
    workers: int | None = 2,
    scheduler: str | None = None,
    client=None,
    progress: bool | None = None,
    rel_step: float = 5e-3,
    max_runs: int = 200,
    profile: bool = False,
    naive: bool = True,
    log=None,
    xtol: float = 1e-6,
) -> FitResult:
    """Fit scene parameters to measured series (see the module docstring).

    `scene`: path, dict or Scene holding everything known and the starting values; `data`: a DATA.csv
    path, a dict of columns or :class:`Data`; `params`: names ("KE,xi,Fs" or a list). `start`
    overrides starting values (warm starts), `bounds` {name: (lo, hi)} or "KE=0.01:10". Forward runs go
    through :func:`femfib.tools.sweep.run_points` on `client`, a scheduler address, or a LocalCluster of
    `workers`. Raises :class:`FitError` (one line) for unusable input.
    """
    from scipy.optimize import least_squares

    t_wall = _time.perf_counter()
    try:
        sc = load_scene(scene)
    except SceneError as e:
        raise FitError(f"scene: {e}") from None
    base = scene_to_dict(sc)
    base["solver"]["tol"] = forward_tolerance(sc, rel_step)
    data = read_data(data)
    check_columns(sc, data)
    cuts = [ev.time for ev in sc.events if ev.ablate is not None]
    t_offset = 0.0 if absolute_time else (min(cuts) if cuts else None)
    if t_offset is None:
        raise FitError(
            "the scene has no ablation event to measure the data times from; add an [[event]] "
            "with ablate, or give --absolute-time"
        )
    parameters = resolve_parameters(
        base, params, parse_bounds(bounds) if not isinstance(bounds, dict) else bounds, start
    )
    p = len(parameters)
    n_rows = len(data.time)
    if n_rows < MIN_POINTS or data.n_values < p + 2:
        raise FitError(
            f"{_where(data.source)}too few points: {n_rows} time(s) and {data.n_values} value(s) for "
            f"{p} parameter(s); a fit needs at least {MIN_POINTS} times and p + 2 = {p + 2} values"
        )
    ta = data.time + t_offset
    end = sc.time.end
    if ta.min() < -1e-12 or ta.max() > end * (1 + 1e-9):
        i = int(np.argmax((ta < -1e-12) | (ta > end * (1 + 1e-9))))
        raise FitError(
            f"{_where(data.source)}time {data.time[i]:g} (row {i + 1}) is outside the run: data times"
            f"{' from the cut at t = ' + format(t_offset, 'g') if t_offset else ''} must lie in "
            f"[{-t_offset:g}, {end - t_offset:g}] (time.end = {end:g}); lengthen time.end or check "
            "--absolute-time"
        )
    # the run need not go past the last datum
    tm = base["time"]
    save = tm.get("save_every") or tm["dt"]
    new_end = min(end, math.ceil(ta.max() / save - 1e-9) * save)
    if tm.get("adaptive") is None:
        new_end = min(end, math.ceil(new_end / tm["dt"] - 1e-9) * tm["dt"])
    tm["end"] = float(new_end)
    own = client is None
    cluster = None
    if own:
        from femfib.tools.sweep import SweepError

        try:
            client, cluster = dask_client(workers, scheduler)
        except (OSError, TimeoutError) as e:
            raise SweepError(
                f"cannot reach {'the dask scheduler at ' + scheduler if scheduler else 'a local dask cluster'}: {e}"
            ) from None
    fw = _Forward(base, parameters, data, t_offset, client, progress)
    x0 = np.array([q.start for q in parameters])
    lo = np.array([q.lower for q in parameters])
    hi = np.array([q.upper for q in parameters])
    penalty = [None]

    def batch(x):
        h = _steps(x, parameters, rel_step)
        xs = [x] + [x + h[k] * np.eye(p)[k] for k in range(p)]
        return fw.evaluate(xs), h

    def fun(x):
        rows, _ = batch(x)  # θ and its p forward neighbours together: the Jacobian comes free
        r = fw.residual_of(rows[0])
        if r is None:
            if penalty[0] is None:
                raise FitError(f"the forward run at the start failed: {rows[0].get('error') or rows[0].get('status')}")
            return penalty[0]
        if penalty[0] is None:
            penalty[0] = np.full_like(r, 10 * max(float(np.abs(r).max()), 1.0))
        return r

    def jac(x):
        rows, h = batch(x)
        r0 = fw.residual_of(rows[0])
        J = np.zeros((len(r0) if r0 is not None else len(penalty[0]), p))
        for k in range(p):
            rk = fw.residual_of(rows[k + 1])
            if r0 is not None and rk is not None:
                J[:, k] = (rk - r0) / h[k]
        return J

    try:
        res = least_squares(
            fun,
            x0,
            jac=jac,
            bounds=(lo, hi),
            x_scale=np.abs(x0),
            method="trf",
            max_nfev=max(5, max_runs // (p + 1)),
            xtol=xtol,
            ftol=1e-8,
            gtol=1e-8,
        )
        x = res.x
        r = fun(x)
        J = jac(x)
        names = [q.name for q in parameters]
        sd, determined, corr, S, combos, s = _analyse(J, x, r, data.n_values, p, bool(data.sigma), names)
        shift = _second_step_shift(fw, x, r, parameters, rel_step, determined)
        step_warning = _step_warning(sc, names, shift, sd, determined)
        sd = np.where(determined, np.hypot(sd, shift), sd)
        z = 1.959963984540054
        if not data.sigma and data.n_values - p > 0:
            from scipy.stats import t as student

            z = float(student.ppf(0.975, data.n_values - p))
        ci = np.column_stack([x - z * sd, x + z * sd])
        ci[~determined] = np.nan
        sd = np.where(determined, sd, np.nan)
        best_row = fw.evaluate([x])[0]
        best = best_row["values"]
        result = FitResult(
            parameters=parameters,
            value=x,
            stderr=sd,
            ci95=ci,
            determined=determined,
            correlation=corr,
            singular_values=S,
            combinations=combos,
            residual_norm=float(np.linalg.norm(r)),
            noise_sd=s,
            forward_runs=fw.runs,
            wall_time=0.0,
            data=data,
            t_offset=t_offset,
            best=best,
            naive={},
            optimizer={"status": int(res.status), "message": str(res.message), "evaluations": int(res.nfev)},
        )
        result.step_shift = shift
        if not determined.all():
            result.message = _suggestion(names, determined, combos, data)
            if log is not None:
                log(f"femfib fit: {result.message}")
        if step_warning:
            result.message = "; ".join(m for m in (result.message, step_warning) if m)
            if log is not None:
                log(f"femfib fit: warning: {step_warning}")
        if naive:
            result.naive = _naive_all(sc, data, parameters, x)
        if profile:
            result.profile = _profiles(fw, parameters, x, lo, hi, rel_step, data, s, sd, determined, log)
            result.forward_runs = fw.runs
    finally:
        fw.close()
        if own:
            client.close()
            if cluster is not None:
                cluster.close()
    result.wall_time = _time.perf_counter() - t_wall
    return result


def _naive_all(sc, data: Data, parameters, x) -> dict:
    out = {}
    values = {q.name.split(".")[-1]: v for q, v in zip(parameters, x)}
    for c, y in data.columns.items():
        if not c.startswith("length:"):
            continue
        piece = c[len("length:") :]
        parent = piece.rsplit(".", 1)[0] if piece.rsplit(".", 1)[-1] in ("0", "1") else piece
        f = next((f for f in sc.fibers if f.name == parent), None)
        anchor = None
        if f is not None:  # the isolated Kelvin–Voigt fit knows one K_E and v0: a fiber's mean over its segments
            anchor = {"KE": values.get("KE", float(np.mean(f.values("KE"))))}
        v0 = float(np.mean(f.values("v0"))) if f is not None else None
        out[c] = naive_fit(data.time, y, rest_length(sc, piece), v0, anchor)
    return out


def _profiles(fw: _Forward, parameters, x, lo, hi, rel_step, data, s, sd, determined, log) -> dict:
    """Profile-likelihood 95 % intervals: for each parameter held at values stepped away from the
    optimum, the others refitted (warm-started from the previous point); the interval ends where
    Δχ² = 3.84 s² (linear interpolation between the bracketing points)."""
    from scipy.optimize import least_squares

    p = len(parameters)
    r0 = fw.residual_of(fw.evaluate([x])[0])
    chi0 = float(r0 @ r0)
    thresh = 3.841458820694124 * s * s
    out = {}
    for i, q in enumerate(parameters):
        step = sd[i] if determined[i] and np.isfinite(sd[i]) and sd[i] > 0 else 0.1 * abs(x[i])
        ends = []
        pts = [(x[i], 0.0)]
        for sign in (-1.0, 1.0):
            xo = x.copy()
            prev_v, prev_d = x[i], 0.0
            edge = lo[i] if sign < 0 else hi[i]
            for k in range(1, 7):
                v = x[i] + sign * step * k
                if (sign < 0 and v <= lo[i]) or (sign > 0 and v >= hi[i]):
                    edge = lo[i] if sign < 0 else hi[i]
                    break
                others = [j for j in range(p) if j != i]

                def sub(y, v=v):
                    z = xo.copy()
                    z[i] = v
                    z[others] = y
                    rr = fw.residual_of(fw.evaluate([z])[0])
                    return rr if rr is not None else np.full_like(r0, 10 * max(float(np.abs(r0).max()), 1.0))

                def subjac(y, v=v):
                    z = xo.copy()
                    z[i] = v
                    z[others] = y
                    h = _steps(z, parameters, rel_step)
                    rows = fw.evaluate([z] + [z + h[j] * np.eye(p)[j] for j in others])
                    base = fw.residual_of(rows[0])
                    J = np.zeros((len(r0), len(others)))
                    for m, j in enumerate(others):
                        rj = fw.residual_of(rows[m + 1])
                        if base is not None and rj is not None:
                            J[:, m] = (rj - base) / h[j]
                    return J

                if others:
                    rs = least_squares(
                        sub,
                        xo[others],
                        jac=subjac,
                        bounds=(lo[others], hi[others]),
                        x_scale=np.abs(xo[others]),
                        max_nfev=15,
                    )
                    xo[others] = rs.x
                xo[i] = v
                rr = sub(xo[others])
                d = float(rr @ rr) - chi0
                pts.append((v, d))
                if d >= thresh:
                    edge = prev_v + (v - prev_v) * (thresh - prev_d) / max(d - prev_d, 1e-300)
                    break
                prev_v, prev_d = v, d
            else:
                edge = math.nan  # not reached within six steps: open
            ends.append(edge)
        pts.sort()
        out[q.name] = {"ci95": ends, "values": [a for a, _ in pts], "delta_chi2": [b for _, b in pts]}
        if log is not None:
            log(f"femfib fit: profile {q.name}: [{ends[0]:.6g}, {ends[1]:.6g}]")
    return out
