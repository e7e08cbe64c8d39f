"""Closed loops of exported controllers with the engine's plant (verification and benchmarks).

The plant side is the engine's own C (the plant's ``fz_plant``, the disturbance of
:data:`fuzzysmc.sim._cgen.DISTURBANCE`, the RK4 stages of the engine's loop, written in the same
order), compiled with the engine's flags, so the only difference from the engine's
sampled-data loop is who evaluates the law: the exported controller.
"""

from __future__ import annotations

import math
import shutil

import numpy as np

from ..errors import InputError
from ..plants import Plant
from ..sim import Disturbance
from ..sim._cbuild import load_library
from ..sim._cgen import DISTURBANCE, IN_FIELDS, PRELUDE, sizes_c, struct_c
from ..sim._options import steps_per_period

__all__ = ["PlantStepper", "fmu_closed_loop", "disturbance_at"]

#: the fields of the engine's fz_in that its disturbance reads
_DIST_FIELDS = tuple(f for f in IN_FIELDS if f[0] in (
    "dsin", "n_sin", "dstep", "n_step", "noise", "n_noise", "noise_hold", "noise_channel"))
_CDEF = struct_c("fz_in", _DIST_FIELDS) + (
    "void fzv_rk4(const fz_in *D, double t, double dt, double *x, const double *u, "
    "const double *p);\n")

_STEPPER = r"""
/* one RK4 step of the plant with u held, stages as in the engine's fz_run (hold >= 1) */
void fzv_rk4(const fz_in *D, double t, double dt, double *x, const double *u, const double *p)
{
    static const double ca[4] = {0.0, 0.5, 0.5, 1.0};
    static const double cw[4] = {1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0};
    double xs[NX], kx[4][NX], kbuf[NX], d[NU], hs[NR];
    for (int i = 0; i < NR; i++) hs[i] = 0.0;
    for (int a = 0; a < NU; a++) d[a] = 0.0;
    for (int s = 0; s < 4; s++) {
        const double ts = t + ca[s] * dt;
        for (int a = 0; a < NX; a++) xs[a] = s == 0 ? x[a] : x[a] + ca[s] * dt * kx[s - 1][a];
        if (s != 2) fz_disturbance(D, ts, hs, d);
        fz_plant(ts, xs, u, d, p, kbuf);
        for (int a = 0; a < NX; a++) kx[s][a] = kbuf[a];
    }
    for (int a = 0; a < NX; a++)
        x[a] += dt * (cw[0] * kx[0][a] + cw[1] * kx[1][a] + cw[2] * kx[2][a] + cw[3] * kx[3][a]);
}
"""


class PlantStepper:
    """The engine's plant and disturbance, stepped by RK4 from Python.

    Parameters
    ----------
    plant : Plant
    disturbance : Disturbance
        Sinusoids not weighted by a rule (no grades on the plant side), steps, noise.
    r : int
        Rules of the controller's model (sizes only).
    """

    def __init__(self, plant: Plant, disturbance: Disturbance | None, r: int):
        dist = disturbance or Disturbance()
        if dist.sinusoids.size and np.any(dist.sinusoids[:, 1] >= 0):
            raise InputError("rule-weighted disturbances need the controller's grades",
                             name="disturbance")
        if dist.noise_std > 0:
            raise InputError("the stepper has no noise (its realisation is the engine's)",
                             name="disturbance")
        src = "\n".join(["#include <math.h>", PRELUDE, sizes_c(plant.n, plant.m, r),
                         struct_c("fz_in", _DIST_FIELDS), DISTURBANCE, plant.c_source(),
                         _STEPPER])
        self.lib = load_library(src, what="plant stepper", cdef=_CDEF)
        from ..sim._cbuild import ffi

        self.ffi = ffi(_CDEF)
        self.n, self.m = plant.n, plant.m
        self._keep = [np.ascontiguousarray(a, dtype=float) if np.size(a) else np.zeros(1)
                      for a in (dist.sinusoids, dist.steps, np.zeros(1))]
        self.D = self.ffi.new("fz_in *")
        self.D.dsin = self._ptr(self._keep[0])
        self.D.n_sin = int(dist.sinusoids.shape[0])
        self.D.dstep = self._ptr(self._keep[1])
        self.D.n_step = int(dist.steps.shape[0])
        self.D.noise = self._ptr(self._keep[2])
        self.D.n_noise = 1
        self.D.noise_hold = float(dist.noise_hold)
        self.D.noise_channel = int(dist.noise_channel)
        self.p = np.ascontiguousarray(plant.param_vector(), dtype=float)

    def _ptr(self, a: np.ndarray):
        return self.ffi.cast("double *", self.ffi.from_buffer(a))

    def step(self, t: float, dt: float, x: np.ndarray, u: np.ndarray) -> None:
        """x := x after one RK4 step of dt from t with u held (in place)."""
        self.lib.fzv_rk4(self.D, t, dt, self._ptr(x), self._ptr(np.ascontiguousarray(u)),
                         self._ptr(self.p))


def disturbance_at(dist: Disturbance, t: float, m: int) -> np.ndarray:
    """d(t) of the sinusoids (not rule-weighted) and steps, in the engine's order of operations."""
    d = [0.0] * m
    for ch, _rule, amp, om, ph in dist.sinusoids:
        d[int(ch)] += (1.0 * amp) * math.sin(om * t + ph)
    for ch, t0, amp in dist.steps:
        if t >= t0:
            d[int(ch)] += amp
    return np.array(d)


def fmu_closed_loop(controller_fmu, plant_fmu, *, period: float, step: float, horizon: float,
                    disturbance: Disturbance | None = None) -> dict:
    """The two FMUs in closed loop under FMPy: the controller sampled every ``period`` (set x,
    read u, DoStep), the plant integrated by RK4 with ``step`` (the engine's stages, u held,
    the disturbance as an input).

    Returns
    -------
    dict
        ``t`` (N,), ``x`` (N, n), ``u`` (N, m) at every integration step; ``status``
        ("completed", or "failed" when the controller discarded a step: the law undefined or
        not finite at the sampled state, the arrays then end there); ``message``; ``log``, the
        FMUs' log messages (collected, never printed).
    """
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model, FMU2Slave

    hold, steps = _loop_counts(period, step, horizon)
    dist = disturbance or Disturbance()
    md_c = _description(controller_fmu, "controller_fmu", "coSimulation")
    md_p = _description(plant_fmu, "plant_fmu", "modelExchange")
    dirs = []
    try:
        dirs.append(extract(str(controller_fmu)))
        dirs.append(extract(str(plant_fmu)))
        ctl = FMU2Slave(guid=md_c.guid, unzipDirectory=dirs[0], instanceName="controller",
                        modelIdentifier=md_c.coSimulation.modelIdentifier)
        pl = FMU2Model(guid=md_p.guid, unzipDirectory=dirs[1], instanceName="plant",
                       modelIdentifier=md_p.modelExchange.modelIdentifier)
        return _run_loop(ctl, pl, md_c, md_p, period, step, hold, steps, dist)
    finally:
        for d in dirs:
            shutil.rmtree(d, ignore_errors=True)


def _loop_counts(period: float, step: float, horizon: float) -> tuple[int, int]:
    """(integration steps per controller period, integration steps over the horizon)."""
    values = {"period": period, "step": step, "horizon": horizon}
    for name, v in values.items():
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)):
            raise InputError(f"expected a number (s), got {v!r}", name=name)
    for name in ("period", "step"):
        if not (math.isfinite(values[name]) and values[name] > 0):
            raise InputError(f"expected a finite value > 0 (s), got {values[name]!r}",
                             name=name)
    if not (math.isfinite(horizon) and horizon >= 0):
        raise InputError(f"expected a finite value >= 0 (s), got {horizon!r}", name="horizon")
    hold = steps_per_period(period, step)
    if hold is None:
        raise InputError(f"the period {period!r} s must be a whole number of integration "
                         f"steps of {step!r} s", name="period")
    return hold, round(horizon / step)


def _description(path, name: str, kind: str):
    """The modelDescription of the FMU at ``path``, which must provide ``kind``."""
    from fmpy import read_model_description

    try:
        md = read_model_description(str(path))
    except Exception as exc:  # FMPy raises several kinds for a file that is not an FMU
        raise InputError(f"not a readable FMU ({exc})", name=name, file=str(path)) from None
    if getattr(md, kind) is None:
        what = "co-simulation" if kind == "coSimulation" else "model-exchange"
        raise InputError(f"expected an FMI 2.0 {what} FMU", name=name, file=str(path))
    return md


def _collecting_callbacks(log: list):
    """FMI 2.0 callbacks whose logger appends ``(instance, status, message)`` to ``log``."""
    from fmpy.fmi2 import (
        calloc,
        fmi2CallbackAllocateMemoryTYPE,
        fmi2CallbackFreeMemoryTYPE,
        fmi2CallbackFunctions,
        fmi2CallbackLoggerTYPE,
        free,
    )

    def logger(env, name, status, category, message):
        log.append(((name or b"").decode(errors="replace"), int(status),
                    (message or b"").decode(errors="replace")))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(free)
    return cb


def _run_loop(ctl, pl, md_c, md_p, period, step, hold, steps, dist) -> dict:
    from ctypes import POINTER

    from fmpy.fmi1 import FMICallException
    from fmpy.fmi2 import fmi2Real

    x_in = [v.valueReference for v in md_c.modelVariables if v.causality == "input"]
    u_out = [v.valueReference for v in md_c.modelVariables if v.causality == "output"
             and not v.name.startswith(("S_", "rho"))]
    u_in = [v.valueReference for v in md_p.modelVariables if v.causality == "input"
            and not v.name.startswith("d_")]
    d_in = [v.valueReference for v in md_p.modelVariables if v.name.startswith("d_")]
    n = md_p.numberOfContinuousStates
    if len(x_in) != n or len(u_out) != len(u_in):
        raise InputError(f"the controller reads {len(x_in)} states and writes {len(u_out)} "
                         f"inputs, the plant has {n} states and {len(u_in)} inputs",
                         name="controller_fmu")
    log: list = []
    callbacks = _collecting_callbacks(log)
    live = []
    try:
        for f in (ctl, pl):
            f.instantiate(callbacks=callbacks)
            live.append(f)
            f.setupExperiment(startTime=0.0)
            f.enterInitializationMode()
            f.exitInitializationMode()
        pl.newDiscreteStates()
        pl.enterContinuousTimeMode()
        x = np.zeros(n)
        pl.getContinuousStates(x.ctypes.data_as(POINTER(fmi2Real)), n)
        xs = np.zeros(n)
        pxs = xs.ctypes.data_as(POINTER(fmi2Real))
        der = np.zeros(n)
        pder = der.ctypes.data_as(POINTER(fmi2Real))
        ca, cw = (0.0, 0.5, 0.5, 1.0), (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)
        out_t, out_x, out_u = [], [], []
        u = np.zeros(len(u_in))
        d = np.zeros(len(d_in))
        status, message = "completed", f"{steps} steps of {step!r} s"
        for k in range(steps + 1):
            t = k * step
            if k % hold == 0:
                ctl.setReal(x_in, list(x))
                u = np.array(ctl.getReal(u_out))
                try:
                    ctl.doStep(t, period)
                except FMICallException:
                    status = "failed"
                    message = (f"the controller discarded its step at t = {t:.6g} s: the law is "
                               "undefined or not finite at the sampled state")
                    break
            out_t.append(t)
            out_x.append(x.copy())
            out_u.append(u.copy())
            if k == steps:
                break
            kx = []
            for s in range(4):
                ts = t + ca[s] * step
                xs[:] = x if s == 0 else x + ca[s] * step * kx[s - 1]
                if s != 2:
                    d = disturbance_at(dist, ts, len(d_in))
                pl.setTime(ts)
                pl.setContinuousStates(pxs, n)
                pl.setReal(u_in + d_in, list(u) + list(d))
                pl.getDerivatives(pder, n)
                kx.append(der.copy())
            x[:] = x + step * (cw[0] * kx[0] + cw[1] * kx[1] + cw[2] * kx[2] + cw[3] * kx[3])
    finally:
        for f in live:
            f.terminate()
            f.freeInstance()
    return {"t": np.array(out_t), "x": np.array(out_x).reshape(-1, n),
            "u": np.array(out_u).reshape(-1, len(u_in)), "status": status, "message": message,
            "log": log}
