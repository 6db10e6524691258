"""Flexible-link arm: first-mode substitute model, C⁴ references, sensors, tip controllers.

See :mod:`wbc.flexible.substitute_model` (Feliu's lumped model by formula and by a simulated
ring-down), :mod:`wbc.flexible.trajectories` (rest-to-rest polynomials and sinusoids with
derivatives up to the 4th), :mod:`wbc.flexible.sensors` (hub encoder, root strain gauge,
tip camera) and :mod:`wbc.flexible.arm_controllers` (rigid hub PD, flatness-based feedforward,
flatness plus Bernzen's virtual spring-damper damping).
"""

from .arm_controllers import (
    ArmRun,
    ControllerStatus,
    DampedFlatnessController,
    FlatnessController,
    HubGains,
    RigidHubController,
    simulate_arm,
    virtual_damper,
)
from .sensors import ArmReading, ArmSensors, SensorNoise
from .substitute_model import (
    DampedSinusoidFit,
    FlatFeedforward,
    Identification,
    SubstituteModel,
    fit_damped_sinusoid,
    identify_substitute_model,
    static_tip_stiffness,
    substitute_model_from_beam,
)
from .trajectories import (
    N_DERIVATIVES,
    Reference,
    RestToRest,
    Sinusoid,
    require_smooth,
    sample,
    smoothstep_coefficients,
)

__all__ = [
    "N_DERIVATIVES",
    "ArmReading",
    "ArmRun",
    "ArmSensors",
    "ControllerStatus",
    "DampedFlatnessController",
    "DampedSinusoidFit",
    "FlatFeedforward",
    "FlatnessController",
    "HubGains",
    "Identification",
    "Reference",
    "RestToRest",
    "RigidHubController",
    "SensorNoise",
    "Sinusoid",
    "SubstituteModel",
    "fit_damped_sinusoid",
    "identify_substitute_model",
    "require_smooth",
    "sample",
    "simulate_arm",
    "smoothstep_coefficients",
    "static_tip_stiffness",
    "substitute_model_from_beam",
    "virtual_damper",
]
