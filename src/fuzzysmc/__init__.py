"""fuzzysmc: Takagi-Sugeno fuzzy sliding-mode control with rule-dependent input matrices.

Implements Design of Robust Fuzzy Sliding-Mode Controller for a Class of Uncertain
Takagi-Sugeno Nonlinear Systems (IJCCC 10(1):136-146, 2015) as printed and corrected.
See README.md and docs/theory.md.
"""

from .campaign import run_campaign
from .config import Config, load_config
from .design import DesignOptions, DesignResult, design
from .fuzzy import TSModel
from .modeling import sector_model
from .sim import SimulationOptions, SimulationResult, simulate, smc_controller

__version__ = "0.1.0"

__all__ = [
    "Config",
    "load_config",
    "TSModel",
    "DesignOptions",
    "DesignResult",
    "design",
    "SimulationOptions",
    "SimulationResult",
    "simulate",
    "smc_controller",
    "sector_model",
    "run_campaign",
    "__version__",
]
