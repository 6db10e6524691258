"""A postural reference that is exactly consistent with a moving CoM reference."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameter
from ..model.centroidal import solve_spd
from ..model.robot import Robot

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class ComConsistentPosture:
    """q^d(t): the configuration nearest the nominal posture whose CoM is x_com^d(t).

    The feet stay at their placements in the nominal configuration q^d(0); among the
    configurations that meet the feet and put the CoM at the target, the reference is the
    one nearest the nominal posture (Gauss–Newton steps ``dq = p + J⁺ (−e − J p)``, p the
    difference to the nominal posture, on the configuration manifold with ``pin.integrate``,
    warm-started from the previous tick, so one step per tick keeps it converged while the
    target moves smoothly).

    Args:
        robot: A floating-base robot.
        q_nominal: Nominal configuration q^d(0), shape (nq,).
        contacts: The feet held fixed.
        iterations: Gauss–Newton steps per :meth:`update`.
    """

    def __init__(
        self, robot: Robot, q_nominal: np.ndarray, contacts: Sequence[str], iterations: int = 1
    ) -> None:
        if not isinstance(iterations, int) or iterations < 1:
            raise InvalidParameter("iterations", iterations, "must be an integer >= 1")
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        self.contacts = robot.contact_list(contacts)
        self.iterations = iterations
        self.q = np.array(q_nominal, dtype=float)
        self.q_nominal = self.q.copy()
        pin.framesForwardKinematics(self.model, self.data, self.q)
        self.feet = [self.data.oMf[c.frame_id].copy() for c in self.contacts]
        self.velocity = np.zeros(robot.nv)
        self.acceleration = np.zeros(robot.nv)
        self._free = np.setdiff1d(np.arange(robot.nv), robot.elastic_v)
        # all coordinates free (no elastic joint): plain slices instead of fancy indexing
        self._all_free = len(self._free) == robot.nv
        nc = len(self.contacts)
        self._frame_ids = [c.frame_id for c in self.contacts]
        self._feet_rotation_t = [f.rotation.T.copy() for f in self.feet]
        self._jac = np.zeros((6 * nc + 3, robot.nv))
        self._err = np.zeros(6 * nc + 3)
        self._gram = np.zeros((6 * nc + 3, 6 * nc + 3))
        self._diag = np.arange(6 * nc + 3) * (6 * nc + 4)  # flat indices of the diagonal
        self._dq = np.zeros(robot.nv)
        self._t: float | None = None
        self._target: np.ndarray | None = None
        self._residual = np.inf
        self._calls = 0

    def _linearize(self, com_target: np.ndarray) -> None:
        model, data = self.model, self.data
        # One forward pass: the CoM Jacobian, the CoM, and every joint Jacobian (data.J).
        self._jac[-3:] = pin.jacobianCenterOfMass(model, data, self.q, False)
        pin.updateFramePlacements(model, data)
        err, jac = self._err, self._jac
        for k, fid in enumerate(self._frame_ids):
            placement = data.oMf[fid]
            err[6 * k : 6 * k + 3] = placement.translation - self.feet[k].translation
            err[6 * k + 3 : 6 * k + 6] = pin.log3(placement.rotation @ self._feet_rotation_t[k])
            jac[6 * k : 6 * k + 6] = pin.getFrameJacobian(model, data, fid, _LWA)
        err[-3:] = data.com[0] - com_target

    def update(self, t: float, com: np.ndarray) -> np.ndarray:
        """Move the reference to CoM target ``com`` at time t and return q^d, shape (nq,).

        Args:
            t: Time [s]; the reference velocity and acceleration are finite differences over
                successive calls (unchanged when t does not advance).
            com: x_com^d, world frame, shape (3,) [m].

        After the call, :attr:`velocity` and :attr:`acceleration` hold ν^d and ν̇^d,
        shapes (nv,).
        """
        q_prev = self.q
        free = self._free
        target = np.asarray(com, dtype=float)
        converged = (
            self._target is not None
            and target.shape == self._target.shape
            and bool((target == self._target).all())
        )
        for _ in range(0 if converged and self._residual < 1e-12 else self.iterations):
            self._linearize(com)
            jac = self._jac if self._all_free else self._jac[:, free]
            # Pull toward the nominal posture in the null space of the tasks, so that q^d is a
            # function of the CoM target (no drift of the reference over repeated motions).
            # The tasks (feet + CoM) have full row rank away from singular postures:
            # J⁺ = Jᵀ (J Jᵀ)⁻¹, with a tiny damping for safety.
            pull = pin.difference(self.model, self.q, self.q_nominal)
            if not self._all_free:
                pull = pull[free]
            gram = np.matmul(jac, jac.T, out=self._gram)
            gram.flat[self._diag] += 1e-12
            rhs = jac @ pull
            np.add(rhs, self._err, out=rhs)
            np.negative(rhs, out=rhs)
            step = pull + jac.T @ solve_spd(gram, rhs)
            dq = self._dq
            if self._all_free:
                dq[:] = step
            else:
                dq[free] = step
            self.q = pin.integrate(self.model, self.q, dq)
            self._residual = float(np.abs(dq).max())
        self._target = target.copy()
        if self._t is not None and t > self._t:
            dt = t - self._t
            velocity = pin.difference(self.model, q_prev, self.q) / dt
            self.acceleration[:] = (velocity - self.velocity) / dt if self._calls >= 1 else 0.0
            self.velocity[:] = velocity
            self._calls += 1
        self._t = t if self._t is None else max(self._t, t)
        return self.q
