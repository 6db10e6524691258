"""Linearization of a balancing closed loop with rigid contacts, in minimal coordinates.

The feet are welded to the ground at their placements in the desired configuration q^d. The
closed loop is then an ODE in minimal coordinates s:

* one foot: s = q_j − q_j^d, all joint angles (the base follows from the stance foot);
* two feet: s = Zᵀ (q_j − q_j^d), Z an orthonormal basis of the null space of the chain
  closure (the relative feet Jacobian) at q^d; q_j(s) is found by Newton's method on the
  closure, so that the coordinates are exact, not first-order.

The controller's integral states are functions of q (the paper's proof), so x = (s, ṡ) is the
whole state and A = ∂ẋ/∂x at the equilibrium (s, ṡ) = 0, by central finite differences.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ..exceptions import ConvergenceError, InvalidParameter
from ..model.robot import Robot
from ..tasks.feet_fixed import closure_matrix, feet_jacobian

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class BalanceController(Protocol):
    """What the linearization needs of a controller."""

    robot: Robot
    contacts: tuple[str, ...]
    q_desired: np.ndarray

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Actuated torques, shape (na,)."""
        ...


@dataclass(frozen=True)
class Linearization:
    """Result of :func:`linearize`.

    Attributes:
        A: State matrix of ẋ = A x, x = (s, ṡ), shape (2 n_s, 2 n_s).
        eigenvalues: Eigenvalues of A, sorted by decreasing real part, shape (2 n_s,).
        basis: Z, joint displacement per minimal coordinate, shape (nj, n_s).
        elapsed: Wall time of the computation [s].
    """

    A: np.ndarray
    eigenvalues: np.ndarray
    basis: np.ndarray
    elapsed: float

    @property
    def n_states(self) -> int:
        """2 n_s."""
        return int(self.A.shape[0])

    @property
    def max_real(self) -> float:
        """Largest real part of the eigenvalues [1/s]."""
        return float(self.eigenvalues.real.max())


class RigidClosedLoop:
    """The closed loop of a controller and rigid contacts, in minimal coordinates.

    Args:
        controller: A balancing controller (``compute``, ``robot``, ``contacts``,
            ``q_desired``).
        t: Time at which the controller is evaluated [s] (references frozen there).
        equilibrium: The configuration to linearize at, shape (nq,), with the feet at their
            placements in ``controller.q_desired`` (e.g. a static CoM offset's equilibrium,
            :func:`wbc.analysis.com_offset.static_equilibrium`); default ``q_desired``.
    """

    def __init__(
        self, controller: BalanceController, t: float = 0.0, equilibrium: np.ndarray | None = None
    ) -> None:
        self.controller = controller
        self.robot = robot = controller.robot
        if not robot.floating_base:
            raise InvalidParameter("robot", robot.name, "needs a floating base")
        self.t = t
        self.model = robot.model
        self.data = robot.model.createData()
        self.contacts = robot.contact_list(controller.contacts)
        pin.framesForwardKinematics(self.model, self.data, controller.q_desired)
        self.weld = [self.data.oMf[c.frame_id].copy() for c in self.contacts]
        q_eq = controller.q_desired if equilibrium is None else equilibrium
        self.q_ref = np.array(q_eq, dtype=float)
        if self.q_ref.shape != (robot.nq,) or not np.isfinite(self.q_ref).all():
            raise InvalidParameter("equilibrium", equilibrium, f"a finite ({robot.nq},) vector")
        pin.framesForwardKinematics(self.model, self.data, self.q_ref)
        for c, weld in zip(self.contacts, self.weld, strict=True):
            gap = pin.log6(weld.actInv(self.data.oMf[c.frame_id])).vector
            if np.abs(gap).max() > 1e-8:
                raise InvalidParameter(
                    "equilibrium", c.name, f"the foot is {np.abs(gap).max():.3g} off its weld"
                )
        self.joint_q = np.array(
            [self.model.joints[j].idx_q for j in range(2, self.model.njoints)], dtype=int
        )
        self.nj = robot.nv - 6
        jac = feet_jacobian(robot, self.q_ref, controller.contacts)
        if len(self.contacts) == 1:
            self.basis = np.eye(self.nj)
        else:
            closure = closure_matrix(robot, jac)
            _, sv, vt = np.linalg.svd(closure)
            rank = int(np.sum(sv > 1e-9 * sv[0]))
            self.basis = vt[rank:].T
        self.ns = self.basis.shape[1]

    # ------------------------------------------------------------ configuration
    def _base_from_stance(self, qj: np.ndarray) -> np.ndarray:
        """Full configuration with joints qj and the base placed so foot 0 is welded."""
        q = self.q_ref.copy()
        q[self.joint_q] = qj
        model, data = self.model, self.data
        for _ in range(3):  # the base placement is exact after one step; repeat for safety
            pin.framesForwardKinematics(model, data, q)
            base = pin.XYZQUATToSE3(q[:7])
            foot = data.oMf[self.contacts[0].frame_id]
            base_new = self.weld[0] * foot.inverse() * base
            q[:7] = pin.SE3ToXYZQUAT(base_new)
        return q

    def configuration(self, s: np.ndarray) -> np.ndarray:
        """Full configuration q(s), shape (nq,), with every foot at its weld.

        Raises:
            ConvergenceError: The closure Newton iterations failed (s too large).
        """
        qj = self.q_ref[self.joint_q] + self.basis @ s
        q = self._base_from_stance(qj)
        if len(self.contacts) == 1:
            return q
        for _ in range(50):
            err = self._closure_error(q)
            if np.linalg.norm(err) < 1e-13:
                return q
            jac = feet_jacobian(self.robot, q, self.controller.contacts)
            # The base follows the stance foot exactly (see _base_from_stance), so the other
            # feet move with q_j as J_kj − J_kb J_0b⁻¹ J_0j.
            follow = -np.linalg.solve(jac[:6, :6], jac[:6, 6:])
            rows = jac[6:, :6] @ follow + jac[6:, 6:]
            system = np.vstack([rows, self.basis.T])
            rhs = np.concatenate([-err, s - self.basis.T @ (qj - self.q_ref[self.joint_q])])
            dq = np.linalg.lstsq(system, rhs, rcond=None)[0]
            qj = qj + dq
            q = self._base_from_stance(qj)
        raise ConvergenceError("closed-chain coordinates", float(np.linalg.norm(err)), 50)

    def _closure_error(self, q: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(self.model, self.data, q)
        out = []
        for c, weld in zip(self.contacts[1:], self.weld[1:], strict=True):
            placement = self.data.oMf[c.frame_id]
            out.append(placement.translation - weld.translation)
            out.append(pin.log3(placement.rotation @ weld.rotation.T))
        return np.concatenate(out)

    def velocity(self, q: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """Full velocity ν for minimal rates ṡ at q, shape (nv,), every foot fixed."""
        jac = feet_jacobian(self.robot, q, self.controller.contacts)
        if len(self.contacts) == 1:
            dqj = self.basis @ ds
        else:
            rows = closure_matrix(self.robot, jac)
            system = np.vstack([rows, self.basis.T])
            rhs = np.concatenate([np.zeros(rows.shape[0]), ds])
            dqj = np.linalg.lstsq(system, rhs, rcond=None)[0]
        jb, jj = jac[:, :6], jac[:, 6:]
        vb = -np.linalg.lstsq(jb, jj @ dqj, rcond=None)[0]
        return np.concatenate([vb, dqj])

    # ------------------------------------------------------------ dynamics
    def torque(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The controller's torques at (q, v), shape (na,)."""
        return self.controller.compute(self.t, q, v)

    def acceleration(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Constrained forward dynamics ν̇ under the controller's torques, shape (nv,)."""
        return self.contact_dynamics(q, v, self.torque(q, v))[0]

    def contact_dynamics(
        self, q: np.ndarray, v: np.ndarray, tau: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """ν̇, shape (nv,), and the contact wrenches on the robot, shape (n_c, 6), under tau.

        The rigid contacts' KKT system M ν̇ + Jᵀ λ = S τ − h, J ν̇ = −J̇ ν (feet frames,
        LOCAL_WORLD_ALIGNED); the wrenches the ground applies are f = −λ.
        """
        robot, model, data = self.robot, self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
        pin.updateFramePlacements(model, data)
        h = data.nle - robot.elastic_torque(q, v)
        jac = np.vstack(
            [pin.getFrameJacobian(model, data, c.frame_id, _LWA) for c in self.contacts]
        )
        drift = np.concatenate(
            [
                pin.getFrameClassicalAcceleration(model, data, c.frame_id, _LWA).vector
                for c in self.contacts
            ]
        )
        nc6 = jac.shape[0]
        kkt = np.zeros((robot.nv + nc6, robot.nv + nc6))
        kkt[: robot.nv, : robot.nv] = data.M
        kkt[: robot.nv, robot.nv :] = jac.T
        kkt[robot.nv :, : robot.nv] = jac
        rhs = np.concatenate([robot.actuation_matrix @ tau - h, -drift])
        sol = np.linalg.solve(kkt, rhs)
        return sol[: robot.nv], -sol[robot.nv :].reshape(-1, 6)

    def rates(self, x: np.ndarray) -> np.ndarray:
        """ẋ = (ṡ, s̈) at x = (s, ṡ), shape (2 n_s,)."""
        s, ds = x[: self.ns], x[self.ns :]
        q = self.configuration(s)
        v = self.velocity(q, ds)
        a = self.acceleration(q, v)
        # s = Zᵀ (q_j − q_j^d) exactly, so s̈ = Zᵀ q̈_j.
        return np.concatenate([ds, self.basis.T @ a[6:]])


def linearize(
    controller: BalanceController,
    eps: float = 1e-6,
    t: float = 0.0,
    equilibrium: np.ndarray | None = None,
) -> Linearization:
    """Linearize the closed loop of ``controller`` with rigid contacts at its equilibrium.

    Args:
        controller: A balancing controller holding its desired posture q^d (H_d = 0 at rest).
        eps: Finite-difference step on the minimal coordinates [rad, rad/s].
        t: Time at which the references are frozen [s].
        equilibrium: Configuration of the equilibrium, shape (nq,); default q^d (see
            :class:`RigidClosedLoop`).

    Returns:
        The state matrix and its eigenvalues (:class:`Linearization`).
    """
    start = time.perf_counter()
    loop = RigidClosedLoop(controller, t, equilibrium)
    n = 2 * loop.ns
    a_mat = np.zeros((n, n))
    for i in range(n):
        dx = np.zeros(n)
        dx[i] = eps
        a_mat[:, i] = (loop.rates(dx) - loop.rates(-dx)) / (2 * eps)
    eig = np.linalg.eigvals(a_mat)
    eig = eig[np.argsort(-eig.real, kind="stable")]
    return Linearization(a_mat, eig, loop.basis, time.perf_counter() - start)


def linearize_analytic(controller: BalanceController) -> Linearization:
    """Linearize the closed loop from the control law's structure (no finite differences).

    The controller cancels the model exactly, so near the equilibrium (q_j^d, 0) with H_d = 0
    the closed loop obeys two sets of equations, linear to first order:

    * momentum (range of Λ): J_G q̈_j = −K_p J_G q̇_j − K_i J_I (q_j − q_j^d), with J_G the
      feet-fixed centroidal momentum map and J_I = (J_G^lin, J_G^ω(q_j^d)) the integral map
      (its angular rows zero in the classical law);
    * posture (null space of Λ): N_Λ M̄_j q̈_j = N_Λ u₀, u₀ = −K_p q̃ − K_d q̇ (classical) or
      −K̂_p N_Λ M̄_j q̃ − K̂_d N_Λ M̄_j q̇ (Lemma 2), since N_Λ Λ⁺ = 0 for the inverse in use.

    In minimal coordinates q_j − q_j^d = Z s (Z as in :func:`linearize`), stacking them gives
    E s̈ = A₁ s + A₂ ṡ with E of full column rank, so A = [[0, I], [E⁺A₁, E⁺A₂]].

    Raises:
        ConfigError: The robot has elastic joints (their springs are not cancelled by the
            law, so this structure does not hold) or the law has a moving postural reference.
    """
    from ..exceptions import ConfigError
    from ..tasks.feet_fixed import feet_fixed_momentum_map

    start = time.perf_counter()
    robot = controller.robot
    if len(robot.elastic_joints):
        raise ConfigError("the analytic linearization needs a robot without elastic joints")
    loop = RigidClosedLoop(controller)
    ctrl: Any = controller
    q_d = controller.q_desired
    state = ctrl.state
    state.update(q_d, np.zeros(robot.nv))
    m_bar = state.block_diagonal()[0]
    lam = np.linalg.solve(state.M, state.J.T)[robot.actuated_v].T
    if ctrl.law == "default":
        lam_pinv = m_bar @ lam.T @ np.linalg.inv(lam @ m_bar @ lam.T)
    else:
        lam_pinv = lam.T @ np.linalg.inv(lam @ lam.T)
    null = np.eye(robot.na) - lam_pinv @ lam
    j_g = feet_fixed_momentum_map(robot, q_d, controller.contacts)
    task = ctrl.momentum_task
    j_i = np.vstack(
        [
            j_g[:3],
            task.angular_map if task.angular_integral == "lemma2" else np.zeros((3, robot.nv - 6)),
        ]
    )
    posture = ctrl.posture_task
    if posture.law == "classical":
        stiff, damp = posture.kp, posture.kd
    else:
        stiff, damp = posture.kp @ null @ m_bar, posture.kd @ null @ m_bar
    z = loop.basis
    e_mat = np.vstack([j_g @ z, null @ m_bar @ z])
    a1 = np.vstack([-task.ki @ j_i @ z, -null @ stiff @ z])
    a2 = np.vstack([-task.kp @ j_g @ z, -null @ damp @ z])
    e_pinv = np.linalg.pinv(e_mat, rcond=1e-10)
    ns = z.shape[1]
    a_mat = np.block([[np.zeros((ns, ns)), np.eye(ns)], [e_pinv @ a1, e_pinv @ a2]])
    eig = np.linalg.eigvals(a_mat)
    eig = eig[np.argsort(-eig.real, kind="stable")]
    return Linearization(a_mat, eig, z, time.perf_counter() - start)
