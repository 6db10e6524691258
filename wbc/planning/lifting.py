"""Dynamic lifting: a planar lifter robot, its inverse kinematics and a heating-optimal lift.

After T. Ueno, N. Sunaga, K. Brown, H. Asada, "Mechanism and Control of a Dynamic Lifting
Robot" (ISARC 1996): a robot made of light links with its heavy body (motors included) in the
middle of the chain lifts a load. The legs carry the body, the arms carry the load; timing the
body's motion against the load's lowers the heating of the weakest motors compared with a plain
simultaneous lift. For the default task the optimizer drives the body up hard at the start,
with the arms stretched to the elbow stop (so the elbow carries little torque while the legs
give the load its speed), reaches the knee stop early (straight legs hold the weight with little
knee torque) and then lets the arms finish the lift: both the knee's and the elbow's ∫τ² fall
by 40–60 % (run ``examples/lifter_dynamic_lift.py``).

**The robot** (:func:`lifter_urdf`, shipped as ``urdf/dynamic_lifter.urdf``): planar in the
x–z plane, every joint about +y, gravity −z, fixed to the ground at the ankle (the origin)::

    foot ─ankle→ shank (0.40 m, 2 kg) ─knee→ thigh (0.40 m, 2 kg) ═fixed═ body (30 kg)
         ─shoulder→ upper arm (0.30 m, 2 kg) ─elbow→ forearm (0.30 m, 2 kg) ═fixed═ load (20 kg)

38 kg without the load, 1.40 m tall (the body's box reaches 0.6 m above the hip). The body is a
lumped mass (inertia of a 0.1 m-radius sphere) rigidly fixed to the top of the thigh; the
shoulder joint sits at the body's centroid. The links are uniform rods pointing along +z (legs)
or −z (arms) of their joint frame, so at ``q = 0`` the robot stands straight with the arms
hanging. The load is a lumped mass (0.05 m-radius sphere inertia) at the hand.

**The 4 actuated DoF** are ankle, knee, shoulder, elbow. Two geometric conditions close the
inverse kinematics, so that the body centroid height ``Y`` and the load height ``y`` determine
the joint angles:

* the body centroid stays on the vertical of the ankle (``X = 0``: the legs only push up);
* the load stays on a vertical at a fixed horizontal offset ``d`` from it
  (``x = d``, :attr:`LiftTask.load_offset_x`, default 0: the paper's model, legs and arms on one
  vertical line; in 3-D the load passes between the knees).

Branches: knee in front of the ankle–body line (``q_knee < 0``), elbow in front of the
shoulder–load line (``q_elbow > 0``). Joint angles are measured from the vertical: a link whose
joint-frame direction is ±z points along ``±(sin φ, cos φ)`` in (x, z), ``φ`` the sum of the
angles from the ankle up to it.

**The lift** (:class:`LiftTask`): ``Y`` and ``y`` each go from rest to rest in time ``T``,
each as a piecewise-constant-acceleration profile (:mod:`wbc.planning.trajectories`) on shared
switching times. The motor torques are τ(t) = RNEA(q, q̇, q̈) along the inverse kinematics. The
performance index is the heating of the weakest motor

    PI = max_j w_j ∫₀ᵀ τ_j² dt     [N²·m²·s],

with ``w_j = (τ_max,ref / τ_max,j)²`` by default (the torque-limit ratio squared: the arm motors,
half as strong, count four times). :func:`optimize_lift` minimizes PI with SLSQP in epigraph form
(``min s`` s.t. ``w_j ∫τ_j² ≤ s``) subject to the joint limits, the torque limits, the load
staying above the floor and below the body centroid; the final positions and the end at rest
are met exactly by eliminating two accelerations per profile. It starts from, and compares
with, the *comparison* lift (:func:`comparison_trajectory`): body and load both bang-bang
(``+4Δ/T²`` on the first half, ``−4Δ/T²`` on the second), simultaneously over ``[0, T]``.
"""

from __future__ import annotations

import functools
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import (
    ConfigError,
    InvalidGain,
    InvalidParameter,
    require_finite,
    require_positive,
)
from ..model.loading import build_robot
from ..model.robot import Robot
from .trajectories import (
    PiecewiseConstantAcceleration,
    bang_bang_profile,
    check_breakpoints,
    rest_to_rest_profile,
)

URDF_FILENAME = "dynamic_lifter.urdf"
"""Name of the shipped URDF in ``urdf/`` (the default output of :func:`lifter_urdf`)."""

LIFTER_JOINTS = ("ankle", "knee", "shoulder", "elbow")
"""The actuated joints, in model order."""

BODY_FRAME = "body"
"""Frame at the body centroid (origin of the body link)."""

LOAD_FRAME = "load"
"""Frame at the load's centre of mass (origin of the load link)."""

_ANKLE_SHOULDER = [0, 2]  # joints whose limits are sampled (knee and elbow: reach bounds)


class UnreachableTarget(InvalidParameter):
    """A body or load position outside the lifter's workspace or its joint limits."""


# --------------------------------------------------------------------------- the robot
@dataclass(frozen=True)
class LifterDimensions:
    """Lengths [m], masses [kg], joint limits [rad] and torque limits [N·m] of the lifter.

    Joint limits are ``(lower, upper)``; the knee stops 0.1 rad before straight and the elbow
    0.2 rad before straight, which keeps the inverse kinematics away from its singularities.
    """

    shank_length: float = 0.40
    thigh_length: float = 0.40
    upper_arm_length: float = 0.30
    forearm_length: float = 0.30
    shank_mass: float = 2.0
    thigh_mass: float = 2.0
    body_mass: float = 30.0
    upper_arm_mass: float = 2.0
    forearm_mass: float = 2.0
    body_radius: float = 0.10
    body_top: float = 0.60
    load_radius: float = 0.05
    ankle_limits: tuple[float, float] = (-0.5, 1.5)
    knee_limits: tuple[float, float] = (-2.6, -0.1)
    shoulder_limits: tuple[float, float] = (-1.5, 2.5)
    elbow_limits: tuple[float, float] = (0.2, 2.9)
    leg_torque_limit: float = 400.0
    arm_torque_limit: float = 200.0
    velocity_limit: float = 10.0


def _rod_inertia(mass: float, length: float, along_z: float) -> str:
    i_xx = mass * length**2 / 12.0
    i_zz = 1e-4 * mass
    return (
        f'      <origin xyz="0 0 {_num(along_z * length / 2)}" rpy="0 0 0"/>\n'
        f'      <mass value="{_num(mass)}"/>\n'
        f'      <inertia ixx="{_num(i_xx)}" ixy="0" ixz="0" iyy="{_num(i_xx)}" iyz="0" '
        f'izz="{_num(i_zz)}"/>\n'
    )


def _sphere_inertia(mass: float, radius: float) -> str:
    i = 0.4 * mass * radius**2
    return (
        '      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <mass value="{_num(mass)}"/>\n'
        f'      <inertia ixx="{_num(i)}" ixy="0" ixz="0" iyy="{_num(i)}" iyz="0" '
        f'izz="{_num(i)}"/>\n'
    )


def _num(x: float) -> str:
    return f"{x:.10g}"


def lifter_urdf(load_mass: float = 20.0, dimensions: LifterDimensions | None = None) -> str:
    """URDF text of the planar dynamic lifter holding a load of ``load_mass``.

    See the module docstring for the structure. ``lifter_urdf()`` is the shipped
    ``urdf/dynamic_lifter.urdf``.

    Args:
        load_mass: Mass of the load held at the hand [kg].
        dimensions: Lengths, masses and limits; :class:`LifterDimensions` defaults when None.

    Raises:
        InvalidParameter: ``load_mass`` not finite and > 0, or a non-positive length or mass.
    """
    load_mass = require_positive("load_mass", load_mass)
    d = dimensions or LifterDimensions()
    for name in (
        "shank_length",
        "thigh_length",
        "upper_arm_length",
        "forearm_length",
        "shank_mass",
        "thigh_mass",
        "body_mass",
        "upper_arm_mass",
        "forearm_mass",
        "body_radius",
        "load_radius",
    ):
        require_positive(name, getattr(d, name))
    total = d.shank_mass + d.thigh_mass + d.body_mass + d.upper_arm_mass + d.forearm_mass
    height = d.shank_length + d.thigh_length + d.body_top

    def rod_link(name: str, mass: float, length: float, sign: float, width: float) -> str:
        return (
            f'  <link name="{name}">\n'
            "    <inertial>\n"
            f"{_rod_inertia(mass, length, sign)}"
            "    </inertial>\n"
            "    <visual>\n"
            f'      <origin xyz="0 0 {_num(sign * length / 2)}" rpy="0 0 0"/>\n'
            f'      <geometry><box size="{_num(width)} {_num(width)} {_num(length)}"/>'
            "</geometry>\n"
            "    </visual>\n"
            "  </link>\n"
        )

    def revolute(
        name: str, parent: str, child: str, z: float, limits: Sequence[float], effort: float
    ) -> str:
        return (
            f'  <joint name="{name}" type="revolute">\n'
            f'    <parent link="{parent}"/>\n'
            f'    <child link="{child}"/>\n'
            f'    <origin xyz="0 0 {_num(z)}" rpy="0 0 0"/>\n'
            '    <axis xyz="0 1 0"/>\n'
            f'    <limit lower="{_num(limits[0])}" upper="{_num(limits[1])}" '
            f'effort="{_num(effort)}" velocity="{_num(d.velocity_limit)}"/>\n'
            "  </joint>\n"
        )

    body_box_z = 0.5 * (d.body_top - d.body_radius)
    body_box_h = d.body_top + d.body_radius
    return (
        '<?xml version="1.0"?>\n'
        "<!-- Planar dynamic lifting robot (after Ueno, Sunaga, Brown, Asada, ISARC 1996).\n"
        "     Generated by wbc.planning.lifting.lifter_urdf(); do not edit by hand.\n"
        "     Planar in x-z, all joints about +y, fixed to the ground at the ankle (origin).\n"
        f"     shank {_num(d.shank_length)} m {_num(d.shank_mass)} kg, "
        f"thigh {_num(d.thigh_length)} m {_num(d.thigh_mass)} kg,\n"
        f"     body {_num(d.body_mass)} kg (motors included, lumped at the top of the thigh,\n"
        "     where the shoulder joint is), "
        f"upper arm {_num(d.upper_arm_length)} m {_num(d.upper_arm_mass)} kg, "
        f"forearm {_num(d.forearm_length)} m {_num(d.forearm_mass)} kg,\n"
        f"     load {_num(load_mass)} kg lumped at the hand. Robot mass {_num(total)} kg, "
        f"height {_num(height)} m.\n"
        "     Legs along +z, arms along -z of their joint frames: q = 0 is standing straight\n"
        "     with the arms hanging. -->\n"
        '<robot name="dynamic_lifter">\n'
        '  <link name="foot">\n'
        "    <visual>\n"
        '      <origin xyz="0.05 0 -0.01" rpy="0 0 0"/>\n'
        '      <geometry><box size="0.30 0.20 0.02"/></geometry>\n'
        "    </visual>\n"
        "  </link>\n"
        + revolute("ankle", "foot", "shank", 0.0, d.ankle_limits, d.leg_torque_limit)
        + rod_link("shank", d.shank_mass, d.shank_length, 1.0, 0.06)
        + revolute("knee", "shank", "thigh", d.shank_length, d.knee_limits, d.leg_torque_limit)
        + rod_link("thigh", d.thigh_mass, d.thigh_length, 1.0, 0.07)
        + '  <joint name="hip" type="fixed">\n'
        '    <parent link="thigh"/>\n'
        '    <child link="body"/>\n'
        f'    <origin xyz="0 0 {_num(d.thigh_length)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
        '  <link name="body">\n'
        "    <inertial>\n"
        f"{_sphere_inertia(d.body_mass, d.body_radius)}"
        "    </inertial>\n"
        "    <visual>\n"
        f'      <origin xyz="0 0 {_num(body_box_z)}" rpy="0 0 0"/>\n'
        f'      <geometry><box size="0.20 0.30 {_num(body_box_h)}"/></geometry>\n'
        "    </visual>\n"
        "  </link>\n"
        + revolute("shoulder", "body", "upper_arm", 0.0, d.shoulder_limits, d.arm_torque_limit)
        + rod_link("upper_arm", d.upper_arm_mass, d.upper_arm_length, -1.0, 0.05)
        + revolute(
            "elbow",
            "upper_arm",
            "forearm",
            -d.upper_arm_length,
            d.elbow_limits,
            d.arm_torque_limit,
        )
        + rod_link("forearm", d.forearm_mass, d.forearm_length, -1.0, 0.04)
        + '  <joint name="hand" type="fixed">\n'
        '    <parent link="forearm"/>\n'
        '    <child link="load"/>\n'
        f'    <origin xyz="0 0 {_num(-d.forearm_length)}" rpy="0 0 0"/>\n'
        "  </joint>\n"
        '  <link name="load">\n'
        "    <inertial>\n"
        f"{_sphere_inertia(load_mass, d.load_radius)}"
        "    </inertial>\n"
        "    <visual>\n"
        '      <origin xyz="0 0 0" rpy="0 0 0"/>\n'
        f'      <geometry><sphere radius="{_num(d.load_radius)}"/></geometry>\n'
        "    </visual>\n"
        "  </link>\n"
        "</robot>\n"
    )


def load_lifter(
    load_mass: float = 20.0, dimensions: LifterDimensions | None = None, *, geometry: bool = False
) -> Robot:
    """The dynamic lifter as a fixed-base :class:`~wbc.model.robot.Robot`.

    Args:
        load_mass: Mass of the load at the hand [kg].
        dimensions: Lengths, masses and limits; defaults when None.
        geometry: Build the visual and collision models (boxes and a sphere, no meshes).

    Returns:
        The robot, actuated joints :data:`LIFTER_JOINTS`, ``q0`` the crouched start posture of
        the default :class:`LiftTask` (``q = 0``, standing straight, is outside the knee and
        elbow limits).

    Raises:
        InvalidParameter: ``load_mass`` not finite and > 0.
    """
    d = dimensions or LifterDimensions()
    urdf = lifter_urdf(load_mass, d)
    task = LiftTask()
    q0, _, _ = LifterKinematics.from_dimensions(d).inverse_kinematics(
        task.body_point(task.body_start)[0], task.load_point(task.load_start)[0]
    )
    return build_robot(
        urdf, name="dynamic_lifter", floating_base=False, q_reference=q0, geometry=geometry
    )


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


# --------------------------------------------------------------------------- the lift
@dataclass(frozen=True)
class LiftTask:
    """Where the body centroid and the load start and end, and how long the lift takes.

    Heights are WORLD z of the body centroid (``Y``) and of the load (``y``); the body stays at
    x = 0 (above the ankle), the load at x = ``load_offset_x``.

    Attributes:
        body_start: ``Y(0)`` [m].
        body_end: ``Y(T)`` [m].
        load_start: ``y(0)`` [m].
        load_end: ``y(T)`` [m].
        duration: ``T`` [s].
        load_offset_x: Horizontal position of the load [m].
    """

    body_start: float = 0.55
    body_end: float = 0.78
    load_start: float = 0.10
    load_end: float = 0.60
    duration: float = 1.5
    load_offset_x: float = 0.0

    def __post_init__(self) -> None:
        for name in ("body_start", "body_end", "load_start", "load_end", "load_offset_x"):
            require_finite(name, getattr(self, name))
        require_positive("duration", self.duration)

    def body_point(self, height: ArrayLike) -> np.ndarray:
        """Body centroid (x, z) for heights ``Y``, shape (N, 2) [m]."""
        h = np.atleast_1d(np.asarray(height, dtype=float))
        return np.stack([np.zeros_like(h), h], axis=1)

    def load_point(self, height: ArrayLike) -> np.ndarray:
        """Load (x, z) for heights ``y``, shape (N, 2) [m]."""
        h = np.atleast_1d(np.asarray(height, dtype=float))
        return np.stack([np.full_like(h, self.load_offset_x), h], axis=1)


@dataclass(frozen=True, eq=False)
class LiftTrajectory:
    """Body and load height profiles plus the inverse kinematics that turns them into joints.

    Attributes:
        task: The lift task (offsets, duration).
        body: ``Y(t)``.
        load: ``y(t)``.
        kinematics: The lifter's inverse kinematics.
    """

    task: LiftTask
    body: PiecewiseConstantAcceleration
    load: PiecewiseConstantAcceleration
    kinematics: LifterKinematics

    @property
    def duration(self) -> float:
        """``T`` [s]."""
        return self.task.duration

    def breakpoints(self) -> np.ndarray:
        """Union of the switching times of both profiles, shape (k,) [s]."""
        return np.unique(np.concatenate([self.body.breakpoints, self.load.breakpoints]))

    def heights(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(Y(t), y(t))`` [m]."""
        return self.body.evaluate(t)[0], self.load.evaluate(t)[0]

    def joint_motion(
        self, t: ArrayLike, *, clip: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions, velocities, accelerations at times ``t``.

        Args:
            t: Scalar or shape (N,) [s].
            clip: See :meth:`LifterKinematics.inverse_kinematics`.

        Returns:
            ``(q, v, a)`` each shape (4,) for a scalar ``t`` or (N, 4) [rad], [rad/s], [rad/s²].
        """
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        yb, vb, ab = self.body.evaluate(tt)
        yl, vl, al = self.load.evaluate(tt)
        task, z = self.task, np.zeros_like(tt)
        q, v, a = self.kinematics.inverse_kinematics(
            task.body_point(yb),
            task.load_point(yl),
            np.stack([z, vb], axis=1),
            np.stack([z, vl], axis=1),
            np.stack([z, ab], axis=1),
            np.stack([z, al], axis=1),
            clip=clip,
        )
        if scalar:
            return q[0], v[0], a[0]
        return q, v, a


def comparison_trajectory(robot: Robot, task: LiftTask) -> LiftTrajectory:
    """The comparison lift: body and load each bang-bang over ``[0, T]``, simultaneously.

    ``Y`` accelerates at ``4 (Y_end − Y_start)/T²`` for ``T/2`` then decelerates at the
    opposite rate; the same for ``y``. This is the rest-to-rest motion with one constant
    acceleration magnitude each for the body and the load.

    Raises:
        UnreachableTarget: The start or end posture is out of reach or outside joint limits.
    """
    kin = LifterKinematics.from_robot(robot)
    check_task(kin, task)
    return LiftTrajectory(
        task,
        bang_bang_profile(task.body_start, task.body_end, task.duration),
        bang_bang_profile(task.load_start, task.load_end, task.duration),
        kin,
    )


def check_task(kinematics: LifterKinematics, task: LiftTask) -> None:
    """Check that the start and end postures are reachable and within the joint limits.

    Raises:
        UnreachableTarget: With the offending posture named.
    """
    for label, yb, yl in (
        ("start", task.body_start, task.load_start),
        ("end", task.body_end, task.load_end),
    ):
        pb, pl = task.body_point(yb), task.load_point(yl)
        try:
            q, _, _ = kinematics.inverse_kinematics(pb, pl)
        except UnreachableTarget as err:
            raise UnreachableTarget(f"{label} ({err.name})", (yb, yl), err.reason) from None
        bad = (q[0] < kinematics.lower) | (q[0] > kinematics.upper)
        if np.any(bad):
            names = [n for n, b in zip(LIFTER_JOINTS, bad, strict=True) if b]
            raise UnreachableTarget(
                f"{label} posture",
                (yb, yl),
                f"needs {names} outside the joint limits (q = {np.round(q[0], 3).tolist()} rad)",
            )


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


# --------------------------------------------------------------------------- optimization
@dataclass(frozen=True, eq=False)
class LiftOptimization:
    """Result of :func:`optimize_lift`.

    Attributes:
        comparison: The comparison lift (also the initial guess).
        optimized: The optimized lift.
        comparison_evaluation: Its motor heating.
        optimized_evaluation: The optimized motor heating.
        success: SLSQP's success flag.
        message: SLSQP's message.
        iterations: SLSQP iterations.
        evaluations: Trajectory evaluations (each an RNEA sweep), finite differences included.
        runtime: Wall-clock time of the optimization [s].
        max_constraint_violation: Largest violation of the sampled inequality constraints at
            the solution, in their own units ([rad], [N·m], [m]); ≤ 0 means all satisfied.
    """

    comparison: LiftTrajectory
    optimized: LiftTrajectory
    comparison_evaluation: LiftEvaluation
    optimized_evaluation: LiftEvaluation
    success: bool
    message: str
    iterations: int
    evaluations: int
    runtime: float
    max_constraint_violation: float

    @property
    def reduction(self) -> float:
        """``1 − PI_optimized / PI_comparison`` [-]."""
        return 1.0 - self.optimized_evaluation.pi / self.comparison_evaluation.pi


@dataclass
class _LiftProblem:
    """The decision-vector layout and the cached evaluation used by SLSQP.

    ``x = [A_1..A_{n−2} / g, a_1..a_{n−2} / g, d_1..d_n, s / PI_0]``: free body and load
    accelerations, segment weights ``d_i`` (durations ``Δ_i = T d_i / Σ_k d_k``, held at
    ``Σ d = 1`` by an equality constraint, so that every iterate, even one that violates the
    constraints slightly, is a valid increasing time sequence), and the epigraph variable.
    """

    robot: Robot
    task: LiftTask
    kinematics: LifterKinematics
    segments: int
    weights: np.ndarray
    nodes: int
    pi_scale: float = 1.0
    evaluations: int = 0
    _data: Any = None
    _cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    _reach: tuple[tuple[float, float], tuple[float, float]] = field(init=False)

    ACC_SCALE = 9.81

    def __post_init__(self) -> None:
        d = self.task.load_offset_x
        legs = self.kinematics.leg_reach_limits()
        r_lo, r_hi = self.kinematics.arm_reach_limits()
        arms = (float(np.sqrt(max(r_lo**2 - d**2, 0.0))), float(np.sqrt(max(r_hi**2 - d**2, 0.0))))
        self._reach = (legs, arms)

    @property
    def n_free(self) -> int:
        return self.segments - 2

    @property
    def size(self) -> int:
        return 2 * self.n_free + self.segments + 1

    @property
    def duration_slice(self) -> slice:
        return slice(2 * self.n_free, 2 * self.n_free + self.segments)

    def trajectory(self, x: np.ndarray) -> LiftTrajectory:
        k = self.n_free
        T = self.task.duration
        d = x[self.duration_slice]
        bp = np.concatenate([[0.0], np.cumsum(d)]) * (T / d.sum())
        bp[-1] = T
        body = rest_to_rest_profile(
            bp, x[:k] * self.ACC_SCALE, self.task.body_start, self.task.body_end
        )
        load = rest_to_rest_profile(
            bp, x[k : 2 * k] * self.ACC_SCALE, self.task.load_start, self.task.load_end
        )
        return LiftTrajectory(self.task, body, load, self.kinematics)

    def encode(self, trajectory: LiftTrajectory, s: float) -> np.ndarray:
        k = self.n_free
        bp = trajectory.body.breakpoints
        return np.concatenate(
            [
                trajectory.body.accelerations[:k] / self.ACC_SCALE,
                trajectory.load.accelerations[:k] / self.ACC_SCALE,
                np.diff(bp) / self.task.duration,
                [s / self.pi_scale],
            ]
        )

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(w_j ∫τ_j² / PI_0, sampled inequality constraints g ≥ 0)`` at ``x``."""
        key = x.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        self.evaluations += 1
        if self._data is None:
            self._data = self.robot.model.createData()
        traj = self.trajectory(x)
        bp = traj.body.breakpoints
        t, wt = _gauss_nodes(bp, self.nodes)
        # Y and Y − y are quadratic on each segment: their extremes (which bound the knee and
        # elbow angles, monotonic in them) are at breakpoints or stationary points.
        relative = PiecewiseConstantAcceleration(
            bp,
            traj.body.accelerations - traj.load.accelerations,
            self.task.body_start - self.task.load_start,
        )
        tc = np.concatenate([t, bp, traj.body.stationary_times(), relative.stationary_times()])
        q, v, a = traj.joint_motion(tc, clip=True)
        tau = compute_joint_torques(self.robot, q, v, a, self._data)
        m = t.size
        heat = self.weights * (wt @ tau[:m] ** 2) / self.pi_scale
        kin = self.kinematics
        limit = np.asarray(self.robot.torque_limits)
        yb, yl = traj.heights(tc)
        # Knee and elbow limits as the equivalent reach bounds (informative even out of reach)
        legs, arms = self._reach
        g = np.concatenate(
            [
                (q[:, _ANKLE_SHOULDER] - kin.lower[_ANKLE_SHOULDER]).ravel(),
                (kin.upper[_ANKLE_SHOULDER] - q[:, _ANKLE_SHOULDER]).ravel(),
                yb - legs[0],
                legs[1] - yb,
                (yb - yl) - arms[0],  # the load stays below the body centroid
                arms[1] - (yb - yl),
                ((limit - np.abs(tau[:m])) / limit).ravel(),
                yl,  # the load stays above the floor
            ]
        )
        out = (heat, g)
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = out
        return out

    def jacobian(self, x: np.ndarray, step: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
        """Forward-difference Jacobians of :meth:`evaluate` w.r.t. x (s excluded)."""
        h0, g0 = self.evaluate(x)
        jh = np.zeros((h0.size, x.size))
        jg = np.zeros((g0.size, x.size))
        for i in range(x.size - 1):
            xp = x.copy()
            xp[i] += step
            h, g = self.evaluate(xp)
            jh[:, i] = (h - h0) / step
            jg[:, i] = (g - g0) / step
        return jh, jg


def optimize_lift(
    robot: Robot,
    task: LiftTask,
    *,
    segments: int = 4,
    weights: ArrayLike | None = None,
    initial_breakpoints: ArrayLike | None = None,
    nodes_per_segment: int = 8,
    max_iterations: int = 200,
    tolerance: float = 1e-6,
    min_segment: float | None = None,
    max_acceleration: float = 40.0,
    callback: Callable[[LiftTrajectory], None] | None = None,
) -> LiftOptimization:
    """Minimize the heating of the weakest motor over piecewise-constant-acceleration lifts.

    Solves, with SLSQP (gradients by forward differences of one RNEA sweep per variable)::

        min s   over  A_1..A_{n−2}, a_1..a_{n−2}, d_1..d_n, s
        s.t.   w_j ∫₀ᵀ τ_j² dt ≤ s                 (epigraph of PI = max_j w_j ∫τ_j²)
               q_min ≤ q(t_k) ≤ q_max              ankle, shoulder at the samples t_k
               R_leg,min ≤ Y(t) ≤ R_leg,max        knee limits, exactly (see below)
               R_arm,min ≤ Y(t) − y(t) ≤ R_arm,max elbow limits, exactly; load below the body
               |τ_j(t_k)| ≤ τ_max,j,  y(t_k) ≥ 0   torque limits, load above the floor
               Σ d_i = 1,  d_i ≥ min_segment / T,  |A_i|, |a_i| ≤ max_acceleration

    with segment durations ``Δ_i = T d_i / Σ d``. The last two accelerations of each profile
    are eliminated so that both end at rest on target
    (:func:`~wbc.planning.trajectories.rest_to_rest_profile`): the final positions and
    velocities hold to rounding for every iterate. The knee angle is a monotonic function of
    the body's distance from the ankle (``= Y``) and the elbow angle of the load's distance
    from the body (``√(d² + (Y − y)²)``), so their limits are bounds on ``Y`` and ``Y − y``;
    these are quadratic on each segment and are checked at the breakpoints and at their
    stationary points, which makes the bounds hold for all ``t``, not only at samples. The
    samples ``t_k`` are the Gauss–Legendre nodes of each segment plus those points.

    The integrals use ``nodes_per_segment`` Gauss–Legendre nodes per segment, which keeps
    them smooth in the switching times (a fixed time grid would not: the torque jumps at a
    switch). The initial guess is the comparison lift written on ``segments`` segments
    (equal durations, or ``initial_breakpoints``, which must contain ``T/2``).

    Args:
        robot: The lifter (:func:`load_lifter`).
        task: Start, end and duration.
        segments: Number of segments ``n`` (≥ 2) shared by both profiles.
        weights: ``w_j``, shape (na,); :func:`default_weights` when None.
        initial_breakpoints: ``(0, t_1, …, T)``, shape (n + 1,) [s], for the initial guess.
        nodes_per_segment: Gauss–Legendre nodes per segment (quadrature and constraint
            samples).
        max_iterations: SLSQP iteration limit.
        tolerance: SLSQP ``ftol`` on the normalized objective.
        min_segment: Shortest segment [s] (at ``Σ d = 1``); ``T/50`` when None.
        max_acceleration: Bound on every free acceleration [m/s²].
        callback: Called with the current lift after each iteration (an SLSQP iterate may
            violate the constraints, even be out of reach).

    Returns:
        The comparison and optimized lifts with their motor heating.

    Raises:
        UnreachableTarget: Start or end posture out of reach or outside joint limits.
        InvalidParameter: ``segments`` < 2 or odd without ``initial_breakpoints``,
            breakpoints not increasing / not spanning ``[0, T]`` / missing ``T/2``, bad
            weights, or the comparison lift itself violates the joint or torque limits.
    """
    from scipy.optimize import minimize  # scipy is a runtime dependency of wbc.planning

    kin = LifterKinematics.from_robot(robot)
    check_task(kin, task)
    w = _check_weights(robot, weights)
    n = int(segments)
    if n != segments or n < 2:
        raise InvalidParameter("segments", segments, "must be an integer >= 2")
    T = task.duration
    if initial_breakpoints is None:
        if n % 2:
            raise InvalidParameter(
                "segments",
                segments,
                "must be even (T/2 must be a switching time) unless initial_breakpoints is given",
            )
        bp0 = np.linspace(0.0, T, n + 1)
    else:
        bp0 = check_breakpoints("initial_breakpoints", initial_breakpoints)
        if bp0.size != n + 1 or not np.isclose(bp0[-1], T):
            raise InvalidParameter(
                "initial_breakpoints",
                initial_breakpoints,
                f"needs {n + 1} times from 0 to T={T:g}",
            )
        if not np.any(np.isclose(bp0, 0.5 * T)):
            raise InvalidParameter(
                "initial_breakpoints",
                initial_breakpoints,
                "must contain T/2 (the comparison's switch)",
            )
        bp0 = bp0.copy()
        bp0[-1] = T
    d_min = T / 50.0 if min_segment is None else require_positive("min_segment", min_segment)
    if np.min(np.diff(bp0)) < d_min:
        raise InvalidParameter(
            "initial_breakpoints", bp0.tolist(), f"segments must be at least {d_min:g} s long"
        )
    require_positive("max_acceleration", max_acceleration)

    comparison = comparison_trajectory(robot, task)
    comp_eval = evaluate_lift(robot, comparison, w)
    problem = _LiftProblem(robot, task, kin, n, w, int(nodes_per_segment))
    problem.pi_scale = comp_eval.pi
    mid = 0.5 * (bp0[1:] + bp0[:-1])
    start = LiftTrajectory(
        task,
        PiecewiseConstantAcceleration(bp0, comparison.body.evaluate(mid)[2], task.body_start),
        PiecewiseConstantAcceleration(bp0, comparison.load.evaluate(mid)[2], task.load_start),
        kin,
    )
    x0 = problem.encode(start, comp_eval.pi * 1.0001)
    _, g0 = problem.evaluate(x0)
    if np.min(g0) < 0.0:
        raise InvalidParameter(
            "task", task, "the comparison lift already violates the joint, torque or floor limits"
        )

    k = problem.n_free
    a_bound = max_acceleration / problem.ACC_SCALE
    bounds = [(-a_bound, a_bound)] * (2 * k) + [(d_min / T, 1.0)] * n + [(0.0, None)]
    lin = np.zeros(problem.size)
    lin[problem.duration_slice] = 1.0

    def heat_con(x: np.ndarray) -> np.ndarray:
        return x[-1] - problem.evaluate(x)[0]

    def heat_jac(x: np.ndarray) -> np.ndarray:
        jh, _ = problem.jacobian(x)
        jac = -jh
        jac[:, -1] = 1.0
        return jac

    constraints = [
        {"type": "ineq", "fun": heat_con, "jac": heat_jac},
        {
            "type": "ineq",
            "fun": lambda x: problem.evaluate(x)[1],
            "jac": lambda x: problem.jacobian(x)[1],
        },
        {  # Σ d_i = 1: the segment weights are the durations / T
            "type": "eq",
            "fun": lambda x: np.array([lin @ x - 1.0]),
            "jac": lambda x: lin[None, :],
        },
    ]
    objective_grad = np.zeros(problem.size)
    objective_grad[-1] = 1.0
    iterations = 0

    def on_iteration(xk: np.ndarray) -> None:
        nonlocal iterations
        iterations += 1
        if callback is not None:
            callback(problem.trajectory(xk))

    t0 = time.perf_counter()
    res = minimize(
        lambda x: x[-1],
        x0,
        jac=lambda x: objective_grad,
        method="SLSQP",
        bounds=bounds,
        constraints=constraints,
        callback=on_iteration,
        options={"maxiter": int(max_iterations), "ftol": float(tolerance)},
    )
    runtime = time.perf_counter() - t0
    optimized = problem.trajectory(res.x)
    _, g = problem.evaluate(res.x)
    return LiftOptimization(
        comparison=comparison,
        optimized=optimized,
        comparison_evaluation=comp_eval,
        optimized_evaluation=evaluate_lift(robot, optimized, w),
        success=bool(res.success),
        message=str(res.message),
        iterations=int(res.get("nit", iterations)),
        evaluations=problem.evaluations,
        runtime=runtime,
        max_constraint_violation=float(-np.min(g)),
    )


# --------------------------------------------------------------------------- playback
class ComputedTorqueTracker:
    """Computed torque plus PD on a lift: τ = RNEA(q, q̇, q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q)).

    Equivalent to ``M(q) (q̈_d + K_d ė + K_p e) + h(q, q̇)``; with an exact model the tracking
    error obeys ``ë + K_d ė + K_p e = 0``. After ``T`` the reference holds the final posture.

    Args:
        robot: The lifter.
        trajectory: The lift to play back.
        kp: Position gain, scalar or shape (na,) [1/s²].
        kd: Velocity gain, scalar or shape (na,) [1/s].

    Raises:
        InvalidGain: A gain is not finite and > 0.
    """

    def __init__(
        self, robot: Robot, trajectory: LiftTrajectory, kp: ArrayLike = 400.0, kd: ArrayLike = 40.0
    ) -> None:
        self.robot = robot
        self.trajectory = trajectory
        self.kp = _gain("kp", kp, robot.na)
        self.kd = _gain("kd", kd, robot.na)
        self._data = robot.model.createData()

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired ``(q, q̇, q̈)`` at time ``t``, each shape (4,) [rad], [rad/s], [rad/s²]."""
        q, v, a = self.trajectory.joint_motion(float(t))
        return q, v, a

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Motor torques at time ``t`` [s] for the measured state, shape (na,) [N·m]."""
        qd, vd, ad = self.reference(t)
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        cmd = ad + self.kd * (vd - v) + self.kp * (qd - q)
        tau = pin.rnea(self.robot.model, self._data, q, v, cmd)
        return np.asarray(tau)[self.robot.actuated_v]

    def __repr__(self) -> str:
        return f"ComputedTorqueTracker(kp={self.kp.tolist()}, kd={self.kd.tolist()})"


def _gain(name: str, value: ArrayLike, size: int) -> np.ndarray:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    except ValueError as err:
        raise InvalidGain(name, value, f"must be a scalar or shape ({size},)") from err
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InvalidGain(name, value, "must be finite and > 0")
    return arr


@dataclass(frozen=True, eq=False)
class Playback:
    """A simulated playback of a lift.

    Attributes:
        time: Sample times [s], shape (N,).
        q: Joint positions, shape (N, 4) [rad].
        tau: Commanded torques, shape (N, 4) [N·m].
        load: Load (x, z) in the WORLD frame, shape (N, 2) [m].
        final_load_error: |load − target| at the end [m].
    """

    time: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    load: np.ndarray
    final_load_error: float


def simulate_playback(
    robot: Robot,
    trajectory: LiftTrajectory,
    *,
    kp: ArrayLike = 400.0,
    kd: ArrayLike = 40.0,
    dt: float = 1e-3,
    settle: float = 0.3,
) -> Playback:
    """Play a lift back on :class:`wbc.simulation.Simulator` with a :class:`ComputedTorqueTracker`.

    The simulator starts at the lift's initial posture, at rest, without contacts (the
    lifter is bolted to the ground), and runs for ``T + settle``.

    Args:
        robot: The lifter.
        trajectory: The lift.
        kp: Position gain [1/s²].
        kd: Velocity gain [1/s].
        dt: Control period [s].
        settle: Extra time after the lift [s].

    Raises:
        InvalidGain: Bad gains.
        SimulationDiverged: From the simulator.
    """
    from ..simulation import Simulator, run  # the simulator is not needed for planning

    tracker = ComputedTorqueTracker(robot, trajectory, kp, kd)
    q0, _, _ = tracker.reference(0.0)
    sim = Simulator(robot, dt=dt, substeps=1, contact_model="none", q0=q0)
    log = run(
        sim, tracker, trajectory.duration + require_positive("settle", settle, allow_zero=True)
    )
    data = robot.model.createData()
    lid = robot.frame_id(LOAD_FRAME)
    qs = np.vstack([log.q, sim.q[None, :]])
    load = np.empty((qs.shape[0], 2))
    for i, qi in enumerate(qs):
        pin.framesForwardKinematics(robot.model, data, qi)
        p = data.oMf[lid].translation
        load[i] = p[0], p[2]
    target = np.array([trajectory.task.load_offset_x, trajectory.task.load_end])
    return Playback(
        time=np.append(log.time, sim.time),
        q=qs,
        tau=np.vstack([log.tau, log.tau[-1:]]),
        load=load,
        final_load_error=float(np.linalg.norm(load[-1] - target)),
    )


def load_position(robot: Robot, q: ArrayLike) -> np.ndarray:
    """WORLD (x, z) of the load for configuration ``q`` (forward kinematics), shape (2,) [m]."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    p = data.oMf[robot.frame_id(LOAD_FRAME)].translation
    return np.array([p[0], p[2]])


__all__ = [
    "BODY_FRAME",
    "LIFTER_JOINTS",
    "LOAD_FRAME",
    "URDF_FILENAME",
    "ComputedTorqueTracker",
    "LiftEvaluation",
    "LiftOptimization",
    "LiftTask",
    "LiftTrajectory",
    "LifterDimensions",
    "LifterKinematics",
    "Playback",
    "UnreachableTarget",
    "check_task",
    "comparison_trajectory",
    "compute_joint_torques",
    "default_weights",
    "evaluate_lift",
    "lifter_urdf",
    "load_lifter",
    "load_position",
    "optimize_lift",
    "simulate_playback",
]
