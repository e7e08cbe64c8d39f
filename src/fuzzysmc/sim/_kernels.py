"""Compiled helpers and the closed-loop kernel template: plant + controller + adaptive states,
fixed-step RK4/Euler.

``run_kernel`` here is a template, never compiled in this module: :mod:`fuzzysmc.sim._codegen`
copies its source into a generated module that binds ``_plant_rhs`` to the plant's compiled
``rhs(t, x, u, d, p, out)`` (imported by name, so numba's cache hits across processes) and
``_controller`` to the generic law below or to an unrolled one. Everything the inner loop
touches is allocated once before the loop; the loop itself allocates nothing.

Controller kinds (``ci[0]``): 0 adaptive fuzzy SMC, law (21) with adaptive laws (22);
1 PDC / linear state feedback u = -sum_i h_i K_i x.
C'x modes (``ci[1]``): 0 exact, 1 robust (bound of (25)), 2 none.
Switching (``ci[2]``): 0 sign, 1 sat, 2 tanh.
Float options ``cf``: gamma0, gamma1, epsilon, boundary layer, dead zone, leakage, rho_max, umax.

Status codes: 0 completed, 1 diverged (not finite), 2 diverged (bound exceeded),
3 failed (C B singular or zero total rule weight).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ..fuzzy._compiled import eval_grades

__all__ = ["run_kernel", "STATUS"]

STATUS = {0: "completed", 1: "diverged", 2: "diverged", 3: "failed"}


@numba.njit(cache=True, inline="always", error_model="numpy")
def _lu_factor(M, LU, piv):  # pragma: no cover - compiled
    """In-place LU with partial pivoting of the small square M into LU; False if singular.

    Every compiled helper here has a single exit: numba's reference-count pruning fails on
    functions with several exits, and the leftover atomic increments tripled the cost of the
    control law (measured 195 -> 61 ns per evaluation on the paper's loop).
    """
    m = M.shape[0]
    ok = True
    scale = 0.0
    for a in range(m):
        for b in range(m):
            LU[a, b] = M[a, b]
            scale = max(scale, abs(M[a, b]))
    for k in range(m):
        if not ok:
            break
        best, arg = abs(LU[k, k]), k
        for a in range(k + 1, m):
            if abs(LU[a, k]) > best:
                best, arg = abs(LU[a, k]), a
        piv[k] = arg
        if not best > 1e-14 * scale or scale == 0.0:
            ok = False
            continue
        if arg != k:
            for b in range(m):
                tmp = LU[k, b]
                LU[k, b] = LU[arg, b]
                LU[arg, b] = tmp
        for a in range(k + 1, m):
            LU[a, k] /= LU[k, k]
            for b in range(k + 1, m):
                LU[a, b] -= LU[a, k] * LU[k, b]
    return ok


@numba.njit(cache=True, inline="always", error_model="numpy")
def _lu_solve(LU, piv, b):  # pragma: no cover - compiled
    """Solve in place LU x = b (b overwritten with x)."""
    m = LU.shape[0]
    for k in range(m):
        if piv[k] != k:
            tmp = b[k]
            b[k] = b[piv[k]]
            b[piv[k]] = tmp
    for a in range(m):
        for k in range(a):
            b[a] -= LU[a, k] * b[k]
    for a in range(m - 1, -1, -1):
        for k in range(a + 1, m):
            b[a] -= LU[a, k] * b[k]
        b[a] /= LU[a, a]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _norm_mm(M):  # pragma: no cover - compiled
    """||M||: |M| (1x1), exact spectral norm (2x2), Frobenius (m > 2), as in control.smc."""
    m = M.shape[0]
    out = 0.0
    if m == 1:
        out = abs(M[0, 0])
    elif m == 2:
        a0, b0, c0, d0 = M[0, 0], M[0, 1], M[1, 0], M[1, 1]
        out = 0.5 * (math.hypot(a0 + d0, c0 - b0) + math.hypot(a0 - d0, b0 + c0))
    else:
        for a in range(m):
            for b in range(m):
                out += M[a, b] * M[a, b]
        out = math.sqrt(out)
    return out


@numba.njit(cache=True, inline="always", error_model="numpy")
def _disturbance(t, h, dsin, dstep, noise, nhold, nch, d):  # pragma: no cover - compiled
    """d(t, h): sinusoids (rule-weighted when rule >= 0), steps and held noise."""
    for a in range(d.shape[0]):
        d[a] = 0.0
    for q in range(dsin.shape[0]):
        rule = int(dsin[q, 1])
        wgt = 1.0 if rule < 0 else h[rule]
        d[int(dsin[q, 0])] += wgt * dsin[q, 2] * math.sin(dsin[q, 3] * t + dsin[q, 4])
    for q in range(dstep.shape[0]):
        if t >= dstep[q, 1]:
            d[int(dstep[q, 0])] += dstep[q, 2]
    if noise.shape[0] > 1:
        k = min(int(t / nhold), noise.shape[0] - 1)
        d[nch] += noise[k]


@numba.njit(cache=True, inline="always", error_model="numpy")
def _switch(s, kind, width):  # pragma: no cover - compiled
    # sgn without branches: S changes sign at almost every step while sliding, and a
    # mispredicted branch per evaluation cost more than the arithmetic
    if kind == 0:
        v = np.float64(s > 0.0) - np.float64(s < 0.0)
    elif kind == 1:
        v = min(max(s / width, -1.0), 1.0)
    else:
        v = math.tanh(s / width)
    return v


@numba.njit(cache=True, inline="always", error_model="numpy")
def _blend(h, T, out):  # pragma: no cover - compiled
    """out = sum_i h_i T_i for T of shape (r, a, b): A(h), B(h) of (2), and B' = sum h_i' B_i."""
    for a in range(T.shape[1]):
        for b in range(T.shape[2]):
            acc = 0.0
            for i in range(T.shape[0]):
                acc += h[i] * T[i, a, b]
            out[a, b] = acc


@numba.njit(cache=True, inline="always", error_model="numpy")
def _smc_law(x, rho, A, B, G, W, Z, cf, ci, ws, h, dh, u, rhod, S):  # pragma: no cover - compiled
    """Law (21) with adaptive laws (22) for the generic kernel; returns (status, saturated)."""
    gv, gd, w, dw, Ah, Bh, GB, M, Y, C, CB, LU, piv, Ax, Wx, vm, qm, zd, hd, dB, dM, T = ws
    r, n, m = B.shape
    p = dh.shape[1]
    umax = cf[7]
    st = 0
    # blended A(h), B(h)
    _blend(h, A, Ah)
    _blend(h, B, Bh)
    # GB = G B(h); M = B^T G B; Y = B^T W; C = M^-1 Y
    for a in range(n):
        for b in range(m):
            acc = 0.0
            for k in range(n):
                acc += G[a, k] * Bh[k, b]
            GB[a, b] = acc
    for a in range(m):
        for b in range(m):
            acc = 0.0
            for k in range(n):
                acc += Bh[k, a] * GB[k, b]
            M[a, b] = acc
        for b in range(n):
            acc = 0.0
            for k in range(n):
                acc += Bh[k, a] * W[k, b]
            Y[a, b] = acc
    if not _lu_factor(M, LU, piv):
        st = 3
    for b in range(n):
        for a in range(m):
            vm[a] = Y[a, b]
        _lu_solve(LU, piv, vm)
        for a in range(m):
            C[a, b] = vm[a]
    # S = C x, CB = C B(h), v = C A(h) x
    xn2 = 0.0
    for a in range(n):
        acc = 0.0
        for b in range(n):
            acc += Ah[a, b] * x[b]
        Ax[a] = acc
        xn2 += x[a] * x[a]
    xn = math.sqrt(xn2)
    Sn2 = 0.0
    for a in range(m):
        s_acc = 0.0
        v_acc = 0.0
        for b in range(n):
            s_acc += C[a, b] * x[b]
            v_acc += C[a, b] * Ax[b]
        S[a] = s_acc
        vm[a] = v_acc
        Sn2 += s_acc * s_acc
        for b in range(m):
            acc = 0.0
            for k in range(n):
                acc += C[a, k] * Bh[k, b]
            CB[a, b] = acc
    Sn = math.sqrt(Sn2)
    cbn = _norm_mm(CB)
    phi = cbn * (rho[0] + rho[1] * xn) + cf[2]
    cmode = ci[1]
    if cmode != 2:
        # h' = (dh/dz) z', z' = Z x; B' = sum h_i' B_i; M' = B'^T G B + B^T G B'
        for j in range(p):
            acc = 0.0
            for b in range(n):
                acc += Z[j, b] * x[b]
            zd[j] = acc
        hn2 = 0.0
        for i in range(r):
            acc = 0.0
            for j in range(p):
                acc += dh[i, j] * zd[j]
            hd[i] = acc
            hn2 += acc * acc
        if cmode == 0:
            _blend(hd, B, dB)
            for a in range(m):
                for b in range(m):
                    acc = 0.0
                    for k in range(n):
                        acc += dB[k, a] * GB[k, b] + GB[k, a] * dB[k, b]
                    dM[a, b] = acc
            for a in range(n):
                acc = 0.0
                for b in range(n):
                    acc += W[a, b] * x[b]
                Wx[a] = acc
            for a in range(m):
                acc = 0.0
                for k in range(n):
                    acc += dB[k, a] * Wx[k]
                for b in range(m):
                    acc -= dM[a, b] * S[b]
                qm[a] = acc
            _lu_solve(LU, piv, qm)
            for a in range(m):
                vm[a] += qm[a]
        else:
            # ||N||^2 = sum_i ||M^-1 (B_i^T W - (B_i^T G B + B^T G B_i) C)||_F^2
            nn2 = 0.0
            for i in range(r):
                for a in range(m):
                    for b in range(m):
                        acc = 0.0
                        for k in range(n):
                            acc += B[i, k, a] * GB[k, b] + GB[k, a] * B[i, k, b]
                        dM[a, b] = acc
                for b in range(n):
                    for a in range(m):
                        acc = 0.0
                        for k in range(n):
                            acc += B[i, k, a] * W[k, b]
                        for c in range(m):
                            acc -= dM[a, c] * C[c, b]
                        qm[a] = acc
                    _lu_solve(LU, piv, qm)
                    for a in range(m):
                        T[a, b] = qm[a]
                        nn2 += qm[a] * qm[a]
            phi += math.sqrt(nn2) * math.sqrt(hn2) * xn
    for a in range(m):
        vm[a] += phi * _switch(S[a], ci[2], cf[3])
    if not _lu_factor(CB, LU, piv):
        st = 3
    _lu_solve(LU, piv, vm)
    sat = False
    for a in range(m):
        ua = -vm[a]
        if ua > umax or ua < -umax:
            sat = True
            ua = min(max(ua, -umax), umax)
        u[a] = ua
    if Sn > cf[4]:
        rhod[0] = cf[0] * Sn * cbn
        rhod[1] = cf[1] * Sn * cbn * xn
    else:
        rhod[0] = 0.0
        rhod[1] = 0.0
    for k in range(2):
        rhod[k] -= cf[5] * rho[k]
        if rho[k] >= cf[6] and rhod[k] > 0.0:
            rhod[k] = 0.0
    return st, sat


@numba.njit(cache=True, inline="always", error_model="numpy")
def _controller(x, rho, md, cf, ci, ws, h, dh, u, rhod, S):  # pragma: no cover - compiled
    """Global law (21) with adaptive laws (22) and the C'x term of (24)-(25), at (x, rho).

    Fills u, rhod, S, h. Returns (status, saturated).

    ``md`` = (A, B, G, W, Z, K, PC, prem, ukind, uprem, upar, uidx, uneg) and ``ws`` the scratch
    arrays are tuples so the function stays inlinable (a call with ~45 array arguments costs
    ~1 us in reference counting).
    """
    A, B, G, W, Z, K, PC, prem, ukind, uprem, upar, uidx, uneg = md  # PC: generated law only
    gv, gd, w, dw, Ah, Bh, GB, M, Y, C, CB, LU, piv, Ax, Wx, vm, qm, zd, hd, dB, dM, T = ws
    r, n, m = B.shape
    st = 0
    sat = False
    if not eval_grades(x, prem, ukind, uprem, upar, uidx, uneg, gv, gd, w, dw, h, dh):
        st = 3
    umax = cf[7]
    if ci[0] == 1:
        # PDC / linear state feedback: u = -sum_i h_i K_i x
        sat = False
        for a in range(m):
            acc = 0.0
            for i in range(r):
                for b in range(n):
                    acc += h[i] * K[i, a, b] * x[b]
            ua = -acc
            if ua > umax or ua < -umax:
                sat = True
                ua = min(max(ua, -umax), umax)
            u[a] = ua
            S[a] = 0.0
        rhod[0] = 0.0
        rhod[1] = 0.0
    else:
        st2, sat = _smc_law(x, rho, A, B, G, W, Z, cf, ci, ws, h, dh, u, rhod, S)
        st = max(st, st2)
    return st, sat


_plant_rhs = None  # bound to the plant's compiled rhs in each generated module


def run_kernel(plant_p, A, B, G, W, Z, K, PC, prem, ukind, uprem, upar, uidx, uneg, cf, ci,
               dsin, dstep, noise, nhold, nch, need_h, x0, rho0, dt, nsteps, method,
               hold_steps, rec_every, div_bound, band, settle_level,
               t_out, x_out, u_out, S_out, rho_out, h_out, metrics):  # pragma: no cover
    """Integrate the closed loop; returns (status, records written, event time, step count).

    ``metrics`` (8,) receives: IAE = int sum|x_i| dt, ISE = int sum x_i^2 dt, energy =
    int sum u_i^2 dt, total variation of u, max |u_i|, last time max|S_i| > band (-1: never),
    last time ||x|| > settle_level (-1: never), number of saturated steps.
    All integrals are left Riemann sums on the integration grid.
    """
    r, n, m = B.shape
    p = prem.shape[0]
    U = ukind.shape[0]
    # -- scratch, allocated once --
    gv = np.empty(U)
    gd = np.empty(U)
    w = np.empty(r)
    dw = np.empty((r, p))
    h = np.empty(r)
    dh = np.empty((r, p))
    hs = np.empty(r)
    dhs = np.empty((r, p))
    Ah = np.empty((n, n))
    Bh = np.empty((n, m))
    GB = np.empty((n, m))
    M = np.empty((m, m))
    Y = np.empty((m, n))
    C = np.empty((m, n))
    CB = np.empty((m, m))
    LU = np.empty((m, m))
    piv = np.empty(m, dtype=np.int64)
    Ax = np.empty(n)
    Wx = np.empty(n)
    vm = np.empty(m)
    qm = np.empty(m)
    zd = np.empty(p)
    hd = np.empty(r)
    dB = np.empty((n, m))
    dM = np.empty((m, m))
    T = np.empty((m, n))
    md = (A, B, G, W, Z, K, PC, prem, ukind, uprem, upar, uidx, uneg)
    ws = (gv, gd, w, dw, Ah, Bh, GB, M, Y, C, CB, LU, piv, Ax, Wx, vm, qm, zd, hd, dB, dM, T)
    x = x0.copy()
    rho = rho0.copy()
    xs = np.empty(n)
    rs = np.empty(2)
    u = np.zeros(m)
    u_prev = np.zeros(m)
    d = np.zeros(m)
    rhod = np.zeros(2)
    S = np.zeros(m)
    kx = np.empty((4, n))
    kbuf = np.empty(n)
    kr = np.empty((4, 2))
    for q in range(metrics.shape[0]):
        metrics[q] = 0.0
    # accumulators kept in locals (stored to ``metrics`` once, after the loop)
    m_iae = 0.0
    m_ise = 0.0
    m_energy = 0.0
    m_tv = 0.0
    m_umax = 0.0
    m_last_s = -1.0
    m_last_x = -1.0
    m_sat = 0.0
    nrec = 0
    status = 0
    t_event = nsteps * dt
    steps_done = nsteps
    stages = 4 if method == 0 else 1
    settle2 = settle_level * settle_level
    rec_count = 1  # counts down to the next record (no integer division per step)
    hold_count = 0  # counts down to the next controller sample
    ca = (0.0, 0.5, 0.5, 1.0)
    cw = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)
    for k in range(nsteps + 1):
        t = k * dt
        # controller at the step start; hold_steps 0: also at every stage (continuous law),
        # k >= 1: held over k steps (sampled data; k = 1 is a zero-order hold over each step)
        if hold_steps == 0 or hold_count == 0:
            status, sat = _controller(x, rho, md, cf, ci, ws, h, dh, u, rhod, S)
            if status != 0:
                t_event = t
                steps_done = k
                break
            if sat:
                m_sat += 1.0
            hold_count = hold_steps
        hold_count -= 1
        # step-start bookkeeping
        xn2 = 0.0
        sabs = 0.0
        for a in range(n):
            xn2 += x[a] * x[a]
        for a in range(m):
            sabs = max(sabs, abs(S[a]))
            m_umax = max(m_umax, abs(u[a]))
        if sabs > band:
            m_last_s = t
        if xn2 > settle2:
            m_last_x = t
        rec_count -= 1
        if rec_count == 0:
            rec_count = rec_every
            t_out[nrec] = t
            for a in range(n):
                x_out[nrec, a] = x[a]
            for a in range(m):
                u_out[nrec, a] = u[a]
                S_out[nrec, a] = S[a]
            rho_out[nrec, 0] = rho[0]
            rho_out[nrec, 1] = rho[1]
            for i in range(r):
                h_out[nrec, i] = h[i]
            nrec += 1
        if k == nsteps:
            break
        for a in range(n):
            m_iae += dt * abs(x[a])
            m_ise += dt * x[a] * x[a]
        for a in range(m):
            m_energy += dt * u[a] * u[a]
            if k > 0:
                m_tv += abs(u[a] - u_prev[a])
            u_prev[a] = u[a]
        # integration stages
        for s in range(stages):
            if status != 0:
                break
            ts = t + ca[s] * dt
            if s == 0:
                for a in range(n):
                    xs[a] = x[a]
                rs[0] = rho[0]
                rs[1] = rho[1]
                for i in range(r):
                    hs[i] = h[i]
            else:
                for a in range(n):
                    xs[a] = x[a] + ca[s] * dt * kx[s - 1, a]
                rs[0] = rho[0] + ca[s] * dt * kr[s - 1, 0]
                rs[1] = rho[1] + ca[s] * dt * kr[s - 1, 1]
                if hold_steps == 0:
                    status, sat = _controller(xs, rs, md, cf, ci, ws, hs, dhs, u, rhod, S)
                    if status != 0:
                        t_event = ts
                        steps_done = k
                        continue
                elif need_h:
                    if not eval_grades(xs, prem, ukind, uprem, upar, uidx, uneg, gv, gd, w, dw,
                                       hs, dhs):
                        status = 3
                        t_event = ts
                        steps_done = k
                        continue
            if s != 2 or need_h:  # stages 2 and 3 share their time: d(t) is the same
                _disturbance(ts, hs, dsin, dstep, noise, nhold, nch, d)
            _plant_rhs(ts, xs, u, d, plant_p, kbuf)
            for a in range(n):
                kx[s, a] = kbuf[a]
            kr[s, 0] = rhod[0]
            kr[s, 1] = rhod[1]
        if status != 0:
            # a stage state that is no longer finite is a divergence of the discretised loop
            # (e.g. a stiff gain for this step), not a failure of the law or of the grades
            for a in range(n):
                if not math.isfinite(xs[a]):
                    status = 1
            break
        # combine
        if stages == 4:
            for a in range(n):
                x[a] += dt * (cw[0] * kx[0, a] + cw[1] * kx[1, a] + cw[2] * kx[2, a]
                              + cw[3] * kx[3, a])
            for q in range(2):
                rho[q] += dt * (cw[0] * kr[0, q] + cw[1] * kr[1, q] + cw[2] * kr[2, q]
                                + cw[3] * kr[3, q])
        else:
            for a in range(n):
                x[a] += dt * kx[0, a]
            rho[0] += dt * kr[0, 0]
            rho[1] += dt * kr[0, 1]
        for q in range(2):
            if rho[q] > cf[6]:
                rho[q] = cf[6]
        # divergence
        for a in range(n):
            if not math.isfinite(x[a]):
                status = 1
            elif abs(x[a]) > div_bound and status == 0:
                status = 2
        if status != 0:
            t_event = t + dt
            steps_done = k + 1
            break
    metrics[0] = m_iae
    metrics[1] = m_ise
    metrics[2] = m_energy
    metrics[3] = m_tv
    metrics[4] = m_umax
    metrics[5] = m_last_s
    metrics[6] = m_last_x
    metrics[7] = m_sat
    return status, nrec, t_event, steps_done
