"""The MuJoCo model of a :class:`~wbc.model.robot.Robot`, and the conventions between the two.

Used by :mod:`wbc.simulation.mujoco_engine` (``Simulator(..., engine="mujoco")``); it imports
``mujoco`` (4.x, the extra ``wbc[mujoco]``) only when a model is built.

The model
---------
Built from the robot's own URDF text (``robot.urdf``, elastic annotations included) by
MuJoCo's URDF importer, so that a second parser checks Pinocchio's kinematics and inertias
(:func:`mujoco_urdf` says what is taken out first, and why), then edited as an ``MjSpec``:

* a free joint on the root link for a floating-base robot;
* the joints Pinocchio's model locked (iCub's wrists) deleted, their child bodies rotated by
  the locked angle (read from the reduced Pinocchio model's frames);
* joint damping and friction loss from the URDF's ``<dynamics>`` set to zero, the
  importer's clamp of joint torques at the URDF effort (``actfrcrange``) removed (the motors'
  ``ctrlrange`` limits the torques instead) and joint limits off (``joint_limits=False``), as
  in the embedded simulator, which applies none of them;
* each virtual elastic joint (``robot.elastic_joints``) gets MuJoCo's joint ``stiffness``,
  ``damping`` and ``springref`` = k, d, q_rest: the same τ = −k (q − q_rest) − d q̇;
* each actuated joint a torque motor (gear 1) in ``robot.actuated_joints`` order, with
  ``ctrlrange`` = ± its URDF effort limit (unlimited when the simulator does not clip);
* each declared contact a box geom whose bottom face is the declared sole rectangle
  (``robots/*.toml``) in the contact frame's z = 0 plane, massless, colliding with the ground
  plane z = 0 only, and only for the active contacts (the embedded simulator's rule);
* contact softness ``solref``/``solimp``, friction, cone, integrator and solver settings
  from :class:`MujocoOptions` (defaults: MuJoCo's own, except the integrator and three
  settings that keep the soles from creeping; the class says why).

Conventions, mapped in one place (:class:`StateMap`)
----------------------------------------------------
* joint order: Pinocchio's and MuJoCo's 1-DoF joints are matched by name
  (``qpos``/``qvel`` addresses of each), never by position;
* base orientation: Pinocchio's q[3:7] is the quaternion (x, y, z, w), MuJoCo's
  qpos[3:7] is (w, x, y, z);
* base velocity: Pinocchio's v[0:3] is the root's linear velocity in the LOCAL frame,
  MuJoCo's free-joint qvel[0:3] is in the world frame; both angular parts are LOCAL. So
  qvel = T v with T = blockdiag(R, I, P) (R the base rotation, P the joint permutation),
  an orthogonal map: generalized forces map as τ_mj = T τ, the mass matrix as
  M = Tᵀ M_mj T, and accelerations as a_mj = T a + Ṫ v with Ṫ v = (R (ω × v_lin), 0).

What differs by design
----------------------
* contacts are MuJoCo's soft constraints (solref/solimp: the soles sink by about 0.05 mm under
  the robot's weight, and shift by a few hundredths of a millimetre as they load), where the
  embedded simulator has hard corner contacts (frictional) or welds (rigid; not offered);
* the embedded simulator integrates the elastic joints implicitly (h·d + h²·k added to the
  armature on their velocity indices); MuJoCo's ``implicitfast``/``Euler`` integrators treat
  joint damping implicitly and stiffness explicitly, with no added armature;
* MuJoCo refuses moving bodies with a zero mass or rotational inertia: inertia entries below
  1e-15 kg·m² (round-off in the URDFs, e.g. 1.4e-20) are zeroed, and MuJoCo's
  ``boundinertia`` and ``boundmass`` lift principal inertias to 2e-15 kg·m² (iCub's right
  leg has point-mass links) and masses to 2e-15 kg (the massless rotors of series-elastic
  joints): a change of the mass matrix of order 1e-14, below what the mapping test resolves.

The mapping test (``tests/simulation/test_mujoco_mapping.py``) compares, at random states of
iCub and Talos, the mass matrix, bias forces, CoM, feet placements and forward dynamics of the
two engines (contacts out, no damping or armature in either) to 1e-8 relative.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from types import ModuleType
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import (
    ChoiceError,
    ConfigError,
    InvalidParameter,
    MissingDependency,
    require_positive,
)
from ..model.robot import ContactSurface, Robot

#: Contact models MuJoCo offers behind the simulator (its own soft contacts, or none).
MUJOCO_CONTACT_MODELS = ("frictional", "none")
INTEGRATORS = ("Euler", "implicit", "implicitfast", "RK4")
CONES = ("pyramidal", "elliptic")
#: Inertia entries below this [kg·m²] are URDF round-off and are zeroed for MuJoCo.
INERTIA_ROUNDOFF = 1e-15
#: MuJoCo's ``boundinertia`` [kg·m²]: the least principal inertia of a body (> mjMINVAL).
INERTIA_FLOOR = 2e-15
#: MuJoCo's ``boundmass`` [kg]: the least mass of a body (massless rotors, sole links).
MASS_FLOOR = 2e-15
#: Half-thickness of the sole boxes [m] (only their bottom face touches the ground).
SOLE_HALF_THICKNESS = 0.005


def import_mujoco() -> ModuleType:
    """Import :mod:`mujoco`, or raise :class:`~wbc.exceptions.MissingDependency`.

    Raises:
        MissingDependency: ``mujoco`` is not installed (extra ``mujoco``).
    """
    try:
        import mujoco
    except ImportError as err:
        raise MissingDependency("mujoco", "mujoco", str(err)) from err
    return mujoco


@dataclass(frozen=True)
class MujocoOptions:
    """Settings of the MuJoCo engine (``Simulator(..., engine_options=...)``).

    The timestep is the simulator's h = dt / substeps and gravity the simulator's.

    Three defaults are not MuJoCo's, because its soft friction lets feet creep: with MuJoCo's
    own (solref 0.02 s, pyramidal cone, no noslip pass) iCub's soles slid 28 mm in the 10-s
    ``wbc balance`` run under the internal lateral forces (≈ 10 N each) that two-feet stances
    carry, with |f_t|/f_n = 0.07, far inside the friction cone. The noslip pass removes the
    creep, the stiffer time constant most of the slip while the contacts load up, and the
    elliptic cone (the embedded simulator's Coulomb cone) the rest: measured over 8 s of the
    35 mm, 0.35 Hz two-feet sinusoid, the soles then stay within 0.05 mm of where they
    started (7 mm after 3 s with MuJoCo's defaults).

    Attributes:
        solref: Contact (time constant [s], damping ratio [-]); default (0.005, 1), MuJoCo's
            is (0.02, 1). MuJoCo clamps the time constant to at least 2 h.
        solimp: Contact impedance (d0, d_width, width [m], midpoint, power); MuJoCo's default
            (0.9, 0.95, 0.001, 0.5, 2).
        friction: Sliding friction coefficient μ of every sole [-]; None (default): each
            contact's declared ``friction`` (its ``torsional_friction`` [m] is used with
            ``condim=4``).
        condim: 3 (default): point contacts with sliding friction at the box corners, the
            torsion coming from the corner forces, as in the embedded simulator; 4 adds
            torsional friction.
        cone: Friction cone, "elliptic" (default) or "pyramidal" (MuJoCo's default).
        integrator: "implicitfast" (default: implicit in joint damping, MuJoCo's
            recommendation), "Euler", "implicit" or "RK4".
        iterations: Constraint solver iterations (MuJoCo's default 100).
        tolerance: Constraint solver tolerance (MuJoCo's default 1e-8).
        joint_limits: Enforce the URDF joint limits as MuJoCo limit constraints (default
            off: the embedded simulator does not enforce them).
        impratio: Ratio of frictional to normal constraint impedance (MuJoCo's default 1).
        noslip_iterations: Iterations of MuJoCo's noslip post-solver, which removes the
            tangential creep of soft friction; default 10 (MuJoCo's is 0, no pass).

    Raises:
        InvalidParameter: A value of the wrong shape, sign or type.
        ChoiceError: Unknown cone or integrator.
    """

    solref: tuple[float, float] = (0.005, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9, 0.95, 0.001, 0.5, 2.0)
    friction: float | None = None
    condim: int = 3
    cone: str = "elliptic"
    integrator: str = "implicitfast"
    iterations: int = 100
    tolerance: float = 1e-8
    joint_limits: bool = False
    impratio: float = 1.0
    noslip_iterations: int = 10

    def __post_init__(self) -> None:
        for name, size in (("solref", 2), ("solimp", 5)):
            value = getattr(self, name)
            try:
                vec = tuple(float(x) for x in value)
            except (TypeError, ValueError) as err:
                raise InvalidParameter(name, value, f"must be {size} numbers") from err
            if len(vec) != size or not all(math.isfinite(x) for x in vec):
                raise InvalidParameter(name, value, f"must be {size} finite numbers")
            object.__setattr__(self, name, vec)
        if self.friction is not None:
            object.__setattr__(
                self, "friction", require_positive("friction", self.friction, allow_zero=True)
            )
        if self.condim not in (3, 4) or isinstance(self.condim, bool):
            raise InvalidParameter("condim", self.condim, "must be 3 or 4")
        if self.cone not in CONES:
            raise ChoiceError("cone", str(self.cone), CONES)
        if self.integrator not in INTEGRATORS:
            raise ChoiceError("integrator", str(self.integrator), INTEGRATORS)
        if isinstance(self.iterations, bool) or not isinstance(self.iterations, int):
            raise InvalidParameter("iterations", self.iterations, "must be a positive integer")
        if self.iterations < 1:
            raise InvalidParameter("iterations", self.iterations, "must be a positive integer")
        object.__setattr__(self, "tolerance", require_positive("tolerance", self.tolerance))
        object.__setattr__(self, "impratio", require_positive("impratio", self.impratio))
        n = self.noslip_iterations
        if isinstance(n, bool) or not isinstance(n, int) or n < 0:
            raise InvalidParameter("noslip_iterations", n, "must be an integer >= 0")
        if not isinstance(self.joint_limits, bool):
            raise InvalidParameter("joint_limits", self.joint_limits, "must be True or False")

    @classmethod
    def coerce(cls, value: MujocoOptions | Mapping[str, Any] | None) -> MujocoOptions:
        """``value`` as options: None → defaults, a mapping → its fields (checked).

        Raises:
            InvalidParameter: An unknown key (the valid ones are listed) or a bad value.
        """
        if value is None:
            return cls()
        if isinstance(value, cls):
            return value
        if not isinstance(value, Mapping):
            raise InvalidParameter("engine_options", value, "must be MujocoOptions or a dict")
        valid = [f.name for f in fields(cls)]
        for key in value:
            if key not in valid:
                raise InvalidParameter("engine_options", key, f"is not one of {valid}")
        return cls(**value)


def mujoco_urdf(robot: Robot) -> str:
    """The robot's URDF as given to MuJoCo's importer.

    Taken out: every ``<visual>`` and ``<collision>`` (MuJoCo reads no Collada meshes, and
    the only contact geometry is the declared soles, as in the embedded simulator), the
    ``<gazebo>`` and ``<transmission>`` blocks, and wbc's ``<wbc:elastic>`` annotations
    (turned into joint springs on the spec instead). Inertia entries below
    :data:`INERTIA_ROUNDOFF` are zeroed. Added: a ``<mujoco><compiler>`` element keeping
    every link as a body (``fusestatic="false"``, so that each link's frame is a MuJoCo body),
    the inertias as written (``balanceinertia="false"``), :data:`INERTIA_FLOOR` and
    :data:`MASS_FLOOR`.
    """
    try:
        root = ET.fromstring(robot.urdf)
    except ET.ParseError as err:
        raise ConfigError(f"the robot's URDF is not valid XML: {err}", robot.name) from err
    for link in root.findall("link"):
        for tag in ("visual", "collision"):
            for element in link.findall(tag):
                link.remove(element)
        inertia = link.find("inertial/inertia")
        if inertia is not None:
            for key, text in list(inertia.attrib.items()):
                if abs(float(text)) < INERTIA_ROUNDOFF:
                    inertia.set(key, "0")
    for element in list(root):
        if element.tag in ("gazebo", "transmission", "mujoco") or element.tag.startswith("{"):
            root.remove(element)
    block = ET.SubElement(root, "mujoco")
    ET.SubElement(
        block,
        "compiler",
        fusestatic="false",
        balanceinertia="false",
        discardvisual="false",
        boundmass=repr(MASS_FLOOR),
        boundinertia=repr(INERTIA_FLOOR),
        autolimits="true",
    )
    return ET.tostring(root, encoding="unicode")


def build_model(
    mj: ModuleType,
    robot: Robot,
    *,
    h: float,
    contact_model: str,
    contact_names: Sequence[str],
    active_contacts: Sequence[str],
    gravity: np.ndarray,
    torque_limits: np.ndarray,
    options: MujocoOptions,
) -> Any:
    """Compile the robot's ``MjModel`` (the edits are listed in the module docstring).

    Args:
        mj: The :mod:`mujoco` module.
        robot: The robot.
        h: Timestep [s].
        contact_model: "frictional" (a ground plane z = 0) or "none" (contacts disabled).
        contact_names: Every declared contact (each gets a sole box ``wbc_sole_<name>``).
        active_contacts: The contacts whose sole collides with the ground.
        gravity: Gravity [m/s²], shape (3,), world frame.
        torque_limits: Motor limits [N·m], shape (na,), inf where unlimited.
        options: The engine's options.

    Raises:
        ChoiceError: A contact model not in :data:`MUJOCO_CONTACT_MODELS`.
        ConfigError: MuJoCo cannot import or compile the model (its message included).
    """
    if contact_model not in MUJOCO_CONTACT_MODELS:
        raise ChoiceError("contact_model (engine='mujoco')", contact_model, MUJOCO_CONTACT_MODELS)
    try:
        spec = mj.MjSpec.from_string(mujoco_urdf(robot))
    except Exception as err:  # MuJoCo raises a plain ValueError with its parser's message
        raise ConfigError(f"MuJoCo cannot import the URDF: {err}", robot.name) from err
    if robot.floating_base:
        # named as Pinocchio's root joint, so that joint names match everywhere
        spec.worldbody.first_body().add_freejoint(name=robot.model.names[1])
    elastic = {e.name: e for e in robot.elastic_joints}
    off, on = mj.mjtLimited.mjLIMITED_FALSE, mj.mjtLimited.mjLIMITED_TRUE
    for joint in list(spec.joints):
        if joint.type == mj.mjtJoint.mjJNT_FREE:
            continue
        if not robot.model.existJointName(joint.name):
            _lock_joint(mj, spec, robot, joint)
            continue
        # MuJoCo 4's stiffness and damping are polynomials (linear, quadratic, cubic)
        e = elastic.get(joint.name)
        joint.stiffness = [e.stiffness if e else 0.0, 0.0, 0.0]
        joint.damping = [e.damping if e else 0.0, 0.0, 0.0]
        joint.springref = e.rest if e else 0.0  # [rad]: the URDF importer sets degree=False
        joint.frictionloss = 0.0
        joint.armature = 0.0
        joint.limited = on if options.joint_limits and e is None else off
        joint.actfrclimited = off  # the importer's effort limit: the motors' ctrlrange instead
    for name, limit in zip(robot.actuated_joints, torque_limits, strict=True):
        motor = spec.add_actuator(name=f"wbc_motor_{name}", target=name)
        motor.trntype = mj.mjtTrn.mjTRN_JOINT
        motor.set_to_motor()
        motor.ctrllimited = on if np.isfinite(limit) else off
        if np.isfinite(limit):
            motor.ctrlrange = [-float(limit), float(limit)]
    active = set(active_contacts) if contact_model != "none" else set()
    for name in contact_names:
        _add_sole(mj, spec, robot, robot.contact(name), name in active, options)
    if contact_model == "frictional":
        spec.worldbody.add_geom(
            name="wbc_ground",
            type=mj.mjtGeom.mjGEOM_PLANE,
            size=[0.0, 0.0, 1.0],  # infinite plane
            contype=0,
            conaffinity=1,
            priority=0,
        )
    option = spec.option
    option.timestep = float(h)
    option.gravity = [float(x) for x in gravity]
    option.integrator = getattr(mj.mjtIntegrator, f"mjINT_{options.integrator.upper()}")
    option.cone = getattr(mj.mjtCone, f"mjCONE_{options.cone.upper()}")
    option.iterations = options.iterations
    option.tolerance = options.tolerance
    option.impratio = options.impratio
    option.noslip_iterations = options.noslip_iterations
    # a bad acceleration must surface as SimulationDiverged, not as a silent reset
    option.disableflags |= mj.mjtDisableBit.mjDSBL_AUTORESET
    if contact_model == "none":
        option.disableflags |= mj.mjtDisableBit.mjDSBL_CONTACT
    try:
        return spec.compile()
    except Exception as err:
        raise ConfigError(f"MuJoCo cannot compile the model: {err}", robot.name) from err


def _lock_joint(mj: ModuleType, spec: Any, robot: Robot, joint: Any) -> None:
    """Delete a joint Pinocchio's model locked, rotating its child body by the locked angle.

    The angle θ is read from the reduced Pinocchio model, where the parent and child links
    are frames of one rigid body: R_rel = R_origin · Rot(axis, θ), with R_origin the URDF
    joint origin as MuJoCo parsed it (the child body's quaternion).
    """
    pmodel = robot.model
    body = joint.parent
    parent = body.parent
    for name in (body.name, parent.name):
        if not pmodel.existFrame(name):
            raise ConfigError(
                f"joint {joint.name!r} is neither in the model nor locked between frames",
                robot.name,
            )
    data = pmodel.createData()
    pin.framesForwardKinematics(pmodel, data, pin.neutral(pmodel))
    rel = (
        data.oMf[pmodel.getFrameId(parent.name)].inverse() * data.oMf[pmodel.getFrameId(body.name)]
    )
    origin = np.zeros(9)
    mj.mju_quat2Mat(origin, np.asarray(body.quat, dtype=float))
    axis = np.asarray(joint.axis, dtype=float)
    axis = axis / np.linalg.norm(axis)
    theta = float(axis @ pin.log3(origin.reshape(3, 3).T @ rel.rotation))
    turn, quat = np.zeros(4), np.zeros(4)
    mj.mju_axisAngle2Quat(turn, axis, theta)
    mj.mju_mulQuat(quat, np.asarray(body.quat, dtype=float), turn)
    body.quat = quat
    spec.delete(joint)


def _add_sole(
    mj: ModuleType,
    spec: Any,
    robot: Robot,
    contact: ContactSurface,
    collides: bool,
    options: MujocoOptions,
) -> None:
    """A massless box whose bottom face is the sole rectangle (contact frame, z = 0)."""
    body_name, placement = _spec_anchor(spec, robot, contact.frame_id)
    body = spec.body(body_name) if body_name else spec.worldbody
    (x0, x1), (y0, y1) = contact.x_range, contact.y_range
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, SOLE_HALF_THICKNESS])
    quat = pin.Quaternion(placement.rotation).coeffs()  # (x, y, z, w)
    mu = contact.friction if options.friction is None else options.friction
    body.add_geom(
        name=f"wbc_sole_{contact.name}",
        type=mj.mjtGeom.mjGEOM_BOX,
        size=[(x1 - x0) / 2, (y1 - y0) / 2, SOLE_HALF_THICKNESS],
        pos=list(placement.act(centre)),
        quat=[quat[3], quat[0], quat[1], quat[2]],
        contype=1 if collides else 0,
        conaffinity=0,  # soles never touch each other
        condim=options.condim,
        priority=1,  # the sole's friction and softness rule its contacts with the ground
        friction=[float(mu), float(contact.torsional_friction), 1e-4],
        solref=list(options.solref),
        solimp=list(options.solimp),
        mass=0.0,
        density=0.0,
    )


def _spec_anchor(spec: Any, robot: Robot, frame_id: int) -> tuple[str, pin.SE3]:
    """(spec body name, "" for the world; placement of the frame in it) of a Pinocchio frame."""
    pmodel = robot.model
    frame = pmodel.frames[frame_id]
    if frame.type == pin.FrameType.BODY and spec.body(frame.name) is not None:
        return frame.name, pin.SE3.Identity()
    joint = int(frame.parentJoint)
    if joint == 0:
        return "", frame.placement
    return spec.joint(pmodel.names[joint]).parent.name, frame.placement


def frame_anchor(mj: ModuleType, model: Any, robot: Robot, frame_id: int) -> tuple[int, pin.SE3]:
    """(MuJoCo body id, placement of the Pinocchio frame ``frame_id`` in that body).

    A link's frame is the body of the same name (every link is a body: ``fusestatic`` off);
    any other frame is placed, as in Pinocchio, in the body of its parent joint (the free
    joint carries Pinocchio's root joint name).
    """
    pmodel = robot.model
    frame = pmodel.frames[frame_id]
    body = mj.mj_name2id(model, mj.mjtObj.mjOBJ_BODY, frame.name)
    if frame.type == pin.FrameType.BODY and body >= 0:
        return int(body), pin.SE3.Identity()
    joint = int(frame.parentJoint)
    if joint == 0:
        return 0, frame.placement
    jnt = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, pmodel.names[joint])
    return int(model.jnt_bodyid[jnt]), frame.placement


class StateMap:
    """Pinocchio ↔ MuJoCo state and force conventions (see the module docstring).

    Args:
        robot: The robot (its Pinocchio model defines q, v).
        mj: The :mod:`mujoco` module.
        model: The compiled ``MjModel``.

    Raises:
        ConfigError: A joint of the Pinocchio model is missing in MuJoCo's.
    """

    def __init__(self, robot: Robot, mj: ModuleType, model: Any) -> None:
        self._mj = mj
        pmodel = robot.model
        self.floating = robot.floating_base
        self.nv = int(pmodel.nv)
        pq, pv, mq, mv = [], [], [], []
        for jid in range(2 if self.floating else 1, pmodel.njoints):
            name = pmodel.names[jid]
            jnt = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, name)
            if jnt < 0:
                raise ConfigError(f"joint {name!r} is missing in the MuJoCo model", robot.name)
            pq.append(pmodel.joints[jid].idx_q)
            pv.append(pmodel.joints[jid].idx_v)
            mq.append(model.jnt_qposadr[jnt])
            mv.append(model.jnt_dofadr[jnt])
        #: Joint addresses: Pinocchio's q/v indices and MuJoCo's qpos/qvel ones, pairwise.
        self.pin_q, self.pin_v = np.array(pq, dtype=int), np.array(pv, dtype=int)
        self.mj_q, self.mj_v = np.array(mq, dtype=int), np.array(mv, dtype=int)
        # the same as slices where both orders agree (the common case: a faster copy)
        self._q_pair = _contiguous(self.pin_q, self.mj_q)
        self._v_pair = _contiguous(self.pin_v, self.mj_v)
        self.base_q = self.base_v = 0
        if self.floating:
            free = mj.mj_name2id(model, mj.mjtObj.mjOBJ_JOINT, pmodel.names[1])
            self.base_q = int(model.jnt_qposadr[free])
            self.base_v = int(model.jnt_dofadr[free])
        self._rot = np.zeros(9)
        self._vec, self._inverse = np.zeros(3), np.zeros(4)

    def rotation(self, qpos: np.ndarray) -> np.ndarray:
        """Base rotation R (world ← root), shape (3, 3), from MuJoCo's qpos (identity if fixed)."""
        if not self.floating:
            return np.eye(3)
        a = self.base_q
        return self._rotation(qpos[a + 3 : a + 7])

    def _rotation(self, wxyz: np.ndarray) -> np.ndarray:
        self._mj.mju_quat2Mat(self._rot, wxyz / math.sqrt(wxyz @ wxyz))
        return self._rot.reshape(3, 3).copy()

    def to_mujoco(self, q: np.ndarray, v: np.ndarray, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Write Pinocchio's q (nq,), v (nv,) into MuJoCo's qpos and qvel (in place)."""
        (pin_q, mj_q), (pin_v, mj_v) = self._q_pair, self._v_pair
        qpos[mj_q] = q[pin_q]
        qvel[mj_v] = v[pin_v]
        if self.floating:
            a, b = self.base_q, self.base_v
            qpos[a : a + 3] = q[0:3]
            qpos[a + 3] = q[6]  # (x, y, z, w) → (w, x, y, z)
            qpos[a + 4 : a + 7] = q[3:6]
            wxyz = qpos[a + 3 : a + 7]
            unit = wxyz / math.sqrt(wxyz @ wxyz)
            self._mj.mju_rotVecQuat(self._vec, v[0:3], unit)  # LOCAL → world: R v
            qvel[b : b + 3] = self._vec
            qvel[b + 3 : b + 6] = v[3:6]  # LOCAL in both

    def from_mujoco(self, qpos: np.ndarray, qvel: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pinocchio's (q (nq,), v (nv,)) from MuJoCo's qpos and qvel."""
        (pin_q, mj_q), (pin_v, mj_v) = self._q_pair, self._v_pair
        q = np.empty(len(qpos))
        v = np.empty(self.nv)
        q[pin_q] = qpos[mj_q]
        v[pin_v] = qvel[mj_v]
        if self.floating:
            a, b = self.base_q, self.base_v
            wxyz = qpos[a + 3 : a + 7]
            quat = wxyz / math.sqrt(wxyz @ wxyz)
            q[0:3] = qpos[a : a + 3]
            q[3:6] = quat[1:4]
            q[6] = quat[0]
            self._mj.mju_negQuat(self._inverse, quat)
            self._mj.mju_rotVecQuat(self._vec, qvel[b : b + 3], self._inverse)  # Rᵀ v: LOCAL
            v[0:3] = self._vec
            v[3:6] = qvel[b + 3 : b + 6]
        return q, v

    def velocity_map(self, qpos: np.ndarray) -> np.ndarray:
        """T, shape (nv, nv), with qvel = T v; orthogonal, so also τ_mj = T τ."""
        t = np.zeros((self.nv, self.nv))
        t[self.mj_v, self.pin_v] = 1.0
        if self.floating:
            b = self.base_v
            t[b : b + 3, 0:3] = self.rotation(qpos)
            t[b + 3 : b + 6, 3:6] = np.eye(3)
        return t

    def velocity_map_drift(self, qpos: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Ṫ v, shape (nv,) in MuJoCo's dof order: (R (ω × v_lin), 0) on the base, 0 elsewhere."""
        out = np.zeros(self.nv)
        if self.floating:
            b = self.base_v
            out[b : b + 3] = self.rotation(qpos) @ np.cross(v[3:6], v[0:3])
        return out


def _contiguous(a: np.ndarray, b: np.ndarray) -> tuple[Any, Any]:
    """(a, b) as two slices if both are ranges of consecutive indices, else as they are."""
    if (
        len(a)
        and np.array_equal(np.diff(a), np.ones(len(a) - 1))
        and np.array_equal(np.diff(b), np.ones(len(b) - 1))
    ):
        return slice(int(a[0]), int(a[-1]) + 1), slice(int(b[0]), int(b[-1]) + 1)
    return a, b
