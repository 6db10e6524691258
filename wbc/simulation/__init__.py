"""Fixed-step simulation: contacts, passive elastic joints, sensors/actuators, runs, configs."""

from .config import load_simulation
from .contact_models import CONTACT_MODELS
from .disturbances import Push
from .expressions import evaluate
from .run import Controller, Log, Tick, run
from .sensors import SENSOR_PATTERNS
from .simulator import Simulator

__all__ = [
    "CONTACT_MODELS",
    "SENSOR_PATTERNS",
    "Controller",
    "Log",
    "Push",
    "Simulator",
    "Tick",
    "evaluate",
    "load_simulation",
    "run",
]
