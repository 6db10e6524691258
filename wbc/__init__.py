"""wbc: whole-body control for floating-base and flexible robots, on Pinocchio."""

from . import analysis, controllers, exceptions, kernels, references
from .controllers import momentum_balance
from .exceptions import (
    ConfigError,
    ContactNotFound,
    FrameNotFound,
    InfeasibleQP,
    InvalidGain,
    InvalidParameter,
    InvalidState,
    JointNotFound,
    MissingDependency,
    ResourceNotFound,
    RobotNotFound,
    SimulationDiverged,
    WbcError,
)
from .model import Robot, list_robots, load_robot
from .model import elastic as elastic
from .simulation import Log, Simulator, load_simulation, run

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
    "Log",
    "MissingDependency",
    "ResourceNotFound",
    "Robot",
    "RobotNotFound",
    "SimulationDiverged",
    "Simulator",
    "WbcError",
    "__version__",
    "analysis",
    "controllers",
    "elastic",
    "exceptions",
    "kernels",
    "list_robots",
    "load_robot",
    "load_simulation",
    "momentum_balance",
    "references",
    "run",
]
