"""Baseline designs from the same T-S model: PDC (Tanaka & Wang), LQR at the origin, and the
identical-B model of the earlier fuzzy SMC literature (Zheng et al. 2002 style).

* PDC: the double-sum conditions Phi_ij = sym(A_i X + B_i F_j) (+ 2 alpha X) < 0 of
  :func:`fuzzysmc.design.design_corrected` are exactly the PDC stabilisation LMIs; the
  feedback is u = -sum_i h_i K_i x with K_i = -F_i X^-1, and V = x^T X^-1 x is a common
  Lyapunov function of the closed loop.
* LQR: K = R^-1 B^T S with S the stabilising solution of A^T S + S A - S B R^-1 B^T S + Q = 0
  (scipy.linalg.solve_continuous_are), for the linearisation at the origin.
* Identical B: every B_i replaced by one common matrix (the average, or one rule's B), the
  assumption B_1 = ... = B_r of the earlier fuzzy SMC designs.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..errors import DesignError, InputError
from ..fuzzy import TSModel
from ._lmi import design_corrected
from ._result import DesignOptions, DesignResult

__all__ = ["PDCDesign", "design_pdc", "lqr_gain", "identical_b_model"]


@dataclass(frozen=True, eq=False)
class PDCDesign:
    """PDC gains K (r, m, n) and the LMI design they come from."""

    K: np.ndarray
    design: DesignResult
    vertex_max_real_eig: float

    @property
    def verdict(self) -> str:
        return self.design.verdict


def design_pdc(model: TSModel, options: DesignOptions | None = None) -> PDCDesign:
    """PDC state feedback u = -sum h_i K_i x with K_i = -F_i X^-1 from the Tanaka-Wang LMIs.

    ``vertex_max_real_eig`` is the largest real part of the eigenvalues of A_i - B_i K_i (a
    necessary condition, rechecked in NumPy).
    """
    res = design_corrected(model, options or DesignOptions(), state_feedback=True)
    K = np.array([-res.F[i] @ np.linalg.inv(res.X) for i in range(model.r)])
    worst = max(float(np.max(np.linalg.eigvals(model.A[i] - model.B[i] @ K[i]).real))
                for i in range(model.r))
    return PDCDesign(K=K, design=res, vertex_max_real_eig=worst)


def lqr_gain(A: np.ndarray, B: np.ndarray, Q: np.ndarray | None = None,
             R: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """LQR gain K = R^-1 B^T S from the continuous algebraic Riccati equation.

    Returns
    -------
    K : ndarray (m, n)
    S : ndarray (n, n)
    """
    import scipy.linalg as sla
    n, m = B.shape
    Q = np.eye(n) if Q is None else np.asarray(Q, dtype=float)
    R = np.eye(m) if R is None else np.asarray(R, dtype=float)
    try:
        S = sla.solve_continuous_are(A, B, Q, R)
    except (np.linalg.LinAlgError, ValueError) as exc:
        raise DesignError(f"LQR: Riccati equation has no stabilising solution ({exc})") from None
    return np.linalg.solve(R, B.T @ S), S


def identical_b_model(model: TSModel, which: str | int = "average") -> TSModel:
    """The model with every B_i replaced by a common B (``"average"`` or a 0-based rule index)."""
    if which == "average":
        Bc = model.B.mean(axis=0)
    elif isinstance(which, int) and 0 <= which < model.r:
        Bc = model.B[which]
    else:
        raise InputError(f"expected 'average' or a rule index 0..{model.r - 1}, got {which!r}",
                         name="which")
    return replace(model, B=np.broadcast_to(Bc, model.B.shape).copy())
