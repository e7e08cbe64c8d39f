"""LMI designs of the sliding surface: Theorem 1 as printed, and the corrected method.

* :func:`design_paper` — Theorem 1, LMI (6), with the dimensional fixes of NOTES.md §3,
  solved as LMI Lab's ``feasp`` would: maximise t with "every LMI <= -t I" under the
  normalisation x_min I <= Q, trace Q <= trace_bound. t* > 0 means feasible.
* :func:`design_corrected` — NOTES.md §4 / docs/theory.md: X > 0, F_j with the PDC-type
  double-sum conditions sym(A_i X + B_i F_j) + 2 alpha X (Tanaka-Wang or Tuan relaxation);
  surface C(h) = (B^T P B)^-1 B^T P with P = X^-1.

Every result carries the independent certificate of :mod:`fuzzysmc.design.certificate`;
the verdict is ``certified`` only when it passes.
"""

from __future__ import annotations

import logging
import time
import warnings
from dataclasses import replace

import numpy as np

from ..fuzzy.model import TSModel
from ._affine import AffineLMIs, sym_basis
from .certificate import certify
from .result import DesignOptions, DesignResult
from .sliding import simplex_grid, sliding_spectrum
from .solvers import resolve_solver

__all__ = ["design", "design_paper", "design_corrected", "cross_check"]

log = logging.getLogger(__name__)

_OK = ("optimal", "optimal_inaccurate")


def design(model: TSModel, options: DesignOptions | None = None) -> DesignResult:
    """Run the design selected by ``options.method`` (``corrected`` by default)."""
    options = options or DesignOptions()
    if options.method == "paper":
        return design_paper(model, options)
    return design_corrected(model, options)


# -- problem construction ------------------------------------------------------------------
def _paper_lmis(A: np.ndarray, B: np.ndarray) -> AffineLMIs:
    """Stacked LMI (6) for all (i, j, k) in the decision vector svec(Q)."""
    r, n, m = B.shape
    E = sym_basis(n)
    nq = E.shape[0]
    N = 2 * n + m
    lmis = AffineLMIs(nq)
    for i in range(r):
        AE = np.einsum("ab,ebc->eac", A[i], E)
        for j in range(r):
            EB = np.einsum("eab,bc->eac", E, B[j])
            for k in range(r):
                coeff = np.zeros((nq, N, N))
                coeff[:, :n, :n] = AE + np.transpose(AE, (0, 2, 1))
                coeff[:, :n, n : n + m] = EB
                coeff[:, n : n + m, :n] = np.transpose(EB, (0, 2, 1))
                const = np.zeros((N, N))
                const[n : n + m, n : n + m] = -0.5 * (B[j].T @ B[k] + B[k].T @ B[j])
                const[:n, n + m :] = A[i].T
                const[n + m :, :n] = A[i]
                const[n + m :, n + m :] = -np.eye(n)
                lmis.add(coeff, const, f"LMI(6) i={i + 1} j={j + 1} k={k + 1}")
    return lmis


def _corrected_lmis(A: np.ndarray, B: np.ndarray, alpha: float, relaxation: str) -> AffineLMIs:
    """Stacked corrected conditions in the decision vector [svec(X), vec(F_1), ..., vec(F_r)]."""
    r, n, m = B.shape
    E = sym_basis(n)
    nx = E.shape[0]
    nf = m * n
    nv = nx + r * nf
    # coefficient of sym(A_i X) + 2 alpha X for each X basis element: (r, nx, n, n)
    AX = np.einsum("iab,ebc->ieac", A, E)
    AX = AX + np.transpose(AX, (0, 1, 3, 2)) + 2.0 * alpha * E[None]
    # coefficient of sym(B_i F) for each F basis element e_c e_d^T: (r, nf, n, n)
    Fb = np.zeros((nf, m, n))
    Fb[np.arange(nf), np.repeat(np.arange(m), n), np.tile(np.arange(n), m)] = 1.0
    BF = np.einsum("iab,ebc->ieac", B, Fb)
    BF = BF + np.transpose(BF, (0, 1, 3, 2))

    def phi_coeff(i: int, j: int) -> np.ndarray:
        c = np.zeros((nv, n, n))
        c[:nx] = AX[i]
        c[nx + j * nf : nx + (j + 1) * nf] = BF[i]
        return c

    zero = np.zeros((n, n))
    lmis = AffineLMIs(nv)
    for i in range(r):
        lmis.add(phi_coeff(i, i), zero, f"Phi_{i + 1}{i + 1}")
    for i in range(r):
        for j in range(r):
            if i == j:
                continue
            pij = phi_coeff(i, j) + phi_coeff(j, i)
            if relaxation == "tanaka-wang" and i < j:
                lmis.add(0.5 * pij, zero, f"(Phi_{i + 1}{j + 1}+Phi_{j + 1}{i + 1})/2")
            elif relaxation == "tuan":
                lmis.add(2.0 / (r - 1) * phi_coeff(i, i) + pij, zero, f"Tuan {i + 1},{j + 1}")
    return lmis


def _svec_to_matrix(v: np.ndarray, n: int) -> np.ndarray:
    return np.einsum("e,eab->ab", v, sym_basis(n))


# -- solving -----------------------------------------------------------------------------
def _solve_margin(lmis: AffineLMIs, n: int, options: DesignOptions, *, condition: bool = False,
                  gains: tuple[int, int] | None = None):
    """max t s.t. L_k(v) + t I <= 0, x_min I <= X, trace X <= trace_bound.

    With ``condition``: min kappa s.t. L_k(v) + condition_margin I <= 0, I <= X <= kappa I.
    Returns (status, t or kappa, v, timings).
    """
    import cvxpy as cp

    solver = resolve_solver(options.solver)
    t0 = time.perf_counter()
    E = sym_basis(n)
    nx = E.shape[0]
    v = cp.Variable(lmis.nv)
    Xexpr = cp.reshape(E.reshape(nx, n * n).T @ v[:nx], (n, n), order="C")
    gain_cons = []
    if gains is not None and np.isfinite(options.gain_bound):
        # ||F_j|| <= kappa  <=>  [[kappa I, F_j], [F_j^T, kappa I]] >= 0
        r_, m_ = gains
        nf = m_ * n
        kap = options.gain_bound
        for j in range(r_):
            Fj = cp.reshape(v[nx + j * nf : nx + (j + 1) * nf], (m_, n), order="C")
            gain_cons.append(cp.bmat([[kap * np.eye(m_), Fj], [Fj.T, kap * np.eye(n)]]) >> 0)
    if condition:
        kappa = cp.Variable()
        cons = lmis.constraints(v, options.condition_margin)
        cons += [Xexpr >> np.eye(n), Xexpr << kappa * np.eye(n)] + gain_cons
        prob = cp.Problem(cp.Minimize(kappa), cons)
        target = kappa
    else:
        t = cp.Variable()
        cons = lmis.constraints(v, t)
        cons += [Xexpr >> options.x_min * np.eye(n), cp.trace(Xexpr) <= options.trace_bound,
                 t <= 1e6] + gain_cons
        prob = cp.Problem(cp.Maximize(t), cons)
        target = t
    t_build = time.perf_counter() - t0
    t1 = time.perf_counter()
    try:
        with warnings.catch_warnings():
            # an inaccurate solve is reported through the status and the verdict
            warnings.simplefilter("ignore", UserWarning)
            # the SciPy canonicalisation backend compiles these many-small-LMI problems
            # about twice as fast as the default (benchmarks/bench_design.py)
            prob.solve(solver=solver, canon_backend="SCIPY")
        status = prob.status
    except cp.SolverError as exc:
        log.warning("solver %s failed: %s", solver, exc)
        status = "solver_error"
    wall = time.perf_counter() - t1
    stats = getattr(prob, "solver_stats", None)
    solve_time = float(stats.solve_time) if stats is not None and stats.solve_time else wall
    timings = {
        "build_s": t_build,
        "compile_s": max(wall - solve_time, 0.0),
        "solver_s": solve_time,
        "n_lmis": len(lmis.sizes),
    }
    value = target.value if status in _OK and target.value is not None else None
    vec = v.value if status in _OK and v.value is not None else None
    return status, (float("nan") if value is None else float(value)), vec, timings


def _verdict(status: str, margin: float, cert, options: DesignOptions, *,
             condition: bool = False) -> str:
    if status in ("infeasible", "infeasible_inaccurate"):
        return "infeasible"
    if status not in _OK or cert is None:
        return "uncertified"
    if not condition and not margin > 0:
        return "infeasible"
    if not condition and margin <= options.min_margin:
        return "uncertified"
    if status != "optimal" or not cert.passed:
        return "uncertified"
    return "certified"


def _hurwitz_diagnosis(A: np.ndarray) -> list[str]:
    """Why A_i Q + Q A_i^T < 0 (Q > 0) is impossible: A_i must be Hurwitz (Lyapunov)."""
    out = []
    for i, Ai in enumerate(A):
        lam = np.linalg.eigvals(Ai)
        scale = max(1.0, float(np.max(np.abs(lam))))
        on_axis = lam[np.abs(lam.real) <= 1e-9 * scale]
        rhp = lam[lam.real > 1e-9 * scale]
        parts = []
        if on_axis.size:
            parts.append(
                "eigenvalue " + ", ".join(_fmt_eig(z) for z in on_axis) + " on the imaginary axis"
            )
        if rhp.size:
            parts.append("eigenvalue " + ", ".join(_fmt_eig(z) for z in rhp) + " in the right half-plane")
        zero_cols = [c + 1 for c in range(Ai.shape[1]) if np.all(Ai[:, c] == 0.0)]
        if zero_cols:
            parts.append("zero column(s) " + ", ".join(f"x{c}" for c in zero_cols))
        if parts:
            out.append(
                f"block (1,1) of LMI (6) needs A_{i + 1} Q + Q A_{i + 1}^T < 0 with Q > 0, i.e. "
                f"A_{i + 1} Hurwitz; A_{i + 1} has " + "; ".join(parts)
            )
    return out


def _fmt_eig(z: complex) -> str:
    if abs(z.imag) < 1e-12:
        return f"{z.real:+.4g}"
    return f"{z.real:+.4g}{z.imag:+.4g}j"


def _stabilisability_diagnosis(A: np.ndarray, B: np.ndarray) -> list[str]:
    """PBH test per rule: Phi_ii < 0 needs (A_i, B_i) stabilisable."""
    out = []
    n = A.shape[1]
    for i in range(A.shape[0]):
        for lam in np.linalg.eigvals(A[i]):
            if lam.real >= -1e-9:
                M = np.hstack([A[i] - lam * np.eye(n), B[i]])
                if np.linalg.matrix_rank(M, tol=1e-8 * max(1.0, np.linalg.norm(M))) < n:
                    out.append(
                        f"(A_{i + 1}, B_{i + 1}) is not stabilisable: mode {_fmt_eig(lam)} is "
                        "uncontrollable, so Phi_ii < 0 has no solution"
                    )
    return out


def design_paper(model: TSModel, options: DesignOptions | None = None) -> DesignResult:
    """Theorem 1 as printed: LMI (6) for all i, j, k, and the surface C = (B^T Q^-1 B)^-1 B^T.

    The margin t* is the best t in "LMI(6) <= -t I" under x_min I <= Q, trace Q <= trace_bound.
    The returned Q (the best-margin point, feasible or not) defines the surface so it can be
    simulated; its frozen-h sliding spectrum does not depend on Q (NOTES.md §3), which the
    ``extra`` field demonstrates by recomputing it with Q = I.
    """
    options = replace(options or DesignOptions(), method="paper")
    A, B = model.A, model.B
    n = model.n
    lmis = _paper_lmis(A, B)
    status, margin, vec, timings = _solve_margin(lmis, n, options)
    Q = _svec_to_matrix(vec, n) if vec is not None else np.eye(n)
    cert = None
    P = np.linalg.inv(Q)
    G, W = P, np.eye(n)
    if vec is not None:
        t0 = time.perf_counter()
        cert = certify(A, B, method="paper", X=Q, G=G, W=W, cert_tol=options.cert_tol,
                       grid_resolution=options.grid_resolution)
        timings["certificate_s"] = time.perf_counter() - t0
    verdict = _verdict(status, margin, cert, options)
    diagnosis = _hurwitz_diagnosis(A)
    H = simplex_grid(model.r, resolution=options.grid_resolution)
    sl_q, h_q = sliding_spectrum(A, B, G, W, H)
    sl_i, _ = sliding_spectrum(A, B, np.eye(n), W, H)
    diagnosis.append(
        "the surface C = (B^T Q^-1 B)^-1 B^T has null space null(B(h)^T) whatever Q is: the "
        f"frozen-h sliding dynamics have max Re(lambda) = {sl_q:+.4f} (with Q = I: {sl_i:+.4f}), "
        "so Theorem 1 cannot stabilise this model on that surface"
        if sl_q >= 0
        else f"the paper's surface gives stable frozen-h sliding dynamics (max Re {sl_q:+.4f})"
    )
    extra = {
        "sliding_max_real_eig": sl_q,
        "sliding_max_real_eig_Q_identity": sl_i,
        "sliding_worst_h": h_q.tolist(),
    }
    log.info("paper method: status %s, margin %.4g, verdict %s", status, margin, verdict)
    return DesignResult(
        method="paper", objective="margin", relaxation="none", solver=options.solver.lower(),
        status=status, verdict=verdict, margin=margin, alpha=0.0, X=Q, P=P, F=None, G=G, W=W,
        A=A.copy(), B=B.copy(), certificate=cert, diagnosis=tuple(diagnosis), extra=extra,
        timings=timings,
    )


def _corrected_once(model: TSModel, options: DesignOptions, alpha: float):
    A, B = model.A, model.B
    r, n, m = model.r, model.n, model.m
    lmis = _corrected_lmis(A, B, alpha, options.relaxation)
    status, value, vec, timings = _solve_margin(
        lmis, n, options, condition=options.objective == "condition", gains=(r, m)
    )
    if vec is None:
        return status, value, None, None, None, timings
    nx = n * (n + 1) // 2
    X = _svec_to_matrix(vec[:nx], n)
    F = vec[nx:].reshape(r, m, n)
    t0 = time.perf_counter()
    P = np.linalg.inv(X)
    cert = certify(A, B, method="corrected", X=X, G=P, W=P, F=F, alpha=alpha,
                   relaxation=options.relaxation, cert_tol=options.cert_tol,
                   grid_resolution=options.grid_resolution, gain_bound=options.gain_bound)
    timings["certificate_s"] = time.perf_counter() - t0
    return status, value, X, F, cert, timings


def design_corrected(model: TSModel, options: DesignOptions | None = None) -> DesignResult:
    """Corrected surface design (NOTES.md §4, docs/theory.md §3).

    Objectives: ``margin`` maximises t; ``decay`` bisects on the decay rate alpha (each step
    a margin problem; the largest alpha whose design is certified is kept); ``condition``
    minimises kappa with I <= X <= kappa I at margin ``condition_margin``.
    """
    options = replace(options or DesignOptions(), method="corrected")
    if model.r < 2 and options.relaxation == "tuan":
        options = replace(options, relaxation="tanaka-wang")
    condition = options.objective == "condition"
    alpha = options.alpha
    extra: dict = {}
    if options.objective == "decay":
        lo, hi = 0.0, options.alpha_max
        best = _corrected_once(model, options, 0.0)
        if best[4] is not None and best[4].passed and best[1] > options.min_margin:
            for _ in range(options.bisection_steps):
                mid = 0.5 * (lo + hi)
                trial = _corrected_once(model, options, mid)
                ok = trial[4] is not None and trial[4].passed and trial[1] > options.min_margin
                if ok:
                    lo, best = mid, trial
                else:
                    hi = mid
        alpha = lo
        extra["decay_bracket"] = [lo, hi]
        status, value, X, F, cert, timings = best
    else:
        status, value, X, F, cert, timings = _corrected_once(model, options, alpha)
    n = model.n
    if X is None:
        X, F, P = np.eye(n), np.zeros((model.r, model.m, n)), np.eye(n)
    else:
        P = np.linalg.inv(X)
    margin = value
    if condition:
        extra["kappa"] = value
        margin = options.condition_margin if cert is not None else float("nan")
    verdict = _verdict(status, margin if not condition else value, cert, options,
                       condition=condition)
    diagnosis = []
    if verdict != "certified":
        diagnosis += _stabilisability_diagnosis(model.A, model.B)
        if cert is not None and cert.reasons:
            diagnosis += [f"recheck: {r}" for r in cert.reasons]
        if status not in _OK:
            diagnosis.append(f"solver status {status!r}; try another solver (--solver scs)")
        elif status == "optimal_inaccurate":
            passed = cert is not None and cert.passed
            diagnosis.append(
                "solver status 'optimal_inaccurate'"
                + (f" although the independent recheck passed (margin {-cert.max_lmi_eig:.4g})"
                   if passed else "")
                + ": not certified by policy; try another solver (--solver scs) or --cross-check scs")
    log.info("corrected method: status %s, margin %.4g, verdict %s", status, margin, verdict)
    return DesignResult(
        method="corrected", objective=options.objective, relaxation=options.relaxation,
        solver=options.solver.lower(), status=status, verdict=verdict, margin=margin,
        alpha=alpha, X=X, P=P, F=F, G=P, W=P, A=model.A.copy(), B=model.B.copy(),
        certificate=cert, diagnosis=tuple(diagnosis), extra=extra, timings=timings,
    )


def cross_check(model: TSModel, options: DesignOptions, solver: str,
                first: DesignResult) -> dict:
    """Solve again with a second solver and compare verdicts and margins."""
    second = design(model, replace(options, solver=solver))
    agree = first.verdict == second.verdict
    return {
        "solver": solver.lower(),
        "verdict": second.verdict,
        "margin": second.margin,
        "status": second.status,
        "agrees": bool(agree),
        "margin_difference": float(abs(second.margin - first.margin))
        if np.isfinite(second.margin) and np.isfinite(first.margin)
        else None,
    }
