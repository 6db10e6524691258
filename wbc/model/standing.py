"""Standing configurations: soles flat on the ground plane z = 0, CoM over the support.

A small hierarchical inverse kinematics on :class:`wbc.model.inverse_kinematics.GaussNewtonIK`:
the equality tasks (each sole flat at its height, :class:`SoleFlatTask`; the CoM's ground
projection at a target point, :class:`ComOverSupportTask`) are met exactly, and among the
configurations that meet them the one closest to a reference posture (the SRDF
``half_sitting``) is taken, by Gauss–Newton steps ``dq = dq_post + J⁺ (−e − J dq_post)`` on
the configuration manifold (SVD pseudo-inverse, steps at most 0.2 long).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, ConvergenceError, JointNotFound
from .inverse_kinematics import GaussNewtonIK
from .robot import ContactSurface, Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_UP = np.array([0.0, 0.0, 1.0])


class SoleFlatTask:
    """A sole flat at a height: its x and y axes horizontal, its origin at z = height.

    e = [a_x · e_z; a_y · e_z; z − height] (a_x, a_y the sole axes in the world frame) [-, -,
    m], with Jacobian rows (a × e_z)ᵀ J_ω and the z row of J_v (LOCAL_WORLD_ALIGNED).

    Args:
        foot: The contact surface.
        height: Height of the sole origin above z = 0 [m].
    """

    dim = 3
    weight = 1.0
    priority = 0

    def __init__(self, foot: ContactSurface, height: float) -> None:
        self.frame_id = foot.frame_id
        self.height = float(height)

    def compute(self, model: pin.Model, data: pin.Data, err: np.ndarray, jac: np.ndarray) -> None:
        """Write e, shape (3,), and J, shape (3, nv)."""
        placement = data.oMf[self.frame_id]
        frame_jac = pin.getFrameJacobian(model, data, self.frame_id, _LWA)
        rot = placement.rotation
        for axis in (0, 1):  # sole x and y axes horizontal
            a = rot[:, axis]
            err[axis] = a[2]
            jac[axis] = np.cross(a, _UP) @ frame_jac[3:]
        err[2] = placement.translation[2] - self.height
        jac[2] = frame_jac[2]


class ComOverSupportTask:
    """The CoM's ground projection at the mean of some soles' centres (world x, y) [m].

    e = (x_com − c̄)_{x,y}, c̄ = mean of the sole centres p_f + R_f c_f (c_f the centre in the
    sole frame), J = (J_com − mean of J_v,f − [R_f c_f]_× J_ω,f)_{x,y} (LOCAL_WORLD_ALIGNED).

    Args:
        feet: The soles whose centres are averaged.
    """

    dim = 2
    weight = 1.0
    priority = 0

    def __init__(self, feet: Sequence[ContactSurface]) -> None:
        self.feet = list(feet)

    def compute(self, model: pin.Model, data: pin.Data, err: np.ndarray, jac: np.ndarray) -> None:
        """Write e, shape (2,), and J, shape (2, nv)."""
        centres = []
        centre_jacobians = []
        for foot in self.feet:
            placement = data.oMf[foot.frame_id]
            frame_jac = pin.getFrameJacobian(model, data, foot.frame_id, _LWA)
            offset = placement.rotation @ foot.center
            centres.append(placement.translation + offset)
            centre_jacobians.append(frame_jac[:3] - pin.skew(offset) @ frame_jac[3:])
        target = np.mean(centres, axis=0)
        j_target = np.mean(centre_jacobians, axis=0)
        # x_com summed again over data's joint placements (no forward kinematics): it differs
        # from jacobianCenterOfMass's data.com[0] by an ulp, and the standing configurations
        # have always been solved with this one (kept bit for bit: q0 feeds everything).
        com = pin.centerOfMass(model, data, pin.KinematicLevel.POSITION, False)
        j_com = data.Jcom
        for axis in (0, 1):
            err[axis] = com[axis] - target[axis]
            jac[axis] = j_com[axis] - j_target[axis]


def compute_standing_configuration(
    model: pin.Model,
    q_reference: np.ndarray,
    feet: Sequence[ContactSurface],
    heights: Sequence[float],
    com_support: Sequence[int],
    frozen_v: Sequence[int] = (),
    tol: float = 1e-12,
    max_iterations: int = 200,
) -> np.ndarray:
    """Solve for a configuration with the given soles flat and the CoM over their centres.

    Args:
        model: Pinocchio model with a free-flyer root.
        q_reference: Reference posture, shape (nq,); also the initial guess.
        feet: Contact surfaces to place flat (sole z-axis along world z).
        heights: Height of each sole's origin above z = 0 [m], one per foot.
        com_support: Indices into ``feet`` whose sole centres the CoM's ground projection
            is put on (their mean, in the world frame).
        frozen_v: Velocity indices the solver must not move (e.g. elastic joints).
        tol: Convergence threshold on the task residual norm [m].
        max_iterations: Gauss–Newton iterations allowed.

    Returns:
        The configuration, shape (nq,).

    Raises:
        ConvergenceError: The tasks could not be met (e.g. CoM target out of reach).
    """
    tasks: list = [SoleFlatTask(foot, h) for foot, h in zip(feet, heights, strict=True)]
    tasks.append(ComOverSupportTask([feet[i] for i in com_support]))
    # Undamped (SVD) pseudo-inverse: the residual must reach 1e-12, which damping would
    # prevent; the posture pull is a secondary objective: keep the steps short while far away.
    solver = GaussNewtonIK(model, tasks, q_reference, frozen_v, damping=0.0, max_step=0.2)
    return solver.solve(q_reference, tol, max_iterations, what="standing configuration not found")


def preload_elastic_joints(
    model: pin.Model,
    q: np.ndarray,
    elastic: Sequence[tuple[int, int, float, float]],
    feet: Sequence[ContactSurface],
    heights: Sequence[float],
    com_support: Sequence[int],
    stance: Sequence[int],
    iterations: int = 20,
    tol: float = 1e-10,
) -> np.ndarray:
    """Standing configuration in static equilibrium with deflected elastic joints.

    Alternates two steps until the deflections settle: the gravity load is shared by the
    ``stance`` feet (minimum-norm wrenches balancing the base rows of g(q)), each elastic joint
    is deflected so its spring carries its share, q_e = q_rest − (g − Jᵀ f)_e / k, and the
    standing IK puts the soles back flat with the elastic joints held at those deflections.

    Args:
        model: Pinocchio model with a free-flyer root.
        q: Standing configuration with the springs at rest, shape (nq,).
        elastic: (idx_q, idx_v, stiffness [N·m/rad], rest [rad]) per elastic joint.
        feet: Contact surfaces placed flat (as in :func:`compute_standing_configuration`).
        heights: Height of each sole above z = 0 [m].
        com_support: Indices into ``feet`` whose sole centres the CoM is put over.
        stance: Indices into ``feet`` of the soles that carry the weight.
        iterations: Fixed-point iterations allowed.
        tol: Convergence threshold on the deflection change [rad].

    Raises:
        ConvergenceError: The deflections did not settle (springs too soft to stand).
    """
    data = model.createData()
    frozen = [e[1] for e in elastic]
    change = np.inf
    for _ in range(iterations):
        g = pin.computeGeneralizedGravity(model, data, q)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = np.vstack(
            [pin.getFrameJacobian(model, data, feet[i].frame_id, _LWA) for i in stance]
        )
        f = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
        load = g - jac.T @ f
        q_new = q.copy()
        for idx_q, idx_v, k, rest in elastic:
            q_new[idx_q] = rest - load[idx_v] / k
        change = float(np.abs(q_new - q)[[e[0] for e in elastic]].max())
        q = compute_standing_configuration(model, q_new, feet, heights, com_support, frozen)
        if change < tol:
            return q
    raise ConvergenceError(
        "elastic joints do not settle under the standing load", change, iterations
    )


def with_posture(
    model: pin.Model,
    q: np.ndarray,
    posture: Mapping[str, float],
    elastic: set[str],
    what: str = "one-foot",
) -> np.ndarray:
    """``q`` with the named joints set to the posture's angles [rad]."""
    q = q.copy()
    for joint, angle in posture.items():
        if not model.existJointName(joint):
            raise JointNotFound(joint, list(model.names)[1:])
        if joint in elastic:
            raise ConfigError(f"{what} posture names the elastic joint {joint!r}")
        jmodel = model.joints[model.getJointId(joint)]
        if jmodel.nq != 1:
            raise ConfigError(f"{what} posture: joint {joint!r} has {jmodel.nq} coordinates")
        if not np.isfinite(angle):
            raise ConfigError(f"{what} posture: joint {joint!r} has angle {angle!r}")
        q[jmodel.idx_q] = angle
    return q


def held_posture_configuration(
    robot: Robot, contacts: Sequence[str], posture: Mapping[str, float]
) -> np.ndarray:
    """A configuration that holds ``posture`` [rad] on ``contacts``, standing.

    The stance soles flat at z = 0 and the CoM over their centres: the nearest such
    configuration to the robot's standing configuration on these contacts with the named
    joints set to ``posture``.

    For a one-foot stance only the stance sole is held (the swing leg keeps the posture, as
    the yoga postures). Used to linearize the closed loop at a user's held posture.

    Args:
        robot: A floating-base robot.
        contacts: The stance contacts.
        posture: Joint name -> angle [rad].

    Returns:
        The configuration, shape (nq,).

    Raises:
        JointNotFound: Unknown joint.
        ConfigError: An elastic or multi-coordinate joint, or a non-finite angle.
        ConvergenceError: No standing configuration near that posture.
    """
    elastic = {e.name for e in robot.elastic_joints}
    q_ref = with_posture(
        robot.model, robot.standing_configuration(contacts), posture, elastic, "held"
    )
    feet = robot.contact_list(contacts)
    return compute_standing_configuration(
        robot.model,
        q_ref,
        feet,
        [0.0] * len(feet),
        list(range(len(feet))),
        [int(i) for i in robot.elastic_v],
    )
