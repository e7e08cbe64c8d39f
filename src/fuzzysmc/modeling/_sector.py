"""Exact T-S models by sector nonlinearity (Tanaka & Wang 2001, ch. 2).

From the SDC form f(x, u) = A(x) x + B(x) u and a region (bounds per state), every entry of A(x),
B(x) that depends on x is a candidate premise variable z = g(x). Entries that are affine
functions of one another (a + b z) share one premise. Each premise is bounded on the region,
lo <= g(x) <= hi, and written as the convex combination

    g(x) = F(z) hi + (1 - F(z)) lo,   F(z) = (z - lo) / (hi - lo),

so the 2^p rules at the vertices (every premise at lo or hi) with the product memberships
blend to A(x), B(x) exactly inside the region: the model equals the plant there, not just near
operating points. Outside the region the grades clip to [0, 1] and exactness is lost; the check
reports it.

Reduction (``max_premises``, ``fix_below``, ``merge_tol``) trades exactness for fewer rules: a
premise is fixed at the middle of its range, or approximated by an affine function of another
premise; the modelling error is then measured on samples and reported.

For a plant from equations the result (matrices, premises, bounds, check, the premises' C and
NumPy evaluator) is stored in the symbolic cache (:mod:`fuzzysmc._symcache`), keyed by the
equations, the parameter values, the region and the options: a warm build imports neither
sympy nor scipy.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, replace
from functools import partial

import numpy as np

from .. import _symcache as _cache
from ..errors import ModelError
from ..fuzzy import Complement, Linear, PremiseMap, TSModel
from ..plants import EquationPlant, Plant

__all__ = ["SectorPremise", "SectorCheck", "SectorModel", "sector_model", "check_sector_model"]

#: relative affine-fit residual under which two entries are taken to be the same nonlinearity
EXACT_MERGE_TOL = 1e-9
#: more premise variables than this (2^6 = 64 rules) is refused: reduce the model
MAX_PREMISES = 6


@dataclass(frozen=True)
class SectorPremise:
    """One premise variable z = g(x) of a sector model.

    Attributes
    ----------
    name : str
        ``z1``, ``z2``, ... in the order of the model's premises.
    expr : str
        g(x) as text.
    states : tuple of str
        The states g depends on.
    lo, hi : float
        Bounds of g on the region (``value`` for a fixed premise: lo = hi = value).
    entries : tuple of (str, int, int, float, float)
        ``(matrix, row, col, a, b)``: entry ``matrix[row, col]`` = a + b z ("A" or "B").
    influence : float
        (hi - lo) max |b| |x_col|: how far it can move f over the region (|u| <= 1 for B).
    approximate : tuple of str
        Entries merged into this premise by ``merge_tol`` (not exact), as ``"A[1,0]"``.
    value : float or None
        For a premise removed by the reduction: the value it is frozen at (mid-range).
    """

    name: str
    expr: str
    states: tuple[str, ...]
    lo: float
    hi: float
    entries: tuple[tuple[str, int, int, float, float], ...]
    influence: float
    approximate: tuple[str, ...] = ()
    value: float | None = None

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return {"name": self.name, "expr": self.expr, "states": list(self.states),
                "lo": self.lo, "hi": self.hi, "value": self.value, "influence": self.influence,
                "entries": [f"{M}[{i},{j}] = {a:.6g} + {b:.6g} z" for M, i, j, a, b in self.entries],
                "approximate": list(self.approximate)}


@dataclass(frozen=True)
class SectorCheck:
    """Sampled comparison of a sector model with its plant.

    Attributes
    ----------
    samples : int
    max_rhs_error : float
        max over samples of max_k |f_k(x, u) - (A(h) x + B(h) u)_k| (plant equations vs model).
    max_rel_rhs_error : float
        The same divided by max(1, max_k |f_k(x, u)|).
    max_matrix_error : float
        max |A(x) - A(h)|, |B(x) - B(h)| entries (SDC form vs model).
    outside_fraction : float
        Fraction of samples where a premise left [lo, hi] (its grades clipped).
    worst_state : list of float
        The sample with the largest relative rhs error.
    exact : bool
        ``max_rel_rhs_error <= tol``.
    tol : float
    """

    samples: int
    max_rhs_error: float
    max_rel_rhs_error: float
    max_matrix_error: float
    outside_fraction: float
    worst_state: list
    exact: bool
    tol: float

    def to_dict(self) -> dict:
        """JSON-ready description."""
        return dict(self.__dict__)


@dataclass(frozen=True, eq=False)
class SectorModel:
    """A T-S model built by sector nonlinearity, with its region, premises and check.

    Attributes
    ----------
    model : TSModel
        2^p rules, linear memberships of z = g(x) (a :class:`PremiseMap`).
    region : dict of str -> (float, float)
    premises : tuple of SectorPremise
        Kept premise variables.
    fixed : tuple of SectorPremise
        Premises removed by the reduction, frozen at their ``value``.
    check : SectorCheck
        Inside the region, measured at construction.
    candidates : int
        Number of SDC entries that depend on x (before grouping and reduction).
    """

    model: TSModel
    region: dict
    premises: tuple[SectorPremise, ...]
    fixed: tuple[SectorPremise, ...]
    check: SectorCheck
    candidates: int = 0

    def to_dict(self) -> dict:
        """JSON-ready description: region, premises, fixed ones and the check."""
        return {"region": {k: list(v) for k, v in self.region.items()},
                "candidate_entries": self.candidates,
                "premises": [p.to_dict() for p in self.premises],
                "fixed": [p.to_dict() for p in self.fixed],
                "rules": self.model.r, "check": self.check.to_dict()}


# -- construction ---------------------------------------------------------------------------
def sector_model(plant: Plant, region: dict, *, max_premises: int | None = None,
                 fix_below: float = 0.0, merge_tol: float = EXACT_MERGE_TOL,
                 samples: int = 4096, seed: int = 0, tol: float = 1e-9) -> SectorModel:
    """Exact T-S model of ``plant`` on ``region`` by sector nonlinearity (Tanaka & Wang, ch. 2).

    Parameters
    ----------
    plant : Plant
        Needs a symbolic SDC form (:meth:`Plant.sdc_symbolic`; plants from equations have it).
    region : dict of str -> (lo, hi)
        Bounds of the states the non-constant entries depend on (others may be omitted).
    max_premises : int, optional
        Keep at most this many premise variables (the most influential), fix the others at
        the middle of their range (2^max_premises rules).
    fix_below : float
        Fix premises whose influence (hi - lo) max |b| |x_col| is below this.
    merge_tol : float
        Relative residual under which an entry is written as an affine function of an earlier
        premise (the default merges only exact relations).
    samples : int
        Sample points for the bounds and for the check.
    seed : int
    tol : float
        Relative rhs error under which the check calls the model exact.

    Returns
    -------
    SectorModel

    Raises
    ------
    ModelError
        No symbolic SDC form, a missing or empty bound, an entry not finite on the region,
        or more than MAX_PREMISES premises after reduction.
    """
    options = {"max_premises": max_premises, "fix_below": fix_below, "merge_tol": merge_tol,
               "samples": samples, "seed": seed, "tol": tol}
    key = _sector_key(plant, region, options)
    if key is not None:
        data = _cache.load("sector", key)
        if data is not None:
            try:
                return _sector_from_data(plant, _region_box(region, list(plant.state_names)),
                                         data)
            except (_cache.EntryError, KeyError, TypeError, ValueError, IndexError) as exc:
                _cache.log.info("the cached sector model is not usable (%s): deriving it "
                                "again", exc)
    sm, data = _derive(plant, region, **options)
    if key is not None and data is not None:
        _cache.store("sector", key, data)
    return sm


def _sector_key(plant: Plant, region: dict, options: dict) -> str | None:
    """The cache key of a sector model of a plant from equations (None for another plant, or
    a region the derivation refuses: it then says why)."""
    cls = type(plant)
    if not isinstance(plant, EquationPlant) or not _cache.enabled() or any(
            getattr(cls, k) is not getattr(EquationPlant, k) for k in ("f", "sdc",
                                                                      "sdc_symbolic")):
        return None
    try:
        box = _region_box(region, list(plant.state_names))
    except ModelError:
        return None
    material = {"equations": plant._key,
                "params": [float(v) for v in plant.param_vector()],
                "box": sorted([k, lo, hi] for k, (lo, hi) in box.items()), "options": options}
    return _cache.entry_key("sector", material, numeric=True)


def _derive(plant: Plant, region: dict, *, max_premises: int | None, fix_below: float,
            merge_tol: float, samples: int, seed: int,
            tol: float) -> tuple[SectorModel, dict | None]:
    """The sector model and its cache entry (None when its evaluator is not cacheable)."""
    import sympy as sp

    sym = plant.sdc_symbolic()
    if sym is None:
        raise ModelError("a sector model needs the plant's SDC form as equations "
                         "([plant] type = 'equations')")
    A_sym, B_sym, X = sym
    names = [s.name for s in X]
    box = _region_box(region, names)
    candidates = []  # (matrix, i, j, expr)
    constant = {"A": np.zeros((plant.n, plant.n)), "B": np.zeros((plant.n, plant.m))}
    for M, mat in (("A", A_sym), ("B", B_sym)):
        for i in range(mat.shape[0]):
            for j in range(mat.shape[1]):
                expr = mat[i, j]
                if expr.free_symbols & set(X):
                    candidates.append((M, i, j, expr))
                else:
                    constant[M][i, j] = float(expr)
    needed = sorted({names.index(s.name) for *_, e in candidates for s in e.free_symbols & set(X)})
    missing = [names[k] for k in needed if k not in box]
    if missing:
        raise ModelError(f"region: missing bounds for {', '.join(missing)} (the SDC entries "
                         "depend on them)")
    pts = _sample_box(box, needed, plant.n, samples, seed)
    funcs = [sp.lambdify(X, e, "numpy") for *_, e in candidates]
    values = []
    for (M, i, j, _), fn in zip(candidates, funcs, strict=True):
        with np.errstate(all="ignore"):  # a singular entry is reported below
            v = np.broadcast_to(np.asarray(fn(*pts.T), dtype=float), (pts.shape[0],))
        bad = ~np.isfinite(v)
        if np.any(bad):
            x_bad = pts[np.flatnonzero(bad)[0]]
            raise ModelError(f"entry {M}[{i},{j}] is not finite at x = {np.round(x_bad, 6).tolist()} "
                             "inside the region: shrink the region")
        values.append(v)
    groups = _group_affine(values, merge_tol)
    premises, exprs = [], []
    for g, members in enumerate(groups):
        lead = members[0][0]
        expr = candidates[lead][3]
        lo, hi = _bounds(funcs[lead], values[lead], pts, box)
        entries = tuple((*candidates[idx][:3], a, b) for idx, a, b, _ in members)
        approx = tuple(f"{candidates[idx][0]}[{candidates[idx][1]},{candidates[idx][2]}]"
                       for idx, _, _, res in members if res > EXACT_MERGE_TOL)
        states = tuple(s.name for s in X if s in expr.free_symbols)
        premises.append(SectorPremise(
            name=f"g{g + 1}", expr=str(expr), states=states, lo=lo, hi=hi, entries=entries,
            influence=_influence(lo, hi, entries, box), approximate=approx))
        exprs.append(expr)
    kept, fixed = _reduce(premises, max_premises, fix_below)
    if len(kept) > MAX_PREMISES:
        raise ModelError(f"{len(kept)} premise variables give {2 ** len(kept)} rules: reduce them "
                         "(model.max_premises, model.fix_below or model.merge_tol)")
    kept_p = tuple(replace(premises[k], name=f"z{q + 1}") for q, k in enumerate(kept))
    mid = [0.5 * (premises[k].lo + premises[k].hi) for k in fixed]
    fixed_p = tuple(replace(premises[k], value=v) for k, v in zip(fixed, mid, strict=True))
    A, B = _vertex_matrices(constant, kept_p, fixed_p)
    kept_exprs = [exprs[k] for k in kept]
    fn, source = _premise_function(kept_exprs, X)
    code = _premise_code(kept_exprs, X)
    model = _ts_model(plant, A, B, kept_p, fn, code, _region_rows(box))
    check = check_sector_model(model, plant, _named(box, names), samples=samples, seed=seed + 1,
                               tol=tol)
    sm = SectorModel(model=model, region=_named(box, names), premises=kept_p, fixed=fixed_p,
                     check=check, candidates=len(candidates))
    data = {"A": A, "B": B, "premises": [dataclasses.asdict(q) for q in kept_p],
            "fixed": [dataclasses.asdict(q) for q in fixed_p], "check": check.to_dict(),
            "candidates": len(candidates), "evaluate": source, "code": list(code)}
    try:  # what the loader refuses is not stored
        for text in code:
            _cache.check_c_expression(text, {"x": plant.n})
    except _cache.EntryError as exc:
        _cache.log.debug("not caching the sector model: %s", exc)
        return sm, None
    return sm, (data if kept_exprs == [] or source is not None else None)


def _region_rows(box: dict) -> tuple:
    return tuple((k, lo, hi) for k, (lo, hi) in sorted(box.items()))


def _premise_from(d: dict) -> SectorPremise:
    """A premise from its cache entry (types checked)."""
    fields = {f.name for f in dataclasses.fields(SectorPremise)}
    if not isinstance(d, dict) or set(d) != fields:
        raise _cache.EntryError("not a premise")
    entries = tuple((str(M), int(i), int(j), float(a), float(b)) for M, i, j, a, b in d["entries"])
    if any(M not in ("A", "B") for M, *_ in entries):
        raise _cache.EntryError("not a premise entry")
    value = d["value"]
    return SectorPremise(name=_text(d["name"]), expr=_text(d["expr"]),
                         states=tuple(_text(v) for v in d["states"]), lo=float(d["lo"]),
                         hi=float(d["hi"]), entries=entries, influence=float(d["influence"]),
                         approximate=tuple(_text(v) for v in d["approximate"]),
                         value=None if value is None else float(value))


def _text(v) -> str:
    if not isinstance(v, str):
        raise _cache.EntryError("expected a text")
    return v


def _sector_from_data(plant: Plant, box: dict, data: dict) -> SectorModel:
    """The sector model of a cache entry (what :func:`_derive` stored)."""
    names = list(plant.state_names)
    kept = tuple(_premise_from(d) for d in data["premises"])
    fixed = tuple(_premise_from(d) for d in data["fixed"])
    r, n, m = 2 ** len(kept), plant.n, plant.m
    A = np.array(data["A"], dtype=float)
    B = np.array(data["B"], dtype=float)
    if A.shape != (r, n, n) or B.shape != (r, n, m):
        raise _cache.EntryError("the matrices do not have the model's shapes")
    code = tuple(_text(c) for c in data["code"])
    if len(code) != len(kept):
        raise _cache.EntryError("one C expression per premise expected")
    for text in code:
        _cache.check_c_expression(text, {"x": plant.n})
    fn = _cache.numpy_function(data["evaluate"], n) if kept else None
    check_d = data["check"]
    if not isinstance(check_d, dict) or set(check_d) != {
            f.name for f in dataclasses.fields(SectorCheck)}:
        raise _cache.EntryError("not a check")
    check = SectorCheck(samples=int(check_d["samples"]),
                        max_rhs_error=float(check_d["max_rhs_error"]),
                        max_rel_rhs_error=float(check_d["max_rel_rhs_error"]),
                        max_matrix_error=float(check_d["max_matrix_error"]),
                        outside_fraction=float(check_d["outside_fraction"]),
                        worst_state=[float(v) for v in check_d["worst_state"]],
                        exact=bool(check_d["exact"]), tol=float(check_d["tol"]))
    model = _ts_model(plant, A, B, kept, fn, code, _region_rows(box))
    return SectorModel(model=model, region=_named(box, names), premises=kept, fixed=fixed,
                       check=check, candidates=int(data["candidates"]))


def _named(box: dict, names: list) -> dict:
    return {names[k]: (float(lo), float(hi)) for k, (lo, hi) in sorted(box.items())}


def _region_box(region: dict, names: list) -> dict:
    """{state index: (lo, hi)} from {state name: (lo, hi)}, validated."""
    if not isinstance(region, dict) or not region:
        raise ModelError("region: expected bounds per state, e.g. {x1 = [-1, 1]}")
    box = {}
    for key, bounds in region.items():
        if key not in names:
            raise ModelError(f"region: unknown state {key!r}; states are {', '.join(names)}")
        try:
            lo, hi = (float(b) for b in bounds)
        except (TypeError, ValueError):
            raise ModelError(f"region.{key}: expected [lo, hi], got {bounds!r}") from None
        if not (np.isfinite(lo) and np.isfinite(hi) and lo < hi):
            raise ModelError(f"region.{key}: expected finite lo < hi, got [{lo:g}, {hi:g}]")
        box[names.index(key)] = (lo, hi)
    return box


def _sample_box(box: dict, dims: list, n: int, samples: int, seed: int) -> np.ndarray:
    """Sobol points in the box of ``dims`` plus its corners (other states at the box centre or 0).

    Returns
    -------
    ndarray, shape (N, n)
    """
    from scipy.stats import qmc

    centre = np.zeros(n)
    for k, (lo, hi) in box.items():
        centre[k] = 0.5 * (lo + hi)
    if not dims:
        return centre[None]
    lo = np.array([box[k][0] for k in dims])
    hi = np.array([box[k][1] for k in dims])
    m = max(4, int(np.ceil(np.log2(max(samples, 16)))))
    unit = qmc.Sobol(d=len(dims), scramble=True, seed=seed).random_base2(m)
    if len(dims) <= 10:
        corners = np.array(np.meshgrid(*[[0.0, 1.0]] * len(dims), indexing="ij")).reshape(
            len(dims), -1).T
        unit = np.vstack([unit, corners, np.full((1, len(dims)), 0.5)])
    pts = np.tile(centre, (unit.shape[0], 1))
    pts[:, dims] = lo + unit * (hi - lo)
    return pts


def _group_affine(values: list, tol: float) -> list:
    """Group entries that are affine functions of an earlier group's leading entry.

    Returns
    -------
    list of lists of (entry index, a, b, relative residual): entry = a + b z_lead.
    """
    groups: list = []
    for idx, v in enumerate(values):
        placed = False
        for members in groups:
            z = values[members[0][0]]
            a, b, res = _affine_fit(z, v)
            if res <= tol:
                members.append((idx, a, b, res))
                placed = True
                break
        if not placed:
            groups.append([(idx, 0.0, 1.0, 0.0)])
    return groups


def _affine_fit(z: np.ndarray, v: np.ndarray) -> tuple[float, float, float]:
    """Least-squares v ~ a + b z; residual max |v - a - b z| relative to the spread of v."""
    spread = max(float(np.ptp(v)), 1e-300)
    if np.ptp(z) == 0.0:
        return 0.0, 0.0, np.inf
    Mz = np.column_stack([np.ones_like(z), z])
    (a, b), *_ = np.linalg.lstsq(Mz, v, rcond=None)
    res = float(np.max(np.abs(v - a - b * z))) / spread
    return float(a), float(b), res


def _bounds(fn, v: np.ndarray, pts: np.ndarray, box: dict) -> tuple[float, float]:
    """min and max of g on the box: the sampled extremes refined by L-BFGS-B, each widened by
    1e-9 max(hi - lo, |lo|, |hi|)."""
    from scipy.optimize import minimize

    dims = sorted(box)
    lo_b = [box[k][0] for k in dims]
    hi_b = [box[k][1] for k in dims]
    out = []
    for sign in (1.0, -1.0):
        best = float(np.min(sign * v))
        for start in np.argsort(sign * v)[:3]:
            obj = partial(_signed_value, fn=fn, base=pts[start], dims=dims, sign=sign)
            try:
                res = minimize(obj, pts[start][dims], method="L-BFGS-B",
                               bounds=list(zip(lo_b, hi_b, strict=True)))
            except (ValueError, FloatingPointError):  # pragma: no cover - numerical trouble
                continue
            if np.isfinite(res.fun):
                best = min(best, float(res.fun))
        out.append(sign * best)
    lo, hi = out[0], out[1]
    pad = 1e-9 * max(hi - lo, abs(hi), abs(lo), 1e-12)
    return lo - pad, hi + pad


def _influence(lo: float, hi: float, entries, box: dict) -> float:
    """Bound on how far the premise moves f over the region: (hi - lo) max |b| |x_col|.

    An A entry multiplies its column's state (bounded by the region, 1 when unbounded), a B
    entry an input taken as |u| <= 1.
    """
    def scale(M, j):
        if M == "B" or j not in box:
            return 1.0
        return max(abs(box[j][0]), abs(box[j][1]))

    return float((hi - lo) * max(abs(b) * scale(M, j) for M, _, j, _, b in entries))


def _signed_value(y, *, fn, base, dims, sign) -> float:
    xx = base.copy()
    xx[dims] = y
    return sign * float(fn(*xx))


def _reduce(premises: list, max_premises: int | None, fix_below: float) -> tuple[list, list]:
    """Indices of kept (by decreasing influence, in original order) and fixed premises."""
    order = sorted(range(len(premises)), key=lambda k: -premises[k].influence)
    keep = [k for k in order if premises[k].influence > fix_below]
    if max_premises is not None:
        if max_premises < 0:
            raise ModelError(f"max_premises: expected >= 0, got {max_premises}")
        keep = keep[:max_premises]
    kept = sorted(keep)
    return kept, [k for k in range(len(premises)) if k not in keep]


def _premise_code(exprs: list, X) -> tuple[str, ...]:
    """Each g_j as a C99 expression in x[0..n-1] of the unit's precision, divisions guarded
    (``fz_quot``: the grades are then undefined), for the closed loop and the exports."""
    from .._ccode import c_expr

    mapping = {s: f"x[{k}]" for k, s in enumerate(X)}
    return tuple(c_expr(e, mapping, unit=True) for e in exprs)


def _vertex_matrices(constant: dict, kept, fixed) -> tuple[np.ndarray, np.ndarray]:
    """A_i, B_i of the 2^p vertex rules: rule bits choose hi or lo per premise."""
    A0, B0 = constant["A"].copy(), constant["B"].copy()
    base = {"A": A0, "B": B0}
    for prem in fixed:
        for M, i, j, a, b in prem.entries:
            base[M][i, j] += a + b * prem.value
    p = len(kept)
    r = 2**p
    A = np.repeat(A0[None], r, axis=0)
    B = np.repeat(B0[None], r, axis=0)
    mats = {"A": A, "B": B}
    for i in range(r):
        for k, prem in enumerate(kept):
            upper = not (i >> (p - 1 - k)) & 1
            z = prem.hi if upper else prem.lo
            for M, a_i, a_j, a, b in prem.entries:
                mats[M][i, a_i, a_j] += a + b * z
    return A, B


def _premise_function(exprs: list, X):
    """(the vectorisable g(x) of the premises, its cacheable source or None); (None, None)
    without premises."""
    import sympy as sp

    if not exprs:
        return None, None
    fn = sp.lambdify(X, list(exprs), "numpy")
    return _cache.portable(fn, len(X)) if _cache.enabled() else (fn, None)


def _ts_model(plant: Plant, A: np.ndarray, B: np.ndarray, kept, fn, code: tuple,
              region_rows: tuple) -> TSModel:
    """The T-S model of the vertex rules: rule bits choose hi (grade F) or lo (grade 1 - F)
    per premise; ``fn`` evaluates the premises g(x), ``code`` is their C."""
    p = len(kept)
    r = 2**p
    grades, rule_names = [], []
    ramps = [Linear(prem.lo, prem.hi) for prem in kept]
    for i in range(r):
        row, label = [], []
        for k, prem in enumerate(kept):
            upper = not (i >> (p - 1 - k)) & 1
            row.append(ramps[k] if upper else Complement(ramps[k]))
            label.append(f"{prem.name}{'+' if upper else '-'}")
        grades.append(tuple(row))
        rule_names.append(" ".join(label) or "single")

    def evaluate(x: np.ndarray) -> np.ndarray:
        x = np.atleast_2d(np.asarray(x, dtype=float))
        if fn is None:
            return np.zeros((x.shape[0], 0))
        cols = [np.broadcast_to(np.asarray(c, dtype=float), (x.shape[0],)) for c in fn(*x.T)]
        return np.column_stack(cols)

    pmap = PremiseMap(names=tuple(prem.expr for prem in kept), code=tuple(code),
                      evaluate=evaluate)
    return TSModel(A, B, tuple(range(p)), tuple(grades), tuple(rule_names), plant.state_names,
                   premise_map=pmap, region=tuple(region_rows),
                   state_units=tuple(getattr(plant, "state_units", ())) or (),
                   input_names=tuple(plant.input_names),
                   input_units=tuple(getattr(plant, "input_units", ())) or ())


# -- check ------------------------------------------------------------------------------------
def check_sector_model(model: TSModel, plant: Plant, region: dict, *, samples: int = 4096,
                       seed: int = 1, tol: float = 1e-9, u_scale: float = 1.0) -> SectorCheck:
    """Compare a sector model with the plant's own equations at random points of ``region``.

    Independent of the construction: the plant's rhs f(t, x, u, 0) (its equations, not the SDC
    split) against A(h) x + B(h) u with h from the model's memberships; and the SDC matrices
    against the blended ones. Pass a region larger than the model's to see where it fails.

    Parameters
    ----------
    region : dict of str -> (lo, hi)
        States not listed are sampled in [-1, 1].
    u_scale : float
        Inputs are sampled uniformly in [-u_scale, u_scale].
    """
    rng = np.random.default_rng(seed)
    names = list(plant.state_names)
    lo = np.array([region.get(k, (-1.0, 1.0))[0] for k in names], dtype=float)
    hi = np.array([region.get(k, (-1.0, 1.0))[1] for k in names], dtype=float)
    X = lo + rng.random((samples, plant.n)) * (hi - lo)
    U = u_scale * (2.0 * rng.random((samples, plant.m)) - 1.0)
    h, _ = model.memberships(X)
    A_h, B_h = model.blend(h)
    rhs_model = np.einsum("kab,kb->ka", A_h, X) + np.einsum("kab,kb->ka", B_h, U)
    d0 = np.zeros(plant.m)
    rhs_plant = np.array([plant.f(0.0, X[k], U[k], d0) for k in range(samples)], dtype=float)
    err = np.max(np.abs(rhs_plant - rhs_model), axis=1)
    rel = err / np.maximum(1.0, np.max(np.abs(rhs_plant), axis=1))
    mat_err = 0.0
    for k in range(min(samples, 512)):
        A_x, B_x = plant.sdc(X[k])
        mat_err = max(mat_err, float(np.max(np.abs(A_x - A_h[k]))),
                      float(np.max(np.abs(B_x - B_h[k]))))
    z = model.premise(X)
    outside = np.zeros(samples, dtype=bool)
    for j, row in enumerate(model.grades[0] if model.r else ()):
        ramp = row.of if isinstance(row, Complement) else row
        outside |= (z[:, j] < ramp.lo) | (z[:, j] > ramp.hi)
    worst = int(np.argmax(rel))
    return SectorCheck(samples=samples, max_rhs_error=float(err.max()),
                       max_rel_rhs_error=float(rel.max()), max_matrix_error=mat_err,
                       outside_fraction=float(outside.mean()), worst_state=X[worst].tolist(),
                       exact=bool(rel.max() <= tol), tol=tol)
