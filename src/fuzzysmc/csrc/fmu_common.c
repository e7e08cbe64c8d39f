/* fmu_common.c: the instance, its state machine, the logger and the fmi2 functions every
 * fuzzysmc FMU has (FMI 2.0, sections 2.1 and 3.2.3 / 4.2.4 for the call sequences).
 *
 * Needs, before it: FMU_NV (number of variables), FMU_TYPES (the bits FMU_ME_BIT and
 * FMU_CS_BIT of the interfaces it provides), FMU_GUID, FMU_STATE_FIELDS (the FMU's own
 * instance fields), FMU_SET[FMU_NV] (when each variable may be set: FMU_SET_NEVER,
 * FMU_SET_START before the end of initialisation, FMU_SET_INPUT in every mode; the codes are
 * defined with the table) and
 * FMU_NAME[FMU_NV] (the variables' names, for the messages); after it, each FMU defines
 * fmu_defaults (the start values), fmu_start (the end of initialisation) and fmu_outputs
 * (every computed value from the current ones).
 *
 * Memory comes from the environment's allocateMemory / freeMemory, which FMI 2.0 requires
 * (instantiation without them is refused); the instance name is copied. A call in a mode
 * that does not allow it, a bad argument or a variable that may not be set returns fmi2Error
 * with a logged message; after fmi2Error the instance accepts only the getters, fmi2Reset and
 * fmi2FreeInstance (the FMI 2.0 error state).
 */
#include <stdio.h>
#include <string.h>
#include "fmi2Functions.h"

#define FMU_ME_BIT 1
#define FMU_CS_BIT 2

/* modes of the FMI 2.0 state machines (one bit each, so that a call names the modes it allows) */
#define FMU_INSTANTIATED 1
#define FMU_INIT 2
#define FMU_EVENT 4        /* model exchange: event mode */
#define FMU_CONTINUOUS 8   /* model exchange: continuous-time mode */
#define FMU_STEP 16        /* co-simulation: step complete */
#define FMU_STEP_FAILED 32 /* co-simulation: a step returned fmi2Discard */
#define FMU_TERMINATED 64
#define FMU_ERROR 128
#define FMU_RUNNING (FMU_EVENT | FMU_CONTINUOUS | FMU_STEP)
#define FMU_READABLE (FMU_INIT | FMU_RUNNING | FMU_STEP_FAILED | FMU_TERMINATED | FMU_ERROR)

typedef struct {
    fmi2Real v[FMU_NV];          /* every variable by value reference */
    fmi2Real t0;                 /* the start time of fmi2SetupExperiment */
    fmi2Real time;
    long steps;                  /* co-simulation: internal steps done since t0 */
    fmi2CallbackFunctions cb;
    char *name;                  /* a copy of the instance name */
    fmi2Type type;
    int mode;
    int dirty;                   /* values changed since the outputs were computed */
    FMU_STATE_FIELDS
} fmu_inst;

/* defined by each FMU (after this common part) */
static void fmu_defaults(fmu_inst *m);
static void fmu_start(fmu_inst *m);
static void fmu_outputs(fmu_inst *m);

/* msg as the logger's format (FMI 2.0 passes a printf format: every % doubled, so that a
   logger that formats and one that does not, as FMPy's, show the same text) */
static void fmu_format(char *out, size_t size, const char *msg)
{
    size_t k = 0;
    for (const char *p = msg; *p != '\0' && k + 2 < size; p++) {
        out[k++] = *p;
        if (*p == '%') out[k++] = '%';
    }
    out[k] = '\0';
}

static void fmu_log(const fmu_inst *m, fmi2Status st, const char *msg)
{
    if (m->cb.logger) {
        char text[400];
        fmu_format(text, sizeof text, msg);
        m->cb.logger(m->cb.componentEnvironment, m->name, st,
                     st == fmi2Error ? "logStatusError" : "logStatusWarning", text);
    }
}

/* fmi2Error with a message; the instance enters the error state */
static fmi2Status fmu_error(fmu_inst *m, const char *msg)
{
    fmu_log(m, fmi2Error, msg);
    m->mode = FMU_ERROR;
    return fmi2Error;
}

/* 1 when the instance is in one of `modes`; else the error, naming the function */
static int fmu_allowed(fmu_inst *m, int modes, const char *function)
{
    int ok = (m->mode & modes) != 0;
    if (!ok) {
        char msg[160];
        snprintf(msg, sizeof msg, "%s is not allowed in the current state (FMI 2.0 call "
                 "sequence): the instance is %s", function,
                 m->mode == FMU_INSTANTIATED ? "instantiated, not initialised" :
                 m->mode == FMU_INIT ? "in initialisation mode" :
                 m->mode == FMU_EVENT ? "in event mode" :
                 m->mode == FMU_CONTINUOUS ? "in continuous-time mode" :
                 m->mode == FMU_STEP ? "stepping" :
                 m->mode == FMU_STEP_FAILED ? "after a discarded step" :
                 m->mode == FMU_TERMINATED ? "terminated" : "in the error state");
        fmu_error(m, msg);
    }
    return ok;
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }

fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2OK;
    if (m == NULL) st = fmi2Error;
    else if (on && n > 0 && cat == NULL) st = fmu_error(m, "fmi2SetDebugLogging: categories is NULL");
    return st;  /* the FMU logs only warnings and errors, whatever the categories */
}

static void fmu_refuse(const fmi2CallbackFunctions *cb, fmi2String name, const char *msg)
{
    if (cb != NULL && cb->logger != NULL) {
        char text[400];
        fmu_format(text, sizeof text, msg);
        cb->logger(cb->componentEnvironment, name ? name : "", fmi2Error, "logStatusError", text);
    }
}

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    fmu_inst *m = NULL;
    (void)location; (void)visible; (void)logging;
    if (cb == NULL || cb->allocateMemory == NULL || cb->freeMemory == NULL)
        fmu_refuse(cb, name, "fmi2Instantiate: the callbacks allocateMemory and freeMemory "
                   "are required (FMI 2.0, 2.1.5)");
    else if (name == NULL || name[0] == '\0')
        fmu_refuse(cb, name, "fmi2Instantiate: instanceName must be a non-empty string");
    else if (guid == NULL)
        fmu_refuse(cb, name, "fmi2Instantiate: fmuGUID is NULL");
    else if (strcmp(guid, FMU_GUID) != 0)
        fmu_refuse(cb, name, "fmi2Instantiate: fmuGUID is not this FMU's (" FMU_GUID "): "
                   "the modelDescription.xml and the binary do not match");
    else if (!((type == fmi2ModelExchange && (FMU_TYPES & FMU_ME_BIT)) ||
               (type == fmi2CoSimulation && (FMU_TYPES & FMU_CS_BIT))))
        fmu_refuse(cb, name, "fmi2Instantiate: this FMU does not provide the interface asked "
                   "for (see modelDescription.xml)");
    else {
        m = (fmu_inst *)cb->allocateMemory(1, sizeof(fmu_inst));
        char *copy = m ? (char *)cb->allocateMemory(strlen(name) + 1, 1) : NULL;
        if (copy == NULL) {
            if (m) cb->freeMemory(m);
            m = NULL;
            fmu_refuse(cb, name, "fmi2Instantiate: allocateMemory failed");
        } else {
            memcpy(copy, name, strlen(name) + 1);
            m->cb = *cb;
            m->name = copy;
            m->type = type;
            m->mode = FMU_INSTANTIATED;
            m->t0 = 0.0;
            m->time = 0.0;
            m->steps = 0;
            fmu_defaults(m);
        }
    }
    return m;
}

void fmi2FreeInstance(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    if (m != NULL) {
        fmi2CallbackFreeMemory release = m->cb.freeMemory;
        release(m->name);
        release(m);
    }
}

fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stopDef, fmi2Real t1)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    (void)tolDef; (void)tol;
    if (m != NULL && fmu_allowed(m, FMU_INSTANTIATED, "fmi2SetupExperiment")) {
        if (stopDef && !(t1 >= t0)) st = fmu_error(m, "fmi2SetupExperiment: stopTime < startTime");
        else {
            m->t0 = t0;
            m->time = t0;
            m->steps = 0;
            st = fmi2OK;
        }
    }
    return st;
}

fmi2Status fmi2EnterInitializationMode(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_INSTANTIATED, "fmi2EnterInitializationMode")) {
        m->mode = FMU_INIT;
        m->dirty = 1;
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2ExitInitializationMode(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_INIT, "fmi2ExitInitializationMode")) {
        fmu_start(m);
        m->mode = m->type == fmi2ModelExchange ? FMU_EVENT : FMU_STEP;
        m->dirty = 1;
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2Terminate(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_RUNNING | FMU_STEP_FAILED, "fmi2Terminate")) {
        m->mode = FMU_TERMINATED;
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2Reset(fmi2Component c)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL) {
        m->mode = FMU_INSTANTIATED;
        m->t0 = 0.0;
        m->time = 0.0;
        m->steps = 0;
        fmu_defaults(m);
        st = fmi2OK;
    }
    return st;
}

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_READABLE, "fmi2GetReal")) {
        st = fmi2OK;
        if (n > 0 && (vr == NULL || v == NULL)) st = fmu_error(m, "fmi2GetReal: vr or value is NULL");
        if (st == fmi2OK && m->dirty && m->mode != FMU_ERROR) {
            fmu_outputs(m);
            m->dirty = 0;
        }
        for (size_t k = 0; k < n && st == fmi2OK; k++) {
            if (vr[k] >= FMU_NV) st = fmu_error(m, "fmi2GetReal: unknown value reference");
            else v[k] = m->v[vr[k]];
        }
    }
    return st;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL && fmu_allowed(m, FMU_INSTANTIATED | FMU_INIT | FMU_RUNNING, "fmi2SetReal")) {
        const int before_start = (m->mode & (FMU_INSTANTIATED | FMU_INIT)) != 0;
        st = fmi2OK;
        if (n > 0 && (vr == NULL || v == NULL)) st = fmu_error(m, "fmi2SetReal: vr or value is NULL");
        for (size_t k = 0; k < n && st == fmi2OK; k++) {  /* every reference checked first */
            char msg[200];
            if (vr[k] >= FMU_NV) {
                st = fmu_error(m, "fmi2SetReal: unknown value reference");
            } else if (FMU_SET[vr[k]] == FMU_SET_NEVER) {
                snprintf(msg, sizeof msg, "fmi2SetReal: %s (value reference %u) is computed by the "
                         "FMU and cannot be set", FMU_NAME[vr[k]], (unsigned)vr[k]);
                st = fmu_error(m, msg);
            } else if (FMU_SET[vr[k]] == FMU_SET_START && !before_start) {
                snprintf(msg, sizeof msg, "fmi2SetReal: %s (value reference %u) is fixed after "
                         "initialisation (set it before fmi2ExitInitializationMode, or fmi2Reset)",
                         FMU_NAME[vr[k]], (unsigned)vr[k]);
                st = fmu_error(m, msg);
            }
        }
        for (size_t k = 0; k < n && st == fmi2OK; k++) m->v[vr[k]] = v[k];
        if (st == fmi2OK) m->dirty = 1;
    }
    return st;
}

/* this FMU has Real variables only */
static fmi2Status fmu_no_variables(fmi2Component c, size_t n, const char *function)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = m == NULL ? fmi2Error : fmi2OK;
    if (m != NULL && n > 0) {
        char msg[120];
        snprintf(msg, sizeof msg, "%s: this FMU has no variable of that type", function);
        st = fmu_error(m, msg);
    }
    return st;
}

#define FMU_VR const fmi2ValueReference vr[], size_t n
fmi2Status fmi2GetInteger(fmi2Component c, FMU_VR, fmi2Integer v[])
{ (void)vr; (void)v; return fmu_no_variables(c, n, "fmi2GetInteger"); }
fmi2Status fmi2GetBoolean(fmi2Component c, FMU_VR, fmi2Boolean v[])
{ (void)vr; (void)v; return fmu_no_variables(c, n, "fmi2GetBoolean"); }
fmi2Status fmi2GetString(fmi2Component c, FMU_VR, fmi2String v[])
{ (void)vr; (void)v; return fmu_no_variables(c, n, "fmi2GetString"); }
fmi2Status fmi2SetInteger(fmi2Component c, FMU_VR, const fmi2Integer v[])
{ (void)vr; (void)v; return fmu_no_variables(c, n, "fmi2SetInteger"); }
fmi2Status fmi2SetBoolean(fmi2Component c, FMU_VR, const fmi2Boolean v[])
{ (void)vr; (void)v; return fmu_no_variables(c, n, "fmi2SetBoolean"); }
fmi2Status fmi2SetString(fmi2Component c, FMU_VR, const fmi2String v[])
{ (void)vr; (void)v; return fmu_no_variables(c, n, "fmi2SetString"); }

/* capabilities the modelDescription.xml declares absent (canGetAndSetFMUstate="false", ...) */
static fmi2Status fmu_unsupported(fmi2Component c, const char *function)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Error;
    if (m != NULL) {
        char msg[140];
        snprintf(msg, sizeof msg, "%s: not supported (see the capability flags of "
                 "modelDescription.xml)", function);
        st = fmu_error(m, msg);
    }
    return st;
}

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s)
{ (void)s; return fmu_unsupported(c, "fmi2GetFMUstate"); }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s)
{ (void)s; return fmu_unsupported(c, "fmi2SetFMUstate"); }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s)
{ (void)s; return fmu_unsupported(c, "fmi2FreeFMUstate"); }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *z)
{ (void)s; (void)z; return fmu_unsupported(c, "fmi2SerializedFMUstateSize"); }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t z)
{ (void)s; (void)b; (void)z; return fmu_unsupported(c, "fmi2SerializeFMUstate"); }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t z, fmi2FMUstate *s)
{ (void)s; (void)b; (void)z; return fmu_unsupported(c, "fmi2DeSerializeFMUstate"); }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{
    (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz;
    return fmu_unsupported(c, "fmi2GetDirectionalDerivative");
}

/* the co-simulation functions that the two FMUs answer alike */
fmi2Status fmi2SetRealInputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                       const fmi2Integer o[], const fmi2Real v[])
{ (void)vr; (void)o; (void)v; return n ? fmu_unsupported(c, "fmi2SetRealInputDerivatives") : fmi2OK; }
fmi2Status fmi2GetRealOutputDerivatives(fmi2Component c, const fmi2ValueReference vr[], size_t n,
                                        const fmi2Integer o[], fmi2Real v[])
{ (void)vr; (void)o; (void)v; return n ? fmu_unsupported(c, "fmi2GetRealOutputDerivatives") : fmi2OK; }
fmi2Status fmi2CancelStep(fmi2Component c) { return fmu_unsupported(c, "fmi2CancelStep"); }
fmi2Status fmi2GetStatus(fmi2Component c, const fmi2StatusKind k, fmi2Status *v)
{ (void)k; (void)v; return c == NULL ? fmi2Error : fmi2Discard; }  /* no asynchronous step */
fmi2Status fmi2GetRealStatus(fmi2Component c, const fmi2StatusKind k, fmi2Real *v)
{
    fmu_inst *m = (fmu_inst *)c;
    fmi2Status st = fmi2Discard;
    if (m == NULL || v == NULL) st = fmi2Error;
    else if (k == fmi2LastSuccessfulTime) {
        *v = m->time;
        st = fmi2OK;
    }
    return st;
}
fmi2Status fmi2GetIntegerStatus(fmi2Component c, const fmi2StatusKind k, fmi2Integer *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
fmi2Status fmi2GetBooleanStatus(fmi2Component c, const fmi2StatusKind k, fmi2Boolean *v)
{
    fmi2Status st = fmi2Discard;
    if (c == NULL || v == NULL) st = fmi2Error;
    else if (k == fmi2Terminated) {
        /* after a discarded step the FMU cannot go on (the law is undefined at its inputs):
           the master ends the run at fmi2LastSuccessfulTime */
        *v = ((fmu_inst *)c)->mode == FMU_STEP_FAILED ? fmi2True : fmi2False;
        st = fmi2OK;
    }
    return st;
}
fmi2Status fmi2GetStringStatus(fmi2Component c, const fmi2StatusKind k, fmi2String *v)
{ (void)c; (void)k; (void)v; return fmi2Discard; }
