"""The fields of one saved frame (velocity, m, b on the mesh) as the VTU files and pictures need them."""

from __future__ import annotations

import numpy as np

from femfib.model import Model
from femfib.stepping.stepper import State


def frame_fields(model: Model, state: State):
    """(points (n, 3), cells, point_data, cell_data) of the network fields for one VTU file."""
    model = model.at(state.mesh)
    net = model.network
    if model.kind == "fd":
        g = model.grid
        x, y = g.nodes()
        X, Y = np.meshgrid(x, y, indexing="ij")
        pts = np.column_stack([X.ravel(), Y.ravel(), np.zeros(X.size)])
        idx = np.arange(X.size).reshape(X.shape)
        quads = np.column_stack(
            [idx[:-1, :-1].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel(), idx[:-1, 1:].ravel()]
        )
        vel = net.velocity_at_nodes(state.u).reshape(-1, 2)
        point_data = {"velocity": np.column_stack([vel, np.zeros(len(vel))])}
        cell_data = {}
        if state.m is not None:
            cell_data = {"bound_myosin": [np.ravel(state.m)], "free_myosin": [np.ravel(state.b)]}
        return pts, [("quad", quads)], point_data, cell_data
    mesh = model.grid
    pts = np.column_stack([mesh.p.T, np.zeros(mesh.p.shape[1])])
    vel = net.velocity_at_vertices(state.u)
    point_data = {"velocity": np.column_stack([vel, np.zeros(len(vel))])}
    if state.m is not None:
        mv, bv = model.transport.values_at_vertices(state.m, state.b)
        point_data.update(bound_myosin=mv, free_myosin=bv)
    return pts, [("triangle", mesh.t.T)], point_data, {}


def frame_fields_p2(model: Model, state: State):
    """The FEM fields of one frame on quadratic triangles ("triangle6", which ParaView reads): the
    velocity at every Lagrange node of P2 (vertices and edge midpoints), m per triangle, b at every
    node (P1 free myosin: the mean of the edge's ends at a midpoint). Other discretisations: as
    :func:`frame_fields`."""
    net = model.network
    if getattr(model, "dimension", 2) == 3:
        return _frame_fields_3d(model, state)
    if model.kind != "fem" or getattr(net, "order", 1) != 2:
        return frame_fields(model, state)
    sb = net.scalar_basis
    pts = np.column_stack([net.nodes, np.zeros(len(net.nodes))])
    vel = net.nodal_values(state.u)
    point_data = {"velocity": np.column_stack([vel, np.zeros(len(vel))])}
    cell_data = {}
    if state.m is not None:
        tr = model.transport
        b = np.asarray(state.b)
        if tr.n_b == sb.N:  # P2 free myosin: same nodes
            bn = b
        else:
            mesh = net.mesh
            bv = b[tr.b_basis.nodal_dofs[0]]
            bn = np.empty(sb.N)
            bn[sb.nodal_dofs[0]] = bv
            bn[sb.facet_dofs[0]] = 0.5 * (bv[mesh.facets[0]] + bv[mesh.facets[1]])
        point_data["free_myosin"] = bn
        cell_data["bound_myosin"] = [tr.cell_values(state.m)]
    return pts, [("triangle6", sb.element_dofs.T.copy())], point_data, cell_data


#: VTK's tetra10 edge order (0-1, 1-2, 0-2, 0-3, 1-3, 2-3) is scikit-fem's MeshTet edge order
#: (tests/test_fem3d_myosin.py checks the midpoints)
def _frame_fields_3d(model: Model, state: State):
    """A 3D frame: velocity at every Lagrange node on "tetra10" (P2) or "tetra" (P1), bound myosin
    per tetrahedron (P0), free myosin (P1) at the vertices and, on tetra10, the mean of the edge's
    ends at each midpoint."""
    net = model.network
    sb = net.scalar_basis
    pts = np.asarray(net.nodes, float)
    point_data = {"velocity": net.nodal_values(state.u)}
    cell_data = {}
    if state.m is not None:
        tr = model.transport
        bv = np.asarray(state.b)[tr.b_basis.nodal_dofs[0]]
        bn = np.empty(sb.N)
        bn[sb.nodal_dofs[0]] = bv
        if net.order == 2:
            e = net.mesh.edges
            bn[sb.edge_dofs[0]] = 0.5 * (bv[e[0]] + bv[e[1]])
        point_data["free_myosin"] = bn
        cell_data["bound_myosin"] = [tr.cell_values(state.m)]
    return pts, [("tetra10" if net.order == 2 else "tetra", sb.element_dofs.T.copy())], point_data, cell_data


def xyz(A) -> np.ndarray:
    """Points (n, 2) or (n, 3) as (n, 3): z = 0 for planar ones."""
    A = np.asarray(A, float)
    return A if A.shape[1] == 3 else np.column_stack([A, np.zeros(len(A))])
