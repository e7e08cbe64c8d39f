"""Modeling layer: local linear models of plants (Jacobian, SDC operating points)."""

from .linearize import linearize, numeric_jacobian, sdc_model

__all__ = ["linearize", "numeric_jacobian", "sdc_model"]
