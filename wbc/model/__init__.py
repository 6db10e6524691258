"""Robot models: loading, elastic joints, standing configurations, centroidal dynamics."""

from .loading import build_robot, load_robot
from .mirror import mirror_joint_name, mirror_posture
from .registry import (
    ContactSpec,
    FrameSpec,
    RobotSpec,
    YogaPosture,
    YogaSpec,
    list_robots,
    read_robot_spec,
    robot_spec,
)
from .robot import CONTACT_SETS, ContactSurface, ElasticJoint, Robot

__all__ = [
    "CONTACT_SETS",
    "ContactSpec",
    "ContactSurface",
    "ElasticJoint",
    "FrameSpec",
    "Robot",
    "RobotSpec",
    "YogaPosture",
    "YogaSpec",
    "build_robot",
    "list_robots",
    "load_robot",
    "mirror_joint_name",
    "mirror_posture",
    "read_robot_spec",
    "robot_spec",
]
