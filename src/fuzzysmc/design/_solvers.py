"""Solver selection for the LMI designs (Clarabel by default)."""

from __future__ import annotations

from ..errors import SolverUnavailableError

__all__ = ["CVXPY_SOLVER_NAMES", "resolve_solver"]

#: Supported conic solvers and the pip package that provides each.
CVXPY_SOLVER_NAMES = {"CLARABEL": "clarabel", "SCS": "scs", "CVXOPT": "cvxopt", "MOSEK": "mosek"}


def resolve_solver(name: str) -> str:
    """Canonical cvxpy name of an installed solver.

    Raises
    ------
    SolverUnavailableError
        If the name is unknown or the solver is not installed; the message names the pip package.
    """
    import cvxpy as cp

    key = str(name).upper()
    if key not in CVXPY_SOLVER_NAMES:
        raise SolverUnavailableError(
            f"unknown solver {name!r}; expected one of {', '.join(s.lower() for s in CVXPY_SOLVER_NAMES)}"
        )
    if key not in cp.installed_solvers():
        raise SolverUnavailableError(
            f"solver {name!r} is not installed: pip install {CVXPY_SOLVER_NAMES[key]}"
        )
    return key
