/* fz_law.h: the looping form of the control law (21)-(22), for structures too large to write
 * out (fuzzysmc.sim._cgen.law_unit; the written-out form computes the same law from the same
 * data).
 *
 * Needs fz_base.h, fz_linalg.h (and fz_rates.h when C'x is compensated), the grade function
 * fz_grades, the law's data read as FZ_D(field) (the fz_in struct D: FZ_D(A) is D->A in the
 * engine, the design's constant in an exported controller) and:
 *   FZ_CDOT      FZ_CDOT_NONE, FZ_CDOT_EXACT (24) or FZ_CDOT_ROBUST (25)
 *   FZ_SWITCH(s, w)  the switching function of one component s of S, width w
 *   FZ_OK, FZ_LAW_UNDEFINED  status codes (fuzzysmc.sim._status.Status)
 * fz_law fills u, rhod, S, h, dh and sat; it returns FZ_OK, or FZ_LAW_UNDEFINED when the
 * grades or C(h) B(h) are undefined at x.
 */
#define FZ_CDOT_NONE 0
#define FZ_CDOT_EXACT 1
#define FZ_CDOT_ROBUST 2

/* Global law (21) with adaptive laws (22) and the C'x term of (24)-(25) at (x, rho) */
static FZ_INLINE int fz_law(const fz_in *restrict D, const fz_real *restrict x,
                            const fz_real *restrict rho, fz_real *restrict u,
                            fz_real *restrict rhod, fz_real *restrict S, fz_real *restrict h,
                            fz_real *restrict dh, int *restrict sat)
{
    int st = FZ_OK;
    if (!fz_grades(x, FZ_D(upar), h, dh)) st = FZ_LAW_UNDEFINED;
    fz_real Ah[FZ_NX * FZ_NX], Bh[FZ_NX * FZ_NU], GB[FZ_NX * FZ_NU], LM[FZ_NU * FZ_NU];
    fz_real C[FZ_NU * FZ_NX], Ax[FZ_NX], v[FZ_NU], CB[FZ_NU * FZ_NU], LCB[FZ_NU * FZ_NU];
    fz_real z[FZ_NU];
    int pM[FZ_NU], pCB[FZ_NU];
    /* A(h), B(h) of (2) */
    fz_blend(h, FZ_D(A), FZ_NX * FZ_NX, Ah);
    fz_blend(h, FZ_D(B), FZ_NX * FZ_NU, Bh);
    /* C(h) = M^-1 B^T W with M = B^T G B, eq. (5); M factored once */
    for (int a = 0; a < FZ_NX; a++)
        for (int b = 0; b < FZ_NU; b++) {
            fz_real acc = FZ_R(0.0);
            for (int k = 0; k < FZ_NX; k++) acc += FZ_D(G)[a * FZ_NX + k] * Bh[k * FZ_NU + b];
            GB[a * FZ_NU + b] = acc;
        }
    for (int a = 0; a < FZ_NU; a++)
        for (int b = 0; b < FZ_NU; b++) {
            fz_real acc = FZ_R(0.0);
            for (int k = 0; k < FZ_NX; k++) acc += Bh[k * FZ_NU + a] * GB[k * FZ_NU + b];
            LM[a * FZ_NU + b] = acc;
        }
    if (!fz_lu(LM, pM)) st = FZ_LAW_UNDEFINED;
    for (int b = 0; b < FZ_NX; b++) {
        fz_real col[FZ_NU];
        for (int a = 0; a < FZ_NU; a++) {
            fz_real acc = FZ_R(0.0);
            for (int k = 0; k < FZ_NX; k++) acc += Bh[k * FZ_NU + a] * FZ_D(W)[k * FZ_NX + b];
            col[a] = acc;
        }
        fz_solve(LM, pM, col);
        for (int a = 0; a < FZ_NU; a++) C[a * FZ_NX + b] = col[a];
    }
    /* S = C x (5), v = C A(h) x, C B(h) */
    fz_real xn2 = FZ_R(0.0);
    for (int a = 0; a < FZ_NX; a++) {
        fz_real acc = FZ_R(0.0);
        for (int b = 0; b < FZ_NX; b++) acc += Ah[a * FZ_NX + b] * x[b];
        Ax[a] = acc;
        xn2 += x[a] * x[a];
    }
    const fz_real xn = fz_sqrt(xn2);
    fz_real Sn2 = FZ_R(0.0);
    for (int a = 0; a < FZ_NU; a++) {
        fz_real s_acc = FZ_R(0.0), v_acc = FZ_R(0.0);
        for (int b = 0; b < FZ_NX; b++) {
            s_acc += C[a * FZ_NX + b] * x[b];
            v_acc += C[a * FZ_NX + b] * Ax[b];
        }
        S[a] = s_acc;
        v[a] = v_acc;
        Sn2 += s_acc * s_acc;
        for (int b = 0; b < FZ_NU; b++) {
            fz_real acc = FZ_R(0.0);
            for (int k = 0; k < FZ_NX; k++) acc += C[a * FZ_NX + k] * Bh[k * FZ_NU + b];
            CB[a * FZ_NU + b] = acc;
        }
    }
    const fz_real Sn = fz_sqrt(Sn2);
    const fz_real cbn = fz_norm(CB);
    fz_real phi = cbn * (rho[0] + rho[1] * xn) + FZ_D(epsilon);   /* phi-hat of (22) */
#if FZ_CDOT == FZ_CDOT_EXACT
    /* C'x = M^-1 (B'^T W x - M' S), B' = sum h_i' B_i, M' = B'^T G B + B^T G B' (24) */
    {
        fz_real hd[FZ_NR], dB[FZ_NX * FZ_NU], dM[FZ_NU * FZ_NU], Wx[FZ_NX], q[FZ_NU];
        fz_grade_rates(FZ_D(Z), x, dh, hd);
        fz_blend(hd, FZ_D(B), FZ_NX * FZ_NU, dB);
        fz_dM(dB, GB, dM);
        for (int a = 0; a < FZ_NX; a++) {
            fz_real acc = FZ_R(0.0);
            for (int b = 0; b < FZ_NX; b++) acc += FZ_D(W)[a * FZ_NX + b] * x[b];
            Wx[a] = acc;
        }
        for (int a = 0; a < FZ_NU; a++) {
            fz_real acc = FZ_R(0.0);
            for (int k = 0; k < FZ_NX; k++) acc += dB[k * FZ_NU + a] * Wx[k];
            for (int b = 0; b < FZ_NU; b++) acc -= dM[a * FZ_NU + b] * S[b];
            q[a] = acc;
        }
        fz_solve(LM, pM, q);
        for (int a = 0; a < FZ_NU; a++) v[a] += q[a];
    }
#elif FZ_CDOT == FZ_CDOT_ROBUST
    /* the paper's bound ||N|| ||h'|| ||x|| of (22)/(25): ||N||^2 = sum_i ||dC/dh_i||_F^2 */
    {
        fz_real hd[FZ_NR], hn2 = FZ_R(0.0), nn2 = FZ_R(0.0), dM[FZ_NU * FZ_NU], q[FZ_NU];
        fz_grade_rates(FZ_D(Z), x, dh, hd);
        for (int i = 0; i < FZ_NR; i++) hn2 += hd[i] * hd[i];
        for (int i = 0; i < FZ_NR; i++) {
            const fz_real *Bi = FZ_D(B) + i * FZ_NX * FZ_NU;
            fz_dM(Bi, GB, dM);
            for (int b = 0; b < FZ_NX; b++) {
                for (int a = 0; a < FZ_NU; a++) {
                    fz_real acc = FZ_R(0.0);
                    for (int k = 0; k < FZ_NX; k++) acc += Bi[k * FZ_NU + a] * FZ_D(W)[k * FZ_NX + b];
                    for (int c = 0; c < FZ_NU; c++) acc -= dM[a * FZ_NU + c] * C[c * FZ_NX + b];
                    q[a] = acc;
                }
                fz_solve(LM, pM, q);
                for (int a = 0; a < FZ_NU; a++) nn2 += q[a] * q[a];
            }
        }
        phi += fz_sqrt(nn2) * fz_sqrt(hn2) * xn;
    }
#endif
    for (int a = 0; a < FZ_NU; a++) v[a] += phi * FZ_SWITCH(S[a], FZ_D(boundary_layer));
    /* u = -(C B)^-1 [C A x + C'x + phi sw(S)], saturated to umax (21) */
    for (int k = 0; k < FZ_NU * FZ_NU; k++) LCB[k] = CB[k];
    if (!fz_lu(LCB, pCB)) st = FZ_LAW_UNDEFINED;
    for (int a = 0; a < FZ_NU; a++) z[a] = v[a];
    fz_solve(LCB, pCB, z);
    *sat = 0;
    for (int a = 0; a < FZ_NU; a++) {
        fz_real ua = -z[a];
        if (ua > FZ_D(umax) || ua < -FZ_D(umax)) {
            *sat = 1;
            ua = fz_fmin(fz_fmax(ua, -FZ_D(umax)), FZ_D(umax));
        }
        u[a] = ua;
    }
    /* adaptive laws (22), with dead zone, leakage and the bound rho_max */
    if (Sn > FZ_D(deadzone)) {
        rhod[0] = FZ_D(gamma0) * Sn * cbn;
        rhod[1] = FZ_D(gamma1) * Sn * cbn * xn;
    } else {
        rhod[0] = FZ_R(0.0);
        rhod[1] = FZ_R(0.0);
    }
    for (int k = 0; k < 2; k++) {
        rhod[k] -= FZ_D(leakage) * rho[k];
        if (rho[k] >= FZ_D(rho_max) && rhod[k] > FZ_R(0.0)) rhod[k] = FZ_R(0.0);
    }
    return st;
}
