"""Mirror images of postures across the robot's sagittal plane (world xz-plane at standing).

A posture declared for the left foot gives the right foot's by reflection
S = diag(1, −1, 1) of the world (the robot stands facing +x, its sagittal plane is y = 0):

* names: a joint whose name starts with the left prefix (``"l_"`` on iCub, ``"left_"`` on
  G1) maps to the joint with the right prefix in its place, and back; any other joint (torso,
  waist, neck) maps to itself;
* signs: a revolute joint turns about an axis ω (world frame), a pseudovector, whose mirror
  image is −S ω; the mirrored angle is q_m = s q with s = ω_m · (−S ω) = ±1, ω_m the axis of
  the mirrored joint. A pitch axis (along y) keeps its sign, a roll (x) or yaw (z) axis
  flips it, whatever the URDF's axis conventions on each side. (A prismatic joint's axis is a
  true vector: s = a_m · S a.)

The axes are read at a standing configuration of the model; a pair whose axes are not mirror
images to within 8° (|s| < 0.99) is refused, since the model is then not left–right symmetric.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, JointNotFound

_REFLECTION = np.diag([1.0, -1.0, 1.0])
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_MIN_ALIGNMENT = 0.99
"""|s| below this (axes more than ≈ 8° from mirror images) means the model is not symmetric."""


def mirror_joint_name(name: str, prefixes: Sequence[str]) -> str:
    """The name of the joint mirroring ``name``.

    Args:
        name: Joint name.
        prefixes: (left, right) name prefixes, e.g. ``("l_", "r_")``.

    Returns:
        ``name`` with its left prefix replaced by the right one, or the right by the left;
        ``name`` itself when it has neither.
    """
    left, right = prefixes
    if name.startswith(left):
        return right + name[len(left) :]
    if name.startswith(right):
        return left + name[len(right) :]
    return name


def mirror_signs(
    model: pin.Model, q: np.ndarray, joints: Sequence[str], prefixes: Sequence[str]
) -> dict[str, float]:
    """The sign s (±1) with which each joint's angle maps onto its mirror joint's.

    Args:
        model: Pinocchio model.
        q: A (left–right symmetric) configuration at which the axes are read, shape (nq,).
        joints: 1-DoF joints to mirror.
        prefixes: (left, right) name prefixes.

    Returns:
        joint name → s, such that the mirror posture has q[mirror(j)] = s q[j].

    Raises:
        JointNotFound: A joint or its mirror is not in the model.
        ConfigError: A joint has more than one degree of freedom, or the axes of a joint and
            its mirror are not mirror images (the model is not symmetric).
    """
    data = model.createData()
    pin.computeJointJacobians(model, data, q)

    def axis(joint: str) -> tuple[np.ndarray, bool]:
        if not model.existJointName(joint):
            raise JointNotFound(joint, list(model.names)[1:])
        jid = model.getJointId(joint)
        jmodel = model.joints[jid]
        if jmodel.nv != 1:
            raise ConfigError(f"mirror: joint {joint!r} has {jmodel.nv} degrees of freedom")
        column = pin.getJointJacobian(model, data, jid, _LWA)[:, jmodel.idx_v]
        revolute = bool(np.linalg.norm(column[3:]) > 0.5)
        return (column[3:] if revolute else column[:3]), revolute

    signs = {}
    for joint in joints:
        mirrored = mirror_joint_name(joint, prefixes)
        a, revolute = axis(joint)
        b, _ = axis(mirrored)
        image = -_REFLECTION @ a if revolute else _REFLECTION @ a
        s = float(b @ image)
        if abs(s) < _MIN_ALIGNMENT:
            raise ConfigError(
                f"mirror: the axes of {joint!r} {np.round(a, 3).tolist()} and {mirrored!r} "
                f"{np.round(b, 3).tolist()} are not mirror images across y = 0 "
                f"(s = {s:+.3f}): the model is not left-right symmetric"
            )
        signs[joint] = float(np.sign(s))
    return signs


def mirror_posture(
    model: pin.Model, q: np.ndarray, posture: Mapping[str, float], prefixes: Sequence[str]
) -> dict[str, float]:
    """The mirror image of a posture (joint name → angle [rad]) across the sagittal plane.

    Args:
        model: Pinocchio model.
        q: Symmetric configuration at which the joint axes are read (the two-feet standing
            configuration), shape (nq,).
        posture: Joint name → angle [rad] (or [m] for a prismatic joint).
        prefixes: (left, right) name prefixes, e.g. ``("l_", "r_")``.

    Returns:
        Mirrored joint name → s · angle (see :func:`mirror_signs`).
    """
    signs = mirror_signs(model, q, list(posture), prefixes)
    return {mirror_joint_name(j, prefixes): signs[j] * a for j, a in posture.items()}
