"""Deployment: the designed controller as standalone C99 and as FMI 2.0 units, and the plant as
an FMI 2.0 model-exchange unit."""

from ._c import PRECISIONS, ControllerC, check_identifier, controller_c, load_controller
from ._fmu import controller_fmu, plant_fmu
from ._verify import PlantStepper, fmu_closed_loop

__all__ = ["controller_c", "ControllerC", "PRECISIONS", "check_identifier", "load_controller", "PlantStepper",
           "controller_fmu", "plant_fmu", "fmu_closed_loop"]
