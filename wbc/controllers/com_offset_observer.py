"""Balance a robot whose model is wrong: a CoM-offset observer on the feet's F/T sensors.

A controller's model never matches the robot: its whole-body CoM is off by centimetres and
its link masses by tens of percent. The momentum task then drives the *model's* CoM onto the
reference, and the torques it computes miss the true gravity wrench. What a real iCub or
Talos has to see the truth is the feet's 6-axis force/torque sensors.

**What the sensors tell.** With c_m the model's CoM at the measured configuration, the
measured contact wrenches (f_i, τ_i) at the contact frames' origins p_i (LOCAL_WORLD_ALIGNED)
give the total force F = Σ f_i and the moment about c_m, M = Σ (p_i − c_m) × f_i + τ_i (world
axes). The true centroidal dynamics are Ḣ = (F − m g ẑ, M + (c_m − c) × F), c the true CoM
(gravity acts there). At quasi-static rest (L̇ ≈ 0) the moment balance gives
M_x = −(c_m − c)_y F_z and M_y = (c_m − c)_x F_z: the measured centre of pressure is the true
CoM's ground projection, and the offset e = c_m − c has horizontal part
e_xy = (M_y, −M_x) / F_z. The vertical force tells the true weight, F_z = m g (+ m z̈).

**The observer.** It estimates the *residual wrench* r = (F_z − m̂ (g + z̈_d), M_x, M_y)
[N, N·m, N·m], what the feet carry beyond what the model expects (the model expects its own
weight and no moment about its CoM; z̈_d is the reference's vertical acceleration), with a
first-order low-pass of bandwidth ω_o (``bandwidth``, default 2 rad/s: a time constant of
0.5 s, so a constant model error is learnt to 1 % in 2.3 s, well inside the 5 s before the
true-CoM metric; and 2 rad/s is below the momentum loop's, so the balance loop sees a slowly
varying correction). Its discrete update per tick is r̂ ← r̂ + (1 − e^(−ω_o Δt)) (r − r̂). The
horizontal acceleration terms (m ẍ in F, the CoM's sway under the sinusoid) cancel out of M
exactly, because M is taken about the model's CoM with the measured total force; only the
true centroidal angular-momentum rate L̇ enters r, and the filter attenuates it.

**The correction.** Two parts, both outside the compiled tick (which runs unchanged):

1. *Reference shift*: the controller is given x_d + ê, ê = (r̂_My, −r̂_Mx, 0) / (m̂ g + r̂_F),
   so that its model CoM settles at x_d + ê and the true CoM, c = c_m − e, at x_d.
2. *Wrench feed-forward*: the model's torques τ_k would make the feet carry the model's
   wrench; the truth needs r̂ more. With the feet fixed, the torque change
   Δτ = −S_a Jᵀ Δf (J the stacked LOCAL_WORLD_ALIGNED contact Jacobians, S_a the actuated
   columns) changes the contact wrenches by exactly Δf and accelerates nothing: it cancels
   in the joint rows and is balanced by r̂ in the base rows. Δf shares r̂ equally among the
   feet (vertical force r̂_F / n each, and the moment about c_m that remains, split equally
   as foot torques). Without it the angular-momentum integral has to produce the missing
   moment m g e by a joint error J_G^ω Δq, which the M̄-weighted posture lets the light
   joints (the arms) supply by drifting away: the failure this module removes.

**At rest on the exact model** r = (0, 0, 0) at the equilibrium (the contact wrenches are
the model's), so ê = 0, Δτ = 0: the equilibrium and the closed loop's torques are today's.
Linearized, the observer adds the three states r̂ with ṙ̂ = ω_o (r(x, ẋ) − r̂), where r
depends on the state only through L̇ (a second-order quantity at rest: zero on the exact
model in statics): :func:`linearize_observed` computes the augmented state matrix by the
same finite differences as :func:`wbc.analysis.linearize`, and the tests check that its
eigenvalues are the law's plus three at −ω_o (to the finite differences' accuracy), with
max Re λ < 0.

What it does not see: the CoM height (no static wrench measures it) and a wrong body's
effect on the joint torques beyond the whole-body gravity wrench (a wrong arm mass still
needs the arm's posture to hold it: the postural stiffness floor of
:class:`wbc.controllers.BalanceGains` users, ``posture_stiffness_floor``).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin

from ..analysis.linearization import Linearization, RigidClosedLoop
from ..exceptions import ConfigError, InvalidParameter
from ..model.robot import Robot
from ..references.com_trajectories import ComReference, Constant

DEFAULT_BANDWIDTH = 2.0
"""ω_o of the observer's low-pass [rad/s] (module docstring: why 2)."""
MIN_LOAD_FRACTION = 0.5
"""The observer updates only while the feet carry at least this fraction of the model's
weight (before the first period's wrenches, and while falling, it holds its estimate)."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True, eq=False)
class ShiftedReference(ComReference):
    """A CoM reference plus a shift that the observer updates in place (world frame [m]).

    Attributes:
        base: The commanded reference (anchored at its origin).
        shift: Added to x_d, shape (3,) [m]; ẋ_d and ẍ_d are the base's.
    """

    base: ComReference = field(default_factory=Constant)
    shift: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The base reference's offset (the shift is added by :meth:`sample`)."""
        return self.base.offset(t)

    def sample(
        self, t: float, origin: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d + shift, ẋ_d, ẍ_d) at time t [s], world frame, each shape (3,)."""
        x, dx, ddx = self.base.sample(t, origin)
        return x + self.shift, dx, ddx


class ComOffsetObserver:
    """A balancing controller corrected by the feet's measured wrenches (module docstring).

    Args:
        controller: A :class:`wbc.controllers.MomentumBalanceController` (its compiled or
            Python tick runs unchanged; its ``com_reference`` is wrapped in a
            :class:`ShiftedReference`).
        wrenches: Called once per tick, returns the measured wrenches of the controller's
            contacts in ``controller.contacts`` order, shape (n_c, 6), [force; torque] at
            each contact frame's origin, LOCAL_WORLD_ALIGNED [N, N·m] (e.g. rows of
            :meth:`wbc.Simulator.measure`'s ``wrenches``, through its measurement model).
        bandwidth: ω_o of the residual's low-pass [rad/s] (> 0).
        feedforward: Add the wrench feed-forward Δτ (default off: measured, it made the
            torso-body CoM error of ``BalanceSpec.com_error`` worse, see the README).

    Raises:
        ConfigError: The controller has no ``com_reference`` or no floating base.
        InvalidParameter: ``bandwidth`` not finite and > 0.
    """

    def __init__(
        self,
        controller: Any,
        wrenches: Callable[[], np.ndarray],
        bandwidth: float = DEFAULT_BANDWIDTH,
        feedforward: bool = False,
    ) -> None:
        if not (isinstance(bandwidth, int | float) and math.isfinite(bandwidth) and bandwidth > 0):
            raise InvalidParameter("bandwidth", bandwidth, "must be a finite number > 0 [rad/s]")
        reference = getattr(controller, "com_reference", None)
        if not isinstance(reference, ComReference):
            raise ConfigError("the observer needs a controller with a com_reference")
        robot: Robot = controller.robot
        if not robot.floating_base:
            raise ConfigError("the CoM-offset observer needs a floating-base robot", robot.name)
        self.controller = controller
        self.robot = robot
        self.contacts: tuple[str, ...] = tuple(controller.contacts)
        self.q_desired: np.ndarray = controller.q_desired
        self.bandwidth = float(bandwidth)
        self.feedforward = bool(feedforward)
        self.wrenches = wrenches
        self.reference = ShiftedReference(base=reference)
        controller.com_reference = self.reference
        self._data = robot.model.createData()
        self._frames = [robot.contact(c).frame_id for c in self.contacts]
        self.mass = float(pin.computeTotalMass(robot.model))
        self.gravity = float(np.linalg.norm(robot.model.gravity.linear))
        #: Filtered residual r̂ = (F_z, M_x, M_y) [N, N·m, N·m] (module docstring): the
        #: second of two cascaded first-order stages (the first is :attr:`residual_stage1`).
        self.residual = np.zeros(3)
        self.residual_stage1 = np.zeros(3)
        self._last_t: float | None = None
        self._status: Any = None

    # ------------------------------------------------------------ estimates
    @property
    def offset(self) -> np.ndarray:
        """ê = c_m − c, the model's CoM minus the true one, world frame, shape (3,) [m]."""
        r = self.residual
        weight = self.mass * self.gravity + r[0]
        return np.array([r[2], -r[1], 0.0]) / weight

    def measured_residual(self, q: np.ndarray, wrenches: np.ndarray, t: float) -> np.ndarray:
        """R = (F_z − m (g + z̈_d), M_x, M_y) of one measurement, shape (3,) [N, N·m].

        Args:
            q: Measured configuration, shape (nq,).
            wrenches: Measured contact wrenches, shape (n_c, 6), LOCAL_WORLD_ALIGNED.
            t: Time [s] (for the reference's vertical acceleration).
        """
        model, data = self.robot.model, self._data
        com = pin.centerOfMass(model, data, q)  # forward kinematics too
        pin.updateFramePlacements(model, data)
        return self._residual(com, wrenches, t)

    def _residual(self, com: np.ndarray, wrenches: np.ndarray, t: float) -> np.ndarray:
        w = np.asarray(wrenches, dtype=float).reshape(len(self._frames), 6)
        force = w[:, :3].sum(axis=0)
        moment = w[:, 3:].sum(axis=0)
        for fid, wi in zip(self._frames, w, strict=True):
            moment += np.cross(self._data.oMf[fid].translation - com, wi[:3])
        ddz = self.reference.base.sample(t)[2][2]
        return np.array([force[2] - self.mass * (self.gravity + ddz), moment[0], moment[1]])

    # ------------------------------------------------------------ the tick
    def torque(self, t: float, q: np.ndarray, v: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """τ of the corrected controller for a given residual estimate, shape (na,) [N·m].

        Does not update the estimate (the linearization calls it with frozen estimates).
        """
        self.reference.shift[:] = self._offset_of(residual)
        tau = np.asarray(self.controller.compute(t, q, v), dtype=float)
        if not self.feedforward:
            return tau
        model, data = self.robot.model, self._data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q, False)
        delta_f = self._wrench_share(com, residual)
        jac = np.vstack([pin.getFrameJacobian(model, data, f, _LWA) for f in self._frames])
        return tau - (jac[:, self.robot.actuated_v].T @ delta_f)

    def _offset_of(self, residual: np.ndarray) -> np.ndarray:
        weight = self.mass * self.gravity + residual[0]
        return np.array([residual[2], -residual[1], 0.0]) / weight

    def _wrench_share(self, com: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """Δf, shape (6 n_c,): the residual shared equally among the feet (LWA)."""
        n = len(self._frames)
        forces = np.array([0.0, 0.0, residual[0] / n])
        moment = np.array([residual[1], residual[2], 0.0])
        for fid in self._frames:
            moment -= np.cross(self._data.oMf[fid].translation - com, forces)
        share = np.concatenate([forces, moment / n])
        return np.tile(share, n)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques of the actuated joints at time t, shape (na,) [N·m]; updates r̂ first.

        Args:
            t: Time [s].
            q: Measured configuration, shape (nq,).
            v: Measured velocity, shape (nv,).

        Raises:
            InvalidState: q or v of the wrong size or non-finite.
        """
        start = time.perf_counter()
        q, v = self.robot.check_state(q, v)
        r = self.measured_residual(q, self.wrenches(), t)
        weight = self.mass * self.gravity
        if np.isfinite(r).all() and r[0] + weight >= MIN_LOAD_FRACTION * weight:
            dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
            gain = -math.expm1(-self.bandwidth * dt)
            self.residual_stage1 += gain * (r - self.residual_stage1)
            self.residual += gain * (self.residual_stage1 - self.residual)
        self._last_t = t
        tau = self.torque(t, q, v, self.residual)
        status = self.controller.status
        x_d = self.reference.base.sample(t)[0]
        # the error against the commanded reference, not the shifted one
        self._status = replace(status, com_error=status.com - x_d)
        self._status.tick_time = time.perf_counter() - start
        return tau

    @property
    def status(self) -> Any:
        """The controller's status of the last tick, its ``com_error`` against x_d itself."""
        return self._status if self._status is not None else self.controller.status

    @property
    def backend(self) -> str:
        """The wrapped controller's backend."""
        return str(getattr(self.controller, "backend", "python"))

    def __repr__(self) -> str:
        return (
            f"ComOffsetObserver(bandwidth={self.bandwidth:g}, feedforward={self.feedforward}, "
            f"controller={self.controller!r})"
        )


class _ObservedLoop(RigidClosedLoop):
    """The rigid closed loop of an observer with a frozen estimate; keeps the wrenches."""

    def __init__(self, observer: ComOffsetObserver, t: float) -> None:
        super().__init__(observer, t)
        self.observer = observer
        self.estimate = np.zeros(3)
        self.last_wrenches = np.zeros((len(self.contacts), 6))

    def acceleration(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        robot, model, data = self.robot, self.model, self.data
        tau = self.observer.torque(self.t, q, v, self.estimate)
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
        nv, nc6 = robot.nv, jac.shape[0]
        kkt = np.zeros((nv + nc6, nv + nc6))
        kkt[:nv, :nv] = data.M
        kkt[:nv, nv:] = jac.T
        kkt[nv:, :nv] = jac
        sol = np.linalg.solve(kkt, np.concatenate([robot.actuation_matrix @ tau - h, -drift]))
        # M ν̇ + Jᵀ λ = S τ − h: the contact wrenches on the robot are f = −λ
        self.last_wrenches = -sol[nv:].reshape(-1, 6)
        return sol[:nv]

    def augmented_rates(self, z: np.ndarray) -> np.ndarray:
        """(ẋ, ṙ̂) at z = (x, r̂), shape (2 n_s + 3,)."""
        n = 2 * self.ns
        self.estimate = z[n:]
        xdot = self.rates(z[:n])
        s = z[: self.ns]
        q = self.configuration(s)
        r = self.observer.measured_residual(q, self.last_wrenches, self.t)
        return np.concatenate([xdot, self.observer.bandwidth * (r - z[n:])])


def linearize_observed(
    observer: ComOffsetObserver, eps: float = 1e-6, t: float = 0.0
) -> Linearization:
    """Linearize the observer's closed loop with rigid contacts, its three states included.

    The state is z = (s, ṡ, r̂): :func:`wbc.analysis.linearize`'s minimal coordinates plus
    the filtered residual, with ṙ̂ = ω_o (r − r̂), r from the contact wrenches of the
    constrained dynamics (the rigid contacts' multipliers). Central finite differences, step
    ``eps`` [rad, rad/s] on x and ``eps`` × 10⁴ [N, N·m] on r̂ (a wrench of 10⁻² N on a
    300 N robot moves the reference by ~10⁻⁵ m, as ``eps`` moves the joints).

    Returns:
        The augmented :class:`wbc.analysis.Linearization` (``basis`` is the joint basis Z).
    """
    start = time.perf_counter()
    loop = _ObservedLoop(observer, t)
    n = 2 * loop.ns + 3
    steps = np.full(n, eps)
    steps[-3:] = eps * 1e4
    a_mat = np.zeros((n, n))
    for i in range(n):
        dz = np.zeros(n)
        dz[i] = steps[i]
        a_mat[:, i] = (loop.augmented_rates(dz) - loop.augmented_rates(-dz)) / (2 * steps[i])
    eig = np.linalg.eigvals(a_mat)
    eig = eig[np.argsort(-eig.real, kind="stable")]
    return Linearization(a_mat, eig, loop.basis, time.perf_counter() - start)
