"""The safe expression grammar of configs: parsed with :mod:`ast`, checked, converted without
recursion.

Accepted: numbers, names (declared by the caller), ``+ - * / **``, unary ``+ -`` and calls of
the functions the caller lists. Nothing is passed to :func:`eval`. Explicit limits, each a
:class:`~fuzzysmc.errors.InputError` naming the key with a short excerpt:

* :data:`MAX_LENGTH` characters;
* :data:`MAX_DEPTH` levels of nesting (parentheses, calls, unary signs and powers; a chain of
  ``+``/``-`` or of ``*``/``/`` counts as one level, so a sum of thousands of terms is fine);
* integer literals of at most :data:`MAX_DIGITS` digits; finite float literals;
* a power of constants is computed only when its result stays within the range of a float
  (``9**9**9`` is refused at once instead of computed); an integer power of an expression is
  limited to ``|k| <=`` :data:`MAX_POWER` (symbolic expansion of (x + 1)**100000 would not end).

Conversion walks the tree with an explicit stack, so no input reaches Python's recursion limit.
"""

from __future__ import annotations

import ast
import math
import warnings
from collections.abc import Callable

from .errors import InputError, one_line

__all__ = ["MAX_LENGTH", "MAX_DEPTH", "MAX_DIGITS", "MAX_POWER", "parse", "convert",
           "excerpt", "safe_power"]

MAX_LENGTH = 20_000
MAX_DEPTH = 64
MAX_DIGITS = 300
MAX_POWER = 64

_ADD = (ast.Add, ast.Sub)
_MUL = (ast.Mult, ast.Div)


def excerpt(text: str, width: int = 48) -> str:
    """``text`` shortened to ``width`` characters for an error line."""
    return one_line(text, width)


def _chain_class(node) -> tuple | None:
    if isinstance(node, ast.BinOp):
        if isinstance(node.op, _ADD):
            return _ADD
        if isinstance(node.op, _MUL):
            return _MUL
    return None


def _children(node) -> list:
    if isinstance(node, ast.BinOp):
        return [node.left, node.right]
    if isinstance(node, ast.UnaryOp):
        return [node.operand]
    if isinstance(node, ast.Call):
        return list(node.args)
    return []


def _depth(tree: ast.AST) -> int:
    """Nesting depth with same-class chains (+ -, * /) counted as one level (no recursion)."""
    worst = 0
    stack = [(tree.body if isinstance(tree, ast.Expression) else tree, 1)]
    while stack:
        node, d = stack.pop()
        worst = max(worst, d)
        if worst > MAX_DEPTH:
            return worst
        cls = _chain_class(node)
        for child in _children(node):
            same = cls is not None and _chain_class(child) is cls
            stack.append((child, d if same else d + 1))
    return worst


def parse(text, key: str) -> ast.Expression:
    """Parse ``text`` as one expression and enforce the limits of the module docstring."""
    if isinstance(text, bool) or not isinstance(text, str | int | float):
        raise InputError(f"expected an expression string, got {type(text).__name__}", name=key)
    text = str(text).strip()
    if len(text) > MAX_LENGTH:
        raise InputError(f"expression of {len(text)} characters ({excerpt(text)!r}); the limit "
                          f"is {MAX_LENGTH}", name=key)
    try:
        with warnings.catch_warnings():  # e.g. "invalid decimal literal": the error says it
            warnings.simplefilter("ignore")
            tree = ast.parse(text, mode="eval")
    except SyntaxError as exc:
        raise InputError(f"syntax error in {excerpt(text)!r} ({exc.msg})", name=key) from None
    except (ValueError, RecursionError, MemoryError) as exc:  # digit limit, deep nesting
        why = "too deeply nested" if not isinstance(exc, ValueError) else str(exc).split(";")[0]
        raise InputError(f"cannot parse {excerpt(text)!r} ({why})", name=key) from None
    if _depth(tree) > MAX_DEPTH:
        raise InputError(f"{excerpt(text)!r} is nested more than {MAX_DEPTH} levels deep",
                          name=key)
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and isinstance(node.value, int) \
                and not isinstance(node.value, bool) and abs(node.value) >= 10**MAX_DIGITS:
            raise InputError(f"integer literal of more than {MAX_DIGITS} digits in "
                              f"{excerpt(text)!r}", name=key)
        if isinstance(node, ast.Constant) and isinstance(node.value, float) \
                and not math.isfinite(node.value):
            raise InputError(f"number out of range in {excerpt(text)!r}", name=key)
    return tree


def safe_power(base: float, exponent: float, *, text: str, key: str) -> float:
    """``base ** exponent`` for numbers, refused (not computed) when it would overflow."""
    if base == 0 or exponent == 0 or abs(base) == 1:
        pass
    elif math.log10(abs(base)) * exponent > 308:
        raise InputError(f"the constant power in {excerpt(text)!r} is too large (more than "
                          "1e308)", name=key)
    try:
        value = float(base) ** float(exponent)
    except (OverflowError, ZeroDivisionError):
        raise InputError(f"the constant power in {excerpt(text)!r} is out of range", name=key) from None
    if isinstance(value, complex) or not math.isfinite(value):
        raise InputError(f"the constant power in {excerpt(text)!r} is not a finite real number",
                          name=key)
    return value


def convert(tree: ast.Expression, *, text: str, key: str, leaf: Callable, add: Callable,
            mul: Callable, neg: Callable, power: Callable, call: Callable, funcs) -> object:
    """Convert a parsed tree bottom-up with an explicit stack (no recursion).

    Parameters
    ----------
    leaf : callable
        ``leaf(node)`` for a Constant or a Name.
    add : callable
        ``add(terms, signs)``: sum of ``terms`` with signs +1/-1 (a whole + - chain at once).
    mul : callable
        ``mul(factors, inverted)``: product, with ``inverted[k]`` for the divisors.
    neg, power : callable
        ``neg(v)``, ``power(base, exponent)``.
    call : callable
        ``call(name, argument)`` for a whitelisted function of ``funcs``.
    """

    def unsupported():
        return InputError(f"unsupported syntax in {excerpt(text)!r}: use numbers, declared "
                           f"names, + - * / ** and {', '.join(funcs)}", name=key)

    def chain(node):
        """Operands of the + - (or * /) chain rooted at ``node`` and their signs/inversions."""
        cls = _chain_class(node)
        operands, flags = [], []
        todo = [(node, False)]
        while todo:
            cur, flag = todo.pop()
            if _chain_class(cur) is cls:
                flip = isinstance(cur.op, ast.Sub | ast.Div)
                todo.append((cur.right, flag != flip))
                todo.append((cur.left, flag))
            else:
                operands.append(cur)
                flags.append(flag)
        return operands, flags

    out: list = []
    stack: list = [(tree.body, None)]
    while stack:
        node, plan = stack.pop()
        if plan is None:
            cls = _chain_class(node)
            if cls is not None:
                operands, flags = chain(node)
                stack.append((node, ("chain", cls, flags)))
                stack.extend((op, None) for op in reversed(operands))
            elif isinstance(node, ast.BinOp) and isinstance(node.op, ast.Pow):
                stack.append((node, ("pow",)))
                stack.extend([(node.right, None), (node.left, None)])
            elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
                stack.append((node, ("neg" if isinstance(node.op, ast.USub) else "pos",)))
                stack.append((node.operand, None))
            elif isinstance(node, ast.Call):
                if not (isinstance(node.func, ast.Name) and node.func.id in funcs
                        and len(node.args) == 1 and not node.keywords):
                    raise unsupported()
                stack.append((node, ("call", node.func.id)))
                stack.append((node.args[0], None))
            elif isinstance(node, ast.Constant | ast.Name):
                if isinstance(node, ast.Constant) and (isinstance(node.value, bool) or not
                                                       isinstance(node.value, int | float)):
                    raise unsupported()
                out.append(leaf(node))
            else:
                raise unsupported()
            continue
        kind = plan[0]
        if kind == "chain":
            _, cls, flags = plan
            vals = out[len(out) - len(flags):]
            del out[len(out) - len(flags):]
            if cls is _ADD:
                out.append(add(vals, [-1 if f else 1 for f in flags]))
            else:
                out.append(mul(vals, flags))
        elif kind == "pow":
            e = out.pop()
            b = out.pop()
            out.append(power(b, e))
        elif kind == "neg":
            out.append(neg(out.pop()))
        elif kind == "call":
            out.append(call(plan[1], out.pop()))
        # "pos": the value stays
    return out[0]
