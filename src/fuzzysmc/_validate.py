"""Small validators shared by every layer (python-control's ``_ssmatrix`` habit)."""

from __future__ import annotations

import ast
import math
import operator

import numpy as np

from .errors import ConfigError

__all__ = ["as_matrix", "as_vector", "eval_number"]

_BINOPS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
}
_UNOPS = {ast.UAdd: operator.pos, ast.USub: operator.neg}
_NAMES = {"pi": math.pi, "e": math.e}
_FUNCS = {"sqrt": math.sqrt, "sin": math.sin, "cos": math.cos, "exp": math.exp}


def _eval_node(node: ast.AST) -> float:
    if isinstance(node, ast.Expression):
        return _eval_node(node.body)
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if isinstance(node, ast.Name) and node.id in _NAMES:
        return _NAMES[node.id]
    if isinstance(node, ast.BinOp) and type(node.op) in _BINOPS:
        return _BINOPS[type(node.op)](_eval_node(node.left), _eval_node(node.right))
    if isinstance(node, ast.UnaryOp) and type(node.op) in _UNOPS:
        return _UNOPS[type(node.op)](_eval_node(node.operand))
    if (
        isinstance(node, ast.Call)
        and isinstance(node.func, ast.Name)
        and node.func.id in _FUNCS
        and len(node.args) == 1
        and not node.keywords
    ):
        return _FUNCS[node.func.id](_eval_node(node.args[0]))
    raise ValueError("unsupported expression")


def eval_number(value: object, *, key: str = "value") -> float:
    """Turn a config value into a finite float.

    Accepts numbers and arithmetic strings such as ``"pi/3"`` or ``"-7*pi/24"``
    (numbers, ``pi``, ``e``, ``+ - * / **``, ``sqrt sin cos exp``); nothing is
    passed to :func:`eval`.

    Raises
    ------
    ConfigError
        When the value is not a number, not a valid expression, or not finite.
    """
    if isinstance(value, bool):
        raise ConfigError(f"expected a number, got {value!r}", key=key)
    if isinstance(value, int | float):
        result = float(value)
    elif isinstance(value, str):
        try:
            result = float(_eval_node(ast.parse(value.strip(), mode="eval")))
        except (SyntaxError, ValueError, ZeroDivisionError, OverflowError, TypeError):
            raise ConfigError(
                f"expected a number or an arithmetic expression such as 'pi/3', got {value!r}",
                key=key,
            ) from None
    else:
        raise ConfigError(f"expected a number, got {type(value).__name__} {value!r}", key=key)
    if not math.isfinite(result):
        raise ConfigError(f"expected a finite number, got {value!r}", key=key)
    return result


def as_vector(value: object, *, key: str = "vector", length: int | None = None) -> np.ndarray:
    """Turn a config list into a finite 1-D float array of optional fixed ``length``."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple):
        raise ConfigError(f"expected a list of numbers, got {type(value).__name__}", key=key)
    out = np.array([eval_number(v, key=f"{key}[{i}]") for i, v in enumerate(value)], dtype=float)
    if length is not None and out.shape != (length,):
        raise ConfigError(f"expected {length} entries, got {out.shape[0]}", key=key)
    return out


def as_matrix(
    value: object, *, key: str = "matrix", rows: int | None = None, cols: int | None = None
) -> np.ndarray:
    """Turn a nested list (or array) into a finite 2-D float matrix of the expected shape.

    Raises
    ------
    ConfigError
        When an entry is not numeric or not finite, or the shape is wrong; the
        message names ``key``, the expected and the actual shape.
    """
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if not isinstance(value, list | tuple) or not value:
        raise ConfigError("expected a non-empty list of rows", key=key)
    rows_out = []
    for i, row in enumerate(value):
        if not isinstance(row, list | tuple):
            raise ConfigError(f"expected row {i} to be a list of numbers", key=key)
        rows_out.append([eval_number(v, key=f"{key}[{i}][{j}]") for j, v in enumerate(row)])
    widths = {len(r) for r in rows_out}
    if len(widths) != 1:
        raise ConfigError(f"rows have different lengths {sorted(widths)}", key=key)
    mat = np.array(rows_out, dtype=float)
    exp_r = rows if rows is not None else mat.shape[0]
    exp_c = cols if cols is not None else mat.shape[1]
    if mat.shape != (exp_r, exp_c):
        raise ConfigError(f"expected shape ({exp_r}, {exp_c}), got {mat.shape}", key=key)
    return mat
