"""Proved bounds of the normalised grades h_i on a model's region (the membership-shape
information of the shape-dependent relaxations)."""

from __future__ import annotations

import itertools

import numpy as np

from ._model import TSModel

__all__ = ["grade_bounds", "grade_rate_bounds", "CELLS"]

#: cells per premise axis, by the number of premises (the box is split into CELLS[p]^p cells)
CELLS = {1: 512, 2: 48, 3: 12}


def _premise_box(model: TSModel) -> dict | None:
    """{state: (lo, hi)} of the region when every premise is a state bounded by it (one to
    three premises), else None: the grades can then be bounded."""
    box = {k: (lo, hi) for k, lo, hi in model.region}
    if model.premise_map is not None or not 1 <= model.p <= 3 or any(
            k not in box for k in model.premises):
        return None
    return box


def _cell_weights(model: TSModel, cells: int | None):
    """Proved bounds (w_lo, w_hi), shape (cells^p, r), of the rule weights w_i = prod_j M_ij
    on each cell of the premise box, or None (see :func:`grade_bounds`)."""
    box = _premise_box(model)
    if box is None:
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
    return w_lo, w_hi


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
    weights = _cell_weights(model, cells)
    if weights is None:
        return None
    w_lo, w_hi = weights
    total_hi = w_hi.sum(axis=1, keepdims=True)
    total_lo = w_lo.sum(axis=1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        h_lo = np.where(w_lo > 0, w_lo / (w_lo + total_hi - w_hi), 0.0)
        h_hi = np.where(w_hi > 0, w_hi / (w_hi + total_lo - w_lo), 1.0)
    h_hi = np.where(np.isfinite(h_hi), np.minimum(h_hi, 1.0), 1.0)
    return np.clip(h_lo.min(axis=0), 0.0, 1.0), np.clip(h_hi.max(axis=0), 0.0, 1.0)


def grade_rate_bounds(model: TSModel, *, cells: int | None = None):
    """Bounds L_k with sum_i |dh_i/dz_k| <= L_k for every z of the model's region.

    With h_i = w_i / W, W = sum_j w_j and w_j = prod_l M_jl(z_l):
    dh_i/dz_k = (dw_i/dz_k W - w_i sum_j dw_j/dz_k) / W^2, so (the w_i summing to W)
    sum_i |dh_i/dz_k| <= 2 sum_j |dw_j/dz_k| / W <= 2 sum_j slope(M_jk) / W_min, where
    |dw_j/dz_k| <= slope(M_jk) (the other factors are at most 1; :meth:`MembershipFunction.slope`)
    and W_min is the proved lower bound of W over the cells of the region (as in
    :func:`grade_bounds`). Two rules with grades M and 1 - M (W = 1) give 2 slope(M) exactly.
    Used by the region-of-attraction proof of the sliding-mode loop (docs/theory.md section
    7) to bound h' = (dh/dz) z'; slopes are taken on the region's premise intervals.

    Returns
    -------
    ndarray, shape (p,), or None
        None where :func:`grade_bounds` gives none, or when W can vanish on the region.
    """
    box = _premise_box(model)
    if box is None:
        return None
    slopes = np.array([[model.grades[i][k].slope(*box[model.premises[k]])
                        for k in range(model.p)] for i in range(model.r)])
    if _complementary_pair(model):  # h = (M, 1 - M): sum_i |h_i'| = 2 |M'| exactly
        return 2.0 * slopes[0]
    weights = _cell_weights(model, cells)
    if weights is None:
        return None
    w_min = float(weights[0].sum(axis=1).min())
    if not w_min > 0:
        return None
    return 2.0 * slopes.sum(axis=0) / w_min


def _complementary_pair(model: TSModel) -> bool:
    """Two rules on one premise whose grades are M and 1 - M (W = 1 identically)."""
    from ._membership import Complement

    if model.r != 2 or model.p != 1:
        return False
    g0, g1 = model.grades[0][0], model.grades[1][0]
    return (isinstance(g1, Complement) and g1.of == g0) or (isinstance(g0, Complement)
                                                              and g0.of == g1)
