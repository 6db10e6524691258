"""The centroidal momentum task with integral correction of linear and angular momentum."""

from __future__ import annotations

import numpy as np

from ..exceptions import ChoiceError, InvalidGain
from ..model.centroidal import CentroidalState
from ..model.robot import Robot
from .feet_fixed import feet_fixed_momentum_map

ANGULAR_INTEGRALS = ("none", "lemma2")


class MomentumTask:
    """Ḣ* = Ḣ_d − K_p H̃ − K_i I_H̃ with H̃ = H − H_d.

    The integral of the momentum error is taken as a function of the configuration (as in the
    stability proof of Nava et al. 2016), not integrated over time:

    * linear part: m (x_com − x_com^d), exactly the integral of the linear momentum error;
    * angular part: ``"none"`` (K_i^ω = 0, the classical law) or ``"lemma2"``:
      J_G^ω(q_j^d) (q_j − q_j^d), where J_G^ω maps joint velocities to angular momentum with
      the feet fixed (one foot: exact; two feet: the base velocity is the damped least-squares
      solution of the feet constraints), evaluated once at the desired posture.

    Every quantity is expressed in world axes at the CoM, linear first, shape (6,).

    Args:
        robot: The robot.
        kp: K_p, shape (6, 6) [1/s], positive definite.
        ki: K_i, shape (6, 6) [1/s²]; its angular block must be zero for ``"none"``.
        angular_integral: ``"none"`` or ``"lemma2"``.
        q_desired: The desired configuration q^d at which J_G^ω is evaluated, shape (nq,).
        contacts: Active contacts (for the feet-fixed momentum map).
    """

    name = "momentum"
    dim = 6

    def __init__(
        self,
        robot: Robot,
        kp: np.ndarray,
        ki: np.ndarray,
        angular_integral: str,
        q_desired: np.ndarray,
        contacts: tuple[str, ...],
    ) -> None:
        if angular_integral not in ANGULAR_INTEGRALS:
            raise ChoiceError("angular_integral", angular_integral, ANGULAR_INTEGRALS)
        if angular_integral == "none" and np.any(ki[3:, 3:] != 0):
            raise InvalidGain("ki_angular", ki[3:, 3:], "must be zero without angular integral")
        self.robot = robot
        self.kp = np.asarray(kp, dtype=float)
        self.ki = np.asarray(ki, dtype=float)
        self.angular_integral = angular_integral
        self.mass = robot.mass
        nb = robot.n_base
        self._joint_q = np.array(
            [robot.model.joints[j].idx_q for j in range(2 if nb else 1, robot.model.njoints)]
        )
        self.q_joints_desired = np.asarray(q_desired, dtype=float)[self._joint_q]
        self.angular_map = feet_fixed_momentum_map(robot, q_desired, contacts)[3:]
        self.error = np.zeros(6)
        self.integral = np.zeros(6)
        self.desired_rate = np.zeros(6)
        self._h_d = np.zeros(6)
        self._dh_d = np.zeros(6)
        self._feedback = np.zeros(6)

    def compute(
        self,
        state: CentroidalState,
        com_desired: np.ndarray,
        com_velocity_desired: np.ndarray,
        com_acceleration_desired: np.ndarray,
        q_joints_desired: np.ndarray | None = None,
        angular_desired: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> np.ndarray:
        """Ḣ* at the state, shape (6,) [N, N·m].

        Args:
            state: The updated centroidal state.
            com_desired: x_com^d, world frame, shape (3,) [m].
            com_velocity_desired: ẋ_com^d, shape (3,) [m/s].
            com_acceleration_desired: ẍ_com^d, shape (3,) [m/s²].
            q_joints_desired: Posture the angular integral is measured from, shape (nj,)
                (all joints below the base, elastic ones included); default the constant q^d.
            angular_desired: Desired angular momentum and its rate (L_d, L̇_d), world axes
                at the CoM, shapes (3,) [kg·m²/s], (3,) [N·m]; default zero.
        """
        m = self.mass
        h_d, dh_d = self._h_d, self._dh_d
        np.multiply(com_velocity_desired, m, out=h_d[:3])
        np.multiply(com_acceleration_desired, m, out=dh_d[:3])
        if angular_desired is not None:
            h_d[3:], dh_d[3:] = angular_desired
        else:
            h_d[3:] = 0.0
            dh_d[3:] = 0.0
        np.subtract(state.momentum, h_d, out=self.error)
        integral = self.integral
        np.subtract(state.com, com_desired, out=integral[:3])
        integral[:3] *= m
        if self.angular_integral == "lemma2":
            ref = self.q_joints_desired if q_joints_desired is None else q_joints_desired
            np.dot(self.angular_map, state.q[self._joint_q] - ref, out=integral[3:])
        else:
            integral[3:] = 0.0
        rate, feedback = self.desired_rate, self._feedback
        np.dot(self.kp, self.error, out=feedback)
        np.subtract(dh_d, feedback, out=rate)
        np.dot(self.ki, integral, out=feedback)
        rate -= feedback
        return rate

    def __repr__(self) -> str:
        return (
            f"MomentumTask(angular_integral={self.angular_integral!r}, "
            f"kp={np.diag(self.kp).round(3).tolist()}, ki={np.diag(self.ki).round(3).tolist()})"
        )
