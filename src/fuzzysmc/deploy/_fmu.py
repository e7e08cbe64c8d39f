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

from .._ccode import fixed_c
from ..design import Verdict
from ..errors import InputError, SimulationError
from ..plants import Plant
from ..sim import COMPILER_FLAGS, NoCompilerError, find_compiler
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
    role: str = ""  # which block of the FMU's values it belongs to (x, u, der, ...)


def value_references(variables) -> dict[str, int]:
    """The first value reference of each role, ``{role: vr}``: the variables of one role
    must be contiguous (the C glue addresses them as base + index).

    Raises
    ------
    ValueError
        When a role's variables are not contiguous.
    """
    bases: dict[str, int] = {}
    last = None
    for k, v in enumerate(variables):
        if v.role != last and v.role in bases:
            raise ValueError(f"the FMU variables of role {v.role!r} are not contiguous")
        bases.setdefault(v.role, k)
        last = v.role
    return bases


def _vr_defines(variables) -> str:
    return "".join(f"#define FMU_VR_{role.upper()} {vr}\n"
                   for role, vr in value_references(variables).items())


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
        proc = subprocess.run([comp[0], *COMPILER_FLAGS, "-I", str(tmp / "sources"), "-o", str(binary),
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


#: the controller FMU's parameters: (name, meaning, the C lvalue of the controller state)
_CONTROLLER_PARAMS = (("gamma0", "adaptation rate of rho0 (22)", "par.gamma0"),
                      ("gamma1", "adaptation rate of rho1 (22)", "par.gamma1"),
                      ("epsilon", "epsilon of (22)", "par.epsilon"),
                      ("rho0_init", "initial rho0", "par.rho0[0]"),
                      ("rho1_init", "initial rho1", "par.rho0[1]"))


def _outputs_of(variables, deps_of) -> list[tuple[int, list[int] | None]]:
    """The ModelStructure entries (1-based index, dependencies) of every output."""
    return [(k + 1, deps_of(v)) for k, v in enumerate(variables) if v.causality == "output"]


def controller_fmu(c: ControllerC, *, state_names, input_names) -> bytes:
    """The exported controller ``c`` (double precision) as an FMI 2.0 co-simulation FMU (the
    bytes of the .fmu file)."""
    if c.precision != "double":
        raise InputError("an FMU carries fmi2Real (double): export it in double precision",
                         name="precision")
    P, n, m = c.prefix, c.n, c.m
    variables = [FmuVariable(s, "input", "continuous", f"state {s}", 0.0, role="x")
                 for s in state_names]
    variables += [FmuVariable(u, "output", "continuous", f"control {u}", role="u")
                  for u in input_names]
    variables += [FmuVariable(f"S_{a + 1}", "output", "continuous", "switching function",
                              role="s") for a in range(m)]
    variables += [FmuVariable("rho0_hat", "output", "discrete", "adaptive gain rho0", role="rho"),
                  FmuVariable("rho1_hat", "output", "discrete", "adaptive gain rho1", role="rho")]
    variables += [FmuVariable(k, "parameter", "fixed", d, c.defaults[k], role="par")
                  for k, d, _ in _CONTROLLER_PARAMS]
    direct = list(range(1, n + 1))  # u and S depend directly on x; the gains move in DoStep
    outputs = _outputs_of(variables, lambda v: direct if v.role in ("u", "s") else [])
    guid = _guid(c.source, "cs")
    xml = _model_description("cs", P, guid, variables, outputs, [], outputs,
                             description="fuzzysmc adaptive fuzzy sliding-mode controller"
                             + ("" if c.verdict in (Verdict.CERTIFIED, Verdict.NONE) else
                                f" (UNCERTIFIED design: verdict {c.verdict})"),
                             step=c.period)
    glue = (f"#define FMU_NV {len(variables)}\n#define FMU_TYPE fmi2CoSimulation\n"
            f'#define FMU_GUID "{{{guid}}}"\n#define FMU_PERIOD {c.period!r}\n'
            f"#define FMU_STATE_FIELDS {P}_state ctl;\n" + _vr_defines(variables))
    to_state = "\n".join(f"    m->ctl.{lv} = m->v[FMU_VR_PAR + {k}];"
                          for k, (_, _, lv) in enumerate(_CONTROLLER_PARAMS))
    to_values = "\n".join(f"    m->v[FMU_VR_PAR + {k}] = m->ctl.{lv};"
                           for k, (_, _, lv) in enumerate(_CONTROLLER_PARAMS))
    specific = f"""
static void fmu_params(fmu_inst *m)
{{
{to_state}
}}
static void fmu_publish(fmu_inst *m, const double *u, const {P}_state *s)
{{
    for (int a = 0; a < {m}; a++) {{
        m->v[FMU_VR_U + a] = u[a];
        m->v[FMU_VR_S + a] = s->S[a];
    }}
    m->v[FMU_VR_RHO] = m->ctl.rho[0];
    m->v[FMU_VR_RHO + 1] = m->ctl.rho[1];
}}
static void fmu_defaults(fmu_inst *m)
{{
    {P}_init(&m->ctl);
{to_values}
    for (int a = 0; a < {n}; a++) m->v[FMU_VR_X + a] = 0.0;
    m->dirty = 1;
}}
static void fmu_start(fmu_inst *m) {{ fmu_params(m); {P}_reset(&m->ctl); m->dirty = 1; }}
/* outputs at the current inputs: the law on a copy of the state (the gains move in DoStep) */
static void fmu_outputs(fmu_inst *m)
{{
    {P}_state probe = m->ctl;
    double u[{m}];
    for (int a = 0; a < {m}; a++) u[a] = m->v[FMU_VR_U + a];  /* kept where the law is undefined */
    if ({P}_step(&probe, m->v + FMU_VR_X, u) != 0)
        fmu_log(m, fmi2Warning, "the law is undefined or not finite at these inputs: the "
                "outputs keep their previous values");
    fmu_publish(m, u, &probe);  /* the gains published are m->ctl's, not the probe's */
}}
static int fmu_dostep(fmu_inst *m)
{{
    double u[{m}];
    return {P}_step(&m->ctl, m->v + FMU_VR_X, u);
}}
"""
    source = ("/* generated by fuzzysmc: FMI 2.0 co-simulation wrapper */\n"
              + c.header + c.source.replace(f'#include "{P}.h"\n', "") + glue
              + fixed_c("fmu_common.c") + specific + fixed_c("fmu_cs.c"))
    return _build(P, xml, source, {f"{P}.h": c.header, f"{P}.c": c.source})


def plant_fmu(plant: Plant, *, model_id: str = "fuzzysmc_plant", x0=None) -> bytes:
    """The plant as an FMI 2.0 model-exchange FMU (module docstring); the .fmu's bytes.

    Every variable is readable with its value: ``der(x)`` is computed with the outputs (the
    plant's own C at the current time, states and inputs), y = x copied.
    """
    import numpy as np

    check_identifier(model_id)
    n, m = plant.n, plant.m
    x0 = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float)
    pnames = plant.param_names()
    pvals = plant.param_vector()
    units = tuple(getattr(plant, "state_units", ())) or ("",) * n
    variables = [FmuVariable(s, "local", "continuous", f"state {s}" + (f" ({u})" if u else ""),
                             float(x0[a]), "exact", role="x") for a, (s, u) in enumerate(
                                 zip(plant.state_names, units, strict=True))]
    variables += [FmuVariable(f"der({s})", "local", "continuous", f"derivative of {s}",
                              derivative=a + 1, role="der")
                  for a, s in enumerate(plant.state_names)]
    variables += [FmuVariable(u, "input", "continuous", f"input {u}", 0.0, role="u")
                  for u in plant.input_names]
    variables += [FmuVariable(f"d_{u}", "input", "continuous", f"disturbance acting with {u}",
                              0.0, role="d") for u in plant.input_names]
    variables += [FmuVariable(f"y_{s}", "output", "continuous", f"measured {s}", role="y")
                  for s in plant.state_names]
    variables += [FmuVariable(p, "parameter", "fixed", "plant parameter", float(v), role="par")
                  for p, v in zip(pnames, pvals[:len(pnames)], strict=True)]
    vr = value_references(variables)
    outputs = [(vr["y"] + a + 1, [a + 1]) for a in range(n)]
    derivs = [(vr["der"] + a + 1, None) for a in range(n)]
    initial = outputs + [(vr["der"] + a + 1, list(range(1, n + 1))) for a in range(n)]
    guid = _guid(plant.c_source(), "me", ",".join(map(repr, pvals)))
    xml = _model_description("me", model_id, guid, variables, outputs, derivs, initial,
                             description=f"fuzzysmc plant {plant.name}", step=None)
    size = max(len(pvals), 1)
    glue = (f"#define FMU_NV {len(variables)}\n#define FMU_TYPE fmi2ModelExchange\n"
            f'#define FMU_GUID "{{{guid}}}"\n#define FMU_STATE_FIELDS double p[{size}];\n'
            f"#define FZ_NX {n}\n#define FZ_NU {m}\n" + _vr_defines(variables))
    start = "\n".join(f"    m->v[FMU_VR_X + {a}] = {float(x0[a])!r};" for a in range(n))
    values = ", ".join(repr(float(v)) for v in pvals) or "0.0"
    named = len(pnames)  # a T-S model as the plant has its data as unnamed constants
    par_loops = ("" if not named else
                 f"    for (int k = 0; k < {named}; k++) m->v[FMU_VR_PAR + k] = FMU_P[k];\n")
    par_start = ("" if not named else
                 f"    for (int k = 0; k < {named}; k++) m->p[k] = m->v[FMU_VR_PAR + k];\n")
    specific = f"""
static const double FMU_P[{size}] = {{{values}}};
static void fmu_defaults(fmu_inst *m)
{{
{start}
    for (int k = 0; k < {size}; k++) m->p[k] = FMU_P[k];
{par_loops}    m->dirty = 1;
}}
static void fmu_start(fmu_inst *m)
{{
{par_start}    m->dirty = 1;
}}
/* every value that is computed: der(x) from the plant's C, y = x */
static void fmu_outputs(fmu_inst *m)
{{
    fz_plant(m->time, m->v + FMU_VR_X, m->v + FMU_VR_U, m->v + FMU_VR_D, m->p, m->v + FMU_VR_DER);
    for (int a = 0; a < FZ_NX; a++) m->v[FMU_VR_Y + a] = m->v[FMU_VR_X + a];
}}
"""
    source = ("/* generated by fuzzysmc: FMI 2.0 model-exchange plant */\n"
              + fixed_c("fz_base.h") + glue + plant.c_source() + fixed_c("fmu_common.c")
              + specific + fixed_c("fmu_me.c"))
    return _build(model_id, xml, source, {})
