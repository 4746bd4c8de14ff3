"""Sphinx extension: the table of built-in scenes, generated from ``femfib.builtin_scenes()``.

At ``builder-inited`` every scene ``femfib scenes`` lists is written as a row of
``docs/_generated/builtin_scenes.md`` (which getting-started.md includes): its name, the first
comment line of its TOML file (what ``femfib scenes`` prints), its domain and its solver. A scene
added to femfib appears in the table without an edit of the docs.

Run by hand: ``python docs/_ext/builtin_scenes.py`` prints the Markdown.
"""

from __future__ import annotations

import sys
import tomllib
from pathlib import Path


def describe(path: Path) -> str:
    """The scene file's first comment line, as ``femfib scenes`` prints it."""
    return next((ln.lstrip("# ").strip() for ln in path.read_text().splitlines() if ln.startswith("#")), "")


def solver(scene: dict) -> str:
    s = scene.get("solver", {})
    method = s.get("method", "fem")
    if method == "fd":
        return f"FD {s.get('grid', 100)}²"
    return f"FEM, mesh {s['mesh_size']}" if "mesh_size" in s else "FEM"


def render() -> str:
    from femfib import builtin_scenes

    lines = ["| scene | what it is | domain | solver |", "|---|---|---|---|"]
    for name, path in sorted(builtin_scenes().items()):
        scene = tomllib.loads(path.read_text())
        shape = scene.get("domain", {}).get("shape", "rectangle")
        text = describe(path).replace("|", "\\|")
        lines.append(f"| `{name}` | {text} | {shape} | {solver(scene)} |")
    return "\n".join(lines) + "\n"


def _generate(app):
    out = Path(app.srcdir) / "_generated" / "builtin_scenes.md"
    out.parent.mkdir(exist_ok=True)
    text = render()
    if not out.exists() or out.read_text() != text:  # unchanged: keep the mtime, no rebuild
        out.write_text(text)


def setup(app):
    app.connect("builder-inited", _generate)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}


if __name__ == "__main__":
    sys.stdout.write(render())
