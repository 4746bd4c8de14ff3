"""Discretisations of the network force balance and of the myosin transport beside it.

Every network discretisation solves, on the domain Ω with the natural no-stress boundary,

    div σ + f = ζ u,   σ = [m + (λ − 2μ/3) div u] I + μ (∇u + ∇uᵀ),   σ·n = 0 on ∂Ω,

through the same small interface, so that the time loop, the couplings and the studies are
written once.

``NetworkSolver``
    ``n_dofs``
        number of velocity unknowns
    ``operator``
        the SPD matrix A (drag + viscosity), assembled once
    ``solve(load)``
        u = A⁻¹ load, with A factored once at construction
    ``myosin_load(m)``
        the load vector of −∫ m div v, m in the transport's representation
    ``interpolation(X)``
        sparse P of shape (2N, n_dofs): ``(P @ u).reshape(N, 2)`` is the velocity at the N points
        X (shape (N, 2)); ``P.T @ F.ravel()`` spreads point forces F (shape (N, 2)) into a load
        vector. Raises ``OutsideDomainError`` naming the first point outside Ω.
    ``max_speed(u)``
        the largest speed over the velocity unknowns
    ``node_speeds(u)``
        (positions, speeds) at the velocity unknowns (for speeds away from fibers)
    ``sample(u, points)``
        velocity (shape (n, 2)) at arbitrary points in Ω; ``sample(u, points, outside=np.nan)``:
        NaN at points outside Ω instead of an error
    ``spacing``
        a length h: the grid or mesh size near the fibers

``MyosinTransport`` (one per discretisation, built on the same grid or mesh)
    ``initial(myosin)``
        (m, b) arrays from a scene's Myosin (spots or a saved file)
    ``step(m, b, u, dt)``
        (m, b) one step later, with the velocity u held fixed; the explicit bound-myosin
        advection takes n = ⌈dt / stable_dt(u)⌉ equal substeps, the exchange–diffusion one step
        of dt
    ``last_substeps``
        n of the last ``step`` (int; 1 before any step)
    ``stable_dt(u)``
        largest dt one explicit bound-myosin substep takes for velocity u
    ``total(m, b)``
        ∫ (m + b)
    ``maxima(m, b)``
        (max m, max b)

Holds: the interface and shared helpers (here), the FD reference (:mod:`~femfib.network.fd`,
:mod:`~femfib.network.fd_myosin`), FEM in 2D (:mod:`~femfib.network.fem`,
:mod:`~femfib.network.fem_myosin`) and 3D (:mod:`~femfib.network.fem3d`,
:mod:`~femfib.network.fem3d_myosin`), the bound-myosin DG space (:mod:`~femfib.network.dg`) and a free
outline: its moving mesh, its line tension and what is rebuilt on it (:mod:`~femfib.network.free_outline`),
the closed-form reassembly on moved vertices (:mod:`~femfib.network.moving_mesh`), the ALE mesh motion
with the myosin on the moving mesh (:mod:`~femfib.network.ale`) and the conservative transfer of the
myosin to a new mesh (:mod:`~femfib.network.remap`).

May import: :mod:`femfib.scene` (parameters and initial myosin).
"""

from __future__ import annotations

import math
import time as _time
from typing import Protocol

import numpy as np
import scipy.sparse as sp


class OutsideDomainError(ValueError):
    """A point (a fiber node) lies outside the network's domain."""

    def __init__(self, index: int, point, message: str | None = None):
        self.index = int(index)
        self.point = tuple(float(c) for c in point)
        super().__init__(
            message or f"point {self.index} at ({self.point[0]:.6g}, {self.point[1]:.6g}) is outside the domain"
        )


class CFLError(ValueError):
    """The bound-myosin transport cannot take this step; the message states its largest stable dt.

    Transports subcycle a step longer than their stable dt, so this is raised only when the
    velocity is not finite or the step would need more than ``MAX_SUBSTEPS`` substeps."""

    def __init__(
        self, dt: float, stable_dt: float, where: str = "", substeps: int | None = None, max_substeps: int | None = None
    ):
        self.dt, self.stable_dt = float(dt), float(stable_dt)
        self.substeps = substeps
        if not self.stable_dt > 0:
            msg = (
                f"the bound-myosin transport{where} cannot take the step dt = {dt:.4g}: "
                f"its stable dt is {stable_dt:.4g} (the velocity is not finite)"
            )
        elif substeps is None:
            msg = (
                f"time step dt = {dt:.4g} is above the CFL limit of the bound-myosin transport{where}: "
                f"the largest stable dt is {stable_dt:.4g} (set time.dt at or below it)"
            )
        else:
            msg = (
                f"time step dt = {dt:.4g} would need {substeps} substeps of the bound-myosin transport{where}, "
                f"more than {max_substeps}: its largest stable dt is {stable_dt:.4g} (has the velocity blown up?)"
            )
        super().__init__(msg)


#: more advection substeps than this in one step means the velocity has blown up: CFLError
MAX_SUBSTEPS = 100_000


def index_dtype(*sizes: int):
    """The index type of a CSR pattern filled directly whose indices and entry count stay below
    max(sizes): int32 where it fits, as scipy keeps them (a matrix made on it then copies nothing)."""
    return np.int32 if max(sizes) < np.iinfo(np.int32).max else np.int64


def substep_count(dt: float, stable_dt: float, where: str = "") -> int:
    """n = ⌈dt / stable_dt⌉ equal explicit substeps (1 when dt ≤ stable_dt to a relative 1e-12).
    Raises CFLError when stable_dt is not positive (a non-finite velocity) or n > MAX_SUBSTEPS."""
    if np.isinf(stable_dt):
        return 1
    n = dt / stable_dt * (1 - 1e-12) if stable_dt > 0 else np.nan
    if not n <= MAX_SUBSTEPS:
        raise CFLError(
            dt, stable_dt, where, substeps=math.ceil(n) if np.isfinite(n) else None, max_substeps=MAX_SUBSTEPS
        )
    return max(1, math.ceil(n))


class PhaseTimes(dict):
    """Wall time per phase of the loop (seconds), accumulated: ``with times("myosin"): ...``."""

    class _Timer:
        __slots__ = ("owner", "name", "t0")

        def __init__(self, owner, name):
            self.owner, self.name = owner, name

        def __enter__(self):
            self.t0 = _time.perf_counter()

        def __exit__(self, *exc):
            self.owner[self.name] = self.owner.get(self.name, 0.0) + _time.perf_counter() - self.t0
            return False

    def __call__(self, name: str):
        return PhaseTimes._Timer(self, name)


class NetworkSolver(Protocol):
    n_dofs: int
    spacing: float
    operator: sp.spmatrix

    def solve(self, load: np.ndarray) -> np.ndarray: ...

    def myosin_load(self, m: np.ndarray) -> np.ndarray: ...

    def interpolation(self, X: np.ndarray) -> sp.csr_matrix: ...

    def max_speed(self, u: np.ndarray) -> float: ...

    def sample(self, u: np.ndarray, points: np.ndarray, outside: float | None = None) -> np.ndarray: ...


class MyosinTransport(Protocol):
    def initial(self, myosin) -> tuple[np.ndarray, np.ndarray]: ...

    def step(self, m: np.ndarray, b: np.ndarray, u: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]: ...

    last_substeps: int

    def stable_dt(self, u: np.ndarray) -> float: ...

    def total(self, m: np.ndarray, b: np.ndarray) -> float: ...

    def maxima(self, m: np.ndarray, b: np.ndarray) -> tuple[float, float]: ...


def read_saved_myosin(path, shape_m, shape_b) -> tuple[np.ndarray, np.ndarray]:
    """(m, b) from an .npz femfib wrote (checkpoint.npz: arrays bound_myosin, free_myosin; m, b also read),
    checked against the shapes this discretisation needs. Read as data (``allow_pickle=False``): a file
    holding Python objects is refused, never unpickled. Errors are scene errors naming myosin.from_file."""
    import zipfile

    from femfib.scene.checks import SceneError, fail

    key = "myosin.from_file"
    try:
        data = np.load(path, allow_pickle=False)
        if not isinstance(data, np.lib.npyio.NpzFile):
            fail(key, f"'{path}' is a single array, not an .npz with bound_myosin and free_myosin")
        with data:
            keys = ("bound_myosin", "free_myosin") if "bound_myosin" in data else ("m", "b")
            if not all(k in data for k in keys):
                fail(
                    key,
                    f"'{path}' needs arrays bound_myosin and free_myosin (a femfib checkpoint.npz); "
                    f"found {', '.join(data.files)}",
                )
            m, b = (np.asarray(data[k], dtype=float) for k in keys)
    except (ValueError, OSError, EOFError, zipfile.BadZipFile) as e:
        if isinstance(e, SceneError):
            raise
        why = (
            "holds pickled Python objects, or is not an .npz: femfib reads plain arrays only, it never unpickles"
            if "pickle" in str(e).lower()
            else " ".join(str(e).split())
        )
        fail(key, f"'{path}' is not an .npz of plain arrays ({why})")
    if m.shape != tuple(shape_m) or b.shape != tuple(shape_b):
        fail(
            key,
            f"'{path}': saved myosin has shapes {m.shape} and {b.shape}, this grid or mesh needs "
            f"{tuple(shape_m)} and {tuple(shape_b)} (same method and resolution)",
        )
    return m.copy(), b.copy()
