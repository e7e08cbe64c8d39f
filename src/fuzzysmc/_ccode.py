"""sympy expressions to C99, with every user symbol mapped to a generated access path.

User names (states, inputs, parameters) never reach the C source: each symbol is replaced by
``x[k]``, ``u[k]``, ``d[k]``, ``p[k]`` or ``t`` before printing, so any name a config may hold
(``out``, ``d__0``, ``math``, a C keyword...) is safe. Small integer powers are printed as
products (x*x rather than pow(x, 2)), as the engine's NumPy reference computes them. Constants
(pi, E, EulerGamma ...) are printed as 17-digit literals.

The generated units are described, not concatenated by hand: a :class:`CStruct` declares a
struct once (its C typedef, the cffi declaration and the Python filling, which checks that
every field is set, come from it); the fixed parts are real C files shipped in
``fuzzysmc/csrc`` (:func:`fixed_c`), written against ``fz_real``, the unit's precision
(``fz_base.h``), with literals ``FZ_R(0.5)`` (:func:`real_literal`).
"""

from __future__ import annotations

import enum
import functools
from dataclasses import dataclass

__all__ = ["c_lines", "c_expr", "CType", "CField", "CStruct", "FilledStruct", "fixed_c",
           "real_literal"]


#: the <math.h> functions the printer may call and their unit-precision names (fz_base.h)
UNIT_FUNCTIONS = ("sin", "cos", "tan", "asin", "acos", "atan", "atan2", "sinh", "cosh", "tanh",
                  "asinh", "acosh", "atanh", "exp", "expm1", "log", "log1p", "log2", "log10",
                  "sqrt", "cbrt", "pow", "hypot", "fabs")


def _printer(unit: bool = False):
    """The C99 printer; with ``unit``, for a generated unit of either precision: literals
    ``FZ_R(...)``, maths ``fz_sin``..., and every division ``fz_quot(n, d, &fz_pok)``, which
    never divides by zero and clears the caller's ``fz_pok`` there (fz_base.h)."""
    import sympy as sp
    from sympy.printing.c import C99CodePrinter

    class _Printer(C99CodePrinter):
        def _quot(self, num: str, den: str) -> str:
            return f"fz_quot({num}, {den}, &fz_pok)" if unit else f"({num}/{den})"

        def _print_Pow(self, expr):
            exp = expr.exp
            if exp.is_Integer and 2 <= abs(int(exp)) <= 4:
                base = f"({self._print(expr.base)})"
                prod = "(" + "*".join([base] * abs(int(exp))) + ")"
                return prod if int(exp) > 0 else self._quot(self._print(sp.Float(1.0)), prod)
            if exp.is_Integer and int(exp) == -1:
                return self._quot(self._print(sp.Float(1.0)), f"({self._print(expr.base)})")
            if unit and exp == sp.Rational(1, 2):
                return f"fz_sqrt({self._print(expr.base)})"
            if unit:
                return f"fz_pow({self._print(expr.base)}, {self._print(exp)})"
            return super()._print_Pow(expr)

        def _print_Mul(self, expr):
            if not unit:
                return super()._print_Mul(expr)
            num, den = [], []
            for f in expr.as_ordered_factors():
                if f.is_Pow and f.exp.is_Rational and f.exp.is_negative:
                    den.append(sp.Pow(f.base, -f.exp))
                else:
                    num.append(f)
            if not den:
                return super()._print_Mul(expr)
            return self._quot(self._print(sp.Mul(*num, evaluate=False)),
                              self._print(sp.Mul(*den, evaluate=False)))

        def _print_Float(self, expr):
            text = super()._print_Float(expr)
            return f"FZ_R({text})" if unit else text

        def _print_Rational(self, expr):
            if not unit:
                return super()._print_Rational(expr)
            return f"(FZ_R({int(expr.p)}.0)/FZ_R({int(expr.q)}.0))"  # a nonzero constant

        def _print_NumberSymbol(self, expr):
            return self._print_Float(sp.Float(expr.evalf(17), 17)) if unit else \
                super()._print_NumberSymbol(expr)

    # constants as 17-digit literals: math.h's M_PI, M_E, M_SQRT2 ... are not C99 (undefined
    # under -std=c99 on glibc) and would stay double in a float build
    settings = {"strict": False, "math_macros": {}, "inline": True}
    if unit:
        settings["user_functions"] = {"Abs": "fz_fabs", **{f: f"fz_{f}" for f in UNIT_FUNCTIONS
                                                          if f != "fabs"}}
    return _Printer(settings=settings)


def c_expr(expr, mapping: dict, *, unit: bool = False) -> str:
    """One sympy expression as C99, with ``mapping`` {symbol: "x[0]", ...} applied first.

    ``unit``: for a generated unit of either precision (:func:`_printer`): its divisions clear
    ``fz_pok``, which the unit declares where it uses the expression."""
    import sympy as sp

    repl = {s: sp.Symbol(name, real=True) for s, name in mapping.items()}
    return _printer(unit).doprint(sp.sympify(expr).xreplace(repl))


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


# -- typed descriptions of generated C ---------------------------------------------------------

class CType(enum.Enum):
    """The C type of one struct field (``fz_real`` is the unit's precision, fz_base.h)."""

    REAL = "fz_real"
    REALS = "const fz_real *"  # an array the C reads
    REALS_OUT = "fz_real *"  # an array the C writes
    LONG = "long"
    INT = "int"

    @property
    def pointer(self) -> bool:
        """True for the array fields."""
        return self.value.endswith("*")


@dataclass(frozen=True)
class CField:
    """One field of a generated struct: its name, C type and meaning (the C comment).

    ``ctype`` is a :class:`CType`, or the name of another generated type (a nested struct,
    an exported ``<prefix>_real``); ``count`` > 0 makes the field an array of that length.
    """

    name: str
    ctype: CType | str
    doc: str
    count: int = 0

    def declaration(self) -> str:
        """``type name;`` or ``type name[count];``."""
        ctype = self.ctype.value if isinstance(self.ctype, CType) else self.ctype
        sep = "" if ctype.endswith("*") else " "
        return f"{ctype}{sep}{self.name}{f'[{self.count}]' if self.count else ''};"


@dataclass(frozen=True)
class CStruct:
    """A struct of generated C, declared once: the C typedef, the cffi declaration and the
    Python code that fills it (with a check that every field is set) all come from it.

    Attributes
    ----------
    name : str
        The C type name (``fz_in``).
    fields : tuple of CField
    """

    name: str
    fields: tuple[CField, ...]

    @functools.cached_property
    def names(self) -> tuple[str, ...]:
        """The field names, in order."""
        return tuple(f.name for f in self.fields)

    @functools.cached_property
    def _fill_plan(self) -> tuple[tuple[str, str], ...]:
        """(name, "array" | "real" | "int") of each field, for :meth:`fill` (once per
        struct: a campaign fills two structs per run)."""
        plan = []
        for f in self.fields:
            if not isinstance(f.ctype, CType) or f.count:
                plan.append((f.name, "unfillable"))
            else:
                plan.append((f.name, "array" if f.ctype.pointer else
                             "real" if f.ctype is CType.REAL else "int"))
        return tuple(plan)

    def typedef(self) -> str:
        """``typedef struct { ... } name;`` with each field's meaning as a comment."""
        body = "\n".join(f"    {f.declaration()}  /* {f.doc} */" for f in self.fields)
        return f"typedef struct {{\n{body}\n}} {self.name};\n"

    def subset(self, names, *, name: str | None = None) -> CStruct:
        """The struct of the fields ``names`` (in this struct's order)."""
        unknown = set(names) - set(self.names)
        if unknown:
            raise KeyError(f"{self.name} has no field {sorted(unknown)[0]!r}")
        return CStruct(name or self.name, tuple(f for f in self.fields if f.name in names))

    def _check_keys(self, values) -> None:
        missing = [n for n in self.names if n not in values]
        extra = sorted(set(values) - set(self.names))
        if missing or extra:
            raise KeyError(f"{self.name}: " + "; ".join(
                part for part in (f"fields not set: {', '.join(missing)}" if missing else "",
                                  f"not fields: {', '.join(extra)}" if extra else "") if part))

    def fill(self, ffi, values) -> FilledStruct:
        """A new cffi ``name *`` with every field set from ``values`` {field: value}.

        Array fields take float64 arrays (a C-contiguous copy is made when needed; the arrays
        stay alive with the returned object); scalar fields numbers.

        Raises
        ------
        KeyError
            When a field is not in ``values`` or ``values`` names something else: a field
            never written is the defect this check exists for.
        """
        import numpy as np

        self._check_keys(values)
        cdata = ffi.new(f"{self.name} *")
        doubles = ffi.typeof("double[]")
        keep = []
        for name, kind in self._fill_plan:
            v = values[name]
            if kind == "array":
                arr = np.ascontiguousarray(v, dtype=np.float64)
                if arr.size == 0:
                    arr = np.zeros(1)
                keep.append(arr)
                setattr(cdata, name, ffi.from_buffer(doubles, arr))
            elif kind == "real":
                setattr(cdata, name, float(v))
            elif kind == "int":
                setattr(cdata, name, int(v))
            else:
                raise TypeError(f"{self.name}.{name}: only scalar and pointer fields are "
                                "filled from Python")
        return FilledStruct(cdata, tuple(keep))

    def initializer(self, values) -> str:
        """C of a brace initializer ``{v1, v2, ...}`` in field order from ``values``
        {field: C expression}; every field must be given (KeyError otherwise)."""
        self._check_keys(values)
        return "{" + ", ".join(str(values[n]) for n in self.names) + "}"


@dataclass(frozen=True)
class FilledStruct:
    """A filled cffi struct and the arrays its pointers point into (kept alive with it)."""

    cdata: object
    arrays: tuple


@functools.cache
def fixed_c(name: str) -> str:
    """The text of the fixed C file ``name`` shipped in ``fuzzysmc/csrc`` (package data, read
    once per process)."""
    from importlib.resources import files

    return files("fuzzysmc").joinpath("csrc", name).read_text(encoding="utf-8")


def real_literal(value: float) -> str:
    """``value`` as a literal of the unit's precision: ``FZ_R(0.5)`` (17 significant digits,
    exact in double), ``HUGE_VAL``-based for infinities."""
    import math

    v = float(value)
    if math.isnan(v):
        raise ValueError("a NaN has no C literal")
    if math.isinf(v):
        return "((fz_real)HUGE_VAL)" if v > 0 else "((fz_real)-HUGE_VAL)"
    text = repr(v)
    if "e" not in text and "." not in text:  # inf/nan excluded: an integral value, e.g. 2.0
        text += ".0"
    return f"FZ_R({text})"
