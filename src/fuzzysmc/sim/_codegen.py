"""Specialised kernels: the control law unrolled into scalar code for one loop structure.

The generic kernel (:mod:`fuzzysmc.sim._kernels`) loops over n, m, r, p at run time and keeps
intermediates in scratch arrays; for the small systems of this field that costs several times
the arithmetic. For a given structure (n, m, r, p, the rule/premise wiring ``uidx``/``uneg``,
the membership kinds, controller kind, C'x mode) this module writes the same law as
straight-line scalar code, so LLVM keeps every intermediate in registers. Matrices and
membership parameters stay run-time arrays, so one generated kernel serves every design and
every plant parameter set of that structure (campaigns).

The generated module is written to a cache folder (``FUZZYSMC_CACHE`` or
``~/.cache/fuzzysmc``) under a name hashed from the structure and this file's source, and
numba caches its compiled code beside it. Structures too large to unroll (n*n*r > 600) or with
m > 2 use the generic kernel.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import sys
import textwrap

import numpy as np

from .._io import cache_dir, load_generated_module
from . import _kernels

__all__ = ["specialised_kernel", "can_specialise", "law_products", "uses_products"]

_LOADED: dict[str, object] = {}


def can_specialise(n: int, m: int, r: int, p: int) -> bool:
    """Whether the unrolled kernel is used for these dimensions."""
    return m <= 2 and n * n * r <= 600 and r * p <= 64


def uses_products(n: int, m: int, r: int, kind: str, cdot: str) -> bool:
    """Whether the generated law works from the rule-pair products of :func:`law_products`.

    It does when that costs fewer multiply-adds than blending A(h), B(h) first (small r, as in
    the paper: 44 instead of 84 for r = 2, n = 4, m = 1). The robust C'x bound needs C(h)
    itself and keeps the blended form.
    """
    if kind != "smc" or cdot == "robust":
        return False
    pairs = r * m * n + r * r * m * n + 2 * r * r * m * m
    blended = r * n * n + r * n * m + 2 * n * n * m + 2 * n * m * m + n * m
    return pairs <= blended


def law_products(A: np.ndarray, B: np.ndarray, G: np.ndarray, W: np.ndarray) -> np.ndarray:
    """Rule-pair products of law (21), flattened: Y_i, Y_i A_j, Y_i B_j, B_i^T G B_j.

    With Y_i = B_i^T W, the surface C(h) = M(h)^-1 Y(h) of (21) gives
    C x = M^-1 sum_i h_i Y_i x, C A(h) x = M^-1 sum_ij h_i h_j Y_i A_j x,
    C B(h) = M^-1 sum_ij h_i h_j Y_i B_j and M(h) = sum_ij h_i h_j B_i^T G B_j, so the law
    needs no blended matrix. Layout (row-major): Y (r, m, n), YA (r, r, m, n), YB (r, r, m, m),
    MP (r, r, m, m).

    Returns
    -------
    ndarray, shape (r m n + r^2 m n + 2 r^2 m^2,)
    """
    Y = np.einsum("ika,kb->iab", B, W)
    YA = np.einsum("iab,jbc->ijac", Y, A)
    YB = np.einsum("iab,jbc->ijac", Y, B)
    MP = np.einsum("ika,kl,jlc->ijac", B, G, B)
    return np.ascontiguousarray(np.concatenate([Y.ravel(), YA.ravel(), YB.ravel(), MP.ravel()]))


def _n_unique(uidx: np.ndarray) -> int:
    """Number of distinct membership functions (0 for a model without premises)."""
    return int(uidx.max()) + 1 if uidx.size else 0


class _Emitter:
    def __init__(self):
        self.lines: list[str] = []

    def __call__(self, line: str, indent: int = 1) -> None:
        self.lines.append("    " * indent + line)


def _sum(terms: list[str]) -> str:
    return " + ".join(terms) if terms else "0.0"


def _factor_lines(e: _Emitter, m: int, Mname: str) -> None:
    """Factor the m x m matrix named ``Mname`` once (m = 1, 2); a singular one sets st_ = 3.

    2 x 2: LU with partial pivoting, the same operations as _kernels._lu_factor; the factors
    are kept in locals ``{Mname}a00_``, ``{Mname}a01_``, ``{Mname}l_``, ``{Mname}u11_`` and the
    row swap in ``{Mname}sw_``, so every right-hand side reuses them.
    """
    if m == 1:
        e(f"if not abs({Mname}00) > 0.0:")
        e("st_ = 3", 2)
        return
    f = Mname
    e(f"sc_ = max(abs({f}00), abs({f}01), abs({f}10), abs({f}11))")
    e(f"{f}sw_ = abs({f}10) > abs({f}00)")
    e(f"if {f}sw_:")
    e(f"{f}a00_, {f}a01_, a10_, a11_ = {f}10, {f}11, {f}00, {f}01", 2)
    e("else:")
    e(f"{f}a00_, {f}a01_, a10_, a11_ = {f}00, {f}01, {f}10, {f}11", 2)
    e(f"if not abs({f}a00_) > 1e-14 * sc_ or sc_ == 0.0:")
    e("st_ = 3", 2)
    e(f"{f}l_ = a10_ / {f}a00_")
    e(f"{f}u11_ = a11_ - {f}l_ * {f}a01_")
    e(f"if not abs({f}u11_) > 1e-14 * sc_:")
    e("st_ = 3", 2)


def _solve_lines(e: _Emitter, m: int, Mname: str, rhs: list[str], out: list[str]) -> None:
    """out = M^-1 rhs with the factors of :func:`_factor_lines` (as _kernels._lu_solve)."""
    if m == 1:
        e(f"{out[0]} = ({rhs[0]}) / {Mname}00")
        return
    f = Mname
    e(f"if {f}sw_:")
    e(f"r0_, r1_ = {rhs[1]}, {rhs[0]}", 2)
    e("else:")
    e(f"r0_, r1_ = {rhs[0]}, {rhs[1]}", 2)
    e(f"r1_ = r1_ - {f}l_ * r0_")
    e(f"{out[1]} = r1_ / {f}u11_")
    e(f"{out[0]} = (r0_ - {f}a01_ * {out[1]}) / {f}a00_")


def _saturate_lines(e: _Emitter, a: int, value: str) -> None:
    """u[a] = value clipped to [-umax, umax]; sets ``sat`` when clipped."""
    e(f"ua = {value}")
    e("if ua > umax or ua < -umax:")
    e("sat = True", 2)
    e("ua = min(max(ua, -umax), umax)", 2)
    e(f"u[{a}] = ua")


def _sigmoid_lines(e: _Emitter, name: str, a: str, c: str, z: str) -> None:
    """name = 1 / (1 + exp(-a (z - c))), overflow-safe as in fuzzy._compiled._sig."""
    e(f"arg_ = -({a}) * ({z} - {c})")
    e("if arg_ >= 0.0:")
    e("e_ = math.exp(-arg_)", 2)
    e(f"{name} = e_ / (1.0 + e_)", 2)
    e("else:")
    e(f"{name} = 1.0 / (1.0 + math.exp(arg_))", 2)


def _grade_lines(e: _Emitter, q: int, kind: int, z: str) -> None:
    """g{q}, gd{q}: grade and derivative of unique membership q at premise value ``z``."""
    if kind == 0:  # sigmf
        e(f"z_ = {z}")
        _sigmoid_lines(e, "s1_", f"upar[{q}, 0]", f"upar[{q}, 1]", "z_")
        e(f"g{q} = s1_")
        e(f"gd{q} = upar[{q}, 0] * s1_ * (1.0 - s1_)")
    elif kind == 1:  # psigmf
        e(f"z_ = {z}")
        _sigmoid_lines(e, "s1_", f"upar[{q}, 0]", f"upar[{q}, 1]", "z_")
        _sigmoid_lines(e, "s2_", f"upar[{q}, 2]", f"upar[{q}, 3]", "z_")
        e(f"g{q} = s1_ * s2_")
        e(f"gd{q} = upar[{q}, 0] * s1_ * (1.0 - s1_) * s2_ + s1_ * upar[{q}, 2] * s2_ * (1.0 - s2_)")
    else:  # every other kind through the shared scalar evaluator
        e(f"g{q}, gd{q} = mf_eval(ukind[{q}], upar[{q}, 0], upar[{q}, 1], upar[{q}, 2], "
          f"upar[{q}, 3], {z})")


def _controller_source(n, m, r, p, uidx, uneg, kind, cdot, ukind, premise=None) -> str:
    """Source of a specialised ``_controller``: law (21), adaptive laws (22), C'x of (24)-(25).

    ``premise``: ``(code, uprem)`` for premise variables z_j = g_j(x) (sector models): each
    ``code[j]`` is pasted as scalar code and unique membership q reads ``z_{uprem[q]}``.
    """
    U = _n_unique(uidx)
    ukind = np.asarray(ukind)
    e = _Emitter()
    e("def _controller(x, rho, md, cf, ci, ws, h, dh, u, rhod, S):", 0)
    e("A, B, G, W, Z, K, PC, prem, ukind, uprem, upar, uidx, uneg = md")
    # one exit only (a failure sets st_ and the arithmetic goes on with inf/nan): numba's
    # reference-count pruning fails on several exits, which tripled the cost of the law
    e("st_ = 0")
    if premise is not None:
        code, uprem = premise
        for j, expr in enumerate(code):
            e(f"zp{j} = {expr}")
    for q in range(U):
        z = f"x[prem[uprem[{q}]]]" if premise is None else f"zp{int(uprem[q])}"
        _grade_lines(e, q, int(ukind[q]), z)
    for i in range(r):
        facs = []
        for j in range(p):
            q = int(uidx[i, j])
            grade = f"1.0 - g{q}" if uneg[i, j] else f"g{q}"
            slope = f"-gd{q}" if uneg[i, j] else f"gd{q}"
            e(f"f{i}_{j} = {grade}")
            e(f"fd{i}_{j} = {slope}")
            facs.append(f"f{i}_{j}")
        e(f"w{i} = {' * '.join(facs) or '1.0'}")  # p = 0: a single rule, weight 1
        for j in range(p):
            others = [f"f{i}_{k}" for k in range(p) if k != j]
            e(f"dw{i}_{j} = fd{i}_{j}" + "".join(f" * {o}" for o in others))
    e(f"tot = {_sum([f'w{i}' for i in range(r)])}")
    e("if not tot > 0.0:")
    e("st_ = 3", 2)
    e("inv = 1.0 / tot")
    for i in range(r):
        e(f"h{i} = w{i} * inv")
        e(f"h[{i}] = h{i}")
    for j in range(p):
        e(f"dt{j} = {_sum([f'dw{i}_{j}' for i in range(r)])}")
        for i in range(r):
            e(f"dh{i}_{j} = (dw{i}_{j} - h{i} * dt{j}) * inv")
            e(f"dh[{i}, {j}] = dh{i}_{j}")
    e("umax = cf[7]")
    if kind == "feedback":
        e("sat = False")
        for a in range(m):
            terms = [f"h{i} * K[{i}, {a}, {b}] * x[{b}]" for i in range(r) for b in range(n)]
            _saturate_lines(e, a, f"-({_sum(terms)})")
            e(f"S[{a}] = 0.0")
        e("rhod[0] = 0.0")
        e("rhod[1] = 0.0")
        e("return st_, sat")
        return "\n".join(e.lines) + "\n"
    if uses_products(n, m, r, kind, cdot):
        _products_law_lines(e, n, m, r, p, cdot)
        return "\n".join(e.lines) + "\n"
    hs = [f"h{i}" for i in range(r)]
    for a in range(n):
        for b in range(n):
            e(f"Ah{a}_{b} = {_sum([f'{hs[i]} * A[{i}, {a}, {b}]' for i in range(r)])}")
        for b in range(m):
            e(f"Bh{a}_{b} = {_sum([f'{hs[i]} * B[{i}, {a}, {b}]' for i in range(r)])}")
    for a in range(n):
        for b in range(m):
            e(f"GB{a}_{b} = {_sum([f'G[{a}, {k}] * Bh{k}_{b}' for k in range(n)])}")
    for a in range(m):
        for b in range(m):
            e(f"M{a}{b} = {_sum([f'Bh{k}_{a} * GB{k}_{b}' for k in range(n)])}")
    # C = M^-1 Y, Y = B^T W, column by column (M factored once)
    _factor_lines(e, m, "M")
    for b in range(n):
        rhs = [_sum([f"Bh{k}_{a} * W[{k}, {b}]" for k in range(n)]) for a in range(m)]
        _solve_lines(e, m, "M", rhs, [f"C{a}_{b}" for a in range(m)])
    for a in range(n):
        e(f"Ax{a} = {_sum([f'Ah{a}_{b} * x[{b}]' for b in range(n)])}")
    for a in range(m):
        e(f"S{a} = {_sum([f'C{a}_{b} * x[{b}]' for b in range(n)])}")
        e(f"S[{a}] = S{a}")
        e(f"v{a} = {_sum([f'C{a}_{b} * Ax{b}' for b in range(n)])}")
        for b in range(m):
            e(f"CB{a}{b} = {_sum([f'C{a}_{k} * Bh{k}_{b}' for k in range(n)])}")
    _gain_lines(e, n, m)
    if cdot != "none":
        _premise_rate_lines(e, n, r, p)
    if cdot == "exact":
        for a in range(n):
            for b in range(m):
                e(f"dB{a}_{b} = {_sum([f'hd{i} * B[{i}, {a}, {b}]' for i in range(r)])}")
        for a in range(m):
            for b in range(m):
                e(f"dM{a}{b} = " + _sum([f"dB{k}_{a} * GB{k}_{b} + GB{k}_{a} * dB{k}_{b}"
                                          for k in range(n)]))
        for a in range(n):
            e(f"Wx{a} = {_sum([f'W[{a}, {b}] * x[{b}]' for b in range(n)])}")
        rhs = [_sum([f"dB{k}_{a} * Wx{k}" for k in range(n)]) + " - ("
               + _sum([f"dM{a}{b} * S{b}" for b in range(m)]) + ")" for a in range(m)]
        _solve_lines(e, m, "M", rhs, [f"q{a}" for a in range(m)])
        for a in range(m):
            e(f"v{a} += q{a}")
    elif cdot == "robust":
        e("nn2 = 0.0")
        for i in range(r):
            for a in range(m):
                for b in range(m):
                    e(f"D{a}{b} = " + _sum([f"B[{i}, {k}, {a}] * GB{k}_{b} + GB{k}_{a} * B[{i}, {k}, {b}]"
                                            for k in range(n)]))
            for b in range(n):
                rhs = [_sum([f"B[{i}, {k}, {a}] * W[{k}, {b}]" for k in range(n)]) + " - ("
                       + _sum([f"D{a}{c} * C{c}_{b}" for c in range(m)]) + ")" for a in range(m)]
                _solve_lines(e, m, "M", rhs, [f"t{a}" for a in range(m)])
                for a in range(m):
                    e(f"nn2 += t{a} * t{a}")
        e(f"phi += np.sqrt(nn2) * np.sqrt({_sum([f'hd{i} * hd{i}' for i in range(r)])}) * xn")
    _switch_and_adapt_lines(e, m)
    return "\n".join(e.lines) + "\n"


def _gain_lines(e: _Emitter, n: int, m: int) -> None:
    """||x||, ||S||, ||C B|| (spectral; closed form for m = 2) and the gain phi of law (21)."""
    e(f"xn = np.sqrt({_sum([f'x[{a}] * x[{a}]' for a in range(n)])})")
    e(f"Sn = np.sqrt({_sum([f'S{a} * S{a}' for a in range(m)])})")
    if m == 1:
        e("cbn = abs(CB00)")
    else:
        e("cbn = 0.5 * (math.hypot(CB00 + CB11, CB10 - CB01) + math.hypot(CB00 - CB11, CB01 + CB10))")
    e("phi = cbn * (rho[0] + rho[1] * xn) + cf[2]")


def _premise_rate_lines(e: _Emitter, n: int, r: int, p: int) -> None:
    """z' = Z x and h_i' = sum_j (dh_i/dz_j) z_j' (the C'x term of (24)-(25))."""
    for j in range(p):
        e(f"zd{j} = {_sum([f'Z[{j}, {b}] * x[{b}]' for b in range(n)])}")
    for i in range(r):
        e(f"hd{i} = {_sum([f'dh{i}_{j} * zd{j}' for j in range(p)])}")


def _products_law_lines(e: _Emitter, n: int, m: int, r: int, p: int, cdot: str) -> None:
    """Law (21)-(22) from the rule-pair products (see :func:`law_products`); C'x exact or none."""
    oYA = r * m * n
    oYB = oYA + r * r * m * n
    oMP = oYB + r * r * m * m

    def pair_sum(name, base, cols):
        for a in range(m):
            for c in range(cols):
                terms = [f"hh{i}_{j} * PC[{base + ((i * r + j) * m + a) * cols + c}]"
                         for i in range(r) for j in range(r)]
                e(f"{name}{a}{c} = {_sum(terms)}")

    for i in range(r):
        for j in range(r):
            e(f"hh{i}_{j} = h{i} * h{j}")
        for a in range(m):
            e(f"yx{i}_{a} = {_sum([f'PC[{(i * m + a) * n + b}] * x[{b}]' for b in range(n)])}")
    for a in range(m):
        e(f"Yx{a} = {_sum([f'h{i} * yx{i}_{a}' for i in range(r)])}")
        terms = []
        for i in range(r):
            for j in range(r):
                row = oYA + ((i * r + j) * m + a) * n
                terms.append(f"hh{i}_{j} * ({_sum([f'PC[{row + b}] * x[{b}]' for b in range(n)])})")
        e(f"YAx{a} = {_sum(terms)}")
    pair_sum("M", oMP, m)
    pair_sum("YB", oYB, m)
    _factor_lines(e, m, "M")
    _solve_lines(e, m, "M", [f"Yx{a}" for a in range(m)], [f"S{a}" for a in range(m)])
    _solve_lines(e, m, "M", [f"YAx{a}" for a in range(m)], [f"v{a}" for a in range(m)])
    for c in range(m):
        _solve_lines(e, m, "M", [f"YB{a}{c}" for a in range(m)], [f"CB{a}{c}" for a in range(m)])
    for a in range(m):
        e(f"S[{a}] = S{a}")
    _gain_lines(e, n, m)
    if cdot == "exact":
        # C'x = M^-1 (B'^T W x - M' S), B' = sum h_i' B_i, M' = sum (h_i' h_j + h_i h_j') MP_ij
        _premise_rate_lines(e, n, r, p)
        for i in range(r):
            for j in range(r):
                e(f"hh{i}_{j} = hd{i} * h{j} + h{i} * hd{j}")
        pair_sum("dM", oMP, m)
        rhs = [_sum([f"hd{i} * yx{i}_{a}" for i in range(r)]) + " - ("
               + _sum([f"dM{a}{c} * S{c}" for c in range(m)]) + ")" for a in range(m)]
        _solve_lines(e, m, "M", rhs, [f"q{a}" for a in range(m)])
        for a in range(m):
            e(f"v{a} += q{a}")
    _switch_and_adapt_lines(e, m)


def _switch_and_adapt_lines(e: _Emitter, m: int) -> None:
    """u = -(C B)^-1 (v + phi sw(S)) with saturation, and the adaptive laws (22)."""
    for a in range(m):
        e(f"v{a} += phi * _switch(S{a}, ci[2], cf[3])")
    _factor_lines(e, m, "CB")
    _solve_lines(e, m, "CB", [f"v{a}" for a in range(m)], [f"z{a}" for a in range(m)])
    e("sat = False")
    for a in range(m):
        _saturate_lines(e, a, f"-z{a}")
    e("if Sn > cf[4]:")
    e("rhod[0] = cf[0] * Sn * cbn", 2)
    e("rhod[1] = cf[1] * Sn * cbn * xn", 2)
    e("else:")
    e("rhod[0] = 0.0", 2)
    e("rhod[1] = 0.0", 2)
    e("for k in range(2):")
    e("rhod[k] -= cf[5] * rho[k]", 2)
    e("if rho[k] >= cf[6] and rhod[k] > 0.0:", 2)
    e("rhod[k] = 0.0", 3)
    e("return st_, sat")


def _disturbance_source(m: int, sin_struct, step_struct, noise_on: bool) -> str:
    """Specialised ``_disturbance`` (same signature as the generic one), unrolled.

    ``sin_struct``: (channel, rule) per sinusoid; ``step_struct``: channel per step. Amplitudes,
    frequencies, phases, step times and noise values stay run-time data.
    """
    e = _Emitter()
    e("def _disturbance(t, h, dsin, dstep, noise, nhold, nch, d):", 0)
    acc = {a: [] for a in range(m)}
    for q, (ch, rule) in enumerate(sin_struct):
        term = f"dsin[{q}, 2] * math.sin(dsin[{q}, 3] * t + dsin[{q}, 4])"
        acc[ch].append(term if rule < 0 else f"h[{rule}] * {term}")
    for a in range(m):
        e(f"d{a} = {_sum(acc[a])}")
    for q, ch in enumerate(step_struct):
        e(f"if t >= dstep[{q}, 1]:")
        e(f"d{ch} += dstep[{q}, 2]", 2)
    if noise_on:
        e("kn_ = min(int(t / nhold), noise.shape[0] - 1)")
        for a in range(m):
            e(f"if nch == {a}:")
            e(f"d{a} += noise[kn_]", 2)
    for a in range(m):
        e(f"d[{a}] = d{a}")
    return "\n".join(e.lines) + "\n"


_HEADER = '''"""Generated by fuzzysmc.sim._codegen; do not edit (structure key {key})."""
import math

import numba
import numpy as np

from fuzzysmc.fuzzy._compiled import eval_grades, mf_eval
from fuzzysmc.sim._kernels import _disturbance, _switch  # _disturbance may be replaced below

'''


_SIZES = "    r, n, m = B.shape\n    p = prem.shape[0]\n    U = ukind.shape[0]\n"


@functools.lru_cache(maxsize=1)
def _source_digest() -> str:
    """Hash of this generator and of the kernel template (part of every module name)."""
    text = inspect.getsource(sys.modules[__name__]) + inspect.getsource(_kernels)
    return hashlib.sha256(text.encode()).hexdigest()


def specialised_kernel(n: int, m: int, r: int, p: int, uidx: np.ndarray, uneg: np.ndarray,
                       kind: str, cdot: str, plant_rhs, *, unroll: bool = True,
                       ukind: np.ndarray | None = None, dist_struct=None, premise=None):
    """The ``run_kernel`` of a module generated for this structure and plant (cached on disk).

    The plant's compiled rhs is imported by the generated module as the global ``_plant_rhs``
    (a first-class function argument would change numba's cache key in every process). With
    ``unroll=False`` the module uses the generic, looping law and disturbance of
    :mod:`fuzzysmc.sim._kernels` (large structures). ``premise`` = ``(code, uprem)`` for
    premise variables that are functions of x (sector models; unrolled kernels only).
    """
    py = getattr(plant_rhs, "py_func", plant_rhs)
    plant_mod, plant_name = py.__module__, py.__name__
    if unroll:
        ukind = np.full(_n_unique(uidx), -1) if ukind is None else np.asarray(ukind)
        prem_key = None if premise is None else (tuple(premise[0]), np.asarray(premise[1]).tolist())
        key_src = repr((n, m, r, p, uidx.tolist(), uneg.tolist(), ukind.tolist(), kind, cdot,
                        plant_mod, plant_name, dist_struct, prem_key))
    else:
        key_src = repr(("generic", plant_mod, plant_name))
    name = "fuzzysmc_kernel_" + hashlib.sha256(
        (key_src + _source_digest()).encode()).hexdigest()[:16]
    if name in _LOADED:
        return _LOADED[name]
    if unroll:
        ctrl = ('@numba.njit(cache=True, inline="always", error_model="numpy")\n'
                + _controller_source(n, m, r, p, uidx, uneg, kind, cdot, ukind, premise))
        if dist_struct is not None:
            ctrl += ('\n\n@numba.njit(cache=True, inline="always", error_model="numpy")\n'
                     + _disturbance_source(m, *dist_struct))
    else:
        ctrl = "from fuzzysmc.sim._kernels import _controller  # generic, looping\n"
    template = textwrap.dedent(inspect.getsource(_kernels.run_kernel))
    if unroll:
        # the sizes as constants: every loop of the step gets a compile-time trip count
        U = _n_unique(uidx)
        if _SIZES not in template:  # pragma: no cover - guards an edit of the template
            raise RuntimeError("run_kernel template changed: update _codegen._SIZES")
        template = template.replace(_SIZES, f"    r, n, m = {r}, {n}, {m}\n    p = {p}\n    U = {U}\n")
    body = (_HEADER.format(key=key_src)
            + f"from {plant_mod} import {plant_name} as _plant_rhs\n\n\n"
            + ctrl + "\n\n" + '@numba.njit(cache=True, nogil=True, error_model="numpy")\n'
            + template)
    module = load_generated_module(cache_dir("kernels"), name, body)
    _LOADED[name] = module.run_kernel
    return module.run_kernel
