"""Membership functions with exact derivatives (MATLAB Fuzzy Logic Toolbox naming).

``MEMBERSHIP_KINDS`` is the one registry of membership kinds (scipy ``METHODS`` style): each entry carries
the parameter names, a parameter check, the NumPy grade and derivative, and the C form of both
that the compiled engine and the exported controllers paste in (:mod:`fuzzysmc.sim._cgen`).
Every class below evaluates through its registry entry, so a kind is written in exactly two
forms (NumPy and C, in one place), tested against each other. Adding a kind is one entry plus
its tests (docs/architecture.md).

The paper's grade (Section 4)

    M1(x1) = [1 - 1/(1 + exp(-7 (x1 - pi/24)))] / (1 + exp(-7 (x1 + pi/24)))

is ``PSigmoid(a1=7, c1=-pi/24, a2=-7, c2=pi/24)`` because
``1 - sigmf(z; a, c) = sigmf(z; -a, c)``; ``M2 = Complement(M1)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .._registry import lookup

__all__ = [
    "MembershipKind",
    "MEMBERSHIP_KINDS",
    "get_kind",
    "MembershipFunction",
    "Sigmoid",
    "PSigmoid",
    "DSigmoid",
    "Gaussian",
    "Triangular",
    "Trapezoidal",
    "Linear",
    "Complement",
    "Membership",
    "make_membership",
    "N_PARAMS",
]

#: every kind's parameters are stored padded to this many entries in the compiled engine
N_PARAMS = 4


@dataclass(frozen=True)
class MembershipKind:
    """One registry entry.

    Attributes
    ----------
    name : str
        Config name (``type = "..."``).
    params : tuple of str
        Parameter names, in order (at most :data:`N_PARAMS`).
    value, derivative : callable
        ``f(z, *params) -> ndarray`` on a 1-D float array z.
    c_code : str
        C statements that set ``g`` (grade) and ``dg`` (derivative) from ``double z`` and the
        parameters ``p[0] .. p[3]`` (``const double *p``); may call ``fz_sig(z, a, c)``.
    check : callable
        ``check(*params)`` raising ValueError for invalid parameters.
    doc : str
        One line for the docs.
    bounds : callable or None
        ``bounds(lo, hi, *params) -> (gmin, gmax)``: proved bounds of the grade on each interval
        [lo_k, hi_k] (arrays), for the membership-shape-dependent relaxations; None: unknown
        (the grade is then only known to lie in [0, 1]).
    slope : callable or None
        ``slope(lo, hi, *params) -> float``: a proved bound on |dM/dz| for every z in [lo, hi]
        (inf for a jump inside it), for the region-of-attraction proofs that bound the grade
        rates h'; None: unknown (inf).
    """

    name: str
    params: tuple[str, ...]
    value: Callable
    derivative: Callable
    c_code: str
    check: Callable
    doc: str
    bounds: Callable | None = None
    slope: Callable | None = None


def _sig(z: np.ndarray, a: float, c: float) -> np.ndarray:
    """Numerically safe logistic 1 / (1 + exp(-a (z - c))): never overflows."""
    arg = -a * (z - c)
    out = np.empty_like(arg)
    pos = arg >= 0
    e = np.exp(-arg[pos])
    out[pos] = e / (1.0 + e)
    out[~pos] = 1.0 / (1.0 + np.exp(arg[~pos]))
    return out


#: the C twin of :func:`_sig`, part of every generated source (same branch, same operations)
def sigmoid_c() -> str:
    """C of ``fz_sig``, the overflow-free logistic the sigmoid kinds' C calls
    (``csrc/fz_sigmoid.h``, the C form of :func:`_sig`)."""
    from .._ccode import fixed_c

    return fixed_c("fz_sigmoid.h")


def _ok(*_):
    return None


def _sigmf_d(z, a, c):
    s = _sig(z, a, c)
    return a * s * (1.0 - s)


def _psigmf(z, a1, c1, a2, c2):
    return _sig(z, a1, c1) * _sig(z, a2, c2)


def _psigmf_d(z, a1, c1, a2, c2):
    s1, s2 = _sig(z, a1, c1), _sig(z, a2, c2)
    return a1 * s1 * (1 - s1) * s2 + s1 * a2 * s2 * (1 - s2)


def _dsigmf(z, a1, c1, a2, c2):
    return np.clip(_sig(z, a1, c1) - _sig(z, a2, c2), 0.0, 1.0)


def _dsigmf_d(z, a1, c1, a2, c2):
    s1, s2 = _sig(z, a1, c1), _sig(z, a2, c2)
    raw = s1 - s2
    d = a1 * s1 * (1 - s1) - a2 * s2 * (1 - s2)
    return np.where((raw > 0.0) & (raw < 1.0), d, 0.0)


def _gaussmf(z, sigma, c):
    return np.exp(-((z - c) ** 2) / (2 * sigma**2))


def _gaussmf_d(z, sigma, c):
    return -(z - c) / sigma**2 * _gaussmf(z, sigma, c)


def _gauss_check(sigma, c):
    if not sigma > 0:
        raise ValueError(f"gaussmf: sigma must be > 0, got {sigma}")


def _ramp_up(z, a, b):
    return (z - a) / (b - a) if b > a else np.where(z >= b, 1.0, 0.0)


def _ramp_down(z, c, d):
    return (d - z) / (d - c) if d > c else np.where(z <= c, 1.0, 0.0)


def _trapmf(z, a, b, c, d):
    return np.clip(np.minimum(np.minimum(_ramp_up(z, a, b), _ramp_down(z, c, d)), 1.0), 0.0, 1.0)


def _trapmf_d(z, a, b, c, d):
    out = np.zeros_like(z)
    if b > a:
        out = np.where((z >= a) & (z < b), 1.0 / (b - a), out)
    if d > c:
        out = np.where((z >= c) & (z < d), -1.0 / (d - c), out)
    return out


def _trap_check(a, b, c, d):
    if not (a <= b <= c <= d) or a == d:
        raise ValueError(f"trapmf: need a <= b <= c <= d and a < d, got {(a, b, c, d)}")


def _tri_check(a, b, c):
    if not (a <= b <= c) or a == c:
        raise ValueError(f"trimf: need a <= b <= c and a < c, got {(a, b, c)}")


def _linear(z, lo, hi):
    return np.clip((z - lo) / (hi - lo), 0.0, 1.0)


def _linear_d(z, lo, hi):
    t = (z - lo) / (hi - lo)
    return np.where((t >= 0.0) & (t < 1.0), 1.0 / (hi - lo), 0.0)


def _linear_check(lo, hi):
    if not hi != lo:
        raise ValueError(f"linear: need lo != hi, got {lo}, {hi}")


def _c_trapezoid(feet: str) -> str:
    """C of trapmf with the four corners read as ``feet`` (trimf repeats its peak)."""
    return f"""{{
    fz_real a = {feet};
    fz_real up = b > a ? (z - a) / (b - a) : (z >= b ? FZ_R(1.0) : FZ_R(0.0));
    fz_real down = d > c ? (d - z) / (d - c) : (z <= c ? FZ_R(1.0) : FZ_R(0.0));
    fz_real v = up < down ? up : down;
    v = v < FZ_R(1.0) ? v : FZ_R(1.0);
    g = v > FZ_R(0.0) ? v : FZ_R(0.0);
    dg = FZ_R(0.0);
    if (b > a && z >= a && z < b) dg = FZ_R(1.0) / (b - a);
    if (d > c && z >= c && z < d) dg = -FZ_R(1.0) / (d - c);
}}"""


# -- proved bounds on intervals (membership-shape-dependent relaxations) ----------------------
#: outward rounding of the bounds: values are computed in floating point, and the mode of a
#: psigmf is found by bisection (its value there is below the true maximum by O(step^2))
_PAD_LOW, _PAD_HIGH = 1e-12, 1e-9


def _padded(gmin, gmax):
    return np.clip(gmin - _PAD_LOW, 0.0, 1.0), np.clip(gmax + _PAD_HIGH, 0.0, 1.0)


def _monotone_bounds(f):
    """Bounds of a monotone grade: its values at the ends."""
    def bounds(lo, hi, *p):
        a, b = f(lo, *p), f(hi, *p)
        return _padded(np.minimum(a, b), np.maximum(a, b))
    return bounds


def _unimodal_bounds(f, mode):
    """Bounds of a quasi-concave grade with maximum at ``mode(*p)``: the minimum at an end, the
    maximum at the mode clipped to the interval."""
    def bounds(lo, hi, *p):
        m = mode(*p)
        gmin = np.minimum(f(lo, *p), f(hi, *p))
        return _padded(gmin, f(np.clip(m, lo, hi), *p))
    return bounds


def _psigmf_mode(a1, c1, a2, c2) -> float:
    """The maximiser of sigmf(z; a1, c1) sigmf(z; a2, c2) for a1 a2 < 0: the zero of the
    decreasing (log-concave) d/dz log = a1 (1 - s1) + a2 (1 - s2), by bisection."""
    def slope(z):
        return a1 * (1.0 - _sig(np.array([z]), a1, c1)[0]) + a2 * (1.0 - _sig(np.array([z]), a2, c2)[0])

    span = abs(c1) + abs(c2) + 50.0 / min(abs(a1), abs(a2)) + 1.0
    lo, hi = -span, span
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if slope(mid) > 0:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def _psigmf_bounds(lo, hi, a1, c1, a2, c2):
    if a1 * a2 >= 0:  # both factors move the same way: monotone
        return _monotone_bounds(_psigmf)(lo, hi, a1, c1, a2, c2)
    return _unimodal_bounds(_psigmf, lambda *p: _psigmf_mode(*p))(lo, hi, a1, c1, a2, c2)


def _dsigmf_bounds(lo, hi, a1, c1, a2, c2):
    """Interval arithmetic on sigmf - sigmf (each monotone), clipped to [0, 1]."""
    s1a, s1b = _sig(lo, a1, c1), _sig(hi, a1, c1)
    s2a, s2b = _sig(lo, a2, c2), _sig(hi, a2, c2)
    gmin = np.minimum(s1a, s1b) - np.maximum(s2a, s2b)
    gmax = np.maximum(s1a, s1b) - np.minimum(s2a, s2b)
    return _padded(np.clip(gmin, 0.0, 1.0), np.clip(gmax, 0.0, 1.0))


def _trapezoid_bounds(lo, hi, a, b, c, d):
    f = _trapmf
    gmin = np.minimum(f(lo, a, b, c, d), f(hi, a, b, c, d))
    gmax = np.maximum(f(np.clip(b, lo, hi), a, b, c, d), f(np.clip(c, lo, hi), a, b, c, d))
    return _padded(gmin, gmax)


def _sig_slope(lo, hi, a, c):
    """|d/dz sigmf| = |a| s (1 - s) <= |a| / 4 everywhere."""
    return abs(a) / 4.0


def _two_sig_slope(lo, hi, a1, c1, a2, c2):
    """psigmf' = s1' s2 + s1 s2' and dsigmf' = s1' - s2' (clipped: 0 or the same): both
    <= |a1| / 4 + |a2| / 4 everywhere, since 0 <= s <= 1."""
    return abs(a1) / 4.0 + abs(a2) / 4.0


def _gauss_slope(lo, hi, sigma, c):
    """|e / sigma^2| exp(-e^2 / (2 sigma^2)) is largest at |e| = sigma: exp(-1/2) / sigma."""
    return float(np.exp(-0.5)) / abs(sigma)


def _ramp_slope(lo, hi, *sides):
    """Piecewise linear, sides (start, end): the steepest side that meets [lo, hi],
    1 / (end - start); a zero-width side inside [lo, hi] is a jump (inf), outside it is not
    seen."""
    worst = 0.0
    for start, end in sides:
        if end > start and start < hi and end > lo:
            worst = max(worst, 1.0 / (end - start))
        elif end <= start and lo <= start <= hi:
            worst = np.inf
    return worst


MEMBERSHIP_KINDS: dict[str, MembershipKind] = {
    "sigmf": MembershipKind(
        "sigmf", ("a", "c"), _sig, _sigmf_d,
        "{ fz_real s = fz_sig(z, p[0], p[1]); g = s; dg = p[0] * s * (FZ_R(1.0) - s); }", _ok,
        "1 / (1 + exp(-a (z - c)))", _monotone_bounds(_sig), _sig_slope),
    "psigmf": MembershipKind(
        "psigmf", ("a1", "c1", "a2", "c2"), _psigmf, _psigmf_d,
        "{ fz_real s1 = fz_sig(z, p[0], p[1]), s2 = fz_sig(z, p[2], p[3]); g = s1 * s2;"
        " dg = p[0] * s1 * (FZ_R(1.0) - s1) * s2 + s1 * p[2] * s2 * (FZ_R(1.0) - s2); }", _ok,
        "sigmf(z; a1, c1) sigmf(z; a2, c2)", _psigmf_bounds, _two_sig_slope),
    "dsigmf": MembershipKind(
        "dsigmf", ("a1", "c1", "a2", "c2"), _dsigmf, _dsigmf_d,
        "{ fz_real s1 = fz_sig(z, p[0], p[1]), s2 = fz_sig(z, p[2], p[3]);"
        " fz_real raw = s1 - s2;"
        " fz_real dd = p[0] * s1 * (FZ_R(1.0) - s1) - p[2] * s2 * (FZ_R(1.0) - s2);"
        " if (raw <= FZ_R(0.0)) { g = FZ_R(0.0); dg = FZ_R(0.0); }"
        " else if (raw >= FZ_R(1.0)) { g = FZ_R(1.0); dg = FZ_R(0.0); }"
        " else { g = raw; dg = dd; } }", _ok,
        "sigmf(z; a1, c1) - sigmf(z; a2, c2), clipped to [0, 1]", _dsigmf_bounds,
        _two_sig_slope),
    "gaussmf": MembershipKind(
        "gaussmf", ("sigma", "c"), _gaussmf, _gaussmf_d,
        "{ fz_real e = z - p[1]; g = fz_exp(-(e * e) / (FZ_R(2.0) * p[0] * p[0]));"
        " dg = -e / (p[0] * p[0]) * g; }", _gauss_check, "exp(-(z - c)^2 / (2 sigma^2))",
        _unimodal_bounds(_gaussmf, lambda sigma, c: c), _gauss_slope),
    "trimf": MembershipKind(
        "trimf", ("a", "b", "c"), lambda z, a, b, c: _trapmf(z, a, b, b, c),
        lambda z, a, b, c: _trapmf_d(z, a, b, b, c),
        _c_trapezoid("p[0], b = p[1], c = p[1], d = p[2]"), _tri_check,
        "triangle with feet a, c and peak b",
        lambda lo, hi, a, b, c: _trapezoid_bounds(lo, hi, a, b, b, c),
        lambda lo, hi, a, b, c: _ramp_slope(lo, hi, (a, b), (b, c))),
    "trapmf": MembershipKind(
        "trapmf", ("a", "b", "c", "d"), _trapmf, _trapmf_d,
        _c_trapezoid("p[0], b = p[1], c = p[2], d = p[3]"), _trap_check,
        "trapezoid with feet a, d and shoulders b, c", _trapezoid_bounds,
        lambda lo, hi, a, b, c, d: _ramp_slope(lo, hi, (a, b), (c, d))),
    "linear": MembershipKind(
        "linear", ("lo", "hi"), _linear, _linear_d,
        "{ fz_real t = (z - p[0]) / (p[1] - p[0]);"
        " g = t < FZ_R(0.0) ? FZ_R(0.0) : (t > FZ_R(1.0) ? FZ_R(1.0) : t);"
        " dg = (t >= FZ_R(0.0) && t < FZ_R(1.0)) ? FZ_R(1.0) / (p[1] - p[0]) : FZ_R(0.0); }",
        _linear_check,
        "(z - lo) / (hi - lo) clipped to [0, 1] (the sector-nonlinearity grade)",
        _monotone_bounds(_linear),
        lambda lo, hi, p0, p1: _ramp_slope(lo, hi, (min(p0, p1), max(p0, p1)))),
}


def get_kind(name: str) -> MembershipKind:
    """The registry entry ``name``; InputError naming the valid ones otherwise."""
    return lookup(MEMBERSHIP_KINDS, name, "membership type", also=("complement",))


def _g(v: float) -> str:
    text = f"{float(v):.4g}"
    return "0" if text == "-0" else text


def _z(z) -> np.ndarray:
    return np.atleast_1d(np.asarray(z, dtype=float))


def _shape_like(result: np.ndarray, z) -> np.ndarray | float:
    return float(result[0]) if np.ndim(z) == 0 else result.reshape(np.shape(z))


class MembershipFunction:
    """A membership function: a registry kind with parameters (or a complement of one)."""

    kind: str = ""

    def value(self, z):
        """Membership grade at ``z`` (scalar or array), in [0, 1]."""
        return _shape_like(self._value(_z(z)), z)

    def derivative(self, z):
        """Exact derivative d(grade)/dz at ``z`` (one-sided at kinks of piecewise-linear ones)."""
        return _shape_like(self._derivative(_z(z)), z)

    def __call__(self, z):
        return self.value(z)

    def _params(self) -> tuple[float, ...]:  # pragma: no cover - abstract
        raise NotImplementedError

    def _value(self, z: np.ndarray) -> np.ndarray:
        return MEMBERSHIP_KINDS[self.kind].value(z, *self._params())

    def _derivative(self, z: np.ndarray) -> np.ndarray:
        return MEMBERSHIP_KINDS[self.kind].derivative(z, *self._params())

    def __post_init__(self):
        MEMBERSHIP_KINDS[self.kind].check(*self._params())

    def encode(self) -> tuple[str, np.ndarray, bool]:
        """For the compiled engine: ``(kind name, params (4,), negate)``."""
        params = np.zeros(N_PARAMS)
        p = self._params()
        params[: len(p)] = p
        return self.kind, params, False

    def to_dict(self) -> dict:
        """Config-style description (``{"type": ..., "params": [...]}``)."""
        return {"type": self.kind, "params": list(self._params())}

    def bounds(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        """Proved (outward-rounded) bounds of the grade on each interval [lo_k, hi_k]
        (:attr:`MembershipKind.bounds`); [0, 1] when the kind gives none."""
        lo, hi = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        kind = MEMBERSHIP_KINDS.get(self.kind)
        if kind is None or kind.bounds is None:
            return np.zeros(lo.shape), np.ones(lo.shape)
        return kind.bounds(lo, hi, *self._params())

    def slope(self, lo: float = -np.inf, hi: float = np.inf) -> float:
        """A proved bound on |dM/dz| for every z in [lo, hi] (:attr:`MembershipKind.slope`;
        inf when the kind gives none)."""
        kind = MEMBERSHIP_KINDS.get(self.kind)
        if kind is None or kind.slope is None:
            return float("inf")
        return float(kind.slope(float(lo), float(hi), *self._params()))

    def describe(self) -> str:
        """One line, e.g. ``psigmf(a1=-2, c1=-0.5236, a2=2, c2=0.5236)``."""
        names = MEMBERSHIP_KINDS[self.kind].params
        return f"{self.kind}(" + ", ".join(f"{n}={_g(v)}" for n, v in zip(
            names, self._params(), strict=True)) + ")"


@dataclass(frozen=True)
class Sigmoid(MembershipFunction):
    """``sigmf``: 1 / (1 + exp(-a (z - c)))."""

    a: float
    c: float
    kind = "sigmf"

    def _params(self):
        return (self.a, self.c)


@dataclass(frozen=True)
class PSigmoid(MembershipFunction):
    """``psigmf``: product of two sigmoids, sigmf(z; a1, c1) * sigmf(z; a2, c2)."""

    a1: float
    c1: float
    a2: float
    c2: float
    kind = "psigmf"

    def _params(self):
        return (self.a1, self.c1, self.a2, self.c2)


@dataclass(frozen=True)
class DSigmoid(MembershipFunction):
    """``dsigmf``: difference of two sigmoids, sigmf(z; a1, c1) - sigmf(z; a2, c2), clipped at 0."""

    a1: float
    c1: float
    a2: float
    c2: float
    kind = "dsigmf"

    def _params(self):
        return (self.a1, self.c1, self.a2, self.c2)


@dataclass(frozen=True)
class Gaussian(MembershipFunction):
    """``gaussmf``: exp(-(z - c)^2 / (2 sigma^2))."""

    sigma: float
    c: float
    kind = "gaussmf"

    def _params(self):
        return (self.sigma, self.c)


@dataclass(frozen=True)
class Triangular(MembershipFunction):
    """``trimf``: triangle with feet a, c and peak b (a <= b <= c)."""

    a: float
    b: float
    c: float
    kind = "trimf"

    def _params(self):
        return (self.a, self.b, self.c)


@dataclass(frozen=True)
class Trapezoidal(MembershipFunction):
    """``trapmf``: trapezoid with feet a, d and shoulders b, c (a <= b <= c <= d)."""

    a: float
    b: float
    c: float
    d: float
    kind = "trapmf"

    def _params(self):
        return (self.a, self.b, self.c, self.d)


@dataclass(frozen=True)
class Linear(MembershipFunction):
    """Linear ramp (lo -> 0, hi -> 1), clipped to [0, 1]: the sector-nonlinearity grade."""

    lo: float
    hi: float
    kind = "linear"

    def _params(self):
        return (self.lo, self.hi)


@dataclass(frozen=True)
class Complement(MembershipFunction):
    """Complement of another grade: 1 - M(z) (the paper's M2 = 1 - M1)."""

    of: MembershipFunction

    def __post_init__(self):
        pass

    @property
    def kind(self) -> str:  # type: ignore[override]
        return self.of.kind

    def _value(self, z):
        return 1.0 - self.of._value(z)

    def _derivative(self, z):
        return -self.of._derivative(z)

    def encode(self) -> tuple[str, np.ndarray, bool]:
        name, params, negate = self.of.encode()
        return name, params, not negate

    def to_dict(self) -> dict:
        return {"type": "complement", "of": self.of.to_dict()}

    def bounds(self, lo, hi) -> tuple[np.ndarray, np.ndarray]:
        gmin, gmax = self.of.bounds(lo, hi)
        return 1.0 - gmax, 1.0 - gmin

    def slope(self, lo: float = -np.inf, hi: float = np.inf) -> float:
        return self.of.slope(lo, hi)

    def describe(self) -> str:
        return f"1 - {self.of.describe()}"


@dataclass(frozen=True)
class Membership(MembershipFunction):
    """Any registry kind by name, with its parameters (what a config builds for a kind without
    a named class, e.g. one added to :data:`MEMBERSHIP_KINDS`)."""

    name: str
    params: tuple

    def __post_init__(self):
        get_kind(self.name).check(*self.params)

    @property
    def kind(self) -> str:  # type: ignore[override]
        return self.name

    def _params(self):
        return tuple(self.params)


#: the named classes of the built-in kinds (conveniences: every kind works by name alone)
NAMED = {cls.kind: cls for cls in (Sigmoid, PSigmoid, DSigmoid, Gaussian, Triangular,
                                    Trapezoidal, Linear)}


def make_membership(name: str, params) -> MembershipFunction:
    """The membership function of kind ``name`` with ``params`` (ValueError when invalid)."""
    entry = get_kind(name)
    params = tuple(float(v) for v in params)
    if len(params) != len(entry.params):
        raise ValueError(f"{name} takes {len(entry.params)} parameters "
                         f"[{', '.join(entry.params)}], got {len(params)}")
    cls = NAMED.get(name)
    return cls(*params) if cls is not None else Membership(name, params)
