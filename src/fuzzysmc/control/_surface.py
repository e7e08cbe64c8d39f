"""Sliding-surface controller data: what the engine needs from a design."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..fuzzy import TSModel

__all__ = ["premise_rate_matrix", "require_premise_rates"]


def premise_rate_matrix(model: TSModel) -> np.ndarray | None:
    """Matrix Z with z' = Z x, when every premise's derivative is a known linear function of x.

    Premise z_j = x_k has z_j' = x_k' = a^T x exactly when row k of every A_i equals a^T and row
    k of every B_i is zero (the pendulum: z = x1, z' = x2). Returns ``None`` otherwise.

    Returns
    -------
    Z : ndarray, shape (p, n), or None
    """
    if model.premise_map is not None:  # z = g(x): z' depends on x' (and so on u)
        return None
    rows = []
    for k in model.premises:
        a = model.A[:, k, :]
        if not (np.allclose(a, a[0], rtol=0, atol=1e-12) and np.all(model.B[:, k, :] == 0.0)):
            return None
        rows.append(a[0])
    return np.array(rows, dtype=float).reshape(len(rows), model.n)


def require_premise_rates(model: TSModel, cdot: str) -> np.ndarray:
    """Z of :func:`premise_rate_matrix`, or zeros for ``cdot = "none"``; error when unavailable."""
    Z = premise_rate_matrix(model)
    if cdot == "none":
        return np.zeros((model.p, model.n)) if Z is None else Z
    if Z is None:
        names = ", ".join(model.premise_names())
        raise InputError(
            f"cdot = {cdot!r} needs the premise derivatives ({names})' as a linear function of x "
            "(the same row in every A_i and a zero row in every B_i); use cdot = 'none'",
            name="cdot", owner="ControllerOptions",
        )
    return Z
