"""Joint-space maps with the feet held fixed (the stance feet welded to the ground).

With the contact Jacobian split as J = [J_b, J_j] (base, joints), holding the feet fixed means
J_b v_b + J_j q̇_j = 0. The base velocity is taken as its damped least-squares solution
v_b = −J_b⁺ J_j q̇_j (exact for one foot, where J_b is 6×6 and invertible); with two feet the
joint velocities must also close the chain: (I − J_b J_b⁺) J_j q̇_j = 0.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..model.robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

BASE_DAMPING = 1e-6
"""Damping λ of the least-squares base velocity J_b⁺ = (J_bᵀ J_b + λ² I)⁻¹ J_bᵀ."""


def feet_jacobian(
    robot: Robot, q: np.ndarray, contacts: Sequence[str], data: pin.Data | None = None
) -> np.ndarray:
    """Stacked contact Jacobians at q, LOCAL_WORLD_ALIGNED, shape (6 n_c, nv).

    ``data``: a workspace of ``robot.model`` to compute in (default: a new one).
    """
    model = robot.model
    data = model.createData() if data is None else data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return np.vstack(
        [pin.getFrameJacobian(model, data, c.frame_id, _LWA) for c in robot.contact_list(contacts)]
    )


def base_velocity_map(robot: Robot, jac: np.ndarray) -> np.ndarray:
    """The map q̇_j ↦ v_b = −J_b⁺ J_j q̇_j, shape (6, nv − 6)."""
    jb, jj = jac[:, :6], jac[:, 6:]
    return -np.linalg.solve(jb.T @ jb + BASE_DAMPING**2 * np.eye(6), jb.T @ jj)


def closure_matrix(robot: Robot, jac: np.ndarray) -> np.ndarray:
    """Rows that joint velocities must annihilate to keep every foot fixed, shape (6 n_c, nj).

    Zero (to round-off) for a single foot.
    """
    return jac[:, :6] @ base_velocity_map(robot, jac) + jac[:, 6:]


def feet_fixed_momentum_map(
    robot: Robot, q: np.ndarray, contacts: Sequence[str], data: pin.Data | None = None
) -> np.ndarray:
    """J_G with the feet fixed: H = J_G q̇_j, linear rows first, shape (6, nj).

    ``data``: a workspace of ``robot.model`` to compute in (default: a new one).
    """
    model = robot.model
    data = model.createData() if data is None else data
    ag = np.array(pin.computeCentroidalMap(model, data, q))
    if not robot.floating_base:
        return ag
    bmap = base_velocity_map(robot, feet_jacobian(robot, q, contacts, data))
    return ag[:, 6:] + ag[:, :6] @ bmap


def com_consistent_posture_map(
    robot: Robot, q: np.ndarray, contacts: Sequence[str], weight: np.ndarray
) -> np.ndarray:
    """Joint displacement per CoM displacement with the feet fixed, shape (nj, 3).

    Δq_j = P Δx_com is the ``weight``-norm smallest joint motion that moves the CoM by
    Δx_com and keeps every foot fixed (chain closure), with the elastic joints left at rest.
    (Asking also for no angular momentum, J_G^ω Δq_j = 0, forces large hip and torso yaw
    for a lateral CoM motion on iCub: the posture the literal Lemma 2 drifts into.)

    Args:
        robot: A floating-base robot.
        q: Configuration at which the map is linearized, shape (nq,).
        contacts: The fixed feet.
        weight: Metric on joint displacements, symmetric positive definite, shape (nj, nj).
    """
    jac = feet_jacobian(robot, q, contacts)
    momentum = feet_fixed_momentum_map(robot, q, contacts)
    com_rows = momentum[:3] / robot.mass
    constraints = np.vstack([closure_matrix(robot, jac), com_rows])
    rhs = np.zeros((constraints.shape[0], 3))
    rhs[-3:] = np.eye(3)
    nb = robot.n_base
    free = np.setdiff1d(np.arange(robot.nv - nb), robot.elastic_v - nb)
    a = constraints[:, free]
    w_inv = np.linalg.inv(weight[np.ix_(free, free)])
    # Minimum-weighted-norm solution of A Δq = rhs (A has dependent closure rows: pinv).
    gram = a @ w_inv @ a.T
    out = np.zeros((robot.nv - nb, 3))
    out[free] = w_inv @ a.T @ np.linalg.pinv(gram, rcond=1e-10, hermitian=True) @ rhs
    return out
