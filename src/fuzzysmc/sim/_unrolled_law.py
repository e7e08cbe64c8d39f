"""Law (21) with adaptive laws (22) written out as straight-line C for small structures.

For the small systems of this field a law with loops over n, m, r keeps its intermediates in
memory and costs several times its arithmetic; written out entry by entry (sizes known at
generation time) every intermediate lives in a register. This module emits that form for
m <= 2 and n^2 r <= 600; :mod:`fuzzysmc.sim._cgen` uses the looping form of the same law
above that. Both read the same ``fz_in`` data and are checked against the NumPy reference.

When it costs fewer multiply-adds than blending A(h), B(h) first (small r, as in the paper),
the law works from rule-pair products (:func:`law_products`): with Y_i = B_i^T W,
C x = M^-1 sum_i h_i Y_i x, C A(h) x = M^-1 sum_ij h_i h_j Y_i A_j x,
C B(h) = M^-1 sum_ij h_i h_j Y_i B_j and M(h) = sum_ij h_i h_j B_i^T G B_j.
"""

from __future__ import annotations

import re

import numpy as np

__all__ = ["can_unroll", "uses_products", "law_products", "unrolled_law_c",
           "unrolled_fields", "UNROLLED_ARRAYS"]

#: the arrays of ``fz_in`` a written-out law may read
UNROLLED_ARRAYS = ("A", "B", "G", "W", "Z", "PC")


def can_unroll(n: int, m: int, r: int, p: int) -> bool:
    """Whether the law is written out (small structures)."""
    return m <= 2 and n * n * r <= 600 and r * p <= 64


def uses_products(n: int, m: int, r: int, controller: str, cdot: str) -> bool:
    """Whether the written-out law works from the rule-pair products of :func:`law_products`.

    It does when that costs fewer multiply-adds than blending A(h), B(h) first (r = 2, n = 4,
    m = 1: 44 instead of 84). The robust C'x bound needs C(h) itself and keeps the blended form.
    """
    if controller != "smc" or cdot == "robust" or not can_unroll(n, m, r, 1):
        return False
    pairs = r * m * n + r * r * m * n + 2 * r * r * m * m
    blended = r * n * n + r * n * m + 2 * n * n * m + 2 * n * m * m + n * m
    return pairs <= blended


def law_products(A: np.ndarray, B: np.ndarray, G: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Rule-pair products of law (21), flattened: Y_i, Y_i A_j, Y_i B_j, B_i^T G B_j.

    Layout (row-major): Y (r, m, n), YA (r, r, m, n), YB (r, r, m, m), MP (r, r, m, m).

    Returns
    -------
    ndarray, shape (r m n + r^2 m n + 2 r^2 m^2,)
    """
    Y = np.einsum("ika,kb->iab", B, W)
    YA = np.einsum("iab,jbc->ijac", Y, A)
    YB = np.einsum("iab,jbc->ijac", Y, B)
    MP = np.einsum("ika,kl,jlc->ijac", B, G, B)
    return np.ascontiguousarray(np.concatenate([Y.ravel(), YA.ravel(), YB.ravel(), MP.ravel()]))


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "FZ_R(0.0)"


class _Lines:
    def __init__(self):
        self.lines: list[str] = []

    def __call__(self, line: str) -> None:
        self.lines.append("    " + line)


def _factor(e: _Lines, m: int, f: str) -> None:
    """Factor the m x m matrix of locals ``{f}00..`` once (m = 1, 2); singular sets
    st = FZ_LAW_UNDEFINED.

    2 x 2: LU with partial pivoting, the same operations as the looping form's fz_lu. The
    pivots' reciprocals are formed once: every solve multiplies (a division costs several
    multiplications, and the law solves up to n + 3 right-hand sides). A division is never
    done before its guard: a pivot that fails its test (zero, tiny or not a number) is
    replaced by 1 in the division (``FZ_DIVISOR``, fz_base.h; the status is then
    FZ_LAW_UNDEFINED and the results are not used), so an FPU that traps on a division by
    zero never traps here (the engine divides by the pivot itself: FZ_UNGUARDED_DIVISORS).
    """
    if m == 1:
        e(f"const int {f}ok = fz_fabs({f}00) > FZ_R(0.0);")
        e(f"if (!{f}ok) st = FZ_LAW_UNDEFINED;")
        e(f"const fz_real {f}inv = FZ_R(1.0) / FZ_DIVISOR({f}ok, {f}00);")  # one division
        return
    e(f"const fz_real {f}sc = fz_fmax(fz_fmax(fz_fabs({f}00), fz_fabs({f}01)), "
      f"fz_fmax(fz_fabs({f}10), fz_fabs({f}11)));")
    e(f"const int {f}sw = fz_fabs({f}10) > fz_fabs({f}00);")
    e(f"const fz_real {f}a00 = {f}sw ? {f}10 : {f}00, {f}a01 = {f}sw ? {f}11 : {f}01;")
    e(f"const fz_real {f}a10 = {f}sw ? {f}00 : {f}10, {f}a11 = {f}sw ? {f}01 : {f}11;")
    e(f"const int {f}ok0 = fz_fabs({f}a00) > FZ_R(1e-14) * {f}sc && {f}sc != FZ_R(0.0);")
    e(f"const fz_real {f}p0 = FZ_DIVISOR({f}ok0, {f}a00);")
    e(f"const fz_real {f}l = {f}a10 / {f}p0;")
    e(f"const fz_real {f}u11 = {f}a11 - {f}l * {f}a01;")
    e(f"const int {f}ok1 = fz_fabs({f}u11) > FZ_R(1e-14) * {f}sc;")
    e(f"if (!{f}ok0 || !{f}ok1) st = FZ_LAW_UNDEFINED;")
    e(f"const fz_real {f}i00 = FZ_R(1.0) / {f}p0, "
      f"{f}i11 = FZ_R(1.0) / FZ_DIVISOR({f}ok1, {f}u11);")


def _solve(e: _Lines, m: int, f: str, rhs: list[str], out: list[str]) -> None:
    """``const fz_real out = f^-1 rhs`` with the factors of :func:`_factor`."""
    if m == 1:
        e(f"const fz_real {out[0]} = ({rhs[0]}) * {f}inv;")
        return
    tag = out[0]
    e(f"const fz_real {tag}_r0 = {f}sw ? ({rhs[1]}) : ({rhs[0]});")
    e(f"const fz_real {tag}_r1 = ({f}sw ? ({rhs[0]}) : ({rhs[1]})) - {f}l * {tag}_r0;")
    e(f"const fz_real {out[1]} = {tag}_r1 * {f}i11;")
    e(f"const fz_real {out[0]} = ({tag}_r0 - {f}a01 * {out[1]}) * {f}i00;")


def _gain(e: _Lines, n: int, m: int) -> None:
    """||x||, ||S||, ||C B|| (spectral; closed form for m = 2) and phi-hat of (22)."""
    e(f"const fz_real xn = fz_sqrt({_sum([f'x[{a}] * x[{a}]' for a in range(n)])});")
    e(f"const fz_real Sn = fz_sqrt({_sum([f'S{a} * S{a}' for a in range(m)])});")
    if m == 1:
        e("const fz_real cbn = fz_fabs(CB00);")
    else:
        e("const fz_real cbn = FZ_R(0.5) * (fz_hypot(CB00 + CB11, CB10 - CB01)"
          " + fz_hypot(CB00 - CB11, CB01 + CB10));")
    e("fz_real phi = cbn * (rho[0] + rho[1] * xn) + FZ_D(epsilon);")


def _premise_rates(e: _Lines, n: int, r: int, p: int) -> None:
    """z' = Z x and h_i' = sum_j (dh_i/dz_j) z_j' (the C'x term of (24)-(25))."""
    for j in range(p):
        e(f"const fz_real zd{j} = {_sum([f'Z[{j * n + b}] * x[{b}]' for b in range(n)])};")
    for i in range(r):
        e(f"const fz_real hd{i} = {_sum([f'dh[{i * p + j}] * zd{j}' for j in range(p)])};")


def _switch_and_adapt(e: _Lines, m: int) -> None:
    """u = -(C B)^-1 (v + phi sw(S)) with saturation, and the adaptive laws (22); the
    switching function is the unit's ``FZ_SWITCH`` (:func:`fuzzysmc.sim._cgen.switch_c`)."""
    for a in range(m):
        e(f"v{a} += phi * FZ_SWITCH(S{a}, FZ_D(boundary_layer));")
    _factor(e, m, "CB")
    _solve(e, m, "CB", [f"v{a}" for a in range(m)], [f"zz{a}" for a in range(m)])
    e("*sat = 0;")
    for a in range(m):
        e(f"{{ fz_real ua = -zz{a}; if (ua > FZ_D(umax) || ua < -FZ_D(umax)) {{ *sat = 1; "
          f"ua = fz_fmin(fz_fmax(ua, -FZ_D(umax)), FZ_D(umax)); }} u[{a}] = ua; }}")
    e("if (Sn > FZ_D(deadzone)) { rhod[0] = FZ_D(gamma0) * Sn * cbn; "
      "rhod[1] = FZ_D(gamma1) * Sn * cbn * xn; }")
    e("else { rhod[0] = FZ_R(0.0); rhod[1] = FZ_R(0.0); }")
    e("for (int k = 0; k < 2; k++) { rhod[k] -= FZ_D(leakage) * rho[k]; "
      "if (rho[k] >= FZ_D(rho_max) && rhod[k] > FZ_R(0.0)) rhod[k] = FZ_R(0.0); }")
    e("return st;")


def _products(e: _Lines, n: int, m: int, r: int, p: int, cdot: str) -> None:
    """The law from the rule-pair products (module docstring); C'x exact or none."""
    oYA = r * m * n
    oYB = oYA + r * r * m * n
    oMP = oYB + r * r * m * m

    def pair_sum(name, base, cols, weights="hh"):
        for a in range(m):
            for c in range(cols):
                terms = [f"{weights}{i}_{j} * PC[{base + ((i * r + j) * m + a) * cols + c}]"
                         for i in range(r) for j in range(r)]
                e(f"const fz_real {name}{a}{c} = {_sum(terms)};")

    for i in range(r):
        for j in range(r):
            e(f"const fz_real hh{i}_{j} = h{i} * h{j};")
        for a in range(m):
            e(f"const fz_real yx{i}_{a} = "
              f"{_sum([f'PC[{(i * m + a) * n + b}] * x[{b}]' for b in range(n)])};")
    for a in range(m):
        e(f"const fz_real Yx{a} = {_sum([f'h{i} * yx{i}_{a}' for i in range(r)])};")
        terms = []
        for i in range(r):
            for j in range(r):
                row = oYA + ((i * r + j) * m + a) * n
                terms.append(f"hh{i}_{j} * ({_sum([f'PC[{row + b}] * x[{b}]' for b in range(n)])})")
        e(f"const fz_real YAx{a} = {_sum(terms)};")
    pair_sum("M", oMP, m)
    pair_sum("YB", oYB, m)
    _factor(e, m, "M")
    _solve(e, m, "M", [f"Yx{a}" for a in range(m)], [f"S{a}" for a in range(m)])
    _solve(e, m, "M", [f"YAx{a}" for a in range(m)], [f"v0{a}" for a in range(m)])
    for c in range(m):
        _solve(e, m, "M", [f"YB{a}{c}" for a in range(m)], [f"CB{a}{c}" for a in range(m)])
    for a in range(m):
        e(f"S[{a}] = S{a};")
        e(f"fz_real v{a} = v0{a};")
    _gain(e, n, m)
    if cdot == "exact":
        # C'x = M^-1 (B'^T W x - M' S), B' = sum h_i' B_i, M' = sum (h_i' h_j + h_i h_j') MP_ij
        _premise_rates(e, n, r, p)
        for i in range(r):
            for j in range(r):
                e(f"const fz_real hp{i}_{j} = hd{i} * h{j} + h{i} * hd{j};")
        pair_sum("dM", oMP, m, weights="hp")
        rhs = [_sum([f"hd{i} * yx{i}_{a}" for i in range(r)]) + " - ("
               + _sum([f"dM{a}{c} * S{c}" for c in range(m)]) + ")" for a in range(m)]
        _solve(e, m, "M", rhs, [f"q{a}" for a in range(m)])
        for a in range(m):
            e(f"v{a} += q{a};")


def _blended(e: _Lines, n: int, m: int, r: int, p: int, cdot: str) -> None:
    """The law from A(h), B(h) and C(h) (any C'x mode)."""
    hs = [f"h{i}" for i in range(r)]
    for a in range(n):
        for b in range(n):
            e(f"const fz_real Ah{a}_{b} = "
              f"{_sum([f'{hs[i]} * A[{(i * n + a) * n + b}]' for i in range(r)])};")
        for b in range(m):
            e(f"const fz_real Bh{a}_{b} = "
              f"{_sum([f'{hs[i]} * B[{(i * n + a) * m + b}]' for i in range(r)])};")
    for a in range(n):
        for b in range(m):
            e(f"const fz_real GB{a}_{b} = {_sum([f'G[{a * n + k}] * Bh{k}_{b}' for k in range(n)])};")
    for a in range(m):
        for b in range(m):
            e(f"const fz_real M{a}{b} = {_sum([f'Bh{k}_{a} * GB{k}_{b}' for k in range(n)])};")
    _factor(e, m, "M")
    for b in range(n):
        rhs = [_sum([f"Bh{k}_{a} * W[{k * n + b}]" for k in range(n)]) for a in range(m)]
        _solve(e, m, "M", rhs, [f"C{a}_{b}" for a in range(m)])
    for a in range(n):
        e(f"const fz_real Ax{a} = {_sum([f'Ah{a}_{b} * x[{b}]' for b in range(n)])};")
    for a in range(m):
        e(f"const fz_real S{a} = {_sum([f'C{a}_{b} * x[{b}]' for b in range(n)])};")
        e(f"S[{a}] = S{a};")
        e(f"fz_real v{a} = {_sum([f'C{a}_{b} * Ax{b}' for b in range(n)])};")
        for b in range(m):
            e(f"const fz_real CB{a}{b} = {_sum([f'C{a}_{k} * Bh{k}_{b}' for k in range(n)])};")
    _gain(e, n, m)
    if cdot != "none":
        _premise_rates(e, n, r, p)
    if cdot == "exact":
        for a in range(n):
            for b in range(m):
                e(f"const fz_real dB{a}_{b} = "
                  f"{_sum([f'hd{i} * B[{(i * n + a) * m + b}]' for i in range(r)])};")
        for a in range(m):
            for b in range(m):
                e(f"const fz_real dM{a}{b} = " + _sum(
                    [f"dB{k}_{a} * GB{k}_{b} + GB{k}_{a} * dB{k}_{b}" for k in range(n)]) + ";")
        for a in range(n):
            e(f"const fz_real Wx{a} = {_sum([f'W[{a * n + b}] * x[{b}]' for b in range(n)])};")
        rhs = [_sum([f"dB{k}_{a} * Wx{k}" for k in range(n)]) + " - ("
               + _sum([f"dM{a}{b} * S{b}" for b in range(m)]) + ")" for a in range(m)]
        _solve(e, m, "M", rhs, [f"q{a}" for a in range(m)])
        for a in range(m):
            e(f"v{a} += q{a};")
    elif cdot == "robust":
        e("fz_real nn2 = FZ_R(0.0);")
        for i in range(r):
            for a in range(m):
                for b in range(m):
                    e(f"const fz_real D{i}_{a}{b} = " + _sum(
                        [f"B[{(i * n + k) * m + a}] * GB{k}_{b} + GB{k}_{a} * B[{(i * n + k) * m + b}]"
                         for k in range(n)]) + ";")
            for b in range(n):
                rhs = [_sum([f"B[{(i * n + k) * m + a}] * W[{k * n + b}]" for k in range(n)])
                       + " - (" + _sum([f"D{i}_{a}{c} * C{c}_{b}" for c in range(m)]) + ")"
                       for a in range(m)]
                _solve(e, m, "M", rhs, [f"T{i}_{b}_{a}" for a in range(m)])
                for a in range(m):
                    e(f"nn2 += T{i}_{b}_{a} * T{i}_{b}_{a};")
        e(f"phi += fz_sqrt(nn2) * fz_sqrt({_sum([f'hd{i} * hd{i}' for i in range(r)])}) * xn;")


def unrolled_law_c(n: int, m: int, r: int, p: int, cdot: str) -> str:
    """C of ``fz_law`` written out (module docstring); same signature as the looping form.

    The law's data are read as ``FZ_D(field)`` (``D->field`` in the engine, the design's
    constants in an exported controller); a local pointer is declared only for the arrays the
    written-out law reads.
    """
    e = _Lines()
    for i in range(r):
        e(f"const fz_real h{i} = h[{i}];")
    if uses_products(n, m, r, "smc", cdot):
        _products(e, n, m, r, p, cdot)
    else:
        _blended(e, n, m, r, p, cdot)
    _switch_and_adapt(e, m)
    body = "\n".join(e.lines)
    used = [k for k in UNROLLED_ARRAYS if re.search(rf"\b{k}\[", body)]
    pointers = ("    const fz_real " + ", ".join(f"*{k} = FZ_D({k})" for k in used) + ";\n"
                if used else "")
    head = ("/* Law (21) with adaptive laws (22) and the C'x term of (24)-(25), written out. */\n"
            "static FZ_INLINE int fz_law(const fz_in *restrict D, const fz_real *restrict x,\n"
            "                            const fz_real *restrict rho, fz_real *restrict u,\n"
            "                            fz_real *restrict rhod, fz_real *restrict S,\n"
            "                            fz_real *restrict h, fz_real *restrict dh,\n"
            "                            int *restrict sat)\n{\n"
            "    int st = fz_grades(x, FZ_D(upar), h, dh) ? FZ_OK : FZ_LAW_UNDEFINED;\n")
    return head + pointers + body + "\n}\n"


def unrolled_fields(n: int, m: int, r: int, p: int, cdot: str) -> tuple[str, ...]:
    """The arrays of ``fz_in`` the written-out law reads (besides ``upar`` and the scalars)."""
    body = unrolled_law_c(n, m, r, p, cdot)
    return tuple(k for k in UNROLLED_ARRAYS if re.search(rf"\b{k} = FZ_D\({k}\)", body))
