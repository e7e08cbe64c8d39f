/* fmu_common.c: the instance, the logger and the fmi2 functions every fuzzysmc FMU has.
 * Needs, before it: fmi2Functions.h's includes, FMU_NV (number of variables), FMU_TYPE,
 * FMU_GUID, FMU_STATE_FIELDS (the FMU's own instance fields); after it, each FMU defines
 * fmu_defaults, fmu_start and fmu_outputs. */
#include <stdlib.h>
#include <string.h>
#include "fmi2Functions.h"

typedef struct {
    fmi2Real v[FMU_NV];          /* every variable by value reference */
    fmi2Real time;
    fmi2CallbackFunctions cb;
    fmi2String name;
    int dirty;                   /* inputs changed since the outputs were computed */
    FMU_STATE_FIELDS
} fmu_inst;

/* defined by each FMU (after this common part) */
static void fmu_defaults(fmu_inst *m);
static void fmu_start(fmu_inst *m);
static void fmu_outputs(fmu_inst *m);

static void fmu_log(fmu_inst *m, fmi2Status st, const char *msg)
{
    if (m->cb.logger) m->cb.logger(m->cb.componentEnvironment, m->name, st, "fuzzysmc", msg);
}

const char *fmi2GetTypesPlatform(void) { return fmi2TypesPlatform; }
const char *fmi2GetVersion(void) { return fmi2Version; }
fmi2Status fmi2SetDebugLogging(fmi2Component c, fmi2Boolean on, size_t n, const fmi2String cat[])
{ (void)c; (void)on; (void)n; (void)cat; return fmi2OK; }

fmi2Component fmi2Instantiate(fmi2String name, fmi2Type type, fmi2String guid,
                              fmi2String location, const fmi2CallbackFunctions *cb,
                              fmi2Boolean visible, fmi2Boolean logging)
{
    (void)location; (void)visible; (void)logging;
    if (type != FMU_TYPE || strcmp(guid, FMU_GUID) != 0) return NULL;
    fmu_inst *m = (fmu_inst *)calloc(1, sizeof(fmu_inst));
    if (!m) return NULL;
    if (cb) m->cb = *cb;
    m->name = name;
    fmu_defaults(m);
    return m;
}

void fmi2FreeInstance(fmi2Component c) { free(c); }
fmi2Status fmi2SetupExperiment(fmi2Component c, fmi2Boolean tolDef, fmi2Real tol,
                               fmi2Real t0, fmi2Boolean stopDef, fmi2Real t1)
{ (void)tolDef; (void)tol; (void)stopDef; (void)t1; ((fmu_inst *)c)->time = t0; return fmi2OK; }
fmi2Status fmi2EnterInitializationMode(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2ExitInitializationMode(fmi2Component c) { fmu_start((fmu_inst *)c); return fmi2OK; }
fmi2Status fmi2Terminate(fmi2Component c) { (void)c; return fmi2OK; }
fmi2Status fmi2Reset(fmi2Component c) { fmu_defaults((fmu_inst *)c); return fmi2OK; }

fmi2Status fmi2GetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, fmi2Real v[])
{
    fmu_inst *m = (fmu_inst *)c;
    if (m->dirty) { fmu_outputs(m); m->dirty = 0; }
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= FMU_NV) return fmi2Error;
        v[k] = m->v[vr[k]];
    }
    return fmi2OK;
}

fmi2Status fmi2SetReal(fmi2Component c, const fmi2ValueReference vr[], size_t n, const fmi2Real v[])
{
    fmu_inst *m = (fmu_inst *)c;
    for (size_t k = 0; k < n; k++) {
        if (vr[k] >= FMU_NV) return fmi2Error;
        m->v[vr[k]] = v[k];
    }
    m->dirty = 1;
    return fmi2OK;
}

#define FMU_NONE { (void)c; (void)vr; (void)v; return n ? fmi2Error : fmi2OK; }
#define FMU_VR const fmi2ValueReference vr[], size_t n
fmi2Status fmi2GetInteger(fmi2Component c, FMU_VR, fmi2Integer v[]) FMU_NONE
fmi2Status fmi2GetBoolean(fmi2Component c, FMU_VR, fmi2Boolean v[]) FMU_NONE
fmi2Status fmi2GetString(fmi2Component c, FMU_VR, fmi2String v[]) FMU_NONE
fmi2Status fmi2SetInteger(fmi2Component c, FMU_VR, const fmi2Integer v[]) FMU_NONE
fmi2Status fmi2SetBoolean(fmi2Component c, FMU_VR, const fmi2Boolean v[]) FMU_NONE
fmi2Status fmi2SetString(fmi2Component c, FMU_VR, const fmi2String v[]) FMU_NONE

fmi2Status fmi2GetFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SetFMUstate(fmi2Component c, fmi2FMUstate s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2FreeFMUstate(fmi2Component c, fmi2FMUstate *s) { (void)c; (void)s; return fmi2Error; }
fmi2Status fmi2SerializedFMUstateSize(fmi2Component c, fmi2FMUstate s, size_t *z)
{ (void)c; (void)s; (void)z; return fmi2Error; }
fmi2Status fmi2SerializeFMUstate(fmi2Component c, fmi2FMUstate s, fmi2Byte b[], size_t z)
{ (void)c; (void)s; (void)b; (void)z; return fmi2Error; }
fmi2Status fmi2DeSerializeFMUstate(fmi2Component c, const fmi2Byte b[], size_t z, fmi2FMUstate *s)
{ (void)c; (void)s; (void)b; (void)z; return fmi2Error; }
fmi2Status fmi2GetDirectionalDerivative(fmi2Component c, const fmi2ValueReference u[], size_t nu,
    const fmi2ValueReference z[], size_t nz, const fmi2Real dv[], fmi2Real dz[])
{ (void)c; (void)u; (void)nu; (void)z; (void)nz; (void)dv; (void)dz; return fmi2Error; }
