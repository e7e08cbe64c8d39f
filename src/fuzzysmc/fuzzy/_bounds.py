"""Proved bounds of the normalised grades h_i on a model's region (the membership-shape
information of the shape-dependent relaxations)."""

from __future__ import annotations

import itertools

import numpy as np

from ._model import TSModel

__all__ = ["grade_bounds", "CELLS"]

#: cells per premise axis, by the number of premises (the box is split into CELLS[p]^p cells)
CELLS = {1: 512, 2: 48, 3: 12}


def grade_bounds(model: TSModel, *, cells: int | None = None):
    """Bounds sigma_i <= h_i(z) <= tau_i that hold for every z of the model's region.

    The premise box (the region's bounds of the premise states) is split into cells; on each
    cell every membership is bounded by its kind's proved interval bounds
    (:meth:`MembershipFunction.bounds`), the weights w_i = prod_j M_ij by the products, and
    h_i = w_i / sum_k w_k by w_i,lo / (w_i,lo + sum_{k != i} w_k,hi) and the converse. The bounds
    are therefore proved (outward rounded), and tighten as ``cells`` grows.

    Returns
    -------
    (sigma, tau) : ndarrays, shape (r,), or None
        None when the premises are functions of x (sector models: their vertex grades cover
        the whole simplex), when a premise state has no bounds in the region, or for no
        premise (one rule: nothing to bound) or more than three.
    """
    if model.premise_map is not None or not model.region or not 1 <= model.p <= 3:
        return None
    box = {k: (lo, hi) for k, lo, hi in model.region}
    if any(k not in box for k in model.premises):
        return None
    n_cells = cells or CELLS[model.p]
    edges = [np.linspace(*box[k], n_cells + 1) for k in model.premises]
    lo_idx = list(itertools.product(range(n_cells), repeat=model.p))
    w_lo = np.ones((len(lo_idx), model.r))
    w_hi = np.ones((len(lo_idx), model.r))
    idx = np.array(lo_idx).reshape(len(lo_idx), model.p)
    for j in range(model.p):
        a, b = edges[j][idx[:, j]], edges[j][idx[:, j] + 1]
        for i in range(model.r):
            gmin, gmax = model.grades[i][j].bounds(a, b)
            w_lo[:, i] *= gmin
            w_hi[:, i] *= gmax
    total_hi = w_hi.sum(axis=1, keepdims=True)
    total_lo = w_lo.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_lo = np.where(w_lo > 0, w_lo / (w_lo + total_hi - w_hi), 0.0)
        h_hi = np.where(w_hi > 0, w_hi / (w_hi + total_lo - w_lo), 1.0)
    h_hi = np.where(np.isfinite(h_hi), np.minimum(h_hi, 1.0), 1.0)
    return np.clip(h_lo.min(axis=0), 0.0, 1.0), np.clip(h_hi.max(axis=0), 0.0, 1.0)
