"""Modeling layer: local linear models of plants (Jacobian, SDC operating points) and exact
sector-nonlinearity T-S models."""

from ._linearize import JACOBIAN_METHODS, linearize, numeric_jacobian, sdc_model
from ._sector import (
    EXACT_MERGE_TOL,
    SectorCheck,
    SectorModel,
    SectorPremise,
    check_sector_model,
    sector_model,
)

__all__ = [
    "linearize",
    "numeric_jacobian",
    "sdc_model",
    "sector_model",
    "check_sector_model",
    "SectorModel",
    "SectorPremise",
    "SectorCheck",
    "JACOBIAN_METHODS",
    "EXACT_MERGE_TOL",
]
