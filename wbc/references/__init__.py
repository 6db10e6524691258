"""References for the balancing tasks: CoM trajectories."""

from .com_trajectories import ComReference, Constant, MinimumJerk, Sinusoid, Steps

__all__ = ["ComReference", "Constant", "MinimumJerk", "Sinusoid", "Steps"]
