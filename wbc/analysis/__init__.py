"""Analyses of a robot model: modal analysis of its elastic joints."""

from .modal import Modes, modal_analysis, natural_frequencies

__all__ = ["Modes", "modal_analysis", "natural_frequencies"]
