"""The house's shape: one-way imports, nothing private across modules, few modules at the top.

The rules (issue 21): no import circle between femfib's modules, deferred imports inside functions
included; no private name (``_x``) imported from another femfib module; at most 8 modules directly
in ``femfib/``; every subpackage says in its docstring what it holds and what it may import.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import femfib

PACKAGE = Path(femfib.__file__).resolve().parent


def modules() -> dict[str, tuple[Path, bool]]:
    """femfib's modules: dotted name -> (file, is a package)."""
    out = {}
    for p in sorted(PACKAGE.rglob("*.py")):
        parts = list(p.relative_to(PACKAGE.parent).with_suffix("").parts)
        is_pkg = parts[-1] == "__init__"
        out[".".join(parts[:-1] if is_pkg else parts)] = (p, is_pkg)
    return out


def _target(module: str, is_pkg: bool, node: ast.ImportFrom) -> str | None:
    if not node.level:
        return node.module
    base = module.split(".")[: len(module.split(".")) - (0 if is_pkg else 1)]
    base = base[: len(base) - (node.level - 1)]
    return ".".join(base + ([node.module] if node.module else []))


def imports(mods) -> tuple[dict[str, set[str]], list[tuple[str, str, str]]]:
    """Every femfib module each module imports (at any depth of its code), and the private names
    imported from another module: (importer, module, name)."""
    edges = {m: set() for m in mods}
    private = []

    def owner(name: str) -> str | None:
        while name and name not in mods:
            name = name.rpartition(".")[0]
        return name or None

    for m, (path, is_pkg) in mods.items():
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                target = _target(m, is_pkg, node)
                if not target or not (target == "femfib" or target.startswith("femfib.")):
                    continue
                for alias in node.names:
                    edges[m].add(owner(f"{target}.{alias.name}") or owner(target))
                    if alias.name.startswith("_") and not alias.name.startswith("__"):
                        private.append((m, target, alias.name))
            elif isinstance(node, ast.Import):
                for alias in node.names:
                    if alias.name.startswith("femfib"):
                        edges[m].add(owner(alias.name))
    for m, (_, is_pkg) in mods.items():
        edges[m].discard(m)
        edges[m].discard(None)
        if is_pkg:  # a package re-exporting its own modules is not a circle
            edges[m] = {t for t in edges[m] if not t.startswith(m + ".")}
    return edges, private


def cycles(edges: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components with more than one module (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in edges[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in edges:
        if v not in index:
            visit(v)
    return out


def test_no_import_circle_and_nothing_private_across_modules():
    edges, private = imports(modules())
    assert cycles(edges) == []
    assert private == []


def test_the_checker_finds_a_circle_and_a_private_import(tmp_path):
    """The checks above can fail: two made-up modules importing each other, one of them (inside a
    function, as a deferred import) a private name."""
    (tmp_path / "a.py").write_text("from femfib.b import thing\n")
    (tmp_path / "b.py").write_text("def f():\n    from femfib.a import _hidden\n")
    mods = {"femfib.a": (tmp_path / "a.py", False), "femfib.b": (tmp_path / "b.py", False)}
    edges, private = imports(mods)
    assert cycles(edges) == [["femfib.a", "femfib.b"]]
    assert private == [("femfib.b", "femfib.a", "_hidden")]


def test_few_modules_at_the_top_and_every_subpackage_says_what_it_may_import():
    mods = modules()
    top = [m for m, (_, is_pkg) in mods.items() if m.count(".") == 1 and not is_pkg]
    assert len(top) <= 8, top
    for m, (path, is_pkg) in mods.items():
        if is_pkg and m != "femfib":
            doc = ast.get_docstring(ast.parse(path.read_text())) or ""
            assert "May import" in doc, m


def test_version_is_the_package_metadata_and_the_command_says_it():
    assert femfib.__version__ == metadata.version("femfib")
    r = subprocess.run([sys.executable, "-m", "femfib", "--version"], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == f"femfib {femfib.__version__}"
