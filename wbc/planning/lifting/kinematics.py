"""Closed-form inverse kinematics of the lifter (body over the ankle, load on a vertical)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ...exceptions import (
    ConfigError,
    InvalidParameter,
    require_finite,
)
from ...model.robot import Robot
from .dimensions import BODY_FRAME, LIFTER_JOINTS, LOAD_FRAME, LifterDimensions


class UnreachableTarget(InvalidParameter):
    """A body or load position outside the lifter's workspace or its joint limits."""


# --------------------------------------------------------------------------- kinematics
def _two_link_ik(
    l1: float,
    l2: float,
    p: np.ndarray,
    dp: np.ndarray,
    ddp: np.ndarray,
    branch: float,
    clip: bool,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Absolute link angles of a planar 2-link chain ``l1 u(φ1) + l2 u(φ2) = p``.

    ``u(φ) = (sin φ, cos φ)`` in (x, z). Returns ``(φ, φ̇, φ̈)`` each shape (N, 2) from the
    tip position, velocity and acceleration, each shape (N, 2). ``branch`` is the sign of the
    relative angle ``φ2 − φ1``.
    """
    r2 = np.sum(p**2, axis=1)
    c = (r2 - l1**2 - l2**2) / (2.0 * l1 * l2)
    if clip:
        c = np.clip(c, -1.0, 1.0)
    rel = branch * np.arccos(c)
    phi1 = np.arctan2(p[:, 0], p[:, 1]) - np.arctan2(l2 * np.sin(rel), l1 + l2 * np.cos(rel))
    phi2 = phi1 + rel
    # ṗ = J φ̇ with J = [l1 u'(φ1), l2 u'(φ2)], u'(φ) = (cos φ, −sin φ); det J = l1 l2 sin(φ1 − φ2)
    j11, j21 = l1 * np.cos(phi1), -l1 * np.sin(phi1)
    j12, j22 = l2 * np.cos(phi2), -l2 * np.sin(phi2)
    det = j11 * j22 - j12 * j21
    if clip:  # |sin(φ2 − φ1)| ≥ 0.05: only reached outside the joint limits
        floor = 0.05 * l1 * l2
        det = np.where(np.abs(det) < floor, np.where(det < 0.0, -floor, floor), det)

    def solve(b: np.ndarray) -> np.ndarray:
        return np.stack(
            [(j22 * b[:, 0] - j12 * b[:, 1]) / det, (-j21 * b[:, 0] + j11 * b[:, 1]) / det],
            axis=1,
        )

    dphi = solve(dp)
    # p̈ = J φ̈ − Σ l_i u(φ_i) φ̇_i²
    centripetal = (l1 * dphi[:, 0] ** 2)[:, None] * np.stack(
        [np.sin(phi1), np.cos(phi1)], axis=1
    ) + (l2 * dphi[:, 1] ** 2)[:, None] * np.stack([np.sin(phi2), np.cos(phi2)], axis=1)
    ddphi = solve(ddp + centripetal)
    return np.stack([phi1, phi2], axis=1), dphi, ddphi


@dataclass(frozen=True, eq=False)
class LifterKinematics:
    """Closed-form inverse kinematics of the lifter, with lengths read from its model.

    Attributes:
        shank: Ankle-to-knee length l1 [m].
        thigh: Knee-to-body-centroid length l2 [m].
        upper_arm: Shoulder-to-elbow length l3 [m].
        forearm: Elbow-to-load length l4 [m].
        lower: Lower joint limits (ankle, knee, shoulder, elbow), shape (4,) [rad].
        upper: Upper joint limits, shape (4,) [rad].
    """

    shank: float
    thigh: float
    upper_arm: float
    forearm: float
    lower: np.ndarray
    upper: np.ndarray

    @classmethod
    def from_dimensions(cls, dimensions: LifterDimensions) -> LifterKinematics:
        """The kinematics of :func:`lifter_urdf`'s robot with these dimensions."""
        d = dimensions
        limits = np.array([d.ankle_limits, d.knee_limits, d.shoulder_limits, d.elbow_limits])
        return cls(
            shank=d.shank_length,
            thigh=d.thigh_length,
            upper_arm=d.upper_arm_length,
            forearm=d.forearm_length,
            lower=limits[:, 0].copy(),
            upper=limits[:, 1].copy(),
        )

    @classmethod
    def from_robot(cls, robot: Robot) -> LifterKinematics:
        """Read the lengths and limits of a robot built by :func:`load_lifter`.

        Raises:
            ConfigError: The model is not the planar lifter (joint names, axes or placements
                differ from :func:`lifter_urdf`'s).
        """
        model = robot.model
        if tuple(robot.actuated_joints) != LIFTER_JOINTS or robot.floating_base:
            raise ConfigError(
                f"not a dynamic lifter: actuated joints {robot.actuated_joints}, expected "
                f"{LIFTER_JOINTS} on a fixed base",
                where=robot.name,
            )
        ids = [model.getJointId(n) for n in LIFTER_JOINTS]
        for n, jid in zip(LIFTER_JOINTS, ids, strict=True):
            if model.joints[jid].shortname() != "JointModelRY":
                raise ConfigError(f"joint {n!r} must be revolute about y", where=robot.name)
        z = []
        for jid in ids[1:]:
            placement = model.jointPlacements[jid]
            z.append(_vertical_offset(placement, robot.name))
        load = robot.frame_id(LOAD_FRAME)
        body = robot.frame_id(BODY_FRAME)
        if model.frames[load].parentJoint != ids[3] or model.frames[body].parentJoint != ids[1]:
            raise ConfigError("load/body frames are not on the forearm/thigh", where=robot.name)
        z_load = _vertical_offset(model.frames[load].placement, robot.name)
        z_body = _vertical_offset(model.frames[body].placement, robot.name)
        if not np.isclose(z_body, z[1]) or not np.allclose(
            model.jointPlacements[ids[2]].translation, [0.0, 0.0, z[1]]
        ):
            raise ConfigError("the shoulder must sit at the body centroid", where=robot.name)
        lower = np.array(model.lowerPositionLimit)[[model.joints[i].idx_q for i in ids]]
        upper = np.array(model.upperPositionLimit)[[model.joints[i].idx_q for i in ids]]
        return cls(
            shank=z[0],
            thigh=z[1],
            upper_arm=-z[2],
            forearm=-z_load,
            lower=lower,
            upper=upper,
        )

    @property
    def leg_length(self) -> float:
        """``l1 + l2`` [m]."""
        return self.shank + self.thigh

    @property
    def arm_length(self) -> float:
        """``l3 + l4`` [m]."""
        return self.upper_arm + self.forearm

    def leg_reach_limits(self) -> tuple[float, float]:
        """Ankle-to-body distances allowed by the knee limits, (min, max) [m].

        The distance ``√(l1² + l2² + 2 l1 l2 cos q_knee)`` is monotonic in ``|q_knee|``, so the
        knee limits are equivalent to these bounds.
        """
        return self._reach(self.shank, self.thigh, 1)

    def arm_reach_limits(self) -> tuple[float, float]:
        """Body-to-load distances allowed by the elbow limits, (min, max) [m]."""
        return self._reach(self.upper_arm, self.forearm, 3)

    def _reach(self, l1: float, l2: float, joint: int) -> tuple[float, float]:
        lo, hi = float(self.lower[joint]), float(self.upper[joint])
        bend_min = 0.0 if lo <= 0.0 <= hi else min(abs(lo), abs(hi))
        bend_max = min(max(abs(lo), abs(hi)), np.pi)

        def distance(bend: float) -> float:  # decreasing in |bend| on [0, π]
            return float(np.sqrt(l1**2 + l2**2 + 2.0 * l1 * l2 * np.cos(bend)))

        return distance(bend_max), distance(bend_min)

    def inverse_kinematics(
        self,
        body: ArrayLike,
        load: ArrayLike,
        body_velocity: ArrayLike | None = None,
        load_velocity: ArrayLike | None = None,
        body_acceleration: ArrayLike | None = None,
        load_acceleration: ArrayLike | None = None,
        *,
        clip: bool = False,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions, velocities and accelerations from body and load motions.

        All Cartesian inputs are (x, z) in the WORLD frame (the ankle at the origin), shape
        (2,) or (N, 2), [m], [m/s], [m/s²]; velocities and accelerations default to zero.

        Args:
            body: Body centroid position.
            load: Load position.
            body_velocity: Body centroid velocity.
            load_velocity: Load velocity.
            body_acceleration: Body centroid acceleration.
            load_acceleration: Load acceleration.
            clip: Clip out-of-reach targets to the straight chain instead of raising (used
                inside the optimizer, whose joint-limit constraints reject them).

        Returns:
            ``(q, v, a)``: (ankle, knee, shoulder, elbow), each shape (4,) or (N, 4) [rad],
            [rad/s], [rad/s²].

        Raises:
            UnreachableTarget: (when ``clip`` is False) a body or load position out of reach.
        """
        single = np.ndim(body) == 1
        pb = np.atleast_2d(np.asarray(body, dtype=float))
        pl = np.atleast_2d(np.asarray(load, dtype=float))
        zeros = np.zeros_like(pb)

        def arr(x: ArrayLike | None) -> np.ndarray:
            return zeros if x is None else np.atleast_2d(np.asarray(x, dtype=float))

        vb, vl, ab, al = (
            arr(x) for x in (body_velocity, load_velocity, body_acceleration, load_acceleration)
        )
        if not clip:
            self._check_reach(pb, pl)
        leg, dleg, ddleg = _two_link_ik(self.shank, self.thigh, pb, vb, ab, -1.0, clip)
        # arms point along −z: −(p_load − p_body) = l3 u(φ3) + l4 u(φ4)
        arm, darm, ddarm = _two_link_ik(
            self.upper_arm, self.forearm, pb - pl, vb - vl, ab - al, 1.0, clip
        )

        def joints(legs: np.ndarray, arms: np.ndarray) -> np.ndarray:
            return np.stack(
                [
                    legs[:, 0],
                    legs[:, 1] - legs[:, 0],
                    arms[:, 0] - legs[:, 1],
                    arms[:, 1] - arms[:, 0],
                ],
                axis=1,
            )

        q, v, a = joints(leg, arm), joints(dleg, darm), joints(ddleg, ddarm)
        if single:
            return q[0], v[0], a[0]
        return q, v, a

    def _check_reach(self, pb: np.ndarray, pl: np.ndarray) -> None:
        require_finite("body", pb)
        require_finite("load", pl)
        rb = np.hypot(pb[:, 0], pb[:, 1])
        ra = np.hypot(*(pl - pb).T)
        legs = (abs(self.shank - self.thigh), self.leg_length)
        arms = (abs(self.upper_arm - self.forearm), self.arm_length)
        if np.any(rb >= legs[1]) or np.any(rb <= legs[0]):
            raise UnreachableTarget(
                "body",
                pb.tolist(),
                f"must be between {legs[0]:g} and {legs[1]:g} m from the ankle",
            )
        if np.any(ra >= arms[1]) or np.any(ra <= arms[0]):
            raise UnreachableTarget(
                "load",
                pl.tolist(),
                f"must be between {arms[0]:g} and {arms[1]:g} m from the body centroid",
            )


def _vertical_offset(placement: pin.SE3, where: str) -> float:
    t = np.asarray(placement.translation)
    if not (
        np.allclose(placement.rotation, np.eye(3)) and abs(t[0]) < 1e-12 and abs(t[1]) < 1e-12
    ):
        raise ConfigError("lifter placements must be pure offsets along z", where=where)
    return float(t[2])
