"""Local linear models of a plant: Jacobian linearisation and SDC operating-point models."""

from __future__ import annotations

import numpy as np

from ..errors import InputError
from ..plants import Plant

__all__ = ["linearize", "numeric_jacobian", "sdc_model", "JACOBIAN_METHODS"]

JACOBIAN_METHODS = ("auto", "analytic", "complex-step", "central")


def numeric_jacobian(plant: Plant, x, u, *, method: str = "complex-step", params=None):
    """Numerical Jacobian (df/dx, df/du) of ``plant.f`` at (x, u) with d = 0.

    Parameters
    ----------
    method : {"complex-step", "central"}
        Complex step (h = 1e-30, exact to rounding when ``f`` is analytic and
        complex-safe) or central differences (h = 1e-6 scaled by |x|).

    Returns
    -------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    """
    x = np.asarray(x, dtype=float)
    u = np.atleast_1d(np.asarray(u, dtype=float))
    d = np.zeros(plant.m)
    point = np.concatenate([x, u])
    n = plant.n
    J = np.empty((n, point.size))

    def f_of(v):
        return np.asarray(plant.f(0.0, v[:n], v[n:], d, params))

    for k in range(point.size):
        if method == "complex-step":
            h = 1e-30
            v = point.astype(complex)
            v[k] += 1j * h
            J[:, k] = np.imag(f_of(v)) / h
        elif method == "central":
            h = 1e-6 * max(1.0, abs(point[k]))
            vp, vm = point.copy(), point.copy()
            vp[k] += h
            vm[k] -= h
            J[:, k] = (f_of(vp) - f_of(vm)) / (2 * h)
        else:
            raise InputError(
                f"unknown Jacobian method {method!r}; expected one of 'complex-step', 'central'"
            )
    return J[:, :n], J[:, n:]


def linearize(plant: Plant, x, u=None, *, method: str = "auto", params=None):
    """Jacobian linearisation of the plant at (x, u).

    Parameters
    ----------
    method : {"auto", "analytic", "complex-step", "central"}
        ``auto`` uses the plant's analytic Jacobian when it has one, else complex step.

    Returns
    -------
    A : ndarray, shape (n, n)
    B : ndarray, shape (n, m)
    """
    if method not in JACOBIAN_METHODS:
        raise InputError(f"unknown Jacobian method {method!r}; expected one of {JACOBIAN_METHODS}",
                          name="method")
    u = np.zeros(plant.m) if u is None else np.atleast_1d(np.asarray(u, dtype=float))
    if method in ("auto", "analytic"):
        jac = plant.jacobian(x, u, params)
        if jac is not None:
            return jac
        if method == "analytic":
            raise InputError(f"plant {plant.name!r} has no analytic Jacobian; use 'complex-step'",
                              name="method")
        method = "complex-step"
    return numeric_jacobian(plant, x, u, method=method, params=params)


def sdc_model(plant: Plant, x, params=None):
    """Operating-point model from the plant's SDC form: (A(x*), B(x*)).

    At x* = 0 this is the Jacobian model; at other points it is the secant model
    (for the cart-pendulum at x1 = pi/3, x2 = 0: the paper's A2, B2, docs/errata.md section 1).
    """
    A, B = plant.sdc(np.asarray(x, dtype=float), params)
    return np.asarray(A, dtype=float), np.asarray(B, dtype=float)
