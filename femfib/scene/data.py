"""Scenes: the validated, frozen description of one simulation.

A scene is a TOML file or the same nested dict in Python (see DESIGN.md, "Scene files").
`load_scene` turns either into a :class:`Scene`: frozen dataclasses with every default filled
in. Every check runs here, before anything is computed or written, and every error names the
scene key it is about (``network.mu``, ``fiber[1].KE``, ...).

Sweeps build variants with :func:`dataclasses.replace`; the dataclasses re-validate themselves
in ``__post_init__``, so a replaced value is checked too.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
from dataclasses import dataclass, field

from femfib.scene.checks import as_integer, as_number, as_string, choice, fail, nonnegative, positive

__all__ = [
    "Domain",
    "Network",
    "Spot",
    "Myosin",
    "Adhesion",
    "BoundaryPath",
    "Fiber",
    "Ablation",
    "Event",
    "Adaptive",
    "Time",
    "Solver",
    "Scene",
]


# ----------------------------------------------------------------------------- parts


DOMAIN_SHAPES_2D = ("rectangle", "disk", "ellipse", "polygon", "outline", "mask")
#: three-dimensional cells (femfib/meshes3d.py): a block, a ball, a spread cell (a 2D footprint under
#: a dome of given height, see meshes3d.spread_cell) and a 2D domain extruded to a thickness
DOMAIN_SHAPES_3D = ("box", "ball", "spread-cell", "extruded")
DOMAIN_SHAPES = DOMAIN_SHAPES_2D + DOMAIN_SHAPES_3D
SHAPE_KEYS = {
    "box": ("origin", "size"),
    "ball": ("center", "radius"),
    "spread-cell": ("footprint", "height", "rim", "layers"),
    "extruded": ("footprint", "thickness"),
    "rectangle": ("origin", "size"),
    "disk": ("center", "radius"),
    "ellipse": ("center", "semi_axes", "angle"),
    "polygon": ("points",),
    "outline": ("points", "file"),
    "mask": ("file", "pixel_size", "origin", "threshold", "invert"),  # see femfib/mask.py
}


@dataclass(frozen=True)
class Domain:
    """The cell outline Ω. Only the keys of the chosen shape are used."""

    shape: str = "rectangle"
    origin: tuple[float, float] = (0.0, 0.0)
    size: tuple[float, float] = (1.0, 1.0)
    center: tuple[float, float] = (0.5, 0.5)
    radius: float = 0.5
    semi_axes: tuple[float, float] = (0.5, 0.35)
    angle: float = 0.0  # ellipse rotation, radians
    points: tuple[tuple[float, float], ...] = ()
    file: str | None = None
    pixel_size: float = 1.0  # mask: side of a pixel in scene units
    threshold: float = 0.5  # mask: foreground is value > threshold (values scaled to [0, 1])
    invert: bool = False  # mask: foreground is value < threshold instead
    # 3D shapes (box: origin and size with three entries; ball: center with three and radius)
    footprint: Domain | None = None  # spread-cell, extruded: the 2D domain (any 2D shape)
    height: float | None = None  # spread-cell: the dome's top height above the basal face z = 0
    rim: float | None = None  # spread-cell: thickness at the outline (default 0.1 height)
    layers: int | None = None  # spread-cell: tetrahedra layers through the height (default from mesh_size)
    thickness: float | None = None  # extruded: the 2D domain spans z in [0, thickness]

    def __post_init__(self):
        choice("domain.shape", self.shape, DOMAIN_SHAPES)
        if self.shape in DOMAIN_SHAPES_3D:
            self._check_3d()
            return
        if self.shape == "rectangle":
            positive("domain.size[0]", self.size[0])
            positive("domain.size[1]", self.size[1])
        elif self.shape == "disk":
            positive("domain.radius", self.radius)
        elif self.shape == "ellipse":
            positive("domain.semi_axes[0]", self.semi_axes[0])
            positive("domain.semi_axes[1]", self.semi_axes[1])
        elif self.shape in ("polygon", "outline"):
            if self.file is None and len(self.points) < 3:
                fail("domain.points", f"a {self.shape} needs at least 3 points, got {len(self.points)}")
        elif self.shape == "mask":
            if not self.file:
                fail("domain.file", "a mask domain needs the image file (PNG or TIFF)")
            positive("domain.pixel_size", self.pixel_size)
            t = as_number("domain.threshold", self.threshold)
            if not 0 <= t < 1:
                fail("domain.threshold", f"must be in [0, 1) (image values are scaled to [0, 1]), got {t}")
            if not isinstance(self.invert, bool):
                fail("domain.invert", f"must be true or false, got {self.invert!r}")

    @property
    def is_rectangle(self) -> bool:
        return self.shape == "rectangle"

    @property
    def dimension(self) -> int:
        """2 for the planar shapes, 3 for box, ball, spread-cell and extruded."""
        return 3 if self.shape in DOMAIN_SHAPES_3D else 2

    @property
    def has_basal_face(self) -> bool:
        """True for the 3D shapes lying on a substrate (a face 'basal' at the bottom)."""
        return self.shape in ("box", "spread-cell", "extruded")

    def _check_3d(self):
        if self.shape == "box":
            if len(self.origin) == 2:  # the 2D default (0, 0): the box starts on z = 0
                object.__setattr__(self, "origin", (*self.origin, 0.0))
            if len(self.origin) != 3:
                fail("domain.origin", f"a box needs three entries [x, y, z], got {self.origin!r}")
            if len(self.size) != 3:
                fail("domain.size", f"a box needs three entries [width, depth, height], got {self.size!r}")
            for k in range(3):
                positive(f"domain.size[{k}]", self.size[k])
        elif self.shape == "ball":
            if len(self.center) != 3:
                fail("domain.center", f"a ball needs its centre [x, y, z], got {self.center!r}")
            positive("domain.radius", self.radius)
        else:
            fp = self.footprint
            if fp is None:
                fail(
                    "domain.footprint",
                    f"a {self.shape} domain needs its 2D footprint, "
                    'e.g. footprint = { shape = "polygon", points = [...] }',
                )
            if not isinstance(fp, Domain):
                fail("domain.footprint", f"must be a 2D domain table, got {fp!r}")
            if fp.dimension != 2:
                fail(
                    "domain.footprint.shape",
                    f"the footprint is a 2D shape ({', '.join(DOMAIN_SHAPES_2D)}), got '{fp.shape}'",
                )
            if self.shape == "spread-cell":
                if self.height is None:
                    fail("domain.height", "a spread-cell needs the height of its dome")
                h = positive("domain.height", self.height)
                if self.rim is not None:
                    r = positive("domain.rim", self.rim)
                    if r > h:
                        fail("domain.rim", f"must be <= height = {h}, got {r}")
                if self.layers is not None and as_integer("domain.layers", self.layers) < 1:
                    fail("domain.layers", f"must be >= 1, got {self.layers}")
            else:
                if self.thickness is None:
                    fail("domain.thickness", "an extruded domain needs its thickness")
                positive("domain.thickness", self.thickness)


@dataclass(frozen=True)
class Network:
    """The bulk actomyosin network: div σ + f = ζ u, σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ)."""

    mu: float = 0.6
    lam: float = 0.4
    zeta: float = 1.0
    basal_friction: float = 0.0  # 3D: friction k on the basal face, ∫_basal k u·v (besides ζ)
    # 3D: "friction" (the basal face has the friction k in every direction) or "no-penetration"
    # (the substrate is impenetrable: u·n = 0 there, friction k on the tangential part); None: the
    # domain's own (BASAL_CONTACT_DEFAULT: a spread or extruded cell sits on an impenetrable substrate)
    basal_contact: str | None = None

    def __post_init__(self):
        nonnegative("network.basal_friction", self.basal_friction)
        if self.basal_contact is not None:
            choice("network.basal_contact", self.basal_contact, BASAL_CONTACTS)
        positive("network.mu", self.mu)
        lam = as_number("network.lam", self.lam)
        if lam < 0:
            fail("network.lam", f"must be >= 0 (the second law of thermodynamics asks λ ≥ 0), got {lam}")
        positive("network.zeta", self.zeta)


BASAL_CONTACTS = ("friction", "no-penetration")
#: network.basal_contact when a scene gives none: a cell spread on glass (or an extruded one) does
#: not flow into its substrate; every other domain has the natural (friction, k = 0) condition
BASAL_CONTACT_DEFAULT = {"spread-cell": "no-penetration", "extruded": "no-penetration"}
SPOT_KINDS = ("gaussian", "uniform")


@dataclass(frozen=True)
class Spot:
    """One term of an initial myosin density.

    gaussian: amplitude · exp(−|x − center|² / width²)   (the paper's spot has width 0.1)
    uniform:  amplitude everywhere
    """

    kind: str = "gaussian"
    center: tuple[float, float] = (0.5, 0.5)
    width: float = 0.1
    amplitude: float = 1.0

    def __post_init__(self):
        choice("spot kind", self.kind, SPOT_KINDS)
        if self.kind == "gaussian":
            positive("gaussian.width", self.width)
        as_number("amplitude", self.amplitude)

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


@dataclass(frozen=True)
class Myosin:
    """Bound m and free b myosin: ∂m/∂t = −div(u m) − α m + β b,  ∂b/∂t = d0 Δb + α m − β b."""

    alpha: float = 1.0
    beta: float = 1.0
    d0: float = 0.001
    bound: tuple[Spot, ...] = ()
    free: tuple[Spot, ...] = ()
    from_file: str | None = None  # an .npz written by femfib (a saved m, b) to start from

    def __post_init__(self):
        nonnegative("myosin.alpha", self.alpha)
        nonnegative("myosin.beta", self.beta)
        nonnegative("myosin.d0", self.d0)


ADHESION_NODE_CHOICES = ("ends", "all")


@dataclass(frozen=True)
class Adhesion:
    """Springs of rest length zero tying nodes to their initial positions Z_j: F_j = −k (X_j − Z_j),
    divided by Δq when the adhesion runs along the whole length (nodes = "all")."""

    k: float = 100.0
    nodes: str | tuple[int, ...] = "ends"

    def __post_init__(self):
        nonnegative("adhesion.k", self.k)
        if isinstance(self.nodes, str):
            choice("adhesion.nodes", self.nodes, ADHESION_NODE_CHOICES)

    def node_indices(self, n_points: int) -> tuple[int, ...]:
        if self.nodes == "ends":
            return (0, n_points - 1)
        if self.nodes == "all":
            return tuple(range(n_points))
        return tuple(self.nodes)


FIBER_MOTIONS = ("no-slip", "slip")


@dataclass(frozen=True)
class BoundaryPath:
    """A fiber along the outline (scene key ``boundary = { from, to, offset }``): ∂Ω followed
    counter-clockwise from the boundary point nearest `start` ("from") to the one nearest `end`
    ("to"), at distance `offset` inside Ω; no from/to: the whole outline, a closed fiber.
    The fiber's points are this curve, resolved by load_scene (femfib/outline.py)."""

    offset: float = 0.05
    start: tuple[float, float] | None = None
    end: tuple[float, float] | None = None

    def __post_init__(self):
        positive("boundary.offset", self.offset)
        if (self.start is None) != (self.end is None):
            fail(
                f"boundary.{'from' if self.start is None else 'to'}",
                "give both from and to (a fiber along part of the outline), or neither (the whole outline)",
            )

    @property
    def closed(self) -> bool:
        return self.start is None


@dataclass(frozen=True)
class Fiber:
    """A stress fiber: a polyline of n_points Lagrangian nodes (paper, section 3 and appendix C)."""

    name: str = "fiber"
    points: tuple[tuple[float, float], ...] = ((0.125, 0.1), (0.875, 0.1))
    n_points: int = 60
    rest_length: float | None = None  # default: the initial length
    KE: float = 1.0
    KB: float = 0.0
    xi: float = 0.0
    Fs: float = 0.0
    v0: float = 15.0
    adhesion: Adhesion | None = None
    drag: float | None = None  # linear drag per node, for isolated fibers (no [network])
    closed: bool = False
    motion: str = "no-slip"
    radius: float | None = None  # physical radius a, for the slip law
    # a fiber along the outline: load_scene resolves it into points (and closed); scene_to_dict
    # writes the table back instead of the points. dataclasses.replace does not re-resolve: to move
    # such a fiber or change the domain under it, edit the table and load the scene again
    boundary: BoundaryPath | None = None

    def __post_init__(self):
        as_string("fiber.name", self.name)
        if not self.name or any(c in self.name for c in ",\n\"'") or ":" in self.name:
            fail("fiber.name", f"must be a non-empty name without ,:'\" or newlines, got {self.name!r}")
        if self.boundary is None and len(self.points) < 2:
            fail("fiber.points", f"needs at least 2 points, got {len(self.points)}")
        n = as_integer("fiber.n_points", self.n_points)
        if n < 3:
            fail("fiber.n_points", f"must be >= 3, got {n}")
        if self.rest_length is not None:
            positive("fiber.rest_length", self.rest_length)
        nonnegative("fiber.KE", self.KE)
        nonnegative("fiber.KB", self.KB)
        nonnegative("fiber.xi", self.xi)
        nonnegative("fiber.Fs", self.Fs)
        if self.Fs > 0:
            positive("fiber.v0", self.v0)
        if self.drag is not None:
            positive("fiber.drag", self.drag)
        choice("fiber.motion", self.motion, FIBER_MOTIONS)
        if self.radius is not None:
            positive("fiber.radius", self.radius)
        if self.motion == "slip" and self.radius is None:
            fail("fiber.radius", "the slip motion law needs the fiber's physical radius")
        if self.adhesion is not None and not isinstance(self.adhesion.nodes, str):
            for i in self.adhesion.nodes:
                if not 0 <= i < n:
                    fail("fiber.adhesion.nodes", f"node {i} is outside 0..{n - 1}")

    @property
    def velocity_dependent(self) -> bool:
        """True when the fiber force depends on the fiber velocity (Kelvin–Voigt or force–velocity)."""
        return self.xi > 0 or (self.Fs > 0 and math.isfinite(self.v0))


@dataclass(frozen=True)
class Ablation:
    """Cut fiber `fiber` between nodes after_node and after_node + 1 (0-based); ``remove`` more
    nodes after after_node go with the cut (a wider cut: the gap is remove + 1 segments)."""

    fiber: str = ""
    after_node: int = 0
    remove: int = 0

    def __post_init__(self):
        if self.remove < 0:
            fail("ablate.remove", f"must be >= 0, got {self.remove}")


@dataclass(frozen=True)
class Event:
    time: float = 0.0
    ablate: Ablation | None = None

    def __post_init__(self):
        nonnegative("event.time", self.time)
        if self.ablate is None:
            fail("event", "an event needs an action (ablate = { fiber, after_node })")


#: the default tolerance of the adaptive step, chosen on the flagship (FD 128², studies/bench_flagship.py
#: --work-precision): the cut piece's τ_L comes out above the fixed dt = 1e-3 run's by 1.4 % at 1e-4,
#: 1.0 % at 5e-5 and 0.9 % at 4e-5 (first order: the error goes as tol^½); its final length within
#: 0.01 % at all three. (5e-5 until the coupling was solved to a fiftieth of tol: the rejections its
#: error set off had shortened the steps.)
ADAPTIVE_TOL = 4e-5


@dataclass(frozen=True)
class Adaptive:
    """Error-controlled time step (``time.adaptive``): the local error of each step, estimated from
    the fiber positions and the bound myosin, is kept below ``tol`` (relative to the domain size
    for positions, to max m for myosin); a step above it is rejected and retried smaller. ``time.dt``
    is the first step (and the step after an event); dt_min/dt_max bound the step (defaults:
    dt·1e-6 and 0.1)."""

    tol: float = ADAPTIVE_TOL
    dt_min: float | None = None
    dt_max: float | None = None

    def __post_init__(self):
        positive("adaptive.tol", self.tol)
        if self.dt_min is not None:
            positive("adaptive.dt_min", self.dt_min)
        if self.dt_max is not None:
            positive("adaptive.dt_max", self.dt_max)
        if self.dt_min is not None and self.dt_max is not None and self.dt_max < self.dt_min:
            fail("adaptive.dt_max", f"must be >= dt_min = {self.dt_min}, got {self.dt_max}")


@dataclass(frozen=True)
class Time:
    dt: float = 1e-3
    end: float = 1.0
    save_every: float | None = None  # default: every step
    steady_tol: float | None = None  # stop when max|m(t) − m(t − steady_window)| / max|m| < tol
    steady_window: float = 0.2
    adaptive: Adaptive | None = None  # None: the fixed step dt

    def __post_init__(self):
        positive("time.dt", self.dt)
        nonnegative("time.end", self.end)
        if self.save_every is not None:
            positive("time.save_every", self.save_every)
        if self.steady_tol is not None:
            positive("time.steady_tol", self.steady_tol)
        positive("time.steady_window", self.steady_window)
        if not math.isfinite(self.end / self.dt):
            fail("time.end", f"end / dt = {self.end:g} / {self.dt:g} is not a finite number of steps")
        if self.adaptive is not None:
            a = self.adaptive
            if a.dt_min is not None and a.dt_min > self.dt:
                fail("time.adaptive.dt_min", f"must be <= the first step time.dt = {self.dt}, got {a.dt_min}")
            if a.dt_max is not None and a.dt_max < self.dt:
                fail("time.adaptive.dt_max", f"must be >= the first step time.dt = {self.dt}, got {a.dt_max}")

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


SOLVER_METHODS = ("fem", "fd")
COUPLINGS = ("auto", "explicit", "fpi", "implicit")
STIFF_FORCE_TREATMENTS = ("auto", "explicit", "implicit", "trapezoidal")
IMPLICIT_SOLVERS = ("auto", "direct", "krylov")
TOL_MEASURES = ("position", "velocity")


@dataclass(frozen=True)
class Solver:
    method: str = "fd"
    mesh_size: float = 0.03  # fem
    order: int = 2  # fem velocity order
    myosin_order: int = 0  # fem bound-myosin DG order (0: P0, 1: P1-DG)
    fiber_mesh_size: float | None = None  # fem: mesh size near fibers (default: mesh_size)
    mesh_file: str | None = None  # fem: a gmsh .msh file to use instead of meshing the domain
    grid: int = 64  # fd: cells along the longer side
    coupling: str = "auto"
    # elastic, bending, adhesion and stall forces: "explicit" (at Xⁿ, the paper's scheme),
    # "implicit" (linearised backward Euler F(Xⁿ⁺¹) ≈ F(Xⁿ) + dt J U: first order, L-stable) or
    # "trapezoidal" (F at Xⁿ + ½ dt U: linearised trapezoidal rule, second order, A-stable);
    # the last two with coupling = "implicit" (or "explicit")
    stiff_forces: str = "auto"
    tol: float = 1e-5
    max_iterations: int = 200
    # coupling = "implicit": "direct" (Newton on a stored dense mobility, 2N solves to set up),
    # "krylov" (matrix-free GMRES in fiber space, no dense mobility) or "auto" (the cheaper of the
    # two by measured wall time over the first steps)
    implicit_solver: str = "auto"
    # FPI's stopping test: "position" (relative change of Xⁿ⁺¹, the paper's text) or "velocity"
    # (|U⁽ᵐ⁾ − U⁽ᵐ⁻¹⁾| / |U⁽ᵐ⁾|, the authors' MATLAB code)
    tol_measure: str = "position"
    # BLAS threads while steps are computed (femfib.threads: more than one slows small BLAS calls
    # and the solves beside them on a busy machine; raise it for large dense direct mobilities)
    blas_threads: int = 1

    def __post_init__(self):
        choice("solver.method", self.method, SOLVER_METHODS)
        positive("solver.mesh_size", self.mesh_size)
        if self.fiber_mesh_size is not None:
            positive("solver.fiber_mesh_size", self.fiber_mesh_size)
        if as_integer("solver.order", self.order) not in (1, 2):
            fail("solver.order", f"must be 1 or 2, got {self.order}")
        if as_integer("solver.myosin_order", self.myosin_order) not in (0, 1):
            fail("solver.myosin_order", f"must be 0 or 1, got {self.myosin_order}")
        g = as_integer("solver.grid", self.grid)
        if g < 8:
            fail("solver.grid", f"must be >= 8 cells, got {g}")
        choice("solver.coupling", self.coupling, COUPLINGS)
        choice("solver.stiff_forces", self.stiff_forces, STIFF_FORCE_TREATMENTS)
        if self.stiff_forces not in ("explicit", "auto") and self.coupling == "fpi":
            fail(
                "solver.stiff_forces",
                'implicit stiff forces need coupling = "implicit" (or "explicit"): '
                "the fixed-point iteration diverges on them",
            )
        positive("solver.tol", self.tol)
        choice("solver.implicit_solver", self.implicit_solver, IMPLICIT_SOLVERS)
        choice("solver.tol_measure", self.tol_measure, TOL_MEASURES)
        if as_integer("solver.max_iterations", self.max_iterations) < 1:
            fail("solver.max_iterations", f"must be >= 1, got {self.max_iterations}")
        if as_integer("solver.blas_threads", self.blas_threads) < 1:
            fail("solver.blas_threads", f"must be >= 1, got {self.blas_threads}")


@dataclass(frozen=True)
class Scene:
    name: str = "scene"
    domain: Domain = field(default_factory=Domain)
    network: Network | None = None
    myosin: Myosin | None = None
    fibers: tuple[Fiber, ...] = ()
    events: tuple[Event, ...] = ()
    time: Time = field(default_factory=Time)
    solver: Solver = field(default_factory=Solver)
    source: str | None = None  # where the scene was read from, if a file

    def __post_init__(self):
        if self.network is not None and self.network.basal_contact is None:  # the domain's default
            contact = BASAL_CONTACT_DEFAULT.get(self.domain.shape, "friction")
            object.__setattr__(self, "network", dataclasses.replace(self.network, basal_contact=contact))
        if self.myosin is None and not self.fibers:
            fail("myosin", "scene has nothing to simulate: give it a [myosin] table or at least one [[fiber]]")
        if self.myosin is not None and self.network is None:
            fail("myosin", "bound myosin is carried by the network: a scene with [myosin] needs a [network]")
        names = [f.name for f in self.fibers]
        for i, f in enumerate(self.fibers):
            if names.count(f.name) > 1:
                fail(f"fiber[{i}].name", f"fiber name '{f.name}' is used more than once")
            if self.network is None and f.drag is None:
                fail(f"fiber[{i}].drag", "an isolated fiber (scene without [network]) needs a linear drag per node")
        if (
            self.time.adaptive is not None
            and self.solver.coupling == "explicit"
            and self.network is not None
            and any(f.velocity_dependent for f in self.fibers)
        ):
            fail(
                "time.adaptive",
                "the lagged explicit coupling cannot be error-controlled: with velocity-dependent "
                "fiber forces (xi, Fs/v0) its instability does not shrink with the time step; use "
                'solver.coupling = "implicit" (or "fpi")',
            )
        self._check_dimension()
        if self.network is not None and self.solver.method == "fd" and not self.domain.is_rectangle:
            fail(
                "solver.method",
                f'the finite-difference solver needs a rectangle, not a {self.domain.shape}; use method = "fem"',
            )
        for i, ev in enumerate(self.events):
            if ev.ablate is not None:
                if ev.ablate.fiber not in names:
                    hint = difflib.get_close_matches(ev.ablate.fiber, names, n=1)
                    extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                    fail(f"event[{i}].ablate.fiber", f"no fiber named '{ev.ablate.fiber}'{extra}")
                fib = self.fibers[names.index(ev.ablate.fiber)]
                last = fib.n_points - 1 if fib.closed else fib.n_points - 2
                if not 0 <= ev.ablate.after_node <= last:
                    fail(
                        f"event[{i}].ablate.after_node",
                        f"must be in 0..{last} for fiber '{fib.name}', got {ev.ablate.after_node}",
                    )
                room = fib.n_points - 1 if fib.closed else fib.n_points - 2 - ev.ablate.after_node
                if ev.ablate.remove > room:
                    fail(
                        f"event[{i}].ablate.remove",
                        f"fiber '{fib.name}' has only {room} node(s) to remove "
                        f"after node {ev.ablate.after_node}, got {ev.ablate.remove}",
                    )

    @property
    def dimension(self) -> int:
        """The scene's space dimension: 2, or 3 for a box, ball, spread-cell or extruded domain."""
        return self.domain.dimension

    def _check_dimension(self):
        d, shape = self.domain.dimension, self.domain.shape
        where = f'a {d}D scene (domain.shape = "{shape}")'
        want = "[x, y, z]" if d == 3 else "[x, y]"
        if self.myosin is not None:
            for part in ("bound", "free"):
                for j, s in enumerate(getattr(self.myosin, part)):
                    if s.kind == "gaussian" and len(s.center) != d:
                        fail(
                            f"myosin.{part}[{j}].gaussian.center",
                            f"must have {d} coordinates {want} in {where}, got {list(s.center)}",
                        )
        for i, f in enumerate(self.fibers):
            for k, p in enumerate(f.points):
                if len(p) != d:
                    fail(f"fiber[{i}].points[{k}]", f"must have {d} coordinates {want} in {where}, got {list(p)}")
            if d == 3 and f.boundary is not None:
                fail(f"fiber[{i}].boundary", "fibers along the outline are 2D only; give a 3D fiber its points")
        if self.network is not None and self.network.basal_friction > 0 and not self.domain.has_basal_face:
            fail(
                "network.basal_friction",
                f"friction on the substrate needs a 3D domain with a basal face "
                f"(box, spread-cell, extruded), not a {shape}",
            )
        if self.network is not None and self.network.basal_contact != "friction" and not self.domain.has_basal_face:
            fail(
                "network.basal_contact",
                f"a substrate contact needs a 3D domain with a basal face (box, spread-cell, extruded), not a {shape}",
            )
        if d == 3 and self.network is not None and self.solver.method != "fem":
            fail(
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
            "bending": any(f.KB > 0 for f in fibers),
            "velocity_dependent_fiber_forces": any(f.velocity_dependent for f in fibers),
            "adhesion": any(f.adhesion is not None and f.adhesion.k > 0 for f in fibers),
            "ablation": any(e.ablate is not None for e in self.events),
        }
