"""Analyses: modal analysis of elastic joints, linearization and stability of closed loops."""

from .linearization import Linearization, RigidClosedLoop, linearize, linearize_analytic
from .modal import Modes, modal_analysis, natural_frequencies

__all__ = [
    "Linearization",
    "Modes",
    "RigidClosedLoop",
    "linearize",
    "linearize_analytic",
    "modal_analysis",
    "natural_frequencies",
]
