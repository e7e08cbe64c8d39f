"""Inverted pendulum on a cart (Wu & Juang), the plant of the paper's Section 4.

States: x1 angle from the vertical (rad), x2 angular rate (rad/s), x3 cart position (m),
x4 cart velocity (m/s); input u force on the cart (N); the disturbance d acts with u.
With Mb = M + m, Jl = J + m l^2 and den = Mb Jl - m^2 l^2 cos^2 x1 (../shared/paper/NOTES.md §1):

    x2' = [ -f1 Mb x2 - m^2 l^2 x2^2 sin x1 cos x1 + f0 m l x4 cos x1
            + Mb m g l sin x1 - m l cos x1 (u + d) ] / den
    x4' = [ f1 m l x2 cos x1 - m^2 g l^2 sin x1 cos x1
            + Jl (m l x2^2 sin x1 - f0 x4 + u + d) ] / den

Printed typos this model corrects (paper Section 4, equations of motion):

1. the right-hand sides printed for x2' and x4' are swapped (the printed x2' is the cart's
   acceleration, the printed x4' the pendulum's);
2. the gravity term printed "Mb m g sin x1" lacks the factor l;
3. the friction term printed "-f1 Mb x2^2" should be "-f1 Mb x2".

With these corrections the Jacobian at x = 0 reproduces the printed A1, B1 and the secant
(SDC) model at x1 = pi/3 the printed A2, B2, both to the printed 4 decimals.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numba
import numpy as np

from .base import Plant

__all__ = ["CartPendulumParams", "CartPendulum", "cart_pendulum_rhs"]


@dataclass(frozen=True)
class CartPendulumParams:
    """Physical parameters (paper Section 4 values as defaults).

    Attributes
    ----------
    M : cart mass (kg); m : pendulum mass (kg); f0 : cart friction (N/m/s);
    f1 : pendulum friction (N/rad/s); l : pivot to centre of mass (m);
    J : inertia about the centre of mass (kg m^2); g : gravity (m/s^2).
    """

    M: float = 1.3282
    m: float = 0.22
    f0: float = 22.915
    f1: float = 0.007056
    l: float = 0.304
    J: float = 0.004963
    g: float = 9.8


@numba.njit(cache=True, nogil=True, error_model="numpy")
def cart_pendulum_rhs(t, x, u, d, p, out):  # pragma: no cover - compiled
    """Compiled right-hand side of the corrected cart-pendulum (NOTES.md §1)."""
    M, m, f0, f1, l, J, g = p[0], p[1], p[2], p[3], p[4], p[5], p[6]
    Mb = M + m
    Jl = J + m * l * l
    s = np.sin(x[0])
    c = np.cos(x[0])
    ml = m * l
    den = Mb * Jl - ml * ml * c * c
    v = u[0] + d[0]
    x2 = x[1]
    out[0] = x2
    out[1] = (
        -f1 * Mb * x2 - ml * ml * x2 * x2 * s * c + f0 * ml * x[3] * c + Mb * ml * g * s - ml * c * v
    ) / den
    out[2] = x[3]
    out[3] = (f1 * ml * x2 * c - ml * ml * g * s * c + Jl * (ml * x2 * x2 * s - f0 * x[3] + v)) / den


def _sinc(x):
    """sin(x)/x with the limit 1 at 0 (numpy's sinc is normalised by pi)."""
    return np.sinc(np.asarray(x) / np.pi)


class CartPendulum(Plant):
    """Inverted pendulum on a cart, corrected equations of ../shared/paper/NOTES.md §1."""

    name = "cart_pendulum"
    n = 4
    m = 1
    state_names = ("x1", "x2", "x3", "x4")
    state_units = ("rad", "rad/s", "m", "m/s")
    input_names = ("u",)
    input_units = ("N",)
    Params = CartPendulumParams

    def f(self, t, x, u, d, params=None):
        """Right-hand side x' = f(t, x, u, d); complex-safe for complex-step derivatives."""
        P = self._p(params)
        x = np.asarray(x)
        v = np.asarray(u).reshape(-1)[0] + np.asarray(d).reshape(-1)[0]
        Mb, ml, Jl = P.M + P.m, P.m * P.l, P.J + P.m * P.l**2
        s, c = np.sin(x[0]), np.cos(x[0])
        den = Mb * Jl - ml**2 * c**2
        x2, x4 = x[1], x[3]
        dx2 = (
            -P.f1 * Mb * x2 - ml**2 * x2**2 * s * c + P.f0 * ml * x4 * c + Mb * ml * P.g * s - ml * c * v
        ) / den
        dx4 = (P.f1 * ml * x2 * c - ml**2 * P.g * s * c + Jl * (ml * x2**2 * s - P.f0 * x4 + v)) / den
        return np.array([x2, dx2, x4, dx4])

    def sdc(self, x, params=None):
        """SDC form: sin x1 = sinc(x1) x1 and x2^2 = x2 * x2, so A(x) at x2 = 0 is the secant model."""
        P = self._p(params)
        x = np.asarray(x, dtype=float)
        Mb, ml, Jl = P.M + P.m, P.m * P.l, P.J + P.m * P.l**2
        s, c, sc = np.sin(x[0]), np.cos(x[0]), _sinc(x[0])
        den = Mb * Jl - ml**2 * c**2
        x2 = x[1]
        A = np.zeros((4, 4))
        A[0, 1] = 1.0
        A[2, 3] = 1.0
        A[1, 0] = Mb * ml * P.g * sc / den
        A[1, 1] = (-P.f1 * Mb - ml**2 * x2 * s * c) / den
        A[1, 3] = P.f0 * ml * c / den
        A[3, 0] = -(ml**2) * P.g * sc * c / den
        A[3, 1] = (P.f1 * ml * c + Jl * ml * x2 * s) / den
        A[3, 3] = -Jl * P.f0 / den
        B = np.array([[0.0], [-ml * c / den], [0.0], [Jl / den]])
        return A, B

    def jacobian(self, x, u, params=None):
        """Analytic Jacobian, derived symbolically (sympy) from the same equations."""
        return _symbolic_jacobian()(x, u, self.param_vector(params if params is not None else self.params))

    @cached_property
    def compiled_rhs(self):
        return cart_pendulum_rhs


_JAC_CACHE: dict = {}


def _symbolic_jacobian():
    """Build (once) a lambdified analytic Jacobian of the corrected equations."""
    if "f" in _JAC_CACHE:
        return _JAC_CACHE["f"]
    import sympy as sp

    x1, x2, x3, x4, u, d = sp.symbols("x1 x2 x3 x4 u d", real=True)
    M, m, f0, f1, l, J, g = sp.symbols("M m f0 f1 l J g", positive=True)
    Mb, ml, Jl = M + m, m * l, J + m * l**2
    s, c = sp.sin(x1), sp.cos(x1)
    den = Mb * Jl - ml**2 * c**2
    v = u + d
    f = sp.Matrix(
        [
            x2,
            (-f1 * Mb * x2 - ml**2 * x2**2 * s * c + f0 * ml * x4 * c + Mb * ml * g * s - ml * c * v)
            / den,
            x4,
            (f1 * ml * x2 * c - ml**2 * g * s * c + Jl * (ml * x2**2 * s - f0 * x4 + v)) / den,
        ]
    )
    X = sp.Matrix([x1, x2, x3, x4])
    jx = sp.lambdify((x1, x2, x3, x4, u, d, M, m, f0, f1, l, J, g), f.jacobian(X), "numpy")
    ju = sp.lambdify((x1, x2, x3, x4, u, d, M, m, f0, f1, l, J, g), f.jacobian(sp.Matrix([u])),
                     "numpy")

    def jac(x, uu, p):
        args = (*np.asarray(x, float), float(np.asarray(uu).reshape(-1)[0]), 0.0, *p)
        return np.array(jx(*args), dtype=float), np.array(ju(*args), dtype=float).reshape(4, 1)

    _JAC_CACHE["f"] = jac
    return jac
