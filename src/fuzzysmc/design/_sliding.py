"""Sliding surfaces C(h) and their frozen-h reduced dynamics.

Both surfaces of the project have the form C(h) = (B(h)^T G B(h))^-1 B(h)^T W:

* the paper's Theorem 1: C = (B^T Q^-1 B)^-1 B^T, i.e. G = Q^-1, W = I;
* the corrected design (docs/theory.md section 3): C = (B^T P B)^-1 B^T P, G = W = P = X^-1,
  so that C(h) B(h) = I.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

__all__ = [
    "surface_matrix",
    "reduced_sliding_matrix",
    "sliding_spectrum",
    "simplex_grid",
]


def simplex_grid(r: int, *, resolution: int = 20, max_points: int = 4000, samples: int = 500,
                 seed: int = 0) -> np.ndarray:
    """Points of the unit simplex {h >= 0, sum h = 1} used by certificates.

    The vertices always come first. When the lattice with step 1/``resolution``
    has at most ``max_points`` points it is used whole; otherwise the vertices,
    the edge midpoints and ``samples`` seeded Dirichlet(1) samples are used.

    Returns
    -------
    H : ndarray, shape (N, r)
    """
    eye = np.eye(r)
    n_lattice = math.comb(resolution + r - 1, r - 1)
    if n_lattice <= max_points:
        pts = [
            np.array(c, dtype=float) / resolution
            for c in _compositions(resolution, r)
        ]
        H = np.array(pts)
    else:
        mids = [(eye[i] + eye[j]) / 2 for i, j in itertools.combinations(range(r), 2)]
        rng = np.random.default_rng(seed)
        H = np.vstack([np.array(mids).reshape(-1, r), rng.dirichlet(np.ones(r), size=samples)])
    # vertices first, then the rest without duplicates of them
    keep = ~np.any(np.all(np.isclose(H[:, None, :], eye[None]), axis=2), axis=1)
    return np.vstack([eye, H[keep]])


def _compositions(total: int, parts: int):
    if parts == 1:
        yield (total,)
        return
    for first in range(total + 1):
        for rest in _compositions(total - first, parts - 1):
            yield (first, *rest)


def surface_matrix(B_h: np.ndarray, G: np.ndarray, W: np.ndarray) -> np.ndarray:
    """C(h) = (B^T G B)^-1 B^T W, the switching function coefficient of eq. (5).

    Parameters
    ----------
    B_h : ndarray, shape (n, m)
    G, W : ndarray, shape (n, n)

    Returns
    -------
    C : ndarray, shape (m, n)
    """
    M = B_h.T @ G @ B_h
    return np.linalg.solve(M, B_h.T @ W)


def reduced_sliding_matrix(A_h: np.ndarray, B_h: np.ndarray, C: np.ndarray) -> np.ndarray:
    """Reduced-order sliding dynamics on {C x = 0} with the equivalent control (eqs. (11)-(12)).

    With u_eq = -(C B)^-1 C A x the motion is x' = (I - B (C B)^-1 C) A x, which keeps
    x in null(C). With K an orthonormal basis of null(C) (n x (n-m)), x = K z1 and
    z1' = K^T (I - B (C B)^-1 C) A K z1.

    Returns
    -------
    A_red : ndarray, shape (n - m, n - m)
    """
    import scipy.linalg as sla
    n = A_h.shape[0]
    K = sla.null_space(C)
    Pi = np.eye(n) - B_h @ np.linalg.solve(C @ B_h, C)
    return K.T @ Pi @ A_h @ K


def sliding_spectrum(A: np.ndarray, B: np.ndarray, G: np.ndarray, W: np.ndarray,
                     H: np.ndarray) -> tuple[float, np.ndarray]:
    """Largest real part of the frozen-h reduced sliding dynamics over the points ``H``.

    Parameters
    ----------
    A : ndarray, shape (r, n, n)
    B : ndarray, shape (r, n, m)
    G, W : ndarray, shape (n, n)
    H : ndarray, shape (N, r)

    Returns
    -------
    max_real : float
    h_worst : ndarray, shape (r,)
        The grid point where the maximum is attained.
    """
    worst, h_worst = -np.inf, H[0]
    for h in H:
        A_h = np.tensordot(h, A, axes=1)
        B_h = np.tensordot(h, B, axes=1)
        C = surface_matrix(B_h, G, W)
        lam = np.linalg.eigvals(reduced_sliding_matrix(A_h, B_h, C))
        val = float(np.max(lam.real)) if lam.size else -np.inf
        if val > worst:
            worst, h_worst = val, h
    return worst, h_worst
