"""Compiled (numba) scalar evaluation of grades, written independently of the NumPy classes.

Encoding (see :func:`encode_unique`): the distinct (premise, kind, params) membership
functions are evaluated once each; rule i, premise j uses unique entry ``uidx[i, j]``,
complemented when ``uneg[i, j]``.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from .model import TSModel

__all__ = ["mf_eval", "eval_grades", "encode_unique", "UniqueGrades"]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _sig(z, a, c):  # pragma: no cover - compiled
    arg = -a * (z - c)
    if arg >= 0.0:
        e = math.exp(-arg)
        return e / (1.0 + e)
    return 1.0 / (1.0 + math.exp(arg))


@numba.njit(cache=True, inline="always", error_model="numpy")
def mf_eval(kind, p0, p1, p2, p3, z):  # pragma: no cover - compiled
    """Grade and derivative of one membership function (codes of ``KIND_CODES``)."""
    par = (p0, p1, p2, p3)
    if kind == 0:
        s = _sig(z, par[0], par[1])
        return s, par[0] * s * (1.0 - s)
    if kind == 1:
        s1 = _sig(z, par[0], par[1])
        s2 = _sig(z, par[2], par[3])
        return s1 * s2, par[0] * s1 * (1.0 - s1) * s2 + s1 * par[2] * s2 * (1.0 - s2)
    if kind == 2:
        s1 = _sig(z, par[0], par[1])
        s2 = _sig(z, par[2], par[3])
        raw = s1 - s2
        d = par[0] * s1 * (1.0 - s1) - par[2] * s2 * (1.0 - s2)
        if raw <= 0.0:
            return 0.0, 0.0
        if raw >= 1.0:
            return 1.0, 0.0
        return raw, d
    if kind == 3:
        sg, c = par[0], par[1]
        g = math.exp(-((z - c) ** 2) / (2.0 * sg * sg))
        return g, -(z - c) / (sg * sg) * g
    if kind == 4 or kind == 5:
        a, b = par[0], par[1]
        if kind == 4:
            c, dd = par[1], par[2]
        else:
            c, dd = par[2], par[3]
        if b > a:
            up = (z - a) / (b - a)
        else:
            up = 1.0 if z >= b else 0.0
        if dd > c:
            down = (dd - z) / (dd - c)
        else:
            down = 1.0 if z <= c else 0.0
        v = min(up, down, 1.0)
        v = min(max(v, 0.0), 1.0)
        d = 0.0
        if b > a and z >= a and z < b:
            d = 1.0 / (b - a)
        if dd > c and z >= c and z < dd:
            d = -1.0 / (dd - c)
        return v, d
    # kind 6: linear ramp
    lo, hi = par[0], par[1]
    t = (z - lo) / (hi - lo)
    d = 1.0 / (hi - lo) if (t >= 0.0 and t < 1.0) else 0.0
    return min(max(t, 0.0), 1.0), d


@numba.njit(cache=True, inline="always", error_model="numpy")
def eval_grades(x, prem, ukind, uprem, upar, uidx, uneg, gv, gd, w, dw, h, dh):  # pragma: no cover
    """Normalised grades h (r,) and dh/dz (r, p) at state x; returns False when sum w = 0."""
    U = ukind.shape[0]
    r, p = uidx.shape
    for u in range(U):
        gv[u], gd[u] = mf_eval(ukind[u], upar[u, 0], upar[u, 1], upar[u, 2], upar[u, 3],
                               x[prem[uprem[u]]])
    total = 0.0
    for i in range(r):
        wi = 1.0
        for j in range(p):
            q = uidx[i, j]
            wi *= (1.0 - gv[q]) if uneg[i, j] else gv[q]
        w[i] = wi
        total += wi
        for j in range(p):
            q = uidx[i, j]
            dj = -gd[q] if uneg[i, j] else gd[q]
            for k in range(p):
                if k != j:
                    qk = uidx[i, k]
                    dj *= (1.0 - gv[qk]) if uneg[i, k] else gv[qk]
            dw[i, j] = dj
    ok = total > 0.0  # single exit: see sim._kernels._lu_factor
    for i in range(r):
        h[i] = w[i] / total
    for j in range(p):
        dtot = 0.0
        for i in range(r):
            dtot += dw[i, j]
        for i in range(r):
            dh[i, j] = (dw[i, j] - h[i] * dtot) / total
    return ok


class UniqueGrades:
    """Deduplicated numeric encoding of a model's premise part (arrays for the kernels)."""

    def __init__(self, model: TSModel):
        enc = model.encode()
        keys: list[tuple] = []
        uidx = np.zeros((model.r, model.p), dtype=np.int64)
        for i in range(model.r):
            for j in range(model.p):
                key = (j, int(enc.kind[i, j]), tuple(enc.params[i, j]))
                if key not in keys:
                    keys.append(key)
                uidx[i, j] = keys.index(key)
        self.prem = enc.premises.astype(np.int64)
        self.ukind = np.array([k[1] for k in keys], dtype=np.int64)
        self.uprem = np.array([k[0] for k in keys], dtype=np.int64)
        self.upar = np.array([k[2] for k in keys], dtype=np.float64).reshape(-1, 4)
        self.uidx = uidx
        self.uneg = enc.negate.astype(np.bool_)

    def arrays(self):
        return self.prem, self.ukind, self.uprem, self.upar, self.uidx, self.uneg


def encode_unique(model: TSModel) -> UniqueGrades:
    """Encode the premise part of ``model`` for :func:`eval_grades`."""
    return UniqueGrades(model)
