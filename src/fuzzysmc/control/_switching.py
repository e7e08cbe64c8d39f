"""Switching functions of law (20)-(21): the registry (NumPy form, C form).

``SWITCHING[name]`` carries everything the program needs of a switching function: its NumPy
form (the reference law, :mod:`fuzzysmc.control._smc`), its C expression (the compiled engine and
the exported controllers, :mod:`fuzzysmc.sim._cgen`) and a docs line. An unknown
name fails at configuration time with the list of valid ones. Adding one is one entry plus its
tests (docs/architecture.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._registry import lookup

__all__ = ["Switching", "SWITCHING", "get_switching"]


@dataclass(frozen=True)
class Switching:
    """One registry entry.

    Attributes
    ----------
    name : str
    value : callable
        ``value(S, width) -> ndarray``, componentwise.
    c_expr : str
        C expression in ``s`` (one component of S) and ``w`` (the width), of type
        ``fz_real``; literals written ``FZ_R(1.0)`` (the unit's precision).
    doc : str
    """

    name: str
    value: Callable
    c_expr: str
    doc: str


SWITCHING: dict[str, Switching] = {
    "sign": Switching(
        "sign", lambda S, w: np.sign(S),
        # without branches: S changes sign at almost every step while sliding
        "((fz_real)(s > FZ_R(0.0)) - (fz_real)(s < FZ_R(0.0)))",
        "sgn(S), the paper's discontinuous switching"),
    "sat": Switching(
        "sat", lambda S, w: np.clip(np.asarray(S) / w, -1.0, 1.0),
        "fz_fmin(fz_fmax(s / w, -FZ_R(1.0)), FZ_R(1.0))", "sat(S / boundary_layer), a linear boundary layer"),
    "tanh": Switching(
        "tanh", lambda S, w: np.tanh(np.asarray(S) / w),
        "fz_tanh(s / w)", "tanh(S / boundary_layer), a smooth boundary layer"),
}


def get_switching(name: str) -> Switching:
    """The registry entry ``name``; InputError naming the valid ones otherwise."""
    return lookup(SWITCHING, name, "switching function")
