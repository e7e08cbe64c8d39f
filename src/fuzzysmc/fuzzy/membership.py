"""Membership functions with exact derivatives (MATLAB Fuzzy Logic Toolbox naming).

Each membership function is a frozen dataclass with ``value(z)`` and
``derivative(z)`` (vectorised over ``z``) and a numeric encoding
``encode() -> (kind, params, negate)`` that the compiled engine evaluates.
The NumPy formulas here and the compiled scalar ones in
:mod:`fuzzysmc.fuzzy._compiled` are written independently and tested against each
other.

The paper's grade (Section 4)

    M1(x1) = [1 - 1/(1 + exp(-7 (x1 - pi/24)))] / (1 + exp(-7 (x1 + pi/24)))

is ``PSigmoid(a1=7, c1=-pi/24, a2=-7, c2=pi/24)`` because
``1 - sigmf(z; a, c) = sigmf(z; -a, c)``; ``M2 = Complement(M1)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "MembershipFunction",
    "Sigmoid",
    "PSigmoid",
    "DSigmoid",
    "Gaussian",
    "Triangular",
    "Trapezoidal",
    "Linear",
    "Complement",
    "KIND_CODES",
]

#: Integer codes of the compiled encoding (``params`` padded to 4 entries).
KIND_CODES = {
    "sigmf": 0,
    "psigmf": 1,
    "dsigmf": 2,
    "gaussmf": 3,
    "trimf": 4,
    "trapmf": 5,
    "linear": 6,
}
N_PARAMS = 4


def _sig(z: np.ndarray, a: float, c: float) -> np.ndarray:
    # Numerically safe logistic: never overflows for large |a (z - c)|.
    arg = -a * (z - c)
    out = np.empty_like(arg)
    pos = arg >= 0
    e = np.exp(-arg[pos])
    out[pos] = e / (1.0 + e)
    out[~pos] = 1.0 / (1.0 + np.exp(arg[~pos]))
    return out


def _z(z) -> np.ndarray:
    return np.atleast_1d(np.asarray(z, dtype=float))


def _shape_like(result: np.ndarray, z) -> np.ndarray | float:
    return float(result[0]) if np.ndim(z) == 0 else result.reshape(np.shape(z))


class MembershipFunction:
    """Base class: subclasses implement ``_value``, ``_derivative`` and ``encode``."""

    kind: str = ""

    def value(self, z):
        """Membership grade at ``z`` (scalar or array), in [0, 1]."""
        return _shape_like(self._value(_z(z)), z)

    def derivative(self, z):
        """Exact derivative d(grade)/dz at ``z`` (one-sided at kinks of piecewise-linear ones)."""
        return _shape_like(self._derivative(_z(z)), z)

    def __call__(self, z):
        return self.value(z)

    def _value(self, z: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _derivative(self, z: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def _params(self) -> tuple[float, ...]:  # pragma: no cover - abstract
        raise NotImplementedError

    def encode(self) -> tuple[int, np.ndarray, bool]:
        """Numeric encoding for the compiled engine: ``(kind code, params (4,), negate)``."""
        params = np.zeros(N_PARAMS)
        p = self._params()
        params[: len(p)] = p
        return KIND_CODES[self.kind], params, False

    def to_dict(self) -> dict:
        """Config-style description (``{"type": ..., "params": [...]}``)."""
        return {"type": self.kind, "params": list(self._params())}


@dataclass(frozen=True)
class Sigmoid(MembershipFunction):
    """``sigmf``: 1 / (1 + exp(-a (z - c)))."""

    a: float
    c: float
    kind = "sigmf"

    def _value(self, z):
        return _sig(z, self.a, self.c)

    def _derivative(self, z):
        s = _sig(z, self.a, self.c)
        return self.a * s * (1.0 - s)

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

    def _value(self, z):
        return _sig(z, self.a1, self.c1) * _sig(z, self.a2, self.c2)

    def _derivative(self, z):
        s1, s2 = _sig(z, self.a1, self.c1), _sig(z, self.a2, self.c2)
        return self.a1 * s1 * (1 - s1) * s2 + s1 * self.a2 * s2 * (1 - s2)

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

    def _value(self, z):
        return np.clip(_sig(z, self.a1, self.c1) - _sig(z, self.a2, self.c2), 0.0, 1.0)

    def _derivative(self, z):
        s1, s2 = _sig(z, self.a1, self.c1), _sig(z, self.a2, self.c2)
        raw = s1 - s2
        d = self.a1 * s1 * (1 - s1) - self.a2 * s2 * (1 - s2)
        return np.where((raw > 0.0) & (raw < 1.0), d, 0.0)

    def _params(self):
        return (self.a1, self.c1, self.a2, self.c2)


@dataclass(frozen=True)
class Gaussian(MembershipFunction):
    """``gaussmf``: exp(-(z - c)^2 / (2 sigma^2))."""

    sigma: float
    c: float
    kind = "gaussmf"

    def __post_init__(self):
        if not self.sigma > 0:
            raise ValueError(f"gaussmf: sigma must be > 0, got {self.sigma}")

    def _value(self, z):
        return np.exp(-((z - self.c) ** 2) / (2 * self.sigma**2))

    def _derivative(self, z):
        return -(z - self.c) / self.sigma**2 * self._value(z)

    def _params(self):
        return (self.sigma, self.c)


@dataclass(frozen=True)
class Triangular(MembershipFunction):
    """``trimf``: triangle with feet a, c and peak b (a <= b <= c)."""

    a: float
    b: float
    c: float
    kind = "trimf"

    def __post_init__(self):
        if not (self.a <= self.b <= self.c) or self.a == self.c:
            raise ValueError(f"trimf: need a <= b <= c and a < c, got {self._params()}")

    def _value(self, z):
        a, b, c = self.a, self.b, self.c
        up = (z - a) / (b - a) if b > a else np.where(z >= b, 1.0, 0.0)
        down = (c - z) / (c - b) if c > b else np.where(z <= b, 1.0, 0.0)
        return np.clip(np.minimum(up, down), 0.0, 1.0)

    def _derivative(self, z):
        a, b, c = self.a, self.b, self.c
        d = np.zeros_like(z)
        if b > a:
            d = np.where((z >= a) & (z < b), 1.0 / (b - a), d)
        if c > b:
            d = np.where((z >= b) & (z < c), -1.0 / (c - b), d)
        return d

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

    def __post_init__(self):
        if not (self.a <= self.b <= self.c <= self.d) or self.a == self.d:
            raise ValueError(f"trapmf: need a <= b <= c <= d and a < d, got {self._params()}")

    def _value(self, z):
        a, b, c, d = self.a, self.b, self.c, self.d
        up = (z - a) / (b - a) if b > a else np.where(z >= b, 1.0, 0.0)
        down = (d - z) / (d - c) if d > c else np.where(z <= c, 1.0, 0.0)
        return np.clip(np.minimum(np.minimum(up, down), 1.0), 0.0, 1.0)

    def _derivative(self, z):
        a, b, c, d = self.a, self.b, self.c, self.d
        out = np.zeros_like(z)
        if b > a:
            out = np.where((z >= a) & (z < b), 1.0 / (b - a), out)
        if d > c:
            out = np.where((z >= c) & (z < d), -1.0 / (d - c), out)
        return out

    def _params(self):
        return (self.a, self.b, self.c, self.d)


@dataclass(frozen=True)
class Linear(MembershipFunction):
    """Linear ramp (lo -> 0, hi -> 1), clipped to [0, 1]: the sector-nonlinearity grade."""

    lo: float
    hi: float
    kind = "linear"

    def __post_init__(self):
        if not self.hi != self.lo:
            raise ValueError(f"linear: need lo != hi, got {self.lo}, {self.hi}")

    def _value(self, z):
        return np.clip((z - self.lo) / (self.hi - self.lo), 0.0, 1.0)

    def _derivative(self, z):
        t = (z - self.lo) / (self.hi - self.lo)
        return np.where((t >= 0.0) & (t < 1.0), 1.0 / (self.hi - self.lo), 0.0)

    def _params(self):
        return (self.lo, self.hi)


@dataclass(frozen=True)
class Complement(MembershipFunction):
    """Complement of another grade: 1 - M(z) (the paper's M2 = 1 - M1)."""

    of: MembershipFunction

    @property
    def kind(self) -> str:  # type: ignore[override]
        return self.of.kind

    def _value(self, z):
        return 1.0 - self.of._value(z)

    def _derivative(self, z):
        return -self.of._derivative(z)

    def encode(self) -> tuple[int, np.ndarray, bool]:
        code, params, negate = self.of.encode()
        return code, params, not negate

    def to_dict(self) -> dict:
        return {"type": "complement", "of": self.of.to_dict()}


#: Constructors by config name, with the parameter names each takes.
CONSTRUCTORS = {
    "sigmf": (Sigmoid, ("a", "c")),
    "psigmf": (PSigmoid, ("a1", "c1", "a2", "c2")),
    "dsigmf": (DSigmoid, ("a1", "c1", "a2", "c2")),
    "gaussmf": (Gaussian, ("sigma", "c")),
    "trimf": (Triangular, ("a", "b", "c")),
    "trapmf": (Trapezoidal, ("a", "b", "c", "d")),
    "linear": (Linear, ("lo", "hi")),
}
