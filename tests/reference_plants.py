"""Independent hand-written NumPy forms of the built-in plants (the checks of tests/test_plant.py).

The cart-pendulum of the paper, Section 4, with the corrections of docs/errata.md section 1,
written out by hand (not from the equations the package parses): Mb = M + m, Jl = J + m l^2,
den = Mb Jl - m^2 l^2 cos^2 x1.
"""

from __future__ import annotations

import numpy as np


def cart_pendulum_f(x, v, *, M=1.3282, m=0.22, f0=22.915, f1=0.007056, l=0.304, J=0.004963,
                    g=9.8):
    """x' of the corrected cart-pendulum for the total input v = u + d (defaults: the
    parameters of the paper's Section 4)."""
    Mb, ml, Jl = M + m, m * l, J + m * l * l
    s, c = np.sin(x[0]), np.cos(x[0])
    den = Mb * Jl - ml * ml * c * c
    x2, x4 = x[1], x[3]
    dx2 = (-f1 * Mb * x2 - ml * ml * x2 * x2 * s * c + f0 * ml * x4 * c + Mb * ml * g * s
           - ml * c * v) / den
    dx4 = (f1 * ml * x2 * c - ml * ml * g * s * c + Jl * (ml * x2 * x2 * s - f0 * x4 + v)) / den
    return np.array([x2, dx2, x[3], dx4])
