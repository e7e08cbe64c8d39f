/* fz_quot.h: the guarded division of printed expressions (a sector model's premise
 * variables). Needs fz_base.h; emitted only where an expression divides. */
#ifndef FZ_QUOT_H
#define FZ_QUOT_H
/* n / d after its guard, for the divisions of printed expressions (a sector model's premise
   variables, fuzzysmc._ccode in unit mode): *ok := 0 where d is zero (the caller's status is
   then FZ_LAW_UNDEFINED), and the division is by 1 there (FZ_DIVISOR) */
static inline fz_real fz_quot(fz_real n, fz_real d, int *ok)
{
    const int good = fz_fabs(d) > FZ_R(0.0);
    if (!good) *ok = 0;
    return n / FZ_DIVISOR(good, d);
}
#endif
