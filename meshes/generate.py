"""Regenerate the committed meshes in this folder.

    python meshes/generate.py            # write meshes/<name>.msh and meshes/<name>.toml
    python meshes/generate.py --check    # verify the committed files match a fresh regeneration

Each <name>.toml is the [domain] table of a scene for that mesh (copy it into a scene; set
solver.mesh_size to the size given in its comment). Each <name>.msh is gmsh 2.2 ASCII with the
physical surface "cell" and curves "boundary" (+ "left", "right", "bottom", "top" on rectangles);
read it with ``femfib.meshes.read_mesh``.
"""

from __future__ import annotations

import argparse
import math
import sys
import tomllib
from pathlib import Path

import numpy as np

from femfib.geometry.mesh import build_mesh, read_mesh, write_mesh
from femfib.scene.data import Domain

HERE = Path(__file__).resolve().parent
H = 1.0 / 32


def concave_cell_points(
    corners=((0.05, 0.05), (0.95, 0.05), (0.95, 0.95), (0.05, 0.95)), sagitta=0.08, segments=32
) -> tuple[tuple[float, float], ...]:
    """A cell pinned at four adhesion corners, its edges inward-bowing circular arcs (sagitta
    `sagitta`), sampled as a polygon with `segments` straight pieces per arc (sharp corners kept;
    chord error under 1e-4 for the defaults)."""
    c = np.asarray(corners, float)
    mid = c.mean(axis=0)
    out = []
    for k in range(len(c)):
        a, b = c[k], c[(k + 1) % len(c)]
        chord = np.linalg.norm(b - a)
        r = (chord**2 / 4 + sagitta**2) / (2 * sagitta)
        m = 0.5 * (a + b)
        n = m - mid
        n /= np.linalg.norm(n)  # outward normal of the chord
        center = m + n * (r - sagitta)  # centre outside the cell: the arc bows inward
        t0 = math.atan2(*(a - center)[::-1])
        t1 = math.atan2(*(b - center)[::-1])
        dt = (t1 - t0 + math.pi) % (2 * math.pi) - math.pi  # the short way round
        for s in np.arange(segments) / segments:
            t = t0 + s * dt
            out.append((round(float(center[0] + r * math.cos(t)), 12), round(float(center[1] + r * math.sin(t)), 12)))
    return tuple(out)


MOTILE_CELL = (
    (0.52, 0.14),
    (0.66, 0.19),
    (0.74, 0.30),
    (0.86, 0.27),
    (0.96, 0.36),
    (0.92, 0.52),
    (0.80, 0.66),
    (0.62, 0.76),
    (0.44, 0.78),
    (0.26, 0.72),
    (0.12, 0.60),
    (0.04, 0.44),
    (0.12, 0.32),
    (0.26, 0.33),
    (0.36, 0.20),
)

MESHES: dict[str, tuple[Domain, float, str]] = {
    "square": (Domain(shape="rectangle", origin=(0.0, 0.0), size=(1.0, 1.0)), H, "unit square"),
    "disk": (Domain(shape="disk", center=(0.5, 0.5), radius=0.5), H, "disk, r = 0.5"),
    "ellipse": (
        Domain(shape="ellipse", center=(0.5, 0.5), semi_axes=(0.5, 0.3), angle=0.0),
        H,
        "ellipse, semi-axes 0.5 x 0.3",
    ),
    "concave-cell": (
        Domain(shape="polygon", points=concave_cell_points()),
        H,
        "four adhesion corners joined by inward-bowing arcs (sagitta 0.08), as a polygon",
    ),
    "motile-cell": (
        Domain(shape="outline", points=MOTILE_CELL),
        H,
        "keratocyte-like fan: smooth periodic spline through 15 points",
    ),
}

_KEYS = {
    "rectangle": ("origin", "size"),
    "disk": ("center", "radius"),
    "ellipse": ("center", "semi_axes", "angle"),
    "polygon": ("points",),
    "outline": ("points",),
}


def domain_table(domain: Domain) -> dict:
    d = {"shape": domain.shape}
    for k in _KEYS[domain.shape]:
        v = getattr(domain, k)
        d[k] = [list(p) for p in v] if k == "points" else (list(v) if isinstance(v, tuple) else v)
    return d


def _toml_value(v) -> str:
    if isinstance(v, str):
        return f'"{v}"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    return repr(float(v))


def domain_toml(name: str, domain: Domain, h: float, what: str) -> str:
    lines = [
        f"# {name}: {what}",
        f"# committed mesh: meshes/{name}.msh, made with solver.mesh_size = {h!r}",
        "[domain]",
    ]
    for k, v in domain_table(domain).items():
        if k == "points":
            lines.append("points = [")
            lines += [f"    {_toml_value(p)}," for p in v]
            lines.append("]")
        else:
            lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def regenerate(out: Path = HERE, names=None) -> dict:
    out.mkdir(parents=True, exist_ok=True)
    made = {}
    for name, (domain, h, what) in MESHES.items():
        if names and name not in names:
            continue
        mesh = build_mesh(domain, h)
        write_mesh(mesh, out / f"{name}.msh")
        (out / f"{name}.toml").write_text(domain_toml(name, domain, h, what))
        made[name] = mesh
    return made


def check(out: Path = HERE) -> list[str]:
    """Problems found comparing committed files with a fresh build (empty list: all match)."""
    problems = []
    for name, (domain, h, _) in MESHES.items():
        msh, toml = out / f"{name}.msh", out / f"{name}.toml"
        if not msh.exists() or not toml.exists():
            problems.append(f"{name}: missing {msh.name if not msh.exists() else toml.name}")
            continue
        fresh = build_mesh(domain, h)
        old = read_mesh(msh)
        if old.n_points != fresh.n_points:
            problems.append(f"{name}: {old.n_points} nodes committed, {fresh.n_points} regenerated")
        if abs(old.area - fresh.area) > 1e-9:
            problems.append(f"{name}: area {old.area!r} committed, {fresh.area!r} regenerated")
        if set(old.boundary_edges) != set(fresh.boundary_edges):
            problems.append(f"{name}: boundaries {sorted(old.boundary_edges)} vs {sorted(fresh.boundary_edges)}")
        table = tomllib.loads(toml.read_text()).get("domain")
        if table != domain_table(domain):
            problems.append(f"{name}: {toml.name} does not hold the generator's [domain] table")
    return problems


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--check", action="store_true", help="verify committed meshes against a fresh build")
    ap.add_argument("--out", type=Path, default=HERE, help="folder (default: this one)")
    args = ap.parse_args(argv)
    if args.check:
        problems = check(args.out)
        for p in problems:
            print("MISMATCH", p)
        print("ok: committed meshes match" if not problems else f"{len(problems)} mismatch(es)")
        return 1 if problems else 0
    for name, mesh in regenerate(args.out).items():
        print(f"{name:14s} {mesh.n_points:6d} nodes {mesh.n_triangles:6d} triangles  area {mesh.area:.9f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
