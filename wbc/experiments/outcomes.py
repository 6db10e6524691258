"""What ended a balancing run: a fall, a blow-up, or the joint-error stop.

Three separate outcomes (a run may have none, then it is *bounded*):

* **fell**: the robot fell, seen on the true model at the true state: the CoM or the base
  dropped below :data:`DROP_FRACTION` of its initial height (``"com_drop"``,
  ``"base_drop"``), a stance sole lifted by more than :data:`SOLE_LIFT_M` or tilted by more
  than :data:`SOLE_TILT_RAD` (``"contact_lost"``), or a body other than the feet came within
  :data:`GROUND_CLEARANCE_M` of the ground (``"body_on_ground"``).
* **diverged**: the simulation itself blew up (non-finite state, or a velocity beyond the
  simulator's ``max_velocity``: :class:`~wbc.exceptions.SimulationDiverged`).
* **joint-error stop**: ‖q_a − q_a^d‖ passed :data:`JOINT_ERROR_STOP_RAD`; the controller has
  lost its posture. The run goes on for :data:`FALL_WATCH_S` more to see whether the robot
  falls, then stops.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..model.robot import Robot

DROP_FRACTION = 0.7
"""Fall when the CoM or base height is below this fraction of its initial value [-]."""
SOLE_LIFT_M = 0.02
"""Contact lost when a stance sole's origin rises this much above its start [m]."""
SOLE_TILT_RAD = 0.35
"""Contact lost when a stance sole's normal tilts this much from its start [rad] (20°)."""
GROUND_CLEARANCE_M = 0.03
"""A non-foot body touches the ground when a frame of it is this close to the ground [m]."""
FOOT_RADIUS_M = 0.15
"""Joints within this distance of a contact frame at the start belong to the foot [m]."""
JOINT_ERROR_STOP_RAD = 1.0
"""The joint-error stop: ‖q_a − q_a^d‖ above this [rad]."""
FALL_WATCH_S = 1.0
"""After the joint-error stop fires, the run continues this long to see a fall [s]."""


class FallDetector:
    """Decides, from the true configuration, whether and how the robot fell.

    The ground height is the lowest declared sole's height at the start. "Foot" bodies (which
    may touch the ground) are the parent joints of every declared contact frame and their
    ancestors whose origin lies within :data:`FOOT_RADIUS_M` of that frame at the start.

    Args:
        robot: The true (simulated) robot.
        contacts: The stance contacts of the run (their soles must stay on the ground).
        q0: The initial configuration, shape (nq,).
    """

    def __init__(self, robot: Robot, contacts: Sequence[str], q0: np.ndarray) -> None:
        self.model = robot.model
        self.data = self.model.createData()
        model, data = self.model, self.data
        pin.framesForwardKinematics(model, data, q0)
        self.sole_ids = [robot.contact(c).frame_id for c in contacts]
        self.sole0 = [data.oMf[f].copy() for f in self.sole_ids]
        declared = [data.oMf[robot.contact(c).frame_id] for c in robot.contacts]
        #: Height of the ground [m]: the lowest declared sole at the start.
        self.ground_z = min(float(p.translation[2]) for p in declared)
        self.com_z0 = float(pin.centerOfMass(model, data, q0)[2])
        self.base_z0 = float(data.oMi[1].translation[2]) if robot.floating_base else np.inf
        foot: set[int] = {0}
        for c in robot.contacts:
            fid = robot.contact(c).frame_id
            parent = int(model.frames[fid].parentJoint)
            j = parent
            while j > 0:
                near = np.linalg.norm(data.oMi[j].translation - data.oMf[fid].translation)
                if j != parent and near > FOOT_RADIUS_M:
                    break
                foot.add(j)
                j = int(model.parents[j])
        #: Frames and joints of the non-foot bodies, whose origins must stay off the ground.
        self.watched_frames = [i for i, f in enumerate(model.frames) if f.parentJoint not in foot]
        self.watched_joints = [j for j in range(1, model.njoints) if j not in foot]
        # The distinct points those origins are: a joint's origin, and each frame's offset in
        # its parent joint's frame, once (most frames sit at their joint's origin). Checked as
        # z = t_z + R_z · p on the joint placements, so that a check costs one pass over the
        # joints instead of one over every frame.
        offsets: dict[int, list[np.ndarray]] = {j: [] for j in self.watched_joints}
        for i in self.watched_frames:
            frame = model.frames[i]
            p = np.asarray(frame.placement.translation, float)
            points = offsets.setdefault(int(frame.parentJoint), [])
            if np.any(p != 0.0) and not any(np.array_equal(p, o) for o in points):
                points.append(p)
        self._points = [
            (j, np.array(points).T if points else None) for j, points in offsets.items()
        ]

    def lowest_point(self, q: np.ndarray, kinematics: bool = True) -> float:
        """Height [m] (world frame) of the lowest origin of a non-foot joint or frame at q.

        Args:
            q: Configuration, shape (nq,).
            kinematics: False when ``self.data`` already holds the joint placements at q.
        """
        model, data = self.model, self.data
        if kinematics:
            pin.forwardKinematics(model, data, q)
        lowest = math.inf
        for j, points in self._points:
            placement = data.oMi[j]
            origin_z = float(placement.translation[2])
            lowest = min(lowest, origin_z)
            if points is not None:
                lowest = min(lowest, origin_z + float((placement.rotation[2] @ points).min()))
        return lowest

    def com_dropped(self, com_z: float) -> bool:
        """True when the CoM height [m] is below DROP_FRACTION of its initial value."""
        return com_z < DROP_FRACTION * self.com_z0

    def check(self, q: np.ndarray) -> str:
        """The first cause of a fall at configuration q, shape (nq,), or "" when standing."""
        causes = self.causes(q)
        return causes[0] if causes else ""

    def causes(self, q: np.ndarray) -> tuple[str, ...]:
        """Every cause of a fall at configuration q, shape (nq,), in this order.

        ``"com_drop"``, ``"base_drop"``, ``"contact_lost"``, ``"body_on_ground"``; empty
        when the robot stands.
        """
        model, data = self.model, self.data
        pin.forwardKinematics(model, data, q)
        found = []
        if self.com_dropped(float(pin.centerOfMass(model, data, q, False)[2])):
            found.append("com_drop")
        if data.oMi[1].translation[2] < DROP_FRACTION * self.base_z0:
            found.append("base_drop")
        for f, start in zip(self.sole_ids, self.sole0, strict=True):
            now = pin.updateFramePlacement(model, data, f)
            lift = now.translation[2] - start.translation[2]
            cos_tilt = float(now.rotation[:, 2] @ start.rotation[:, 2])
            if lift > SOLE_LIFT_M or cos_tilt < math.cos(SOLE_TILT_RAD):
                found.append("contact_lost")
                break
        if self.lowest_point(q, kinematics=False) < self.ground_z + GROUND_CLEARANCE_M:
            found.append("body_on_ground")
        return tuple(found)


class LimitMonitor:
    """The closest approach of the actuated joints to their URDF position and velocity limits.

    Joints without a finite range (lower ≥ upper, or infinite) or velocity limit are skipped.

    Args:
        robot: The true (simulated) robot.
    """

    def __init__(self, robot: Robot) -> None:
        model = robot.model
        iq, iv = np.asarray(robot.actuated_q), np.asarray(robot.actuated_v)
        lower, upper = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        ranged = np.isfinite(lower) & np.isfinite(upper) & (upper > lower)
        self._iq, self._lower, self._upper = iq[ranged], lower[ranged], upper[ranged]
        vmax = model.velocityLimit[iv]
        limited = np.isfinite(vmax) & (vmax > 0)
        self._iv, self._vmax = iv[limited], vmax[limited]
        # running extremes per joint (a tick costs three element-wise ufuncs, no reduction)
        self._q_low = np.full(self._iq.size, math.inf)
        self._q_high = np.full(self._iq.size, -math.inf)
        self._v_abs = np.zeros(self._iv.size)

    @property
    def position_margin_min(self) -> float:
        """Smallest distance to a position limit so far [rad].

        Negative: outside the range; inf before the first update or without ranged joints.
        """
        if not self._iq.size or not np.isfinite(self._q_low).all():
            return math.inf
        below = float((self._q_low - self._lower).min())
        return min(below, float((self._upper - self._q_high).min()))

    @property
    def velocity_ratio_max(self) -> float:
        """Largest |q̇_j| / q̇_max,j so far [-] (above 1: over the limit)."""
        return float((self._v_abs / self._vmax).max()) if self._iv.size else 0.0

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Account for the state (q, v), shapes (nq,), (nv,)."""
        qj = q[self._iq]
        np.minimum(self._q_low, qj, out=self._q_low)
        np.maximum(self._q_high, qj, out=self._q_high)
        np.maximum(self._v_abs, np.abs(v[self._iv]), out=self._v_abs)
