"""Quantities with units in a scene, and the ``[units]`` table of reference scales.

The model is nondimensional (the paper's section 2.1 and its table of scales). With a length scale R,
a time scale T = ζR²/(M m0) and a force scale f0 = M m0 R^(d−1) (d the space dimension; f0 = M m0 R
in 2D) every quantity Q of dimension length^a · time^b · force^c is stored as

    Q_model = Q / (R^a T^b f0^c)

so that, in 2D, x → R x, u → (R/T) u, t → T t, μ_model = μ/(ζR²) = μ/(f0 T/R), ζ_model = ζ/(f0 T/R³),
K_E/f0, K_B/(f0 R²), ξ/(ζR³) = ξ/(f0 T), F_s/f0, v0 T, k_adh R/f0 (along the whole length, nodes =
"all": k_adh/f0), α T, β T, d0 T/R². Bound and free myosin are in units of m0 (``myosin``, optional).

``[units]`` gives three of ``length`` (R), ``time`` (T), ``force`` (f0), ``zeta`` (the physical ζ: the
scale f0 T/R^(d+1)) and ``stress`` (M m0: f0/R^(d−1)), independent of each other, and optionally
``myosin`` (m0). A scene key may then be a string with units (``"25 um"``, ``"2 s"``, ``"5 pN"``): it
is converted to the model's value here, before the scene is validated, so every check applies to
the converted value. A plain number is the model's (dimensionless) value, as without ``[units]``.
A quantity of the wrong dimension is refused naming the key and both dimensions; a dimensionless
key (``domain.angle``) takes angle units (``"30 deg"``) with or without ``[units]``.

Each scene key's dimension is declared once, in :data:`DIMENSIONS` (a key that is a number with a
dimension and is not declared there cannot be given with units; a test checks that every such key
of the schema is declared).
"""

from __future__ import annotations

import functools
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = [
    "Units",
    "Dimension",
    "DIMENSIONS",
    "DIMENSIONLESS",
    "MYOSIN_KEYS",
    "SCALE_KEYS",
    "apply_units",
    "dimension_of",
    "units_of_table",
    "unit_registry",
]


@dataclass(frozen=True)
class Dimension:
    """A quantity's dimension length^a · time^b · force^c; `name` says what it is ("a length")."""

    name: str
    length: int = 0
    time: int = 0
    force: int = 0

    @property
    def exponents(self) -> tuple[int, int, int]:
        return (self.length, self.time, self.force)

    def text(self) -> str:
        return dimension_text(self.exponents)


def dimension_text(e) -> str:
    """[force·time/length], [length²/time], [1/time], [dimensionless]."""
    names = ("force", "length", "time")
    e = (e[2], e[0], e[1])
    num = [(n, p) for n, p in zip(names, e) if p > 0]
    den = [(n, -p) for n, p in zip(names, e) if p < 0]
    if not num and not den:
        return "[dimensionless]"
    sup = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
    part = lambda xs: "·".join(n + (str(p).translate(sup) if p != 1 else "") for n, p in xs)
    text = part(num) if num else "1"
    if den:
        text += "/" + (part(den) if len(den) == 1 else f"({part(den)})")
    return f"[{text}]"


def scale_text(e) -> str:
    """The model's scale of a dimension in f0, R, T: ``f0·T/R``."""
    names = ("f0", "R", "T")
    e = (e[2], e[0], e[1])
    sup = str.maketrans("0123456789", "⁰¹²³⁴⁵⁶⁷⁸⁹")
    num = [n + (str(p).translate(sup) if p != 1 else "") for n, p in zip(names, e) if p > 0]
    den = [n + (str(-p).translate(sup) if p != -1 else "") for n, p in zip(names, e) if p < 0]
    text = "·".join(num) if num else "1"
    return text + ("/" + "·".join(den) if den else "")


LENGTH = Dimension("a length", 1)
TIME = Dimension("a time", 0, 1)
RATE = Dimension("a rate", 0, -1)
VELOCITY = Dimension("a velocity", 1, -1)
DIFFUSIVITY = Dimension("a diffusivity", 2, -1)
FORCE = Dimension("a force", 0, 0, 1)
ANGLE = Dimension("an angle (dimensionless, radians)")


def viscosity(d: int) -> Dimension:
    return Dimension(f"a {d}D viscosity", -(d - 1), 1, 1)


def drag(d: int) -> Dimension:
    return Dimension(f"a {d}D drag coefficient", -(d + 1), 1, 1)


def stress(d: int) -> Dimension:
    return Dimension(f"a {d}D stress", -(d - 1), 0, 1)


#: the dimension of each scene key that has one (indices dropped: fiber.KE stands for fiber[i].KE; a
#: footprint's keys are the domain's); a callable takes (the space dimension, the table holding the key)
DIMENSIONS: dict[str, Any] = {
    **{
        f"domain.{k}": LENGTH
        for k in ("origin", "size", "center", "radius", "semi_axes", "points", "pixel_size", "height", "rim")
    },
    "domain.thickness": LENGTH,
    "domain.angle": ANGLE,
    "domain.pins": LENGTH,
    "domain.protrusion.speed": VELOCITY,
    "domain.protrusion.center": LENGTH,
    "domain.protrusion.width": LENGTH,
    "network.mu": lambda d, t: viscosity(d),
    "network.lam": lambda d, t: viscosity(d),
    "network.zeta": lambda d, t: drag(d),
    "network.basal_friction": Dimension("a friction per area (3D)", -3, 1, 1),
    "myosin.alpha": RATE,
    "myosin.beta": RATE,
    "myosin.d0": DIFFUSIVITY,
    "myosin.bound.gaussian.center": LENGTH,
    "myosin.bound.gaussian.width": LENGTH,
    "myosin.free.gaussian.center": LENGTH,
    "myosin.free.gaussian.width": LENGTH,
    "fiber.points": LENGTH,
    "fiber.rest_length": LENGTH,
    "fiber.KE": FORCE,
    "fiber.KB": Dimension("a bending modulus", 2, 0, 1),
    "fiber.xi": Dimension("a fiber viscosity", 0, 1, 1),
    "fiber.Fs": FORCE,
    "fiber.v0": Dimension("a free velocity per unit length", 0, -1),
    # adhesion springs at nodes: force per displacement; along the whole length (F = −k (X − Z)/Δq): a force
    "fiber.adhesion.k": lambda d, t: (
        FORCE if isinstance(t, Mapping) and t.get("nodes") == "all" else Dimension("a spring constant", -1, 0, 1)
    ),
    "fiber.drag": Dimension("a drag per node", -1, 1, 1),
    "fiber.KM": FORCE,
    "fiber.turnover": TIME,
    "fiber.adhesion.rupture_force": FORCE,
    "fiber.adhesion.rebinding_rate": RATE,
    "fiber.reinforcement.threshold": FORCE,
    "fiber.reinforcement.growth": RATE,
    "fiber.reinforcement.decay": RATE,
    "domain.tension": FORCE,  # a 2D outline's line tension: a force (the traction −γ κ n, a force per length)
    "fiber.radius": LENGTH,
    "fiber.boundary.offset": LENGTH,
    "fiber.boundary.from": LENGTH,
    "fiber.boundary.to": LENGTH,
    "event.time": TIME,
    "time.dt": TIME,
    "time.end": TIME,
    "time.save_every": TIME,
    "time.steady_window": TIME,
    "time.adaptive.dt_min": TIME,
    "time.adaptive.dt_max": TIME,
    "solver.mesh_size": LENGTH,
    "solver.fiber_mesh_size": LENGTH,
}
#: spot amplitudes: densities in units of m0 ([units] myosin)
MYOSIN_KEYS = ("myosin.bound.gaussian.amplitude", "myosin.bound.uniform.amplitude",
               "myosin.free.gaussian.amplitude", "myosin.free.uniform.amplitude")  # fmt: skip

#: the keys that are numbers without a dimension (tolerances, fractions): never converted
DIMENSIONLESS = (
    "domain.threshold",
    "time.steady_tol",
    "time.adaptive.tol",
    "solver.tol",
    "solver.remesh_quality",
    "fiber.reinforcement.max_factor",
    "fiber.reinforcement.min_factor",
)

#: the reference scales [units] may give, with their dimensions (d: the space dimension)
SCALE_KEYS = {
    "length": lambda d: LENGTH,
    "time": lambda d: TIME,
    "force": lambda d: FORCE,
    "zeta": drag,
    "stress": stress,
}


@functools.cache
def unit_registry():
    """pint's registry (made once: it takes a fraction of a second)."""
    import pint

    return pint.UnitRegistry()


def _pint_dims(e) -> Any:
    u = unit_registry()
    return (u.meter ** e[0] * u.second ** e[1] * u.newton ** e[2]).dimensionality


def _exponents(q) -> tuple[int, int, int] | None:
    """(length, time, force) exponents of a pint quantity, None if not made of those."""
    dims = dict(q.dimensionality)
    if set(dims) - {"[length]", "[time]", "[mass]"}:
        return None
    m, t, l = dims.get("[mass]", 0), dims.get("[time]", 0), dims.get("[length]", 0)
    e = (l - m, t + 2 * m, m)
    return e if all(float(x).is_integer() for x in e) else None


def quantity(text: str):
    """A pint quantity of a scene string ("50 um", "0.1 nN/um"); ValueError with one clear reason."""
    u = unit_registry()
    try:
        q = u.Quantity(text)
    except Exception as e:  # noqa: BLE001 - pint raises several kinds for a bad string
        raise ValueError(f"'{text}' cannot be read as a quantity with units ({e})") from None
    if not isinstance(q, u.Quantity) or not math.isfinite(float(q.magnitude)):
        raise ValueError(f"'{text}' is not a finite quantity")
    return q


def _dimension_of_quantity(q) -> str:
    e = _exponents(q)
    return dimension_text(e) if e is not None else str(q.dimensionality)


def _rounded(v: float) -> float:
    """v to 15 significant digits: a conversion's round-off (150.00000000000003) is not the model's value."""
    return float(f"{v:.15g}")


def _short(q) -> str:
    q = q.to_compact()
    return f"{q.magnitude:.6g} {q.units:~P}".strip()


@dataclass(frozen=True)
class Units:
    """A scene's reference scales, as its ``[units]`` table gives them (key → the string).

    ``conversions``: (key, as given, the model's value, the scale divided by) of each quantity the
    scene gave with units, in the order found (not part of equality: a scene read back from its
    resolved file, whose values are the model's, is the same scene)."""

    table: tuple[tuple[str, str], ...]
    dimension: int = 2
    conversions: tuple[tuple[str, str, Any, str], ...] = field(default=(), compare=False)

    @property
    def given(self) -> dict[str, str]:
        return dict(self.table)

    @functools.cached_property
    def scales(self) -> dict[str, Any]:
        """R, T, f0 (and m0 if given) as pint quantities, solved from the three scales given."""
        import numpy as np

        given = {k: quantity(v) for k, v in self.table if k in SCALE_KEYS}
        keys = list(given)
        M = np.array([SCALE_KEYS[k](self.dimension).exponents for k in keys], float)
        # R, T, f0 as products of powers of the given scales (whole or simple rational powers: exact
        # where the scales are R, T and f0 themselves)
        inv = np.round(np.linalg.inv(M), 12)  # row i: the powers of the given scales making base i
        R, T, F = (
            functools.reduce(lambda a, b: a * b, (given[k] ** float(p) for k, p in zip(keys, row) if p != 0))
            for row in inv
        )
        units = self.display_units
        out = {
            "R": R.to(units["length"]),
            "T": T.to(units["time"]),
            "f0": F.to(units["force"]),
        }
        if "myosin" in self.given:
            out["m0"] = quantity(self.given["myosin"])
        return out

    @functools.cached_property
    def display_units(self) -> dict[str, Any]:
        """The units outputs are written in: the length, time and force entries' own units where
        given (``"50 um"``: µm), else µm, s and pN."""
        u = unit_registry()
        g = self.given
        pick = lambda k, default: quantity(g[k]).units if k in g else u.Unit(default)
        return {"length": pick("length", "um"), "time": pick("time", "s"), "force": pick("force", "pN")}

    def scale(self, e) -> Any:
        """The model's scale R^a T^b f0^c of a dimension (a, b, c), in the display units."""
        s = self.scales
        q = s["R"] ** e[0] * s["T"] ** e[1] * s["f0"] ** e[2]
        u = self.display_units
        target = functools.reduce(
            lambda a, b: a * b,
            (u[k] ** p for k, p in zip(("length", "time", "force"), e) if p),
            unit_registry().dimensionless,
        )
        return q.to(target)

    def factor(self, e) -> tuple[float, str]:
        """(the number a model value of dimension e is multiplied by, the unit it is then in)."""
        q = self.scale(e)
        return float(q.magnitude), f"{q.units:~P}"

    def comment_lines(self) -> list[str]:
        """What each conversion did, as ``femfib check`` prints it above the scene."""
        s = self.scales
        lines = [
            "units: the scene's reference scales "
            + ", ".join(f"{k} = {v}" for k, v in self.table)
            + f": R = {_short(s['R'])}, T = {_short(s['T'])}, f0 = {_short(s['f0'])}"
            + (f", m0 = {_short(s['m0'])}" if "m0" in s else ""),
        ]
        groups: list[list] = []  # the entries of one array (points, a centre) on one line
        for key, text, value, how in self.conversions:
            base = re.sub(r"(\[\d+\])+$", "", key)
            if groups and groups[-1][0] == base and groups[-1][3] == how and base != key:
                groups[-1][1].append(text)
                groups[-1][2].append(value)
            else:
                groups.append([base if base != key else key, [text], [value], how, base != key])
        for key, texts, values, how, many in groups:
            given = f"[{', '.join(texts)}]" if many else texts[0]
            got = f"[{', '.join(f'{v:.6g}' for v in values)}]" if many else f"{values[0]:.6g}"
            lines.append(f"units: {key} = {given} -> {got} (÷ {how})")
        return lines


def units_of_table(scene: Mapping) -> Units | None:
    """The Units of a scene's data (a resolved scene.toml read back) with a [units] table, else None."""
    table = scene.get("units") if isinstance(scene, Mapping) else None
    if not isinstance(table, Mapping):
        return None
    return Units(table=tuple((str(k), str(v)) for k, v in table.items()), dimension=_dimension_of_scene(scene))


def _lookup(path: tuple) -> str:
    names = [p for p in path if isinstance(p, str)]
    if names and names[0] in ("fibers", "events"):
        names[0] = names[0][:-1]
    if len(names) >= 2 and names[0] == "domain" and names[1] == "footprint":
        names = ["domain", *names[2:]]
    return ".".join(names)


def _key(path: tuple) -> str:
    out = ""
    for p in path:
        out += f"[{p}]" if isinstance(p, int) else (f".{p}" if out else p)
    return out


def dimension_of(path: tuple, table: Any, d: int) -> Dimension | str | None:
    """The dimension of the key at `path` (a Dimension, "myosin" for a density, None: none declared)."""
    name = _lookup(path)
    if name in MYOSIN_KEYS:
        return "myosin"
    dim = DIMENSIONS.get(name)
    return dim(d, table) if callable(dim) else dim


def _has_strings(v) -> bool:
    if isinstance(v, str):
        return True
    if isinstance(v, Mapping):
        return any(_has_strings(x) for x in v.values())
    if isinstance(v, (list, tuple)):
        return any(_has_strings(x) for x in v)
    return False


def _dimension_of_scene(data: Mapping) -> int:
    dom = data.get("domain")
    shape = dom.get("shape") if isinstance(dom, Mapping) else None
    return 3 if shape in ("box", "ball", "spread-cell", "extruded") else 2


def _table_problems(table: Any, d: int) -> list[tuple[str, str]]:
    if not isinstance(table, Mapping):
        return [("units", f"must be a table of reference scales, got {type(table).__name__} {table!r}")]
    out = []
    known = (*SCALE_KEYS, "myosin")
    for k, v in table.items():
        if k not in known:
            out.append((f"units.{k}", f"unknown key; known keys here: {', '.join(known)}"))
            continue
        if not isinstance(v, str):
            out.append((f"units.{k}", f'must be a quantity with units such as "50 um", got {v!r}'))
            continue
        try:
            q = quantity(v)
        except ValueError as e:
            out.append((f"units.{k}", str(e)))
            continue
        if k == "myosin":
            continue
        want = SCALE_KEYS[k](d)
        if q.dimensionality != _pint_dims(want.exponents):
            out.append(
                (f"units.{k}", f"{v} has the dimension {_dimension_of_quantity(q)}, {want.name} needs {want.text()}")
            )
        elif not q.magnitude > 0:
            out.append((f"units.{k}", f"a scale must be > 0, got {v}"))
    if out:
        return out
    scales = [k for k in table if k in SCALE_KEYS]
    if len(scales) != 3:
        return [
            (
                "units",
                f"give three reference scales: three of {', '.join(SCALE_KEYS)} (such as length, time and force, "
                f"or length, zeta and stress); got {len(scales)}" + (f" ({', '.join(scales)})" if scales else ""),
            )
        ]
    import numpy as np

    M = np.array([SCALE_KEYS[k](d).exponents for k in scales], float)
    if abs(np.linalg.det(M)) < 1e-9:
        return [
            (
                "units",
                f"{', '.join(scales)} do not fix a length, a time and a force together "
                f"(one follows from the others); replace one of them by another of {', '.join(SCALE_KEYS)}",
            )
        ]
    return []


def apply_units(data: Mapping) -> tuple[Mapping, Units | None, list[tuple[str, str]], set[str]]:
    """(the scene data with every quantity given with units converted to the model's value, the
    scene's Units (None without a [units] table), the problems found, (key, reason) each, and the keys
    whose problems these are). A bad quantity is left as it was given: the schema refuses it too, and
    those keys' schema errors are the same errors said less well (parse_scene drops them)."""
    has_table = isinstance(data, Mapping) and "units" in data
    if not has_table and not _has_strings({k: v for k, v in data.items() if k != "name"}):
        return data, None, [], set()
    d = _dimension_of_scene(data)
    problems: list[tuple[str, str]] = []
    units = None
    if has_table:
        problems += _table_problems(data["units"], d)
        if problems:
            return data, None, problems, {"units"}
        units = Units(table=tuple((str(k), str(v)) for k, v in data["units"].items()), dimension=d)
    conversions: list[tuple[str, str, Any, str]] = []
    unscaled: list[str] = []  # quantities with units in a scene without [units]
    left: list[str] = []  # their keys (the problem is the table's: their own schema errors say nothing more)

    def convert(v, path, table, dim):
        """A value (a number, a string, or a list of them) of the key at path, converted."""
        if isinstance(v, (list, tuple)):
            return [convert(x, (*path, i), table, dim) for i, x in enumerate(v)]
        if not isinstance(v, str):
            return v
        key = _key(path)
        try:
            q = quantity(v)
        except ValueError as e:
            problems.append((key, f'must be a number, or a quantity with units such as "25 um"; {e}'))
            return v
        if dim == "myosin":
            if units is None or "m0" not in units.scales:
                problems.append((key, f"{v} is a density with units: give the density scale m0 as [units] myosin"))
                return v
            m0 = units.scales["m0"]
            if q.dimensionality != m0.dimensionality:
                problems.append((key, f"{v} is not a density like the density scale m0 = {m0} ([units] myosin)"))
                return v
            value = _rounded(float((q / m0).to("").magnitude))
            conversions.append((key, v, value, "m0"))
            return value
        want = _pint_dims(dim.exponents)
        if q.dimensionality != want:
            hint = ""
            if dim.name.startswith("a 2D viscosity") and _exponents(q) == (-2, 1, 1):
                hint = ' (a 3D viscosity such as Pa·s times the network\'s thickness, e.g. "1e3 Pa*s*um")'
            got = _dimension_of_quantity(q)
            problems.append((key, f"{v} has the dimension {got}, {dim.name} needs {dim.text()}{hint}"))
            return v
        if dim.exponents == (0, 0, 0):
            value = float(q.to("radian").magnitude) if str(q.units) != "dimensionless" else float(q.magnitude)
            conversions.append((key, v, value, "1"))
            return value
        if units is None:
            unscaled.append(f"{key} = {v}")
            left.append(key)
            return v
        value = _rounded(float((q / units.scale(dim.exponents)).to("").magnitude))
        conversions.append((key, v, value, scale_text(dim.exponents)))
        return value

    def walk(v, path):
        if isinstance(v, Mapping):
            return {k: walk(x, (*path, k)) if isinstance(x, (Mapping, list, tuple)) else leaf(v, x, (*path, k))
                    for k, x in v.items()}  # fmt: skip
        if isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v):
            return [walk(x, (*path, i)) for i, x in enumerate(v)]
        return leaf(None, v, path)

    def leaf(table, v, path):
        if not _has_strings(v):
            return v
        dim = dimension_of(path, table, d)
        if dim is None:
            return v  # not a quantity: the schema says what it must be
        return convert(v, path, table, dim)

    out = {}
    for k, v in data.items():
        if k in ("units", "name"):
            continue
        if isinstance(v, Mapping) or (isinstance(v, (list, tuple)) and v and all(isinstance(x, Mapping) for x in v)):
            out[k] = walk(v, (k,))
        else:
            out[k] = v
    if "name" in data:
        out = {"name": data["name"], **out}
    if unscaled:
        more = f", and {len(unscaled) - 1} more" if len(unscaled) > 1 else ""
        problems.insert(
            0,
            (
                "units",
                f"the scene gives quantities with units ({unscaled[0]}{more}) but no [units] table of the "
                'reference scales to convert them by: add one, e.g. [units] length = "50 um", time = "10 s", '
                'force = "1 nN"',
            ),
        )
    if units is None and not conversions and not problems:  # nothing had units: the data as given
        return data, None, [], set()
    if units is not None:
        units = Units(table=units.table, dimension=d, conversions=tuple(conversions))
    return out, units, problems, {k for k, _ in problems} | set(left)
