"""The dynamic lifter as a :class:`~wbc.model.robot.Robot`."""

from __future__ import annotations

from ...model.loading import build_robot
from ...model.robot import Robot
from .dimensions import LifterDimensions
from .kinematics import LifterKinematics
from .task import LiftTask
from .urdf import lifter_urdf


def load_lifter(
    load_mass: float = 20.0, dimensions: LifterDimensions | None = None, *, geometry: bool = False
) -> Robot:
    """The dynamic lifter as a fixed-base :class:`~wbc.model.robot.Robot`.

    Args:
        load_mass: Mass of the load at the hand [kg].
        dimensions: Lengths, masses and limits; defaults when None.
        geometry: Build the visual and collision models (boxes and a sphere, no meshes).

    Returns:
        The robot, actuated joints :data:`LIFTER_JOINTS`, ``q0`` the crouched start posture of
        the default :class:`LiftTask` (``q = 0``, standing straight, is outside the knee and
        elbow limits).

    Raises:
        InvalidParameter: ``load_mass`` not finite and > 0.
    """
    d = dimensions or LifterDimensions()
    urdf = lifter_urdf(load_mass, d)
    task = LiftTask()
    q0, _, _ = LifterKinematics.from_dimensions(d).inverse_kinematics(
        task.body_point(task.body_start)[0], task.load_point(task.load_start)[0]
    )
    return build_robot(
        urdf, name="dynamic_lifter", floating_base=False, q_reference=q0, geometry=geometry
    )
