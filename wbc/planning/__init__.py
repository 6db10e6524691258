"""Motion planning: piecewise-constant-acceleration profiles and the dynamic-lifting optimizer.

Needs scipy (SLSQP) for :func:`optimize_lift`; everything else is numpy and Pinocchio. The
lifter's constants (joint and frame names, URDF file name) live in :mod:`wbc.planning.lifting`.
"""

from .lifting import (
    ComputedTorqueTracker,
    LifterDimensions,
    LifterKinematics,
    LiftEvaluation,
    LiftOptimization,
    LiftTask,
    LiftTrajectory,
    Playback,
    UnreachableTarget,
    check_task,
    comparison_trajectory,
    compute_joint_torques,
    default_weights,
    evaluate_lift,
    lifter_urdf,
    load_lifter,
    load_position,
    optimize_lift,
    simulate_playback,
)
from .trajectories import (
    PiecewiseConstantAcceleration,
    bang_bang_profile,
    end_state_map,
    rest_to_rest_profile,
)

__all__ = [
    "ComputedTorqueTracker",
    "LiftEvaluation",
    "LiftOptimization",
    "LiftTask",
    "LiftTrajectory",
    "LifterDimensions",
    "LifterKinematics",
    "PiecewiseConstantAcceleration",
    "Playback",
    "UnreachableTarget",
    "bang_bang_profile",
    "check_task",
    "comparison_trajectory",
    "compute_joint_torques",
    "default_weights",
    "end_state_map",
    "evaluate_lift",
    "lifter_urdf",
    "load_lifter",
    "load_position",
    "optimize_lift",
    "rest_to_rest_profile",
    "simulate_playback",
]
