"""Tetrahedral meshes of three-dimensional cells, made with gmsh's OCC kernel.

Builders (each returns a :class:`CellMesh3D`: linear tetrahedra, positively oriented, with named
boundary faces):

``box(origin, size, mesh_size)``            a rectangular block; faces ``basal`` (z = z0),
                                            ``apical`` (alias ``top``, z = z0 + size[2]), ``side``
``ball(center, radius, mesh_size)``         a ball; face ``boundary`` (the sphere)
``extruded(domain, thickness, mesh_size)``  a 2D domain (any :class:`femfib.scene.Domain`, its
                                            geometry built by :mod:`femfib.meshes`) extruded from
                                            z = 0 to z = thickness; ``basal``, ``apical``, ``side``
``spread_cell(domain, height, mesh_size)``  a flattened cell on the substrate: the footprint
                                            ``domain`` at z = 0 under a dome (see below)
``sphere_in_ball(a, R, mesh_size)``         the network outside a sphere of radius a inside a ball
                                            of radius R (the drag problem, studies/sphere_drag_3d);
                                            faces ``sphere`` and ``outer``

Every mesh also has ``boundary`` (all boundary faces) and the volume is named ``cell``. Mesh sizes:
``mesh_size`` everywhere, graded to ``refine_size`` within ``refine_distance`` (default 4
refine_size) of given 3D polylines (a gmsh Distance + Threshold field, as in the 2D
:func:`femfib.meshes.build_mesh`), growing with slope ``grading`` beyond.

The spread cell's dome. The apical surface is the graph z = h(x, y) over the footprint, with

    h = h_rim + (height − h_rim) φ / max φ,      −Δφ = 1 in the footprint,  φ = 0 on its outline,

i.e. the small-slope shape of a membrane under uniform tension and pressure (Laplace's law,
T Δz = −p) pinned at the contact line: the cortex over a spread cell is such a membrane. It is
smooth for any footprint (masks and concave outlines included, unlike a graph of the distance to
the outline, which creases along the medial axis) and needs no OCC offset curves or fillets (an
OCC fillet of radius ≈ height gives a flat pancake with a vertical rim and fails on tight concave
arcs). ``h_rim`` (default 0.1 height) is the thickness at the edge, the lamella: a zero-thickness
edge would give degenerate tetrahedra. The mesh is the footprint's triangle mesh extruded in
``layers`` structured layers (tetrahedra) and mapped z → z h(x, y); φ is solved with P1 on that
same triangle mesh, so every node sits over a node where φ is known.

gmsh runs in the calling (main) thread, silent and single-threaded, initialized and finalized
around each call (:class:`femfib.meshes._Gmsh`).
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from femfib.geometry.occ import GmshSession, occ_geometry, positive_size, size_field, sizes_from_max
from femfib.scene.checks import fail
from femfib.scene.data import Domain

__all__ = ["CellMesh3D", "box", "ball", "extruded", "spread_cell", "sphere_in_ball", "dome_height"]


# ----------------------------------------------------------------------------- the mesh


@dataclass(frozen=True, eq=False)
class CellMesh3D:
    """A linear tetrahedral mesh of a cell.

    points: (n, 3) float; tets: (m, 4) int, positively oriented; boundary_faces: name -> (k, 3) int
    arrays of boundary triangles (node indices). Arrays are read-only.
    """

    points: np.ndarray
    tets: np.ndarray
    boundary_faces: dict[str, np.ndarray] = field(default_factory=dict)
    domain_name: str = "cell"

    def __post_init__(self):
        p = np.ascontiguousarray(self.points, dtype=float)
        t = np.ascontiguousarray(self.tets, dtype=np.int64)
        if p.ndim != 2 or p.shape[1] != 3:
            raise ValueError(f"CellMesh3D.points must have shape (n, 3), got {p.shape}")
        if t.ndim != 2 or t.shape[1] != 4:
            raise ValueError(f"CellMesh3D.tets must have shape (m, 4), got {t.shape}")
        faces = {}
        for name, f in self.boundary_faces.items():
            f = np.ascontiguousarray(f, dtype=np.int64).reshape(-1, 3)
            f.flags.writeable = False
            faces[str(name)] = f
        for a in (p, t):
            a.flags.writeable = False
        object.__setattr__(self, "points", p)
        object.__setattr__(self, "tets", t)
        object.__setattr__(self, "boundary_faces", faces)

    @property
    def n_points(self) -> int:
        return len(self.points)

    @property
    def n_tets(self) -> int:
        return len(self.tets)

    def signed_volumes(self) -> np.ndarray:
        p, t = self.points, self.tets
        a = p[t[:, 0]]
        return np.einsum("ij,ij->i", p[t[:, 1]] - a, np.cross(p[t[:, 2]] - a, p[t[:, 3]] - a)) / 6.0

    @property
    def volume(self) -> float:
        return float(self.signed_volumes().sum())

    def face_area(self, name: str) -> float:
        f = self.boundary_faces[name]
        p = self.points
        return float(0.5 * np.linalg.norm(np.cross(p[f[:, 1]] - p[f[:, 0]], p[f[:, 2]] - p[f[:, 0]]), axis=1).sum())

    def edges(self) -> np.ndarray:
        t = self.tets
        pairs = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)]
        e = np.sort(np.concatenate([t[:, list(q)] for q in pairs]), axis=1)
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
        """Triangles used by exactly one tetrahedron (node indices, unoriented)."""
        t = self.tets
        f = np.sort(np.concatenate([t[:, [0, 1, 2]], t[:, [0, 1, 3]], t[:, [0, 2, 3]], t[:, [1, 2, 3]]]), axis=1)
        u, cnt = np.unique(f, axis=0, return_counts=True)
        return u[cnt == 1]

    def to_skfem(self):
        """skfem.MeshTet with ``boundaries`` set from the named faces (facet indices)."""
        import skfem

        m = skfem.MeshTet(np.ascontiguousarray(self.points.T), np.ascontiguousarray(self.tets.T))
        n = np.int64(self.n_points)
        f = np.sort(m.facets, axis=0).astype(np.int64)
        keys = (f[0] * n + f[1]) * n + f[2]
        order = np.argsort(keys)
        sk = keys[order]
        bnd = {}
        for name, fa in self.boundary_faces.items():
            fs = np.sort(fa, axis=1)
            q = (fs[:, 0] * n + fs[:, 1]) * n + fs[:, 2]
            pos = np.minimum(np.searchsorted(sk, q), len(sk) - 1)
            if len(q) and not np.all(sk[pos] == q):
                raise ValueError(f"boundary '{name}' has faces that are not facets of the mesh")
            bnd[name] = np.sort(order[pos])
        return m.with_boundaries(bnd) if bnd else m

    def __repr__(self):
        return (
            f"CellMesh3D({self.n_points} points, {self.n_tets} tets, "
            f"boundaries={sorted(self.boundary_faces)}, volume={self.volume:.6g})"
        )


# ----------------------------------------------------------------------------- gmsh helpers


def _sample_polyline3(line: np.ndarray, spacing: float) -> np.ndarray:
    line = np.asarray(line, float).reshape(-1, 3)
    out = [line[:1]]
    for a, b in zip(line[:-1], line[1:]):
        k = max(1, int(math.ceil(np.linalg.norm(b - a) / spacing)))
        s = np.arange(1, k + 1)[:, None] / k
        out.append(a + s * (b - a))
    return np.concatenate(out)


def _lines(refine_near, refine_size, h, refine_distance):
    lines = [np.asarray(l, float) for l in (refine_near or [])]
    for i, l in enumerate(lines):
        if l.ndim != 2 or l.shape[1] != 3:
            raise ValueError(f"refine_near[{i}] must be a (k, 3) array of 3D points, got shape {l.shape}")
    lines = [l for l in lines if len(l)]
    if not lines:
        return [], None, None
    if refine_size is None:
        fail("solver.fiber_mesh_size", "refine_near is given but refine_size is not")
    hr = positive_size("solver.fiber_mesh_size", refine_size)
    if hr >= h:
        return [], None, None
    dist = 4.0 * hr if refine_distance is None else float(refine_distance)
    if not (math.isfinite(dist) and dist >= 0):
        fail("refine_distance", f"must be >= 0, got {refine_distance}")
    return lines, hr, dist


def _size_field(gmsh, h, lines, hr, dist, grading):
    """Mesh.MeshSizeMax = h, and the Distance + Threshold field toward the polylines."""
    sizes_from_max(gmsh, h)
    opt = gmsh.option.setNumber
    opt("Mesh.Algorithm3D", 1)  # Delaunay
    opt("Mesh.MaxNumThreads3D", 1)
    opt("Mesh.Optimize", 1)
    samples = None
    if lines:
        if not (0 < grading and math.isfinite(grading)):
            raise ValueError(f"grading must be > 0, got {grading}")
        samples = np.concatenate([_sample_polyline3(l, hr / 2) for l in lines])
    size_field(gmsh, gmsh.model.occ, h, samples, hr, dist or 0.0, grading)


def _classify_faces(gmsh, vol: int, z0: float, z1: float) -> dict[str, list[int]]:
    """Boundary surfaces of the volume: basal (flat at z0), apical (flat at z1), side (the rest)."""
    out = {"basal": [], "apical": [], "side": []}
    span = max(abs(z1 - z0), 1e-300)
    for _, s in gmsh.model.getBoundary([(3, vol)], oriented=False):
        _, _, zmin, _, _, zmax = gmsh.model.getBoundingBox(2, abs(s))
        if abs(zmax - z0) < 1e-5 * span and abs(zmin - z0) < 1e-5 * span:
            out["basal"].append(abs(s))
        elif abs(zmin - z1) < 1e-5 * span and abs(zmax - z1) < 1e-5 * span:
            out["apical"].append(abs(s))
        else:
            out["side"].append(abs(s))
    return out


def _physical(gmsh, vol_tags: list[int], faces: dict[str, list[int]]):
    gmsh.model.setPhysicalName(3, gmsh.model.addPhysicalGroup(3, vol_tags), "cell")
    for name, tags in faces.items():
        if tags:
            gmsh.model.setPhysicalName(2, gmsh.model.addPhysicalGroup(2, tags), name)


def _extract3(gmsh) -> CellMesh3D:
    """The tetrahedra of physical volume 'cell' and the triangles of each named surface."""
    tags, coords, _ = gmsh.model.mesh.getNodes()
    coords = np.asarray(coords).reshape(-1, 3)
    tags = np.asarray(tags, dtype=np.int64)
    lookup = np.full(int(tags.max()) + 1, -1, dtype=np.int64)
    lookup[tags] = np.arange(len(tags))

    def elements(dim, etype, entities):
        out = []
        for ent in entities:
            types, _, nodes = gmsh.model.mesh.getElements(dim, ent)
            for ty, nd in zip(types, nodes):
                if ty != etype:
                    raise RuntimeError(f"gmsh produced element type {ty} on a {dim}D entity; expected linear simplices")
                out.append(np.asarray(nd, dtype=np.int64).reshape(-1, dim + 1))
        return np.concatenate(out) if out else np.zeros((0, dim + 1), np.int64)

    groups = {gmsh.model.getPhysicalName(d, t): (d, t) for d, t in gmsh.model.getPhysicalGroups()}
    d, t = groups["cell"]
    tet = lookup[elements(3, 4, gmsh.model.getEntitiesForPhysicalGroup(3, t))]
    named = {
        name: lookup[elements(2, 2, gmsh.model.getEntitiesForPhysicalGroup(2, t))]
        for name, (d, t) in groups.items()
        if d == 2
    }
    return _compact3(coords, tet, named)


def _compact3(points, tet, named) -> CellMesh3D:
    """Keep the nodes the tetrahedra use, orient them positively, add 'boundary' and the 'top' alias."""
    used = np.unique(tet)
    new = np.full(len(points), -1, dtype=np.int64)
    new[used] = np.arange(len(used))
    p = points[used]
    t = new[tet]
    a = p[t[:, 0]]
    vol = np.einsum("ij,ij->i", p[t[:, 1]] - a, np.cross(p[t[:, 2]] - a, p[t[:, 3]] - a))
    t[vol < 0] = t[vol < 0][:, [0, 2, 1, 3]]
    faces = {}
    for name, f in named.items():
        f = new[f]
        if np.any(f < 0):
            raise ValueError(f"boundary '{name}' uses nodes that belong to no tetrahedron")
        faces[name] = f
    if "apical" in faces:
        faces["top"] = faces["apical"]
    mesh = CellMesh3D(p, t, faces)
    if "boundary" not in faces:
        faces = dict(mesh.boundary_faces)
        faces["boundary"] = mesh.topological_boundary()
        mesh = CellMesh3D(p, t, faces)
    return mesh


def _generate(gmsh, vol_tags, faces, h, lines, hr, dist, grading) -> CellMesh3D:
    _physical(gmsh, vol_tags, faces)
    _size_field(gmsh, h, lines, hr, dist, grading)
    gmsh.model.mesh.generate(3)
    return _extract3(gmsh)


def _triple(key, v):
    try:
        v = tuple(float(x) for x in v)
    except TypeError:
        fail(key, f"must be a list of three numbers, got {v!r}")
    if len(v) != 3 or not all(math.isfinite(x) for x in v):
        fail(key, f"must be three finite numbers, got {v!r}")
    return v


# ----------------------------------------------------------------------------- builders


def box(
    origin: Sequence[float],
    size: Sequence[float],
    mesh_size: float,
    refine_near=None,
    refine_size: float | None = None,
    refine_distance: float | None = None,
    *,
    grading: float = 0.3,
) -> CellMesh3D:
    """The block [origin, origin + size] (size: three entries > 0)."""
    o, s = _triple("domain.origin", origin), _triple("domain.size", size)
    for k in range(3):
        if not s[k] > 0:
            fail(f"domain.size[{k}]", f"must be > 0, got {s[k]}")
    h = positive_size("solver.mesh_size", mesh_size)
    lines, hr, dist = _lines(refine_near, refine_size, h, refine_distance)
    with GmshSession() as gmsh:
        vol = gmsh.model.occ.addBox(*o, *s)
        gmsh.model.occ.synchronize()
        faces = _classify_faces(gmsh, vol, o[2], o[2] + s[2])
        return _generate(gmsh, [vol], faces, h, lines, hr, dist, grading)


def ball(
    center: Sequence[float],
    radius: float,
    mesh_size: float,
    refine_near=None,
    refine_size: float | None = None,
    refine_distance: float | None = None,
    *,
    grading: float = 0.3,
) -> CellMesh3D:
    """The ball |x − center| < radius; its sphere is the face 'boundary'."""
    c = _triple("domain.center", center)
    r = positive_size("domain.radius", radius)
    h = positive_size("solver.mesh_size", mesh_size)
    lines, hr, dist = _lines(refine_near, refine_size, h, refine_distance)
    with GmshSession() as gmsh:
        vol = gmsh.model.occ.addSphere(*c, r)
        gmsh.model.occ.synchronize()
        surf = [abs(t) for _, t in gmsh.model.getBoundary([(3, vol)], oriented=False)]
        return _generate(gmsh, [vol], {"boundary": surf}, h, lines, hr, dist, grading)


def sphere_in_ball(
    a: float, R: float, mesh_size: float, sphere_size: float | None = None, *, grading: float = 0.3
) -> CellMesh3D:
    """The shell a < |x| < R, graded from `sphere_size` (default a/4) on the sphere |x| = a to
    `mesh_size` (with slope `grading`); faces 'sphere' and 'outer'."""
    a = positive_size("a", a)
    R = positive_size("R", R)
    if not R > a:
        raise ValueError(f"sphere_in_ball needs R > a, got a = {a}, R = {R}")
    h = positive_size("solver.mesh_size", mesh_size)
    hs = a / 4 if sphere_size is None else positive_size("sphere_size", sphere_size)
    with GmshSession() as gmsh:
        occ = gmsh.model.occ
        outer, inner = occ.addSphere(0, 0, 0, R), occ.addSphere(0, 0, 0, a)
        (out,), _ = occ.cut([(3, outer)], [(3, inner)])
        occ.synchronize()
        vol = out[1]
        faces = {"sphere": [], "outer": []}
        for _, s in gmsh.model.getBoundary([(3, vol)], oriented=False):
            xmin, *_, xmax, _, _ = gmsh.model.getBoundingBox(2, abs(s))
            faces["sphere" if xmax - xmin < a + R else "outer"].append(abs(s))
        _physical(gmsh, [vol], faces)
        _size_field(gmsh, h, [], None, None, grading)
        fld = gmsh.model.mesh.field
        fd = fld.add("Distance")
        fld.setNumbers(fd, "SurfacesList", faces["sphere"])
        fld.setNumber(fd, "Sampling", 60)
        ft = fld.add("Threshold")
        fld.setNumber(ft, "InField", fd)
        fld.setNumber(ft, "SizeMin", hs)
        fld.setNumber(ft, "SizeMax", h)
        fld.setNumber(ft, "DistMin", 0.0)
        fld.setNumber(ft, "DistMax", (h - hs) / grading)
        fld.setAsBackgroundMesh(ft)
        gmsh.option.setNumber("Mesh.MeshSizeFromCurvature", 0)
        gmsh.model.mesh.generate(3)
        return _extract3(gmsh)


def extruded(
    domain: Domain,
    thickness: float,
    mesh_size: float,
    refine_near=None,
    refine_size: float | None = None,
    refine_distance: float | None = None,
    *,
    grading: float = 0.3,
) -> CellMesh3D:
    """The 2D `domain` (its OCC geometry as femfib.meshes builds it) times [0, thickness]."""
    if not isinstance(domain, Domain):
        raise TypeError(f"extruded needs a femfib.scene.Domain, got {type(domain).__name__}")
    H = positive_size("domain.thickness", thickness)
    h = positive_size("solver.mesh_size", mesh_size)
    lines, hr, dist = _lines(refine_near, refine_size, h, refine_distance)
    with GmshSession() as gmsh:
        surf, _ = occ_geometry(gmsh, domain)
        out = gmsh.model.occ.extrude([(2, surf)], 0.0, 0.0, H)
        gmsh.model.occ.synchronize()
        vols = [t for d, t in out if d == 3]
        faces = _classify_faces(gmsh, vols[0], 0.0, H)
        return _generate(gmsh, vols, faces, h, lines, hr, dist, grading)


def dome_height(points2d: np.ndarray, triangles: np.ndarray, height: float, h_rim: float) -> np.ndarray:
    """h at the nodes of a footprint's triangle mesh: h_rim + (height − h_rim) φ/max φ with
    −Δφ = 1, φ = 0 on the outline (P1, scikit-fem)."""
    import skfem
    from skfem.helpers import dot, grad

    m = skfem.MeshTri(np.ascontiguousarray(points2d.T), np.ascontiguousarray(triangles.T))
    basis = skfem.Basis(m, skfem.ElementTriP1())

    @skfem.BilinearForm
    def laplace(u, v, w):
        return dot(grad(u), grad(v))

    @skfem.LinearForm
    def one(v, w):
        return v

    phi = skfem.solve(*skfem.condense(laplace.assemble(basis), one.assemble(basis), D=basis.get_dofs()))
    return h_rim + (height - h_rim) * phi / phi.max()


def spread_cell(
    domain: Domain,
    height: float,
    mesh_size: float,
    refine_near=None,
    refine_size: float | None = None,
    refine_distance: float | None = None,
    *,
    h_rim: float | None = None,
    layers: int | None = None,
    grading: float = 0.3,
) -> CellMesh3D:
    """A spread cell: footprint `domain` on z = 0 under the dome z = h(x, y) of the module docstring
    (max `height`, `h_rim` at the edge, default 0.1 height), in `layers` structured layers of
    tetrahedra (default max(2, ceil(height / mesh_size))). Refinement: the footprint mesh is graded
    toward the polylines (their distance in 3D from the basal plane counts), the layers follow it."""
    if not isinstance(domain, Domain):
        raise TypeError(f"spread_cell needs a femfib.scene.Domain, got {type(domain).__name__}")
    H = positive_size("domain.height", height)
    rim = 0.1 * H if h_rim is None else float(h_rim)
    if not (0 < rim <= H):
        fail("domain.rim", f"must be in (0, height = {H}], got {rim}")
    h = positive_size("solver.mesh_size", mesh_size)
    n_layers = max(2, math.ceil(H / h)) if layers is None else int(layers)
    if n_layers < 1:
        fail("domain.layers", f"must be >= 1, got {layers}")
    lines, hr, dist = _lines(refine_near, refine_size, h, refine_distance)
    with GmshSession() as gmsh:
        surf, _ = occ_geometry(gmsh, domain)
        out = gmsh.model.occ.extrude([(2, surf)], 0.0, 0.0, 1.0, numElements=[n_layers], recombine=False)
        gmsh.model.occ.synchronize()
        vols = [t for d, t in out if d == 3]
        faces = _classify_faces(gmsh, vols[0], 0.0, 1.0)
        mesh = _generate(gmsh, vols, faces, h, lines, hr, dist, grading)
    # map the unit-height prism onto the dome: z -> z h(x, y), h from the basal triangles
    p = np.array(mesh.points)
    basal = mesh.boundary_faces["basal"]
    bnodes = np.unique(basal)
    local = np.full(mesh.n_points, -1, dtype=np.int64)
    local[bnodes] = np.arange(len(bnodes))
    hb = dome_height(p[bnodes, :2], local[basal], H, rim)
    from scipy.spatial import cKDTree

    d, k = cKDTree(p[bnodes, :2]).query(p[:, :2])
    if d.max() > 1e-9 * max(1.0, float(np.ptp(p[:, :2]))):
        raise RuntimeError("spread_cell: the extruded mesh's nodes do not sit over its basal nodes")
    p[:, 2] *= hb[k]
    cell = CellMesh3D(p, mesh.tets, mesh.boundary_faces)
    if np.any(cell.signed_volumes() <= 0):
        raise RuntimeError("spread_cell: the dome mapping inverted tetrahedra")
    if lines:
        pts = np.concatenate(lines)
        if np.any(pts[:, 2] < 0):
            warnings.warn("spread_cell: refinement points below the substrate (z < 0)", stacklevel=2)
    return cell
