"""A T-S model used as the plant itself (for models given as matrices, and for tests).

x' = sum_i h_i(z) (A_i x + B_i (u + d)): eq. (4) with the lumped perturbation d matched.
"""

from __future__ import annotations

import numba
import numpy as np

from ..errors import ModelError
from ..fuzzy._compiled import encode_unique, mf_eval
from ..fuzzy.model import TSModel
from .base import Plant

__all__ = ["TSPlant", "ts_plant_rhs"]


@numba.njit(cache=True, nogil=True, error_model="numpy")
def ts_plant_rhs(t, x, u, d, p, out):  # pragma: no cover - compiled
    """Compiled T-S right-hand side; the model is packed in ``p`` by :meth:`TSPlant.param_vector`."""
    r = int(p[0])
    n = int(p[1])
    m = int(p[2])
    P = int(p[3])
    U = int(p[4])
    o = 5
    prem_o = o
    o += P
    ukind_o = o
    o += U
    uprem_o = o
    o += U
    upar_o = o
    o += 4 * U
    uidx_o = o
    o += r * P
    uneg_o = o
    o += r * P
    A_o = o
    o += r * n * n
    B_o = o
    for a in range(n):
        out[a] = 0.0
    total = 0.0
    for i in range(r):
        wi = 1.0
        for j in range(P):
            q = int(p[uidx_o + i * P + j])
            z = x[int(p[prem_o + int(p[uprem_o + q])])]
            b = upar_o + 4 * q
            g, _ = mf_eval(int(p[ukind_o + q]), p[b], p[b + 1], p[b + 2], p[b + 3], z)
            wi *= (1.0 - g) if p[uneg_o + i * P + j] > 0.5 else g
        total += wi
        for a in range(n):
            acc = 0.0
            for b in range(n):
                acc += p[A_o + (i * n + a) * n + b] * x[b]
            for b in range(m):
                acc += p[B_o + (i * n + a) * m + b] * (u[b] + d[b])
            out[a] += wi * acc
    for a in range(n):
        out[a] /= total


class TSPlant(Plant):
    """Plant whose dynamics are a T-S model (eq. (4) with matched d)."""

    name = "ts_model"
    m = 0
    n = 0
    Params = type(None)

    def __init__(self, model: TSModel):
        if model.premise_map is not None:
            raise ModelError("a sector-nonlinearity model equals its nonlinear plant inside the "
                             "region: simulate with the [plant] itself, not the T-S model")
        self.model = model
        self.params = None
        self.n = model.n  # type: ignore[misc]
        self.m = model.m  # type: ignore[misc]
        self.state_names = model.state_names  # type: ignore[misc]
        self.state_units = ("",) * model.n  # type: ignore[misc]
        self.input_names = tuple(f"u{i + 1}" for i in range(model.m))  # type: ignore[misc]
        self.input_units = ("",) * model.m  # type: ignore[misc]

    def f(self, t, x, u, d, params=None):
        """x' = A(h) x + B(h) (u + d)."""
        return self.model.rhs(np.asarray(x, float), np.atleast_1d(u), np.atleast_1d(d))

    def sdc(self, x, params=None):
        h, _ = self.model.memberships(np.asarray(x, float))
        return self.model.blend(h)

    def param_vector(self, params=None) -> np.ndarray:
        g = encode_unique(self.model)
        M = self.model
        head = [M.r, M.n, M.m, M.p, g.ukind.size]
        return np.concatenate([
            np.array(head, float), g.prem.astype(float), g.ukind.astype(float),
            g.uprem.astype(float), g.upar.ravel(), g.uidx.ravel().astype(float),
            g.uneg.ravel().astype(float), M.A.ravel(), M.B.ravel(),
        ])

    def param_names(self) -> tuple[str, ...]:
        return ()

    def with_params(self, **changes):
        raise TypeError("a T-S plant has no physical parameters")

    @property
    def compiled_rhs(self):
        return ts_plant_rhs
