"""Checks a scene beyond what `load_scene` refuses, without computing anything expensive.

:func:`validate` returns :class:`Finding` s (errors and warnings, each naming the scene key): the
scene errors `load_scene` raises, plus fibers outside the domain or of zero length, fiber nodes
closer than round-off, a grid or mesh whose estimated memory exceeds the machine's (estimate
shown), a time step larger than the run, and step counts above 10⁸ (with an estimated wall time).
Nothing is meshed or factored: sizes come from formulas calibrated on this code (see
:func:`memory_estimate`), so validating a scene takes milliseconds.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from typing import Any

import numpy as np

from femfib import fibers as fib
from femfib.coupling.choice import RHO_FPI
from femfib.coupling.spectral import mobility_times, spectral_radius
from femfib.fibers import FiberSet
from femfib.fibers.slip import node_slip
from femfib.geometry.curves import domain_points, inside_polygon
from femfib.model import build_model, load_scene
from femfib.scene.checks import SceneError
from femfib.scene.data import Scene

__all__ = ["Finding", "validate", "memory_estimate", "machine_memory", "MAX_STEPS"]

MAX_STEPS = 10**8
# calibrated on this machine (build_model + a few steps, peak RSS): FD ≈ 200 n log2 n bytes,
# FEM P2 ≈ 350 n log2 n bytes for n velocity dofs; FD step ≈ 2e-7 s per dof at 64²–128²
_FD_BYTES, _FEM_BYTES, _SECONDS_PER_DOF = 200.0, 350.0, 2e-7


@dataclass(frozen=True)
class Finding:
    level: str  # "error", "warning" or "note"
    key: str
    message: str

    def __str__(self):
        return f"{self.level}: scene key '{self.key}': {self.message}" if self.key else f"{self.level}: {self.message}"


def machine_memory() -> int:
    """Total physical memory in bytes (0 when unknown)."""
    try:
        return int(os.sysconf("SC_PHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
    except (ValueError, OSError, AttributeError):
        return 0


def _gib(n: float) -> str:
    return f"{n / 2**30:.3g} GiB" if n >= 2**28 else f"{n / 2**20:.3g} MiB"


def _domain_area_and_box(scene: Scene):
    d = scene.domain
    if d.shape == "rectangle":
        return d.size[0] * d.size[1], (d.origin[0], d.origin[1], d.origin[0] + d.size[0], d.origin[1] + d.size[1])
    if d.shape == "disk":
        r = d.radius
        return math.pi * r * r, (d.center[0] - r, d.center[1] - r, d.center[0] + r, d.center[1] + r)
    if d.shape == "ellipse":
        a = max(d.semi_axes)
        return math.pi * d.semi_axes[0] * d.semi_axes[1], (
            d.center[0] - a,
            d.center[1] - a,
            d.center[0] + a,
            d.center[1] + a,
        )
    pts = _polygon(scene)
    if pts is None:
        return None, None
    area = 0.5 * abs(float(np.sum(pts[:, 0] * np.roll(pts[:, 1], -1) - np.roll(pts[:, 0], -1) * pts[:, 1])))
    return area, (pts[:, 0].min(), pts[:, 1].min(), pts[:, 0].max(), pts[:, 1].max())


def _polygon(scene: Scene):
    """The polygon/outline points (checked by the mesh module's own rules), or None for other shapes."""
    if scene.domain.shape not in ("polygon", "outline"):
        return None

    pts, _ = domain_points(scene.domain)
    return pts


def _contains(scene: Scene, X: np.ndarray) -> np.ndarray | None:
    """Which points lie in the domain (boundary included, to round-off); None if the shape is unknown here."""
    d = scene.domain
    if d.shape == "rectangle":
        (x0, y0), (w, h) = d.origin, d.size
        tol = 1e-12 * max(w, h)
        return (X[:, 0] >= x0 - tol) & (X[:, 0] <= x0 + w + tol) & (X[:, 1] >= y0 - tol) & (X[:, 1] <= y0 + h + tol)
    if d.shape == "disk":
        return np.hypot(X[:, 0] - d.center[0], X[:, 1] - d.center[1]) <= d.radius * (1 + 1e-12)
    if d.shape == "ellipse":
        c, s = math.cos(d.angle), math.sin(d.angle)
        dx, dy = X[:, 0] - d.center[0], X[:, 1] - d.center[1]
        xr, yr = c * dx + s * dy, -s * dx + c * dy
        return (xr / d.semi_axes[0]) ** 2 + (yr / d.semi_axes[1]) ** 2 <= 1 + 1e-12
    if d.shape == "polygon":  # an outline is a smooth curve through its points: the mesh checks it
        pts = _polygon(scene)
        n = len(pts)
        return inside_polygon(X, pts, np.column_stack([np.arange(n), (np.arange(n) + 1) % n]))
    return None


def _fiber_checks(scene: Scene, scale: float, out: list[Finding]):
    from femfib.fibers.state import resample_polyline

    for i, f in enumerate(scene.fibers):
        P = np.asarray(f.points, float)
        seg = np.linalg.norm(np.diff(np.vstack([P, P[:1]]) if f.closed else P, axis=0), axis=1)
        L = float(seg.sum())
        if not math.isfinite(L) or L <= 1e-12 * scale:
            out.append(Finding("error", f"fiber[{i}].points", f"fiber '{f.name}' has zero length"))
            continue
        if f.n_points > 10**7:
            out.append(
                Finding(
                    "error",
                    f"fiber[{i}].n_points",
                    f"{f.n_points:.3g} nodes: more than a fiber can hold in memory (at most 10⁷)",
                )
            )
            continue
        X = resample_polyline(P, f.n_points, closed=f.closed)
        spacing = np.linalg.norm(np.diff(X, axis=0), axis=1)
        if spacing.min() <= 1e-10 * scale:
            out.append(
                Finding(
                    "error",
                    f"fiber[{i}].n_points",
                    f"fiber '{f.name}': {f.n_points} nodes on a length of {L:.3g} are {spacing.min():.3g} "
                    "apart, closer than round-off allows",
                )
            )
            continue
        if f.rest_length is not None and f.rest_length < 1e-10 * scale:
            out.append(
                Finding("error", f"fiber[{i}].rest_length", f"{f.rest_length:g} is below round-off of the domain size")
            )
        inside = _contains(scene, X)
        if inside is not None and not np.all(inside):
            k = int(np.argmin(inside))
            out.append(
                Finding(
                    "error",
                    f"fiber[{i}].points",
                    f"fiber '{f.name}' leaves the {scene.domain.shape} domain (node {k} at "
                    f"({X[k, 0]:.4g}, {X[k, 1]:.4g}), {int((~inside).sum())} of {f.n_points} nodes outside)",
                )
            )
        if f.n_points > 10**6:
            out.append(
                Finding("warning", f"fiber[{i}].n_points", f"{f.n_points} nodes: each step solves with them all")
            )


def memory_estimate(scene: Scene) -> tuple[int, int, str]:
    """(velocity dofs, estimated peak bytes, what the estimate is of) for the scene's network; (0, 0, '')
    without a network. FD: 2 Nx Ny staggered dofs; FEM: vertices ≈ 1.155 area / h², P2 ≈ 8 dofs a vertex."""
    if scene.network is None:
        return 0, 0, ""
    s = scene.solver
    if s.method == "fd":
        w, h = scene.domain.size
        n = s.grid
        nx, ny = (n, max(1, round(n * h / w))) if w >= h else (max(1, round(n * w / h)), n)
        dofs = (nx + 1) * ny + nx * (ny + 1)
        what = f"FD grid {nx} × {ny}"
        per = _FD_BYTES
    else:
        area, _ = _domain_area_and_box(scene)
        if area is None:  # outline from a file or another shape: the mesh decides
            return 0, 0, ""
        hmin = s.mesh_size
        verts = 1.155 * (area / hmin) / hmin
        if scene.fibers and s.fiber_mesh_size is not None and s.fiber_mesh_size < s.mesh_size:
            # refined band of width 8 fiber_mesh_size around each fiber
            band = sum(
                8 * s.fiber_mesh_size * sum(np.linalg.norm(np.diff(np.asarray(f.points, float), axis=0), axis=1))
                for f in scene.fibers
            )
            verts += 1.155 * (min(band, area) / s.fiber_mesh_size) / s.fiber_mesh_size
        dofs = (8 if s.order == 2 else 2) * verts
        what = f"FEM mesh of ≈ {verts:.3g} vertices (P{s.order})"
        per = _FEM_BYTES
    if not math.isfinite(dofs):
        return 0, 0, ""
    dofs = max(int(dofs), 1)
    return dofs, int(per * dofs * max(math.log2(dofs), 1.0)), what


def _time_checks(scene: Scene, dofs: int, out: list[Finding]):
    t = scene.time
    if t.end == 0:  # a deliberate use: the initial velocity only
        out.append(Finding("warning", "time.end", "0: only the initial state is computed"))
        return
    if t.dt > t.end:
        out.append(
            Finding("error", "time.dt", f"{t.dt:g} is larger than time.end = {t.end:g}: the run would take no step")
        )
        return
    n = t.end / t.dt
    if n > MAX_STEPS:
        per = max(dofs, 1000) * _SECONDS_PER_DOF + 1e-4 * sum(f.n_points for f in scene.fibers) / 60
        wall = n * per
        out.append(
            Finding(
                "warning",
                "time.end",
                f"{n:.3g} steps (end / dt = {t.end:g} / {t.dt:g}), estimated wall time "
                f"{_duration(wall)} at about {per * 1e3:.2g} ms a step",
            )
        )
    if getattr(t, "adaptive", None) is None and abs(n - round(n)) > 1e-6 * max(n, 1) and n < 1e15:
        out.append(
            Finding(
                "warning",
                "time.end",
                f"{t.end:g} is not a whole number of steps of {t.dt:g}: the run ends at {round(n) * t.dt:g}",
            )
        )
    if t.save_every is not None and t.save_every > t.end > 0:
        out.append(
            Finding(
                "warning",
                "time.save_every",
                f"{t.save_every:g} > time.end = {t.end:g}: only the first and last states are saved",
            )
        )
    if t.save_every is not None and t.save_every < t.dt:
        out.append(Finding("warning", "time.save_every", f"{t.save_every:g} < time.dt = {t.dt:g}: every step is saved"))


def _duration(s: float) -> str:
    for unit, size in (("years", 3.15e7), ("days", 86400), ("hours", 3600), ("minutes", 60)):
        if s >= size:
            return f"{s / size:.3g} {unit}"
    return f"{s:.3g} s"


def check_scene(scene: Scene) -> list[Finding]:
    """The checks beyond load_scene's, on a loaded scene."""
    out: list[Finding] = []
    try:
        area, box = _domain_area_and_box(scene)
    except SceneError as e:
        return _from_error(e)
    scale = max(box[2] - box[0], box[3] - box[1]) if box is not None else 1.0
    if not (math.isfinite(scale) and scale > 0):
        out.append(Finding("error", "domain", "the domain has no extent"))
        return out
    _fiber_checks(scene, scale, out)
    dofs, need, what = memory_estimate(scene)
    have = machine_memory()
    key = "solver.grid" if scene.solver.method == "fd" else "solver.mesh_size"
    if need and have and need > have:
        out.append(
            Finding(
                "error",
                key,
                f"{what}: {dofs:.3g} velocity unknowns need an estimated {_gib(need)} of memory; "
                f"this machine has {_gib(have)}",
            )
        )
    elif need and have and need > 0.5 * have:
        out.append(
            Finding(
                "warning",
                key,
                f"{what}: an estimated {_gib(need)} of memory, more than half of this machine's {_gib(have)}",
            )
        )
    if scene.network is not None:
        n = scene.network
        # the network operator is ζ u − div σ: with μ, λ and ζ h² of wildly different sizes the
        # factorisation loses every digit ("Factor is exactly singular")
        h = scale / scene.solver.grid if scene.solver.method == "fd" else scene.solver.mesh_size
        # without enough drag the no-stress operator keeps its rigid motions: singular to round-off
        ratio = (n.mu + n.lam) / max(n.zeta * h * h, 1e-300)
        if ratio > 1e14:
            out.append(
                Finding(
                    "error",
                    "network.zeta",
                    f"drag ζ h² = {n.zeta * h * h:.3g} is {ratio:.2g} times smaller than "
                    f"μ + λ = {n.mu + n.lam:.3g} on this grid: the network operator is "
                    "singular to round-off",
                )
            )
        if scale < 1e-8 or scale > 1e8:
            out.append(
                Finding("warning", "domain", f"domain size {scale:g}: the model is nondimensional (size about 1)")
            )
    _time_checks(scene, dofs, out)
    _event_checks(scene, out)
    _adhesion_stability_checks(scene, box, out)
    _ignored_keys(scene, out)
    _pin_checks(scene, out)
    return out


def _ignored_keys(scene: Scene, out: list[Finding]):
    """Finite-element keys set away from their defaults in a finite-difference scene: ignored by the
    FD solver, said so (a warning, not an error: a sweep or `femfib compare` switches one scene's
    method with one word, and the same file must run both ways)."""
    s = scene.solver
    if s.method != "fd":
        return
    what = {
        "myosin_order": (0, "its bound myosin is one value per grid cell, upwinded"),
        "order": (2, "its velocities live on the staggered grid's faces"),
    }
    for key, (default, fd_way) in what.items():
        value = getattr(s, key)
        if value != default:
            out.append(
                Finding(
                    "warning",
                    f"solver.{key}",
                    f'{value} is a finite-element setting: method = "fd" ignores it ({fd_way})',
                )
            )


def _pin_checks(scene: Scene, out: list[Finding]):
    """Pins of a free outline farther than a mesh cell from it (femfib.geometry.outline.pin_problems)."""
    d = scene.domain
    if not d.free or not d.pins:
        return
    from femfib.geometry.outline import boundary_curve, pin_problems

    for key, reason in pin_problems(d.pins, boundary_curve(d, scene.solver.mesh_size), scene.solver.mesh_size):
        out.append(Finding("error", key, reason))


def _event_checks(scene: Scene, out: list[Finding]):
    """Events the run never reaches."""
    end = scene.time.end
    for i, ev in enumerate(scene.events):
        if ev.time > end * (1 + 1e-12):
            what = f" (ablate '{ev.ablate.fiber}')" if getattr(ev, "ablate", None) is not None else ""
            out.append(
                Finding(
                    "warning",
                    f"event[{i}].time",
                    f"{ev.time:g}{what} is after time.end = {end:g}: the event never happens",
                )
            )


#: an explicit spring of stiffness k on a node of mobility M is forward Euler on dX/dt = −M k X:
#: stable for dt < 2/(M k). Measured here (FD 32², fiber ends 0.2 from the free edge, M = 1.8):
#: k M dt = 0.54 stable, 1.8 a node left the domain; the built-in default with explicit stiff
#: forces (P2, its fiber ends in the cell's corners, M = 5.4) fails already at k M dt ≈ 0.5.
#: M is estimated from the open-network disk drag at a radius of a quarter of the local grid or
#: mesh size, times (1 + e^(−d/ℓ_s)) for the free edge at distance d (within 10% of the measured
#: point mobility away from corners); the warning comes at a quarter of the limit 2/(M k).
ADHESION_STABILITY_MARGIN = 0.25


def _boundary_distance(scene: Scene, X: np.ndarray) -> np.ndarray | None:
    """Distance from points to the domain's edge (rectangle, disk, polygon); None for other shapes."""
    d = scene.domain
    if d.shape == "rectangle":
        (x0, y0), (w, h) = d.origin, d.size
        return np.minimum.reduce([X[:, 0] - x0, x0 + w - X[:, 0], X[:, 1] - y0, y0 + h - X[:, 1]])
    if d.shape == "disk":
        return d.radius - np.hypot(X[:, 0] - d.center[0], X[:, 1] - d.center[1])
    if d.shape == "polygon":
        P = _polygon(scene)
        A, B = P, np.roll(P, -1, axis=0)
        AB = B - A
        t = np.clip(
            np.einsum("pkd,kd->pk", X[:, None, :] - A[None], AB) / np.maximum(np.einsum("kd,kd->k", AB, AB), 1e-300),
            0,
            1,
        )
        C = A[None] + t[..., None] * AB[None]
        return np.linalg.norm(X[:, None, :] - C, axis=2).min(axis=1)
    return None


def _adhesion_stability_checks(scene: Scene, box, out: list[Finding]):
    """Adhesion springs treated explicitly (solver.stiff_forces = "explicit") that a fixed step
    dt cannot keep stable (see ADHESION_STABILITY_MARGIN)."""
    from femfib.fibers.drag import disk_drag, screening_lengths
    from femfib.fibers.state import resample_polyline

    if scene.solver.stiff_forces != "explicit" or box is None:
        return
    t = scene.time
    dt = t.dt if t.adaptive is None else t.adaptive.dt_max
    if dt is None:
        return
    net, s = scene.network, scene.solver
    worst = []
    for f in scene.fibers:
        a = f.adhesion
        if a is None or a.k <= 0:
            continue
        X = resample_polyline(np.asarray(f.points, float), f.n_points, closed=f.closed)
        if isinstance(a.nodes, str):
            nodes = np.arange(len(X)) if a.nodes == "all" else np.array([0, len(X) - 1])
        else:
            nodes = np.asarray(a.nodes, int)
        k = a.k
        if isinstance(a.nodes, str) and a.nodes == "all":  # along the length: k / Δq at each node
            L = float(np.linalg.norm(np.diff(X, axis=0), axis=1).sum())
            k = a.k / (L / max(len(X) - 1, 1))
        if net is None:
            if not f.drag:
                continue
            M, how = 1.0 / f.drag, f"{1.0 / f.drag:.3g}, 1/drag"
        else:
            w = box[2] - box[0], box[3] - box[1]
            h = max(w) / s.grid if s.method == "fd" else (s.fiber_mesh_size or s.mesh_size)
            M0 = 1.0 / disk_drag(0.25 * h, net.mu, net.lam, net.zeta)
            _, ls = screening_lengths(net.mu, net.lam, net.zeta)
            dist = _boundary_distance(scene, X[nodes])
            factor = 1.0 + (float(np.exp(-max(float(dist.min()), 0.0) / ls)) if dist is not None else 1.0)
            M = M0 * factor
            how = f"{M:.3g}, the estimated mobility of an adhered node"
        worst.append((2.0 / (M * k), f.name, a.k, how))
    risky = sorted(w for w in worst if dt > ADHESION_STABILITY_MARGIN * w[0])
    if risky:
        limit, _, k, how = risky[0]
        names = ", ".join(f"'{w[1]}'" for w in risky)
        out.append(
            Finding(
                "warning",
                "time.dt" if t.adaptive is None else "time.adaptive.dt_max",
                f"{dt:g} with explicit stiff forces: the adhesion springs (k = {k:g}) of fiber{'s' * (len(risky) > 1)} "
                f"{names} are stable only for dt < 2/(M k) ≈ {limit:.3g} (M ≈ {how}; less near corners): "
                f"{'the run will blow up' if dt > limit else 'little margin'}; use solver.stiff_forces = "
                f'"implicit" with coupling = "implicit", or dt < {ADHESION_STABILITY_MARGIN * limit:.2g}',
            )
        )


def _from_error(e: Exception) -> list[Finding]:
    """One error Finding per error a SceneError lists."""
    if isinstance(e, SceneError) and e.problems:
        return [Finding("error", key, reason) for key, reason in e.problems]
    msg = str(e)
    prefix = "scene key '"
    if msg.startswith(prefix):
        key, _, rest = msg[len(prefix) :].partition("'")
        return [Finding("error", key, rest.lstrip(": ").strip())]
    return [Finding("error", "", msg)]


#: the coupling estimate of :func:`validate` builds the model: only up to this many velocity unknowns
ESTIMATE_MAX_DOFS = 200_000


def coupling_estimate(scene: Scene) -> list[Finding]:
    """What ``coupling = "auto"`` will choose at t = 0, and whether an explicit ``"fpi"`` diverges:
    ρ(M C) at the initial fibers (a model build and a few network solves; :mod:`femfib.coupling.spectral`).

    Returns a note (level "note") with the estimate, a warning where the scene asks for FPI and
    ρ(M C) ≥ 1, or nothing where there is no dashpot to estimate or the model is too large to build
    here (over ESTIMATE_MAX_DOFS unknowns)."""
    solver = scene.solver
    if scene.network is None or not any(f.velocity_dependent for f in scene.fibers):
        return []
    if solver.coupling not in ("auto", "fpi") or memory_estimate(scene)[0] > ESTIMATE_MAX_DOFS:
        return []
    model = build_model(scene)
    fibers = [fib.initial_state(f) for f in scene.fibers]
    fs = FiberSet(fibers)
    X = fs.positions(fibers)
    P = model.network.interpolation(X)
    slip = None
    if any(f.params.motion == "slip" for f in fibers):
        slip = np.concatenate(
            [
                np.full(f.X.size, node_slip(f, scene.network, model.network) if f.params.motion == "slip" else 0.0)
                for f in fibers
            ]
        )
    rho, solves = spectral_radius(mobility_times(model.network, P, slip), fs.dashpot(X))
    if solver.coupling == "fpi" and rho >= 1.0:
        return [
            Finding(
                "warning",
                "solver.coupling",
                f"FPI will diverge: ρ(M C) ≈ {rho:.3g} ≥ 1 at t = 0 (mobility × dashpot, {solves} network solves "
                f'to estimate); use coupling = "auto" or "implicit"',
            )
        ]
    if solver.coupling == "fpi":
        what = f"FPI converges, by a factor of about {rho:.2g} per iteration"
    else:
        what = f"coupling = auto will use {'fpi' if rho < RHO_FPI else 'the implicit coupling'} (FPI below {RHO_FPI:g})"
    return [Finding("note", "solver.coupling", f"ρ(M C) ≈ {rho:.3g} at t = 0 (mobility × dashpot): {what}")]


def validate(source: Any, estimate: bool = False) -> tuple[Scene | None, list[Finding]]:
    """(scene or None, findings) for a scene path, dict or Scene; never raises on bad input.

    Every error of the scene file is a Finding of its own (all of them, not only the first).
    ``estimate``: also :func:`coupling_estimate` (a model build), when the scene has no error."""
    try:
        scene = load_scene(source)
    except SceneError as e:
        return None, _from_error(e)
    except RecursionError:
        return None, [Finding("error", "", "the scene is nested too deeply to read")]
    try:
        findings = check_scene(scene)
        if estimate and not any(f.level == "error" for f in findings):
            findings += coupling_estimate(scene)
        return scene, findings
    except SceneError as e:
        return scene, _from_error(e)
