"""All live fibers at once: forces, dashpot and Jacobian on sparsity patterns built once.

The per-fiber functions of :mod:`femfib.fibers.forces` state the paper's discrete laws one by
one; the time loop needs the same quantities for every fiber at every step, and building them
through SciPy's sparse constructors fiber by fiber costs more than a network solve. A
:class:`FiberSet` is made once for a tuple of fibers (again only when an ablation changes the
set, or remodelling changes their rest spacings, constants or bonds: the pattern is then taken
from a cache) and holds their concatenated segments, the bending stiffness and the adhered
nodes. Each step it evaluates, vectorised over all fibers,

    F_pos(X)               elastic + Maxwell arm + bending + myosin stall + adhesion forces, (2N,)
    C(X)                   the dashpot matrix (Kelvin–Voigt + force–velocity), F_vel = −C U
    C(X) − θ dt J(X)       the dashpot of the linearised θ-method for the stiff forces

by filling the values into one fixed CSR pattern (the union of every fiber's segment blocks,
bending stencil and adhesion diagonal). The results equal the per-fiber functions to round-off
(tests/test_fiber_assembly.py); node order is the fibers' order, dofs interleaved (x0, y0, x1, ...).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import scipy.sparse as sp

from femfib.fibers.forces import (
    adhesion_dq,
    adhesion_scale,
    adhesion_stiffness,
    bending_stiffness,
    dashpot_coefficient,
    segment_constants,
)
from femfib.fibers.state import SEGMENT_ARRAYS, FiberState, dimension, velocity_slices
from femfib.network import index_dtype

__all__ = ["FiberSet"]


def _set_key(fibers: Sequence[FiberState]):
    """What the set's values depend on: names, node counts, per-segment arrays (rest spacings,
    constants, reinforcement), constants, adhesions and their bonds."""
    return tuple(
        (
            f.name,
            f.n,
            f.closed,
            f.params,
            *(getattr(f, k).tobytes() for k in SEGMENT_ARRAYS),
            f.adhesion_nodes,
            f.Z.tobytes(),
            f.adhesion_k,
            f.adhesion_along_length,
            f.bonds.tobytes(),
        )
        for f in fibers
    )


def _same_arrays(a: FiberState, b: FiberState) -> bool:
    """True when `a` and `b` share every value their forces depend on but the positions (the very
    same objects, as a step's with_positions leaves them: what _set_key compares by value)."""
    # spelled out rather than looped over the field names: it runs for every fiber at every step
    return (
        a.params is b.params
        and a.dq is b.dq
        and a.KE is b.KE
        and a.KB is b.KB
        and a.xi is b.xi
        and a.Fs is b.Fs
        and a.v0 is b.v0
        and a.KM is b.KM
        and a.dq_arm is b.dq_arm
        and a.factor is b.factor
        and a.Z is b.Z
        and a.bonds is b.bonds
        and a.adhesion_nodes is b.adhesion_nodes
        and a.name == b.name
        and a.closed == b.closed
        and a.adhesion_k == b.adhesion_k
        and a.adhesion_along_length == b.adhesion_along_length
    )


class FiberSet:
    """The fibers of one time level, as one system of N nodes (see the module docstring)."""

    def __init__(self, fibers: Sequence[FiberState]):
        self.fibers = tuple(fibers)
        self.key = _set_key(self.fibers)
        self.slices = velocity_slices(self.fibers)
        self.n = sum(f.n for f in self.fibers)
        self.d = d = dimension(self.fibers)  # 2, or 3 for space curves: blocks d × d, dofs (x, y, z)
        ii, jj, dq, KE, Fs, cvel, KM, dq_arm = [], [], [], [], [], [], [], []
        bend, adh_nodes, adh_Z, adh_k = [], [], [], []
        for f, sl in zip(self.fibers, self.slices):
            m = f.n
            i = np.arange(m if f.closed else max(m - 1, 0))
            ii.append(sl.start + i)
            jj.append(sl.start + (i + 1) % m)
            dq.append(f.dq)
            KE_f, KM_f, xi_f, Fs_f, v0_f = segment_constants(f)
            KE.append(np.asarray(KE_f, dtype=float))
            Fs.append(np.asarray(Fs_f, dtype=float))
            KM.append(np.asarray(KM_f, dtype=float))
            dq_arm.append(f.dq_arm)
            cvel.append(dashpot_coefficient(xi_f, Fs_f, v0_f) / f.dq)
            bend.append(bending_stiffness(m, f.dq, f.KB, f.closed) if np.any(f.KB > 0) else m)
            if f.has_adhesion:
                nodes = np.asarray(f.adhesion_nodes, dtype=int)
                s = adhesion_scale(m, nodes, adhesion_dq(f), f.closed)
                adh_nodes.append(sl.start + nodes)
                adh_Z.append(f.Z)
                adh_k.append(adhesion_stiffness(f) * s)
        cat = lambda a, dtype=float: np.concatenate(a).astype(dtype) if a else np.zeros(0, dtype)
        self.i, self.j = cat(ii, np.int64), cat(jj, np.int64)
        self.dq, self.KE, self.Fs, self.c = cat(dq), cat(KE), cat(Fs), cat(cvel)
        # the Maxwell arms of standard-linear-solid fibers (None where no fiber has one)
        self.KM = cat(KM) if any(np.any(k > 0) for k in KM) else None
        self.dq_arm = cat(dq_arm) if self.KM is not None else None
        self.velocity_dependent = bool(np.any(self.c > 0))
        if any(not isinstance(b, int) and b.nnz for b in bend):  # an int: the nodes of a fiber without bending
            bend = [sp.csr_matrix((b, b)) if isinstance(b, int) else b for b in bend]
            self.bending = sp.block_diag(bend, format="csr")
        else:
            self.bending = None
        self.adh_nodes = cat(adh_nodes, np.int64)
        self.adh_Z = np.concatenate(adh_Z).reshape(-1, d) if adh_Z else np.zeros((0, d))
        self.adh_k = cat(adh_k)
        self._build_pattern()

    # -- the sparsity pattern ----------------------------------------------------------------

    def _build_pattern(self):
        """One CSR pattern for every matrix: segment blocks, bending stencil, adhesion diagonal (the
        same structure, met again as rest spacings or bonds evolve, is taken from a cache)."""
        K = self.bending.tocoo() if self.bending is not None else None
        bend = None
        if K is not None:
            self._bend_vals = np.repeat(K.data, self.d)
            bend = (K.row.astype(np.int64).tobytes(), K.col.astype(np.int64).tobytes())
        (self._slot, self._nnz, self._indices, self._indptr, self._n_seg_entries, self._n_bend_entries) = _pattern(
            self.d, self.n, self.i.tobytes(), self.j.tobytes(), bend, self.adh_nodes.tobytes()
        )

    def _matrix(self, seg_blocks=None, bend_scale=0.0, adh_scale=0.0) -> sp.csr_matrix:
        """The pattern filled with Σ pair(seg_blocks) + bend_scale (K ⊗ I₂) + adh_scale diag(k_adh)."""
        vals = np.zeros(len(self._slot))
        ns, nb = self._n_seg_entries, self._n_bend_entries
        if seg_blocks is not None and len(seg_blocks):
            sign = np.array([1.0, -1.0, -1.0, 1.0])
            vals[:ns] = (sign[None, :, None, None] * seg_blocks[:, None, :, :]).ravel()
        if bend_scale and nb:
            vals[ns : ns + nb] = bend_scale * self._bend_vals
        if adh_scale and len(self.adh_nodes):
            vals[ns + nb :] = adh_scale * np.repeat(self.adh_k, self.d)
        data = np.bincount(self._slot, weights=vals, minlength=self._nnz)
        n = self.d * self.n
        return sp.csr_matrix((data, self._indices, self._indptr), shape=(n, n), copy=False)

    # -- per step ------------------------------------------------------------------------------

    def positions(self, fibers: Sequence[FiberState] | None = None) -> np.ndarray:
        """Stacked node positions (N, 2) of `fibers` (default: the set's own)."""
        fibers = self.fibers if fibers is None else fibers
        return np.vstack([f.X for f in fibers]) if fibers else np.zeros((0, self.d))

    def _segments(self, X):
        D = X[self.j] - X[self.i]
        L = np.linalg.norm(D, axis=1)
        with np.errstate(invalid="ignore", divide="ignore"):
            tau = np.where(L[:, None] > 0, D / np.where(L > 0, L, 1.0)[:, None], 0.0)
        return L, tau

    def position_forces(self, X: np.ndarray) -> np.ndarray:
        """F_pos at stacked positions X (N, 2): raveled (2N,)."""
        X = np.asarray(X, dtype=float)
        F = np.zeros_like(X)
        if len(self.i):
            L, tau = self._segments(X)
            T = self.KE * (L / self.dq - 1.0) + self.Fs
            if self.KM is not None:  # Maxwell arms: K_M (|ΔX| − Δq_M)/Δq
                T = T + self.KM * (L - self.dq_arm) / self.dq
            f = T[:, None] * tau
            for c in range(self.d):
                F[:, c] += np.bincount(self.i, f[:, c], minlength=self.n)
                F[:, c] -= np.bincount(self.j, f[:, c], minlength=self.n)
        if self.bending is not None:
            F -= self.bending @ X
        if len(self.adh_nodes):
            np.add.at(F, self.adh_nodes, -self.adh_k[:, None] * (X[self.adh_nodes] - self.adh_Z))
        return F.ravel()

    def dashpot(self, X: np.ndarray, theta_dt: float = 0.0) -> sp.csr_matrix | None:
        """C(X) − θ dt J(X) on the pattern (θ dt = 0: the dashpot C alone); None when it is zero."""
        if not self.velocity_dependent and not theta_dt:
            return None
        X = np.asarray(X, dtype=float)
        L, tau = self._segments(X)
        tt = tau[:, :, None] * tau[:, None, :]
        B = self.c[:, None, None] * tt
        if theta_dt:
            B = B + theta_dt * self._segment_jacobian(L, tt)  # −θ dt J: J has −pair(BJ), −K ⊗ I₂, −diag(k_adh)
        return self._matrix(B, bend_scale=theta_dt, adh_scale=theta_dt)

    def _segment_jacobian(self, L, tt):
        """The blocks BJ = ∂f/∂d of the segments' forces f = T τ (see forces.position_force_jacobian)."""
        eye = np.eye(self.d)[None]
        with np.errstate(divide="ignore", invalid="ignore"):
            invL = np.where(L > 0, 1.0 / np.where(L > 0, L, 1.0), 0.0)
        if self.KM is None:
            return (self.KE / self.dq)[:, None, None] * eye + ((self.Fs - self.KE) * invL)[:, None, None] * (eye - tt)
        a = (self.KE + self.KM) / self.dq
        b = self.Fs - self.KE - self.KM * self.dq_arm / self.dq
        return a[:, None, None] * eye + (b * invL)[:, None, None] * (eye - tt)

    def jacobian(self, X: np.ndarray) -> sp.csr_matrix:
        """J = ∂F_pos/∂X on the pattern (symmetric, the −Hessian of the position energy)."""
        X = np.asarray(X, dtype=float)
        L, tau = self._segments(X)
        tt = tau[:, :, None] * tau[:, None, :]
        return -self._matrix(self._segment_jacobian(L, tt), bend_scale=1.0, adh_scale=1.0)

    def split(self, A) -> list[np.ndarray]:
        """A stacked (N, 2) or raveled (2N,) array as one (n_f, 2) array per fiber."""
        A = np.asarray(A, dtype=float).reshape(-1, self.d)
        return [A[sl] for sl in self.slices]

    def matches(self, fibers: Sequence[FiberState]) -> bool:
        """True when `fibers` are this set's: the same structure and the same values (rest spacings,
        constants, bonds), so that the set's arrays stay valid for them. Fibers that only moved share
        their arrays with the set's own (:func:`femfib.fibers.with_positions`), which is checked first;
        the set holds its fibers, so an array seen here cannot be another one at the same address."""
        if len(fibers) == len(self.fibers) and all(map(_same_arrays, fibers, self.fibers)):
            return True
        return _set_key(fibers) == self.key


@functools.lru_cache(maxsize=16)
def _pattern(d: int, n: int, i_bytes: bytes, j_bytes: bytes, bend: tuple[bytes, bytes] | None, adh_bytes: bytes):
    """(slot, nnz, indices, indptr, segment entries, bending entries) of a FiberSet's CSR pattern:
    segment blocks (i,i) (i,j) (j,i) (j,j) of d×d entries, the bending stencil's entries ⊗ I_d, the
    adhesion diagonal; `slot` maps each entry to its place in the pattern's data."""
    i, j, adh = (np.frombuffer(b, dtype=np.int64) for b in (i_bytes, j_bytes, adh_bytes))
    n2 = d * n
    r = np.arange(d)
    rb = np.stack([i, i, j, j], axis=1)
    cb = np.stack([i, j, i, j], axis=1)
    seg_rows = d * rb[:, :, None, None] + r[None, None, :, None]
    seg_cols = d * cb[:, :, None, None] + r[None, None, None, :]
    seg_rows, seg_cols = np.broadcast_arrays(seg_rows, seg_cols)
    rows = [seg_rows.ravel()]
    cols = [seg_cols.ravel()]
    n_bend = 0
    if bend is not None:
        brow, bcol = (np.frombuffer(b, dtype=np.int64) for b in bend)
        rows.append((d * brow[:, None] + r[None, :]).ravel())
        cols.append((d * bcol[:, None] + r[None, :]).ravel())
        n_bend = d * len(brow)
    rows.append(d * np.repeat(adh, d) + np.tile(r, len(adh)))
    cols.append(rows[-1])
    rows, cols = np.concatenate(rows), np.concatenate(cols)
    key = rows * max(n2, 1) + cols
    uniq, slot = np.unique(key, return_inverse=True)
    urows, indices = np.divmod(uniq, max(n2, 1))
    itype = index_dtype(n2, len(uniq))
    indptr = np.concatenate([[0], np.cumsum(np.bincount(urows, minlength=n2))]).astype(itype)
    return slot.ravel(), len(uniq), indices.astype(itype), indptr, seg_rows.size, n_bend
