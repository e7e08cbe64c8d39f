"""Deployment: the designed controller as standalone C99 and as FMI 2.0 units, the plant as an
FMI 2.0 model-exchange and co-simulation unit, and the two in closed loop (FMPy's container
FMU).

``TARGETS`` is the registry of export targets (``fuzzysmc export --target NAME``); the other
names are imported on first use (PEP 562), so the CLI lists the targets without importing the
code generators.
"""

from .._lazy import lazy_names
from ._targets import TARGETS, Target, get_target, target_names

#: where each lazily imported public name is defined
_SOURCES = {
    "controller_c": "_c", "ControllerC": "_c", "PRECISIONS": "_c", "check_identifier": "_c",
    "load_controller": "_c", "controller_fmu": "_fmu", "plant_fmu": "_fmu",
    "PlantStepper": "_verify", "fmu_closed_loop": "_verify", "closed_loop_fmu": "_loop",
}


__getattr__, __dir__ = lazy_names(__name__, _SOURCES)


__all__ = ["controller_c", "ControllerC", "PRECISIONS", "check_identifier", "load_controller",
           "PlantStepper", "controller_fmu", "plant_fmu", "fmu_closed_loop", "closed_loop_fmu",
           "TARGETS", "Target",
           "get_target", "target_names"]
