"""Linear constraints as typed records, the contact-wrench constraints and joint limits."""

from .contact_wrench import ContactWrenchConstraint, center_of_pressure
from .joint_limits import AccelerationBounds, JointLimits, compute_acceleration_bounds
from .records import Equality, Inequality

__all__ = [
    "AccelerationBounds",
    "ContactWrenchConstraint",
    "Equality",
    "Inequality",
    "JointLimits",
    "center_of_pressure",
    "compute_acceleration_bounds",
]
