"""Linear constraints as typed records, and the contact-wrench constraints."""

from .contact_wrench import ContactWrenchConstraint, center_of_pressure
from .records import Equality, Inequality

__all__ = ["ContactWrenchConstraint", "Equality", "Inequality", "center_of_pressure"]
