/* fz_feedback.h: PDC / linear state feedback u = -sum_i h_i K_i x, saturated to umax, with
 * the signature of fz_law (fz_law.h) so that the engine's loop runs either; it has no
 * adaptive gains (rho is not read, rho' = 0, S = 0).
 *
 * Needs fz_base.h, the grade function fz_grades, the data FZ_D(K), FZ_D(upar), FZ_D(umax)
 * and the status codes FZ_OK, FZ_LAW_UNDEFINED.
 */
static FZ_INLINE int fz_feedback(const fz_in *D, const fz_real *x, fz_real *u, fz_real *rhod,
                                 fz_real *S, fz_real *h, fz_real *dh, int *sat)
{
    int st = fz_grades(x, FZ_D(upar), h, dh) ? FZ_OK : FZ_LAW_UNDEFINED;
    *sat = 0;
    for (int a = 0; a < FZ_NU; a++) {
        fz_real acc = FZ_R(0.0);
        for (int i = 0; i < FZ_NR; i++)
            for (int b = 0; b < FZ_NX; b++) acc += h[i] * FZ_D(K)[(i * FZ_NU + a) * FZ_NX + b] * x[b];
        fz_real ua = -acc;
        if (ua > FZ_D(umax) || ua < -FZ_D(umax)) {
            *sat = 1;
            ua = fz_fmin(fz_fmax(ua, -FZ_D(umax)), FZ_D(umax));
        }
        u[a] = ua;
        S[a] = FZ_R(0.0);
    }
    rhod[0] = FZ_R(0.0);
    rhod[1] = FZ_R(0.0);
    return st;
}
#define fz_law(D, x, rho, u, rhod, S, h, dh, sat) fz_feedback(D, x, u, rhod, S, h, dh, sat)
