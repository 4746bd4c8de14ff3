"""The finite-difference reference: the paper's staggered (Arakawa C) grid on a rectangle.

Unknowns: u on the x-faces (x = x0 + i hx, y = y0 + (j + ½) hy) and v on the y-faces
(x = x0 + (i + ½) hx, y = y0 + j hy); myosin at cell centres.

The force balance div σ + f = ζ u with σ·n = 0 is discretised *variationally*: the discrete
energy

    ½ aₕ(u, u) = Σ_cells [μ (u_x² + v_y²) + ½ (λ − 2μ/3)(u_x + v_y)²] hx hy
               + Σ_nodes ½ μ (u_y + v_x)² w_node + Σ_faces ½ ζ |u|² w_face

uses the exact staggered differences u_x, v_y at cell centres, the shear u_y + v_x at the grid
nodes (centred inside, second-order one-sided [−2, 3, −1]/h on the edges and at the corners),
and trapezoidal weights on the boundary. Its Hessian A is symmetric positive definite by
construction and its natural boundary condition is the no-stress condition σ·n = 0, so no
ghost values are needed. In the interior the stencil is the paper's second-order one:
(λ + μ/3) D(D·u) + μ L u − ζ u = −D m − f. The myosin load is −Σ m div(v) hx hy, the discrete
adjoint of the divergence, and fiber forces are spread with the 4-point Peskin delta, whose
matrix P (interpolation) gives spreading as Pᵀ.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from femfib.network import OutsideDomainError, index_dtype

__all__ = ["StaggeredGrid", "FDNetwork", "peskin_phi"]


class StaggeredGrid:
    """Geometry and index maps of the C grid on [x0, x0 + Lx] × [y0, y0 + Ly]."""

    def __init__(self, origin, size, cells_along_longer_side: int):
        self.x0, self.y0 = map(float, origin)
        self.Lx, self.Ly = map(float, size)
        h = max(self.Lx, self.Ly) / cells_along_longer_side
        self.Nx = max(3, int(round(self.Lx / h)))
        self.Ny = max(3, int(round(self.Ly / h)))
        self.hx, self.hy = self.Lx / self.Nx, self.Ly / self.Ny
        self.nu = (self.Nx + 1) * self.Ny
        self.nv = self.Nx * (self.Ny + 1)
        self.n_dofs = self.nu + self.nv
        self.n_cells = self.Nx * self.Ny

    # coordinates ---------------------------------------------------------------
    def u_faces(self):
        x = self.x0 + self.hx * np.arange(self.Nx + 1)
        y = self.y0 + self.hy * (np.arange(self.Ny) + 0.5)
        return x, y

    def v_faces(self):
        x = self.x0 + self.hx * (np.arange(self.Nx) + 0.5)
        y = self.y0 + self.hy * np.arange(self.Ny + 1)
        return x, y

    def cell_centres(self):
        x = self.x0 + self.hx * (np.arange(self.Nx) + 0.5)
        y = self.y0 + self.hy * (np.arange(self.Ny) + 0.5)
        return x, y

    def nodes(self):
        return (self.x0 + self.hx * np.arange(self.Nx + 1), self.y0 + self.hy * np.arange(self.Ny + 1))

    def split(self, w: np.ndarray):
        """Velocity dofs -> (u on x-faces (Nx+1, Ny), v on y-faces (Nx, Ny+1))."""
        return w[: self.nu].reshape(self.Nx + 1, self.Ny), w[self.nu :].reshape(self.Nx, self.Ny + 1)

    def join(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        return np.concatenate([np.ravel(u), np.ravel(v)])

    def contains(self, X: np.ndarray) -> np.ndarray:
        X = np.atleast_2d(X)
        return (
            (X[:, 0] >= self.x0)
            & (X[:, 0] <= self.x0 + self.Lx)
            & (X[:, 1] >= self.y0)
            & (X[:, 1] <= self.y0 + self.Ly)
        )

    # difference operators --------------------------------------------------------
    def _d_faces_to_cells(self, n_faces: int, n_cells: int, h: float) -> sp.csr_matrix:
        """(f[i+1] − f[i]) / h along one axis: (n_cells × n_faces)."""
        return sp.diags([-np.ones(n_cells), np.ones(n_cells)], [0, 1], shape=(n_cells, n_faces)) / h

    def _d_centres_to_nodes(self, n_centres: int, h: float) -> sp.csr_matrix:
        """Derivative at the n+1 nodes of values at n centres: centred inside, one-sided at the ends."""
        n = n_centres
        D = sp.lil_matrix((n + 1, n))
        for k in range(1, n):
            D[k, k - 1], D[k, k] = -1.0, 1.0
        D[0, 0], D[0, 1], D[0, 2] = -2.0, 3.0, -1.0
        D[n, n - 1], D[n, n - 2], D[n, n - 3] = 2.0, -3.0, 1.0
        return (D / h).tocsr()

    def operators(self):
        """Sparse Dx (cells ← u), Dy (cells ← v), Uy (nodes ← u), Vx (nodes ← v), on the full dof vector."""
        Nx, Ny = self.Nx, self.Ny
        Ix, Iy = sp.identity(Nx), sp.identity(Ny)
        Dx = sp.kron(self._d_faces_to_cells(Nx + 1, Nx, self.hx), Iy)  # (Nx*Ny, (Nx+1)*Ny)
        Dy = sp.kron(Ix, self._d_faces_to_cells(Ny + 1, Ny, self.hy))  # (Nx*Ny, Nx*(Ny+1))
        Uy = sp.kron(sp.identity(Nx + 1), self._d_centres_to_nodes(Ny, self.hy))  # ((Nx+1)(Ny+1), nu)
        Vx = sp.kron(self._d_centres_to_nodes(Nx, self.hx), sp.identity(Ny + 1))  # ((Nx+1)(Ny+1), nv)
        Zu_c = sp.csr_matrix((self.n_cells, self.nv))
        Zv_c = sp.csr_matrix((self.n_cells, self.nu))
        DX = sp.hstack([Dx, Zu_c]).tocsr()
        DY = sp.hstack([Zv_c, Dy]).tocsr()
        S = sp.hstack([Uy, Vx]).tocsr()
        return DX, DY, S

    def trapezoid(self, n_points: int) -> np.ndarray:
        w = np.ones(n_points)
        w[0] = w[-1] = 0.5
        return w

    def face_weights(self) -> np.ndarray:
        area = self.hx * self.hy
        wu = np.outer(self.trapezoid(self.Nx + 1), np.ones(self.Ny)).ravel()
        wv = np.outer(np.ones(self.Nx), self.trapezoid(self.Ny + 1)).ravel()
        return area * np.concatenate([wu, wv])

    def node_weights(self) -> np.ndarray:
        return self.hx * self.hy * np.outer(self.trapezoid(self.Nx + 1), self.trapezoid(self.Ny + 1)).ravel()


def peskin_phi(r: np.ndarray) -> np.ndarray:
    """The 4-point kernel φ(r) of the paper's appendix (support |r| < 2, Σ φ = 1, Σ r φ = 0)."""
    r = np.abs(np.asarray(r, dtype=float))
    out = np.zeros_like(r)
    inner = r < 1.0
    outer = (r >= 1.0) & (r < 2.0)
    ri, ro = r[inner], r[outer]
    out[inner] = (3.0 - 2.0 * ri + np.sqrt(np.maximum(1.0 + 4.0 * ri - 4.0 * ri**2, 0.0))) / 8.0
    out[outer] = (5.0 - 2.0 * ro - np.sqrt(np.maximum(-7.0 + 12.0 * ro - 4.0 * ro**2, 0.0))) / 8.0
    return out


def peskin_weights(s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For positions s in grid-index units, (first index floor(s) − 1, the four weights
    φ(s − i) of the indices floor(s) − 1 … floor(s) + 2, shape s.shape + (4,)).

    With f = s − floor(s) the four distances are 1 + f, f, 1 − f, 2 − f, and both branches of φ
    share one root q = √(1 + 4f − 4f²): φ = (3 − 2f − q, 3 − 2f + q, 1 + 2f + q, 1 + 2f − q)/8."""
    base = np.floor(s)
    f = s - base
    q = np.sqrt(np.maximum(1.0 + 4.0 * f * (1.0 - f), 0.0))
    a, c = 3.0 - 2.0 * f, 1.0 + 2.0 * f
    w = np.stack([a - q, a + q, c + q, c - q], axis=-1) * 0.125
    return base.astype(np.int64) - 1, w


class FDNetwork:
    """Network solver on the staggered grid; assembled and factored once (see module docstring)."""

    def __init__(self, grid: StaggeredGrid, network):
        self.grid = grid
        self.network = network
        mu, lam, zeta = network.mu, network.lam, network.zeta
        DX, DY, S = grid.operators()
        div = (DX + DY).tocsr()
        cell_area = grid.hx * grid.hy
        A = (2.0 * mu * cell_area) * (DX.T @ DX + DY.T @ DY)
        A = A + ((lam - 2.0 * mu / 3.0) * cell_area) * (div.T @ div)
        A = A + mu * (S.T @ sp.diags(grid.node_weights()) @ S)
        A = A + zeta * sp.diags(grid.face_weights())
        self.operator = sp.csc_matrix(A)
        self._div = div
        self._DX, self._DY, self._S = DX, DY, S
        self._myosin_matrix = (-cell_area) * div.T.tocsr()
        self.lu = spla.splu(
            self.operator, permc_spec="MMD_AT_PLUS_A", options=dict(SymmetricMode=True), diag_pivot_thresh=0.0
        )
        self.n_dofs = grid.n_dofs
        self.spacing = min(grid.hx, grid.hy)
        # per component (u, v): the first face's coordinates, the face counts in x and y, the offset
        (ux, uy), (vx, vy) = grid.u_faces(), grid.v_faces()
        self._face_x0, self._face_y0 = np.array([ux[0], vx[0]]), np.array([uy[0], vy[0]])
        self._face_nx, self._face_ny = np.array([len(ux), len(vx)]), np.array([len(uy), len(vy)])
        self._face_offset = np.array([0, grid.nu])

    # the interface ------------------------------------------------------------------
    def solve(self, load: np.ndarray) -> np.ndarray:
        return self.lu.solve(np.asarray(load, dtype=float))

    def myosin_load(self, m: np.ndarray) -> np.ndarray:
        """Load of −∫ m div v for m at the cell centres (shape (Nx, Ny) or flat): −hx hy divᵀ m,
        that is hy (m[i] − m[i−1]) on the x-faces and hx (m[j] − m[j−1]) on the y-faces, with
        m = 0 beyond the boundary (``_myosin_matrix`` by differences)."""
        g = self.grid
        m = np.reshape(m, (g.Nx, g.Ny))
        out = np.empty(g.n_dofs)
        u, v = g.split(out)
        u[0], u[-1], u[1:-1] = m[0], -m[-1], np.diff(m, axis=0)
        v[:, 0], v[:, -1], v[:, 1:-1] = m[:, 0], -m[:, -1], np.diff(m, axis=1)
        u *= g.hy
        v *= g.hx
        return out

    def interpolation(self, X: np.ndarray) -> sp.csr_matrix:
        """4-point-delta interpolation: rows 2k (x) from u-faces, 2k+1 (y) from v-faces."""
        g = self.grid
        X = np.atleast_2d(np.asarray(X, dtype=float))
        inside = g.contains(X)
        if not inside.all():
            k = int(np.flatnonzero(~inside)[0])
            raise OutsideDomainError(k, X[k])
        N = len(X)
        # every row holds the 4 × 4 stencil of its point (weights of faces outside the grid are
        # 0), so the CSR pattern is fixed: 16 entries per row, filled directly
        # both components at once, axis 1 = (u, v): positions in face-index units, (N, 2)
        sx = (X[:, :1] - self._face_x0) / g.hx
        sy = (X[:, 1:2] - self._face_y0) / g.hy
        ix0, wx = peskin_weights(sx)  # (N, 2), (N, 2, 4)
        iy0, wy = peskin_weights(sy)
        ix = ix0[:, :, None] + np.arange(4)  # (N, 2, 4)
        iy = iy0[:, :, None] + np.arange(4)
        nx, ny = self._face_nx[:, None], self._face_ny[:, None]
        wx *= (ix >= 0) & (ix < nx)  # weights of faces outside the grid are 0
        wy *= (iy >= 0) & (iy < ny)
        data = wx[:, :, :, None] * wy[:, :, None, :]  # (N, 2, 4, 4)
        cols = (
            self._face_offset[:, None, None]
            + np.clip(ix, 0, nx - 1)[:, :, :, None] * ny[:, :, None]
            + np.clip(iy, 0, ny - 1)[:, :, None, :]
        )
        itype = index_dtype(g.n_dofs, 32 * N)
        indptr = np.arange(0, 32 * N + 1, 16, dtype=itype)
        return sp.csr_matrix((data.ravel(), cols.astype(itype).ravel(), indptr), shape=(2 * N, g.n_dofs), copy=False)

    def max_speed(self, w: np.ndarray) -> float:
        """Largest |u| at the velocity unknowns (the other component averaged from its neighbours)."""
        u, v = self.grid.split(w)
        vbar_at_u = _average_to_u_faces(v)
        ubar_at_v = _average_to_v_faces(u)
        return float(max(np.sqrt(u**2 + vbar_at_u**2).max(), np.sqrt(v**2 + ubar_at_v**2).max()))

    def node_speeds(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(positions (n, 2), |u| (n,)) at the velocity unknowns, as max_speed measures them."""
        u, v = self.grid.split(w)
        su = np.sqrt(u**2 + _average_to_u_faces(v) ** 2).ravel()
        sv = np.sqrt(v**2 + _average_to_v_faces(u) ** 2).ravel()
        if getattr(self, "_face_xy", None) is None:
            xy = []
            for faces in (self.grid.u_faces(), self.grid.v_faces()):
                X, Y = np.meshgrid(*faces, indexing="ij")
                xy.append(np.column_stack([X.ravel(), Y.ravel()]))
            self._face_xy = np.concatenate(xy)
        return self._face_xy, np.concatenate([su, sv])

    def near_mask(self, points: np.ndarray, d: float) -> np.ndarray:
        """Which velocity unknowns (in :meth:`node_speeds`' order) lie within distance d (inclusive)
        of any of `points` (k, 2): each point's box of faces by index arithmetic on the grid."""
        g = self.grid
        points = np.atleast_2d(np.asarray(points, dtype=float))
        masks = []
        for fx, fy in (g.u_faces(), g.v_faces()):
            nx, ny = len(fx), len(fy)
            mask = np.zeros((nx, ny), bool)
            kx, ky = int(np.ceil(d / g.hx)) + 1, int(np.ceil(d / g.hy)) + 1
            ix = np.rint((points[:, 0] - fx[0]) / g.hx).astype(np.int64)[:, None] + np.arange(-kx, kx + 1)
            iy = np.rint((points[:, 1] - fy[0]) / g.hy).astype(np.int64)[:, None] + np.arange(-ky, ky + 1)
            okx, oky = (ix >= 0) & (ix < nx), (iy >= 0) & (iy < ny)
            dx = fx[0] + np.clip(ix, 0, nx - 1) * g.hx - points[:, :1]  # (k, 2kx + 1)
            dy = fy[0] + np.clip(iy, 0, ny - 1) * g.hy - points[:, 1:]
            hit = ((dx**2)[:, :, None] + (dy**2)[:, None, :] <= d * d) & okx[:, :, None] & oky[:, None, :]
            p, a, b = np.nonzero(hit)
            mask[ix[p, a], iy[p, b]] = True
            masks.append(mask.ravel())
        return np.concatenate(masks)

    def near(self, points: np.ndarray, d: float, unknowns: np.ndarray) -> np.ndarray:
        """Which of the velocity unknowns `unknowns` (indices in :meth:`node_speeds`' order) lie
        within distance d (inclusive) of any of `points` (k, 2): :meth:`near_mask` for those
        unknowns alone, by the same arithmetic (so the same answer), in O(k × len(unknowns))."""
        g = self.grid
        points = np.atleast_2d(np.asarray(points, dtype=float))
        unknowns = np.asarray(unknowns, dtype=np.int64)
        out = np.zeros(len(unknowns), bool)
        first = 0
        for fx, fy in (g.u_faces(), g.v_faces()):
            n = len(fx) * len(fy)
            sel = (unknowns >= first) & (unknowns < first + n)
            i, j = np.divmod(unknowns[sel] - first, len(fy))  # the (nx, ny) mask raveled row by row
            dx = fx[0] + i * g.hx - points[:, :1]  # (k, m), as near_mask's face-to-point offsets
            dy = fy[0] + j * g.hy - points[:, 1:]
            out[sel] = (dx**2 + dy**2 <= d * d).any(axis=0)
            first += n
        return out

    def sample(self, w: np.ndarray, points: np.ndarray, outside: float | None = None) -> np.ndarray:
        """Velocity at arbitrary points in Ω by bilinear interpolation of each component (extrapolated
        to points outside the rectangle; with `outside` (a number, e.g. NaN) those get that value)."""
        from scipy.interpolate import RegularGridInterpolator

        points = np.atleast_2d(np.asarray(points, dtype=float))
        u, v = self.grid.split(w)
        fu = RegularGridInterpolator(self.grid.u_faces(), u, bounds_error=False, fill_value=None)
        fv = RegularGridInterpolator(self.grid.v_faces(), v, bounds_error=False, fill_value=None)
        if outside is None:
            return np.column_stack([fu(points), fv(points)])
        out = np.full((len(points), 2), float(outside))
        inside = np.all(np.isfinite(points), axis=1)
        inside[inside] = self.grid.contains(points[inside])
        if inside.any():
            out[inside] = np.column_stack([fu(points[inside]), fv(points[inside])])
        return out

    # beyond the interface ------------------------------------------------------------
    def velocity_at_cells(self, w: np.ndarray) -> np.ndarray:
        u, v = self.grid.split(w)
        return np.stack([0.5 * (u[1:, :] + u[:-1, :]), 0.5 * (v[:, 1:] + v[:, :-1])], axis=-1)

    def velocity_at_nodes(self, w: np.ndarray) -> np.ndarray:
        """(Nx+1, Ny+1, 2) velocity at the grid nodes (for output files): :meth:`sample`'s bilinear
        interpolation at the nodes, which on this grid is the mean of the two faces on either side
        of a node (linear extrapolation from the last two at the edges), done by slicing."""
        u, v = self.grid.split(w)
        return np.stack([_faces_to_nodes(u, axis=1), _faces_to_nodes(v, axis=0)], axis=-1)

    def gradient_max(self, w: np.ndarray) -> float:
        """Max over cells of the Frobenius norm of ∇u (shear averaged from the four corner nodes)."""
        g = self.grid
        u, v = g.split(w)
        ux = np.diff(u, axis=0) / g.hx
        vy = np.diff(v, axis=1) / g.hy
        uy_n = (self._S[:, : g.nu] @ np.ravel(u)).reshape(g.Nx + 1, g.Ny + 1)
        vx_n = (self._S[:, g.nu :] @ np.ravel(v)).reshape(g.Nx + 1, g.Ny + 1)
        corner = lambda a: 0.25 * (a[1:, 1:] + a[:-1, 1:] + a[1:, :-1] + a[:-1, :-1])
        return float(np.sqrt(ux**2 + vy**2 + corner(uy_n) ** 2 + corner(vx_n) ** 2).max())

    def divergence(self, w: np.ndarray) -> np.ndarray:
        return (self._div @ w).reshape(self.grid.Nx, self.grid.Ny)


def _faces_to_nodes(a: np.ndarray, axis: int) -> np.ndarray:
    """Values at cell-face centres, n along `axis`, linearly interpolated to the n + 1 nodes
    between and beyond them (linear extrapolation at the two ends)."""
    a = np.moveaxis(a, axis, 0)
    out = np.empty((a.shape[0] + 1,) + a.shape[1:])
    out[1:-1] = 0.5 * (a[1:] + a[:-1])
    out[0] = 1.5 * a[0] - 0.5 * a[1]
    out[-1] = 1.5 * a[-1] - 0.5 * a[-2]
    return np.moveaxis(out, 0, axis)


def _average_to_u_faces(v: np.ndarray) -> np.ndarray:
    """v (Nx, Ny+1) averaged onto the u-faces (Nx+1, Ny): mean of the (up to) four neighbours."""
    vc = 0.5 * (v[:, 1:] + v[:, :-1])  # at cell centres (Nx, Ny)
    out = np.empty((vc.shape[0] + 1, vc.shape[1]))
    out[1:-1] = 0.5 * (vc[1:] + vc[:-1])
    out[0], out[-1] = vc[0], vc[-1]
    return out


def _average_to_v_faces(u: np.ndarray) -> np.ndarray:
    uc = 0.5 * (u[1:, :] + u[:-1, :])  # (Nx, Ny)
    out = np.empty((uc.shape[0], uc.shape[1] + 1))
    out[:, 1:-1] = 0.5 * (uc[:, 1:] + uc[:, :-1])
    out[:, 0], out[:, -1] = uc[:, 0], uc[:, -1]
    return out
