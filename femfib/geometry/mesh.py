"""Triangle meshes of cell-shaped domains, made with gmsh's own Python API.

:func:`build_mesh` turns a :class:`femfib.scene.Domain` into a :class:`CellMesh` (linear triangles,
counter-clockwise, with named boundary edges); :func:`mesh_for_scene` does the same for a scene,
grading the mesh toward the fibers' initial polylines and caching the result in-process so sweeps
don't remesh. :func:`write_mesh` / :func:`read_mesh` store meshes as gmsh ``.msh`` files (format 2.2,
ASCII, physical names kept).

Physical groups: the surface is ``"cell"``; the curve group ``"boundary"`` is always the whole
outline; rectangles also have ``"left"``, ``"right"``, ``"bottom"`` and ``"top"``.

Policies:

- A ``shape = "mask"`` domain is traced from its image (femfib/mask.py), its outline resampled at
  the mesh size and meshed as an outline (the closed spline through those points).
- Invalid geometry (fewer than 3 points, a self-intersecting polygon or outline, a missing or
  unreadable outline file, a non-positive size) raises :class:`~femfib.scene.SceneError` naming the
  key (``domain.points``, ``domain.file``, ``solver.mesh_size``, ...).
- A refinement polyline that leaves the domain only *warns* in :func:`build_mesh` (the mesh is still
  valid); :func:`mesh_for_scene` raises a SceneError naming ``fiber[i].points``, since a fiber node
  outside the cell cannot be simulated.
- gmsh runs in the calling thread, single-threaded and silent; it is initialized and finalized around
  each call (unless the caller already initialized it, in which case only our model is removed).
"""

from __future__ import annotations

import functools
import math
import os
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from femfib.geometry.curves import inside_polygon, topological_boundary
from femfib.geometry.occ import GmshSession, occ_geometry, positive_size, size_field, sizes_from_max
from femfib.scene.checks import fail
from femfib.scene.data import Domain

__all__ = ["CellMesh", "build_mesh", "mesh_for_scene", "mesh_polygon", "read_mesh", "write_mesh"]


# ----------------------------------------------------------------------------- the mesh


@dataclass(frozen=True, eq=False)
class CellMesh:
    """A linear triangle mesh of a cell.

    points: (n, 2) float; triangles: (m, 3) int, counter-clockwise; boundary_edges: physical name ->
    (k, 2) int array of boundary segments (node indices). Arrays are read-only (meshes are cached).
    """

    points: np.ndarray
    triangles: np.ndarray
    boundary_edges: dict[str, np.ndarray] = field(default_factory=dict)
    domain_name: str = "cell"

    def __post_init__(self):
        p = np.ascontiguousarray(self.points, dtype=float)
        t = np.ascontiguousarray(self.triangles, dtype=np.int64)
        if p.ndim != 2 or p.shape[1] != 2:
            raise ValueError(f"CellMesh.points must have shape (n, 2), got {p.shape}")
        if t.ndim != 2 or t.shape[1] != 3:
            raise ValueError(f"CellMesh.triangles must have shape (m, 3), got {t.shape}")
        edges = {}
        for name, e in self.boundary_edges.items():
            e = np.ascontiguousarray(e, dtype=np.int64).reshape(-1, 2)
            e.flags.writeable = False
            edges[str(name)] = e
        for a in (p, t):
            a.flags.writeable = False
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "triangles", t)
        object.__setattr__(self, "boundary_edges", edges)

    # geometry
    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_triangles(self) -> int:
        return len(self.triangles)

    def signed_areas(self) -> np.ndarray:
        p, t = self.points, self.triangles
        a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
        return 0.5 * ((b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0]))

    @property
    def area(self) -> float:
        return float(np.sum(self.signed_areas()))

    def edges(self) -> np.ndarray:
        """Unique edges (e, 2), each sorted."""
        t = self.triangles
        e = np.sort(np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]]), axis=1)
        return np.unique(e, axis=0)

    def edge_lengths(self) -> np.ndarray:
        e = self.edges()
        return np.linalg.norm(self.points[e[:, 1]] - self.points[e[:, 0]], axis=1)

    @property
    def h_max(self) -> float:
        return float(self.edge_lengths().max())

    @property
    def h_min(self) -> float:
        return float(self.edge_lengths().min())

    def topological_boundary(self) -> np.ndarray:
        """Edges used by exactly one triangle, oriented with the domain on their left."""
        return topological_boundary(self.triangles)

    def contains(self, xy) -> np.ndarray:
        """True for points inside the meshed domain (even-odd rule on the boundary edges)."""
        return inside_polygon(np.atleast_2d(np.asarray(xy, float)), self.points, self.topological_boundary())

    # scikit-fem
    def to_skfem(self):
        """skfem.MeshTri with ``boundaries`` set from the named edges (facet indices)."""
        import skfem

        m = skfem.MeshTri(np.ascontiguousarray(self.points.T), np.ascontiguousarray(self.triangles.T))
        f = np.sort(m.facets, axis=0)
        n = self.n_points
        keys = f[0].astype(np.int64) * n + f[1]
        order = np.argsort(keys)
        sk = keys[order]
        bnd = {}
        for name, e in self.boundary_edges.items():
            es = np.sort(e, axis=1)
            q = es[:, 0] * n + es[:, 1]
            pos = np.searchsorted(sk, q)
            pos = np.minimum(pos, len(sk) - 1)
            if len(q) and not np.all(sk[pos] == q):
                raise ValueError(f"boundary '{name}' has edges that are not facets of the mesh")
            bnd[name] = np.sort(order[pos])
        return m.with_boundaries(bnd) if bnd else m

    def __repr__(self):
        return (
            f"CellMesh({self.n_points} points, {self.n_triangles} triangles, "
            f"boundaries={sorted(self.boundary_edges)}, area={self.area:.6g})"
        )


def _sample_polyline(line: np.ndarray, spacing: float) -> np.ndarray:
    line = np.asarray(line, float).reshape(-1, 2)
    out = [line[:1]]
    for a, b in zip(line[:-1], line[1:]):
        k = max(1, int(math.ceil(np.linalg.norm(b - a) / spacing)))
        s = np.arange(1, k + 1)[:, None] / k
        out.append(a + s * (b - a))
    return np.concatenate(out)


def _extract(gmsh, surface_name: str = "cell") -> CellMesh:
    """The current gmsh model's triangles in physical surface `surface_name` and its named curves."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = np.asarray(coords).reshape(-1, 3)[:, :2]
    tags = np.asarray(tags, dtype=np.int64)
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags] = np.arange(len(tags))

    def elements(dim, etype, entities):
        out = []
        for ent in entities:
            types, _, nodes = gmsh.model.mesh.getElements(dim, ent)
            for ty, nd in zip(types, nodes):
                if ty == etype:
                    out.append(np.asarray(nd, dtype=np.int64).reshape(-1, 2 if dim == 1 else 3))
                else:
                    raise RuntimeError(f"gmsh produced element type {ty} on a {dim}D entity; expected linear")
        return np.concatenate(out) if out else np.zeros((0, 2 if dim == 1 else 3), np.int64)

    surf_groups = [t for d, t in gmsh.model.getPhysicalGroups(2) if gmsh.model.getPhysicalName(2, t) == surface_name]
    if not surf_groups:
        raise RuntimeError(f"gmsh model has no physical surface named '{surface_name}'")
    tri = elements(2, 2, gmsh.model.getEntitiesForPhysicalGroup(2, surf_groups[0]))
    named = {}
    for _, t in gmsh.model.getPhysicalGroups(1):
        name = gmsh.model.getPhysicalName(1, t) or f"physical{t}"
        named[name] = elements(1, 1, gmsh.model.getEntitiesForPhysicalGroup(1, t))
    return _compact(coords, lookup[tri], {k: lookup[v] for k, v in named.items()})


def _compact(points, tri, named) -> CellMesh:
    """Keep only nodes used by triangles, orient triangles counter-clockwise, add 'boundary'."""
    used = np.unique(tri)
    new = np.full(len(points), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    p = points[used]
    t = new[tri]
    a, b, c = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    sa = (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])
    t[sa < 0] = t[sa < 0][:, [0, 2, 1]]
    edges = {}
    for name, e in named.items():
        e = new[e]
        if np.any(e < 0):
            raise ValueError(f"boundary '{name}' uses nodes that belong to no triangle")
        edges[name] = e
    if "boundary" not in edges:
        edges["boundary"] = topological_boundary(t)
    return CellMesh(points=p, triangles=t, boundary_edges=edges)


# ----------------------------------------------------------------------------- public API


def build_mesh(
    domain: Domain,
    mesh_size: float,
    refine_near: Sequence | None = None,
    refine_size: float | None = None,
    refine_distance: float | None = None,
    *,
    grading: float = 0.3,
) -> CellMesh:
    """Mesh `domain` with linear triangles of size `mesh_size`.

    refine_near: polylines ((k, 2) arrays, e.g. fiber positions). Within `refine_distance` of them
    (default 4 refine_size) the size is `refine_size`; beyond, it grows linearly with slope `grading`
    (size increase per unit distance) up to `mesh_size`.
    """
    if not isinstance(domain, Domain):
        raise TypeError(f"build_mesh needs a femfib.scene.Domain, got {type(domain).__name__}")
    h = positive_size("solver.mesh_size", mesh_size)
    lines = [np.asarray(l, float).reshape(-1, 2) for l in (refine_near or [])]
    lines = [l for l in lines if len(l)]
    if lines:
        if refine_size is None:
            fail("solver.fiber_mesh_size", "refine_near is given but refine_size is not")
        hr = positive_size("solver.fiber_mesh_size", refine_size)
        if hr >= h:
            lines = []  # nothing to refine
        dist = 4.0 * hr if refine_distance is None else float(refine_distance)
        if not (math.isfinite(dist) and dist >= 0):
            fail("refine_distance", f"must be >= 0, got {refine_distance}")
    if not (0 < grading and math.isfinite(grading)):
        raise ValueError(f"grading must be > 0, got {grading}")

    with GmshSession() as gmsh:
        surf, groups = occ_geometry(gmsh, domain, h)
        for name, curves in groups.items():
            gmsh.model.setPhysicalName(1, gmsh.model.addPhysicalGroup(1, curves), name)
        gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [surf]), "cell")

        sizes_from_max(gmsh, h)
        gmsh.option.setNumber("Mesh.RecombineAll", 0)
        samples = np.concatenate([_sample_polyline(l, hr / 2) for l in lines]) if lines else None
        size_field(gmsh, gmsh.model.occ, h, samples, hr if lines else None, dist if lines else 0.0, grading)
        gmsh.model.mesh.generate(2)
        mesh = _extract(gmsh)

    if lines:
        pts = np.concatenate(lines)
        out = ~mesh.contains(pts)
        if np.any(out):
            x, y = pts[np.argmax(out)]
            warnings.warn(
                f"build_mesh: {int(out.sum())} refinement point(s) lie outside the domain, e.g. ({x:.4g}, {y:.4g})",
                stacklevel=2,
            )
    return mesh


def mesh_polygon(
    points, mesh_size: float, refine_near=None, refine_size: float | None = None, *, grading: float = 0.3
) -> CellMesh:
    """Mesh the closed polygon through `points` (k, 2), keeping every one of them as a mesh vertex (a
    free outline's remesh: the domain is exactly the polygon). Edges longer than the local size are
    split on the straight segment (the new vertices lie on it), so the polygon's area is kept to
    round-off; inside, triangles of size `mesh_size` (gmsh's built-in kernel, Frontal-Delaunay), graded
    to `refine_size` within 4 refine_size of the polylines `refine_near` as :func:`build_mesh` grades."""
    P = np.asarray(points, float).reshape(-1, 2)
    h = positive_size("solver.mesh_size", mesh_size)
    lines = [np.asarray(l, float).reshape(-1, 2) for l in (refine_near or [])]
    lines = [l for l in lines if len(l)]
    hr = positive_size("solver.fiber_mesh_size", refine_size) if lines else None
    if lines and hr >= h:
        lines = []
    with GmshSession() as gmsh:
        geo = gmsh.model.geo
        pt = [geo.addPoint(x, y, 0.0) for x, y in P]
        n = len(pt)
        lines_ = [geo.addLine(pt[k], pt[(k + 1) % n]) for k in range(n)]
        surf = geo.addPlaneSurface([geo.addCurveLoop(lines_)])
        geo.synchronize()
        for k, line in enumerate(lines_):
            length = float(np.linalg.norm(P[(k + 1) % n] - P[k]))
            size = h
            if lines:  # the local size at the edge's midpoint
                mid = 0.5 * (P[k] + P[(k + 1) % n])
                d = min(float(np.min(np.linalg.norm(_sample_polyline(l, hr / 2) - mid, axis=1))) for l in lines)
                size = float(np.clip(hr + (d - 4.0 * hr) * grading, hr, h))
            gmsh.model.mesh.setTransfiniteCurve(line, max(2, int(math.ceil(length / size)) + 1))
        gmsh.model.setPhysicalName(1, gmsh.model.addPhysicalGroup(1, lines_), "boundary")
        gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, [surf]), "cell")
        sizes_from_max(gmsh, h)
        gmsh.option.setNumber("Mesh.RecombineAll", 0)
        samples = np.concatenate([_sample_polyline(l, hr / 2) for l in lines]) if lines else None
        size_field(gmsh, geo, h, samples, hr, 4.0 * hr if lines else 0.0, grading)
        gmsh.model.mesh.generate(2)
        return _extract(gmsh)


def _file_stamp(domain: Domain):
    if domain.shape == "mask" or (domain.shape == "outline" and not domain.points and domain.file):
        try:
            st = os.stat(domain.file)
            return (st.st_mtime_ns, st.st_size)
        except OSError:
            return None
    return None


@functools.lru_cache(maxsize=32)
def _cached_mesh(domain, mesh_size, lines, refine_size, refine_distance, stamp):
    refine = [np.asarray(l, float) for l in lines] if lines else None
    return build_mesh(domain, mesh_size, refine, refine_size, refine_distance)


def mesh_for_scene(scene) -> CellMesh:
    """The mesh a FEM run of `scene` uses: scene.domain at scene.solver.mesh_size, graded to
    scene.solver.fiber_mesh_size within 4 fiber_mesh_size of the fibers' initial polylines.

    Cached in-process on (domain, sizes, fiber polylines), so sweeps over physics don't remesh.
    Raises SceneError naming ``fiber[i].points`` if a fiber's initial polyline leaves the domain.
    """
    solver = scene.solver
    if getattr(solver, "mesh_file", None):
        mesh = read_mesh(solver.mesh_file)
        _check_fibers_inside(scene, mesh)
        return mesh
    lines = ()
    hr = solver.fiber_mesh_size
    if scene.fibers and hr is not None and hr < solver.mesh_size:
        lines = tuple(tuple(f.points) + ((f.points[0],) if f.closed else ()) for f in scene.fibers)
    dist = 4.0 * hr if lines else None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        mesh = _cached_mesh(
            scene.domain, float(solver.mesh_size), lines, hr if lines else None, dist, _file_stamp(scene.domain)
        )
    _check_fibers_inside(scene, mesh)
    return mesh


def _check_fibers_inside(scene, mesh: CellMesh) -> None:
    for i, f in enumerate(scene.fibers):
        pts = np.asarray(f.points, float)
        inside = mesh.contains(pts)
        if not np.all(inside):
            k = int(np.argmin(inside))
            fail(
                f"fiber[{i}].points",
                f"point {k} {tuple(pts[k])} of fiber '{f.name}' lies outside the {scene.domain.shape} domain",
            )


mesh_for_scene.cache_clear = _cached_mesh.cache_clear  # type: ignore[attr-defined]
mesh_for_scene.cache_info = _cached_mesh.cache_info  # type: ignore[attr-defined]


def write_mesh(mesh: CellMesh, path: str | os.PathLike) -> Path:
    """Write `mesh` as a gmsh 2.2 ASCII .msh, keeping physical names.

    Each named edge set becomes its own line block (edges in several groups, such as a rectangle's
    sides and "boundary", are written once per group, as gmsh itself does in format 2.2).
    """
    import meshio

    path = Path(path)
    names = sorted(mesh.boundary_edges, key=lambda s: (s != "boundary", s))
    field_data = {mesh.domain_name: np.array([1, 2])}
    cells, phys, geom = [], [], []
    for k, name in enumerate(names, start=1):
        tag = k + 1
        field_data[name] = np.array([tag, 1])
        cells.append(("line", np.asarray(mesh.boundary_edges[name])))
        phys.append(np.full(len(mesh.boundary_edges[name]), tag, dtype=np.int32))
        geom.append(np.full(len(mesh.boundary_edges[name]), k, dtype=np.int32))
    cells.append(("triangle", np.asarray(mesh.triangles)))
    phys.append(np.ones(mesh.n_triangles, dtype=np.int32))
    geom.append(np.ones(mesh.n_triangles, dtype=np.int32))
    pts3 = np.column_stack([mesh.points, np.zeros(mesh.n_points)])
    m = meshio.Mesh(pts3, cells, cell_data={"gmsh:physical": phys, "gmsh:geometrical": geom}, field_data=field_data)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(path.name + ".tmp")
    meshio.write(tmp, m, file_format="gmsh22", binary=False)
    os.replace(tmp, path)
    return path


def read_mesh(path: str | os.PathLike) -> CellMesh:
    """Read a gmsh .msh (2.2 or 4.1) with a physical surface (named "cell", or the only one) and
    named physical curves. Missing "boundary" is rebuilt from the triangles."""
    import meshio

    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f"mesh file '{path}' does not exist")
    try:
        m = meshio.read(path, file_format="gmsh")
    except Exception as e:  # noqa: BLE001
        raise ValueError(f"mesh file '{path}' cannot be read as a gmsh .msh: {e}") from None
    points = np.asarray(m.points)[:, :2]
    tag_name = {(int(v[1]), int(v[0])): k for k, v in m.field_data.items()}  # (dim, tag) -> name
    phys = m.cell_data.get("gmsh:physical")
    tri_blocks, named = [], {}
    surface_names = [k for k, v in m.field_data.items() if int(v[1]) == 2]
    surf = "cell" if "cell" in surface_names else (surface_names[0] if len(surface_names) == 1 else None)
    for b, block in enumerate(m.cells):
        pt = None if phys is None else np.asarray(phys[b])
        if block.type == "triangle":
            if surf is None or pt is None:
                tri_blocks.append(block.data)
            else:
                tri_blocks.append(block.data[pt == m.field_data[surf][0]])
        elif block.type == "line":
            if m.cell_sets and any(k in m.cell_sets for k in tag_name.values()):
                continue  # handled below from cell_sets
            if pt is None:
                continue
            for tg in np.unique(pt):
                name = tag_name.get((1, int(tg)))
                if name is not None:
                    named.setdefault(name, []).append(block.data[pt == tg])
        elif block.type in ("vertex",):
            continue
        elif block.type.startswith("triangle") or block.type.startswith("line"):
            raise ValueError(f"mesh file '{path}': only linear elements are supported, found {block.type}")
    if m.cell_sets and any(k in m.cell_sets for k in tag_name.values()):  # msh 4.1
        for (dim, _), name in tag_name.items():
            if dim != 1 or name not in m.cell_sets:
                continue
            for b, idx in enumerate(m.cell_sets[name]):
                if idx is not None and len(idx) and m.cells[b].type == "line":
                    named.setdefault(name, []).append(m.cells[b].data[np.asarray(idx)])
    if not tri_blocks or not sum(len(t) for t in tri_blocks):
        raise ValueError(f"mesh file '{path}' holds no triangles")
    tri = np.concatenate(tri_blocks).astype(np.int64)
    named = {k: np.concatenate(v).astype(np.int64) for k, v in named.items()}
    mesh = _compact(points, tri, named)
    return CellMesh(mesh.points, mesh.triangles, mesh.boundary_edges, domain_name=surf or "cell")
