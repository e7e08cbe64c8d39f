"""Independent NumPy recheck of LMI designs.

Nothing here uses the solver or the stacked coefficients of :mod:`fuzzysmc.design._affine`:
every LMI is rebuilt from its formula at the returned point and its eigenvalues computed
with NumPy. A design is ``certified`` only when this recheck passes.
"""

from __future__ import annotations

import numpy as np

from .result import Certificate
from .sliding import simplex_grid, sliding_spectrum, surface_matrix

__all__ = [
    "paper_lmi_blocks",
    "corrected_lmi_blocks",
    "certify",
]


def _sym(M: np.ndarray) -> np.ndarray:
    return M + M.T


def paper_lmi_blocks(A: np.ndarray, B: np.ndarray, Q: np.ndarray) -> list[tuple[str, np.ndarray]]:
    """Theorem 1, LMI (6), for all i, j, k, with the dimensional fixes of NOTES.md §3.

    Block (1,2) is Q B_j (printed Q B_j^T) and block (2,2) the symmetric part of -B_j^T B_k:

        [[A_i Q + Q A_i^T, Q B_j,                     A_i^T],
         [B_j^T Q,         -(B_j^T B_k + B_k^T B_j)/2, 0    ],
         [A_i,             0,                          -I   ]]  < 0

    Returns
    -------
    list of (label, matrix (2n+m, 2n+m))
    """
    r, n, m = B.shape
    out = []
    for i in range(r):
        for j in range(r):
            for k in range(r):
                L = np.zeros((2 * n + m, 2 * n + m))
                L[:n, :n] = A[i] @ Q + Q @ A[i].T
                L[:n, n : n + m] = Q @ B[j]
                L[n : n + m, :n] = B[j].T @ Q
                L[n : n + m, n : n + m] = -0.5 * (B[j].T @ B[k] + B[k].T @ B[j])
                L[:n, n + m :] = A[i].T
                L[n + m :, :n] = A[i]
                L[n + m :, n + m :] = -np.eye(n)
                out.append((f"LMI(6) i={i + 1} j={j + 1} k={k + 1}", L))
    return out


def phi(A: np.ndarray, B: np.ndarray, X: np.ndarray, F: np.ndarray, i: int, j: int,
        alpha: float) -> np.ndarray:
    """Phi_ij = A_i X + X A_i^T + B_i F_j + F_j^T B_i^T + 2 alpha X (NOTES.md §4)."""
    return _sym(A[i] @ X) + _sym(B[i] @ F[j]) + 2.0 * alpha * X


def corrected_lmi_blocks(A: np.ndarray, B: np.ndarray, X: np.ndarray, F: np.ndarray,
                         alpha: float, relaxation: str) -> list[tuple[str, np.ndarray]]:
    """Double-sum conditions of the corrected design under the chosen relaxation.

    * ``tanaka-wang``: Phi_ii < 0, (Phi_ij + Phi_ji)/2 < 0 for i < j;
    * ``tuan``: Phi_ii < 0, 2/(r-1) Phi_ii + Phi_ij + Phi_ji < 0 for i != j (r >= 2).
    """
    r = A.shape[0]
    out = [(f"Phi_{i + 1}{i + 1}", phi(A, B, X, F, i, i, alpha)) for i in range(r)]
    for i in range(r):
        for j in range(r):
            if i == j:
                continue
            pij = phi(A, B, X, F, i, j, alpha) + phi(A, B, X, F, j, i, alpha)
            if relaxation == "tanaka-wang" and i < j:
                out.append((f"(Phi_{i + 1}{j + 1}+Phi_{j + 1}{i + 1})/2", 0.5 * pij))
            elif relaxation == "tuan":
                out.append(
                    (f"2/(r-1) Phi_{i + 1}{i + 1} + Phi_{i + 1}{j + 1} + Phi_{j + 1}{i + 1}",
                     2.0 / (r - 1) * phi(A, B, X, F, i, i, alpha) + pij)
                )
    return out


def _max_eig(M: np.ndarray) -> float:
    return float(np.linalg.eigvalsh(0.5 * (M + M.T))[-1])


def certify(
    A: np.ndarray,
    B: np.ndarray,
    *,
    method: str,
    X: np.ndarray,
    G: np.ndarray,
    W: np.ndarray,
    F: np.ndarray | None = None,
    alpha: float = 0.0,
    relaxation: str = "tanaka-wang",
    cert_tol: float = 1e-7,
    grid_resolution: int = 50,
    gain_bound: float = float("inf"),
) -> Certificate:
    """Recheck a design in NumPy, independently of the solver.

    Checks, each recorded in the returned :class:`Certificate`:

    1. every LMI block at the returned point has largest eigenvalue < -cert_tol * scale;
    2. X (or Q) is positive definite (smallest eigenvalue > cert_tol * ||X||);
    3. B(h) has full column rank and C(h) B(h) is invertible on the simplex grid (P-1);
    4. the frozen-h reduced sliding dynamics are Hurwitz on the grid (P-2);
    5. corrected method: the un-relaxed blended condition sym(A(h) X + B(h) F(h)) + 2 alpha X < 0
       on the grid, and ||F_j|| <= gain_bound when one is set.
    """
    blocks = (
        paper_lmi_blocks(A, B, X)
        if method == "paper"
        else corrected_lmi_blocks(A, B, X, F, alpha, relaxation)
    )
    eigs = [_max_eig(L) for _, L in blocks]
    scale = max(float(np.linalg.norm(L, 2)) for _, L in blocks)
    max_lmi = max(eigs)
    worst_label = blocks[int(np.argmax(eigs))][0]
    x_eigs = np.linalg.eigvalsh(0.5 * (X + X.T))
    min_x = float(x_eigs[0])
    H = simplex_grid(A.shape[0], resolution=grid_resolution)
    min_sv_b, min_sv_cb, blended = np.inf, np.inf, -np.inf
    for h in H:
        B_h = np.tensordot(h, B, axes=1)
        sv = np.linalg.svd(B_h, compute_uv=False)
        min_sv_b = min(min_sv_b, float(sv[-1]))
        if sv[-1] > 0:
            C = surface_matrix(B_h, G, W)
            min_sv_cb = min(min_sv_cb, float(np.linalg.svd(C @ B_h, compute_uv=False)[-1]))
        if method != "paper":
            A_h = np.tensordot(h, A, axes=1)
            F_h = np.tensordot(h, F, axes=1)
            blended = max(blended, _max_eig(_sym(A_h @ X) + _sym(B_h @ F_h) + 2 * alpha * X))
    sliding, h_worst = (
        sliding_spectrum(A, B, G, W, H) if min_sv_b > 0 else (np.inf, H[0])
    )
    reasons = []
    if not max_lmi < -cert_tol * scale:
        reasons.append(f"largest LMI eigenvalue {max_lmi:.3e} ({worst_label}) is not < 0")
    if not min_x > cert_tol * max(1.0, float(x_eigs[-1])):
        reasons.append(f"smallest eigenvalue of X is {min_x:.3e}, not > 0")
    if not min_sv_b > 1e-9:
        reasons.append(f"B(h) loses column rank on the simplex (min singular value {min_sv_b:.3e})")
    if not min_sv_cb > 1e-9:
        reasons.append(f"C(h) B(h) is singular on the simplex (min singular value {min_sv_cb:.3e})")
    if not sliding < 0:
        reasons.append(
            f"frozen-h sliding dynamics unstable: max Re(lambda) = {sliding:+.4f} at h = "
            f"{np.array2string(h_worst, precision=3)}"
        )
    if method != "paper" and np.isfinite(gain_bound):
        worst_f = max(float(np.linalg.norm(Fj, 2)) for Fj in F)
        if worst_f > gain_bound * (1 + 1e-6):
            reasons.append(f"||F_j|| = {worst_f:.4g} exceeds the gain bound {gain_bound:g}")
    if method != "paper" and not blended < 0:
        reasons.append(f"blended condition not negative on the grid (max eigenvalue {blended:.3e})")
    return Certificate(
        max_lmi_eig=max_lmi,
        lmi_scale=scale,
        min_X_eig=min_x,
        min_sv_B=float(min_sv_b),
        min_sv_CB=float(min_sv_cb),
        sliding_max_real_eig=float(sliding),
        blended_max_eig=None if method == "paper" else float(blended),
        grid_points=int(H.shape[0]),
        passed=not reasons,
        reasons=tuple(reasons),
    )
