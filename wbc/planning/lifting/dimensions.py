"""The dynamic lifter's declaration: its names and its dimensions."""

from __future__ import annotations

from dataclasses import dataclass

URDF_FILENAME = "dynamic_lifter.urdf"
"""Name of the shipped URDF in ``urdf/`` (the default output of :func:`lifter_urdf`)."""

LIFTER_JOINTS = ("ankle", "knee", "shoulder", "elbow")
"""The actuated joints, in model order."""

BODY_FRAME = "body"
"""Frame at the body centroid (origin of the body link)."""

LOAD_FRAME = "load"
"""Frame at the load's centre of mass (origin of the load link)."""


# --------------------------------------------------------------------------- the robot
@dataclass(frozen=True)
class LifterDimensions:
    """Lengths [m], masses [kg], joint limits [rad] and torque limits [N·m] of the lifter.

    Joint limits are ``(lower, upper)``; the knee stops 0.1 rad before straight and the elbow
    0.2 rad before straight, which keeps the inverse kinematics away from its singularities.
    """

    shank_length: float = 0.40
    thigh_length: float = 0.40
    upper_arm_length: float = 0.30
    forearm_length: float = 0.30
    shank_mass: float = 2.0
    thigh_mass: float = 2.0
    body_mass: float = 30.0
    upper_arm_mass: float = 2.0
    forearm_mass: float = 2.0
    body_radius: float = 0.10
    body_top: float = 0.60
    load_radius: float = 0.05
    ankle_limits: tuple[float, float] = (-0.5, 1.5)
    knee_limits: tuple[float, float] = (-2.6, -0.1)
    shoulder_limits: tuple[float, float] = (-1.5, 2.5)
    elbow_limits: tuple[float, float] = (0.2, 2.9)
    leg_torque_limit: float = 400.0
    arm_torque_limit: float = 200.0
    velocity_limit: float = 10.0
