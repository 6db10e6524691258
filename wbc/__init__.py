"""wbc: whole-body control for floating-base and flexible robots, on Pinocchio."""

from . import exceptions
from .exceptions import (
    ConfigError,
    ContactNotFound,
    FrameNotFound,
    InfeasibleQP,
    InvalidGain,
    InvalidParameter,
    InvalidState,
    JointNotFound,
    ResourceNotFound,
    RobotNotFound,
    SimulationDiverged,
    WbcError,
)
from .model import Robot, list_robots, load_robot
from .model import elastic as elastic

__version__ = "0.1.0"

__all__ = [
    "ConfigError",
    "ContactNotFound",
    "FrameNotFound",
    "InfeasibleQP",
    "InvalidGain",
    "InvalidParameter",
    "InvalidState",
    "JointNotFound",
    "ResourceNotFound",
    "Robot",
    "RobotNotFound",
    "SimulationDiverged",
    "WbcError",
    "__version__",
    "elastic",
    "exceptions",
    "list_robots",
    "load_robot",
]
