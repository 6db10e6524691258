"""Standing configurations: soles flat on the ground plane z = 0, CoM over the support.

A small hierarchical inverse kinematics: the equality tasks (each sole flat at its height, the
CoM's ground projection at a target point) are met exactly, and among the configurations that
meet them the one closest to a reference posture (the SRDF ``half_sitting``) is taken, by
Gauss–Newton steps ``dq = dq_post + J⁺ (−e − J dq_post)`` on the configuration manifold.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import ConvergenceError
from .robot import ContactSurface

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _skew(p: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])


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
    data = model.createData()
    q = q_reference.copy()
    free = np.setdiff1d(np.arange(model.nv), np.asarray(frozen_v, dtype=int))
    residual = np.inf
    for _ in range(max_iterations):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q, False)
        j_com = pin.jacobianCenterOfMass(model, data, q, False)
        rows: list[np.ndarray] = []
        errs: list[float] = []
        centres = []
        centre_jacobians = []
        for foot, height in zip(feet, heights, strict=True):
            placement = data.oMf[foot.frame_id]
            jac = pin.getFrameJacobian(model, data, foot.frame_id, _LWA)
            rot = placement.rotation
            for axis in (0, 1):  # sole x and y axes horizontal
                a = rot[:, axis]
                errs.append(a[2])
                rows.append(np.cross(a, [0.0, 0.0, 1.0]) @ jac[3:])
            errs.append(placement.translation[2] - height)
            rows.append(jac[2])
            offset = rot @ foot.center
            centres.append(placement.translation + offset)
            centre_jacobians.append(jac[:3] - _skew(offset) @ jac[3:])
        target = np.mean([centres[i] for i in com_support], axis=0)
        j_target = np.mean([centre_jacobians[i] for i in com_support], axis=0)
        for axis in (0, 1):
            errs.append(com[axis] - target[axis])
            rows.append(j_com[axis] - j_target[axis])
        e = np.array(errs)
        jac_all = np.array(rows)[:, free]
        residual = float(np.linalg.norm(e))
        if residual < tol:
            return q
        dq_post = pin.difference(model, q, q_reference)[free]
        step = dq_post + np.linalg.pinv(jac_all, rcond=1e-10) @ (-e - jac_all @ dq_post)
        # The posture pull is a secondary objective: keep the steps short while far away.
        scale = min(1.0, 0.2 / max(float(np.linalg.norm(step)), 1e-300))
        dq = np.zeros(model.nv)
        dq[free] = scale * step
        q = pin.integrate(model, q, dq)
    raise ConvergenceError("standing configuration not found", residual, max_iterations)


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
