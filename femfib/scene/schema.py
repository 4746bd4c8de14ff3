"""The scene file, declared once: every key's type, bounds, default and one-line description.

One pydantic model per table of a scene file, named and nested as in the TOML (:class:`SceneFile` at
the top; ``fiber``, ``event``, ``boundary.from``). Three things are made from these declarations:

- reading: :func:`femfib.scene.parse_scene` validates a file or dict against :class:`SceneFile` and
  reports every error at once, one line each naming its key
  (``scene key 'fiber[0].KE': must be >= 0, got -1.0``; :func:`problems` makes the lines);
- the frozen dataclasses of :mod:`femfib.scene.data` take their fields and defaults from these models
  and check themselves against them, so ``dataclasses.replace`` goes through the same rules;
- :func:`json_schema`, the JSON Schema of a scene file (``femfib schema``) that editors and the docs read.

Adding a key is one line in its table below (and, for a domain key, its shapes in SHAPE_KEYS); adding
a choice is one word in its ``Literal``. Checks within a table that involve several keys are the
table's :meth:`Table.rules`; checks across tables (a fiber an event names, the dimension of points,
FD needing a rectangle) belong to :class:`femfib.scene.data.Scene`.
"""

from __future__ import annotations

import difflib
import functools
import re
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, ClassVar, Literal, get_args

from annotated_types import Ge, Gt, Le, Len, Lt
from pydantic import (
    AfterValidator,
    AllowInfNan,
    BaseModel,
    BeforeValidator,
    ConfigDict,
    Field,
    Strict,
    ValidationError,
    ValidationInfo,
    WithJsonSchema,
    model_validator,
)
from pydantic_core import InitErrorDetails, PydanticCustomError

__all__ = [
    "SceneFile",
    "Table",
    "json_schema",
    "problems",
    "default",
    "ADAPTIVE_TOL",
    "ADHESION_NODE_CHOICES",
    "RHEOLOGIES",
    "SEGMENT_KEYS",
    "rheology_in_force",
    "SPOT_KINDS",
    "SHAPE_KEYS",
    "FREE_BOUNDARY_KEYS",
    "DOMAIN_SHAPES_2D",
    "DOMAIN_SHAPES_3D",
    "DOMAIN_SHAPES",
]


# ----------------------------------------------------------------------------- value types


@dataclass(frozen=True)
class Why:
    """Annotated metadata: why a key has its bound, added to the error line."""

    text: str


def problem(reason: str, at: str = "") -> PydanticCustomError:
    """A validation error with femfib's own reason; `at` the key below the one validated (``radius``)."""
    return PydanticCustomError("scene", "{reason}", {"reason": reason, "at": at})


def _what(v: Any) -> str:
    return f"{type(v).__name__} {v!r}"


def _plain(v: Any) -> Any:
    return v.tolist() if hasattr(v, "tolist") and not isinstance(v, (str, bytes)) else v


def _shaped(lo: int, hi: int, what: str) -> BeforeValidator:
    """An array of lo..hi numbers, refused with its own words (``must be a pair [x, y]``)."""

    def check(v):
        v = _plain(v)
        if not isinstance(v, (list, tuple)) or not lo <= len(v) <= hi:
            raise problem(f"must be {what}, got {v!r}")
        return v

    return BeforeValidator(check)


def _many(lo: int, hi: int, what: str, each: str) -> BeforeValidator:
    """An array of points of lo..hi numbers each, their count checked here in one pass (a point's
    own validator would cost more than the numbers' validation on a domain of a hundred points)."""

    def check(v):
        v = _plain(v)
        if not isinstance(v, (list, tuple)):
            raise problem(f"must be a list of {what}, got {v!r}")
        for i, p in enumerate(v):
            p = _plain(p)
            if not isinstance(p, (list, tuple)) or not lo <= len(p) <= hi:
                raise problem(f"must be {each}, got {p!r}", f"[{i}]")
        return v

    return BeforeValidator(check)


def _tables(what: str) -> BeforeValidator:
    """An array of tables; a single table stands for an array of one."""

    def check(v):
        if isinstance(v, Mapping):
            return [v]
        if not isinstance(v, (list, tuple)):
            raise problem(f"must be {what}, got {_what(v)}")
        return v

    return BeforeValidator(check)


def _integer(v):
    if isinstance(v, bool) or not isinstance(v, int):
        raise problem(f"must be an integer, got {_what(v)}")
    return v


Number = Annotated[float, Strict(), AllowInfNan(False)]  # an int is a number too; not a bool, not a string
Positive = Annotated[Number, Gt(0)]
NonNegative = Annotated[Number, Ge(0)]
Integer = Annotated[int, Strict()]


def _per_segment(lower: float | None, what: str) -> BeforeValidator:
    """A number, or a list with one number per segment (its length is the table's rule): every
    entry checked here, with the scalar's own words (``must be >= 0, got -1.0``), so that neither
    form reports the other's errors."""

    def one(x, at: str = ""):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise problem(f"must be {what}, got {_what(x)}", at)
        if x != x or x in (float("inf"), float("-inf")):
            raise problem(f"must be finite, got {x!r}", at)
        if lower is not None and x < lower:
            raise problem(f"must be >= {lower:g}, got {float(x)}", at)

    def check(v):
        v = _plain(v)
        if isinstance(v, (list, tuple)):
            if not v:
                raise problem(f"must be {what} or a list of them, one per segment, got []")
            for i, x in enumerate(v):
                one(x, f"[{i}]")
            return list(v)
        one(v)
        return v

    return BeforeValidator(check)


#: a fiber property given as one number or one per segment (a list)
SegmentNonNegative = Annotated[NonNegative | Annotated[list[NonNegative], Len(1)], _per_segment(0.0, "a number")]
SegmentNumber = Annotated[Number | Annotated[list[Number], Len(1)], _per_segment(None, "a number")]
Text = Annotated[str, Strict()]
Flag = Annotated[bool, Strict()]
Pair = Annotated[list[Number], _shaped(2, 2, "a pair [x, y]"), Len(2, 2)]
_POINT = "a pair [x, y] (or [x, y, z] in a 3D scene)"
Point = Annotated[list[Number], _shaped(2, 3, _POINT), Len(2, 3)]
Points = Annotated[list[Annotated[list[Number], Len(2, 3)]], _many(2, 3, "[x, y] (or [x, y, z]) points", _POINT)]
Pairs = Annotated[list[Annotated[list[Number], Len(2, 2)]], _many(2, 2, "[x, y] pairs", "a pair [x, y]")]
# domain.origin, size, center: two entries, three for a box or a ball (Domain.rules checks which)
_XYZ = "a pair [x, y] (or three numbers [x, y, z] for a box or a ball)"
Coordinates = Annotated[list[Number], _shaped(2, 3, _XYZ), Len(2, 3)]
Sizes = Annotated[list[Positive], _shaped(2, 3, _XYZ), Len(2, 3)]


def resolved_path(v: str | None, info: ValidationInfo) -> str | None:
    """A file named in a scene file, relative to the scene file's folder."""
    base = info.context.get("base") if isinstance(info.context, dict) else None
    if v is not None and base is not None and not Path(v).is_absolute():
        return str((Path(base) / v).resolve())
    return v


FilePath = Annotated[Text, AfterValidator(resolved_path)]


def reading(info: ValidationInfo) -> dict | None:
    """The context of a scene being read (a file or a dict), None when a dataclass checks itself."""
    return info.context if isinstance(info.context, dict) else None


# ----------------------------------------------------------------------------- tables


class Table(BaseModel):
    """A table of a scene file: its keys declared as fields (alias = the TOML name)."""

    model_config = ConfigDict(extra="forbid", validate_by_name=True, validate_by_alias=True)

    #: the table's name in a scene file, which a dataclass's own errors are named by (``network.mu``)
    key: ClassVar[str] = ""

    @classmethod
    def known_keys(cls, data: Mapping) -> tuple[str, ...]:
        """The keys a file may give in this table."""
        return _keys(cls)

    @classmethod
    def choices(cls, name: str) -> tuple:
        """The values a choice key may take (its Literal)."""
        out = []
        for a in get_args(cls.model_fields[name].annotation) or ():
            out.extend(get_args(a) if get_args(a) else () if a is type(None) else (a,))
        return tuple(out)

    @classmethod
    def before(cls, data: Any, context: dict | None) -> Any:
        """The table as given, made ready for its fields (a shorthand expanded); may raise problem()."""
        return data

    def rules(self, context: dict | None) -> Iterator[tuple[str, str]]:
        """(key below this table, reason) for each check involving several keys; run once its keys are valid."""
        return iter(())

    @model_validator(mode="wrap")
    @classmethod
    def _validate(cls, data: Any, handler, info: ValidationInfo):
        context = reading(info)
        data = cls.before(data, context)
        errors: list[InitErrorDetails] = []
        hinted: set[str] = set()
        if context is not None and isinstance(data, Mapping):
            known = cls.known_keys(data)
            for k in data:
                if k not in known:
                    hint = difflib.get_close_matches(str(k), known, n=1)
                    hinted.update(hint)
                    extra = f" (did you mean '{hint[0]}'?)" if hint else ""
                    reason = f"unknown key{extra}; known keys here: {', '.join(known)}"
                    errors.append(_line((str(k),), reason, data[k]))
            if errors:
                data = {k: v for k, v in data.items() if k in known}
        try:
            table = handler(data)
        except ValidationError as e:
            for err in e.errors():
                if err["type"] == "missing" and err["loc"][:1] and err["loc"][0] in hinted:
                    continue  # a misspelt key already said it
                errors.append(_translated(cls, err))
            table = None
        if table is not None and not errors:
            errors += [_line((), reason, data, at) for at, reason in table.rules(context)]
        if errors:
            raise ValidationError.from_exception_data(cls.__name__, errors)
        return table


@functools.cache
def _keys(cls: type[Table]) -> tuple[str, ...]:
    return tuple(f.alias or name for name, f in cls.model_fields.items())


def _line(loc: tuple, reason: str, value: Any, at: str = "") -> InitErrorDetails:
    return InitErrorDetails(type=problem(reason, at), loc=loc, input=value)


_BOUNDS = {Gt: ("gt", ">"), Ge: ("ge", ">="), Lt: ("lt", "<"), Le: ("le", "<=")}
_BOUND_ERRORS = {"greater_than": Gt, "greater_than_equal": Ge, "less_than": Lt, "less_than_equal": Le}


def _field_of(cls: type[Table], loc: tuple):
    for name, f in cls.model_fields.items():
        if loc[:1] in ((name,), (f.alias,)):
            return f
    return None


def _translated(cls: type[Table], err) -> InitErrorDetails:
    """A pydantic error as femfib's line: the reason in today's words, with the key's own note."""
    loc, v, ctx, kind = tuple(err["loc"]), err.get("input"), err.get("ctx") or {}, err["type"]
    if kind == "scene":
        return InitErrorDetails(type=problem(ctx["reason"], ctx.get("at", "")), loc=loc, input=v)
    field = _field_of(cls, loc)
    direct = field is not None and len(loc) == 1
    meta = field.metadata if direct else []
    note = next((m.text for m in meta if isinstance(m, Why)), None)
    if kind in _BOUND_ERRORS:
        bounds = {type(m): m for m in meta if type(m) in _BOUNDS}
        lo = bounds.get(Gt) or bounds.get(Ge)
        hi = bounds.get(Lt) or bounds.get(Le)
        bound = ctx.get(_BOUNDS[_BOUND_ERRORS[kind]][0])
        got = float(v) if isinstance(bound, float) else v
        if lo is not None and hi is not None:  # a range: [0, 1)
            a, b = getattr(lo, _BOUNDS[type(lo)][0]), getattr(hi, _BOUNDS[type(hi)][0])
            what = f"in {'(' if type(lo) is Gt else '['}{a:g}, {b:g}{')' if type(hi) is Lt else ']'}"
        else:
            what = f"{_BOUNDS[_BOUND_ERRORS[kind]][1]} {bound:g}"
        reason = f"must be {what}{f' ({note})' if note else ''}, got {got}"
        return _line(loc, reason, v)
    if kind in ("float_type", "float_parsing"):
        reason = f"must be a number, got {_what(v)}"
    elif kind == "finite_number":
        reason = f"must be finite, got {v!r}"
    elif kind in ("int_type", "int_parsing", "int_from_float"):
        reason = f"must be an integer, got {_what(v)}"
    elif kind == "string_type":
        reason = f"must be a string, got {_what(v)}"
    elif kind in ("bool_type", "bool_parsing"):
        reason = f"must be true or false, got {v!r}"
    elif kind == "literal_error":
        choices = [a or b for a, b in re.findall(r"'([^']*)'|(-?\d+)", ctx.get("expected", ""))]
        hint = difflib.get_close_matches(v, choices, n=1) if isinstance(v, str) else []
        got = f"'{v}'" if isinstance(v, str) else repr(v)
        reason = f"must be one of {', '.join(choices)}; got {got}" + (f" (did you mean '{hint[0]}'?)" if hint else "")
        if note:  # why only these values
            reason += f" ({note})"
    elif kind in ("model_type", "model_attributes_type", "dict_type", "dataclass_type"):
        reason = f"must be a table, got {_what(v)}"
    elif kind == "missing":
        reason = f"missing: {field.description}" if direct and field.description else "missing"
    elif kind in ("too_short", "too_long"):
        reason = f"must have {ctx.get('min_length', ctx.get('max_length'))} entries, got {v!r}"
    elif kind in ("list_type", "tuple_type"):
        reason = f"must be an array, got {_what(v)}"
    else:
        reason = str(err.get("msg", kind))
    return _line(loc, reason, v)


def _key(loc: tuple, at: str = "") -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    if at:
        out += at if at.startswith("[") or not out else f".{at}"
    return out


def problems(error: ValidationError, prefix: str = "") -> list[tuple[str, str]]:
    """(key, reason) for each error of a validation, in the order found; keys start with `prefix`."""
    out = []
    for err in error.errors():
        ctx = err.get("ctx") or {}
        if err["type"] == "scene":
            key, reason = _key(tuple(err["loc"]), ctx.get("at", "")), ctx["reason"]
        else:  # not raised below a table (cannot happen for a scene; kept readable all the same)
            key, reason = _key(tuple(err["loc"])), str(err.get("msg"))
        out.append((_key((prefix,), key) if prefix and key else prefix or key, reason))
    return out


def default(table: type[Table], name: str) -> Any:
    """The declared default of a key (by field name), for the dataclasses."""
    f = table.model_fields[name]
    return f.get_default(call_default_factory=True)


# ----------------------------------------------------------------------------- domain

Shape2D = Literal["rectangle", "disk", "ellipse", "polygon", "outline", "mask"]
#: three-dimensional cells (femfib.geometry.mesh3d): a block, a ball, a spread cell (a 2D footprint under
#: a dome of given height) and a 2D domain extruded to a thickness
Shape3D = Literal["box", "ball", "spread-cell", "extruded"]
DOMAIN_SHAPES_2D: tuple[str, ...] = get_args(Shape2D)
DOMAIN_SHAPES_3D: tuple[str, ...] = get_args(Shape3D)
DOMAIN_SHAPES = DOMAIN_SHAPES_2D + DOMAIN_SHAPES_3D
#: the keys each shape uses (besides shape), in the order a written scene lists them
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
    "mask": ("file", "pixel_size", "origin", "threshold", "invert"),  # see femfib.geometry.mask
}


class ProtrusionTable(Table):
    """An outward normal velocity of a free outline (``domain.protrusion``), added to the network's normal
    velocity: ``speed`` everywhere, or speed · exp(−s²/width²) in the arc length s from the outline point
    nearest ``center`` (a leading edge)."""

    key: ClassVar[str] = "protrusion"
    speed: Number = Field(description="the outward normal speed (negative: retraction)")
    center: Pair | None = Field(
        None, description="where a localised protrusion peaks: the outline point nearest it (absent: uniform)"
    )
    width: Positive | None = Field(None, description="with center: the Gaussian's width in arc length")

    def rules(self, context):
        if (self.center is None) != (self.width is None):
            yield (
                "width" if self.width is None else "center",
                "give both center and width (a protrusion localised along the outline), or neither (uniform)",
            )


#: the keys of a free outline, which every 2D shape takes besides its own
FREE_BOUNDARY_KEYS = ("boundary", "protrusion", "pins", "tension")


class DomainTable(Table):
    """The cell outline Ω: a shape and that shape's own keys."""

    key: ClassVar[str] = "domain"
    shape: Literal[Shape2D, Shape3D] = Field(
        "rectangle",
        description="rectangle | disk | ellipse | polygon | outline | mask (2D); box | ball | "
        "spread-cell | extruded (3D)",
    )
    origin: Coordinates = Field(
        (0.0, 0.0), description="rectangle, mask: lower-left corner [x, y]; box: [x, y, z] (default z = 0)"
    )
    size: Sizes = Field((1.0, 1.0), description="rectangle: [width, height]; box: [width, depth, height]")
    center: Coordinates = Field((0.5, 0.5), description="disk, ellipse: centre [x, y]; ball: [x, y, z]")
    radius: Positive = Field(0.5, description="disk, ball: the radius")
    semi_axes: Annotated[list[Positive], _shaped(2, 2, "a pair [x, y]"), Len(2, 2)] = Field(
        (0.5, 0.35), description="ellipse: the semi-axes [a, b]"
    )
    angle: Number = Field(0.0, description="ellipse: rotation, radians")
    points: Pairs = Field((), description="polygon: its corners; outline: points a closed smooth curve goes through")
    file: FilePath | None = Field(
        None,
        description="outline: a CSV/NPY file of points; mask: a PNG or TIFF image (relative to the scene file)",
    )
    pixel_size: Positive = Field(1.0, description="mask: side of a pixel in scene units")
    threshold: Annotated[Number, Ge(0), Lt(1), Why("image values are scaled to [0, 1]")] = Field(
        0.5, description="mask: foreground is value > threshold (values scaled to [0, 1])"
    )
    invert: Flag = Field(False, description="mask: foreground is value < threshold instead")
    footprint: FootprintTable | None = Field(None, description="spread-cell, extruded: the 2D domain (any 2D shape)")
    height: Positive | None = Field(None, description="spread-cell: the dome's top height above the basal face z = 0")
    rim: Positive | None = Field(None, description="spread-cell: thickness at the outline (default 0.1 height)")
    layers: Annotated[Integer, Ge(1)] | None = Field(
        None, description="spread-cell: tetrahedra layers through the height (default from mesh_size)"
    )
    thickness: Positive | None = Field(None, description="extruded: the 2D domain spans z in [0, thickness]")
    boundary: Literal["fixed", "free"] = Field(
        "fixed",
        description="2D, fem: fixed (the outline does not move) | free (it moves with the network's normal "
        "velocity plus the protrusion; the mesh follows, arbitrary Lagrangian-Eulerian)",
    )
    protrusion: ProtrusionTable | None = Field(
        None, description="free outline: an outward normal speed added to the network's, uniform or localised"
    )
    pins: Pairs = Field((), description="free outline: points [x, y] at which it does not move (nearest vertices)")
    tension: NonNegative = Field(
        0.0,
        description="free outline: its line tension γ, the traction σ n = −γ κ n (κ the curvature, > 0 where "
        "convex): a cortex or membrane pulling the outline straight",
    )

    @classmethod
    def known_keys(cls, data: Mapping) -> tuple[str, ...]:
        shape = data.get("shape", "rectangle")
        if isinstance(shape, str) and shape in SHAPE_KEYS:
            free = FREE_BOUNDARY_KEYS if cls is DomainTable else ()  # a 3D shape is refused in rules
            return ("shape",) + SHAPE_KEYS[shape] + free
        return super().known_keys(data)

    def rules(self, context):
        s = self.shape
        if self.boundary == "fixed":
            for k in ("protrusion", "pins", "tension"):
                if getattr(self, k):
                    yield k, 'acts on a free outline only: set domain.boundary = "free"'
        elif s in DOMAIN_SHAPES_3D:
            yield "boundary", f'a free outline is 2D only (not a {s}): use boundary = "fixed"'
        if s in DOMAIN_SHAPES_3D:
            yield from self._rules_3d(context)
            return
        for k in ("origin", "size", "center"):
            if k in SHAPE_KEYS[s] and len(getattr(self, k)) != 2:
                yield k, f"must be a pair [x, y], got {list(getattr(self, k))!r}"
        if s in ("polygon", "outline") and self.file is None and len(self.points) < 3:
            yield "points", f"a {s} needs at least 3 points, got {len(self.points)}"
        if s == "mask":
            if not self.file:
                yield "file", "a mask domain needs the image file (PNG or TIFF)"
            elif context is not None and not Path(self.file).exists():
                yield "file", f"mask file '{self.file}' does not exist"

    def _rules_3d(self, context):
        s = self.shape
        if s == "box":
            if len(self.origin) != 3 and (context is None or "origin" in self.model_fields_set):
                yield "origin", f"a box needs three entries [x, y, z], got {list(self.origin)!r}"
            if len(self.size) != 3:
                yield "size", f"a box needs three entries [width, depth, height], got {list(self.size)!r}"
        elif s == "ball":
            if len(self.center) != 3:
                yield "center", f"a ball needs its centre [x, y, z], got {list(self.center)!r}"
        else:
            if self.footprint is None:
                yield (
                    "footprint",
                    f'a {s} domain needs its 2D footprint, e.g. footprint = {{ shape = "polygon", points = [...] }}',
                )
            if s == "spread-cell":
                if self.height is None:
                    yield "height", "a spread-cell needs the height of its dome"
                elif self.rim is not None and self.rim > self.height:
                    yield "rim", f"must be <= height = {self.height}, got {self.rim}"
            elif self.thickness is None:
                yield "thickness", "an extruded domain needs its thickness"


class FootprintTable(DomainTable):
    """The 2D domain under a spread cell or an extruded cell (any 2D shape and its keys)."""

    shape: Annotated[Shape2D, Why("the footprint is a 2D shape")] = Field(
        "rectangle", description="rectangle | disk | ellipse | polygon | outline | mask"
    )


# ----------------------------------------------------------------------------- network and myosin


class NetworkTable(Table):
    """The bulk actomyosin network: div σ + f = ζ u, σ = [m + (λ − 2μ/3) div u] I + μ(∇u + ∇uᵀ), σ·n = 0."""

    key: ClassVar[str] = "network"
    mu: Positive = Field(0.6, description="shear viscosity μ")
    lam: Annotated[NonNegative, Why("the second law of thermodynamics asks λ ≥ 0")] = Field(
        0.4, description="expansion viscosity λ (λ ≥ 0)"
    )
    zeta: Positive = Field(1.0, description="drag ζ against the substrate")
    basal_friction: NonNegative = Field(0.0, description="3D: friction k on the basal face, ∫_basal k u·v (besides ζ)")
    # unset (None) in Python only: TOML has no null, so the file's schema is the plain choice
    basal_contact: Annotated[
        Literal["friction", "no-penetration"] | None,
        WithJsonSchema({"type": "string", "enum": ["friction", "no-penetration"]}),
    ] = Field(
        None,
        description="3D: friction (the basal face has the friction k in every direction) or no-penetration "
        "(u·n = 0 there, friction k on the tangential part); unset: the domain's own (no-penetration for a "
        "spread or extruded cell on its substrate, friction elsewhere)",
        json_schema_extra=lambda schema: schema.pop("default", None),
    )


SpotKind = Literal["gaussian", "uniform"]
SPOT_KINDS: tuple[str, ...] = get_args(SpotKind)


class GaussianTable(Table):
    """A Gaussian spot: amplitude · exp(−|x − center|² / width²) (the paper's spot has width 0.1)."""

    center: Point = Field((0.5, 0.5), description="centre [x, y] ([x, y, z] in a 3D scene)")
    width: Positive = Field(0.1, description="width (the 1/e radius)")
    amplitude: Number = Field(1.0, description="peak density")


class UniformTable(Table):
    """A uniform density: amplitude everywhere."""

    amplitude: Number = Field(1.0, description="the density")


class SpotTable(Table):
    """One term of an initial myosin density: { gaussian = {...} } or { uniform = {...} }."""

    model_config = ConfigDict(json_schema_extra={"minProperties": 1, "maxProperties": 1})
    gaussian: GaussianTable | None = Field(None, description="a Gaussian spot")
    uniform: UniformTable | None = Field(None, description="a uniform density")

    @classmethod
    def before(cls, data, context):
        if not isinstance(data, Mapping):
            kind = getattr(data, "kind", None)
            if kind is None:
                return data  # not a table: the fields say so
            if kind not in SPOT_KINDS:
                raise problem(_choice_reason(kind, SPOT_KINDS), "kind")
            keys = ("amplitude",) if kind == "uniform" else ("center", "width", "amplitude")
            return {kind: {k: getattr(data, k) for k in keys}}
        if context is not None:
            if len(data) != 1:
                raise problem(
                    f"a spot is one of {{ gaussian = {{...}} }} or {{ uniform = {{...}} }}, got {dict(data)!r}"
                )
            (kind,) = data
            if kind not in SPOT_KINDS:
                raise problem(_choice_reason(kind, SPOT_KINDS))
            if data[kind] is None:
                raise problem(f"must be a table, got {_what(None)}", kind)
        return data


def _choice_reason(v: Any, options: tuple) -> str:
    if not isinstance(v, str):
        return f"must be a string, got {_what(v)}"
    hint = difflib.get_close_matches(v, options, n=1)
    return f"must be one of {', '.join(options)}; got '{v}'" + (f" (did you mean '{hint[0]}'?)" if hint else "")


Spots = Annotated[list[SpotTable], _tables("a list of spots")]


class MyosinTable(Table):
    """Bound m and free b myosin: ∂m/∂t = −div(u m) − α m + β b,  ∂b/∂t = d0 Δb + α m − β b."""

    key: ClassVar[str] = "myosin"
    alpha: NonNegative = Field(1.0, description="detachment rate α")
    beta: NonNegative = Field(1.0, description="attachment rate β")
    d0: NonNegative = Field(0.001, description="free-myosin diffusion d0")
    bound: Spots = Field((), description="initial bound myosin m: a sum of spots")
    free: Spots = Field((), description="initial free myosin b: a sum of spots")
    from_file: FilePath | None = Field(
        None, description="an .npz written by femfib (a saved m, b) to start from (relative to the scene file)"
    )

    def rules(self, context):
        if context is None:
            return
        if self.from_file is not None and not Path(self.from_file).exists():
            yield "from_file", f"file '{self.from_file}' does not exist"
        if not self.bound and not self.free and self.from_file is None:
            yield "bound", "no initial myosin: give bound and/or free spots, or from_file"


# ----------------------------------------------------------------------------- fibers and events

AdhesionNodes = Literal["ends", "all"]
ADHESION_NODE_CHOICES: tuple[str, ...] = get_args(AdhesionNodes)


def _nodes(v):
    if isinstance(v, str):
        if v not in get_args(AdhesionNodes):
            raise problem(_choice_reason(v, get_args(AdhesionNodes)))
        return v
    v = _plain(v)
    if not isinstance(v, (list, tuple)) or not v:
        raise problem(f'must be "ends", "all" or a list of node indices, got {v!r}')
    for i, n in enumerate(v):
        if isinstance(n, bool) or not isinstance(n, int):
            raise problem(f"must be an integer, got {_what(n)}", f"[{i}]")
    return v


class AdhesionTable(Table):
    """Springs of rest length zero tying nodes to their initial positions Z_j: F_j = −k (X_j − Z_j)
    (divided by Δq when the adhesion runs along the whole length, nodes = "all")."""

    key: ClassVar[str] = "adhesion"
    k: NonNegative = Field(100.0, description="spring constant k")
    nodes: Annotated[AdhesionNodes | Annotated[list[Integer], Len(1)], BeforeValidator(_nodes)] = Field(
        "ends", description='"ends" | "all" | [node indices, 0-based]'
    )
    rupture_force: Positive | None = Field(
        None,
        description="a bond breaks once the magnitude of its force exceeds this (absent: bonds never break)",
    )
    rebinding_rate: Positive | None = Field(
        None,
        description="a broken bond reforms at the node's present position at this rate, as the expected "
        "fraction 1 − e^(−rate t) of it bound t after it broke (absent: a broken bond stays broken)",
    )

    def rules(self, context):
        if self.rebinding_rate is not None and self.rupture_force is None:
            yield "rebinding_rate", "only a broken bond rebinds: give rupture_force too"


#: how a fiber's rest length behaves in time (femfib.fibers.rheology)
Rheology = Literal["kelvin-voigt", "maxwell", "standard-linear-solid"]
RHEOLOGIES: tuple[str, ...] = get_args(Rheology)


def rheology_in_force(rheology: str | None, turnover: float | None) -> str:
    """A fiber's rheology: the one given, else maxwell where a turnover is given and kelvin-voigt without."""
    if rheology is not None:
        return rheology
    return "kelvin-voigt" if turnover is None else "maxwell"


class ReinforcementTable(Table):
    """Reinforcement under tension (``fiber.reinforcement``): each segment's factor φ (1 as the fiber is
    made) grows while its tension per unit factor σ = T/φ exceeds ``threshold`` and decays below it,
    dφ/dt = φ·growth·(σ/threshold − 1) above, φ·decay·max(σ/threshold − 1, −1) below; φ scales the stall
    force F_s alone, or the cross-section (K_E, K_M, ξ and F_s together)."""

    key: ClassVar[str] = "reinforcement"
    threshold: Positive = Field(
        description="the tension per unit factor σ* = T/φ above which the fiber grows (T = K_E(|ΔX|/Δq − 1) + F_s)"
    )
    growth: NonNegative = Field(description="the rate constant of growth, where σ > threshold")
    decay: NonNegative = Field(
        0.0, description="the rate constant of decay, where σ < threshold (the fastest decay, reached at σ ≤ 0)"
    )
    scales: Literal["cross-section", "stall-force"] = Field(
        "cross-section",
        description="what φ multiplies: cross-section (K_E, K_M, ξ and F_s together: more filaments and "
        "motors) or stall-force (F_s alone: more motors on the same filaments); K_B stays",
    )
    max_factor: Positive | None = Field(None, description="the largest φ (absent: no bound)")
    min_factor: Positive | None = Field(
        None, description="the smallest φ (absent: φ may decay towards 0, the fiber disassembling)"
    )

    def rules(self, context):
        if self.max_factor is not None and self.max_factor < 1:
            yield "max_factor", f"must be >= 1 (the factor starts at 1), got {self.max_factor}"
        if self.min_factor is not None and self.min_factor > 1:
            yield "min_factor", f"must be <= 1 (the factor starts at 1), got {self.min_factor}"


class BoundaryTable(Table):
    """A fiber along the outline: ∂Ω followed counter-clockwise from the boundary point nearest `from` to
    the one nearest `to`, `offset` inside Ω; without from/to the whole outline (a closed fiber)."""

    key: ClassVar[str] = "boundary"
    offset: Positive = Field(description="the distance of the fiber inside the outline")
    start: Pair | None = Field(None, alias="from", description="where the fiber starts (nearest boundary point)")
    end: Pair | None = Field(None, alias="to", description="where the fiber ends (nearest boundary point)")

    @property
    def closed(self) -> bool:
        return self.start is None

    def rules(self, context):
        if (self.start is None) != (self.end is None):
            yield (
                "from" if self.start is None else "to",
                "give both from and to (a fiber along part of the outline), or neither (the whole outline)",
            )


class FiberTable(Table):
    """A stress fiber: a polyline of n_points Lagrangian nodes (paper, section 3 and appendix C)."""

    key: ClassVar[str] = "fiber"
    name: Text = Field("fiber", description="its name, unique in the scene (in a file the default is fiber<i>)")
    points: Points = Field(
        ((0.125, 0.1), (0.875, 0.1)), description="initial polyline [[x, y], ...], resampled to n_points"
    )
    n_points: Annotated[Integer, Ge(3)] = Field(60, description="number of nodes")
    rest_length: Positive | None = Field(None, description="rest length (default: the initial length)")
    KE: SegmentNonNegative = Field(
        1.0,
        description="elastic modulus K_E: tension T = K_E (|ΔX|/Δq − 1); a number, or a list of one per "
        "segment (n_points − 1 of them; n_points for a closed fiber)",
    )
    KB: SegmentNonNegative = Field(
        0.0,
        description="bending modulus K_B; a number, or a list of one per segment like K_E's (a segment is the "
        "fiber's material element, so every property and every piece of a cut index alike; the curvature "
        "at a node is weighted by the mean of its two segments' K_B)",
    )
    xi: SegmentNonNegative = Field(0.0, description="Kelvin–Voigt viscosity ξ; a number, or a list of one per segment")
    Fs: SegmentNonNegative = Field(0.0, description="myosin stall force F_s; a number, or a list of one per segment")
    v0: SegmentNumber = Field(
        15.0,
        description="free velocity per unit length v0 of the force–velocity law (> 0 where Fs > 0); a number, "
        "or a list of one per segment",
    )
    adhesion: AdhesionTable | None = Field(None, description="adhesion springs to the initial positions")
    drag: Positive | None = Field(None, description="linear drag per node, for isolated fibers (no [network])")
    closed: Flag = Field(False, description="a closed loop (the last node joined to the first)")
    motion: Literal["no-slip", "slip"] = Field(
        "no-slip", description="no-slip (dX/dt = interpolated u) or slip (a drag law with the fiber's radius)"
    )
    radius: Positive | None = Field(None, description="physical radius a of the fiber, for the slip law")
    boundary: BoundaryTable | None = Field(
        None, description="a fiber along the outline instead of points: { from, to, offset }"
    )
    rheology: Rheology | None = Field(
        None,
        description="kelvin-voigt (the paper's: rest lengths fixed) | maxwell (each segment's rest length Δq "
        "relaxes towards its length, dΔq/dt = (|ΔX| − Δq)/turnover) | standard-linear-solid (K_E keeps its "
        "rest length; a Maxwell arm of modulus KM in parallel relaxes with time turnover); absent: maxwell "
        "where turnover is given, else kelvin-voigt",
    )
    turnover: Positive | None = Field(
        None,
        description="the relaxation time τ of the rest length (maxwell) or of the Maxwell arm "
        "(standard-linear-solid); absent: no turnover",
    )
    KM: SegmentNonNegative | None = Field(
        None,
        description="standard-linear-solid: modulus K_M of the Maxwell arm, tension K_M (|ΔX| − Δq_M)/Δq with "
        "dΔq_M/dt = (|ΔX| − Δq_M)/turnover; a number, or a list of one per segment",
    )
    reinforcement: ReinforcementTable | None = Field(
        None, description="growth of the stall force or cross-section under tension: { threshold, growth, ... }"
    )

    @property
    def segments(self) -> int:
        """The number of segments: n_points − 1, or n_points for a closed fiber."""
        closed = self.boundary.closed if self.boundary is not None else self.closed
        return self.n_points if closed else self.n_points - 1

    def rules(self, context):
        yield from self._segment_rules()
        n = self.name
        if not n or any(c in n for c in ",\n\"':"):
            yield "name", f"must be a non-empty name without ,:'\" or newlines, got {n!r}"
        if context is not None and self.boundary is not None:
            if "points" in self.model_fields_set:
                yield "boundary", "give the fiber's points or boundary = { from, to, offset }, not both"
            if "closed" in self.model_fields_set and self.closed != self.boundary.closed:
                yield (
                    "closed",
                    "a fiber along the whole outline (boundary without from/to) is closed, "
                    "one between from and to is open: leave closed out",
                )
        elif self.boundary is None and len(self.points) < 2:
            yield "points", f"needs at least 2 points, got {len(self.points)}"
        m = max([len(v) for v in (self.Fs, self.v0) if isinstance(v, (list, tuple))] or [1])
        Fs, v0 = _entries(self.Fs, m), _entries(self.v0, m)
        bad = [i for i, (f, v) in enumerate(zip(Fs, v0)) if f > 0 and v <= 0]
        if bad and isinstance(self.v0, list):
            yield f"v0[{bad[0]}]", f"must be > 0 where Fs > 0, got {v0[bad[0]]}"
        elif bad:
            yield "v0", f"must be > 0, got {self.v0}"
        if self.motion == "slip" and self.radius is None:
            yield "radius", "the slip motion law needs the fiber's physical radius"
        if self.adhesion is not None and not isinstance(self.adhesion.nodes, str):
            bad = [i for i in self.adhesion.nodes if not 0 <= i < self.n_points]
            if bad:
                yield "adhesion.nodes", f"node {bad[0]} is outside 0..{self.n_points - 1}"

    def _segment_rules(self):
        m = self.segments
        closed = self.boundary.closed if self.boundary is not None else self.closed
        expected = f"n_points = {self.n_points}" if closed else f"n_points − 1 = {m}"
        for key in SEGMENT_KEYS:
            v = getattr(self, key)
            if isinstance(v, (list, tuple)) and len(v) != m:
                yield (
                    key,
                    f"a list needs one value per segment: {m} ({expected}{', a closed fiber' if closed else ''}), "
                    f"got {len(v)}",
                )
        law = rheology_in_force(self.rheology, self.turnover)
        if law in ("maxwell", "standard-linear-solid") and self.turnover is None:
            yield "turnover", f"rheology {law} needs the relaxation time turnover"
        if law == "kelvin-voigt" and self.turnover is not None:
            yield "turnover", 'a kelvin-voigt fiber has no turnover: remove turnover or choose rheology = "maxwell"'
        if law == "standard-linear-solid" and self.KM is None:
            yield "KM", "rheology standard-linear-solid needs the Maxwell arm's modulus KM"
        if law != "standard-linear-solid" and self.KM is not None:
            yield "KM", 'KM is the Maxwell arm of rheology = "standard-linear-solid"'


#: the fiber keys that may be one number per segment
SEGMENT_KEYS = ("KE", "KB", "xi", "Fs", "v0", "KM")


def _entries(v, m: int) -> list:
    """m values of a per-segment key (a number stands for all of them; a list of another length is
    the table's own error, so it is cut or padded here to keep the other checks going). m is the
    length of a list given, never n_points (which may be any integer a user typed)."""
    if isinstance(v, (list, tuple)):
        return list(v[:m]) + [v[-1]] * max(0, m - len(v))
    return [v] * m


class AblateTable(Table):
    """Cut fiber `fiber` between nodes after_node and after_node + 1 (0-based); ``remove`` more nodes
    after after_node go with the cut (a wider cut: the gap is remove + 1 segments)."""

    key: ClassVar[str] = "ablate"
    fiber: Text = Field(description="the name of the fiber to cut")
    after_node: Integer = Field(description="cut between this node and the next (0-based)")
    remove: Annotated[Integer, Ge(0)] = Field(0, description="nodes after after_node removed with the cut")


class EventTable(Table):
    """Something that happens to the scene at a time."""

    key: ClassVar[str] = "event"
    time: NonNegative = Field(description="when the event happens")
    ablate: AblateTable | None = Field(None, description="cut a fiber: { fiber, after_node, remove }")

    def rules(self, context):
        if self.ablate is None:
            yield "", "an event needs an action (ablate = { fiber, after_node })"


# ----------------------------------------------------------------------------- time and solver

#: the default tolerance of the adaptive step, chosen on the flagship (FD 128², studies/bench_flagship.py
#: --work-precision): the cut piece's τ_L comes out above the fixed dt = 1e-3 run's by 1.4 % at 1e-4,
#: 1.0 % at 5e-5 and 0.9 % at 4e-5 (first order: the error goes as tol^½); its final length within
#: 0.01 % at all three. (5e-5 until the coupling was solved to a fiftieth of tol: the rejections its
#: error set off had shortened the steps.)
ADAPTIVE_TOL = 4e-5


class AdaptiveTable(Table):
    """Error-controlled time step: the local error of each step (fiber positions relative to the domain
    size, bound myosin relative to max m) is kept below tol; a step above it is retried smaller."""

    key: ClassVar[str] = "adaptive"
    tol: Positive = Field(ADAPTIVE_TOL, description="local error tolerance per step")
    dt_min: Positive | None = Field(None, description="the smallest step (default dt · 1e-6)")
    dt_max: Positive | None = Field(None, description="the largest step (default max(0.1, dt))")

    def rules(self, context):
        if self.dt_min is not None and self.dt_max is not None and self.dt_max < self.dt_min:
            yield "dt_max", f"must be >= dt_min = {self.dt_min}, got {self.dt_max}"


def _adaptive(v):
    """``adaptive = true | false`` or ``adaptive = { tol, dt_min, dt_max }``."""
    if v is True:
        return {}
    if v is False or v is None:
        return None
    if not isinstance(v, Mapping) and not hasattr(v, "tol"):
        raise problem(f"must be true, false or a table {{ tol, dt_min, dt_max }}, got {v!r}")
    return v


def _with_boolean(schema: dict) -> None:
    schema["anyOf"].insert(1, {"type": "boolean"})


class TimeTable(Table):
    """The time stepping."""

    key: ClassVar[str] = "time"
    dt: Positive = Field(1e-3, description="time step (with adaptive: the first step, and the step after an event)")
    end: NonNegative = Field(1.0, description="end time")
    save_every: Positive | None = Field(None, description="time between saved frames (default: every step)")
    steady_tol: Positive | None = Field(
        None, description="stop when max|m(t) − m(t − steady_window)| / max|m| < steady_tol"
    )
    steady_window: Positive = Field(0.2, description="the window of the steady-state test")
    adaptive: Annotated[AdaptiveTable | None, BeforeValidator(_adaptive)] = Field(
        None,
        description="error-controlled step: true, or { tol, dt_min, dt_max } (absent or false: the fixed step dt)",
        json_schema_extra=_with_boolean,
    )

    def rules(self, context):
        if self.end / self.dt == float("inf"):
            yield "end", f"end / dt = {self.end:g} / {self.dt:g} is not a finite number of steps"
        a = self.adaptive
        if a is not None:
            if a.dt_min is not None and a.dt_min > self.dt:
                yield "adaptive.dt_min", f"must be <= the first step time.dt = {self.dt}, got {a.dt_min}"
            if a.dt_max is not None and a.dt_max < self.dt:
                yield "adaptive.dt_max", f"must be >= the first step time.dt = {self.dt}, got {a.dt_max}"


class SolverTable(Table):
    """How the network is discretised and the fibers coupled to it."""

    key: ClassVar[str] = "solver"
    method: Literal["fem", "fd"] = Field("fd", description="fem (finite elements) | fd (the paper's staggered grid)")
    mesh_size: Positive = Field(0.03, description="fem: mesh size")
    order: Annotated[Literal[1, 2], BeforeValidator(_integer)] = Field(2, description="fem: velocity order")
    myosin_order: Annotated[Literal[0, 1], BeforeValidator(_integer)] = Field(
        0, description="fem: bound-myosin DG order (0: P0, 1: P1-DG)"
    )
    fiber_mesh_size: Positive | None = Field(None, description="fem: mesh size near fibers (default: mesh_size)")
    mesh_file: FilePath | None = Field(
        None, description="fem: a gmsh .msh file to use instead of meshing the domain (relative to the scene file)"
    )
    grid: Annotated[Integer, Ge(8), Why("cells along the longer side")] = Field(
        64, description="fd: cells along the longer side"
    )
    coupling: Literal["auto", "explicit", "fpi", "implicit"] = Field(
        "auto",
        description="fiber–network coupling: auto (FPI where rho(M C) < 0.5, estimated at t = 0 and after each "
        "event, else implicit) | explicit | fpi (fixed-point iteration) | implicit (exact solve)",
    )
    stiff_forces: Literal["auto", "explicit", "implicit", "trapezoidal"] = Field(
        "auto",
        description="elastic, bending, adhesion and stall forces: auto (explicit while dt lambda_max(M K) < 1 and "
        "the steps are fixed, else implicit), explicit (at Xⁿ), implicit (linearised backward Euler) or "
        "trapezoidal (linearised trapezoidal rule); the last two with coupling implicit or explicit",
    )
    tol: Positive = Field(1e-5, description="tolerance of the coupling iteration")
    max_iterations: Annotated[Integer, Ge(1)] = Field(200, description="most iterations of the coupling per step")
    implicit_solver: Literal["auto", "direct", "krylov"] = Field(
        "auto",
        description="coupling = implicit: direct (Newton on a dense mobility), krylov (matrix-free GMRES) or "
        "auto (the cheaper by measured wall time)",
    )
    tol_measure: Literal["position", "velocity"] = Field(
        "position", description="FPI's stopping test: relative change of Xⁿ⁺¹ (position) or of U (velocity)"
    )
    blas_threads: Annotated[Integer, Ge(1)] = Field(1, description="BLAS threads while steps are computed")
    remesh_quality: Annotated[NonNegative, Lt(1), Why("a triangle's radius ratio is at most 1")] = Field(
        0.3,
        description="free outline: remesh (gmsh, the current outline) once a triangle's radius ratio "
        "2 r_in / r_circ falls below this (0: never)",
    )
    tension_scheme: Literal["auto", "explicit", "implicit"] = Field(
        "auto",
        description="free outline with domain.tension: explicit (Adams–Bashforth, second order; stable for "
        "dt lambda_max < 1, lambda_max the outline's stiffest rate, measured), implicit (linearised, first "
        "order, any dt; fixed steps only) or auto (explicit while dt lambda_max < 0.8 and for adaptive steps, "
        "else implicit, from the step it is reached)",
    )

    def rules(self, context):
        if context is not None and self.mesh_file is not None and not Path(self.mesh_file).exists():
            yield "mesh_file", f"mesh file '{self.mesh_file}' does not exist"
        if self.stiff_forces not in ("explicit", "auto") and self.coupling == "fpi":
            yield (
                "stiff_forces",
                'implicit stiff forces need coupling = "implicit" (or "explicit"): '
                "the fixed-point iteration diverges on them",
            )


# ----------------------------------------------------------------------------- units


class UnitsTable(Table):
    """Reference scales (femfib.scene.units): three of length, time, force, zeta, stress, each a quantity with
    units ("50 um"); a scene's quantities with units are divided by them into the model's values."""

    key: ClassVar[str] = "units"
    length: Text | None = Field(None, description='the length scale R (x → R x), e.g. "50 um"')
    time: Text | None = Field(None, description='the time scale T = ζR²/(M m0), e.g. "10 s"')
    force: Text | None = Field(None, description='the force scale f0 = M m0 R (in 3D M m0 R²), e.g. "1 nN"')
    zeta: Text | None = Field(None, description="the physical drag ζ, whose model value is then 1")
    stress: Text | None = Field(None, description="the contractile stress M m0 (2D: force per length)")
    myosin: Text | None = Field(None, description="the myosin density scale m0, for spot amplitudes with units")


# ----------------------------------------------------------------------------- the scene file

Fibers = Annotated[list[FiberTable], _tables("an array of tables ([[fiber]])")]
Events = Annotated[list[EventTable], _tables("an array of tables ([[event]])")]


class SceneFile(Table):
    """A femfib scene (TOML): the domain, the network, myosin, fibers, events, time and solver."""

    model_config = ConfigDict(title="femfib scene")
    name: Text = Field("scene", description="the scene's name (output folders are named after it)")
    domain: DomainTable = Field(default_factory=DomainTable, description="the cell outline Ω")
    network: NetworkTable | None = Field(
        None, description="the bulk network (absent: isolated fibers, each node with linear drag `drag`)"
    )
    myosin: MyosinTable | None = Field(None, description="bound and free myosin (absent: a passive network)")
    fiber: Fibers = Field((), description="the stress fibers ([[fiber]])")
    event: Events = Field((), description="events such as ablations ([[event]])")
    time: TimeTable = Field(default_factory=TimeTable, description="the time stepping")
    solver: SolverTable = Field(default_factory=SolverTable, description="the discretisation and coupling")
    units: UnitsTable | None = Field(
        None, description="reference scales for quantities given with units (absent: every value is the model's)"
    )
    fibers: Fibers | None = Field(None, description="the same as fiber (an older spelling)")
    events: Events | None = Field(None, description="the same as event (an older spelling)")

    @classmethod
    def before(cls, data, context):
        if context is None or not isinstance(data, Mapping):
            return data
        data = dict(data)
        for one, many in (("fiber", "fibers"), ("event", "events")):
            if many in data:
                data.setdefault(one, data.pop(many))
        fibers = data.get("fiber")
        if isinstance(fibers, Mapping):
            fibers = [fibers]
        if isinstance(fibers, (list, tuple)):
            data["fiber"] = [
                {"name": f"fiber{i}", **f} if isinstance(f, Mapping) and "name" not in f else f
                for i, f in enumerate(fibers)
            ]
        return data


DomainTable.model_rebuild()


def json_schema() -> dict:
    """The JSON Schema of a scene file (draft 2020-12), keys by their TOML names."""
    return {"$schema": "https://json-schema.org/draft/2020-12/schema", **SceneFile.model_json_schema(by_alias=True)}
