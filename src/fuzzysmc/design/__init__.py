"""Design layer: LMI surface designs (Theorem 1 as printed, corrected) and certificates."""

from .certificate import certify
from .lmi import cross_check, design, design_corrected, design_paper
from .result import Certificate, DesignOptions, DesignResult
from .sliding import reduced_sliding_matrix, simplex_grid, sliding_spectrum, surface_matrix

__all__ = [
    "design",
    "design_paper",
    "design_corrected",
    "cross_check",
    "certify",
    "Certificate",
    "DesignOptions",
    "DesignResult",
    "surface_matrix",
    "reduced_sliding_matrix",
    "sliding_spectrum",
    "simplex_grid",
]
