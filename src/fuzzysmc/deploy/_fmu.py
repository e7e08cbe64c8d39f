"""FMI 2.0 units: the exported controller as a co-simulation FMU, the plant as a
model-exchange FMU, built with the system C compiler against the FMI headers that FMPy ships.

Controller (co-simulation): inputs x_1..x_n; outputs u, S, rho (u and S depend directly on x:
reading u after setting x gives the law at that x); parameters gamma0, gamma1, epsilon, rho0.
``fmi2DoStep(t, T)`` samples the controller at t (the law at the inputs, the gains stepped by
T rho'); the communication step must be the controller's period T.

Plant (model exchange): continuous states x (start: the config's x0), their derivatives from the
plant's own C (``fz_plant``), inputs u and d (the disturbance acting with u), outputs y = x,
parameters the plant's (tunable before initialisation).
"""

from __future__ import annotations

import hashlib
import io
import shutil
import subprocess
import tempfile
import uuid
import zipfile
from dataclasses import dataclass
from pathlib import Path
from xml.sax.saxutils import escape

from ..design import Verdict
from ..errors import InputError, SimulationError
from ..plants import Plant
from ..sim._cbuild import FLAGS, NoCompilerError, find_compiler
from ..sim._cgen import PRELUDE
from ._c import ControllerC, check_identifier

__all__ = ["controller_fmu", "plant_fmu", "FmuVariable", "fmi_headers"]

PLATFORM = "linux64"


@dataclass(frozen=True)
class FmuVariable:
    """One scalar variable of a modelDescription.xml."""

    name: str
    causality: str
    variability: str
    description: str = ""
    start: float | None = None
    initial: str | None = None
    derivative: int | None = None  # 1-based index of the state it is the derivative of


def fmi_headers() -> Path:
    """The folder of the FMI 2.0 headers shipped with FMPy."""
    try:
        import fmpy
    except ImportError:  # pragma: no cover - a dev dependency
        raise InputError("FMPy is not installed (pip install fmpy): it provides the FMI "
                         "headers", name="target") from None
    return Path(fmpy.__file__).parent / "c-code"


def _model_description(kind: str, model_id: str, guid: str, variables, outputs, derivatives,
                       initial_unknowns, *, description: str, step: float | None) -> str:
    rows = []
    for k, v in enumerate(variables):
        attrs = [f'name="{escape(v.name)}"', f'valueReference="{k}"',
                 f'causality="{v.causality}"', f'variability="{v.variability}"']
        if v.initial:
            attrs.append(f'initial="{v.initial}"')
        if v.description:
            attrs.append(f'description="{escape(v.description)}"')
        real = [f'start="{v.start!r}"'] if v.start is not None else []
        if v.derivative is not None:
            real.append(f'derivative="{v.derivative}"')
        rows.append(f"    <ScalarVariable {' '.join(attrs)}>\n      <Real {' '.join(real)}/>\n"
                    "    </ScalarVariable>")

    def unknowns(tag, items):
        if not items:
            return ""
        body = "\n".join(f'      <Unknown index="{i}"' + (
            f' dependencies="{" ".join(map(str, deps))}"' if deps is not None else "") + "/>"
            for i, deps in items)
        return f"    <{tag}>\n{body}\n    </{tag}>\n"

    if kind == "cs":
        iface = (f'  <CoSimulation modelIdentifier="{model_id}" '
                 'canHandleVariableCommunicationStepSize="false" '
                 'canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="false" '
                 'canSerializeFMUstate="false" providesDirectionalDerivative="false"/>')
    else:
        iface = (f'  <ModelExchange modelIdentifier="{model_id}" '
                 'canBeInstantiatedOnlyOncePerProcess="false" canGetAndSetFMUstate="false" '
                 'canSerializeFMUstate="false" providesDirectionalDerivative="false"/>')
    experiment = (f'  <DefaultExperiment startTime="0.0" stepSize="{step!r}"/>\n'
                  if step is not None else "")
    return (f'<?xml version="1.0" encoding="UTF-8"?>\n'
            f'<fmiModelDescription fmiVersion="2.0" modelName="{model_id}" guid="{{{guid}}}" '
            f'description="{escape(description)}" generationTool="fuzzysmc" '
            f'numberOfEventIndicators="0" variableNamingConvention="flat">\n'
            f"{iface}\n{experiment}  <ModelVariables>\n" + "\n".join(rows) +
            "\n  </ModelVariables>\n  <ModelStructure>\n"
            + unknowns("Outputs", outputs) + unknowns("Derivatives", derivatives)
            + unknowns("InitialUnknowns", initial_unknowns) +
            "  </ModelStructure>\n</fmiModelDescription>\n")


# -- the C of every FMU: the instance, the logger, every fmi2 function ------------------------
_COMMON = r"""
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
"""

_CS = r"""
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
"""

_ME = r"""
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
    if (n != NX) return fmi2Error;
    for (size_t a = 0; a < n; a++) m->v[VR_X + a] = x[a];
    m->dirty = 1;
    return fmi2OK;
}
fmi2Status fmi2GetContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    if (n != NX) return fmi2Error;
    for (size_t a = 0; a < n; a++) x[a] = m->v[VR_X + a];
    return fmi2OK;
}
fmi2Status fmi2GetDerivatives(fmi2Component c, fmi2Real der[], size_t n)
{
    fmu_inst *m = (fmu_inst *)c;
    if (n != NX) return fmi2Error;
    fz_plant(m->time, m->v + VR_X, m->v + VR_U, m->v + VR_D, m->p, der);
    return fmi2OK;
}
fmi2Status fmi2GetEventIndicators(fmi2Component c, fmi2Real e[], size_t n)
{ (void)c; (void)e; return n ? fmi2Error : fmi2OK; }
fmi2Status fmi2GetNominalsOfContinuousStates(fmi2Component c, fmi2Real x[], size_t n)
{ (void)c; for (size_t a = 0; a < n; a++) x[a] = 1.0; return fmi2OK; }
"""


def _build(model_id: str, description_xml: str, c_source: str,
           extra_sources: dict[str, str]) -> bytes:
    """Compile ``c_source`` into binaries/linux64/<model_id>.so; the zipped FMU's bytes."""
    comp = find_compiler()
    if comp is None:
        raise NoCompilerError("no C compiler found (set CC, or install gcc or clang): building "
                              "an FMU needs one")
    headers = fmi_headers()
    with tempfile.TemporaryDirectory(prefix="fuzzysmc-fmu-") as tmp:
        tmp = Path(tmp)
        (tmp / "sources").mkdir()
        wrapper = f"{model_id}_fmi2.c"
        for name, text in {**extra_sources, wrapper: c_source}.items():
            (tmp / "sources" / name).write_text(text)
        for h in ("fmi2Functions.h", "fmi2FunctionTypes.h", "fmi2TypesPlatform.h"):
            shutil.copy(headers / h, tmp / "sources" / h)
        binary = tmp / "binaries" / PLATFORM / f"{model_id}.so"
        binary.parent.mkdir(parents=True)
        proc = subprocess.run([comp[0], *FLAGS, "-I", str(tmp / "sources"), "-o", str(binary),
                               str(tmp / "sources" / wrapper), "-lm"],
                              capture_output=True, text=True, timeout=600)
        if proc.returncode != 0:
            err = proc.stderr.strip().splitlines()
            raise SimulationError(f"the C compiler {comp[0]} failed on the FMU source (check "
                                  f"CC; if it is a working compiler, please report a bug): "
                                  f"{err[0] if err else f'exit {proc.returncode}'}")
        (tmp / "modelDescription.xml").write_text(description_xml)
        buf = io.BytesIO()
        with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as z:
            for path in sorted(tmp.rglob("*")):
                if path.is_file():  # fixed dates: the same FMU bytes for the same input
                    info = zipfile.ZipInfo(str(path.relative_to(tmp)), (1980, 1, 1, 0, 0, 0))
                    info.compress_type = zipfile.ZIP_DEFLATED
                    info.external_attr = 0o644 << 16
                    z.writestr(info, path.read_bytes())
    return buf.getvalue()


def _guid(*parts: str) -> str:
    return str(uuid.UUID(hashlib.sha256("\0".join(parts).encode()).hexdigest()[:32]))


def controller_fmu(c: ControllerC, *, state_names, input_names) -> bytes:
    """The exported controller ``c`` (double precision) as an FMI 2.0 co-simulation FMU (the
    bytes of the .fmu file)."""
    if c.precision != "double":
        raise InputError("an FMU carries fmi2Real (double): export it in double precision",
                         name="precision")
    P, n, m = c.prefix, c.n, c.m
    variables = [FmuVariable(s, "input", "continuous", f"state {s}", 0.0) for s in state_names]
    variables += [FmuVariable(u, "output", "continuous", f"control {u}") for u in input_names]
    variables += [FmuVariable(f"S_{a + 1}", "output", "continuous", "switching function")
                  for a in range(m)]
    variables += [FmuVariable("rho0_hat", "output", "discrete", "adaptive gain rho0"),
                  FmuVariable("rho1_hat", "output", "discrete", "adaptive gain rho1")]
    defaults = c.defaults
    variables += [FmuVariable(k, "parameter", "fixed", d, defaults[k]) for k, d in (
        ("gamma0", "adaptation rate of rho0 (22)"), ("gamma1", "adaptation rate of rho1 (22)"),
        ("epsilon", "epsilon of (22)"), ("rho0_init", "initial rho0"),
        ("rho1_init", "initial rho1"))]
    deps = list(range(1, n + 1))
    outputs = [(n + a + 1, deps) for a in range(2 * m)] + [(n + 2 * m + 1, []),
                                                            (n + 2 * m + 2, [])]
    guid = _guid(c.source, "cs")
    xml = _model_description("cs", P, guid, variables, outputs, [], outputs,
                             description="fuzzysmc adaptive fuzzy sliding-mode controller"
                             + ("" if c.verdict in (Verdict.CERTIFIED, Verdict.NONE) else
                                f" (UNCERTIFIED design: verdict {c.verdict})"),
                             step=c.period)
    vr_par = n + 2 * m + 2
    glue = f"""
#define FMU_NV {len(variables)}
#define FMU_TYPE fmi2CoSimulation
#define FMU_GUID "{{{guid}}}"
#define FMU_PERIOD {c.period!r}
#define FMU_STATE_FIELDS {P}_state ctl;
"""
    specific = f"""
static void fmu_params(fmu_inst *m)
{{
    m->ctl.par.gamma0 = m->v[{vr_par}];
    m->ctl.par.gamma1 = m->v[{vr_par + 1}];
    m->ctl.par.epsilon = m->v[{vr_par + 2}];
    m->ctl.par.rho0[0] = m->v[{vr_par + 3}];
    m->ctl.par.rho0[1] = m->v[{vr_par + 4}];
}}
static void fmu_publish(fmu_inst *m, const double *u, const {P}_state *s)
{{
    for (int a = 0; a < {m}; a++) {{ m->v[{n} + a] = u[a]; m->v[{n + m} + a] = s->S[a]; }}
    m->v[{n + 2 * m}] = m->ctl.rho[0];
    m->v[{n + 2 * m + 1}] = m->ctl.rho[1];
}}
static void fmu_defaults(fmu_inst *m)
{{
    {P}_init(&m->ctl);
    m->v[{vr_par}] = m->ctl.par.gamma0;
    m->v[{vr_par + 1}] = m->ctl.par.gamma1;
    m->v[{vr_par + 2}] = m->ctl.par.epsilon;
    m->v[{vr_par + 3}] = m->ctl.par.rho0[0];
    m->v[{vr_par + 4}] = m->ctl.par.rho0[1];
    for (int a = 0; a < {n}; a++) m->v[a] = 0.0;
    m->dirty = 1;
}}
static void fmu_start(fmu_inst *m) {{ fmu_params(m); {P}_reset(&m->ctl); m->dirty = 1; }}
/* outputs at the current inputs: the law on a copy of the state (the gains move in DoStep) */
static void fmu_outputs(fmu_inst *m)
{{
    {P}_state probe = m->ctl;
    double u[{m}];
    for (int a = 0; a < {m}; a++) u[a] = m->v[{n} + a];  /* kept where the law is undefined */
    if ({P}_step(&probe, m->v, u) != 0)
        fmu_log(m, fmi2Warning, "the law is undefined or not finite at these inputs: the "
                "outputs keep their previous values");
    fmu_publish(m, u, &probe);  /* the gains published are m->ctl's, not the probe's */
}}
static int fmu_dostep(fmu_inst *m)
{{
    double u[{m}];
    int st = {P}_step(&m->ctl, m->v, u);
    return st;
}}
"""
    source = ("/* generated by fuzzysmc: FMI 2.0 co-simulation wrapper */\n#include <math.h>\n"
              + c.header + c.source.replace(f'#include "{P}.h"\n', "") + glue + _COMMON
              + specific + _CS)
    return _build(P, xml, source, {f"{P}.h": c.header, f"{P}.c": c.source})


def plant_fmu(plant: Plant, *, model_id: str = "fuzzysmc_plant", x0=None) -> bytes:
    """The plant as an FMI 2.0 model-exchange FMU (module docstring); the .fmu's bytes."""
    import numpy as np

    check_identifier(model_id)
    n, m = plant.n, plant.m
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    pnames = plant.param_names()
    pvals = plant.param_vector()
    units = tuple(getattr(plant, "state_units", ())) or ("",) * n
    variables = [FmuVariable(s, "local", "continuous", f"state {s}" + (f" ({u})" if u else ""),
                             float(x0[a]), "exact") for a, (s, u) in enumerate(
                                 zip(plant.state_names, units, strict=True))]
    variables += [FmuVariable(f"der({s})", "local", "continuous", f"derivative of {s}",
                              derivative=a + 1) for a, s in enumerate(plant.state_names)]
    variables += [FmuVariable(u, "input", "continuous", f"input {u}", 0.0)
                  for u in plant.input_names]
    variables += [FmuVariable(f"d_{u}", "input", "continuous", f"disturbance acting with {u}",
                              0.0) for u in plant.input_names]
    variables += [FmuVariable(f"y_{s}", "output", "continuous", f"measured {s}")
                  for s in plant.state_names]
    variables += [FmuVariable(p, "parameter", "fixed", "plant parameter", float(v))
                  for p, v in zip(pnames, pvals[:len(pnames)], strict=True)]
    vr_u, vr_d, vr_y, vr_p = 2 * n, 2 * n + m, 2 * n + 2 * m, 3 * n + 2 * m
    outputs = [(vr_y + a + 1, [a + 1]) for a in range(n)]
    derivs = [(n + a + 1, None) for a in range(n)]
    initial = outputs + [(n + a + 1, list(range(1, n + 1))) for a in range(n)]
    guid = _guid(plant.c_source(), "me", ",".join(map(repr, pvals)))
    xml = _model_description("me", model_id, guid, variables, outputs, derivs, initial,
                             description=f"fuzzysmc plant {plant.name}", step=None)
    glue = f"""
#define FMU_NV {len(variables)}
#define FMU_TYPE fmi2ModelExchange
#define FMU_GUID "{{{guid}}}"
#define FMU_STATE_FIELDS double p[{max(len(pvals), 1)}];
#define NX {n}
#define NU {m}
#define VR_X 0
#define VR_U {vr_u}
#define VR_D {vr_d}
#define VR_P {vr_p}
"""
    start = "\n".join(f"    m->v[{a}] = {float(x0[a])!r};" for a in range(n))
    values = ", ".join(repr(float(v)) for v in pvals) or "0.0"
    named = len(pnames)  # a T-S model as the plant has its data as unnamed constants
    specific = f"""
static const double FMU_P[{max(len(pvals), 1)}] = {{{values}}};
static void fmu_defaults(fmu_inst *m)
{{
{start}
    for (int k = 0; k < {max(len(pvals), 1)}; k++) m->p[k] = FMU_P[k];
    for (int k = 0; k < {named}; k++) m->v[VR_P + k] = FMU_P[k];
    m->dirty = 1;
}}
static void fmu_start(fmu_inst *m)
{{
    for (int k = 0; k < {named}; k++) m->p[k] = m->v[VR_P + k];
    m->dirty = 1;
}}
static void fmu_outputs(fmu_inst *m) {{ for (int a = 0; a < NX; a++) m->v[VR_Y0 + a] = m->v[VR_X + a]; }}
"""
    source = ("/* generated by fuzzysmc: FMI 2.0 model-exchange plant */\n#include <math.h>\n"
              + PRELUDE + glue + f"#define VR_Y0 {vr_y}\n" + plant.c_source() + _COMMON
              + specific + _ME)
    return _build(model_id, xml, source, {})
