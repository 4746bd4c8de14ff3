"""Scenes: the validated, frozen description of one simulation.

A scene is a TOML file or the same nested dict in Python (see DESIGN.md, "Scene files").
`load_scene` turns either into a :class:`Scene`: frozen dataclasses with every default filled
in. Every check runs before anything is computed or written, and every error names the scene key
it is about (``network.mu``, ``fiber[1].KE``, ...).

Each table's keys, their types, bounds, defaults and descriptions are declared once, in
:mod:`femfib.scene.schema`; the dataclasses here take their fields and defaults from those
declarations (:func:`table_data`) and check themselves against them in ``__post_init__``, so a
:func:`dataclasses.replace` (sweep variants) is checked by the same rules as a file. What they add
is behaviour (properties, the spot's density) and the checks across tables (:class:`Scene`).
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from collections.abc import Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field
from typing import Any

from pydantic import ValidationError

from femfib.scene.checks import SceneError
from femfib.scene.schema import (
    ADAPTIVE_TOL,
    ADHESION_NODE_CHOICES,
    DOMAIN_SHAPES,
    DOMAIN_SHAPES_2D,
    DOMAIN_SHAPES_3D,
    SEGMENT_KEYS,
    SHAPE_KEYS,
    SPOT_KINDS,
    AblateTable,
    AdaptiveTable,
    AdhesionTable,
    BoundaryTable,
    DomainTable,
    EventTable,
    FiberTable,
    FootprintTable,
    GaussianTable,
    MyosinTable,
    NetworkTable,
    ProtrusionTable,
    ReinforcementTable,
    SceneFile,
    SolverTable,
    SpotTable,
    Table,
    TimeTable,
    default,
    problems,
    rheology_in_force,
)

__all__ = [
    "Domain",
    "Protrusion",
    "Network",
    "Spot",
    "Myosin",
    "Adhesion",
    "Reinforcement",
    "BoundaryPath",
    "Fiber",
    "Ablation",
    "Event",
    "Adaptive",
    "Time",
    "Solver",
    "Scene",
    "density",
    "table_data",
    "check_against",
    "validated",
    "DATACLASSES",
    "ADAPTIVE_TOL",
    "DOMAIN_SHAPES",
    "DOMAIN_SHAPES_2D",
    "DOMAIN_SHAPES_3D",
    "SHAPE_KEYS",
    "SPOT_KINDS",
    "ADHESION_NODE_CHOICES",
    "BASAL_CONTACTS",
    "BASAL_CONTACT_DEFAULT",
    "FIBER_MOTIONS",
    "REINFORCED_QUANTITIES",
    "SOLVER_METHODS",
    "COUPLINGS",
    "STIFF_FORCE_TREATMENTS",
    "IMPLICIT_SOLVERS",
    "TOL_MEASURES",
]

#: the choices of keys, as the rest of femfib names them (declared in femfib.scene.schema)
BASAL_CONTACTS = NetworkTable.choices("basal_contact")
#: network.basal_contact when a scene gives none: a cell spread on glass (or an extruded one) does
#: not flow into its substrate; every other domain has the natural (friction, k = 0) condition
BASAL_CONTACT_DEFAULT = {"spread-cell": "no-penetration", "extruded": "no-penetration"}
FIBER_MOTIONS = FiberTable.choices("motion")
REINFORCED_QUANTITIES = ReinforcementTable.choices("scales")
SOLVER_METHODS = SolverTable.choices("method")
COUPLINGS = SolverTable.choices("coupling")
STIFF_FORCE_TREATMENTS = SolverTable.choices("stiff_forces")
IMPLICIT_SOLVERS = SolverTable.choices("implicit_solver")
TOL_MEASURES = SolverTable.choices("tol_measure")

#: the dataclass each table of a scene file becomes
DATACLASSES: dict[type[Table], type] = {}


#: True while dataclasses are built from tables validated already (parse_scene): no second check
_VALIDATED: ContextVar[bool] = ContextVar("validated", default=False)


@contextmanager
def validated():
    """Within: the dataclasses built are made of validated tables and skip their own check (the same
    declarations were checked when the file was read; the checks across tables still run)."""
    token = _VALIDATED.set(True)
    try:
        yield
    finally:
        _VALIDATED.reset(token)


def check_against(obj: Any, table: type[Table]) -> None:
    """Check a dataclass against its table's declarations; SceneError listing every error."""
    if _VALIDATED.get():
        return
    try:
        table.model_validate(obj, from_attributes=True)
    except ValidationError as e:
        raise SceneError.of(problems(e, table.key)) from None


def table_data(table: type[Table], **python_defaults):
    """Class decorator: a frozen dataclass with the keys of `table` as its fields (same names, same
    order, the declared defaults) that checks itself against `table` after its own ``__post_init__``.

    `python_defaults`: defaults for keys a scene file must give but Python code may leave out.
    """

    def make(cls):
        annotations, own_post_init = {}, cls.__dict__.get("__post_init__")
        for name, f in table.model_fields.items():
            annotations[name] = f.annotation
            setattr(cls, name, python_defaults[name] if name in python_defaults else default(table, name))
        cls.__annotations__ = annotations

        def __post_init__(self):
            if own_post_init is not None:
                own_post_init(self)
            check_against(self, table)

        cls.__post_init__ = __post_init__
        out = dataclass(frozen=True)(cls)
        DATACLASSES[table] = out
        return out

    return make


# ----------------------------------------------------------------------------- parts


@table_data(ProtrusionTable, speed=0.0)
class Protrusion:
    """The outward normal speed a free outline adds to the network's (``domain.protrusion``): uniform,
    or a Gaussian speed · exp(−s²/width²) in the arc length s from the outline point nearest `center`."""


@table_data(DomainTable)
class Domain:
    """The cell outline Ω. Only the keys of the chosen shape are used."""

    def __post_init__(self):
        if self.shape == "box" and len(self.origin) == 2:  # the 2D default (0, 0): the box starts on z = 0
            object.__setattr__(self, "origin", (*self.origin, 0.0))

    @property
    def is_rectangle(self) -> bool:
        return self.shape == "rectangle"

    @property
    def dimension(self) -> int:
        """2 for the planar shapes, 3 for box, ball, spread-cell and extruded."""
        return 3 if self.shape in DOMAIN_SHAPES_3D else 2

    @property
    def free(self) -> bool:
        """True when the outline moves (``boundary = "free"``)."""
        return self.boundary == "free"

    @property
    def has_basal_face(self) -> bool:
        """True for the 3D shapes lying on a substrate (a face 'basal' at the bottom)."""
        return self.shape in ("box", "spread-cell", "extruded")


DATACLASSES[FootprintTable] = Domain


@table_data(NetworkTable)
class Network:
    """The bulk actomyosin network: div σ + f = ζ u, σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ)."""


@dataclass(frozen=True)
class Spot:
    """One term of an initial myosin density (scene key ``{ gaussian = {...} }`` or ``{ uniform = {...} }``).

    gaussian: amplitude · exp(−|x − center|² / width²)   (the paper's spot has width 0.1)
    uniform:  amplitude everywhere
    """

    kind: str = "gaussian"
    center: tuple[float, ...] = default(GaussianTable, "center")
    width: float = default(GaussianTable, "width")
    amplitude: float = default(GaussianTable, "amplitude")

    def __post_init__(self):
        check_against(self, SpotTable)

    def __call__(self, x, y, z=None):
        import numpy as np

        if self.kind == "uniform":
            return np.full(np.shape(x), self.amplitude, dtype=float)
        r2 = (np.asarray(x) - self.center[0]) ** 2 + (np.asarray(y) - self.center[1]) ** 2
        if z is not None and len(self.center) == 3:  # a 3D scene's spot
            r2 = r2 + (np.asarray(z) - self.center[2]) ** 2
        return self.amplitude * np.exp(-r2 / self.width**2)


def density(spots: tuple[Spot, ...], x, y, z=None):
    """Sum of the spots at points (x, y), or (x, y, z) in 3D: an initial myosin field."""
    import numpy as np

    total = np.zeros(np.broadcast(np.asarray(x), np.asarray(y)).shape)
    for s in spots:
        total = total + (s(x, y) if z is None else s(x, y, z))
    return total


@table_data(MyosinTable)
class Myosin:
    """Bound m and free b myosin: ∂m/∂t = −div(u m) − α m + β b,  ∂b/∂t = d0 Δb + α m − β b."""


@table_data(AdhesionTable)
class Adhesion:
    """Springs of rest length zero tying nodes to their initial positions Z_j: F_j = −k (X_j − Z_j),
    divided by Δq when the adhesion runs along the whole length (nodes = "all")."""

    @property
    def breaks(self) -> bool:
        """True when a bond can break (``rupture_force``)."""
        return self.rupture_force is not None

    def node_indices(self, n_points: int) -> tuple[int, ...]:
        if self.nodes == "ends":
            return (0, n_points - 1)
        if self.nodes == "all":
            return tuple(range(n_points))
        return tuple(self.nodes)


@table_data(ReinforcementTable, threshold=1.0, growth=0.0)
class Reinforcement:
    """Reinforcement under tension: the factor φ of each segment, dφ/dt = φ · growth · (σ/threshold − 1)
    above the threshold, φ · decay · max(σ/threshold − 1, −1) below, σ = T/φ (femfib.fibers.reinforcement)."""


@table_data(BoundaryTable, offset=0.05)
class BoundaryPath:
    """A fiber along the outline (scene key ``boundary = { from, to, offset }``): ∂Ω followed
    counter-clockwise from the boundary point nearest `start` ("from") to the one nearest `end`
    ("to"), at distance `offset` inside Ω; no from/to: the whole outline, a closed fiber.
    The fiber's points are this curve, resolved by load_scene (femfib.geometry.resolve_scene)."""

    @property
    def closed(self) -> bool:
        return self.start is None


@table_data(FiberTable)
class Fiber:
    """A stress fiber: a polyline of n_points Lagrangian nodes (paper, section 3 and appendix C).

    A fiber along the outline (``boundary``): load_scene resolves it into points (and closed);
    scene_to_dict writes the table back instead of the points. dataclasses.replace does not
    re-resolve: to move such a fiber or change the domain under it, edit the table and load again.
    Values given per segment (KE, KB, xi, Fs, v0, KM) are kept as tuples, however given.
    """

    def __post_init__(self):
        for key in SEGMENT_KEYS:
            v = getattr(self, key)
            if isinstance(v, list) or (hasattr(v, "tolist") and getattr(v, "ndim", 0) > 0):
                object.__setattr__(self, key, tuple(float(x) for x in v))

    @property
    def velocity_dependent(self) -> bool:
        """True when the fiber force depends on the fiber velocity (Kelvin–Voigt or force–velocity)."""
        xi, Fs, v0 = (self.values(k) for k in ("xi", "Fs", "v0"))
        if max(map(len, (xi, Fs, v0))) > 1:  # a list among them: segment by segment
            xi, Fs, v0 = (self.per_segment(k) for k in ("xi", "Fs", "v0"))
        return any(x > 0 or (f > 0 and math.isfinite(v)) for x, f, v in zip(xi, Fs, v0))

    @property
    def segments(self) -> int:
        """The number of segments: n_points − 1, or n_points for a closed fiber."""
        return self.n_points if self.closed else self.n_points - 1

    def values(self, key: str) -> tuple[float, ...]:
        """The values a per-segment key takes: its list, or its number alone (KM absent: 0)."""
        v = getattr(self, key)
        return tuple(float(x) for x in v) if isinstance(v, (list, tuple)) else (0.0 if v is None else float(v),)

    def per_segment(self, key: str) -> tuple[float, ...]:
        """A per-segment key (KE, KB, xi, Fs, v0, KM) as one value per segment (KM absent: zeros)."""
        v = getattr(self, key)
        if v is None:
            v = 0.0
        return tuple(float(x) for x in v) if isinstance(v, (list, tuple)) else (float(v),) * self.segments

    @property
    def law(self) -> str:
        """The rheology in force: kelvin-voigt, maxwell or standard-linear-solid (``rheology``; absent:
        maxwell where a turnover is given, else kelvin-voigt)."""
        return rheology_in_force(self.rheology, self.turnover)

    @property
    def stiffens(self) -> bool:
        """True when the fiber's stiffness may grow in time: a Maxwell fiber's rest spacings shrink
        (K_E/Δq grows), a reinforced one's factor grows."""
        return self.law == "maxwell" or self.reinforcement is not None

    @property
    def remodels(self) -> bool:
        """True when something of the fiber evolves besides its nodes: turnover, reinforcement, bonds that break."""
        a = self.adhesion
        return self.law != "kelvin-voigt" or self.reinforcement is not None or (a is not None and a.breaks)


@table_data(AblateTable, fiber="", after_node=0)
class Ablation:
    """Cut fiber `fiber` between nodes after_node and after_node + 1 (0-based); ``remove`` more
    nodes after after_node go with the cut (a wider cut: the gap is remove + 1 segments)."""


@table_data(EventTable, time=0.0)
class Event:
    """Something that happens at `time`: an ablation."""


@table_data(AdaptiveTable)
class Adaptive:
    """Error-controlled time step (``time.adaptive``): the local error of each step, estimated from
    the fiber positions and the bound myosin, is kept below ``tol`` (relative to the domain size
    for positions, to max m for myosin); a step above it is rejected and retried smaller. ``time.dt``
    is the first step (and the step after an event); dt_min/dt_max bound the step (defaults:
    dt·1e-6 and 0.1)."""


@table_data(TimeTable)
class Time:
    """The time stepping: a fixed step dt to end, or an adaptive one (``adaptive``)."""

    @property
    def dt_min(self) -> float:
        a = self.adaptive
        return self.dt if a is None else (a.dt_min if a.dt_min is not None else 1e-6 * self.dt)

    @property
    def dt_max(self) -> float:
        a = self.adaptive
        return self.dt if a is None else (a.dt_max if a.dt_max is not None else max(0.1, self.dt))

    @property
    def n_steps(self) -> int:
        return int(round(self.end / self.dt))

    @property
    def save_stride(self) -> int:
        if self.save_every is None:
            return 1
        return max(1, int(round(self.save_every / self.dt)))


@table_data(SolverTable)
class Solver:
    """How the network is discretised and the fibers coupled to it."""


# ----------------------------------------------------------------------------- the scene


@dataclass(frozen=True)
class Scene:
    """A whole scene. Its parts check themselves; the scene checks what involves several tables."""

    name: str = default(SceneFile, "name")
    domain: Domain = field(default_factory=Domain)
    network: Network | None = None
    myosin: Myosin | None = None
    fibers: tuple[Fiber, ...] = ()
    events: tuple[Event, ...] = ()
    time: Time = field(default_factory=Time)
    solver: Solver = field(default_factory=Solver)
    source: str | None = None  # where the scene was read from, if a file
    #: the reference scales of a scene that gave quantities with units ([units]; femfib.scene.units)
    units: Any = None

    def __post_init__(self):
        if self.network is not None and self.network.basal_contact is None:  # the domain's default
            contact = BASAL_CONTACT_DEFAULT.get(self.domain.shape, "friction")
            object.__setattr__(self, "network", dataclasses.replace(self.network, basal_contact=contact))
        found = list(self.problems())
        if found:
            raise SceneError.of(found)

    def problems(self) -> Iterator[tuple[str, str]]:
        """(key, reason) for each check across tables that fails."""
        driven = self.domain.free and (self.domain.tension > 0 or self.domain.protrusion is not None)
        if self.myosin is None and not self.fibers and not driven:
            yield "myosin", "scene has nothing to simulate: give it a [myosin] table or at least one [[fiber]]"
        if self.myosin is not None and self.network is None:
            yield "myosin", "bound myosin is carried by the network: a scene with [myosin] needs a [network]"
        names = [f.name for f in self.fibers]
        for i, f in enumerate(self.fibers):
            if names.count(f.name) > 1:
                yield f"fiber[{i}].name", f"fiber name '{f.name}' is used more than once"
            if self.network is None and f.drag is None:
                yield f"fiber[{i}].drag", "an isolated fiber (scene without [network]) needs a linear drag per node"
        if (
            self.time.adaptive is not None
            and self.solver.coupling == "explicit"
            and self.network is not None
            and any(f.velocity_dependent for f in self.fibers)
        ):
            yield (
                "time.adaptive",
                "the lagged explicit coupling cannot be error-controlled: with velocity-dependent "
                "fiber forces (xi, Fs/v0) its instability does not shrink with the time step; use "
                'solver.coupling = "implicit" (or "fpi")',
            )
        yield from self._dimension_problems()
        yield from self._free_boundary_problems()
        if self.network is not None and self.solver.method == "fd" and not self.domain.is_rectangle:
            yield (
                "solver.method",
                f'the finite-difference solver needs a rectangle, not a {self.domain.shape}; use method = "fem"',
            )
        for i, ev in enumerate(self.events):
            if ev.ablate is None:
                continue
            a = ev.ablate
            if a.fiber not in names:
                hint = difflib.get_close_matches(a.fiber, names, n=1)
                extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                yield f"event[{i}].ablate.fiber", f"no fiber named '{a.fiber}'{extra}"
                continue
            fib = self.fibers[names.index(a.fiber)]
            last = fib.n_points - 1 if fib.closed else fib.n_points - 2
            if not 0 <= a.after_node <= last:
                yield (
                    f"event[{i}].ablate.after_node",
                    f"must be in 0..{last} for fiber '{fib.name}', got {a.after_node}",
                )
                continue
            room = fib.n_points - 1 if fib.closed else fib.n_points - 2 - a.after_node
            if a.remove > room:
                yield (
                    f"event[{i}].ablate.remove",
                    f"fiber '{fib.name}' has only {room} node(s) to remove after node {a.after_node}, got {a.remove}",
                )

    def _free_boundary_problems(self) -> Iterator[tuple[str, str]]:
        """What a free outline does not run with, each refused naming its key."""
        if not self.domain.free or self.domain.dimension == 3:  # 3D: refused by the domain table
            return
        if self.network is None:
            yield "domain.boundary", "a free outline moves with the network: the scene needs a [network]"
        if self.solver.method == "fd":
            yield "solver.method", 'the FD grid is fixed: use method = "fem" for a free outline (domain.boundary)'
        if self.solver.tension_scheme == "implicit" and self.time.adaptive is not None:
            yield (
                "solver.tension_scheme",
                'the implicit line tension is made for one step size: use "explicit" or "auto" with time.adaptive',
            )

    @property
    def dimension(self) -> int:
        """The scene's space dimension: 2, or 3 for a box, ball, spread-cell or extruded domain."""
        return self.domain.dimension

    def _dimension_problems(self) -> Iterator[tuple[str, str]]:
        d, shape = self.domain.dimension, self.domain.shape
        where = f'a {d}D scene (domain.shape = "{shape}")'
        want = "[x, y, z]" if d == 3 else "[x, y]"
        if self.myosin is not None:
            for part in ("bound", "free"):
                for j, s in enumerate(getattr(self.myosin, part)):
                    if s.kind == "gaussian" and len(s.center) != d:
                        yield (
                            f"myosin.{part}[{j}].gaussian.center",
                            f"must have {d} coordinates {want} in {where}, got {list(s.center)}",
                        )
        for i, f in enumerate(self.fibers):
            for k, p in enumerate(f.points):
                if len(p) != d:
                    yield f"fiber[{i}].points[{k}]", f"must have {d} coordinates {want} in {where}, got {list(p)}"
                    break
            if d == 3 and f.boundary is not None:
                yield f"fiber[{i}].boundary", "fibers along the outline are 2D only; give a 3D fiber its points"
        if self.network is not None and self.network.basal_friction > 0 and not self.domain.has_basal_face:
            yield (
                "network.basal_friction",
                f"friction on the substrate needs a 3D domain with a basal face "
                f"(box, spread-cell, extruded), not a {shape}",
            )
        if self.network is not None and self.network.basal_contact != "friction" and not self.domain.has_basal_face:
            yield (
                "network.basal_contact",
                f"a substrate contact needs a 3D domain with a basal face (box, spread-cell, extruded), not a {shape}",
            )
        if d == 3 and self.network is not None and self.solver.method != "fem":
            yield (
                "solver.method",
                f'a 3D scene (domain.shape = "{shape}") runs on tetrahedra: '
                'use method = "fem" (the finite-difference solver is 2D only)',
            )

    # what physics runs: a scene switches on only what it needs
    @property
    def physics(self) -> dict[str, bool]:
        fibers = self.fibers
        return {
            "network": self.network is not None,
            "myosin_transport": self.myosin is not None,
            "fibers": bool(fibers),
            "bending": any(max(f.values("KB")) > 0 for f in fibers),
            "velocity_dependent_fiber_forces": any(f.velocity_dependent for f in fibers),
            "adhesion": any(f.adhesion is not None and f.adhesion.k > 0 for f in fibers),
            "ablation": any(e.ablate is not None for e in self.events),
            "remodelling": any(f.remodels for f in fibers),
            "breaking_bonds": any(f.adhesion is not None and f.adhesion.breaks for f in fibers),
        }
