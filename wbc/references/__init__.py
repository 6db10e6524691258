"""References for the tasks: CoM trajectories and minimum-jerk generators."""

from .com_trajectories import ComReference, Constant, MinimumJerk, Sinusoid, Steps
from .minimum_jerk import (
    MinimumJerkPlacement,
    MinimumJerkTrajectory,
    minimum_jerk_profile,
)

__all__ = [
    "ComReference",
    "Constant",
    "MinimumJerk",
    "MinimumJerkPlacement",
    "MinimumJerkTrajectory",
    "Sinusoid",
    "Steps",
    "minimum_jerk_profile",
]
