/* fmu_me.c: the model-exchange functions of the plant FMU (FZ_NX, FMU_VR_X and the plant's
 * fmu_derivatives(m, der): the plant's right-hand side at the instance's time, state and
 * inputs). */
fmi2Status fmi2EnterEventMode(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_CONTINUOUS, "fmi2EnterEventMode")) {
        m->mode = FMU_EVENT;
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2NewDiscreteStates(fmi2Component c, fmi2EventInfo *e)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_EVENT, "fmi2NewDiscreteStates")) {
        if (e == NULL) {
            st = fmu_error(m, "fmi2NewDiscreteStates: eventInfo is NULL");
        } else {  /* no events: the plant is continuous */
            e->newDiscreteStatesNeeded = fmi2False;
            e->terminateSimulation = fmi2False;
            e->nominalsOfContinuousStatesChanged = fmi2False;
            e->valuesOfContinuousStatesChanged = fmi2False;
            e->nextEventTimeDefined = fmi2False;
            e->nextEventTime = 0.0;
            st = fmi2OK;
        }
    }
    return st;
}

fmi2Status fmi2EnterContinuousTimeMode(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_EVENT, "fmi2EnterContinuousTimeMode")) {
        m->mode = FMU_CONTINUOUS;
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2CompletedIntegratorStep(fmi2Component c, fmi2Boolean noSet, fmi2Boolean *enter,
                                       fmi2Boolean *term)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    (void)noSet;
    if (m != NULL && fmu_allowed(m, FMU_CONTINUOUS, "fmi2CompletedIntegratorStep")) {
        if (enter == NULL || term == NULL) {
            st = fmu_error(m, "fmi2CompletedIntegratorStep: an argument is NULL");
        } else {
            *enter = fmi2False;
            *term = fmi2False;
            st = fmi2OK;
        }
    }
    return st;
}

fmi2Status fmi2SetTime(fmi2Component c, fmi2Real t)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_EVENT | FMU_CONTINUOUS, "fmi2SetTime")) {
        m->time = t;
        m->dirty = 1;
        st = fmi2OK;
    }
    return st;
}

/* n must be the number of states; the arrays must be given */
static int fmu_states_arg(fmu_inst *m, const void *x, size_t n, const char *function)
{
    int ok = x != NULL && n == FZ_NX;
    if (!ok) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s: expected an array of %d values (the continuous states)",
                 function, FZ_NX);
        fmu_error(m, msg);
    }
    return ok;
}

fmi2Status fmi2SetContinuousStates(fmi2Component c, const fmi2Real x[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_CONTINUOUS, "fmi2SetContinuousStates") &&
        fmu_states_arg(m, x, n, "fmi2SetContinuousStates")) {
        for (size_t a = 0; a < n; a++) m->v[FMU_VR_X + a] = x[a];
        m->dirty = 1;
        st = fmi2OK;
    }
    return st;
}

#define FMU_ME_READABLE (FMU_INIT | FMU_EVENT | FMU_CONTINUOUS | FMU_TERMINATED | FMU_ERROR)

fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_ME_READABLE, "fmi2GetContinuousStates") &&
        fmu_states_arg(m, x, n, "fmi2GetContinuousStates")) {
        for (size_t a = 0; a < n; a++) x[a] = m->v[FMU_VR_X + a];
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real der[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_ME_READABLE, "fmi2GetDerivatives") &&
        fmu_states_arg(m, der, n, "fmi2GetDerivatives")) {
        fmu_derivatives(m, der);
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    (void)e;
    if (m != NULL && fmu_allowed(m, FMU_ME_READABLE, "fmi2GetEventIndicators"))
        st = n == 0 ? fmi2OK : fmu_error(m, "fmi2GetEventIndicators: the plant has no event "
                                         "indicators (numberOfEventIndicators = 0)");
    return st;
}

fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_INSTANTIATED | FMU_ME_READABLE,
                                 "fmi2GetNominalsOfContinuousStates") &&
        fmu_states_arg(m, x, n, "fmi2GetNominalsOfContinuousStates")) {
        for (size_t a = 0; a < n; a++) x[a] = 1.0;
        st = fmi2OK;
    }
    return st;
}
