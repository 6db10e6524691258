"""External disturbances: wrenches pushed on a frame over a time window."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, require_finite, require_positive


@dataclass(frozen=True)
class Push:
    """A constant external wrench on a frame during [start, start + duration).

    The wrench acts at the frame origin and is expressed in world axes (LOCAL_WORLD_ALIGNED):
    its generalized force is τ_ext = J(q)ᵀ [force; torque] with J the frame Jacobian
    (6, nv) in LOCAL_WORLD_ALIGNED.

    Attributes:
        frame: Frame name.
        frame_id: Pinocchio frame index.
        force: Force [N], shape (3,), world axes.
        torque: Torque [N·m], shape (3,), world axes.
        start: Start time [s].
        duration: Duration [s].
    """

    frame: str
    frame_id: int
    force: np.ndarray
    torque: np.ndarray
    start: float
    duration: float

    @property
    def wrench(self) -> np.ndarray:
        """[force; torque], shape (6,) [N, N·m], LOCAL_WORLD_ALIGNED at the frame origin."""
        return np.concatenate([self.force, self.torque])

    def active(self, t: float) -> bool:
        """Whether the push acts at time ``t`` [s]."""
        return self.start <= t < self.start + self.duration


def make_push(
    frame: str,
    frame_id: int,
    force: ArrayLike,
    torque: ArrayLike | None,
    start: float,
    duration: float,
) -> Push:
    """Validate the arguments and build a :class:`Push`.

    Raises:
        InvalidParameter: A vector not of shape (3,) or non-finite, a negative start or a
            non-positive duration.
    """
    vectors = []
    for name, value in (("force", force), ("torque", np.zeros(3) if torque is None else torque)):
        if value is None or isinstance(value, str | bytes):
            raise InvalidParameter(name, value, "must be 3 numbers")
        require_finite(name, value)
        arr = np.asarray(value, dtype=float).reshape(-1)
        if arr.shape != (3,):
            raise InvalidParameter(name, value, "must have shape (3,)")
        vectors.append(arr)
    start = require_positive("start", start, allow_zero=True)
    duration = require_positive("duration", duration)
    return Push(frame, frame_id, vectors[0], vectors[1], start, duration)


def push_generalized_force(
    model: pin.Model, data: pin.Data, q: np.ndarray, pushes: list[Push], t: float
) -> np.ndarray | None:
    """Sum of Jᵀ w over the pushes active at ``t``, shape (nv,), or None if none is active."""
    total = None
    for push in pushes:
        if push.active(t):
            jac = pin.computeFrameJacobian(model, data, q, push.frame_id, pin.LOCAL_WORLD_ALIGNED)
            tau = jac.T @ push.wrench
            total = tau if total is None else total + tau
    return total
