/* fz_sigmoid.h: the logistic 1 / (1 + exp(-a (z - c))) that never overflows (sigmf and the
 * memberships built on it, fuzzysmc.fuzzy._membership). Needs fz_base.h. */
static inline fz_real fz_sig(fz_real z, fz_real a, fz_real c)
{
    const fz_real arg = -a * (z - c);
    fz_real s;
    if (arg >= FZ_R(0.0)) {
        const fz_real e = fz_exp(-arg);
        s = e / (FZ_R(1.0) + e);
    } else {
        s = FZ_R(1.0) / (FZ_R(1.0) + fz_exp(arg));
    }
    return s;
}
