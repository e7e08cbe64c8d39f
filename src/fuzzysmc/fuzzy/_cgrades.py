"""C emitter of the normalised grades h_i and dh_i/dz_j of a T-S model (eq. (2)).

One function per model, ``static inline int NAME(const fz_real *x, const fz_real *par,
fz_real *h, fz_real *dh)``: the distinct membership functions of the model's :class:`GradeTable` are
evaluated once each through their registry C form (:data:`fuzzysmc.fuzzy._membership.MEMBERSHIP_KINDS`),
multiplied per rule (product t-norm), normalised; returns 0 where every weight is zero (or
their sum is not a number), and never divides by zero (the sum is tested first). The
parameters are read from ``par`` (U x 4, row-major) at run time, so one compiled function
serves every parameter set of the structure. Used by the closed-loop engine, the T-S plant and the
exported controllers.
"""

from __future__ import annotations

from ._membership import MEMBERSHIP_KINDS, N_PARAMS
from ._model import GradeTable, TSModel

__all__ = ["grades_c", "premise_sources"]


def premise_sources(model: TSModel) -> tuple[str, ...]:
    """The C expression of each premise variable z_j (``x[k]``, or the premise map's code)."""
    if model.premise_map is not None:
        return tuple(f"({c})" for c in model.premise_map.code)
    return tuple(f"x[{k}]" for k in model.premises)


def grades_c(name: str, table: GradeTable, premises: tuple[str, ...], r: int) -> str:
    """Source of the grade function ``name`` (see the module docstring).

    Parameters
    ----------
    table : GradeTable
    premises : tuple of str, length p
        C expression of each premise variable in ``x[...]``.
    r : int
        Number of rules.
    """
    p = len(premises)
    lines = [f"static inline int {name}(const fz_real *restrict x, const fz_real *restrict par, "
             "fz_real *restrict h, fz_real *restrict dh)", "{"]
    divides = any("&fz_pok" in src for src in premises)
    if divides:  # a premise's division by zero makes the grades undefined (fz_quot)
        lines.append("    int fz_pok = 1;")
    for j, src in enumerate(premises):
        lines.append(f"    const fz_real z{j} = {src};")
    for q, kind in enumerate(table.kinds):
        lines += [f"    fz_real g{q}, gd{q};",
                  f"    {{ const fz_real *p = par + {N_PARAMS * q}; "
                  f"const fz_real z = z{table.premise[q]};",
                  "      fz_real g, dg;",
                  "      " + MEMBERSHIP_KINDS[kind].c_code.replace("\n", "\n      "),
                  f"      g{q} = g; gd{q} = dg; }}"]
    for i in range(r):
        facs = []
        for j in range(p):
            q = int(table.uidx[i, j])
            neg = bool(table.uneg[i, j])
            lines.append(f"    const fz_real f{i}_{j} = {'FZ_R(1.0) - ' if neg else ''}g{q};")
            lines.append(f"    const fz_real fd{i}_{j} = {'-' if neg else ''}gd{q};")
            facs.append(f"f{i}_{j}")
        lines.append(f"    const fz_real w{i} = {' * '.join(facs) if facs else 'FZ_R(1.0)'};")
        for j in range(p):
            others = "".join(f" * f{i}_{k}" for k in range(p) if k != j)
            lines.append(f"    const fz_real dw{i}_{j} = fd{i}_{j}{others};")
    lines.append("    const fz_real tot = " + " + ".join(f"w{i}" for i in range(r)) + ";")
    # the sum is tested before it divides: all weights zero (outside the model's region) or
    # not a number gives 0, and the division is by 1 then (no trap on a zero divisor)
    lines.append("    const int ok = tot > FZ_R(0.0);")
    lines.append("    const fz_real inv = FZ_R(1.0) / FZ_DIVISOR(ok, tot);")
    for i in range(r):
        lines.append(f"    h[{i}] = w{i} * inv;")
    for j in range(p):
        lines.append(f"    const fz_real dt{j} = " + " + ".join(f"dw{i}_{j}" for i in range(r)) + ";")
        for i in range(r):
            lines.append(f"    dh[{i * p + j}] = (dw{i}_{j} - h[{i}] * dt{j}) * inv;")
    if p == 0:
        lines.append("    dh[0] = FZ_R(0.0);  /* no premises: no rates (dh has one slot) */")
    lines += [f"    return {'ok && fz_pok' if divides else 'ok'};", "}", ""]
    return "\n".join(lines)
