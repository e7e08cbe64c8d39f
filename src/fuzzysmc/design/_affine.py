"""Vectorised construction of affine LMIs for cvxpy.

Each LMI is L_k(v) = L0_k + sum_e v_e L_{k,e}. The coefficients are computed in NumPy, so
cvxpy sees one sparse matrix-vector product per LMI instead of many small matrix products of
variables to canonicalise (see benchmarks/bench_design.py).
"""

from __future__ import annotations

import functools

import numpy as np
import scipy.sparse as sp

__all__ = ["sym_basis", "AffineLMIs"]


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


class AffineLMIs:
    """A list of symmetric affine LMIs sharing one decision vector of length ``nv``."""

    def __init__(self, nv: int):
        self.nv = nv
        self.sizes: list[int] = []
        self.coeffs: list[np.ndarray] = []  # each (N*N, nv)
        self.consts: list[np.ndarray] = []  # each (N*N,)
        self.labels: list[str] = []

    def add(self, coeff: np.ndarray, const: np.ndarray, label: str) -> None:
        """Add L(v) = const + sum_e v_e coeff[e]; ``coeff`` (nv, N, N), ``const`` (N, N)."""
        N = const.shape[0]
        coeff = 0.5 * (coeff + np.transpose(coeff, (0, 2, 1)))
        const = 0.5 * (const + const.T)
        self.sizes.append(N)
        self.coeffs.append(coeff.reshape(self.nv, N * N).T)
        self.consts.append(const.reshape(N * N))
        self.labels.append(label)

    def constraints(self, v, t):
        """cvxpy constraints L_k(v) + t I <= 0, each from its own small sparse coefficient block."""
        import cvxpy as cp

        out = []
        for N, Cf, c0 in zip(self.sizes, self.coeffs, self.consts, strict=True):
            block = cp.reshape(sp.csr_matrix(Cf) @ v + c0, (N, N), order="C")
            out.append(block + t * np.eye(N) << 0)
        return out
