"""Sphinx extension: the scene-key reference, rendered from the scene's JSON Schema.

At ``builder-inited`` the schema is taken from ``femfib.scene.json_schema()`` (the scene keys'
pydantic declarations, :mod:`femfib.scene.schema`) and rendered as Markdown into
``docs/_generated/scene_keys.md``, which ``scenes.md`` includes. One table per scene table
([domain], [network], [myosin], [[fiber]], [[event]], [time], [solver], [units]) and one per nested table
(``fiber.adhesion``, ``time.adaptive`` ...): key, type, default, allowed values or bounds,
description.

The schema shape expected is pydantic v2's ``model_json_schema()``: a root object whose
``properties`` are the scene's top-level keys, the nested models under ``$defs`` and referred to
by ``{"$ref": "#/$defs/Name"}``; an optional field as ``{"anyOf": [<type>, {"type": "null"}],
"default": null}``; a list of tables as ``{"type": "array", "items": {"$ref": ...}}``; per key
``description``, ``default``, ``enum`` (or ``const``), ``minimum`` / ``exclusiveMinimum`` /
``maximum`` / ``exclusiveMaximum``, ``minItems`` / ``maxItems``; ``required`` lists on objects.
``allOf: [{"$ref": ...}]`` (pydantic's wrapper of a $ref with a description) is followed too.

Run by hand: ``python docs/_ext/scene_keys.py [schema.json]`` prints the Markdown.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
#: the scene's top-level tables in the order of a scene file, with their TOML headers
SECTIONS = [
    ("domain", "[domain]"),
    ("network", "[network]"),
    ("myosin", "[myosin]"),
    ("fiber", "[[fiber]]"),
    ("event", "[[event]]"),
    ("time", "[time]"),
    ("solver", "[solver]"),
    ("units", "[units]"),
]


def load_schema() -> tuple[dict, str]:
    """The scene's JSON Schema and where it came from."""
    from femfib.scene import json_schema

    return json_schema(), "femfib.scene.json_schema()"


class Renderer:
    def __init__(self, schema: dict):
        self.schema = schema
        self.defs = schema.get("$defs", schema.get("definitions", {}))

    # ------------------------------------------------------------------ schema navigation
    def resolve(self, node: dict) -> dict:
        """Follow $ref (and a one-element allOf wrapping a $ref)."""
        seen = 0
        while isinstance(node, dict) and seen < 20:
            seen += 1
            if "$ref" in node:
                name = node["$ref"].rsplit("/", 1)[-1]
                extra = {k: v for k, v in node.items() if k != "$ref"}
                target = self.defs[name]
                node = {**target, **extra, "_def": name, "_def_description": target.get("description", "")}
            elif "allOf" in node and len(node["allOf"]) == 1:
                extra = {k: v for k, v in node.items() if k != "allOf"}
                node = {**node["allOf"][0], **extra}
            else:
                break
        return node

    def variants(self, node: dict) -> list[dict]:
        """The alternatives of an anyOf/oneOf (or the node itself), nulls dropped."""
        alts = node.get("anyOf") or node.get("oneOf")
        if not alts:
            return [node]
        return [a for a in alts if a.get("type") != "null"]

    @staticmethod
    def nullable(node: dict) -> bool:
        alts = node.get("anyOf") or node.get("oneOf") or []
        return any(a.get("type") == "null" for a in alts)

    def tables_in(self, node: dict) -> list[tuple[str, dict]]:
        """Object definitions a key can hold (directly, optionally, or as array items)."""
        out = []
        for v in self.variants(node):
            if v.get("type") == "array" and "items" in v:
                v = v["items"]
            r = self.resolve(v)
            if "properties" in r:
                out.append((r.get("_def", r.get("title", "")), r))
        return out

    # ------------------------------------------------------------------ cells
    def type_of(self, node: dict) -> str:
        parts = []
        for v in self.variants(node):
            r = self.resolve(v)
            if "properties" in r:
                parts.append("table")
            elif r.get("type") == "array":
                items = r.get("items", {})
                inner = self.type_of(items) if items else "value"
                n = ""
                if r.get("minItems") is not None and r.get("minItems") == r.get("maxItems"):
                    n = f"{r['minItems']} "
                elif r.get("minItems") is not None and r.get("maxItems") is not None:
                    n = f"{r['minItems']}–{r['maxItems']} "
                plural = inner + "s" if inner in ("number", "integer", "string", "boolean", "table") else inner
                parts.append(f"array of {n}{plural}")
            elif "enum" in r or "const" in r:
                vals = r.get("enum", [r.get("const")])
                parts.append(
                    {str: "string", int: "integer", float: "number", bool: "boolean"}.get(type(vals[0]), "value")
                )
            else:
                t = r.get("type", "value")
                parts.append(" or ".join(t) if isinstance(t, list) else t)
        seen, uniq = set(), []
        for p in parts:
            if p not in seen:
                seen.add(p)
                uniq.append(p)
        return " or ".join(uniq) or "value"

    @staticmethod
    def literal(v) -> str:
        if v is None:
            return "none"
        if isinstance(v, bool):
            return "`true`" if v else "`false`"
        if isinstance(v, str):
            return f'`"{v}"`'
        return f"`{json.dumps(v, ensure_ascii=False)}`"

    def default_of(self, key: str, node: dict, required: set) -> str:
        if key in required:
            return "required"
        if "default" in node:
            return self.literal(node["default"])
        return "—"

    def allowed_of(self, node: dict) -> str:
        out = []
        for v in self.variants(node):
            r = self.resolve(v)
            if "enum" in r:
                out.append(", ".join(self.literal(x) for x in r["enum"]))
            elif "const" in r:
                out.append(self.literal(r["const"]))
            bounds = []
            for k, sym in (("exclusiveMinimum", ">"), ("minimum", "≥"), ("exclusiveMaximum", "<"), ("maximum", "≤")):
                if k in r:
                    bounds.append(f"{sym} {r[k]:g}" if isinstance(r[k], (int, float)) else f"{sym} {r[k]}")
            if bounds:
                out.append(", ".join(bounds))
            if r.get("type") == "array" and isinstance(r.get("items"), dict):
                inner = self.resolve(r["items"])
                ib = [
                    f"{sym} {inner[k]:g}"
                    for k, sym in (
                        ("exclusiveMinimum", ">"),
                        ("minimum", "≥"),
                        ("exclusiveMaximum", "<"),
                        ("maximum", "≤"),
                    )
                    if k in inner
                ]
                if ib:
                    out.append("each " + ", ".join(ib))
        return "; ".join(out) or ""

    @staticmethod
    def cell(text: str) -> str:
        return " ".join(str(text).split()).replace("|", "\\|")

    # ------------------------------------------------------------------ tables
    def table(self, obj: dict) -> list[str]:
        required = set(obj.get("required", []))
        lines = ["| key | type | default | allowed | description |", "|---|---|---|---|---|"]
        for key, node in obj.get("properties", {}).items():
            desc = node.get("description") or self.resolve(node).get("description", "")
            lines.append(
                "| "
                + " | ".join(
                    self.cell(c)
                    for c in (
                        f"`{key}`",
                        self.type_of(node),
                        self.default_of(key, node, required),
                        self.allowed_of(node),
                        desc,
                    )
                )
                + " |"
            )
        return lines

    def section(self, path: str, header: str, obj: dict, done: set, level: int = 2) -> list[str]:
        lines = [f"{'#' * level} `{header}`", ""]
        desc = obj.get("_def_description") or obj.get("description")
        if desc:
            lines += [self.cell(desc), ""]
        lines += self.table(obj) + [""]
        for key, node in obj.get("properties", {}).items():
            for name, sub in self.tables_in(node):
                sub_path = f"{path}.{key}"
                if name in done:
                    lines += [f"`{sub_path}`: a table of the same keys as `{done[name]}` above.", ""]
                    continue
                done[name] = sub_path
                lines += self.section(sub_path, sub_path, sub, done, level=min(level + 1, 4))
        return lines

    def markdown(self, source: str = "") -> str:
        root = self.resolve(self.schema)
        props = root.get("properties", {})
        lines = []
        if source:
            lines += [f"<!-- generated by docs/_ext/scene_keys.py from {source}; do not edit -->", ""]
        top = [k for k in props if not self.tables_in(props[k])]
        if top:
            lines += (
                ["## Top-level keys", ""]
                + self.table({"properties": {k: props[k] for k in top}, "required": root.get("required", [])})
                + [""]
            )
        done: dict[str, str] = {}
        order = [s for s in SECTIONS if s[0] in props] + [
            (k, f"[{k}]") for k in props if k not in dict(SECTIONS) and k not in top
        ]
        for key, header in order:
            tabs = self.tables_in(props[key])
            if not tabs:
                continue
            name, obj = tabs[0]
            done.setdefault(name, key)
            lines += self.section(key, header, obj, done)
        return "\n".join(lines).rstrip() + "\n"


def render(schema: dict, source: str = "") -> str:
    return Renderer(schema).markdown(source)


def _generate(app):
    schema, source = load_schema()
    out = Path(app.srcdir) / "_generated" / "scene_keys.md"
    out.parent.mkdir(exist_ok=True)
    text = render(schema, source)
    if not out.exists() or out.read_text() != text:  # unchanged: keep the mtime, no rebuild
        out.write_text(text)
    app.config.html_context = {**(app.config.html_context or {}), "scene_schema_source": source}


def setup(app):
    app.connect("builder-inited", _generate)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":
    schema = json.loads(Path(sys.argv[1]).read_text()) if len(sys.argv) > 1 else load_schema()[0]
    sys.stdout.write(render(schema))
