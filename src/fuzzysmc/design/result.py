"""Design options and results (frozen dataclasses), with JSON save/load."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .._io import write_json_atomic
from ..errors import ConfigError

__all__ = ["DesignOptions", "Certificate", "DesignResult", "METHODS", "OBJECTIVES", "RELAXATIONS"]

METHODS = ("corrected", "paper")
OBJECTIVES = ("margin", "decay", "condition")
RELAXATIONS = ("tanaka-wang", "tuan")


@dataclass(frozen=True)
class DesignOptions:
    """Options of an LMI design (the ``[design]`` config section).

    Attributes
    ----------
    method : {"corrected", "paper"}
    objective : {"margin", "decay", "condition"}
        ``margin``: maximise t in "every LMI <= -t I" (LMI Lab ``feasp`` style);
        ``decay``: maximise the decay rate alpha by bisection; ``condition``: minimise the
        condition number bound kappa (I <= X <= kappa I) at margin ``min_margin``.
    relaxation : {"tanaka-wang", "tuan"}
        Double-sum relaxation of the corrected conditions.
    alpha : float
        Decay rate in the corrected conditions (``margin``/``condition`` objectives).
    solver : str
        ``clarabel`` (default), ``scs``, ``cvxopt`` or ``mosek``.
    trace_bound : float
        Normalisation trace(X) <= trace_bound (bounded margin problem).
    x_min : float
        Normalisation X >= x_min I (excludes the trivial X = 0).
    min_margin : float
        A solver margin t* at or below this is not accepted as feasible; far above solver
        tolerances (~1e-8).
    cert_tol : float
        Relative tolerance of the independent recheck: every LMI's largest eigenvalue must be
        below -cert_tol * scale, with scale the largest LMI norm.
    grid_resolution : int
        Simplex lattice resolution used by the certificate.
    gain_bound : float
        Corrected/PDC conditions only: ||F_j|| <= gain_bound for every j (an LMI); with
        x_min >= 1 this bounds the PDC gains ||K_j|| = ||F_j X^-1|| <= gain_bound. inf: none.
    condition_margin : float
        Margin imposed by the ``condition`` objective (X >= I there, so margins are O(1)).
    alpha_max : float
        Upper end of the decay-rate bisection.
    bisection_steps : int
    """

    method: str = "corrected"
    objective: str = "margin"
    relaxation: str = "tanaka-wang"
    alpha: float = 0.0
    solver: str = "clarabel"
    trace_bound: float = 100.0
    x_min: float = 1e-3
    min_margin: float = 1e-6
    cert_tol: float = 1e-7
    grid_resolution: int = 50
    condition_margin: float = 1.0
    gain_bound: float = float("inf")
    alpha_max: float = 20.0
    bisection_steps: int = 14

    def __post_init__(self):
        for name, allowed in (
            ("method", METHODS),
            ("objective", OBJECTIVES),
            ("relaxation", RELAXATIONS),
        ):
            if getattr(self, name) not in allowed:
                raise ConfigError(
                    f"unknown value {getattr(self, name)!r}; expected one of {', '.join(allowed)}",
                    key=f"design.{name}",
                )
        for name in ("trace_bound", "x_min", "min_margin", "cert_tol", "alpha_max", "condition_margin",
                     "gain_bound"):
            if not float(getattr(self, name)) > 0:
                raise ConfigError("expected a number > 0", key=f"design.{name}")
        if self.alpha < 0:
            raise ConfigError("expected a number >= 0", key="design.alpha")
        for name in ("grid_resolution", "bisection_steps"):
            if int(getattr(self, name)) < 1:
                raise ConfigError("expected an integer >= 1", key=f"design.{name}")


@dataclass(frozen=True)
class Certificate:
    """Independent NumPy recheck of a design (never computed by the solver).

    Attributes
    ----------
    max_lmi_eig : float
        Largest eigenvalue over every LMI block at the returned point (must be < 0).
    lmi_scale : float
        Largest spectral norm over the LMI blocks (scale of the tolerance).
    min_X_eig : float
        Smallest eigenvalue of X (corrected) or Q (paper).
    min_sv_B : float
        Smallest singular value of B(h) over the simplex grid.
    min_sv_CB : float
        Smallest singular value of C(h) B(h) over the grid (must be > 0: P-1 of the paper).
    sliding_max_real_eig : float
        Largest real part of the frozen-h reduced sliding dynamics over the grid.
    blended_max_eig : float or None
        Corrected method: largest eigenvalue of sym(A(h) X + B(h) F(h)) + 2 alpha X over the
        grid (the condition itself, independent of the relaxation). None for the paper method.
    grid_points : int
    passed : bool
    reasons : list of str
        Why the recheck failed (empty when passed).
    """

    max_lmi_eig: float
    lmi_scale: float
    min_X_eig: float
    min_sv_B: float
    min_sv_CB: float
    sliding_max_real_eig: float
    blended_max_eig: float | None
    grid_points: int
    passed: bool
    reasons: tuple[str, ...] = ()

    def to_dict(self) -> dict:
        d = dict(self.__dict__)
        d["reasons"] = list(self.reasons)
        return d


@dataclass(frozen=True, eq=False)
class DesignResult:
    """Outcome of an LMI design.

    Attributes
    ----------
    method, objective, relaxation, solver : str
    status : str
        cvxpy's solver status (``optimal``, ``infeasible``, ``optimal_inaccurate``, ...).
    verdict : {"certified", "infeasible", "uncertified"}
    margin : float
        Best t* in "every LMI <= -t I" (nan when the solver failed).
    alpha : float
        Decay rate used (the maximised one for ``objective = "decay"``).
    X : ndarray (n, n)
        Corrected: X > 0. Paper: Q.
    P : ndarray (n, n)
        X^-1 (Q^-1 for the paper method).
    F : ndarray (r, m, n) or None
        Corrected method's F_j.
    G, W : ndarray (n, n)
        Surface C(h) = (B^T G B)^-1 B^T W.
    A, B : ndarray
        The model the design was made for, (r, n, n), (r, n, m).
    certificate : Certificate or None
    diagnosis : list of str
        Human-readable reasons (e.g. why LMI (6) is impossible).
    timings : dict
    """

    method: str
    objective: str
    relaxation: str
    solver: str
    status: str
    verdict: str
    margin: float
    alpha: float
    X: np.ndarray
    P: np.ndarray
    F: np.ndarray | None
    G: np.ndarray
    W: np.ndarray
    A: np.ndarray
    B: np.ndarray
    certificate: Certificate | None
    diagnosis: tuple[str, ...] = ()
    extra: dict = field(default_factory=dict)
    timings: dict = field(default_factory=dict)

    @property
    def certified(self) -> bool:
        """True only when the independent recheck passed."""
        return self.verdict == "certified"

    def to_dict(self, *, timings: bool = True) -> dict:
        """JSON-ready dictionary (matrices as nested lists)."""
        key = "Q" if self.method == "paper" else "X"
        d = {
            "method": self.method,
            "objective": self.objective,
            "relaxation": self.relaxation,
            "verdict": self.verdict,
            "margin": _num(self.margin),
            "alpha": self.alpha,
            "solver": self.solver,
            "status": self.status,
            key: self.X.tolist(),
            "P": self.P.tolist(),
            "F": None if self.F is None else [f.tolist() for f in self.F],
            "G": self.G.tolist(),
            "W": self.W.tolist(),
            "model": {"A": self.A.tolist(), "B": self.B.tolist()},
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "diagnosis": list(self.diagnosis),
            "extra": self.extra,
        }
        if timings:
            d["timings"] = self.timings
        return d

    def save(self, path: str | os.PathLike) -> None:
        """Write the design as JSON, atomically (temporary file + rename)."""
        write_json_atomic(path, self.to_dict())

    @classmethod
    def from_dict(cls, d: dict, *, source: str = "design") -> DesignResult:
        """Inverse of :meth:`to_dict`; raises :class:`ConfigError` naming the missing key."""
        try:
            method = d["method"]
            X = np.array(d["Q" if method == "paper" else "X"], dtype=float)
            cert = d.get("certificate")
            certificate = None
            if cert is not None:
                cert = dict(cert)
                cert["reasons"] = tuple(cert.get("reasons", ()))
                certificate = Certificate(**cert)
            F = d.get("F")
            return cls(
                method=method,
                objective=d.get("objective", "margin"),
                relaxation=d.get("relaxation", "tanaka-wang"),
                solver=d["solver"],
                status=d["status"],
                verdict=d["verdict"],
                margin=float("nan") if d["margin"] is None else float(d["margin"]),
                alpha=float(d.get("alpha", 0.0)),
                X=X,
                P=np.array(d["P"], dtype=float),
                F=None if F is None else np.array(F, dtype=float),
                G=np.array(d["G"], dtype=float),
                W=np.array(d["W"], dtype=float),
                A=np.array(d["model"]["A"], dtype=float),
                B=np.array(d["model"]["B"], dtype=float),
                certificate=certificate,
                diagnosis=tuple(d.get("diagnosis", ())),
                extra=d.get("extra", {}),
                timings=d.get("timings", {}),
            )
        except KeyError as exc:
            raise ConfigError(f"saved design lacks {exc.args[0]!r}", file=source) from None
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"saved design is malformed ({exc})", file=source) from None

    @classmethod
    def load(cls, path: str | os.PathLike) -> DesignResult:
        """Read a design written by :meth:`save`."""
        try:
            text = Path(path).read_text()
        except OSError as exc:
            raise ConfigError(f"cannot read design file ({exc.strerror})", file=str(path)) from None
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise ConfigError(f"not valid JSON ({exc.msg}, line {exc.lineno})", file=str(path)) from None
        if not isinstance(data, dict):
            raise ConfigError("expected a JSON object", file=str(path))
        return cls.from_dict(data, source=str(path))


def _num(x: float):
    return None if x is None or not np.isfinite(x) else float(x)
