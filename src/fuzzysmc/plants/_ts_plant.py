"""A T-S model used as the plant itself (for models given as matrices, and for tests).

x' = sum_i h_i(z) (A_i x + B_i (u + d)): eq. (4) with the lumped perturbation d matched. Its C
(:meth:`TSPlant.c_source`) uses the same grade emitter as the controller
(:mod:`fuzzysmc.fuzzy._cgrades`); the matrices and membership parameters are run-time data,
packed by :meth:`TSPlant.param_vector` as [membership parameters (U x 4), A (r n n), B (r n m)].
"""

from __future__ import annotations

import numpy as np

from ..errors import ModelError
from ..fuzzy import TSModel, grades_c, premise_sources
from ._base import Plant

__all__ = ["TSPlant"]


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
        self.state_units = model.state_units  # type: ignore[misc]
        self.input_names = model.input_names  # type: ignore[misc]
        self.input_units = model.input_units  # type: ignore[misc]

    def f(self, t, x, u, d, params=None):
        """x' = A(h) x + B(h) (u + d), eq. (4)."""
        return self.model.rhs(np.asarray(x, float), np.atleast_1d(u), np.atleast_1d(d))

    def sdc(self, x, params=None):
        h, _ = self.model.memberships(np.asarray(x, float))
        return self.model.blend(h)

    def param_vector(self, params=None) -> np.ndarray:
        """[membership parameters (U x 4), A (r n n), B (r n m)], row-major."""
        table = self.model.grade_table()
        return np.concatenate([table.params.ravel(), self.model.A.ravel(), self.model.B.ravel()])

    def param_names(self) -> tuple[str, ...]:
        return ()

    def with_params(self, **changes):
        from ..errors import InputError

        raise InputError("a T-S model used as the plant has no physical parameters",
                         name=next(iter(changes), "changes"))

    def c_source(self) -> str:
        """C99 of ``fz_plant``: the model's grades (``fz_grades_plant``), then eq. (4)."""
        M = self.model
        table = M.grade_table()
        r, n, m = M.r, M.n, M.m
        oA = table.params.size
        oB = oA + r * n * n
        grades = grades_c("fz_grades_plant", table, premise_sources(M), r)
        return grades + f"""
static FZ_INLINE void fz_plant(double t, const double *x, const double *u, const double *d,
                     const double *p, double *out)
{{
    double h[{r}], dh[{max(r * M.p, 1)}];
    (void)t;
    fz_grades_plant(x, p, h, dh);
    for (int a = 0; a < {n}; a++) {{
        double acc = 0.0;
        for (int i = 0; i < {r}; i++) {{
            double row = 0.0;
            for (int b = 0; b < {n}; b++) row += p[{oA} + (i * {n} + a) * {n} + b] * x[b];
            for (int b = 0; b < {m}; b++) row += p[{oB} + (i * {n} + a) * {m} + b] * (u[b] + d[b]);
            acc += h[i] * row;
        }}
        out[a] = acc;
    }}
}}
"""
