"""sympy expressions to C99, with every user symbol mapped to a generated access path.

User names (states, inputs, parameters) never reach the C source: each symbol is replaced by
``x[k]``, ``u[k]``, ``d[k]``, ``p[k]`` or ``t`` before printing, so any name a config may hold
(``out``, ``d__0``, ``math``, a C keyword...) is safe. Small integer powers are printed as
products (x*x rather than pow(x, 2)), as the engine's NumPy reference computes them. Constants
(pi, E, EulerGamma ...) are printed as 17-digit literals.
"""

from __future__ import annotations

__all__ = ["c_lines", "c_expr"]


def _printer():
    from sympy.printing.c import C99CodePrinter

    class _Printer(C99CodePrinter):
        def _print_Pow(self, expr):
            exp = expr.exp
            if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
                base = f"({self._print(expr.base)})"
                prod = "(" + "*".join([base] * abs(int(exp))) + ")"
                return prod if int(exp) > 0 else f"(1.0/{prod})"
            if exp.is_Integer and int(exp) == -1:
                return f"(1.0/({self._print(expr.base)}))"
            return super()._print_Pow(expr)

    # constants as 17-digit literals: math.h's M_PI, M_E, M_SQRT2 ... are not C99 (undefined
    # under -std=c99 on glibc) and would stay double in a float build
    return _Printer(settings={"strict": False, "math_macros": {}, "inline": True})


def c_expr(expr, mapping: dict) -> str:
    """One sympy expression as C99, with ``mapping`` {symbol: "x[0]", ...} applied first."""
    import sympy as sp

    repl = {s: sp.Symbol(name, real=True) for s, name in mapping.items()}
    return _printer().doprint(sp.sympify(expr).xreplace(repl))


def c_lines(targets: list[str], exprs: list, mapping: dict, *, indent: str = "    ",
            temp_prefix: str = "fz_t") -> list[str]:
    """C statements ``double tmp = ...;`` (common subexpressions) then ``target = expr;``.

    Parameters
    ----------
    targets : list of str
        Left-hand sides, e.g. ``["out[0]", "out[1]"]``.
    exprs : list of sympy expressions
    mapping : dict of sympy.Symbol -> str
        The access path of every free symbol.
    """
    import sympy as sp

    repl = {s: sp.Symbol(name, real=True) for s, name in mapping.items()}
    exprs = [sp.sympify(e).xreplace(repl) for e in exprs]
    temps, reduced = sp.cse(exprs, symbols=sp.numbered_symbols(temp_prefix))
    pr = _printer()
    out = [f"{indent}const double {sym} = {pr.doprint(e)};" for sym, e in temps]
    out += [f"{indent}{tgt} = {pr.doprint(e)};" for tgt, e in zip(targets, reduced, strict=True)]
    return out
