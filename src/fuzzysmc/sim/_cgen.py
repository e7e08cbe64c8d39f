"""The one emitter of the compiled closed loop: a :class:`LoopSpec` rendered as C99.

A :class:`LoopSpec` is the named, typed description of everything the generated code depends
on: the sizes (n, m, r, p), the controller's grade table and premise sources, the controller
kind, the C'x mode and switching function (registry names), and the plant's C code. Everything
else (the model matrices, the surface, the membership parameters, the controller options, the
plant parameters, the disturbance, x0, the step, the horizon) is run-time data in the
``fz_in`` struct, whose fields are declared once in :data:`IN_FIELDS` (the C typedef, the cffi
declaration and the Python code that fills it all come from that list).

The generated source has, in order: the sizes as ``#define`` (every loop gets a compile-time
trip count), the struct typedefs, the grade function (:mod:`fuzzysmc.fuzzy._cgrades`), the
plant, the law (21) with the adaptive laws (22) and the C'x term of (24)-(25), the
disturbance, and ``fz_run``, the fixed-step RK4/Euler loop of plant + controller + adaptive
states. The loop allocates nothing. The exported controllers of :mod:`fuzzysmc.deploy` reuse
:func:`law_c` and the grade emitter, so there is one law in C.
"""

from __future__ import annotations

from dataclasses import dataclass

from ..control._switching import get_switching
from ..fuzzy._membership import C_SIGMOID
from ._claw import can_unroll, unrolled_law_c

__all__ = ["LoopSpec", "IN_FIELDS", "OUT_FIELDS", "render", "law_c", "struct_c", "sizes_c",
           "CDEF", "STATUS"]

#: status codes of fz_run
STATUS = {0: "completed", 1: "diverged", 2: "diverged", 3: "failed"}

#: fields of the input struct, (name, C type, meaning); the one declaration of the data
IN_FIELDS = (
    ("A", "const double *", "controller model A_i, (r, n, n)"),
    ("B", "const double *", "controller model B_i, (r, n, m)"),
    ("G", "const double *", "surface C(h) = (B^T G B)^-1 B^T W: G, (n, n)"),
    ("W", "const double *", "W, (n, n)"),
    ("Z", "const double *", "premise rates z' = Z x, (p, n)"),
    ("K", "const double *", "feedback gains K_i, (r, m, n)"),
    ("PC", "const double *", "rule-pair products of the written-out law (fuzzysmc.sim._claw)"),
    ("upar", "const double *", "membership parameters, (U, 4)"),
    ("plant_p", "const double *", "plant parameters"),
    ("gamma0", "double", "adaptation rate of rho0 (22)"),
    ("gamma1", "double", "adaptation rate of rho1 (22)"),
    ("epsilon", "double", "epsilon of (22)"),
    ("boundary_layer", "double", "width of sat / tanh"),
    ("deadzone", "double", "no adaptation while ||S|| <= deadzone"),
    ("leakage", "double", "sigma-modification of (22)"),
    ("rho_max", "double", "upper bound of each gain"),
    ("umax", "double", "actuator limit"),
    ("dsin", "const double *", "sinusoids, rows (channel, rule, amplitude, omega, phase)"),
    ("n_sin", "long", "number of sinusoids"),
    ("dstep", "const double *", "steps, rows (channel, time, amplitude)"),
    ("n_step", "long", "number of steps"),
    ("noise", "const double *", "held noise values"),
    ("n_noise", "long", "number of noise values (1: no noise)"),
    ("noise_hold", "double", "hold time of a noise value (s)"),
    ("noise_channel", "long", "input channel of the noise"),
    ("need_h", "int", "a rule-weighted sinusoid: grades needed at every stage"),
    ("x0", "const double *", "initial state, (n,)"),
    ("rho0", "const double *", "initial gains, (2,)"),
    ("dt", "double", "integration step (s)"),
    ("n_steps", "long", "number of steps"),
    ("method", "int", "0 RK4, 1 Euler"),
    ("hold_steps", "long", "0: the law at every stage; k >= 1: held over k steps"),
    ("sample_period", "double", "controller period T (s): rho_k+1 = rho_k + T rho'_k when held"),
    ("record_every", "long", "keep every k-th step"),
    ("divergence_bound", "double", "stop when max |x_i| exceeds it"),
    ("band", "double", "reaching band on max |S_i|"),
    ("settle_level", "double", "settling level on ||x||"),
)
OUT_FIELDS = (
    ("t", "double *", "recorded times"),
    ("x", "double *", "recorded states"),
    ("u", "double *", "recorded inputs"),
    ("S", "double *", "recorded switching function"),
    ("rho", "double *", "recorded gains"),
    ("h", "double *", "recorded grades"),
    ("metrics", "double *", "8 accumulators (see fuzzysmc.sim._metrics)"),
    ("n_records", "long", "records written"),
    ("steps", "long", "steps done"),
    ("t_event", "double", "time of the stop"),
    ("status", "int", "0 completed, 1 not finite, 2 bound exceeded, 3 law undefined"),
)


def struct_c(name: str, fields) -> str:
    body = "\n".join(f"    {ctype}{'' if ctype.endswith('*') else ' '}{field};  /* {doc} */"
                     for field, ctype, doc in fields)
    return f"typedef struct {{\n{body}\n}} {name};\n"


#: what cffi is told (the same for every generated library)
CDEF = (struct_c("fz_in", IN_FIELDS) + struct_c("fz_out", OUT_FIELDS)
        + "int fz_run(const fz_in *D, fz_out *O);\n")


@dataclass(frozen=True)
class LoopSpec:
    """The compile-time structure of a closed loop (module docstring).

    Attributes
    ----------
    n, m, r, p : int
        States, inputs, rules, premise variables of the controller's model.
    controller : {"smc", "feedback"}
    cdot : {"exact", "robust", "none"}
    switching : str
        A name of :data:`fuzzysmc.control._switching.SWITCHING`.
    grades : str
        C of ``fz_grades`` (from :func:`fuzzysmc.fuzzy._cgrades.grades_c`).
    plant : str
        C of ``fz_plant(t, x, u, d, p, out)`` and anything it needs before it.
    unroll : bool or None
        Write the law out (:mod:`fuzzysmc.sim._claw`) or use its looping form; None: written
        out for small structures (:func:`fuzzysmc.sim._claw.can_unroll`).
    """

    n: int
    m: int
    r: int
    p: int
    controller: str
    cdot: str
    switching: str
    grades: str
    plant: str
    unroll: bool | None = None

    @property
    def unrolled(self) -> bool:
        """Whether the law is written out."""
        auto = can_unroll(self.n, self.m, self.r, self.p)
        return auto if self.unroll is None else bool(self.unroll) and self.m <= 2

    def __post_init__(self):
        if self.controller not in ("smc", "feedback"):
            raise ValueError(f"unknown controller kind {self.controller!r}")
        if self.cdot not in ("exact", "robust", "none"):
            raise ValueError(f"unknown C'x mode {self.cdot!r}")
        get_switching(self.switching)


#: inlining hint for the functions of one step (every stage calls the law and the plant)
PRELUDE = ("#if defined(__GNUC__)\n#define FZ_INLINE inline __attribute__((always_inline))\n"
           "#else\n#define FZ_INLINE inline\n#endif\n")


def sizes_c(n: int, m: int, r: int, p: int = 0) -> str:
    """The size macros every piece of generated C is written against (NP1: arrays of p >= 1)."""
    return (f"#define NX {n}\n#define NU {m}\n#define NR {r}\n"
            f"#define NP {p}\n#define NP1 {max(p, 1)}\n")


LINALG = r"""
/* LU with partial pivoting of the NU x NU matrix M (row-major) in place; 0 when singular */
static inline int fz_lu(double *M, int *piv)
{
    double sc = 0.0;
    for (int k = 0; k < NU * NU; k++) sc = fmax(sc, fabs(M[k]));
    int ok = sc > 0.0;
    for (int k = 0; k < NU; k++) {
        int best = k;
        for (int i = k + 1; i < NU; i++)
            if (fabs(M[i * NU + k]) > fabs(M[best * NU + k])) best = i;
        piv[k] = best;
        if (best != k)
            for (int j = 0; j < NU; j++) {
                double tmp = M[k * NU + j]; M[k * NU + j] = M[best * NU + j]; M[best * NU + j] = tmp;
            }
        if (!(fabs(M[k * NU + k]) > 1e-14 * sc)) ok = 0;
        for (int i = k + 1; i < NU; i++) {
            double l = M[i * NU + k] / M[k * NU + k];
            M[i * NU + k] = l;
            for (int j = k + 1; j < NU; j++) M[i * NU + j] -= l * M[k * NU + j];
        }
    }
    return ok;
}

/* b := LU^-1 b with the factors of fz_lu */
static inline void fz_solve(const double *LU, const int *piv, double *b)
{
    for (int k = 0; k < NU; k++) {
        if (piv[k] != k) { double tmp = b[k]; b[k] = b[piv[k]]; b[piv[k]] = tmp; }
        for (int i = k + 1; i < NU; i++) b[i] -= LU[i * NU + k] * b[k];
    }
    for (int k = NU - 1; k >= 0; k--) {
        double acc = b[k];
        for (int j = k + 1; j < NU; j++) acc -= LU[k * NU + j] * b[j];
        b[k] = acc / LU[k * NU + k];
    }
}

/* out = sum_i w_i M_i over the NR matrices of `size` entries of `stack` (the blends of (2)) */
static inline void fz_blend(const double *w, const double *stack, int size, double *out)
{
    for (int k = 0; k < size; k++) {
        double acc = 0.0;
        for (int i = 0; i < NR; i++) acc += w[i] * stack[i * size + k];
        out[k] = acc;
    }
}

/* grade rates h_i' = sum_j dh_i/dz_j z_j' with the premise rates z' = Z x */
static inline void fz_grade_rates(const double *Z, const double *x, const double *dh, double *hd)
{
    double zd[NP1];
    for (int j = 0; j < NP; j++) {
        double acc = 0.0;
        for (int b = 0; b < NX; b++) acc += Z[j * NX + b] * x[b];
        zd[j] = acc;
    }
    for (int i = 0; i < NR; i++) {
        double acc = 0.0;
        for (int j = 0; j < NP; j++) acc += dh[i * NP + j] * zd[j];
        hd[i] = acc;
    }
}

/* dM = dB^T G B + B^T G dB (G symmetric; GB = G B): M = B^T G B differentiated along dB (24) */
static inline void fz_dM(const double *dB, const double *GB, double *dM)
{
    for (int a = 0; a < NU; a++)
        for (int b = 0; b < NU; b++) {
            double acc = 0.0;
            for (int k = 0; k < NX; k++)
                acc += dB[k * NU + a] * GB[k * NU + b] + GB[k * NU + a] * dB[k * NU + b];
            dM[a * NU + b] = acc;
        }
}

/* ||M|| of (22): |M| for 1 x 1, the spectral norm in closed form for 2 x 2, Frobenius above */
static inline double fz_norm(const double *M)
{
#if NU == 1
    return fabs(M[0]);
#elif NU == 2
    return 0.5 * (hypot(M[0] + M[3], M[2] - M[1]) + hypot(M[0] - M[3], M[1] + M[2]));
#else
    double acc = 0.0;
    for (int k = 0; k < NU * NU; k++) acc += M[k] * M[k];
    return sqrt(acc);
#endif
}
"""


def _cdot_exact() -> str:
    return r"""
    /* C'x = M^-1 (B'^T W x - M' S), B' = sum h_i' B_i, M' = B'^T G B + B^T G B' (24) */
    {
        double hd[NR], dB[NX * NU], dM[NU * NU], Wx[NX], q[NU];
        fz_grade_rates(D->Z, x, dh, hd);
        fz_blend(hd, D->B, NX * NU, dB);
        fz_dM(dB, GB, dM);
        for (int a = 0; a < NX; a++) {
            double acc = 0.0;
            for (int b = 0; b < NX; b++) acc += D->W[a * NX + b] * x[b];
            Wx[a] = acc;
        }
        for (int a = 0; a < NU; a++) {
            double acc = 0.0;
            for (int k = 0; k < NX; k++) acc += dB[k * NU + a] * Wx[k];
            for (int b = 0; b < NU; b++) acc -= dM[a * NU + b] * S[b];
            q[a] = acc;
        }
        fz_solve(LM, pM, q);
        for (int a = 0; a < NU; a++) v[a] += q[a];
    }
"""


def _cdot_robust() -> str:
    return r"""
    /* the paper's bound ||N|| ||h'|| ||x|| of (22)/(25): ||N||^2 = sum_i ||dC/dh_i||_F^2 */
    {
        double hd[NR], hn2 = 0.0, nn2 = 0.0, dM[NU * NU], q[NU];
        fz_grade_rates(D->Z, x, dh, hd);
        for (int i = 0; i < NR; i++) hn2 += hd[i] * hd[i];
        for (int i = 0; i < NR; i++) {
            const double *Bi = D->B + i * NX * NU;
            fz_dM(Bi, GB, dM);
            for (int b = 0; b < NX; b++) {
                for (int a = 0; a < NU; a++) {
                    double acc = 0.0;
                    for (int k = 0; k < NX; k++) acc += Bi[k * NU + a] * D->W[k * NX + b];
                    for (int c = 0; c < NU; c++) acc -= dM[a * NU + c] * C[c * NX + b];
                    q[a] = acc;
                }
                fz_solve(LM, pM, q);
                for (int a = 0; a < NU; a++) nn2 += q[a] * q[a];
            }
        }
        phi += sqrt(nn2) * sqrt(hn2) * xn;
    }
"""


def _smc_law(spec: LoopSpec) -> str:
    cdot = {"exact": _cdot_exact(), "robust": _cdot_robust(), "none": ""}[spec.cdot]
    sw = get_switching(spec.switching).c_expr
    return r"""
/* Global law (21) with adaptive laws (22) and the C'x term of (24)-(25) at (x, rho).
   Fills u, rhod, S, h, dh; returns 0, or 3 when the grades or C(h) B(h) are undefined. */
static FZ_INLINE int fz_law(const fz_in *restrict D, const double *restrict x, const double *restrict rho,
                  double *restrict u, double *restrict rhod, double *restrict S,
                  double *restrict h, double *restrict dh, int *restrict sat)
{
    int st = 0;
    if (!fz_grades(x, D->upar, h, dh)) st = 3;
    double Ah[NX * NX], Bh[NX * NU], GB[NX * NU], LM[NU * NU], C[NU * NX];
    double Ax[NX], v[NU], CB[NU * NU], LCB[NU * NU], z[NU];
    int pM[NU], pCB[NU];
    /* A(h), B(h) of (2) */
    fz_blend(h, D->A, NX * NX, Ah);
    fz_blend(h, D->B, NX * NU, Bh);
    /* C(h) = M^-1 B^T W with M = B^T G B, eq. (5); M factored once */
    for (int a = 0; a < NX; a++)
        for (int b = 0; b < NU; b++) {
            double acc = 0.0;
            for (int k = 0; k < NX; k++) acc += D->G[a * NX + k] * Bh[k * NU + b];
            GB[a * NU + b] = acc;
        }
    for (int a = 0; a < NU; a++)
        for (int b = 0; b < NU; b++) {
            double acc = 0.0;
            for (int k = 0; k < NX; k++) acc += Bh[k * NU + a] * GB[k * NU + b];
            LM[a * NU + b] = acc;
        }
    if (!fz_lu(LM, pM)) st = 3;
    for (int b = 0; b < NX; b++) {
        double col[NU];
        for (int a = 0; a < NU; a++) {
            double acc = 0.0;
            for (int k = 0; k < NX; k++) acc += Bh[k * NU + a] * D->W[k * NX + b];
            col[a] = acc;
        }
        fz_solve(LM, pM, col);
        for (int a = 0; a < NU; a++) C[a * NX + b] = col[a];
    }
    /* S = C x (5), v = C A(h) x, C B(h) */
    double xn2 = 0.0;
    for (int a = 0; a < NX; a++) {
        double acc = 0.0;
        for (int b = 0; b < NX; b++) acc += Ah[a * NX + b] * x[b];
        Ax[a] = acc;
        xn2 += x[a] * x[a];
    }
    const double xn = sqrt(xn2);
    double Sn2 = 0.0;
    for (int a = 0; a < NU; a++) {
        double s_acc = 0.0, v_acc = 0.0;
        for (int b = 0; b < NX; b++) {
            s_acc += C[a * NX + b] * x[b];
            v_acc += C[a * NX + b] * Ax[b];
        }
        S[a] = s_acc;
        v[a] = v_acc;
        Sn2 += s_acc * s_acc;
        for (int b = 0; b < NU; b++) {
            double acc = 0.0;
            for (int k = 0; k < NX; k++) acc += C[a * NX + k] * Bh[k * NU + b];
            CB[a * NU + b] = acc;
        }
    }
    const double Sn = sqrt(Sn2);
    const double cbn = fz_norm(CB);
    double phi = cbn * (rho[0] + rho[1] * xn) + D->epsilon;   /* phi-hat of (22) */
""" + cdot + r"""
    for (int a = 0; a < NU; a++) {
        const double s = S[a], w = D->boundary_layer;
        v[a] += phi * """ + sw + r""";
    }
    /* u = -(C B)^-1 [C A x + C'x + phi sw(S)], saturated to umax (21) */
    for (int k = 0; k < NU * NU; k++) LCB[k] = CB[k];
    if (!fz_lu(LCB, pCB)) st = 3;
    for (int a = 0; a < NU; a++) z[a] = v[a];
    fz_solve(LCB, pCB, z);
    *sat = 0;
    for (int a = 0; a < NU; a++) {
        double ua = -z[a];
        if (ua > D->umax || ua < -D->umax) { *sat = 1; ua = fmin(fmax(ua, -D->umax), D->umax); }
        u[a] = ua;
    }
    /* adaptive laws (22), with dead zone, leakage and the bound rho_max */
    if (Sn > D->deadzone) {
        rhod[0] = D->gamma0 * Sn * cbn;
        rhod[1] = D->gamma1 * Sn * cbn * xn;
    } else {
        rhod[0] = 0.0;
        rhod[1] = 0.0;
    }
    for (int k = 0; k < 2; k++) {
        rhod[k] -= D->leakage * rho[k];
        if (rho[k] >= D->rho_max && rhod[k] > 0.0) rhod[k] = 0.0;
    }
    return st;
}
"""


def _feedback_law() -> str:
    return r"""
/* PDC / linear state feedback u = -sum_i h_i K_i x, saturated to umax */
static FZ_INLINE int fz_law(const fz_in *D, const double *x, const double *rho, double *u, double *rhod,
                  double *S, double *h, double *dh, int *sat)
{
    int st = fz_grades(x, D->upar, h, dh) ? 0 : 3;
    (void)rho;
    *sat = 0;
    for (int a = 0; a < NU; a++) {
        double acc = 0.0;
        for (int i = 0; i < NR; i++)
            for (int b = 0; b < NX; b++) acc += h[i] * D->K[(i * NU + a) * NX + b] * x[b];
        double ua = -acc;
        if (ua > D->umax || ua < -D->umax) { *sat = 1; ua = fmin(fmax(ua, -D->umax), D->umax); }
        u[a] = ua;
        S[a] = 0.0;
    }
    rhod[0] = 0.0;
    rhod[1] = 0.0;
    return st;
}
"""


def law_c(spec: LoopSpec) -> str:
    """C of ``fz_law`` (law (21)-(22), or state feedback) for ``spec``; needs ``fz_grades``,
    the linear-algebra helpers (:data:`LINALG`) and the ``fz_in`` struct.

    Small structures get the law written out (:func:`fuzzysmc.sim._claw.unrolled_law_c`),
    larger ones the looping form below; both compute the same law from the same data.
    """
    if spec.controller != "smc":
        return _feedback_law()
    if spec.unrolled:
        return unrolled_law_c(spec.n, spec.m, spec.r, spec.p, spec.cdot, spec.switching)
    return _smc_law(spec)


DISTURBANCE = r"""
/* d(t, h): sinusoids (times h_rule when rule >= 0), steps and held noise, acting with u */
static FZ_INLINE void fz_disturbance(const fz_in *D, double t, const double *h, double *d)
{
    for (int a = 0; a < NU; a++) d[a] = 0.0;
    for (long q = 0; q < D->n_sin; q++) {
        const double *row = D->dsin + 5 * q;
        const int rule = (int)row[1];
        const double wgt = rule < 0 ? 1.0 : h[rule];
        d[(int)row[0]] += wgt * row[2] * sin(row[3] * t + row[4]);
    }
    for (long q = 0; q < D->n_step; q++) {
        const double *row = D->dstep + 3 * q;
        if (t >= row[1]) d[(int)row[0]] += row[2];
    }
    if (D->n_noise > 1) {
        long k = (long)(t / D->noise_hold);
        if (k > D->n_noise - 1) k = D->n_noise - 1;
        d[D->noise_channel] += D->noise[k];
    }
}
"""

RUN = r"""
/* Integrate the closed loop (fixed-step RK4 or Euler on plant + adaptive gains).
   O->metrics (8): IAE = int sum|x_i| dt, ISE = int sum x_i^2 dt, energy = int sum u_i^2 dt,
   total variation of u, max |u_i|, last time max|S_i| > band (-1: never), last time
   ||x|| > settle_level (-1: never), number of saturated controller updates. Integrals are
   left Riemann sums on the integration grid. */
int fz_run(const fz_in *D, fz_out *O)
{
    double x[NX], xs[NX], rho[2], rs[2], u[NU], u_prev[NU], d[NU], rhod[2], S[NU], rho_next[2];
    double h[NR], dh[NR * NP1], hs[NR], dhs[NR * NP1], kx[4][NX], kbuf[NX], kr[4][2];
    static const double ca[4] = {0.0, 0.5, 0.5, 1.0};
    static const double cw[4] = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
    for (int a = 0; a < NX; a++) x[a] = D->x0[a];
    rho[0] = D->rho0[0];
    rho[1] = D->rho0[1];
    for (int a = 0; a < NU; a++) { u[a] = 0.0; u_prev[a] = 0.0; d[a] = 0.0; S[a] = 0.0; }
    rhod[0] = rhod[1] = 0.0;
    double m_iae = 0.0, m_ise = 0.0, m_energy = 0.0, m_tv = 0.0, m_umax = 0.0;
    double m_last_s = -1.0, m_last_x = -1.0, m_sat = 0.0;
    long nrec = 0, steps_done = D->n_steps, rec_count = 1, hold_count = 0, samples = 0;
    int status = 0, sat = 0;
    const long nsteps = D->n_steps, hold = D->hold_steps, rec_every = D->record_every;
    const double dt = D->dt;
    double t_event = nsteps * dt;
    const int stages = D->method == 0 ? 4 : 1;
    const double settle2 = D->settle_level * D->settle_level;
    for (long k = 0; k <= nsteps; k++) {
        const double t = k * dt;
        /* the law at the step start; hold 0: also at every stage (continuous law),
           hold >= 1: held over hold steps (sampled data, zero-order hold), the adaptive gains
           then integrated at the controller's rate: rho_k+1 = min(rho_k + T rho'_k, rho_max) */
        if (hold == 0 || hold_count == 0) {
            if (hold > 0 && samples > 0) { rho[0] = rho_next[0]; rho[1] = rho_next[1]; }
            status = fz_law(D, x, rho, u, rhod, S, h, dh, &sat);
            if (status != 0) { t_event = t; steps_done = k; break; }
            if (sat) m_sat += 1.0;
            if (hold > 0) {
                for (int q = 0; q < 2; q++) {
                    rho_next[q] = rho[q] + D->sample_period * rhod[q];
                    if (rho_next[q] > D->rho_max) rho_next[q] = D->rho_max;
                }
                rhod[0] = rhod[1] = 0.0;  /* constant between the samples */
            }
            samples++;
            hold_count = hold;
        }
        hold_count -= 1;
        double xn2 = 0.0, sabs = 0.0;
        for (int a = 0; a < NX; a++) xn2 += x[a] * x[a];
        for (int a = 0; a < NU; a++) { sabs = fmax(sabs, fabs(S[a])); m_umax = fmax(m_umax, fabs(u[a])); }
        if (sabs > D->band) m_last_s = t;
        if (xn2 > settle2) m_last_x = t;
        if (--rec_count == 0) {
            rec_count = rec_every;
            O->t[nrec] = t;
            for (int a = 0; a < NX; a++) O->x[nrec * NX + a] = x[a];
            for (int a = 0; a < NU; a++) { O->u[nrec * NU + a] = u[a]; O->S[nrec * NU + a] = S[a]; }
            O->rho[nrec * 2] = rho[0];
            O->rho[nrec * 2 + 1] = rho[1];
            for (int i = 0; i < NR; i++) O->h[nrec * NR + i] = h[i];
            nrec++;
        }
        if (k == nsteps) break;
        for (int a = 0; a < NX; a++) { m_iae += dt * fabs(x[a]); m_ise += dt * x[a] * x[a]; }
        for (int a = 0; a < NU; a++) {
            m_energy += dt * u[a] * u[a];
            if (k > 0) m_tv += fabs(u[a] - u_prev[a]);
            u_prev[a] = u[a];
        }
        for (int s = 0; s < stages && status == 0; s++) {
            const double ts = t + ca[s] * dt;
            if (s == 0) {
                for (int a = 0; a < NX; a++) xs[a] = x[a];
                rs[0] = rho[0];
                rs[1] = rho[1];
                for (int i = 0; i < NR; i++) hs[i] = h[i];
            } else {
                for (int a = 0; a < NX; a++) xs[a] = x[a] + ca[s] * dt * kx[s - 1][a];
                rs[0] = rho[0] + ca[s] * dt * kr[s - 1][0];
                rs[1] = rho[1] + ca[s] * dt * kr[s - 1][1];
                if (hold == 0) {
                    status = fz_law(D, xs, rs, u, rhod, S, hs, dhs, &sat);
                    if (status != 0) { t_event = ts; steps_done = k; continue; }
                } else if (D->need_h) {
                    if (!fz_grades(xs, D->upar, hs, dhs)) {
                        status = 3; t_event = ts; steps_done = k; continue;
                    }
                }
            }
            if (s != 2 || D->need_h)  /* stages 2 and 3 share their time: d(t) is the same */
                fz_disturbance(D, ts, hs, d);
            fz_plant(ts, xs, u, d, D->plant_p, kbuf);
            for (int a = 0; a < NX; a++) kx[s][a] = kbuf[a];
            kr[s][0] = rhod[0];
            kr[s][1] = rhod[1];
        }
        if (status != 0) {
            /* a stage state that is no longer finite: the discretised loop diverged */
            for (int a = 0; a < NX; a++) if (!isfinite(xs[a])) status = 1;
            break;
        }
        if (stages == 4) {
            for (int a = 0; a < NX; a++)
                x[a] += dt * (cw[0] * kx[0][a] + cw[1] * kx[1][a] + cw[2] * kx[2][a] + cw[3] * kx[3][a]);
            for (int q = 0; q < 2; q++)
                rho[q] += dt * (cw[0] * kr[0][q] + cw[1] * kr[1][q] + cw[2] * kr[2][q] + cw[3] * kr[3][q]);
        } else {
            for (int a = 0; a < NX; a++) x[a] += dt * kx[0][a];
            rho[0] += dt * kr[0][0];
            rho[1] += dt * kr[0][1];
        }
        for (int q = 0; q < 2; q++) if (rho[q] > D->rho_max) rho[q] = D->rho_max;
        for (int a = 0; a < NX; a++) {
            if (!isfinite(x[a])) status = 1;
            else if (fabs(x[a]) > D->divergence_bound && status == 0) status = 2;
        }
        if (status != 0) { t_event = t + dt; steps_done = k + 1; break; }
    }
    O->metrics[0] = m_iae;
    O->metrics[1] = m_ise;
    O->metrics[2] = m_energy;
    O->metrics[3] = m_tv;
    O->metrics[4] = m_umax;
    O->metrics[5] = m_last_s;
    O->metrics[6] = m_last_x;
    O->metrics[7] = m_sat;
    O->n_records = nrec;
    O->steps = steps_done;
    O->t_event = t_event;
    O->status = status;
    return status;
}
"""


def render(spec: LoopSpec) -> str:
    """The whole C source of the closed loop ``spec``."""
    parts = [
        "/* Generated by fuzzysmc.sim._cgen; do not edit. */",
        "#include <math.h>",
        PRELUDE,
        sizes_c(spec.n, spec.m, spec.r, spec.p),
        struct_c("fz_in", IN_FIELDS),
        struct_c("fz_out", OUT_FIELDS),
        C_SIGMOID,
        spec.grades,
        spec.plant,
        LINALG,
        law_c(spec),
        DISTURBANCE,
        RUN,
    ]
    return "\n".join(parts)
