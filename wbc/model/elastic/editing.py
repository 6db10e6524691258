"""Editing an existing URDF: series-elastic joints and flexible links added to it."""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np

from ...exceptions import (
    ConfigError,
    InvalidParameter,
    JointNotFound,
    LinkNotFound,
)
from ..annotations import ElasticParams
from ..urdf import edit_urdf
from .lumping import (
    _PASSIVE_LIMIT,
    _beam_axes,
    _beam_beta,
    _Body,
    _Joint,
    _lumped_chain,
    _rod_shares,
    _segment_spans,
    _Share,
    _spread_shares,
    _tip_share,
)

if TYPE_CHECKING:
    import yourdfpy

    from .additions import FlexibleLink, SeriesElastic


def _origin(joint: yourdfpy.Joint) -> np.ndarray:
    """The joint's placement in its parent link, shape (4, 4) (identity when absent)."""
    return np.eye(4) if joint.origin is None else np.asarray(joint.origin, dtype=float)


def _link_inertial(link: yourdfpy.Link) -> _Share:
    """Mass, CoM and inertia about the CoM of a URDF link, in the link frame."""
    inertial = link.inertial
    if inertial is None:
        return 0.0, np.zeros(3), np.zeros((3, 3))
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin, dtype=float)
    rotation = origin[:3, :3]
    tensor = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia)
    return float(inertial.mass or 0.0), origin[:3, 3].copy(), rotation @ tensor @ rotation.T


def apply_series_elastic(robot: yourdfpy.Robot, add: SeriesElastic) -> dict[str, ElasticParams]:
    """Make ``add.joint`` series-elastic in ``robot`` (see :class:`SeriesElastic`)."""
    joints = {j.name: j for j in robot.joints}
    links = {link.name for link in robot.links}
    joint = joints.get(add.joint)
    if joint is None:
        raise JointNotFound(add.joint, joints)
    if joint.type not in ("revolute", "continuous"):
        raise InvalidParameter(
            "joint", add.joint, f"is a {joint.type} joint; series elasticity needs a revolute one"
        )
    rotor, passive = f"{add.joint}_rotor", add.elastic_joint
    if passive in joints or rotor in links:
        raise InvalidParameter("joint", add.joint, "already has a series-elastic joint")
    if not joint.child:
        raise ConfigError(f"joint {add.joint!r} has no <child>")
    link_side = joint.child
    joint.child = rotor
    axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.asarray(joint.axis, float)
    robot.links.append(_Body(rotor, 0.0, np.zeros(3), add.rotor_inertia * np.eye(3)).link())
    new = _Joint(passive, "revolute", rotor, link_side, np.zeros(3), axis=axis)
    new.limit = _PASSIVE_LIMIT
    robot.joints.append(new.joint())
    return {passive: ElasticParams(add.stiffness, add.damping, 0.0)}


def _bending_axes(add: FlexibleLink, u: np.ndarray, child_axis: np.ndarray) -> list[np.ndarray]:
    if add.axis is not None:
        first = np.asarray(add.axis, dtype=float)
        first = first / np.linalg.norm(first)
        if abs(float(first @ u)) > 1e-6:
            raise InvalidParameter(
                "axis", add.axis, f"must be perpendicular to the link axis {u.round(6).tolist()}"
            )
    else:
        first = child_axis - float(child_axis @ u) * u
        if np.linalg.norm(first) < 1e-6:
            first = np.eye(3)[int(np.argmin(np.abs(u)))]
            first = first - float(first @ u) * u
        first = first / np.linalg.norm(first)
    return [first, np.cross(u, first)]


def apply_flexible_link(robot: yourdfpy.Robot, add: FlexibleLink) -> dict[str, ElasticParams]:
    """Split ``add.link`` of ``robot`` into lumped segments (see :class:`FlexibleLink`)."""
    links = {link.name: link for link in robot.links}
    link = links.get(add.link)
    if link is None:
        raise LinkNotFound(add.link, links)
    children = [j for j in robot.joints if j.parent == add.link]
    movable = [j for j in children if j.type != "fixed"]
    if len(movable) != 1:
        names = [j.name for j in movable]
        raise InvalidParameter(
            "link", add.link, f"must have exactly one movable child joint; it has {names}"
        )
    child = movable[0]
    placement = _origin(child)
    xyz = placement[:3, 3]
    length = float(np.linalg.norm(xyz))
    if length < 1e-9:
        raise InvalidParameter(
            "link", add.link, "its child joint sits at the link origin: no length to split"
        )
    u = xyz / length
    axis = np.array([1.0, 0.0, 0.0]) if child.axis is None else np.asarray(child.axis, float)
    child_axis = placement[:3, :3] @ axis
    bend = _bending_axes(add, u, child_axis)
    n = add.segments
    if add.beam is not None:
        beam = add.beam
        if abs(beam.length - length) > 1e-6 * max(1.0, length):
            raise InvalidParameter(
                "beam.length", beam.length, f"must equal the length of {add.link!r}, {length!r} m"
            )
        axes = _beam_axes(beam, bend, u)
        beta = _beam_beta(beam, n)
        shares = _rod_shares(u, beam.mass_per_length, beam.polar_inertia_per_length or 0.0)
        tip = _tip_share(beam, u)
    else:
        ei = add.EI if isinstance(add.EI, tuple) else (float(add.EI or 0.0),)
        axes = [(("bend", "bend2")[i], bend[i], e) for i, e in enumerate(ei)]
        if add.GJ is not None:
            axes.append(("twist", u, float(add.GJ)))
        beta = float(add.rayleigh_beta)
        mass, com, inertia = _link_inertial(link)
        if mass <= 0.0:
            raise InvalidParameter("link", add.link, "has no mass to spread: give a beam")
        shares = _spread_shares(u, length, mass, com, inertia)
        tip = None
    prefix = add.link
    taken = set(links) | {j.name for j in robot.joints}
    piece0, bodies, joints, params, _, _ = _lumped_chain(
        prefix, add.link, u, length, n, axes, beta, shares, tip
    )
    clash = sorted(taken & ({b.name for b in bodies} | {j.name for j in joints}))
    if clash:
        raise InvalidParameter("link", add.link, f"the new names {clash} are already used")
    link.inertial = _Body(add.link, *piece0).inertial()
    robot.links.extend(body.link() for body in bodies)
    robot.joints.extend(joint.joint() for joint in joints)
    s, _ = _segment_spans(length, n)
    body_names = [add.link, *(f"{prefix}_seg{i}" for i in range(1, n + 1))]
    body_s = [0.0, *s.tolist()]
    for joint in children:  # re-hang the child joint and the fixed frames further out
        origin = _origin(joint)
        if joint is child:
            index = n
        else:
            along = float(origin[:3, 3] @ u)
            index = max(i for i, si in enumerate(body_s) if si <= along + 1e-12)
        if index == 0:
            continue
        joint.parent = body_names[index]
        origin[:3, 3] = origin[:3, 3] - body_s[index] * u
        joint.origin = origin
    return params


def add_elasticity(urdf: str, additions: Sequence[SeriesElastic | FlexibleLink]) -> str:
    """Apply elastic additions (series-elastic joints, flexible links) to URDF text.

    The URDF is read with yourdfpy (links, joints, materials and mesh file names survive;
    comments and extensions Pinocchio does not read, such as ``<gazebo>``, do not), each
    addition edits it in turn, and it is written back at full precision with its
    ``<wbc:elastic>`` annotations, old and new, so that :func:`wbc.model.loading.build_robot`
    marks the passive joints (:func:`wbc.model.urdf.edit_urdf`).

    Args:
        urdf: URDF XML text.
        additions: :class:`SeriesElastic` and :class:`FlexibleLink` items.

    Returns:
        The new URDF text.

    Raises:
        JointNotFound: A :class:`SeriesElastic` names a joint not in the URDF.
        LinkNotFound: A :class:`FlexibleLink` names a link not in the URDF.
        InvalidParameter: An addition is of an unknown type, or does not fit the link/joint.
        ConfigError: The URDF is not valid XML.
    """
    return edit_urdf(urdf, additions)
