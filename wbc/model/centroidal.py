"""Centroidal dynamics of a floating-base robot, computed once per control tick.

Notation (Nava, Romano, Nori, Pucci 2016): the velocity ν = (v_b, q̇_j) splits into the six
base coordinates and the joint coordinates; the equations of motion are

    M(q) ν̇ + h(q, ν) = B τ + Jᵀ(q) f,

with h = C ν + g − τ_e (Coriolis, gravity, and the known spring-damper force τ_e of the elastic
joints), f the stacked contact wrenches (force first, at each contact frame origin, expressed
LOCAL_WORLD_ALIGNED) and J the stacked contact Jacobians (LOCAL_WORLD_ALIGNED).

The centroidal momentum H = J_G ν (linear first, about the CoM, world axes) changes only by
the contact wrenches and gravity:

    Ḣ(f) = Σ_k X_k f_k − m g e₃,   X_k = [[I, 0], [S(p_k − x_com), I]].

Lemma 1 of the paper removes the base from the joint dynamics; the block-diagonal (centroidal)
quantities

    M̄_j = M_jj − M_jb M_bb⁻¹ M_bj,   h̄_j = h_j − M_jb M_bb⁻¹ h_b,   J̄_j = J_j − J_b M_bb⁻¹ M_bj

do not depend on the base-velocity representation: with T = [[I, −M_bb⁻¹ M_bj], [0, I]] the
transformed mass matrix Tᵀ M T = blkdiag(M_bb, M̄_j).
"""

from __future__ import annotations

from collections.abc import Sequence

import eigenpy  # Pinocchio's own Eigen bindings (installed with pin): small dense factorizations
import numpy as np
import pinocchio as pin

from .robot import ContactSurface, Robot
from .workspace import PinocchioWorkspace

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_LLT_OK = eigenpy.ComputationInfo.Success


def solve_spd(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Solve a x = b for a symmetric positive definite ``a``, by Eigen's Cholesky (LLᵀ).

    Several times faster than ``np.linalg.solve`` on the small systems of a control tick
    (numpy's Python-side overhead dominates below ≈ 50×50). Falls back to LU when ``a`` is
    not numerically positive definite.

    Args:
        a: Symmetric positive definite matrix, shape (n, n).
        b: Right-hand side(s), shape (n,) or (n, k).
    """
    llt = eigenpy.LLT(a)
    if llt.info() != _LLT_OK:
        return np.linalg.solve(a, b)
    return llt.solve(b)


class CentroidalState(PinocchioWorkspace):
    """Kinematics and dynamics of a robot at (q, ν), refreshed once per tick by :meth:`update`.

    Tasks and constraints read the attributes; they never call Pinocchio's kinematics
    themselves. All arrays are owned by the state and overwritten by the next update.

    Attributes:
        q: Configuration, shape (nq,).
        v: Velocity ν, shape (nv,).
        M: Joint-space mass matrix (symmetric, armature included), shape (nv, nv) [kg, kg·m²].
        h: Bias force C ν + g − τ_e, shape (nv,) [N, N·m].
        com: Centre of mass, world frame, shape (3,) [m].
        com_velocity: CoM velocity, world frame, shape (3,) [m/s].
        centroidal_map: J_G, H = J_G ν, linear rows first, shape (6, nv).
        momentum: H = (m ẋ_com, L_com), world axes, shape (6,) [kg·m/s, kg·m²/s].
        J: Stacked contact Jacobians, LOCAL_WORLD_ALIGNED, shape (6 n_c, nv).
        Jdot_v: Stacked contact drifts J̇ν (classical acceleration), LOCAL_WORLD_ALIGNED,
            shape (6 n_c,) [m/s², rad/s²].
        contact_positions: Contact frame origins, world frame, shape (n_c, 3) [m].
        contact_rotations: Contact frame orientations, shape (n_c, 3, 3).
        wrench_map: X = [X_1 … X_nc], Ḣ = X f + gravity_wrench, shape (6, 6 n_c).
        gravity_wrench: (m g, 0) with g the model's gravity, shape (6,) [N].
    """

    def __init__(self, robot: Robot, contacts: Sequence[str] = ()) -> None:
        """Prepare the state of ``robot`` with the named active ``contacts``.

        Raises:
            ContactNotFound: A contact is not declared for the robot.
        """
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.contacts: list[ContactSurface] = robot.contact_list(contacts)
        nv, nc = robot.nv, len(self.contacts)
        self.nb = robot.n_base
        self.q = np.zeros(robot.nq)
        self.v = np.zeros(nv)
        self.M = np.zeros((nv, nv))
        self.h = np.zeros(nv)
        self.com = np.zeros(3)
        self.com_velocity = np.zeros(3)
        self.centroidal_map = np.zeros((6, nv))
        self.momentum = np.zeros(6)
        self.J = np.zeros((6 * nc, nv))
        self.Jdot_v = np.zeros(6 * nc)
        self.contact_positions = np.zeros((nc, 3))
        self.contact_rotations = np.zeros((nc, 3, 3))
        self.wrench_map = np.zeros((6, 6 * nc))
        for k in range(nc):
            self.wrench_map[:, 6 * k : 6 * k + 6] = np.eye(6)
        self.gravity_wrench = np.zeros(6)
        self.gravity_wrench[:3] = robot.mass * robot.gravity
        self._zero_a = np.zeros(nv)
        self._block: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self._m_inv: np.ndarray | None = None
        self._frame_ids = [c.frame_id for c in self.contacts]
        nj = nv - self.nb
        # Lemma 1 buffers: M_bb⁻¹ [M_bj, h_b] and [M̄_j, h̄_j]
        self._base_rhs = np.zeros((self.nb, nj + 1))
        self._bar = np.zeros((nj, nj + 1))
        self._joint_mh = np.zeros((nj, nj + 1))
        self._j_bar = np.zeros((6 * nc, nj))

    @property
    def n_contacts(self) -> int:
        """Number of active contacts n_c."""
        return len(self.contacts)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Recompute every quantity at (q, ν).

        Args:
            q: Configuration, shape (nq,). Not validated here (hot path): callers check it.
            v: Velocity, shape (nv,).
        """
        model, data = self.model, self.data
        self.q[:] = q
        self.v[:] = v
        pin.computeAllTerms(model, data, q, v)
        # Classical accelerations of the contact frames need a(q, v, 0). computeAllTerms
        # leaves them in data.a (pin 4.1; the compiled tick relies on it): this reference
        # recomputes them from their definition, so that the lockstep tests check that.
        pin.forwardKinematics(model, data, q, v, self._zero_a)
        pin.updateFramePlacements(model, data)
        self.M[:] = data.M
        self.h[:] = data.nle
        if self.robot.elastic_joints:
            self.h -= self.robot.elastic_torque(q, v)
        self.com[:] = data.com[0]
        self.com_velocity[:] = data.vcom[0]
        ag = data.Ag
        self.centroidal_map[:] = ag
        np.dot(ag, v, out=self.momentum)
        com = self.com
        wrench_map = self.wrench_map
        for k, fid in enumerate(self._frame_ids):
            r6 = 6 * k
            self.J[r6 : r6 + 6] = pin.getFrameJacobian(model, data, fid, _LWA)
            self.Jdot_v[r6 : r6 + 6] = pin.getFrameClassicalAcceleration(
                model, data, fid, _LWA
            ).vector
            placement = data.oMf[fid]
            p = placement.translation
            self.contact_positions[k] = p
            self.contact_rotations[k] = placement.rotation
            rx, ry, rz = p[0] - com[0], p[1] - com[1], p[2] - com[2]
            # S(p − x_com), written in place (rows 3–5, force columns of contact k)
            wrench_map[3, r6 + 1] = -rz
            wrench_map[3, r6 + 2] = ry
            wrench_map[4, r6] = rz
            wrench_map[4, r6 + 2] = -rx
            wrench_map[5, r6] = -ry
            wrench_map[5, r6 + 1] = rx
        self._block = None
        self._m_inv = None

    # ------------------------------------------------------------------ centroidal
    def momentum_rate(self, f: np.ndarray) -> np.ndarray:
        """Ḣ(f) = X f + (m g, 0), shape (6,) [N, N·m].

        Args:
            f: Stacked contact wrenches (force, torque) at the contact frames,
                LOCAL_WORLD_ALIGNED, shape (6 n_c,).
        """
        return self.wrench_map @ f + self.gravity_wrench

    def block_diagonal(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Lemma 1's centroidal joint quantities (M̄_j, h̄_j, J̄_j).

        Returns:
            M̄_j of shape (nj, nj), h̄_j of shape (nj,), J̄_j of shape (6 n_c, nj), with
            nj = nv − 6 for a floating base (all joints, elastic ones included). For a fixed
            base they are M, h, J themselves. Like every attribute, the arrays are owned by
            the state and overwritten by the next update (copy them to keep them).
        """
        if self._block is None:
            nb = self.nb
            if nb == 0:
                self._block = (self.M, self.h, self.J)
            else:
                m_bj = self.M[:nb, nb:]
                rhs, bar = self._base_rhs, self._bar
                rhs[:, :-1] = m_bj
                rhs[:, -1] = self.h[:nb]
                # M_bb⁻¹ [M_bj, h_b]: M_bb is the 6×6 locked-robot inertia, always SPD.
                sol = solve_spd(self.M[:nb, :nb], rhs)
                # [M̄_j, h̄_j] = [M_jj, h_j] − M_jb M_bb⁻¹ [M_bj, h_b]
                self._joint_mh[:, :-1] = self.M[nb:, nb:]
                self._joint_mh[:, -1] = self.h[nb:]
                np.matmul(m_bj.T, sol, out=bar)
                np.subtract(self._joint_mh, bar, out=bar)
                np.matmul(self.J[:, :nb], sol[:, :-1], out=self._j_bar)
                np.subtract(self.J[:, nb:], self._j_bar, out=self._j_bar)
                self._block = (bar[:, :-1], bar[:, -1], self._j_bar)
        return self._block

    def mass_matrix_inverse(self) -> np.ndarray:
        """M⁻¹, symmetric, shape (nv, nv) [1/kg, 1/(kg·m²)].

        Pinocchio's sparse (kinematic-tree) Cholesky factorization of M, once per update.
        The array is owned by the state and valid until the next :meth:`update`.
        """
        if self._m_inv is None:
            pin.cholesky.decompose(self.model, self.data)
            self._m_inv = pin.cholesky.computeMinv(self.model, self.data)
        return self._m_inv

    def base_transform(self) -> np.ndarray:
        """T = [[I, −M_bb⁻¹ M_bj], [0, I]] of Lemma 1, shape (nv, nv)."""
        nb, nv = self.nb, self.robot.nv
        t = np.eye(nv)
        if nb:
            t[:nb, nb:] = -np.linalg.solve(self.M[:nb, :nb], self.M[:nb, nb:])
        return t
