"""Simulation layer: the compiled closed-loop engine, its NumPy reference, results, metrics."""

from ._cbuild import NoCompilerError, require_compiler
from ._disturbance import PRESETS, Disturbance, preset_disturbance, preset_sinusoids
from ._engine import (
    ControllerSpec,
    feedback_controller,
    prepare,
    run,
    simulate,
    smc_controller,
)
from ._integrators import INTEGRATORS, ButcherTableau, get_integrator
from ._options import SimulationOptions
from ._result import TRAJECTORY_FILES, SimulationResult
from ._status import Outcome, Status

__all__ = [
    "INTEGRATORS",
    "ButcherTableau",
    "get_integrator",
    "Status",
    "Outcome",
    "Disturbance",
    "PRESETS",
    "preset_disturbance",
    "preset_sinusoids",
    "ControllerSpec",
    "smc_controller",
    "feedback_controller",
    "prepare",
    "run",
    "simulate",
    "SimulationOptions",
    "SimulationResult",
    "require_compiler",
    "TRAJECTORY_FILES",
    "NoCompilerError",
]
