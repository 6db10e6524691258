"""Analyses: modal analysis of elastic joints, linearization and stability of closed loops."""

from .com_offset import (
    OffsetStability,
    offset_stability,
    reference_iteration_radius,
    static_equilibrium,
)
from .linearization import Linearization, RigidClosedLoop, linearize, linearize_analytic
from .modal import Modes, modal_analysis, natural_frequencies
from .observed_linearization import linearize_disturbance_observed, linearize_observed

__all__ = [
    "Linearization",
    "Modes",
    "OffsetStability",
    "RigidClosedLoop",
    "linearize",
    "linearize_analytic",
    "linearize_disturbance_observed",
    "linearize_observed",
    "modal_analysis",
    "natural_frequencies",
    "offset_stability",
    "reference_iteration_radius",
    "static_equilibrium",
]
