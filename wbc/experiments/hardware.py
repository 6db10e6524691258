"""A balancing spec's hardware imperfections: actuator and sensor models, model errors.

The :class:`~wbc.experiments.balance.BalanceSpec` fields named in :data:`ACTUATOR_FIELDS` and
:data:`MEASUREMENT_FIELDS` become the simulator's :class:`~wbc.simulation.ActuatorModel` and
:class:`~wbc.simulation.MeasurementModel` (with :data:`FAULT_FIELDS`, the encoder spike's
timing and joint); ``mass_spread`` and ``body_com_offsets`` change the controller's model
(:func:`perturb_bodies`). All are zero by default: no change.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameter, require_number
from ..model.robot import Robot
from ..simulation.actuation import ActuatorModel
from ..simulation.measurement import MeasurementModel

#: BalanceSpec field → ActuatorModel field.
ACTUATOR_FIELDS = {
    "torque_lag": "time_constant",
    "gain_spread": "gain_spread",
    "coulomb_friction": "coulomb",
    "viscous_friction": "viscous",
}
#: BalanceSpec field → MeasurementModel field.
MEASUREMENT_FIELDS = {
    "encoder_noise": "encoder_noise",
    "encoder_resolution": "encoder_resolution",
    "velocity_noise": "velocity_noise",
    "base_position_noise": "base_position_noise",
    "base_orientation_noise": "base_orientation_noise",
    "base_velocity_noise": "base_velocity_noise",
    "ft_force_noise": "force_noise",
    "ft_torque_noise": "torque_noise",
    "ft_force_bias": "force_bias",
    "ft_torque_bias": "torque_bias",
    "encoder_spike_size": "spike_size",
}
#: BalanceSpec field → MeasurementModel field, for the encoder spike's timing and joint.
FAULT_FIELDS = {
    "encoder_spike_tick": "spike_tick",
    "encoder_spike_ticks": "spike_ticks",
    "encoder_spike_joint": "spike_joint",
}
#: The non-negative real BalanceSpec fields of this module (checked by BalanceSpec).
HARDWARE_FIELDS = (*ACTUATOR_FIELDS, *MEASUREMENT_FIELDS)


def actuator_model_for(spec: Any) -> ActuatorModel:
    """The spec's actuator model (ideal when its fields are zero)."""
    kwargs = {model: getattr(spec, name) for name, model in ACTUATOR_FIELDS.items()}
    return ActuatorModel(**kwargs, seed=spec.error_seed)


def measurement_model_for(spec: Any) -> MeasurementModel:
    """The spec's measurement model (ideal when its fields are zero)."""
    fields = {**MEASUREMENT_FIELDS, **FAULT_FIELDS}
    kwargs = {model: getattr(spec, name) for name, model in fields.items()}
    return MeasurementModel(**kwargs, delay_ticks=spec.delay_ticks, seed=spec.error_seed)


def check_body_com_offsets(value: Any) -> tuple[tuple[str, float, float, float], ...]:
    """``body_com_offsets`` as a hashable tuple of (link, dx, dy, dz) (lists from TOML too).

    Raises:
        InvalidParameter: Not a list of [name, dx, dy, dz], a name that is not a string, or
            an offset that is not a finite number (a bool or a string is not one).
    """
    expected = 'must be [["link", dx, dy, dz], ...] with finite numbers'
    if not isinstance(value, list | tuple):
        raise InvalidParameter("body_com_offsets", value, expected)
    out = []
    for entry in value:
        if not (isinstance(entry, list | tuple) and len(entry) == 4 and isinstance(entry[0], str)):
            raise InvalidParameter("body_com_offsets", value, expected)
        name, dx, dy, dz = entry
        x, y, z = (require_number(f"body_com_offsets[{name!r}]", d) for d in (dx, dy, dz))
        out.append((name, x, y, z))
    return tuple(out)


def perturb_bodies(
    robot: Robot,
    model: pin.Model,
    mass_spread: float,
    offsets: Sequence[tuple[str, float, float, float]],
    seed: int,
) -> None:
    """Random per-link mass factors, then per-body CoM offsets, on ``model`` in place.

    Args:
        robot: The robot ``model`` was copied from (for the link names).
        model: The controller's model copy, modified in place.
        mass_spread: s: body j's mass and rotational inertia (about its CoM) are scaled by
            f_j ~ U[1 − s, 1 + s], drawn from ``seed``; bodies without mass are unchanged.
        offsets: (link, dx, dy, dz): the CoM of the link's body moves by (dx, dy, dz) in the
            body's (joint) frame [m].
        seed: Seed of the factors.

    Raises:
        FrameNotFound: An offset names no frame of the robot.
    """
    if mass_spread > 0:
        rng = np.random.default_rng([seed, 4])
        factors = rng.uniform(1.0 - mass_spread, 1.0 + mass_spread, model.njoints)
        for j in range(1, model.njoints):
            inertia = pin.Inertia(model.inertias[j])
            inertia.mass = inertia.mass * factors[j]
            inertia.inertia = inertia.inertia * factors[j]
            model.inertias[j] = inertia
    for name, *delta in offsets:
        frame = model.frames[robot.frame_id(name)]
        body = int(frame.parentJoint)
        inertia = pin.Inertia(model.inertias[body])
        # the offset is given in the link's frame; the inertia lives in the joint's frame
        inertia.lever = inertia.lever + frame.placement.rotation @ np.asarray(delta, float)
        model.inertias[body] = inertia
