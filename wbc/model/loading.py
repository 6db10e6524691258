"""Build :class:`Robot` objects from the registry or from URDF text."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import (
    ConfigError,
    FrameNotFound,
    InvalidParameter,
    JointNotFound,
    LinkNotFound,
    ResourceNotFound,
)
from .annotations import read_annotations
from .mirror import mirror_joint_name, mirror_posture
from .registry import ContactSpec, FrameSpec, read_robot_spec, robot_spec
from .robot import ContactSurface, ElasticJoint, Robot
from .standing import compute_standing_configuration, preload_elastic_joints, with_posture
from .urdf import edit_urdf
from .urdf_physics import check_link_inertias


def load_robot(
    name: str | None = None,
    *,
    path: str | Path | None = None,
    locked_joints: Iterable[str] = (),
    elastic: Sequence[Any] = (),
    geometry: bool = True,
    preload_springs: bool = False,
) -> Robot:
    """Load a robot declared in ``robots/``.

    Args:
        name: Registry name, e.g. ``"icub"`` or ``"talos"`` (see :func:`wbc.list_robots`).
            A name is a registry key, never a file: a path is refused.
        path: Instead of ``name``, a robot declaration file in the ``robots/*.toml`` format.
        locked_joints: Joints to lock at their standing value, on top of the declared ones.
        elastic: Elastic additions, e.g.
            ``[wbc.elastic.SeriesElastic("l_ankle_pitch", stiffness=5000.0)]`` or
            ``[wbc.elastic.FlexibleLink("l_upper_arm", beam, segments=4)]``.
        geometry: Load the visual and collision meshes (needed for visualization only).
        preload_springs: Deflect the elastic joints of the standing configurations so their
            springs carry the standing load (static equilibrium); default: springs at rest.

    Returns:
        The robot, with ``q0`` (both soles flat on z = 0, CoM over the support polygon) and,
        for robots with two feet, ``q0_one_foot`` (standing on either sole, CoM over its
        centre, the other foot lifted; ``q0_left_foot`` is the first).

    Raises:
        RobotNotFound: Unknown name (the message lists the declared robots).
        InvalidParameter: Both or neither of ``name`` and ``path``.
        ConfigError: The declaration file is malformed; a link's mass or inertia is not
            physical (see :mod:`wbc.model.urdf_physics`).
        JointNotFound: A locked joint or elastic addition names a joint not in the model.
        ResourceNotFound: The URDF or SRDF is missing.
    """
    if (name is None) == (path is None):
        raise InvalidParameter(
            "name/path", (name, path), "give a registry name or a declaration file, not both"
        )
    spec = read_robot_spec(path) if path is not None else robot_spec(str(name))
    urdf_file = spec.urdf_path
    if not urdf_file.is_file():
        raise ResourceNotFound(urdf_file, f"declared by {spec.file}")
    xml = urdf_file.read_text()
    check_link_inertias(xml, str(urdf_file))  # the file as declared, before any addition
    if elastic:
        xml = edit_urdf(xml, elastic)
    srdf = spec.srdf_path
    if srdf is not None and not srdf.is_file():
        raise ResourceNotFound(srdf, f"declared by {spec.file}")
    return build_robot(
        xml,
        name=spec.name,
        floating_base=spec.floating_base,
        contacts=spec.contacts,
        locked_joints=(*spec.locked_joints, *locked_joints),
        srdf=srdf,
        standing_state=spec.standing_state,
        swing_foot_lift=spec.swing_foot_lift,
        one_foot_posture={j: np.deg2rad(a) for j, a in spec.one_foot_posture_deg.items()},
        package_dirs=spec.package_dirs,
        geometry=geometry,
        preload_springs=preload_springs,
        check_inertias=False,  # done above: a FlexibleLink's lumped segments are no rigid body
        gain_presets=spec.gains,
        joint_groups=spec.joint_groups,
        contact_legs=spec.contact_legs,
        frames=spec.frames,
        standing_posture={j: np.deg2rad(a) for j, a in spec.standing_posture_deg.items()},
        mirror_prefixes=spec.mirror_prefixes,
    )


def build_robot(
    urdf: str,
    *,
    name: str,
    floating_base: bool,
    contacts: Sequence[ContactSpec] = (),
    locked_joints: Iterable[str] = (),
    srdf: Path | None = None,
    standing_state: str = "",
    q_reference: np.ndarray | None = None,
    swing_foot_lift: float = 0.03,
    one_foot_posture: Mapping[str, float] | None = None,
    package_dirs: Sequence[str] = (),
    geometry: bool = True,
    preload_springs: bool = False,
    check_inertias: bool = True,
    gain_presets: Mapping[str, Any] | None = None,
    joint_groups: Mapping[str, Sequence[str]] | None = None,
    contact_legs: Mapping[str, str] | None = None,
    frames: Sequence[FrameSpec] = (),
    standing_posture: Mapping[str, float] | None = None,
    mirror_prefixes: Sequence[str] = (),
) -> Robot:
    """Build a :class:`Robot` from URDF text (elastic annotations included).

    Args:
        urdf: URDF XML text; ``<wbc:elastic .../>`` elements mark passive joints
            (see :mod:`wbc.model.elastic`).
        name: Name given to the robot.
        floating_base: Add a free-flyer root joint.
        contacts: Contact surfaces; their frames must exist.
        locked_joints: Joints to lock at their reference value.
        srdf: SRDF file with the reference configuration ``standing_state``.
        standing_state: Name of the SRDF group state, e.g. ``"half_sitting"``.
        q_reference: Reference configuration of the full model (instead of the SRDF).
        swing_foot_lift: Height of the lifted foot in the one-foot configuration [m], both
            soles held flat (used when ``one_foot_posture`` is not given).
        one_foot_posture: Reference posture of the one-foot configuration on the first
            contact, joint name → angle [rad]. The configuration on the first contact is then
            the one closest to it with that sole flat and the CoM over its centre; the swing
            foot is left where the posture puts it, and must clear the ground. Locked joints
            named here are ignored. On the second contact the posture is its mirror image
            (with ``mirror_prefixes``; without, no one-foot configuration on the second
            contact). Without a posture, each one-foot configuration has both soles flat, the
            swing one ``swing_foot_lift`` above the ground.
        package_dirs: Folders against which ``package://`` URIs resolve.
        geometry: Load visual and collision geometry.
        preload_springs: Deflect the elastic joints of the standing configurations so that
            their springs carry the standing load (see
            :func:`wbc.model.standing.preload_elastic_joints`).
        check_inertias: Check every link's mass and inertia first
            (:func:`wbc.model.urdf_physics.check_link_inertias`).
        gain_presets: Gain presets declared for the robot.
        joint_groups: Named groups of joints used by the gain presets.
        contact_legs: The joint group carrying each contact.
        frames: Frames to add to the URDF's links (e.g. soles), before locking.
        standing_posture: Joint name → angle [rad] set on the reference configuration (the
            SRDF state or the neutral one) before the standing solver makes it exact.
        mirror_prefixes: (left, right) joint-name prefixes of the mirror rule
            (:mod:`wbc.model.mirror`).

    Raises:
        JointNotFound: A locked joint is not in the model.
        FrameNotFound: A contact frame is not in the model.
        ConfigError: The URDF cannot be parsed, has a link whose mass or inertia is not
            physical (naming the link), has joints wbc does not support, a declared frame
            exists already, or the one-foot posture puts the swing foot into the ground.
        LinkNotFound: A declared frame's parent link is not in the URDF.
    """
    if check_inertias:
        check_link_inertias(urdf, name)
    try:
        if floating_base:
            model = pin.buildModelFromXML(urdf, pin.JointModelFreeFlyer())
        else:
            model = pin.buildModelFromXML(urdf)
    except (RuntimeError, ValueError) as err:
        raise ConfigError(f"Pinocchio cannot parse the URDF: {err}", where=name) from err
    for frame in frames:
        _add_frame(model, frame, name)
    geoms: list[Any] = []
    if geometry:
        for kind in (pin.GeometryType.VISUAL, pin.GeometryType.COLLISION):
            try:
                geoms.append(
                    pin.buildGeomFromUrdfString(model, urdf, kind, package_dirs=list(package_dirs))
                )
            except (RuntimeError, ValueError) as err:
                raise ResourceNotFound(f"meshes of {name}", str(err)) from err

    if q_reference is None:
        q_reference = pin.neutral(model)
        if srdf is not None:
            pin.loadReferenceConfigurations(model, str(srdf), False)
            if standing_state:
                if standing_state not in model.referenceConfigurations:
                    raise ConfigError(
                        f"SRDF has no group state {standing_state!r}; it has "
                        f"{sorted(model.referenceConfigurations.keys())}",
                        where=str(srdf),
                    )
                q_reference = np.array(model.referenceConfigurations[standing_state])
    q_reference = np.asarray(q_reference, dtype=float)
    if standing_posture:
        q_reference = with_posture(model, q_reference, standing_posture, set(), "standing")

    lock_names = list(dict.fromkeys(locked_joints))
    lock_ids = []
    for joint in lock_names:
        if not model.existJointName(joint):
            raise JointNotFound(joint, list(model.names)[1:])
        lock_ids.append(model.getJointId(joint))
    if lock_ids:
        full = model
        if geoms:
            model, geoms = pin.buildReducedModel(full, geoms, lock_ids, q_reference)
        else:
            model = pin.buildReducedModel(full, lock_ids, q_reference)
        q_reference = q_reference[_kept_configuration_indices(full, lock_ids)]

    annotations = read_annotations(urdf)
    elastic_joints = []
    for joint, params in annotations.items():
        if joint in lock_names:
            continue
        if not model.existJointName(joint):
            raise JointNotFound(joint, list(model.names)[1:])
        jid = model.getJointId(joint)
        jmodel = model.joints[jid]
        if jmodel.nq != 1 or jmodel.nv != 1:
            raise ConfigError(f"elastic joint {joint!r} must have one degree of freedom", name)
        elastic_joints.append(
            ElasticJoint(
                name=joint,
                joint_id=int(jid),
                idx_q=int(jmodel.idx_q),
                idx_v=int(jmodel.idx_v),
                stiffness=params.stiffness,
                damping=params.damping,
                rest=params.rest,
            )
        )
    elastic_joints.sort(key=lambda e: e.idx_v)
    elastic_names = {e.name for e in elastic_joints}

    actuated = []
    first = 2 if floating_base else 1
    for jid in range(first, model.njoints):
        jmodel = model.joints[jid]
        joint = model.names[jid]
        if joint in elastic_names:
            continue
        if jmodel.nq != 1 or jmodel.nv != 1:
            raise ConfigError(
                f"joint {joint!r} ({jmodel.shortname()}) is not supported: wbc handles "
                "1-DoF revolute and prismatic joints below the root",
                name,
            )
        actuated.append(joint)

    surfaces = {}
    for c in contacts:
        if not model.existFrame(c.frame):
            raise FrameNotFound(c.frame, [f.name for f in model.frames])
        surfaces[c.name] = ContactSurface(
            name=c.name,
            frame=c.frame,
            frame_id=int(model.getFrameId(c.frame)),
            x_range=c.x,
            y_range=c.y,
            friction=c.friction,
            torsional_friction=c.torsional_friction,
        )

    v_idx = np.array([model.joints[model.getJointId(j)].idx_v for j in actuated], dtype=int)
    torque_limits = np.array(model.effortLimit)[v_idx] if len(v_idx) else np.zeros(0)
    for e in elastic_joints:  # start the passive joints at rest
        q_reference[e.idx_q] = e.rest

    q0 = q_reference.copy()
    feet = list(surfaces.values())
    frozen = [e.idx_v for e in elastic_joints]
    one_foot: dict[str, np.ndarray] = {}
    if floating_base and len(feet) >= 1:
        q0 = compute_standing_configuration(
            model, q_reference, feet, [0.0] * len(feet), list(range(len(feet))), frozen
        )
        # the one-foot configurations: both soles flat (the swing one lifted), or a declared
        # posture (mirrored for the second foot) with the stance sole flat only
        if len(feet) == 2:
            left = {j: a for j, a in (one_foot_posture or {}).items() if j not in lock_names}
            stances: list[tuple[int, dict[str, float]]] = [(0, left)]
            if not one_foot_posture:
                stances.append((1, {}))
            elif mirror_prefixes:  # joints whose mirror is locked keep their standing value
                kept = {
                    j: a
                    for j, a in left.items()
                    if mirror_joint_name(j, mirror_prefixes) not in lock_names
                }
                stances.append((1, mirror_posture(model, q0, kept, mirror_prefixes)))
            for stance, posture in stances:
                order = [feet[stance], feet[1 - stance]]
                q_one = with_posture(model, q0, posture, elastic_names)
                one_foot[order[0].name] = compute_standing_configuration(
                    model,
                    q_one,
                    *_one_foot_tasks(order, one_foot_posture, swing_foot_lift),
                    [0],
                    frozen,
                )
        if elastic_joints and preload_springs:  # springs deflected to carry the load
            springs = [(e.idx_q, e.idx_v, e.stiffness, e.rest) for e in elastic_joints]
            both = list(range(len(feet)))
            q0 = preload_elastic_joints(model, q0, springs, feet, [0.0] * len(feet), both, both)
            for stance_name, q_one in one_foot.items():
                order = sorted(feet, key=lambda f: f.name != stance_name)
                one_feet, one_heights = _one_foot_tasks(order, one_foot_posture, swing_foot_lift)
                one_foot[stance_name] = preload_elastic_joints(
                    model, q_one, springs, one_feet, one_heights, [0], [0]
                )
        if one_foot_posture:
            for stance_name, q_one in one_foot.items():
                swing = next(f for f in feet if f.name != stance_name)
                _check_swing_clearance(model, q_one, swing, name)
    robot = Robot(
        name=name,
        model=model,
        visual_model=geoms[0] if geoms else None,
        collision_model=geoms[1] if geoms else None,
        contacts=surfaces,
        actuated_joints=tuple(actuated),
        elastic_joints=tuple(elastic_joints),
        torque_limits=torque_limits,
        q0=q0,
        q0_left_foot=one_foot.get(feet[0].name) if feet else None,
        floating_base=floating_base,
        urdf=urdf,
        package_dirs=tuple(package_dirs),
        gain_presets=dict(gain_presets or {}),
        joint_groups={k: tuple(v) for k, v in (joint_groups or {}).items()},
        contact_legs=dict(contact_legs or {}),
        q0_one_foot=one_foot,
    )
    return robot


def _one_foot_tasks(
    order: Sequence[ContactSurface], posture: Mapping[str, float] | None, lift: float
) -> tuple[list[ContactSurface], list[float]]:
    """Soles held flat and their heights [m] when standing on ``order[0]``."""
    if posture:
        return [order[0]], [0.0]
    return [order[0], order[1]], [0.0, lift]


def _add_frame(model: pin.Model, frame: FrameSpec, robot: str) -> None:
    """Add a declared frame on a link of the model (an OP_FRAME at the given placement)."""
    if model.existFrame(frame.name):
        raise ConfigError(f"declared frame {frame.name!r} exists in the URDF already", robot)
    if not model.existBodyName(frame.parent):
        links = [f.name for f in model.frames if f.type == pin.FrameType.BODY]
        raise LinkNotFound(frame.parent, links)
    parent = model.getFrameId(frame.parent, pin.FrameType.BODY)
    body = model.frames[parent]
    placement = body.placement * pin.SE3(
        pin.rpy.rpyToMatrix(np.array(frame.rpy)), np.array(frame.xyz)
    )
    model.addFrame(
        pin.Frame(frame.name, body.parentJoint, parent, placement, pin.FrameType.OP_FRAME)
    )


def _check_swing_clearance(
    model: pin.Model, q: np.ndarray, swing: ContactSurface, name: str, margin: float = 0.01
) -> None:
    """Refuse a one-foot configuration whose swing sole is less than ``margin`` [m] above z = 0."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    placement = data.oMf[swing.frame_id]
    corners = placement.translation[:, None] + placement.rotation @ swing.corners().T
    lowest = float(corners[2].min())
    if lowest < margin:
        raise ConfigError(
            f"the one-foot posture puts the lowest corner of {swing.name!r} at "
            f"z = {lowest * 1e3:.1f} mm (at least {margin * 1e3:.0f} mm above the ground "
            "needed): bend the swing leg more",
            name,
        )


def _kept_configuration_indices(full: pin.Model, lock_ids: Sequence[int]) -> np.ndarray:
    """Configuration indices of the full model that survive locking ``lock_ids``."""
    drop: set[int] = set()
    for jid in lock_ids:
        j = full.joints[jid]
        drop.update(range(j.idx_q, j.idx_q + j.nq))
    return np.array([i for i in range(full.nq) if i not in drop], dtype=int)
