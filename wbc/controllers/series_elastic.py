"""Drive a robot with series-elastic joints by a controller of its rigid counterpart.

A series-elastic joint (:class:`wbc.elastic.SeriesElastic`) splits a joint into a motor joint
q_m, which turns a rotor body of inertia J_r, and a passive coaxial joint q_s (the spring
deflection, torque −k q_s − d q̇_s on the link side). The link side then sits at the angle
q_m + q_s of the rigid joint, exactly: the passive joint has the same axis and origin.

Treating q_s as an unactuated joint, as :class:`MomentumBalanceController` does for any passive
joint, leaves the controller only the wrenches that the springs' current torques allow: with
the springs at rest the feet carry no moment about the ankle axis, and on frictional feet
each centre of pressure is pinned under its ankle. This controller instead steers the springs:

* the rigid controller sees the link-side state: q_j = q_m + q_s and q̇_j = q̇_m + q̇_s on each
  series-elastic joint (the rotor is massless, so CoM, momentum and contact kinematics are
  the rigid robot's);
* its torque τ_j is the torque the spring must pass to the link, whose deflection settles at
  q_s = −τ_j / k: the motor is commanded τ_m = τ_j + D q̇_s. With the link held still the
  rotor mode is J_r q̈_s + d q̇_s + k q_s = −τ_m, so this gives
  J_r q̈_s + (d + D) q̇_s + k q_s = −τ_j, and D = 2 ζ √(k J_r) adds the damping ratio ζ.

As k grows the deflection τ_j / k vanishes and the closed loop tends to the rigid one.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, InvalidParameter, require_number
from ..model.robot import Robot
from .wrapper import ControllerWrapper

SUFFIX = "_elastic"
"""Name suffix of the passive joint of a :class:`wbc.elastic.SeriesElastic` joint."""


class SeriesElasticController(ControllerWrapper):
    """The rigid robot's controller, mapped onto a robot with series-elastic joints.

    Args:
        robot: The robot as simulated, whose elastic joints are all series-elastic
            (``<joint>_elastic`` after an actuated ``<joint>``, same axis and origin).
        controller: A controller of the rigid robot (same joint names without the passive
            joints), with ``compute(t, q, v) -> τ`` over its actuated joints, ``robot``,
            ``status`` and ``q_desired``; e.g. :func:`wbc.momentum_balance` on
            ``wbc.load_robot(name)``.
        damping_ratio: ζ of the motor-side damping D = 2 ζ √(k J_r) of each rotor mode.

    Raises:
        ConfigError: The robots do not correspond, or an elastic joint is not series-elastic.
        InvalidParameter: ``damping_ratio`` not finite or negative.
    """

    def __init__(self, robot: Robot, controller: Any, damping_ratio: float = 0.7) -> None:
        if not (math.isfinite(damping_ratio) and damping_ratio >= 0):
            raise InvalidParameter("damping_ratio", damping_ratio, "must be finite and >= 0")
        rigid: Robot = controller.robot
        if rigid.elastic_joints:
            raise ConfigError("the controller's robot must be the rigid one (no elastic joint)")
        if not robot.elastic_joints:
            raise ConfigError("the robot has no series-elastic joint: use the controller itself")
        self.robot, self.rigid, self.controller = robot, rigid, controller
        self.damping_ratio = float(damping_ratio)
        me, mr = robot.model, rigid.model
        if me.joints[1].nv != mr.joints[1].nv or (me.nq - mr.nq, me.nv - mr.nv) != (
            len(robot.elastic_joints),
            len(robot.elastic_joints),
        ):
            raise ConfigError(
                f"{robot.name!r} is not {rigid.name!r} plus its series-elastic joints"
            )
        # rigid coordinate i <- elastic coordinate iq[i] (+ the deflection on SEA joints)
        nb_q, nb_v = mr.joints[1].nq, mr.joints[1].nv
        self._iq = np.zeros(mr.nq, dtype=int)
        self._iv = np.zeros(mr.nv, dtype=int)
        self._iq[:nb_q], self._iv[:nb_v] = np.arange(nb_q), np.arange(nb_v)
        for jid in range(2, mr.njoints):
            name = mr.names[jid]
            if not me.existJointName(name):
                raise ConfigError(f"joint {name!r} of {rigid.name!r} is not in {robot.name!r}")
            je = me.getJointId(name)
            jr = mr.joints[jid]
            if jr.nq != 1 or jr.nv != 1:
                raise ConfigError(f"joint {name!r}: only 1-DoF joints are supported")
            self._iq[jr.idx_q], self._iv[jr.idx_v] = me.joints[je].idx_q, me.joints[je].idx_v
        pairs_q, pairs_v, motors, springs, gains = [], [], [], [], []
        for e in robot.elastic_joints:
            motor = e.name[: -len(SUFFIX)] if e.name.endswith(SUFFIX) else ""
            if not motor or not mr.existJointName(motor) or motor not in robot.actuated_joints:
                raise ConfigError(
                    f"elastic joint {e.name!r} is not series-elastic (no actuated joint "
                    f"{motor or e.name!r} before it): this controller handles SeriesElastic only"
                )
            jm = me.getJointId(motor)
            if me.parents[e.joint_id] != jm or not me.jointPlacements[e.joint_id].isIdentity():
                raise ConfigError(f"{e.name!r} must follow {motor!r} at the same origin")
            if e.rest != 0.0:
                raise ConfigError(f"{e.name!r}: a series-elastic spring rests at 0")
            rotor = me.inertias[jm]
            if rotor.mass != 0.0:
                raise ConfigError(f"{motor!r}: the rotor body must be massless")
            j_rotor = float(np.trace(rotor.inertia)) / 3.0  # isotropic by construction
            r = mr.getJointId(motor)
            pairs_q.append((mr.joints[r].idx_q, e.idx_q))
            pairs_v.append((mr.joints[r].idx_v, e.idx_v))
            motors.append(robot.actuated_joints.index(motor))
            springs.append(e.idx_v)
            gains.append(2.0 * self.damping_ratio * math.sqrt(e.stiffness * j_rotor))
        if sorted(robot.actuated_joints) != sorted(rigid.actuated_joints):
            raise ConfigError("the two robots must have the same actuated joints")
        self._pairs_q = np.array(pairs_q, dtype=int)
        self._pairs_v = np.array(pairs_v, dtype=int)
        self._motors = np.array(motors, dtype=int)
        self._springs = np.array(springs, dtype=int)
        #: D of each series-elastic joint [N·m·s/rad], in robot.elastic_joints order.
        self.motor_damping = np.array(gains)
        self._perm = np.array([rigid.actuated_joints.index(n) for n in robot.actuated_joints])
        q_d = pin.neutral(me)
        q_d[self._iq] = controller.q_desired
        #: Desired configuration of ``robot`` (springs at rest), shape (robot.nq,).
        self.q_desired = q_d

    def rigid_state(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The rigid robot's (q, ν) of the link side, shapes (rigid nq,), (rigid nv,)."""
        return self._link_side(*self.robot.check_state(q, v))

    def _link_side(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        q_r, v_r = q[self._iq], v[self._iv]
        q_r[self._pairs_q[:, 0]] += q[self._pairs_q[:, 1]]
        v_r[self._pairs_v[:, 0]] += v[self._pairs_v[:, 1]]
        return q_r, v_r

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Motor torques of ``robot``'s actuated joints at time t, shape (na,) [N·m].

        Args:
            t: Time [s].
            q: Configuration of ``robot``, shape (nq,).
            v: Velocity of ``robot``, shape (nv,).

        Raises:
            InvalidParameter: t is not a finite number.
            InvalidState: q or v of the wrong size or non-finite.
        """
        t = require_number("t", t)
        q, v = self.robot.check_state(q, v)
        tau_rigid = self.controller.compute(t, *self._link_side(q, v))
        tau = tau_rigid[self._perm]
        tau[self._motors] += self.motor_damping * v[self._springs]
        return tau

    def __repr__(self) -> str:
        return (
            f"SeriesElasticController(robot={self.robot.name!r}, "
            f"springs={[e.name for e in self.robot.elastic_joints]}, "
            f"damping_ratio={self.damping_ratio:g}, controller={self.controller!r})"
        )
