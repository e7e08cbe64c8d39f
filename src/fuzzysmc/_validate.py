"""Small validators shared by every layer (python-control's ``_ssmatrix`` habit)."""

from __future__ import annotations

import ast
import math

import numpy as np

from ._expr import convert, excerpt, parse, safe_power
from .errors import DimensionError, InputError

__all__ = ["as_matrix", "as_vector", "eval_number", "CONSTANTS", "FUNCTIONS"]

_NAMES = {"pi": math.pi, "e": math.e}
_FUNCS = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "exp": math.exp}
#: the named constants and the functions a number written as an expression may use
CONSTANTS = tuple(_NAMES)
FUNCTIONS = tuple(_FUNCS)


def _number(text: str, key: str, names: dict | None = None) -> float:
    """Evaluate an arithmetic string with the safe grammar of :mod:`fuzzysmc._expr`
    (``names``: extra named values, e.g. the parameters of a sweep)."""
    tree = parse(text, key)

    def fail(why):
        return InputError(f"{why} in {excerpt(text)!r}", name=key)

    def leaf(node):
        if isinstance(node, ast.Constant):
            return float(node.value)
        if names and node.id in names:
            return float(names[node.id])
        if node.id in _NAMES:
            return _NAMES[node.id]
        raise InputError(f"expected a number or an arithmetic expression such as 'pi/3', got "
                          f"{excerpt(text)!r} (unknown name {excerpt(node.id, 32)!r})", name=key)

    def mul(factors, inverted):
        value = 1.0
        for f, inv in zip(factors, inverted, strict=True):
            if inv and f == 0:
                raise fail("division by zero")
            value = value / f if inv else value * f
        return value

    def call(name, arg):
        try:
            return _FUNCS[name](arg)
        except (ValueError, OverflowError):
            raise fail(f"{name} out of its domain") from None

    return convert(tree, text=text, key=key, leaf=leaf,
                   add=lambda terms, signs: math.fsum(s * t for s, t in zip(signs, terms,
                                                                             strict=True)),
                   mul=mul, neg=lambda v: -v,
                   power=lambda b, e: safe_power(b, e, text=text, key=key), call=call,
                   funcs=tuple(_FUNCS))


def eval_number(value: object, *, key: str = "value", names: dict | None = None) -> float:
    """Turn a config value into a finite float.

    Accepts numbers and arithmetic strings such as ``"pi/3"`` or ``"-7*pi/24"``
    (numbers, ``pi``, ``e``, ``+ - * / **``, ``sqrt sin cos exp``); nothing is
    passed to :func:`eval`.

    Raises
    ------
    InputError
        When the value is not a number, not a valid expression, or not finite.
    """
    if isinstance(value, bool):
        raise InputError(f"expected a number, got {value!r}", name=key)
    if isinstance(value, int | float):
        try:
            result = float(value)
        except OverflowError:  # an integer beyond the range of a float
            raise InputError("expected a finite number, got an integer of "
                              f"about {int(value.bit_length() * 0.30103) + 1} digits",
                              name=key) from None
    elif isinstance(value, str):
        result = _number(value, key, names)
    else:
        raise InputError(f"expected a number, got {type(value).__name__} {value!r}", name=key)
    if not math.isfinite(result):
        raise InputError(f"expected a finite number, got {excerpt(repr(value))}", name=key)
    return result


def as_vector(value: object, *, key: str = "vector", length: int | None = None,
              names: dict | None = None) -> np.ndarray:
    """Turn a config list into a finite 1-D float array of optional fixed ``length``."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise InputError(f"expected a list of numbers, got {type(value).__name__}", name=key)
    out = np.array([eval_number(v, key=f"{key}[{i}]", names=names) for i, v in enumerate(value)],
                   dtype=float)
    if length is not None and out.shape != (length,):
        raise DimensionError(f"expected {length} entries, got {out.shape[0]}", name=key)
    return out


def as_matrix(
    value: object, *, key: str = "matrix", rows: int | None = None, cols: int | None = None,
    names: dict | None = None,
) -> np.ndarray:
    """Turn a nested list (or array) into a finite 2-D float matrix of the expected shape.

    Raises
    ------
    InputError
        When an entry is not numeric or not finite, or the shape is wrong; the
        message names ``key``, the expected and the actual shape.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or not value:
        raise InputError("expected a non-empty list of rows", name=key)
    rows_out = []
    for i, row in enumerate(value):
        if not isinstance(row, list | tuple):
            raise InputError(f"expected row {i} to be a list of numbers", name=key)
        rows_out.append([eval_number(v, key=f"{key}[{i}][{j}]", names=names)
                         for j, v in enumerate(row)])
    widths = {len(r) for r in rows_out}
    if len(widths) != 1:
        raise DimensionError(f"rows have different lengths {sorted(widths)}", name=key)
    mat = np.array(rows_out, dtype=float)
    exp_r = rows if rows is not None else mat.shape[0]
    exp_c = cols if cols is not None else mat.shape[1]
    if mat.shape != (exp_r, exp_c):
        raise DimensionError(f"expected shape ({exp_r}, {exp_c}), got {mat.shape}", name=key)
    return mat
