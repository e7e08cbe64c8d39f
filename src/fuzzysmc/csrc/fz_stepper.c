/* fz_stepper.c: one integration step of the plant alone with u held, the stages of fz_run's
 * sampled-data loop in the same order (fuzzysmc.deploy: the exported controller in closed
 * loop with the engine's plant). Needs what fz_loop.c needs, without the law. */
void fz_plant_step(const fz_in *D, fz_real t, fz_real dt, fz_real *x, const fz_real *u,
                   const fz_real *p)
{
    fz_real xs[FZ_NX], kx[FZ_RK_STAGES * FZ_NX], d[FZ_NU], hs[FZ_NR];
    for (int i = 0; i < FZ_NR; i++) hs[i] = FZ_R(0.0);
    for (int a = 0; a < FZ_NU; a++) d[a] = FZ_R(0.0);
    for (int s = 0; s < FZ_RK_STAGES; s++) {
        const fz_real ts = t + fz_rk_c[s] * dt;
        if (s == 0)
            for (int a = 0; a < FZ_NX; a++) xs[a] = x[a];
        else
            fz_rk_stage(s, x, kx, FZ_NX, dt, xs);
        if (fz_rk_new_time[s]) fz_disturbance(D, ts, hs, d);
        fz_plant(ts, xs, u, d, p, kx + s * FZ_NX);
    }
    fz_rk_update(x, kx, FZ_NX, dt);
}
