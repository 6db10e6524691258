"""Fixed-step simulation: contacts, elastic joints, sensors, actuators and their flaws, runs."""

from .actuation import ActuatorModel
from .config import load_simulation
from .contact_models import CONTACT_MODELS
from .disturbances import Push
from .expressions import evaluate
from .measurement import Measured, MeasurementModel
from .run import Controller, Log, Tick, run
from .sensors import SENSOR_PATTERNS
from .simulator import Simulator

__all__ = [
    "CONTACT_MODELS",
    "SENSOR_PATTERNS",
    "ActuatorModel",
    "Controller",
    "Log",
    "Measured",
    "MeasurementModel",
    "Push",
    "Simulator",
    "Tick",
    "evaluate",
    "load_simulation",
    "run",
]
