/* fmu_cs.c: fmi2DoStep of a co-simulation FMU. The FMU steps with its own fixed step
 * FMU_CS_STEP (s); a communication step must be a whole number of them, at most
 * FMU_CS_MAX_STEPS, and the communication point must be the FMU's own time
 * t0 + steps FMU_CS_STEP (to 1e-9 of the step: a master that lost or repeated a step is
 * refused). fmu_dostep(m, k), defined by the FMU, does k steps and returns fmi2OK, or
 * fmi2Discard with the FMU's state unchanged. */
static fmi2Status fmu_dostep(fmu_inst *m, long k);

fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    (void)noSetPrior;
    if (m != NULL && fmu_allowed(m, FMU_STEP, "fmi2DoStep")) {
        const double whole = floor(h / FMU_CS_STEP + 0.5);
        char msg[300];
        if (!(h > 0.0 && whole >= 1.0 && whole <= (double)FMU_CS_MAX_STEPS &&
              fabs(h - whole * FMU_CS_STEP) <= 1e-9 * h)) {
            snprintf(msg, sizeof msg, "fmi2DoStep: communicationStepSize %.17g s must be %s of "
                     "the FMU's step %.17g s", h,
                     FMU_CS_MAX_STEPS == 1 ? "the period" : "a whole number", FMU_CS_STEP);
            st = fmu_error(m, msg);
        } else if (!(fabs(t - m->time) <= 1e-9 * (fabs(m->time) + h))) {
            snprintf(msg, sizeof msg, "fmi2DoStep: currentCommunicationPoint %.17g s is not the "
                     "FMU's time %.17g s (a step was lost or repeated)", t, m->time);
            st = fmu_error(m, msg);
        } else {
            st = fmu_dostep(m, (long)whole);
            if (st == fmi2OK) {
                m->steps += (long)whole;
                m->time = m->t0 + (double)m->steps * FMU_CS_STEP;
            } else {
                m->mode = FMU_STEP_FAILED;
            }
            m->dirty = 1;
        }
    }
    return st;
}
