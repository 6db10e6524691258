"""Behaviours: an explicit state machine and the YOGA++ sequence built with it."""

from .state_machine import (
    Condition,
    Context,
    Phase,
    State,
    StateMachine,
    Transition,
    above,
    after,
    below,
)
from .yoga import SIDES, StoppingReference, SwingReference, YogaBehavior, yoga_postures

__all__ = [
    "SIDES",
    "Condition",
    "Context",
    "Phase",
    "State",
    "StateMachine",
    "StoppingReference",
    "SwingReference",
    "Transition",
    "YogaBehavior",
    "above",
    "after",
    "below",
    "yoga_postures",
]
