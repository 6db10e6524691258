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

**The observer.** It estimates the *residual wrench* r = (F_z − m̂ (g + z̈_d), M_x − L̇_x,
M_y − L̇_y) [N, N·m, N·m], what the feet carry beyond what the model expects: its own weight
(z̈_d the reference's vertical acceleration) and, about its CoM, the rate of its centroidal
angular momentum L̇ (the model's L = A_G^ω(q) ν at the measured state, world axes,
differenced over the tick). Subtracting L̇ matters: right after a model error starts to act,
the feet do not carry the missing moment yet, the body's angular momentum absorbs it, and a
wrench-only estimate would lag by the whole transient. The horizontal accelerations (m ẍ in
F under the sinusoid) drop out of M exactly, because M is taken about the model's CoM with
the measured total force.

The filter is two cascaded first-order lags of bandwidth ω_o each (``bandwidth``, default
10 rad/s), r̂₁ ← r̂₁ + α (r − r̂₁), r̂ ← r̂ + α (r̂₁ − r̂), α = 1 − e^(−ω_o Δt). Why two: the
``default`` law's postural reference differentiates the CoM reference twice by finite
differences over one tick (:class:`wbc.tasks.posture_reference.ComConsistentPosture`), so the
shift must have a bounded second derivative (ω_o² times the residual's noise), which one
lag does not give (measured: a single lag at 2 rad/s made the closed loop diverge within
0.3 s on the *exact* model, the noise of r amplified by 1/Δt²). Why 10 rad/s: measured, a
20 mm error makes the joints drift by a radian within 0.2–0.3 s; at 2 rad/s the estimate
arrives too late, at 10 rad/s (a 0.1 s lag per stage, the error learnt to 1 % in ≈ 0.66 s)
the joints stay within 0.4 rad and come back. The noise it passes is small: 1 N / 0.05 N·m
per sample on a 280 N robot is ~2 mm of CoM per sample, ×√(α/2) ≈ 0.14 mm after one stage.

**The correction.** Two parts, both outside the compiled tick (which runs unchanged):

1. *Reference shift*: the controller is given x_d + ê_s, ê = (r̂_My, −r̂_Mx, 0) / (m g + r̂_F),
   so that its model CoM settles at x_d + ê and the true CoM, c = c_m − e, at x_d. ê_s is ê
   through two further lags of ``shift_bandwidth`` ω_s (default 2 rad/s): the shift only
   has to be right after the transient (1 % of a step left after 3.3 s, inside the 5 s
   before the true-CoM metric), and a fast one is a CoM step of the full error at the
   start (measured: with ω_s = ω_o = 10 rad/s, 20 mm errors in −x, ±y stop within
   0.2–0.4 s; with 2 rad/s they last until ≈ 2.5 s).
2. *Wrench feed-forward*: the model error is taken as an external wrench w = −r̂ (about c_m)
   on one body B (``body``; default the heaviest, where a whole-body CoM error is most
   likely the largest mass's, as :class:`wbc.experiments.BalanceSpec` injects it). With
   the feet fixed, Δτ = −S_a (Jᵀ Δf + J_Bᵀ w) (J the stacked LOCAL_WORLD_ALIGNED contact
   Jacobians, J_B body B's at its joint origin, S_a the actuated columns, Δf = r̂ shared
   equally among the feet) cancels w in the joint rows and makes the feet carry Δf, which
   balances it in the base rows: the model's torques plus Δτ hold the true robot where they
   would hold the model. Without it the angular-momentum integral has to produce the
   missing moment m g e by a joint error J_G^ω Δq, which the M̄-weighted posture lets the
   light joints (the arms) and the torso supply by drifting away: the failure measured in
   issue #16.

**At rest on the exact model** r = 0 at the equilibrium (the contact wrenches are the
model's and L̇ = 0), so ê = 0, Δτ = 0: the equilibrium and the torques are today's (tested).
Linearized, the observer adds twelve states (the four lags): :func:`linearize_observed`
computes the augmented state matrix by the same finite differences as
:func:`wbc.analysis.linearize`; the law's eigenvalues are kept and the new ones sit near
−ω_o and −ω_s, so max Re λ < 0 (tested).

What it does not see: the CoM height (no static wrench measures it), and errors spread over
many bodies (mass spread), whose joint torques the single-body feed-forward attributes to B:
the rest is left to the posture (``posture_stiffness_floor`` of
:func:`wbc.momentum_balance` raises the light joints' stiffness).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, InvalidParameter
from ..model.robot import Robot
from ..references.com_trajectories import ComReference, Constant
from .wrapper import ControllerWrapper

DEFAULT_BANDWIDTH = 10.0
"""ω_o of each of the observer's two lags [rad/s] (module docstring: why 10)."""
DEFAULT_SHIFT_BANDWIDTH = 2.0
"""ω_s of the reference shift's two further lags [rad/s] (module docstring)."""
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


class ComOffsetObserver(ControllerWrapper):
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
        feedforward: Add the wrench feed-forward Δτ (else only the reference shift).
        body: The link whose body the model error is attributed to (the feed-forward's
            external wrench acts there; module docstring); None: the heaviest body, where a
            whole-body CoM error is the largest mass's.
        shift_bandwidth: ω_s of the reference shift's two further lags [rad/s] (> 0).

    Raises:
        ConfigError: The controller has no ``com_reference`` or no floating base.
        InvalidParameter: ``bandwidth`` or ``shift_bandwidth`` not finite and > 0.
    """

    def __init__(
        self,
        controller: Any,
        wrenches: Callable[[], np.ndarray],
        bandwidth: float = DEFAULT_BANDWIDTH,
        feedforward: bool = True,
        body: str | None = None,
        shift_bandwidth: float = DEFAULT_SHIFT_BANDWIDTH,
    ) -> None:
        for name, value in (("bandwidth", bandwidth), ("shift_bandwidth", shift_bandwidth)):
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise InvalidParameter(name, value, "must be a finite number > 0 [rad/s]")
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
        self.shift_bandwidth = float(shift_bandwidth)
        self.feedforward = bool(feedforward)
        self.wrenches = wrenches
        self.reference = ShiftedReference(base=reference)
        controller.com_reference = self.reference
        self._data = robot.model.createData()
        self._frames = [robot.contact(c).frame_id for c in self.contacts]
        model = robot.model
        if body is None:
            self.body_joint = int(np.argmax([inertia.mass for inertia in model.inertias]))
        else:
            self.body_joint = int(model.frames[robot.frame_id(body)].parentJoint)
        self.mass = float(pin.computeTotalMass(robot.model))
        self.gravity = float(np.linalg.norm(robot.model.gravity.linear))
        #: Filtered residual r̂ = (F_z, M_x, M_y) [N, N·m, N·m] (module docstring): the
        #: second of two cascaded first-order stages (the first is :attr:`residual_stage1`).
        self.residual = np.zeros(3)
        self.residual_stage1 = np.zeros(3)
        #: The residual the reference shift uses, r̂ through two more lags of
        #: ``shift_bandwidth`` (the shift need not be fast; a fast one is a CoM step).
        self.shift_residual = np.zeros(3)
        self._shift_stage1 = np.zeros(3)
        self._last_t: float | None = None
        self._last_angular: np.ndarray | None = None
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
    def torque(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        residual: np.ndarray,
        shift_residual: np.ndarray | None = None,
    ) -> np.ndarray:
        """τ of the corrected controller for given residual estimates, shape (na,) [N·m].

        ``residual`` feeds the feed-forward, ``shift_residual`` (default: ``residual``) the
        reference shift. Does not update the estimates (the linearization calls it with
        frozen ones).
        """
        shifted = residual if shift_residual is None else shift_residual
        self.reference.shift[:] = self._offset_of(shifted)
        tau = np.asarray(self.controller.compute(t, q, v), dtype=float)
        if not self.feedforward:
            return tau
        model, data = self.robot.model, self._data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q, False)
        delta_f = self._wrench_share(com, residual)
        jac = np.vstack([pin.getFrameJacobian(model, data, f, _LWA) for f in self._frames])
        # the model error as an external wrench w = −r on the body, at its joint's origin
        origin = data.oMi[self.body_joint].translation
        force = np.array([0.0, 0.0, -residual[0]])
        moment = -np.array([residual[1], residual[2], 0.0]) + np.cross(com - origin, force)
        j_body = pin.getJointJacobian(model, data, self.body_joint, _LWA)
        act = self.robot.actuated_v
        generalized = jac[:, act].T @ delta_f + j_body[:, act].T @ np.concatenate([force, moment])
        return tau - generalized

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
        # the moment the feet carry is L̇ + (c − c_m) × F: take out the model's L̇ (about c_m,
        # world axes, a backward difference over the tick)
        momentum = pin.computeCentroidalMomentum(self.robot.model, self._data, q, v)
        angular = momentum.angular.copy()
        dt = 0.0 if self._last_t is None else max(0.0, t - self._last_t)
        rate_known = self._last_angular is not None and dt > 0
        if rate_known:
            r[1:] -= (angular[:2] - self._last_angular[:2]) / dt  # type: ignore[index]
        self._last_angular = angular
        weight = self.mass * self.gravity
        loaded = np.isfinite(r).all() and r[0] + weight >= MIN_LOAD_FRACTION * weight
        if loaded and rate_known:
            gain = -math.expm1(-self.bandwidth * dt)
            self.residual_stage1 += gain * (r - self.residual_stage1)
            self.residual += gain * (self.residual_stage1 - self.residual)
            slow = -math.expm1(-self.shift_bandwidth * dt)
            self._shift_stage1 += slow * (self.residual - self._shift_stage1)
            self.shift_residual += slow * (self._shift_stage1 - self.shift_residual)
        self._last_t = t
        tau = self.torque(t, q, v, self.residual, self.shift_residual)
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

    def __repr__(self) -> str:
        return (
            f"ComOffsetObserver(bandwidth={self.bandwidth:g}, feedforward={self.feedforward}, "
            f"controller={self.controller!r})"
        )
