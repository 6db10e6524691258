"""Torque errors the model does not see: a generalized-momentum disturbance observer.

A real robot's joints do not produce the torques they are sent: the low-level torque loop has
a gain error of several percent per joint, the links' masses are not the model's, the joints
have friction. All of it is a generalized force τ_d that the controller's model leaves out,

    M(q) ν̇ + h(q, ν) = Sᵀ τ + Jᵀ f + τ_d,                                  (1)

with f the contact wrenches (J the stacked LOCAL_WORLD_ALIGNED contact Jacobians, at the
contact frames' origins), S the actuation selection (Sᵀ τ puts the actuated torques in the
velocity rows) and M, h = C ν + g the *model's*. The balancing law computes τ for τ_d = 0.
A gain error of 5 % is a torque error in every joint that carries load (iCub stands on
nearly straight legs: ≈ 0.2 N·m at its ankles), which the feet's wrench hardly shows (it is
mostly internal): measured in issue #16, it makes the M̄-weighted posture drift by
0.06–0.09 rad within 0.2 s and stops the run.

**The observer** (De Luca and Mattone, "Sensorless robot collision detection and hybrid
force/motion control", ICRA 2005; the generalized momentum p = M ν): since Ṁ = C + Cᵀ,
(1) gives ṗ = Sᵀ τ + Jᵀ f + Cᵀ ν − g + τ_d, and

    r(t) = K_o (p(t) − p(0) − ∫₀ᵗ (Sᵀ τ + Jᵀ f + Cᵀ ν − g + r) ds)

obeys ṙ = K_o (τ_d − r): r is τ_d through a first-order lag of bandwidth K_o [rad/s] in every
velocity coordinate, from what a real iCub or Talos measures (joint encoders and their
velocities, the base estimate, and the feet's 6-axis force/torque sensors for f), with no
acceleration and no differentiation. In discrete time the integral is a sum over the control
period of the values measured at each tick, with the torque that was sent.

**The correction** makes the true robot move as the model would under the law's torques:
find δτ and δf with Sᵀ δτ + Jᵀ δf = −τ_d, i.e. joint torques that cancel τ_d with the help
of the contact wrenches. On a floating base with at least one foot on the ground the base
columns J_b of J (6 n_c × 6) have full rank, so the base rows give δf = −(J_bᵀ)⁺ r_b (the
least Σ |f_i|² + |τ_i / ℓ|², :data:`FOOT_TORQUE_LENGTH`) and the joint rows
δτ = −(r_a − J_aᵀ (J_bᵀ)⁺ r_b): the feet carry the base rows' share (a wrong weight, a CoM
off by centimetres) and the joints cancel the rest (gain errors, friction, the joint rows
of a mass error). Cancelling the joint rows alone (δτ = −r_a) was tried first and is
wrong: it holds the joints as if the contacts carried the model's weight, which no
equilibrium satisfies when the base rows are wrong (measured: a 4 mm CoM error then stops
at 0.25 s instead of 1.1 s). With the correction the model's CoM goes to the reference and
the true CoM stays off by the model's error; :class:`wbc.controllers.ComOffsetObserver`
(with ``feedforward=False``, since this correction already carries the wrench) shifts the
reference by it, from the same sensors. This one goes outside: it must see the torques sent.
The correction is clipped to the URDF torque limits.

**At rest on the exact model** τ_d = 0, so r decays as e^(−K_o t) whatever the robot does:
the observer's states do not depend on the closed loop's, and the loop's spectrum is the
law's plus −K_o (nv times): the stable law's guarantee is kept (tested with the
linearization, :func:`wbc.analysis.linearize_disturbance_observed`). Its noise: r is
K_o (p − ∫ …), so the velocity noise σ_ν passes unfiltered as K_o M σ_ν (at K_o = 60 rad/s,
σ_ν = 10⁻² rad/s and a leg's inertia of 0.1–0.3 kg·m²: 0.06–0.2 N·m per sample, which the
robot's own inertia low-passes), and force noise as K_o Δt Jᵀ σ_f per sample. A torque that
arrives late (a lag, a delay D) is a disturbance too, r = τ_s(t − D) − τ_s(t) through the lag:
the loop is then s + K_o e^(−sD) = 0, stable for K_o D < π/2 (D = 7 ms: K_o < 220 rad/s).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, InvalidParameter
from ..model.robot import Robot
from ..model.workspace import PinocchioWorkspace
from .wrapper import ControllerWrapper

DEFAULT_BANDWIDTH = 60.0
"""K_o [rad/s]: the residual learns a step of torque error to 63 % in 17 ms. Measured on iCub
(two feet, the 3 cm 0.3 Hz sinusoid, 10 robots a level, joint-rows correction): with a gain
spread of 0.2, 10 rad/s kept 6 of 10, 30 and 60 rad/s all 10 (largest joint error 0.37 and
0.19 rad), and 60 rad/s all 10 at 0.3 as well; with lag, delay, friction and noise added
(0.1 spread) 30 and 60 rad/s kept all 10. Its bounds: the velocity noise it passes and a
late torque's loop (module docstring)."""

FOOT_TORQUE_LENGTH = 0.02
"""ℓ [m]: the feet carry the base rows' residual with the least Σ |f_i|² + |τ_i / ℓ|², so that a
moment goes into force differences between the feet (a lever of the stance width) rather
than into each foot's own torque (a centre of pressure shifted toward the sole's edge: a
20 mm lateral CoM error on iCub's narrow soles tipped a foot with ℓ = 1 m)."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class DisturbanceObserver(ControllerWrapper, PinocchioWorkspace):
    """A balancing controller whose model's missing generalized force is estimated and cancelled.

    Wrap it outside everything else that changes the torques (it must see the torques sent;
    beside a :class:`wbc.controllers.ComOffsetObserver`, give that one
    ``feedforward=False``: this correction already carries the wrench through the feet, as
    :func:`wbc.experiments.run_balance` does). The contacts are the controller's at
    construction.

    Args:
        controller: Anything with ``robot``, ``contacts``, ``compute(t, q, v) -> τ`` and
            ``status`` (a :class:`wbc.controllers.MomentumBalanceController`, or one wrapped
            by :class:`wbc.controllers.ComOffsetObserver`).
        wrenches: Called once per tick, returns the measured wrenches of the controller's
            contacts in ``controller.contacts`` order, shape (n_c, 6), [force; torque] at
            each contact frame's origin, LOCAL_WORLD_ALIGNED [N, N·m].
        bandwidth: K_o [rad/s] (> 0).
        correct: Add the correction δτ to the torques (False: estimate only).

    Raises:
        ConfigError: The controller's robot has no floating base.
        InvalidParameter: ``bandwidth`` is not finite and > 0.
    """

    def __init__(
        self,
        controller: Any,
        wrenches: Callable[[], np.ndarray],
        bandwidth: float = DEFAULT_BANDWIDTH,
        *,
        correct: bool = True,
    ) -> None:
        if not (isinstance(bandwidth, int | float) and math.isfinite(bandwidth) and bandwidth > 0):
            raise InvalidParameter("bandwidth", bandwidth, "must be a finite number > 0 [rad/s]")
        robot: Robot = controller.robot
        if not robot.floating_base:
            raise ConfigError("the disturbance observer needs a floating-base robot", robot.name)
        self.controller = controller
        self.robot = robot
        self.contacts: tuple[str, ...] = tuple(controller.contacts)
        self.q_desired: np.ndarray = controller.q_desired
        self.wrenches = wrenches
        self.bandwidth = float(bandwidth)
        self.correct = bool(correct)
        self._data = robot.model.createData()
        self._frames = [robot.contact(c).frame_id for c in self.contacts]
        self._act = robot.actuated_v
        limits = np.asarray(robot.torque_limits, dtype=float)
        self._limits = np.where(np.isfinite(limits) & (limits > 0), limits, np.inf)
        nv = robot.model.nv
        self._zero_v = np.zeros(nv)
        #: r, the estimated generalized disturbance τ_d, shape (nv,) [N, N·m] (the base's
        #: six rows in its LOCAL frame, as Pinocchio's free-flyer velocity).
        self.residual = np.zeros(nv)
        self._momentum0: np.ndarray | None = None
        self._integral = np.zeros(nv)
        self._known: np.ndarray | None = None  # Sᵀ τ + k of the last tick
        self._wrench_scale = np.tile([1.0, 1.0, 1.0] + [FOOT_TORQUE_LENGTH] * 3, len(self._frames))
        self._last_t: float | None = None

    def correction(self, residual: np.ndarray, feet_jacobian: np.ndarray) -> np.ndarray:
        """The torques' correction δτ for an estimate r, shape (na,) [N·m].

        δτ = −(r_a − J_aᵀ δf) with δf = (J_bᵀ)⁺ r_b: the feet carry the base rows' share
        (module docstring), clipped to the torque limits.

        Args:
            residual: r, shape (nv,).
            feet_jacobian: J, the contacts' stacked LOCAL_WORLD_ALIGNED frame Jacobians at
                the state, shape (6 n_c, nv).
        """
        if not self.correct:
            return np.zeros(self.robot.na)
        nb = self.robot.n_base
        # least-norm in (force, torque / ℓ): moments by force differences between the feet
        # before centres of pressure (FOOT_TORQUE_LENGTH)
        # A = J_bᵀ D has full row rank (6) on one foot or two: x = Aᵀ (A Aᵀ)⁻¹ r_b
        scaled = feet_jacobian[:, :nb].T * self._wrench_scale
        through_feet = self._wrench_scale * (
            scaled.T @ np.linalg.solve(scaled @ scaled.T, residual[:nb])
        )
        delta = residual[self._act] - feet_jacobian[:, self._act].T @ through_feet
        return -np.clip(delta, -self._limits, self._limits)

    def feet_jacobian(self, q: np.ndarray) -> np.ndarray:
        """J, the contacts' stacked LOCAL_WORLD_ALIGNED frame Jacobians, shape (6 n_c, nv)."""
        model, data = self.robot.model, self._data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return np.vstack([pin.getFrameJacobian(model, data, f, _LWA) for f in self._frames])

    def generalized_terms(
        self, q: np.ndarray, v: np.ndarray, wrenches: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The momentum p = M ν and k = Jᵀ f + Cᵀ ν − g + τ_e at a state, each shape (nv,).

        The model's (the controller's robot): M the joint-space inertia, C its Coriolis
        matrix (Pinocchio's, with Ṁ = C + Cᵀ), g the generalized gravity, τ_e the elastic
        joints' spring-damper force, J the contact frames' LOCAL_WORLD_ALIGNED Jacobians;
        ṗ = Sᵀ τ + k + τ_d (module docstring).

        Args:
            q: Configuration, shape (nq,).
            v: Velocity, shape (nv,).
            wrenches: The contacts' measured wrenches, shape (n_c, 6), LOCAL_WORLD_ALIGNED
                at each contact frame's origin [N, N·m].
        """
        return self._terms(q, v, wrenches, self.feet_jacobian(q))

    def _terms(
        self, q: np.ndarray, v: np.ndarray, wrenches: np.ndarray, feet_jacobian: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`generalized_terms` with the feet's Jacobian at q already computed."""
        model, data = self.robot.model, self._data
        gravity = pin.computeGeneralizedGravity(model, data, q).copy()
        # M ν = RNEA(q, 0, ν) − g: O(n), and no triangle of the CRBA to complete
        momentum = pin.rnea(model, data, q, self._zero_v, v) - gravity
        coriolis = pin.computeCoriolisMatrix(model, data, q, v)
        w = np.asarray(wrenches, dtype=float).reshape(-1)
        known = coriolis.T @ v - gravity + self.robot.elastic_torque(q, v) + feet_jacobian.T @ w
        return momentum, known

    def torque(self, t: float, q: np.ndarray, v: np.ndarray, residual: np.ndarray) -> np.ndarray:
        """τ of the corrected controller for a given estimate r, shape (na,) [N·m].

        Does not update the estimate (the linearization calls it with a frozen one).
        """
        tau = np.asarray(self.controller.compute(t, q, v), dtype=float)
        return tau + self.correction(residual, self.feet_jacobian(q))

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques of the actuated joints at time t, shape (na,) [N·m]; updates r first.

        The estimate integrates, over the period since the last tick, the terms measured
        then with the torques sent then (explicit Euler; its error is O(Δt) of ṗ's change
        over a tick).

        Args:
            t: Time [s].
            q: Measured configuration, shape (nq,).
            v: Measured velocity, shape (nv,).

        Raises:
            InvalidState: q or v of the wrong size or non-finite.
        """
        start = time.perf_counter()
        q, v = self.robot.check_state(q, v)
        jac = self.feet_jacobian(q)  # for the terms and the correction
        momentum, known = self._terms(q, v, self.wrenches(), jac)
        finite = bool(np.isfinite(momentum).all() and np.isfinite(known).all())
        if self._momentum0 is None:
            if finite:
                self._momentum0 = momentum
        elif finite and self._known is not None and self._last_t is not None:
            dt = max(0.0, t - self._last_t)
            self._integral += dt * (self._known + self.residual)
            residual = self.bandwidth * (momentum - self._momentum0 - self._integral)
            if np.isfinite(residual).all():
                self.residual = residual
        self._last_t = t
        tau = np.asarray(self.controller.compute(t, q, v), dtype=float)
        tau = tau + self.correction(self.residual, jac)
        if finite:
            self._known = known
            self._known[self._act] += tau
        status = self.controller.status
        if status is not None and hasattr(status, "tick_time"):
            status.tick_time = time.perf_counter() - start
        return tau

    def __repr__(self) -> str:
        return (
            f"DisturbanceObserver(bandwidth={self.bandwidth:g}, correct={self.correct}, "
            f"controller={self.controller!r})"
        )
