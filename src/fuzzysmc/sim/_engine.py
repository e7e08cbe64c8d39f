"""The compiled closed-loop engine: describe, generate, compile, run.

:func:`prepare` turns a plant, a controller and options into a :class:`Loop`: the loop's
:class:`~fuzzysmc.sim._cgen.LoopSpec` (its compile-time structure), the compiled C library of
that structure (:mod:`fuzzysmc.sim._cbuild`, cached on disk by the hash of the source) and the
run-time data; :func:`run` fills the ``fz_in`` struct by field name and integrates;
:func:`simulate` does both. Campaigns call :func:`prepare` once and :func:`run` many times.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass

import numpy as np

from ..control._options import ControllerOptions
from ..control._surface import require_premise_rates
from ..design import Verdict, model_mismatch, require_certified
from ..design._relaxations import get_relaxation
from ..design._result import DesignResult
from ..design._shape import shape_constraints
from ..errors import DimensionError, InputError
from ..fuzzy._cgrades import grades_c, premise_sources
from ..fuzzy._model import TSModel
from ..plants._base import Plant
from ..plants._ts_plant import TSPlant
from ._cbuild import NoCompilerError, load_library
from ._cbuild import ffi as cffi_ffi
from ._cgen import STATUS, LoopSpec, render
from ._claw import law_products, uses_products
from ._disturbance import Disturbance
from ._metrics import metrics_from_kernel, region_metrics
from ._options import SimulationOptions, record_every, steps_per_period
from ._result import SimulationResult

log = logging.getLogger(__name__)

__all__ = ["ControllerSpec", "smc_controller", "feedback_controller", "Loop",
           "prepare", "run", "simulate"]


@dataclass(frozen=True, eq=False)
class ControllerSpec:
    """Everything the engine needs to know about a controller.

    Attributes
    ----------
    kind : {"smc", "feedback"}
        Adaptive fuzzy SMC (21)-(22), or PDC / linear state feedback u = -sum h_i K_i x.
    model : TSModel
        The controller's model (its A_i, B_i and grades; may differ from the plant's).
    G, W : ndarray (n, n)
        Surface C(h) = (B^T G B)^-1 B^T W (SMC).
    K : ndarray (r, m, n)
        Feedback gains (feedback kind).
    options : ControllerOptions
    label : str
    verdict : Verdict
        The verdict of the LMI design behind the controller (:attr:`Verdict.NONE`: no design
        claims a certificate, e.g. LQR or gains given by hand). Outputs of a loop whose
        verdict is uncertified or infeasible are marked so.
    """

    kind: str
    model: TSModel
    G: np.ndarray
    W: np.ndarray
    K: np.ndarray
    options: ControllerOptions
    label: str = ""
    verdict: Verdict = Verdict.NONE

    def __post_init__(self):
        object.__setattr__(self, "verdict", Verdict(self.verdict))

    @property
    def certified(self) -> bool:
        """True when the controller's LMI design is certified."""
        return self.verdict.certified

    @property
    def uncertified(self) -> bool:
        """True when an LMI design stands behind the controller and it is not certified."""
        return self.verdict.failed


def smc_controller(model: TSModel, design: DesignResult, options: ControllerOptions | None = None,
                   *, label: str | None = None, allow_uncertified: bool = False) -> ControllerSpec:
    """Adaptive fuzzy SMC, law (21) with adaptive laws (22), on the surface of ``design``.

    Raises
    ------
    UncertifiedDesignError
        When ``design`` is not certified and ``allow_uncertified`` is False.
    """
    require_certified(design, allow_uncertified=allow_uncertified)
    options = options or ControllerOptions()
    if design.G.shape != (model.n, model.n):
        raise DimensionError(
            f"surface matrices are {design.G.shape}, the model has n = {model.n}", name="design")
    why = model_mismatch(design, model.A, model.B)
    if why:
        raise InputError(f"not this model's design: {why}", name="design")
    _check_shape_region(model, design)
    return ControllerSpec("smc", model, design.G, design.W, np.zeros((model.r, model.m, model.n)),
                          options, label or f"adaptive SMC ({design.method} surface)",
                          verdict=design.verdict)


def _check_shape_region(model: TSModel, design: DesignResult) -> None:
    """A membership-shape certificate holds on the grades the design's memberships take: it
    proves nothing for a model whose proved grade bounds differ (equality is required: a
    model with tighter bounds would be covered, but is refused too, conservatively)."""
    stored = design.extra.get("shape") or []
    if not stored or not get_relaxation(design.relaxation).needs_shape:
        return
    expected = shape_constraints(model)
    same = len(expected) == len(stored) and all(
        np.allclose(np.asarray(a, dtype=float), b, rtol=0.0, atol=1e-12)
        for a, b in zip(stored, expected, strict=True))
    if not same:
        raise InputError(f"the design's certificate ({design.relaxation} relaxation) holds "
                         "on the grades of other memberships: design it for this model",
                         name="design")


def feedback_controller(model: TSModel, K: np.ndarray, options: ControllerOptions | None = None,
                        *, label: str = "state feedback",
                        verdict: Verdict = Verdict.NONE) -> ControllerSpec:
    """PDC u = -sum_i h_i K_i x (a single K of shape (m, n) is used for every rule).

    ``verdict``: of the LMI design the gains come from (:attr:`Verdict.NONE` for gains
    without one).
    """
    K = np.asarray(K, dtype=float)
    if K.ndim == 2:
        K = np.broadcast_to(K, (model.r, *K.shape)).copy()
    if K.shape != (model.r, model.m, model.n):
        raise DimensionError(f"expected shape ({model.r}, {model.m}, {model.n}), got {K.shape}",
                             name="K")
    eye = np.eye(model.n)
    return ControllerSpec("feedback", model, eye, eye, K, options or ControllerOptions(), label,
                          verdict=verdict)


@dataclass(frozen=True, eq=False)
class Loop:
    """One prepared closed loop: the compiled library of its :class:`LoopSpec` and its data.

    ``run`` may replace the plant parameters, x0 and the disturbance values: they are run-time
    data of the same compiled code (campaigns prepare once and run many times).
    """

    spec: LoopSpec
    lib: object  # the cffi library exporting fz_run
    arrays: dict  # name -> contiguous float64 array, for the pointer fields of fz_in
    options: dict  # name -> value, for the scalar fields of fz_in
    plant_p: np.ndarray
    dist: tuple  # (sinusoids (K, 5), steps (L, 3), noise, hold, channel)
    x0: np.ndarray
    rho0: np.ndarray
    dt: float
    n_steps: int
    method: int
    hold_steps: int  # 0: the law at every RK4 stage; k >= 1: the law held over k steps
    record_every: int
    divergence_bound: float
    band: float
    settle_fraction: float
    n: int
    m: int
    r: int
    is_smc: bool
    label: str
    names: tuple
    verdict: Verdict = Verdict.NONE
    model: object = None  # the controller's TSModel (its validity region)


def loop_spec(plant: Plant | None, controller: ControllerSpec, *,
              unroll: bool | None = None) -> LoopSpec:
    """The compile-time structure of the loop (plant, controller model, law options); without a
    plant, the law alone (an exported controller)."""
    model = controller.model
    opt = controller.options
    table = model.grade_table()
    return LoopSpec(
        n=model.n, m=model.m, r=model.r, p=model.p,
        controller="smc" if controller.kind == "smc" else "feedback",
        cdot=opt.cdot if controller.kind == "smc" else "none",
        switching=opt.switching,
        grades=grades_c("fz_grades", table, premise_sources(model), model.r),
        plant=plant.c_source() if plant is not None else "", unroll=unroll,
    )


def prepare(plant: Plant | None, controller: ControllerSpec, sim: SimulationOptions,
            disturbance: Disturbance | None = None, *, x0=None,
            unroll: bool | None = None) -> Loop:
    """Validate the loop, generate and compile (or load from the cache) its C, pack its data.

    ``unroll``: the law written out or in its looping form (None: by size, see
    :class:`~fuzzysmc.sim._cgen.LoopSpec`); both compute the same law.

    Raises
    ------
    InputError
        For an inconsistent set-up (dimensions, missing x0, sample period not a multiple of
        the step, a C'x mode the model cannot support).
    SimulationError
        When no C compiler is available.
    """
    model = controller.model
    opt = controller.options
    plant = plant if plant is not None else TSPlant(model)
    if (plant.n, plant.m) != (model.n, model.m):
        raise InputError(
            f"plant has n = {plant.n}, m = {plant.m} but the model n = {model.n}, m = {model.m}",
            name="plant",
        )
    x0 = sim.x0 if x0 is None else x0
    if x0 is None:
        raise InputError("missing initial state", name="x0", owner="SimulationOptions")
    x0 = np.array(x0, dtype=float).reshape(-1)
    if x0.shape != (model.n,):
        raise DimensionError(f"expected {model.n} entries, got {x0.size}", name="x0")
    if not np.all(np.isfinite(x0)):
        raise InputError("expected finite numbers", name="x0")
    dt = float(sim.step)
    hold = 0  # continuous law: evaluated at every integration stage
    if opt.sample_period > sim.horizon:
        raise InputError(f"sample period {opt.sample_period:g} s is longer than the horizon "
                         f"{sim.horizon:g} s: the controller would never update",
                         name="sample_period", owner="ControllerOptions")
    if opt.sample_period > 0:
        hold = steps_per_period(opt.sample_period, dt)
        if hold is None:
            raise InputError(
                f"sample period {opt.sample_period:g} s is not a whole multiple of the step "
                f"{dt:g} s", name="sample_period", owner="ControllerOptions")
    is_smc = controller.kind == "smc"
    dist = disturbance or Disturbance()
    noise = dist.noise_samples(sim.horizon)
    spec = loop_spec(plant, controller, unroll=unroll)
    lib = load_library(render(spec))
    arrays, options = law_data(controller, spec)
    return Loop(
        spec=spec, lib=lib, arrays=arrays, options=options,
        plant_p=np.ascontiguousarray(plant.param_vector(), dtype=float),
        dist=(np.ascontiguousarray(dist.sinusoids, dtype=float),
              np.ascontiguousarray(dist.steps, dtype=float), noise, float(dist.noise_hold),
              int(dist.noise_channel)),
        x0=x0, rho0=np.array(opt.rho0, dtype=float), dt=dt, n_steps=sim.n_steps,
        method=0 if sim.method == "rk4" else 1, hold_steps=hold,
        record_every=record_every(sim, model.n, model.m, model.r),
        divergence_bound=float(sim.divergence_bound),
        band=float(sim.reaching_band), settle_fraction=float(sim.settling_fraction),
        n=model.n, m=model.m, r=model.r, is_smc=is_smc, label=controller.label,
        verdict=controller.verdict, model=model,
        names=(plant.state_names, getattr(plant, "state_units", ()), plant.input_names,
               getattr(plant, "input_units", ())),
    )


def law_data(controller: ControllerSpec, spec: LoopSpec) -> tuple[dict, dict]:
    """The data the generated law reads: arrays (A, B, G, W, Z, K, PC, upar) and the scalar
    options, by their ``fz_in`` field names (the engine's and the exported controllers')."""
    model, opt = controller.model, controller.options
    is_smc = controller.kind == "smc"
    Z = require_premise_rates(model, opt.cdot) if is_smc else np.zeros((model.p, model.n))
    products = (law_products(model.A, model.B, np.asarray(controller.G, float),
                             np.asarray(controller.W, float))
                if spec.unrolled and uses_products(model.n, model.m, model.r, spec.controller,
                                                   spec.cdot)
                else np.zeros(1))
    arrays = {
        "A": model.A, "B": model.B, "G": controller.G, "W": controller.W, "Z": Z,
        "K": controller.K, "PC": products, "upar": model.grade_table().params,
    }
    arrays = {k: np.ascontiguousarray(v, dtype=float) for k, v in arrays.items()}
    return arrays, {k: float(getattr(opt, k)) for k in _FLOAT_OPTIONS}


#: the controller options that are scalar fields of fz_in (same names)
_FLOAT_OPTIONS = ("gamma0", "gamma1", "epsilon", "boundary_layer", "deadzone", "leakage",
                  "rho_max", "umax", "sample_period")


def run(loop: Loop, *, plant_p: np.ndarray | None = None, x0: np.ndarray | None = None,
        dist: tuple | None = None) -> SimulationResult:
    """Integrate a prepared loop (optionally with other plant parameters, x0 or disturbance).

    A replacement ``dist`` is the tuple of :class:`Loop`.dist with other values: any
    sinusoids, steps and noise (the compiled code reads them as data).
    """
    ffi = cffi_ffi()
    p = loop.plant_p if plant_p is None else np.ascontiguousarray(plant_p, dtype=float)
    x0v = loop.x0 if x0 is None else np.ascontiguousarray(x0, dtype=float)
    dsin, dstep, noise, nhold, nch = loop.dist if dist is None else dist
    # a rule-weighted sinusoid (rule column >= 0) needs the grades at every stage
    need_h = bool(np.any(np.asarray(dsin)[:, 1] >= 0)) if np.size(dsin) else False
    n_rec = loop.n_steps // loop.record_every + 1
    out_arrays = {"t": np.zeros(n_rec), "x": np.zeros((n_rec, loop.n)),
                  "u": np.zeros((n_rec, loop.m)), "S": np.zeros((n_rec, loop.m)),
                  "rho": np.zeros((n_rec, 2)), "h": np.zeros((n_rec, loop.r)),
                  "metrics": np.zeros(8)}
    keep = []  # the buffers stay alive while C reads them

    def ptr(a):
        a = np.ascontiguousarray(a, dtype=float)
        if a.size == 0:
            a = np.zeros(1)
        keep.append(a)
        return ffi.cast("double *", ffi.from_buffer(a))

    D = ffi.new("fz_in *")
    for name, arr in loop.arrays.items():
        setattr(D, name, ptr(arr))
    for name, value in loop.options.items():
        setattr(D, name, value)
    D.plant_p = ptr(p)
    D.dsin, D.n_sin = ptr(dsin), int(np.asarray(dsin).shape[0])
    D.dstep, D.n_step = ptr(dstep), int(np.asarray(dstep).shape[0])
    D.noise, D.n_noise = ptr(noise), int(np.asarray(noise).shape[0])
    D.noise_hold, D.noise_channel, D.need_h = float(nhold), int(nch), int(bool(need_h))
    D.x0, D.rho0 = ptr(x0v), ptr(loop.rho0)
    D.dt, D.n_steps, D.method = loop.dt, loop.n_steps, loop.method
    D.hold_steps, D.record_every = loop.hold_steps, loop.record_every
    D.divergence_bound, D.band = loop.divergence_bound, loop.band
    D.settle_level = loop.settle_fraction * float(np.linalg.norm(x0v))
    O = ffi.new("fz_out *")
    for name, arr in out_arrays.items():
        setattr(O, name, ffi.cast("double *", ffi.from_buffer(arr)))
    loop.lib.fz_run(D, O)
    return _result(loop, int(O.status), int(O.n_records), float(O.t_event), int(O.steps),
                   out_arrays)


def _result(loop, status, count, t_event, steps, out):
    name = STATUS[status]
    if status == 0:
        message = f"completed {loop.n_steps} steps to t = {loop.n_steps * loop.dt:g} s"
    elif status == 1:
        message = f"state not finite at t = {t_event:.6g} s"
    elif status == 2:
        message = f"max |x_i| exceeded the bound {loop.divergence_bound:g} at t = {t_event:.6g} s"
    else:
        message = (f"controller undefined at t = {t_event:.6g} s "
                   "(C(h) B(h) singular or every rule weight zero)")
    x_out, rho_out = out["x"], out["rho"]
    x_last = x_out[count - 1] if count else loop.x0
    rho_last = rho_out[count - 1] if count else loop.rho0
    t_end = loop.n_steps * loop.dt if status == 0 else t_event
    updates = steps // max(loop.hold_steps, 1) + 1
    metrics = metrics_from_kernel(out["metrics"], x_final=x_last, rho_final=rho_last, t_end=t_end,
                                  dt=loop.dt, completed=status == 0, is_smc=loop.is_smc,
                                  updates=updates)
    metrics.update(region_metrics(out["t"][:count], x_out[:count], loop.model, t_end))
    sn, su, iname, iu = loop.names
    return SimulationResult(
        t=out["t"][:count], x=x_out[:count], u=out["u"][:count], S=out["S"][:count],
        rho=rho_out[:count], h=out["h"][:count], status=name, message=message, t_end=t_end,
        metrics=metrics, label=loop.label, state_names=tuple(sn), state_units=tuple(su),
        input_names=tuple(iname), input_units=tuple(iu), info={"steps": steps, "dt": loop.dt},
        design_verdict=loop.verdict,
    )


def simulate(plant: Plant | None, controller: ControllerSpec, sim: SimulationOptions,
             disturbance: Disturbance | None = None, *, x0=None) -> SimulationResult:
    """Simulate the closed loop with the compiled engine (see :func:`prepare`, :func:`run`).

    Without a C compiler this falls back to the NumPy reference loop (same algorithm and
    metrics, about 3000 times slower) with a warning; ``prepare``/``run`` (campaigns) need
    the compiler.
    """
    try:
        loop = prepare(plant, controller, sim, disturbance, x0=x0)
    except NoCompilerError as exc:
        from ._reference import reference_result

        log.warning("%s: running the NumPy reference engine instead (slow)", exc)
        return reference_result(plant, controller, sim, disturbance, x0=x0)
    return run(loop)
