/* fmu_me.c: the model-exchange functions of the plant FMU (FZ_NX, FMU_VR_X, FMU_VR_U,
 * FMU_VR_D, fz_plant and the instance's parameters p). */
fmi2Status fmi2EnterEventMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    (void)c;
    e->newDiscreteStatesNeeded = fmi2False; e->terminateSimulation = fmi2False;
    e->nominalsOfContinuousStatesChanged = fmi2False; e->valuesOfContinuousStatesChanged = fmi2False;
    e->nextEventTimeDefined = fmi2False; e->nextEventTime = 0.0;
    return fmi2OK;
}
fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *term)
{ (void)c; (void)noSet; *enter = fmi2False; *term = fmi2False; return fmi2OK; }
fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{ ((fmu_inst *)c)->time = t; ((fmu_inst *)c)->dirty = 1; return fmi2OK; }
fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    if (n != FZ_NX) return fmi2Error;
    for (size_t a = 0; a < n; a++) m->v[FMU_VR_X + a] = x[a];
    m->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    if (n != FZ_NX) return fmi2Error;
    for (size_t a = 0; a < n; a++) x[a] = m->v[FMU_VR_X + a];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real der[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    if (n != FZ_NX) return fmi2Error;
    fz_plant(m->time, m->v + FMU_VR_X, m->v + FMU_VR_U, m->v + FMU_VR_D, m->p, der);
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n)
{ (void)c; (void)e; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{ (void)c; for (size_t a = 0; a < n; a++) x[a] = 1.0; return fmi2OK; }
