/* fz_disturbance.h: d(t, h), the disturbance acting with u: sinusoids (times h_rule when their
 * rule column is >= 0), steps, and held noise values (fuzzysmc.sim._disturbance).
 * Needs fz_base.h, FZ_NU and the fz_in fields dsin, n_sin, dstep, n_step, noise, n_noise,
 * noise_hold, noise_channel. */
static FZ_INLINE void fz_disturbance(const fz_in *D, fz_real t, const fz_real *h, fz_real *d)
{
    for (int a = 0; a < FZ_NU; a++) d[a] = FZ_R(0.0);
    for (long q = 0; q < D->n_sin; q++) {
        const fz_real *row = D->dsin + 5 * q;
        const int rule = (int)row[1];
        const fz_real wgt = rule < 0 ? FZ_R(1.0) : h[rule];
        d[(int)row[0]] += wgt * row[2] * fz_sin(row[3] * t + row[4]);
    }
    for (long q = 0; q < D->n_step; q++) {
        const fz_real *row = D->dstep + 3 * q;
        if (t >= row[1]) d[(int)row[0]] += row[2];
    }
    if (D->n_noise > 1) {
        long k = (long)(t / D->noise_hold);
        if (k > D->n_noise - 1) k = D->n_noise - 1;
        d[D->noise_channel] += D->noise[k];
    }
}
