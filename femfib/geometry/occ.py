"""gmsh sessions and the OCC geometry of a 2D domain (its named physical groups)."""

from __future__ import annotations

import math
import os

import numpy as np

from femfib.geometry.curves import domain_points, first_crossing, segment_intersection
from femfib.scene.checks import fail
from femfib.scene.data import Domain

RECTANGLE_SIDES = ("bottom", "right", "top", "left")


# ----------------------------------------------------------------------------- gmsh


class GmshSession:
    """Context: an initialized, quiet, single-threaded gmsh with a fresh model."""

    _count = 0

    def __enter__(self):
        import gmsh

        self.gmsh = gmsh
        self.owner = not gmsh.isInitialized()
        if self.owner:
            gmsh.initialize([], readConfigFiles=False, run=False, interruptible=False)
        GmshSession._count += 1
        self.name = f"femfib-{os.getpid()}-{GmshSession._count}"
        try:
            gmsh.option.setNumber("General.Terminal", 0)
            gmsh.option.setNumber("General.Verbosity", 1)
            gmsh.option.setNumber("General.NumThreads", 1)
            gmsh.option.setNumber("Mesh.MaxNumThreads2D", 1)
            gmsh.model.add(self.name)
        except BaseException:
            self._close()
            raise
        return gmsh

    def _close(self):
        gmsh = self.gmsh
        try:
            if self.name in gmsh.model.list():
                gmsh.model.setCurrent(self.name)
                gmsh.model.remove()
        finally:
            if self.owner:
                gmsh.finalize()

    def __exit__(self, *exc):
        self._close()
        return False


def occ_geometry(gmsh, domain: Domain, mesh_size: float | None = None):
    """Build the domain with the OCC kernel; return (surface tag, {name: [curve tags]}).

    mesh_size: the spacing a mask's traced outline is resampled at (femfib/mask.py)."""
    occ = gmsh.model.occ
    shape = domain.shape
    if shape == "rectangle":
        (x0, y0), (lx, ly) = domain.origin, domain.size
        corners = [(x0, y0), (x0 + lx, y0), (x0 + lx, y0 + ly), (x0, y0 + ly)]
        pt = [occ.addPoint(x, y, 0.0) for x, y in corners]
        lines = [occ.addLine(pt[k], pt[(k + 1) % 4]) for k in range(4)]  # bottom, right, top, left
        surf = occ.addPlaneSurface([occ.addCurveLoop(lines)])
        occ.synchronize()
        groups = {"boundary": lines}
        groups.update({name: [c] for name, c in zip(RECTANGLE_SIDES, lines)})
        return surf, groups
    if shape in ("disk", "ellipse"):
        (cx, cy) = domain.center
        if shape == "disk":
            a = b = float(domain.radius)
            angle = 0.0
        else:
            a, b = map(float, domain.semi_axes)
            angle = float(domain.angle)
            if a < b:  # OCC wants the major axis along x
                a, b, angle = b, a, angle + math.pi / 2
        surf = occ.addDisk(cx, cy, 0.0, a, b)
        if angle:
            occ.rotate([(2, surf)], cx, cy, 0.0, 0.0, 0.0, 1.0, angle)
    elif shape == "polygon":
        pts, _ = domain_points(domain)
        pt = [occ.addPoint(x, y, 0.0) for x, y in pts]
        n = len(pt)
        lines = [occ.addLine(pt[k], pt[(k + 1) % n]) for k in range(n)]
        surf = occ.addPlaneSurface([occ.addCurveLoop(lines)])
    elif shape in ("outline", "mask"):
        if shape == "mask":
            from femfib.geometry.mask import outline_points

            pts, key = outline_points(domain, mesh_size), "domain.file"
        else:
            pts, key = domain_points(domain)
        pt = [occ.addPoint(x, y, 0.0) for x, y in pts]
        curve = occ.addSpline(pt + [pt[0]])  # first == last: periodic C2 spline through the points
        occ.synchronize()
        check_spline(gmsh, curve, len(pts), key)
        surf = occ.addPlaneSurface([occ.addCurveLoop([curve])])
    else:  # pragma: no cover - Domain validates the shape
        fail("domain.shape", f"unknown shape {shape!r}")
    occ.synchronize()
    curves = [abs(t) for d, t in gmsh.model.getBoundary([(2, surf)], oriented=False)]
    return surf, {"boundary": curves}


def check_spline(gmsh, curve: int, n_points: int, key: str) -> None:
    lo, hi = gmsh.model.getParametrizationBounds(1, curve)
    m = int(min(max(24 * n_points, 200), 3000))
    u = np.linspace(lo[0], hi[0], m, endpoint=False)
    xyz = np.asarray(gmsh.model.getValue(1, curve, u)).reshape(-1, 3)[:, :2]
    hit = first_crossing(xyz, closed=True)
    if hit is not None:
        x, y = segment_intersection(xyz, *hit)
        fail(
            key,
            f"the smooth outline through the points crosses itself near ({x:.4g}, {y:.4g}); "
            f"move the points apart there or add points",
        )


def size_field(gmsh, kernel, h: float, samples=None, hr: float | None = None, dist: float = 0.0, grading: float = 0.3):
    """The background mesh size: `h` everywhere, or `hr` within `dist` of the points `samples` ((n, 2)
    or (n, 3)), growing linearly with slope `grading` to `h` beyond (gmsh's Distance and Threshold
    fields; the points are added to the geometry `kernel`, gmsh.model.occ or gmsh.model.geo)."""
    fld = gmsh.model.mesh.field
    if samples is not None and len(samples):
        ptags = [kernel.addPoint(*(list(map(float, x)) + [0.0] * (3 - len(x)))) for x in samples]
        kernel.synchronize()
        fd = fld.add("Distance")
        fld.setNumbers(fd, "PointsList", ptags)
        ft = fld.add("Threshold")
        fld.setNumber(ft, "InField", fd)
        fld.setNumber(ft, "SizeMin", hr)
        fld.setNumber(ft, "SizeMax", h)
        fld.setNumber(ft, "DistMin", dist)
        fld.setNumber(ft, "DistMax", dist + (h - hr) / grading)
        fld.setAsBackgroundMesh(ft)
    else:
        fc = fld.add("MathEval")
        fld.setString(fc, "F", repr(h))
        fld.setAsBackgroundMesh(fc)


def sizes_from_max(gmsh, h: float):
    """Element sizes set by ``Mesh.MeshSizeMax = h`` (and any size field) alone, not by the points,
    the curvature or the boundary; Frontal-Delaunay surface meshing, linear elements."""
    opt = gmsh.option.setNumber
    opt("Mesh.MeshSizeExtendFromBoundary", 0)
    opt("Mesh.MeshSizeFromPoints", 0)
    opt("Mesh.MeshSizeFromCurvature", 0)
    opt("Mesh.MeshSizeMin", 0.0)
    opt("Mesh.MeshSizeMax", h)
    opt("Mesh.Algorithm", 6)  # Frontal-Delaunay
    opt("Mesh.ElementOrder", 1)


def positive_size(key, v):
    try:
        v = float(v)
    except (TypeError, ValueError):
        fail(key, f"must be a number, got {v!r}")
    if not (math.isfinite(v) and v > 0):
        fail(key, f"must be > 0, got {v}")
    return v
