/* fz_linalg.h: the small dense linear algebra of law (21) (row-major arrays).
 *
 * Needs fz_base.h and the unit's sizes FZ_NX (states), FZ_NU (inputs), FZ_NR (rules),
 * FZ_NP (premise variables) and FZ_NP1 (= max(FZ_NP, 1), for array sizes).
 */

/* LU with partial pivoting of the FZ_NU x FZ_NU matrix M in place; 0 when singular (a pivot
   not above 1e-14 of the largest entry, or not a number): such a pivot is replaced by 1, so
   neither fz_lu nor fz_solve ever divides by zero (a caller discards the factors then) */
static inline int fz_lu(fz_real *M, int *piv)
{
    fz_real sc = FZ_R(0.0);
    for (int k = 0; k < FZ_NU * FZ_NU; k++) sc = fz_fmax(sc, fz_fabs(M[k]));
    int ok = sc > FZ_R(0.0);
    for (int k = 0; k < FZ_NU; k++) {
        int best = k;
        for (int i = k + 1; i < FZ_NU; i++)
            if (fz_fabs(M[i * FZ_NU + k]) > fz_fabs(M[best * FZ_NU + k])) best = i;
        piv[k] = best;
        if (best != k)
            for (int j = 0; j < FZ_NU; j++) {
                fz_real tmp = M[k * FZ_NU + j];
                M[k * FZ_NU + j] = M[best * FZ_NU + j];
                M[best * FZ_NU + j] = tmp;
            }
        if (!(fz_fabs(M[k * FZ_NU + k]) > FZ_R(1e-14) * sc)) {
            ok = 0;  /* the factors are not used: a unit pivot keeps every division defined */
            M[k * FZ_NU + k] = FZ_R(1.0);
        }
        for (int i = k + 1; i < FZ_NU; i++) {
            fz_real l = M[i * FZ_NU + k] / M[k * FZ_NU + k];
            M[i * FZ_NU + k] = l;
            for (int j = k + 1; j < FZ_NU; j++) M[i * FZ_NU + j] -= l * M[k * FZ_NU + j];
        }
    }
    return ok;
}

/* b := LU^-1 b with the factors of fz_lu (P M = L U, the rows of L swapped with M's): every
   row interchange first, then L y = P b, then U b = y (LAPACK's getrs order) */
static inline void fz_solve(const fz_real *LU, const int *piv, fz_real *b)
{
    for (int k = 0; k < FZ_NU; k++)
        if (piv[k] != k) {
            fz_real tmp = b[k];
            b[k] = b[piv[k]];
            b[piv[k]] = tmp;
        }
    for (int k = 0; k < FZ_NU; k++)
        for (int i = k + 1; i < FZ_NU; i++) b[i] -= LU[i * FZ_NU + k] * b[k];
    for (int k = FZ_NU - 1; k >= 0; k--) {
        fz_real acc = b[k];
        for (int j = k + 1; j < FZ_NU; j++) acc -= LU[k * FZ_NU + j] * b[j];
        b[k] = acc / LU[k * FZ_NU + k];
    }
}

/* out = sum_i w_i M_i over the FZ_NR matrices of `size` entries of `stack` (the blends of (2)) */
static inline void fz_blend(const fz_real *w, const fz_real *stack, int size, fz_real *out)
{
    for (int k = 0; k < size; k++) {
        fz_real acc = FZ_R(0.0);
        for (int i = 0; i < FZ_NR; i++) acc += w[i] * stack[i * size + k];
        out[k] = acc;
    }
}

/* ||M|| of (22): |M| for 1 x 1, the spectral norm in closed form for 2 x 2, Frobenius above */
static inline fz_real fz_norm(const fz_real *M)
{
#if FZ_NU == 1
    return fz_fabs(M[0]);
#elif FZ_NU == 2
    return FZ_R(0.5) * (fz_hypot(M[0] + M[3], M[2] - M[1]) + fz_hypot(M[0] - M[3], M[1] + M[2]));
#else
    fz_real acc = FZ_R(0.0);
    for (int k = 0; k < FZ_NU * FZ_NU; k++) acc += M[k] * M[k];
    return fz_sqrt(acc);
#endif
}
