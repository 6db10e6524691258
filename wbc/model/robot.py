"""The :class:`Robot`: a Pinocchio model with named contacts, actuation and elastic joints."""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import (
    ChoiceError,
    ConfigError,
    ContactNotFound,
    FrameNotFound,
    InvalidParameter,
    InvalidState,
    JointNotFound,
    _has_bool,
)

#: Largest accepted | ‖quat‖ − 1 | of the free-flyer's base quaternion (q[3:7]) in a state.
#: ``pin.integrate`` keeps it within 1e-15 of 1; 1e-6 also lets in a quaternion written with
#: 7 significant digits, and refuses a scaled one (×2) or a zero one, which Pinocchio would
#: turn into a non-rotation (a wrong model of the robot, not an error).
QUATERNION_TOLERANCE = 1e-6


def _as_vector(name: str, value: Any) -> np.ndarray:
    """``value`` as a flat float array, or InvalidState for text, booleans and objects."""
    if isinstance(value, str | bytes) or _has_bool(value):
        raise InvalidState(name, value, "must be an array of numbers")
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError, OverflowError) as err:
        raise InvalidState(name, value, "must be an array of numbers") from err
    return arr


CONTACT_SETS = ("two-feet", "left-foot", "right-foot")
"""Contact sets a stance is chosen by: both feet, or one of them. The feet are the first two
declared contacts, left then right (``robots/*.toml`` declares them in that order)."""


@dataclass(frozen=True)
class ContactSurface:
    """A flat rectangular contact (a sole) attached to a frame.

    The rectangle lies in the contact frame's xy-plane, z = 0, with the frame's z-axis pointing
    out of the sole into the robot (the ground normal when standing).

    Attributes:
        name: Contact name (usually the frame's name).
        frame: Pinocchio frame name.
        frame_id: Pinocchio frame index.
        x_range: Sole extent along the frame's x-axis (min, max) [m].
        y_range: Sole extent along the frame's y-axis (min, max) [m].
        friction: Coulomb friction coefficient μ [-].
        torsional_friction: Torsional friction coefficient μ_t [m]: |τ_z| ≤ μ_t f_z.
    """

    name: str
    frame: str
    frame_id: int
    x_range: tuple[float, float]
    y_range: tuple[float, float]
    friction: float
    torsional_friction: float

    def corners(self) -> np.ndarray:
        """Sole corners in the contact frame, counter-clockwise, shape (4, 3) [m]."""
        (x0, x1), (y0, y1) = self.x_range, self.y_range
        return np.array([[x0, y0, 0.0], [x1, y0, 0.0], [x1, y1, 0.0], [x0, y1, 0.0]])

    @property
    def center(self) -> np.ndarray:
        """Centre of the sole rectangle in the contact frame, shape (3,) [m]."""
        return np.array([sum(self.x_range) / 2, sum(self.y_range) / 2, 0.0])


@dataclass(frozen=True)
class ElasticJoint:
    """A passive 1-DoF spring-damper joint: τ = −k (q − q_rest) − d q̇.

    Attributes:
        name: Joint name in the Pinocchio model.
        joint_id: Pinocchio joint index.
        idx_q: Index of the joint in the configuration vector.
        idx_v: Index of the joint in the velocity vector.
        stiffness: k [N·m/rad] (or [N/m] for a prismatic joint).
        damping: d [N·m·s/rad].
        rest: Rest angle q_rest [rad].
    """

    name: str
    joint_id: int
    idx_q: int
    idx_v: int
    stiffness: float
    damping: float
    rest: float = 0.0


@dataclass
class Robot:
    """A robot ready for control and simulation.

    Build one with :func:`wbc.load_robot` or :func:`wbc.elastic.cantilever`; treat it as
    read-only. Joint vectors over the *actuated* joints follow the model's joint order.

    Attributes:
        name: Registry name of the robot.
        model: Pinocchio model (free-flyer root for floating-base robots).
        visual_model: Pinocchio visual geometry model, or None when meshes are not loaded.
        collision_model: Pinocchio collision geometry model, or None.
        contacts: Named contact surfaces.
        actuated_joints: Names of the actuated 1-DoF joints, in model order.
        elastic_joints: Passive spring-damper joints, in model order.
        torque_limits: Actuated torque limits from the URDF, shape (na,) [N·m].
        actuated_v: Velocity indices of the actuated joints, shape (na,) (derived).
        actuated_q: Configuration indices of the actuated joints, shape (na,) (derived).
        q0: Standing configuration (both soles flat on z = 0), shape (nq,).
        q0_left_foot: Standing on the left sole, the other foot lifted, shape (nq,), or None
            (the same array as ``q0_one_foot[<first contact>]``).
        floating_base: Whether the root joint is a free flyer.
        urdf: The URDF text the model was built from (elastic annotations included).
        package_dirs: Folders that ``package://`` mesh URIs resolve against.
        gain_presets: The robot's declared gain presets (from ``robots/``), possibly empty.
        joint_groups: Named groups of joints (legs, arms, torso) used by gain presets.
        contact_legs: The joint group carrying each contact (for stance/swing gains).
        q0_one_foot: Standing on one sole, the other foot lifted: contact name → configuration,
            shape (nq,) each (CoM over that sole's centre, that sole flat on z = 0). Filled
            from ``q0_left_foot`` for the first contact when not given.
    """

    name: str
    model: pin.Model
    visual_model: Any
    collision_model: Any
    contacts: Mapping[str, ContactSurface]
    actuated_joints: tuple[str, ...]
    elastic_joints: tuple[ElasticJoint, ...]
    torque_limits: np.ndarray
    q0: np.ndarray
    q0_left_foot: np.ndarray | None
    floating_base: bool
    urdf: str = ""
    package_dirs: tuple[str, ...] = ()
    gain_presets: Mapping[str, Any] = field(default_factory=dict)
    joint_groups: Mapping[str, tuple[str, ...]] = field(default_factory=dict)
    contact_legs: Mapping[str, str] = field(default_factory=dict)
    q0_one_foot: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self) -> None:
        model = self.model
        if not self.q0_one_foot and self.q0_left_foot is not None and self.contacts:
            self.q0_one_foot = {next(iter(self.contacts)): self.q0_left_foot}
        self.actuated_v = np.array(
            [model.joints[self.joint_id(n)].idx_v for n in self.actuated_joints], dtype=int
        )
        self.actuated_q = np.array(
            [model.joints[self.joint_id(n)].idx_q for n in self.actuated_joints], dtype=int
        )
        self.elastic_v = np.array([e.idx_v for e in self.elastic_joints], dtype=int)
        self.elastic_q = np.array([e.idx_q for e in self.elastic_joints], dtype=int)
        self.stiffness = np.array([e.stiffness for e in self.elastic_joints], dtype=float)
        self.damping = np.array([e.damping for e in self.elastic_joints], dtype=float)
        self.rest = np.array([e.rest for e in self.elastic_joints], dtype=float)
        self.actuation_matrix = np.zeros((model.nv, len(self.actuated_joints)))
        self.actuation_matrix[self.actuated_v, np.arange(len(self.actuated_joints))] = 1.0
        data = model.createData()
        self.mass = float(pin.computeTotalMass(model, data))
        self.gravity = np.array(model.gravity.linear)

    # ---------------------------------------------------------------- sizes
    @property
    def nq(self) -> int:
        """Configuration dimension."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Velocity dimension (6 base + joints for a floating base)."""
        return int(self.model.nv)

    @property
    def na(self) -> int:
        """Number of actuated joints."""
        return len(self.actuated_joints)

    @property
    def n_base(self) -> int:
        """Number of base velocity coordinates: 6 for a floating base, else 0."""
        return 6 if self.floating_base else 0

    # ---------------------------------------------------------------- lookups
    def frame_id(self, name: str) -> int:
        """Pinocchio frame index of ``name``.

        Raises:
            FrameNotFound: With the list of the model's frames.
            InvalidParameter: ``name`` is not a string.
        """
        if not isinstance(name, str):
            raise InvalidParameter("frame", name, "must be a frame name (a string)")
        if not self.model.existFrame(name):
            raise FrameNotFound(name, [f.name for f in self.model.frames])
        return int(self.model.getFrameId(name))

    def joint_id(self, name: str) -> int:
        """Pinocchio joint index of ``name``.

        Raises:
            JointNotFound: With the list of the model's joints.
            InvalidParameter: ``name`` is not a string.
        """
        if not isinstance(name, str):
            raise InvalidParameter("joint", name, "must be a joint name (a string)")
        if not self.model.existJointName(name):
            raise JointNotFound(name, list(self.model.names)[1:])
        return int(self.model.getJointId(name))

    def contact(self, name: str) -> ContactSurface:
        """The declared contact ``name``.

        Raises:
            ContactNotFound: With the list of declared contacts.
            InvalidParameter: ``name`` is not a string.
        """
        if not isinstance(name, str):
            raise InvalidParameter("contact", name, "must be a contact name (a string)")
        try:
            return self.contacts[name]
        except KeyError:
            raise ContactNotFound(name, self.contacts) from None

    def contact_list(self, names: Sequence[str]) -> list[ContactSurface]:
        """The declared contacts ``names``, in order (each checked as :meth:`contact`).

        Raises:
            InvalidParameter: ``names`` is a string or not iterable.
        """
        if isinstance(names, str) or not isinstance(names, Iterable):
            raise InvalidParameter("contacts", names, "must be a list of contact names")
        return [self.contact(n) for n in names]

    @property
    def q0_right_foot(self) -> np.ndarray | None:
        """Standing on the second declared contact (the right sole), shape (nq,), or None."""
        names = list(self.contacts)
        return self.q0_one_foot.get(names[1]) if len(names) > 1 else None

    def contact_set(self, which: str) -> tuple[str, ...]:
        """The contacts of a stance named as in :data:`CONTACT_SETS`.

        Args:
            which: ``"two-feet"`` (the first two declared contacts), ``"left-foot"`` (the
                first) or ``"right-foot"`` (the second).

        Raises:
            ChoiceError: ``which`` is not in :data:`CONTACT_SETS`.
            ConfigError: The robot declares too few contacts for that stance.
        """
        if which not in CONTACT_SETS:
            raise ChoiceError("contacts", which, CONTACT_SETS)
        names = list(self.contacts)
        needed = 1 if which == "left-foot" else 2
        if len(names) < needed:
            raise ConfigError(
                f"stance {which!r} needs {needed} declared contacts; {self.name} has {names}",
                self.name,
            )
        if which == "two-feet":
            return tuple(names[:2])
        return (names[0],) if which == "left-foot" else (names[1],)

    def standing_configuration(self, contacts: Sequence[str]) -> np.ndarray:
        """The standing configuration on ``contacts``, shape (nq,) (not a copy).

        ``q0`` for all the declared contacts (or any two), ``q0_one_foot[c]`` for one.

        Raises:
            InvalidParameter: ``contacts`` is a string or not iterable.
            ContactNotFound: A name is not a declared contact.
            ConfigError: No standing configuration is declared on that single contact.
        """
        names = [c.name for c in self.contact_list(contacts)]
        if len(names) != 1:
            return self.q0
        if names[0] not in self.q0_one_foot:
            raise ConfigError(
                f"no standing configuration on {names[0]!r} alone: pass q_desired "
                f"(the robot declares one-foot standing on {sorted(self.q0_one_foot)})",
                self.name,
            )
        return self.q0_one_foot[names[0]]

    def joint_positions(self, q: np.ndarray) -> np.ndarray:
        """Actuated joint angles q_j from a configuration, shape (na,) [rad]."""
        return np.asarray(q)[self.actuated_q]

    # ---------------------------------------------------------------- checks
    def check_state(self, q: Any, v: Any = None) -> tuple[np.ndarray, np.ndarray]:
        """Return (q, v) as float arrays after checking sizes and finiteness.

        Args:
            q: Configuration, shape (nq,).
            v: Velocity, shape (nv,); zeros when None.

        Raises:
            InvalidState: Not numbers, wrong size, NaN or inf, or (floating base) a base
                quaternion q[3:7] whose norm is further than :data:`QUATERNION_TOLERANCE`
                from 1.
        """
        q = _as_vector("q", q)
        if q.shape != (self.nq,):
            raise InvalidState("q", q.shape, f"must have shape ({self.nq},)")
        if not np.isfinite(q).all():
            raise InvalidState("q", q, "must be finite (no NaN or inf)")
        self.check_base_quaternion(q)
        v = np.zeros(self.nv) if v is None else _as_vector("v", v)
        if v.shape != (self.nv,):
            raise InvalidState("v", v.shape, f"must have shape ({self.nv},)")
        if not np.isfinite(v).all():
            raise InvalidState("v", v, "must be finite (no NaN or inf)")
        return q, v

    def check_base_quaternion(self, q: np.ndarray) -> None:
        """Refuse a floating-base configuration whose quaternion q[3:7] is not unit.

        Args:
            q: Configuration, shape (nq,) (a NaN passes here: :meth:`check_state` reports it).

        Raises:
            InvalidState: | ‖q[3:7]‖ − 1 | > :data:`QUATERNION_TOLERANCE` (a zero or scaled
                quaternion).
        """
        if not self.floating_base:
            return
        norm = math.hypot(*q[3:7].tolist())  # once per tick: no numpy temporaries
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise InvalidState(
                "q[3:7]",
                q[3:7],
                f"the base quaternion must have unit norm (within {QUATERNION_TOLERANCE:g}), "
                f"got {norm:.6g}",
            )

    # ---------------------------------------------------------------- physics
    def elastic_torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Generalized spring-damper force of the elastic joints, shape (nv,).

        τ_e = −k (q − q_rest) − d q̇ on each elastic joint, zero elsewhere [N·m].
        """
        tau = np.zeros(self.nv)
        if len(self.elastic_joints):
            tau[self.elastic_v] = -self.stiffness * (q[self.elastic_q] - self.rest) - (
                self.damping * v[self.elastic_v]
            )
        return tau

    def summary(self) -> str:
        """A few lines describing the robot (sizes, mass, contacts, elastic joints)."""
        lines = [
            f"robot {self.name}: nq={self.nq} nv={self.nv} actuated={self.na} "
            f"elastic={len(self.elastic_joints)} mass={self.mass:.3f} kg",
            f"  base: {'floating (free flyer)' if self.floating_base else 'fixed'}",
        ]
        for c in self.contacts.values():
            lines.append(
                f"  contact {c.name}: x∈[{c.x_range[0]:+.3f}, {c.x_range[1]:+.3f}] "
                f"y∈[{c.y_range[0]:+.3f}, {c.y_range[1]:+.3f}] m  μ={c.friction:g} "
                f"μ_t={c.torsional_friction:g} m"
            )
        for e in self.elastic_joints:
            lines.append(
                f"  elastic {e.name}: k={e.stiffness:.4g} N·m/rad d={e.damping:.4g} N·m·s/rad"
            )
        return "\n".join(lines)

    def __repr__(self) -> str:
        return (
            f"Robot(name={self.name!r}, nq={self.nq}, nv={self.nv}, na={self.na}, "
            f"contacts={list(self.contacts)}, elastic={len(self.elastic_joints)})"
        )
