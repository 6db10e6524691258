"""Inverse dynamics along a lift and the motors' heating (∫τ² by Gauss–Legendre quadrature)."""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ...exceptions import (
    InvalidParameter,
)
from ...model.robot import Robot
from .task import LiftTrajectory


# --------------------------------------------------------------------------- dynamics
def compute_joint_torques(
    robot: Robot, q: np.ndarray, v: np.ndarray, a: np.ndarray, data: Any = None
) -> np.ndarray:
    """Inverse dynamics τ = M(q) q̈ + h(q, q̇) by RNEA at each sample.

    Args:
        robot: The fixed-base lifter (all joints actuated).
        q: Joint positions, shape (N, nq) [rad].
        v: Joint velocities, shape (N, nv) [rad/s].
        a: Joint accelerations, shape (N, nv) [rad/s²].
        data: A ``pin.Data`` to reuse; a new one when None.

    Returns:
        Actuated torques, shape (N, na) [N·m].
    """
    model = robot.model
    data = data if data is not None else model.createData()
    tau = np.empty((q.shape[0], model.nv))
    for k in range(q.shape[0]):
        tau[k] = pin.rnea(model, data, q[k], v[k], a[k])
    return tau[:, robot.actuated_v]


def default_weights(robot: Robot) -> np.ndarray:
    """Heating weights ``w_j = (max_k τ_max,k / τ_max,j)²``, shape (na,) [-].

    ``∫ (τ_j/τ_max,j)² dt`` is the motor's heat in units of its rated torque; scaling by the
    strongest motor's limit keeps PI in [N²·m²·s].
    """
    limits = np.asarray(robot.torque_limits, dtype=float)
    return (limits.max() / limits) ** 2


@functools.cache
def _legendre(order: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = np.polynomial.legendre.leggauss(order)
    return x, w


def _gauss_nodes(breakpoints: np.ndarray, order: int) -> tuple[np.ndarray, np.ndarray]:
    x, w = _legendre(order)
    lo, hi = breakpoints[:-1, None], breakpoints[1:, None]
    t = 0.5 * (hi - lo) * x[None, :] + 0.5 * (hi + lo)
    wt = 0.5 * (hi - lo) * w[None, :]
    return t.reshape(-1), wt.reshape(-1)


@dataclass(frozen=True, eq=False)
class LiftEvaluation:
    """Heating of each motor along a lift.

    Attributes:
        joints: Actuated joint names.
        integrals: ``∫₀ᵀ τ_j² dt`` per motor, shape (na,) [N²·m²·s].
        weights: ``w_j``, shape (na,).
        peak_torques: ``max_t |τ_j|``, shape (na,) [N·m].
    """

    joints: tuple[str, ...]
    integrals: np.ndarray
    weights: np.ndarray
    peak_torques: np.ndarray

    @property
    def weighted(self) -> np.ndarray:
        """``w_j ∫τ_j² dt``, shape (na,) [N²·m²·s]."""
        return self.weights * self.integrals

    @property
    def pi(self) -> float:
        """``PI = max_j w_j ∫τ_j² dt`` [N²·m²·s]."""
        return float(np.max(self.weighted))

    @property
    def weakest(self) -> str:
        """The joint whose weighted heating is PI."""
        return self.joints[int(np.argmax(self.weighted))]

    def as_dict(self) -> dict[str, float]:
        """``{joint: ∫τ_j² dt}`` [N²·m²·s]."""
        return {j: float(v) for j, v in zip(self.joints, self.integrals, strict=True)}


def evaluate_lift(
    robot: Robot,
    trajectory: LiftTrajectory,
    weights: ArrayLike | None = None,
    nodes_per_segment: int = 16,
) -> LiftEvaluation:
    """Integrate ``τ_j²`` along a lift by Gauss–Legendre quadrature on each segment.

    The torque is smooth inside a segment (constant accelerations, smooth inverse
    kinematics) and jumps at switching times, so per-segment Gauss quadrature is exact to
    rounding for these integrands at moderate order, and smooth in the switching times.

    Args:
        robot: The lifter.
        trajectory: The lift.
        weights: ``w_j``, shape (na,); :func:`default_weights` when None.
        nodes_per_segment: Gauss–Legendre order per segment.

    Raises:
        InvalidParameter: Bad weights or order.
    """
    w = _check_weights(robot, weights)
    if int(nodes_per_segment) < 1:
        raise InvalidParameter("nodes_per_segment", nodes_per_segment, "must be >= 1")
    t, wt = _gauss_nodes(trajectory.breakpoints(), int(nodes_per_segment))
    q, v, a = trajectory.joint_motion(t)
    tau = compute_joint_torques(robot, q, v, a)
    return LiftEvaluation(
        tuple(robot.actuated_joints), wt @ tau**2, w, np.max(np.abs(tau), axis=0)
    )


def _check_weights(robot: Robot, weights: ArrayLike | None) -> np.ndarray:
    if weights is None:
        return default_weights(robot)
    w = np.asarray(weights, dtype=float).reshape(-1)
    if w.shape != (robot.na,) or not np.all(np.isfinite(w)) or np.any(w <= 0):
        raise InvalidParameter("weights", weights, f"must be {robot.na} finite values > 0")
    return w
