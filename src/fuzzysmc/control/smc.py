"""Adaptive fuzzy sliding-mode control law, paper eqs. (20)-(22), in NumPy.

This is the readable reference of the law; the compiled engine
(:mod:`fuzzysmc.sim._kernels`) implements the same step independently and the tests
check that the two agree to ~1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fuzzy.model import TSModel
from .options import ControllerOptions

__all__ = ["AdaptiveSMCLaw", "LawOutput", "switching_function", "spectral_norm"]


@dataclass
class LawOutput:
    """One evaluation of the law: u (m,), rho' (2,), S (m,), h (r,), ||CB||, status."""

    u: np.ndarray
    rho_dot: np.ndarray
    S: np.ndarray
    h: np.ndarray
    cb_norm: float
    saturated: bool
    ok: bool = True


def switching_function(S: np.ndarray, kind: str, width: float) -> np.ndarray:
    """sgn(S), sat(S / width) or tanh(S / width), componentwise (eq. (20)'s sgn and its smoothings)."""
    if kind == "sign":
        return np.sign(S)
    if kind == "sat":
        return np.clip(S / width, -1.0, 1.0)
    return np.tanh(S / width)


def spectral_norm(M: np.ndarray) -> float:
    """||M|| used in (22): |M| for 1 x 1, the exact spectral norm for 2 x 2, Frobenius above.

    Frobenius bounds the spectral norm from above, so (27) still holds for m > 2.
    """
    m = M.shape[0]
    if m == 1:
        return float(abs(M[0, 0]))
    if m == 2:
        # well-conditioned closed form (no cancellation when M is close to I):
        # sigma_max = (sqrt((a+d)^2 + (c-b)^2) + sqrt((a-d)^2 + (b+c)^2)) / 2
        a, b, c, d = M[0, 0], M[0, 1], M[1, 0], M[1, 1]
        return float(0.5 * (np.hypot(a + d, c - b) + np.hypot(a - d, b + c)))
    return float(np.linalg.norm(M, "fro"))


class AdaptiveSMCLaw:
    """Global fuzzy SMC (21) with adaptive laws (22) and the C'(t) x treatment of (24)-(25).

    Parameters
    ----------
    model : TSModel
        The controller's T-S model (A_i, B_i, grades).
    G, W : ndarray, shape (n, n)
        Surface C(h) = (B(h)^T G B(h))^-1 B(h)^T W.
    options : ControllerOptions
    Z : ndarray, shape (p, n)
        Premise rates z' = Z x (see :func:`fuzzysmc.control.surface.premise_rate_matrix`).
    """

    def __init__(self, model: TSModel, G: np.ndarray, W: np.ndarray, options: ControllerOptions,
                 Z: np.ndarray):
        self.model, self.G, self.W, self.opt, self.Z = model, G, W, options, Z

    def surface(self, h: np.ndarray):
        """Switching coefficient C(h) (5) with M = B^T G B; returns (C, M, B(h))."""
        B_h = np.tensordot(h, self.model.B, axes=1)
        M = B_h.T @ self.G @ B_h
        C = np.linalg.solve(M, B_h.T @ self.W)
        return C, M, B_h

    def c_dot_x(self, x, h, dh, C, M, B_h, S):
        """C'(t) x = M^-1 (B'^T W x - M' S) with B' = sum h_i' B_i and M' = B'^T G B + B^T G B'.

        The exact derivative of C(h) = M^-1 B^T W along h' = (dh/dz) z', z' = Z x (eq. (24)).
        Returns (C' x (m,), h' (r,)).
        """
        h_dot = dh @ (self.Z @ x)
        dB = np.tensordot(h_dot, self.model.B, axes=1)
        GB = self.G @ B_h
        dM = dB.T @ GB + GB.T @ dB
        return np.linalg.solve(M, dB.T @ self.W @ x - dM @ S), h_dot

    def n_norm(self, h, C, M, B_h) -> float:
        """||N(t)|| of (25): N h' = C', bounded by sqrt(sum_i ||dC/dh_i||_F^2) (Cauchy-Schwarz)."""
        GB = self.G @ B_h
        total = 0.0
        for Bi in self.model.B:
            dCi = np.linalg.solve(M, Bi.T @ self.W - (Bi.T @ GB + GB.T @ Bi) @ C)
            total += float(np.sum(dCi * dCi))
        return float(np.sqrt(total))

    def evaluate(self, t: float, x: np.ndarray, rho: np.ndarray) -> LawOutput:
        """u of the global law (21) and rho' of the adaptive laws (22) at (t, x, rho)."""
        o = self.opt
        h, dh = self.model.memberships(x)
        A_h = np.tensordot(h, self.model.A, axes=1)
        C, M, B_h = self.surface(h)
        S = C @ x
        CB = C @ B_h
        cbn = spectral_norm(CB)
        xn = float(np.linalg.norm(x))
        v = C @ (A_h @ x)
        phi = cbn * (rho[0] + rho[1] * xn) + o.epsilon
        if o.cdot == "exact":
            cdx, _ = self.c_dot_x(x, h, dh, C, M, B_h, S)
            v = v + cdx
        elif o.cdot == "robust":
            _, h_dot = self.c_dot_x(x, h, dh, C, M, B_h, S)
            phi += self.n_norm(h, C, M, B_h) * float(np.linalg.norm(h_dot)) * xn
        v = v + phi * switching_function(S, o.switching, o.boundary_layer)
        u = -np.linalg.solve(CB, v)
        sat = bool(np.any(np.abs(u) > o.umax))
        u = np.clip(u, -o.umax, o.umax)
        Sn = float(np.linalg.norm(S))
        rho_dot = np.zeros(2)
        if Sn > o.deadzone:
            rho_dot[0] = o.gamma0 * Sn * cbn
            rho_dot[1] = o.gamma1 * Sn * cbn * xn
        rho_dot -= o.leakage * np.asarray(rho)
        for k in range(2):
            if rho[k] >= o.rho_max and rho_dot[k] > 0:
                rho_dot[k] = 0.0
        return LawOutput(u=u, rho_dot=rho_dot, S=S, h=h, cb_norm=cbn, saturated=sat)
