"""Every repository path and every ``femfib.…`` name the documentation names exists.

The pages a user reads (README.md, studies/README.md, docs/**/*.md, the gallery's docs/examples)
name files in backticks, fenced blocks and links, and Python names in backticks and Sphinx
directives. A path counts as a repository path when it starts with one of the repository's own
folders (``femfib/``, ``studies/``, ``docs/``, ``meshes/``, ``tests/``, ``.ci/``) or is one of its
top-level files; ``<name>`` placeholders and ``*`` are wildcards that must match something. Paths
that git ignores (build and study outputs such as ``docs/_build/html``) are outputs, not repository
files, and are not checked. Everything else (``scene.toml`` in an output folder, ``DIR/fit.toml``,
``femfib-output/default/``) is not a repository path. A dotted ``femfib.a.b`` must import (module,
then attributes), as must ``python -m studies.a.b`` modules and every autodoc directive's target.
"""

from __future__ import annotations

import glob
import importlib
import re
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
FOLDERS = ("femfib/", "studies/", "docs/", "meshes/", "tests/", ".ci/")
#: the project's notes beside the repository: a user's checkout has none of them
OUTSIDE = ("shared/", "../shared/")
TOP_FILES = {"README.md", "CHANGELOG.md", "pyproject.toml", "LICENSE", "CITATION.cff", ".gitignore"}


def doc_files() -> list[Path]:
    """The pages a user reads."""
    files = [ROOT / "README.md", ROOT / "studies" / "README.md"]
    files += sorted((ROOT / "docs").glob("*.md")) + sorted((ROOT / "docs" / "howto").glob("*.md"))
    files += sorted((ROOT / "docs" / "examples").glob("*.py")) + [ROOT / "docs" / "examples" / "README.txt"]
    return files


_FENCE = re.compile(r"^(```|~~~)[^\n]*\n(.*?)^\1", re.S | re.M)
_CODE = re.compile(r"``([^`\n]+)``|`([^`\n]+)`")
_LINK = re.compile(r"\]\(([^)\s]+)\)")
_TOKEN_STRIP = "\"'.,;:()[]{}"


def tokens(text: str) -> set[str]:
    """Words in backticks, in fenced blocks and link targets: the candidates for paths and names."""
    out: set[str] = set()
    for m in _FENCE.finditer(text):
        out.update(m.group(2).split())
    rest = _FENCE.sub("", text)
    for m in _CODE.finditer(rest):
        out.update((m.group(1) or m.group(2)).split())
    out.update(m.group(1) for m in _LINK.finditer(rest))
    return {t.strip(_TOKEN_STRIP) for t in out} - {""}


def links(text: str) -> set[str]:
    """Relative link targets (no URL, no bare anchor), without their anchors."""
    out = set()
    for m in _LINK.finditer(_FENCE.sub("", text)):
        t = m.group(1).split("#", 1)[0]
        if t and "://" not in t and not t.startswith(("mailto:", "/")) and not t.startswith(FOLDERS):
            out.add(t)
    return out


def repo_path(token: str) -> str | None:
    """The repository path a token names, or None when it names none."""
    t = token.split("#", 1)[0].split("::", 1)[0]
    t = re.sub(r":\d+$", "", t)  # file:line
    if t.startswith("./"):
        t = t[2:]
    if t in TOP_FILES:
        return t
    if t.startswith(OUTSIDE):
        return t  # never exists: the check reports it
    if "://" in t or not t.startswith(FOLDERS):
        return None
    return t


def module_name(token: str) -> str | None:
    """``femfib.a.b`` (an importable name) or ``studies.a.b`` (a module run with -m), else None."""
    t = re.sub(r"\(.*$", "", token)  # a call's arguments
    if re.fullmatch(r"femfib(\.[A-Za-z_]\w*)+", t) or re.fullmatch(r"studies(\.[A-Za-z_]\w*)+", t):
        return t
    return None


def ignored(paths: list[str]) -> set[str]:
    """The paths git ignores (outputs); every path checked when git cannot tell."""
    if not paths:
        return set()
    try:
        r = subprocess.run(
            ["git", "-C", str(ROOT), "check-ignore", "--no-index", "--stdin"],
            input="\n".join(paths),
            capture_output=True,
            text=True,
            timeout=30,
        )
    except (OSError, subprocess.TimeoutExpired):
        return set()
    return set(r.stdout.split()) if r.returncode in (0, 1) else set()


def path_exists(path: str, root: Path = ROOT) -> bool:
    if "<" in path or "*" in path:
        pattern = re.sub(r"<[^>]*>", "*", path)
        return bool(glob.glob(str(root / pattern)))
    return (root / path).exists()


def name_resolves(name: str) -> bool:
    """A module, or a module's attribute chain (``femfib.tools.sweep.run_sweep``)."""
    parts = name.split(".")
    if parts[0] == "studies":  # a module of the repository's studies (run with -m), then names defined in it
        for i in range(len(parts), 0, -1):
            base = ROOT.joinpath(*parts[:i])
            source = base.with_suffix(".py") if base.with_suffix(".py").exists() else base / "__init__.py"
            if source.exists():
                rest = parts[i:]
                text = source.read_text()
                return len(rest) <= 1 and all(re.search(rf"^(def|class) {r}\b|^{r}\s*[:=]", text, re.M) for r in rest)
        return False
    for i in range(len(parts), 0, -1):
        try:
            obj = importlib.import_module(".".join(parts[:i]))
        except ImportError:
            continue
        try:
            for attr in parts[i:]:
                obj = getattr(obj, attr)
        except AttributeError:
            return False
        return True
    return False


_DIRECTIVE = re.compile(r"^\s*\.\. (?:auto\w+)::\s*(\S+)", re.M)
_MEMBERS = re.compile(r"^\.\. autoclass::\s*(\S+)\n(?:\s+:[^\n]*\n)*?\s+:members:\s*([^\n]+)", re.M)


def documented_names(text: str) -> set[str]:
    """Targets of autodoc directives, and the members an autoclass lists."""
    names = set(_DIRECTIVE.findall(text))
    for cls, members in _MEMBERS.findall(text):
        names.update(f"{cls}.{m.strip()}" for m in members.split(",") if m.strip())
    return names


def problems(files: list[Path], root: Path = ROOT) -> list[str]:
    """One line per path that does not exist and per name that does not resolve."""
    found: list[tuple[Path, str, str]] = []  # (file, kind, what)
    for f in files:
        text = f.read_text()
        for tok in tokens(text):
            p = repo_path(tok)
            if p is not None:
                found.append((f, "path", p))
            n = module_name(tok)
            if n is not None:
                found.append((f, "name", n))
        found += [(f, "name", n) for n in documented_names(text)]
        for link in links(text):  # a relative link, from the page's own folder
            target = (f.parent / link).resolve()
            if target.is_relative_to(root):
                found.append((f, "path", target.relative_to(root).as_posix() + ("/" if link.endswith("/") else "")))
    skip = ignored(sorted({p for _, kind, p in found if kind == "path"}))
    bad = []
    for f, kind, what in found:
        if kind == "path" and what.startswith(OUTSIDE):
            bad.append(f"{f.relative_to(root) if f.is_relative_to(root) else f}: '{what}' is outside the repository")
        elif kind == "path" and what not in skip and not path_exists(what, root):
            bad.append(f"{f.relative_to(root) if f.is_relative_to(root) else f}: no such path '{what}'")
        if kind == "name" and not name_resolves(what):
            bad.append(f"{f.relative_to(root) if f.is_relative_to(root) else f}: '{what}' does not resolve")
    return sorted(set(bad))


def test_every_path_and_name_the_docs_give_exists():
    assert problems(doc_files()) == []


def test_the_check_flags_a_planted_bad_path_and_name(tmp_path):
    root = tmp_path / "repo"  # a small repository: the good paths exist in it
    for good in ("femfib/io/output.py", "studies/fig2_spot_flow/output/paper/speed.csv", "docs/howto/restart.md"):
        (root / good).parent.mkdir(parents=True, exist_ok=True)
        (root / good).write_text("")
    page = root / "docs" / "page.md"
    page.write_text(
        "Run `femfib/no_such_module.py`, see [the study](studies/no_such_study/), [gone](howto/gone.md)\n"
        "```bash\nOMP_NUM_THREADS=1 .venv/bin/python -m studies.no_such_bench\n```\n"
        "The run is `femfib.output.Run`; its scene is `scene.toml` in `femfib-output/default/`,\n"
        "`DIR/fit.toml` beside `studies/<name>/output/<preset>/`; build into `docs/_build/html`.\n"
        "The paper's numbers are in `shared/reference/paper-results.md`.\n"
        "Good ones: `femfib/io/output.py`, `femfib.io.output.Run`, `studies/fig2_spot_flow`,\n"
        "[restart](howto/restart.md), [a heading](#files-a-run-leaves), [a site](https://example.org/x).\n"
        "```{eval-rst}\n.. autofunction:: femfib.no_such_function\n```\n"
    )
    where = "docs/page.md"
    assert problems([page], root) == sorted(
        [
            f"{where}: 'femfib.no_such_function' does not resolve",
            f"{where}: 'femfib.output.Run' does not resolve",
            f"{where}: 'shared/reference/paper-results.md' is outside the repository",
            f"{where}: 'studies.no_such_bench' does not resolve",
            f"{where}: no such path 'docs/howto/gone.md'",
            f"{where}: no such path 'femfib/no_such_module.py'",
            f"{where}: no such path 'studies/no_such_study/'",
        ]
    )


def test_paths_outside_the_repository_are_not_candidates():
    for token in ("scene.toml", "DIR/series.csv", "femfib-output/default/", "https://example.org/x", "/shared/x"):
        assert repo_path(token) is None, token
    assert repo_path("femfib/io/output.py:12") == "femfib/io/output.py"
    assert repo_path("README.md") == "README.md"
    assert module_name("femfib.slip.sphere_drag_3d(mu,") == "femfib.slip.sphere_drag_3d"


@pytest.mark.parametrize("page", ["README.md", "studies/README.md"])
def test_readmes_are_scanned(page):
    assert ROOT / page in doc_files()


def test_the_gallery_runs_every_builtin_scene():
    """Every scene `femfib scenes` lists is read by a gallery example that runs a simulation."""
    import femfib

    examples = [p.read_text() for p in sorted((ROOT / "docs" / "examples").glob("plot_*.py"))]
    missing = [
        name
        for name in femfib.builtin_scenes()
        if not any(f'builtin_scenes()["{name}"]' in text and "femfib.simulate(" in text for text in examples)
    ]
    assert missing == []


def test_every_study_the_validation_tables_name_exists():
    """The first column of the validation page's tables names studies by folder (`fig2_spot_flow`)."""
    text = (ROOT / "docs" / "validation.md").read_text()
    names = re.findall(r"^\| `([A-Za-z0-9_]+)` \|", text, re.M)
    assert len(names) > 10
    assert [n for n in names if not (ROOT / "studies" / n).is_dir()] == []
