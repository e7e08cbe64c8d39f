"""Affine matrix expressions in one decision vector, for building LMIs quickly.

An :class:`Aff` is L(v) = L0 + sum_e v_e L_e with the coefficients kept as one sparse matrix of
shape (rows*cols, nv) (row-major vec). Products with constant matrices, sums, transposes and
block matrices are sparse linear maps on that matrix, so a relaxation written with ordinary
matrix algebra builds its LMIs without cvxpy's per-expression canonicalisation (see
benchmarks/bench_design.py); cvxpy then sees one sparse matrix-vector product per LMI.

The same relaxation code runs on plain NumPy arrays for the independent recheck
(:mod:`fuzzysmc.design._certificate`), where Phi_ij is formed from A_i, B_i, X, F_j directly.
"""

from __future__ import annotations

import functools
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.sparse as sp

__all__ = ["Aff", "Variables", "bmat", "sym_basis"]


@functools.lru_cache(maxsize=32)
def sym_basis(n: int) -> np.ndarray:
    """Basis of symmetric n x n matrices: E_e = e_a e_b^T + e_b e_a^T (a < b), e_a e_a^T.

    Returns
    -------
    E : ndarray, shape (n(n+1)/2, n, n)
    """
    idx = [(a, b) for a in range(n) for b in range(a, n)]
    E = np.zeros((len(idx), n, n))
    for e, (a, b) in enumerate(idx):
        E[e, a, b] = 1.0
        E[e, b, a] = 1.0
    E.setflags(write=False)  # cached and shared
    return E


@functools.lru_cache(maxsize=64)
def _transpose_perm(rows: int, cols: int) -> np.ndarray:
    """Row permutation taking vec(M) (rows x cols, row-major) to vec(M^T)."""
    return np.arange(rows * cols).reshape(rows, cols).T.ravel()


class Aff:
    """Affine matrix expression ``const + reshape(coeff @ v)`` of shape ``shape``."""

    __slots__ = ("const", "coeff", "shape")
    __array_priority__ = 100  # numpy @ Aff defers to Aff.__rmatmul__

    def __init__(self, const: np.ndarray, coeff: sp.csr_matrix):
        self.const = np.asarray(const, dtype=float)
        self.shape = self.const.shape
        self.coeff = coeff

    # -- construction --------------------------------------------------------------------
    @classmethod
    def constant(cls, M: np.ndarray, nv: int = 0) -> Aff:
        import scipy.sparse as sp
        M = np.atleast_2d(np.asarray(M, dtype=float))
        return cls(M, sp.csr_matrix((M.size, nv)))

    @property
    def nv(self) -> int:
        return self.coeff.shape[1]

    def _padded(self, nv: int) -> sp.csr_matrix:
        if self.coeff.shape[1] == nv:
            return self.coeff
        c = self.coeff.tocsr(copy=True)
        c.resize((c.shape[0], nv))
        return c

    # -- algebra -------------------------------------------------------------------------
    def __add__(self, other):
        if isinstance(other, Aff):
            if other.shape != self.shape:
                raise ValueError(f"shapes {self.shape} and {other.shape} differ")
            nv = max(self.nv, other.nv)
            return Aff(self.const + other.const, self._padded(nv) + other._padded(nv))
        return Aff(self.const + np.asarray(other, dtype=float), self.coeff)

    __radd__ = __add__

    def __neg__(self):
        return Aff(-self.const, -self.coeff)

    def __sub__(self, other):
        return self + (-other)

    def __rsub__(self, other):
        return (-self) + other

    def __mul__(self, s):
        s = float(s)
        return Aff(s * self.const, s * self.coeff)

    __rmul__ = __mul__

    def __rmatmul__(self, M):
        """M @ self for a constant matrix M (p x rows)."""
        import scipy.sparse as sp
        M = np.atleast_2d(np.asarray(M, dtype=float))
        rows, cols = self.shape
        lin = sp.kron(sp.csr_matrix(M), sp.identity(cols, format="csr"), format="csr")
        return Aff(M @ self.const, lin @ self.coeff)

    def __matmul__(self, M):
        """self @ M for a constant matrix M (cols x q)."""
        import scipy.sparse as sp
        if isinstance(M, Aff):
            raise TypeError("a product of two affine expressions is not affine")
        M = np.atleast_2d(np.asarray(M, dtype=float))
        rows, cols = self.shape
        lin = sp.kron(sp.identity(rows, format="csr"), sp.csr_matrix(M.T), format="csr")
        return Aff(self.const @ M, lin @ self.coeff)

    @property
    def T(self) -> Aff:
        rows, cols = self.shape
        return Aff(self.const.T, self.coeff[_transpose_perm(rows, cols)])

    def sym(self) -> Aff:
        """self + self^T."""
        return self + self.T

    def value(self, v: np.ndarray) -> np.ndarray:
        """The matrix at the decision vector ``v``."""
        v = np.asarray(v, dtype=float)
        return self.const + (self._padded(v.size) @ v).reshape(self.shape)


def bmat(blocks: list[list]) -> Aff | np.ndarray:
    """Block matrix of Aff expressions and constants (``None`` for a zero block), like np.block.

    Without any Aff block the result is a plain ndarray (the NumPy recheck path).
    """
    import scipy.sparse as sp
    heights = [next(b.shape[0] for b in row if b is not None) for row in blocks]
    widths = [next(row[c].shape[1] for row in blocks if row[c] is not None)
              for c in range(len(blocks[0]))]
    if not any(isinstance(b, Aff) for row in blocks for b in row):
        return np.block([[np.zeros((h, w)) if b is None else np.asarray(b, dtype=float)
                          for b, w in zip(row, widths, strict=True)]
                         for row, h in zip(blocks, heights, strict=True)])
    nv = max(b.nv for row in blocks for b in row if isinstance(b, Aff))
    H, W = sum(heights), sum(widths)
    const = np.zeros((H, W))
    parts = []
    r0 = 0
    for bi, row in enumerate(blocks):
        c0 = 0
        for bj, b in enumerate(row):
            h, w = heights[bi], widths[bj]
            if b is not None:
                aff = b if isinstance(b, Aff) else Aff.constant(b, nv)
                if aff.shape != (h, w):
                    raise ValueError(f"block ({bi}, {bj}) has shape {aff.shape}, expected {(h, w)}")
                const[r0:r0 + h, c0:c0 + w] = aff.const
                coo = aff._padded(nv).tocoo()
                rr, cc = np.divmod(coo.row, w)
                parts.append(((r0 + rr) * W + c0 + cc, coo.col, coo.data))
            c0 += w
        r0 += h
    if parts:
        rows = np.concatenate([p[0] for p in parts])
        cols = np.concatenate([p[1] for p in parts])
        data = np.concatenate([p[2] for p in parts])
    else:
        rows = cols = np.zeros(0, dtype=np.int64)
        data = np.zeros(0)
    return Aff(const, sp.csr_matrix((data, (rows, cols)), shape=(H * W, nv)))


class Variables:
    """Allocator of decision variables (symmetric or full matrices) in one vector."""

    def __init__(self):
        self.nv = 0
        self.blocks: dict[str, tuple[int, int, tuple[int, int], bool]] = {}

    def symmetric(self, name: str, n: int) -> Aff:
        """A symmetric n x n variable (n(n+1)/2 entries)."""
        import scipy.sparse as sp
        E = sym_basis(n)
        k = E.shape[0]
        off = self._take(name, k, (n, n), True)
        coeff = sp.csr_matrix(E.reshape(k, n * n).T)
        coeff = sp.hstack([sp.csr_matrix((n * n, off)), coeff], format="csr")
        return Aff(np.zeros((n, n)), coeff)

    def full(self, name: str, rows: int, cols: int) -> Aff:
        """A rows x cols variable (row-major entries)."""
        import scipy.sparse as sp
        k = rows * cols
        off = self._take(name, k, (rows, cols), False)
        coeff = sp.hstack([sp.csr_matrix((k, off)), sp.identity(k, format="csr")], format="csr")
        return Aff(np.zeros((rows, cols)), coeff)

    def _take(self, name, k, shape, symmetric) -> int:
        if name in self.blocks:
            raise ValueError(f"variable {name!r} allocated twice")
        off = self.nv
        self.blocks[name] = (off, k, shape, symmetric)
        self.nv += k
        return off

    def value(self, name: str, v: np.ndarray) -> np.ndarray:
        """The value of variable ``name`` in the decision vector ``v``."""
        off, k, shape, symmetric = self.blocks[name]
        seg = np.asarray(v[off:off + k], dtype=float)
        if symmetric:
            return np.einsum("e,eab->ab", seg, sym_basis(shape[0]))
        return seg.reshape(shape)

    def names(self, prefix: str) -> list[str]:
        return [k for k in self.blocks if k.startswith(prefix)]
