/* fmu_cs.c: the co-simulation functions of the controller FMU (FMU_PERIOD, fmu_dostep). */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{ (void)c; (void)vr; (void)o; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{ (void)c; (void)vr; (void)o; (void)v; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2DoStep(fmi2Component c, fmi2Real t, fmi2Real h, fmi2Boolean noSetPrior)
{
    fmu_inst *m = (fmu_inst *)c;
    (void)noSetPrior;
    if (!(fabs(h - FMU_PERIOD) <= 1e-9 * FMU_PERIOD)) {
        fmu_log(m, fmi2Error, "the communication step must be the controller's period");
        return fmi2Error;
    }
    int st = fmu_dostep(m);
    m->dirty = 1;
    if (st != 0) {  /* the controller's state is kept: the step did not happen */
        fmu_log(m, fmi2Discard, "the law is undefined or not finite at the inputs: step "
                "discarded, the gains kept");
        return fmi2Discard;
    }
    m->time = t + h;
    return fmi2OK;
}
fmi2Status fmi2CancelStep(fmi2Component c) { (void)c; return fmi2Error; }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{ (void)c; (void)k; *v = fmi2OK; return fmi2OK; }
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{ *v = ((fmu_inst *)c)->time; return k == fmi2LastSuccessfulTime ? fmi2OK : fmi2Discard; }
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{ (void)c; (void)k; *v = fmi2False; return fmi2Discard; }
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
