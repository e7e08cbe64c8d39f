/* fz_rates.h: what the C'x term of (24)-(25) adds to fz_linalg.h (included only when the
 * law compensates C'x: FZ_CDOT is FZ_CDOT_EXACT or FZ_CDOT_ROBUST).
 *
 * Needs fz_base.h and the sizes FZ_NX, FZ_NU, FZ_NR, FZ_NP and FZ_NP1.
 */

/* grade rates h_i' = sum_j dh_i/dz_j z_j' with the premise rates z' = Z x */
static inline void fz_grade_rates(const fz_real *Z, const fz_real *x, const fz_real *dh,
                                  fz_real *hd)
{
    fz_real zd[FZ_NP1];
    for (int j = 0; j < FZ_NP; j++) {
        fz_real acc = FZ_R(0.0);
        for (int b = 0; b < FZ_NX; b++) acc += Z[j * FZ_NX + b] * x[b];
        zd[j] = acc;
    }
    for (int i = 0; i < FZ_NR; i++) {
        fz_real acc = FZ_R(0.0);
        for (int j = 0; j < FZ_NP; j++) acc += dh[i * FZ_NP + j] * zd[j];
        hd[i] = acc;
    }
}

/* dM = dB^T G B + B^T G dB (G symmetric; GB = G B): M = B^T G B differentiated along dB (24) */
static inline void fz_dM(const fz_real *dB, const fz_real *GB, fz_real *dM)
{
    for (int a = 0; a < FZ_NU; a++)
        for (int b = 0; b < FZ_NU; b++) {
            fz_real acc = FZ_R(0.0);
            for (int k = 0; k < FZ_NX; k++)
                acc += dB[k * FZ_NU + a] * GB[k * FZ_NU + b] + GB[k * FZ_NU + a] * dB[k * FZ_NU + b];
            dM[a * FZ_NU + b] = acc;
        }
}
