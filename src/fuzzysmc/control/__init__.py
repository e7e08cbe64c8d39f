"""Control layer: the adaptive fuzzy SMC (20)-(22) and its options."""

from ._options import CDOT_MODES, ControllerOptions
from ._smc import AdaptiveSMCLaw, LawOutput, spectral_norm, switching_function
from ._surface import premise_rate_matrix, require_premise_rates
from ._switching import SWITCHING, get_switching

__all__ = [
    "ControllerOptions",
    "AdaptiveSMCLaw",
    "switching_function",
    "spectral_norm",
    "premise_rate_matrix",
    "SWITCHING",
    "CDOT_MODES",
    "get_switching",
    "require_premise_rates",
    "LawOutput",
]
