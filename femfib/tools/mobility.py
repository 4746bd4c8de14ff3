"""Measured mobilities of points and fibers in a discretised network, and the FEM drag of a disk."""

from __future__ import annotations

import numpy as np

from femfib.fibers.drag import disk_drag

__all__ = ["point_mobility", "line_mobility", "disk_drag_fem", "domain_correction", "local_spacing", "mean_edge_near"]


# ----------------------------------------------------------------------------- measurements


def _unit(direction, k):
    d = np.asarray(direction, dtype=float)
    d = np.broadcast_to(d, (k, 2)) if d.ndim == 1 else d
    return d / np.linalg.norm(d, axis=1)[:, None]


def point_mobility(network, x, direction=(1.0, 0.0)):
    """e·(P A⁻¹ Pᵀ e) at x: velocity along e at x per unit point force along e at x.

    x: one point (2,) -> float, or k points (k, 2) -> (k,) (one solve per point, batched);
    direction: (2,) or (k, 2), normalised here.
    """
    X = np.atleast_2d(np.asarray(x, dtype=float))
    k = len(X)
    e = _unit(direction, k)
    P = network.interpolation(X)  # (2k, n)
    w = np.zeros((2 * k, k))
    w[2 * np.arange(k), np.arange(k)] = e[:, 0]
    w[2 * np.arange(k) + 1, np.arange(k)] = e[:, 1]
    loads = np.asarray(P.T @ w)
    U = network.solve(loads)  # (n, k)
    V = np.asarray(P @ U)  # (2k, k)
    m = np.einsum("ik,ik->k", w, V)
    return float(m[0]) if np.ndim(x) == 1 else m


def line_mobility(network, X, slip: float = 0.0) -> dict:
    """Mobility of a straight fiber of nodes X (N, 2) under a uniform force density f.

    Node forces are f × (trapezoid length of the node: Δq inside, Δq/2 at the ends); the returned
    numbers are the mean node velocity per unit f, along the fiber ("tangential") and across it
    ("normal"), and the same at the middle node ("tangential_mid", "normal_mid"). ``slip`` (1/γ)
    adds the modified-IBM term F/γ to each node's velocity.
    """
    X = np.asarray(X, dtype=float)
    t = X[-1] - X[0]
    t = t / np.linalg.norm(t)
    nrm = np.array([-t[1], t[0]])
    seg = np.linalg.norm(np.diff(X, axis=0), axis=1)
    wts = np.zeros(len(X))
    wts[:-1] += seg / 2
    wts[1:] += seg / 2
    P = network.interpolation(X)
    out = {}
    for name, e in (("tangential", t), ("normal", nrm)):
        F = (wts[:, None] * e[None, :]).ravel()
        U = (P @ network.solve(P.T @ F) + slip * F).reshape(-1, 2) @ e
        out[name] = float(U.mean())
        out[name + "_mid"] = float(U[len(X) // 2])
    return out


def mean_edge_near(mesh, x, radius: float) -> float:
    """Mean length of the edges of an skfem mesh whose midpoints lie within `radius` of x."""
    p = mesh.p
    f = mesh.facets
    mid = 0.5 * (p[:, f[0]] + p[:, f[1]])
    L = np.linalg.norm(p[:, f[1]] - p[:, f[0]], axis=0)
    d = np.linalg.norm(mid - np.asarray(x, float).reshape(2, 1), axis=0)
    near = d <= radius
    if not near.any():
        near = d <= d.min()
    return float(L[near].mean())


def local_spacing(network, x) -> float:
    """The length h of the r_h = c h law: grid spacing (FD), or the mean edge length of the mesh
    within 2 (mean edge) of x (FEM; for a fiber, FEMNetwork.spacing_near of its nodes)."""
    if hasattr(network, "mesh"):
        h0 = network.spacing_near(np.atleast_2d(x))
        return mean_edge_near(network.mesh, x, 2.0 * h0)
    return float(network.spacing)


# ----------------------------------------------------------------------------- FEM disk solve


def _hole_mesh(center, a, outer, h_near, h_far):
    """skfem.MeshTri of `outer` minus the disk (center, a); outer = ("box", x0, y0, x1, y1) or
    ("disk", cx, cy, R). Mesh size h_near on the hole, growing to h_far."""
    import gmsh
    import skfem

    gmsh.initialize(interruptible=False)
    try:
        gmsh.option.setNumber("General.Terminal", 0)
        gmsh.model.add("hole")
        occ = gmsh.model.occ
        if outer[0] == "box":
            _, x0, y0, x1, y1 = outer
            o = occ.addRectangle(x0, y0, 0, x1 - x0, y1 - y0)
        else:
            _, cx, cy, R = outer
            o = occ.addDisk(cx, cy, 0, R, R)
        h = occ.addDisk(center[0], center[1], 0, a, a)
        out, _ = occ.cut([(2, o)], [(2, h)])
        occ.synchronize()
        surf = [t for d, t in out if d == 2]
        gmsh.model.addPhysicalGroup(2, surf, name="cell")
        curves = [c for d, c in gmsh.model.getBoundary([(2, s) for s in surf], oriented=False) if d == 1]
        hole_curves = []
        for c in curves:
            xmin, ymin, _, xmax, ymax, _ = gmsh.model.getBoundingBox(1, abs(c))
            if xmax - xmin < 2.5 * a and ymax - ymin < 2.5 * a:
                hole_curves.append(abs(c))
        opt = gmsh.option.setNumber
        opt("Mesh.MeshSizeExtendFromBoundary", 0)
        opt("Mesh.MeshSizeFromPoints", 0)
        opt("Mesh.MeshSizeFromCurvature", 0)
        opt("Mesh.MeshSizeMax", h_far)
        opt("Mesh.Algorithm", 6)
        fld = gmsh.model.mesh.field
        fdist = fld.add("Distance")
        fld.setNumbers(fdist, "CurvesList", hole_curves)
        fld.setNumber(fdist, "Sampling", 400)
        fm = fld.add("MathEval")
        # size grows linearly with distance from the hole (graded, slope 0.25)
        fld.setString(fm, "F", f"Min({h_far}, {h_near} + 0.25*F{fdist})")
        fld.setAsBackgroundMesh(fm)
        gmsh.model.mesh.generate(2)
        _, coords, _ = gmsh.model.mesh.getNodes()
        tags, coords, _ = gmsh.model.mesh.getNodes()
        coords = np.asarray(coords).reshape(-1, 3)[:, :2]
        lookup = np.full(int(np.max(tags)) + 1, -1)
        lookup[np.asarray(tags, int)] = np.arange(len(tags))
        tris = []
        for s in surf:
            types, _, nodes = gmsh.model.mesh.getElements(2, s)
            for ty, nd in zip(types, nodes):
                if ty == 2:
                    tris.append(lookup[np.asarray(nd, int).reshape(-1, 3)])
        t = np.concatenate(tris)
    finally:
        gmsh.finalize()
    used = np.unique(t)
    new = np.full(len(coords), -1)
    new[used] = np.arange(len(used))
    p, t = coords[used], new[t]
    A_, B_, C_ = p[t[:, 0]], p[t[:, 1]], p[t[:, 2]]
    sa = (B_[:, 0] - A_[:, 0]) * (C_[:, 1] - A_[:, 1]) - (B_[:, 1] - A_[:, 1]) * (C_[:, 0] - A_[:, 0])
    t[sa < 0] = t[sa < 0][:, [0, 2, 1]]
    return skfem.MeshTri(np.ascontiguousarray(p.T), np.ascontiguousarray(t.T))


def disk_drag_fem(
    center, a, mu, lam, zeta, outer=("box", 0.0, 0.0, 1.0, 1.0), h_near=None, h_far=None, order: int = 2
) -> float:
    """Drag per unit velocity of a rigid disk (center, a) in the domain `outer` with free (no-stress)
    outer edges, by P2 FEM: u = e_x on the hole, the drag the x-reaction on the hole's dofs."""
    import scipy.sparse.linalg as spla
    from skfem import Basis, ElementTriP1, ElementTriP2, ElementVector, asm, condense

    from femfib.network.fem import bulk_form, drag_form, viscous_form

    h_near = a / 6.0 if h_near is None else h_near
    h_far = 0.05 if h_far is None else h_far
    mesh = _hole_mesh(center, a, outer, h_near, h_far)
    basis = Basis(mesh, ElementVector(ElementTriP2() if order == 2 else ElementTriP1()), intorder=2 * order)
    A = (asm(viscous_form(mu), basis) + asm(bulk_form(mu, lam), basis) + asm(drag_form(zeta), basis)).tocsr()
    bf = mesh.boundary_facets()
    mid = mesh.p[:, mesh.facets[:, bf]].mean(axis=1)
    hole = bf[np.linalg.norm(mid - np.asarray(center, float).reshape(2, 1), axis=0) < a * 1.01 + 1e-12]
    dofs = basis.get_dofs(hole)
    D = dofs.all()
    x = np.zeros(basis.N)
    comp_x = np.zeros(basis.N, bool)
    for k, v in dofs.nodal.items():
        if k == "u^1":
            comp_x[v] = True
    for k, v in dofs.facet.items():
        if k == "u^1":
            comp_x[v] = True
    x[comp_x] = 1.0
    Ai, bi, xi, I = condense(A, np.zeros(basis.N), x=x, D=D)
    x[I] = spla.spsolve(Ai.tocsc(), bi)
    r = A @ x
    return float(r[comp_x].sum())


def domain_correction(center, mu, lam, zeta, a0: float = 0.01, outer=("box", 0.0, 0.0, 1.0, 1.0), **kw) -> float:
    """Δ(x) = 1/D_domain(a0) − 1/D(a0): the mobility the finite domain adds to a small disk at x
    (independent of a0 for a0 ≪ distance to the edges; checked in the hydrodynamic_radius study)."""
    return 1.0 / disk_drag_fem(center, a0, mu, lam, zeta, outer=outer, **kw) - 1.0 / disk_drag(a0, mu, lam, zeta)
