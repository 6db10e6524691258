"""Robot models: loading, elastic joints, standing configurations, centroidal dynamics."""

from .loading import build_robot, load_robot
from .registry import ContactSpec, RobotSpec, list_robots, read_robot_spec, robot_spec
from .robot import ContactSurface, ElasticJoint, Robot

__all__ = [
    "ContactSpec",
    "ContactSurface",
    "ElasticJoint",
    "Robot",
    "RobotSpec",
    "build_robot",
    "list_robots",
    "load_robot",
    "read_robot_spec",
    "robot_spec",
]
