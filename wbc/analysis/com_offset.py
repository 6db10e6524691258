"""Static CoM offsets: a held CoM reference's equilibrium, linearization and reference radius.

The radius is the one of the postural reference's per-tick iteration that reaches it.

With the CoM reference held at x_com^d = x_com(q^d(0)) + Δ, the ``default`` law's equilibrium
is its CoM-consistent postural reference q^d(Δ) (:class:`wbc.tasks.posture_reference.
ComConsistentPosture`): the configuration nearest the nominal posture with the feet at their
placements and the CoM at the target. There the CoM error, the postural error and the angular
integral J_G^ω (q_j − q_j^d) all vanish. Two things decide whether the controller holds it:

* the closed loop in continuous time, linearized at q^d(Δ) with the feet welded
  (:func:`wbc.analysis.linearize` with ``equilibrium``): max Re λ < 0;
* the reference's own discrete iteration (one Gauss–Newton step per tick, warm-started): its
  spectral radius at the fixed point, :func:`reference_iteration_radius`, must be < 1, or
  q^d alternates tick by tick with a growing amplitude (a flip bifurcation), whatever dt.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers.momentum_balance_controller import MomentumBalanceController, momentum_balance
from ..exceptions import ConvergenceError, InvalidParameter
from ..model.robot import Robot
from ..references.com_trajectories import Constant
from ..tasks.posture_reference import POSTURE_GAIN, ComConsistentPosture
from .linearization import Linearization, linearize


@dataclass(frozen=True)
class OffsetStability:
    """Result of :func:`offset_stability` at one static CoM offset.

    Attributes:
        offset: Δ, the CoM reference's offset from the nominal CoM, world frame, shape (3,) [m].
        com_target: x_com^d = x_com(q^d(0)) + Δ, world frame, shape (3,) [m].
        nominal: q^d(0), the nominal posture, shape (nq,).
        equilibrium: q^d(Δ), shape (nq,).
        linearization: The closed loop linearized there (rigid contacts).
        reference_radius: Spectral radius of the postural reference's per-tick iteration at
            q^d(Δ) [-] (< 1: the reference converges).
    """

    offset: np.ndarray
    com_target: np.ndarray
    nominal: np.ndarray
    equilibrium: np.ndarray
    linearization: Linearization
    reference_radius: float

    @property
    def max_real(self) -> float:
        """Largest real part of the eigenvalues of the linearized closed loop [1/s]."""
        return self.linearization.max_real


def static_equilibrium(
    controller: MomentumBalanceController,
    t: float = 0.0,
    tol: float = 1e-12,
    max_ticks: int = 5000,
) -> np.ndarray:
    """Run the ``default`` law's postural reference at time t until it stops moving.

    The CoM reference is sampled at t (hold it with :class:`wbc.references.Constant`). With
    the Python tick the reference is iterated directly; with the compiled tick, through
    ``controller.compute(t, q^d, 0)`` (its reference is inside the kernel).

    Args:
        controller: A :class:`wbc.controllers.MomentumBalanceController`, law ``default``.
        t: Time [s].
        tol: Largest change of q^d between two ticks at convergence [rad, m].
        max_ticks: Ticks allowed.

    Returns:
        q^d, shape (nq,), the equilibrium of the held CoM reference.

    Raises:
        InvalidParameter: The law has no CoM-consistent postural reference.
        ConvergenceError: The reference did not settle (e.g. a per-tick iteration with a
            spectral radius above 1).
    """
    ref = controller._posture_reference
    if controller.law != "default" or ref is None:
        raise InvalidParameter(
            "law",
            controller.law,
            "a static CoM offset needs the default law (its CoM-consistent postural reference)",
        )
    robot = controller.robot
    x_d = controller.com_reference.sample(t)[0]
    q = np.array(controller.q_desired, dtype=float)
    change = np.inf
    for _ in range(max_ticks):
        if controller.backend == "kernel":
            controller.compute(t, q, np.zeros(robot.nv))
            q_new = controller.posture_reference_state()[0]  # type: ignore[index]
        else:
            q_new = ref.update(t, x_d).copy()
        change = float(np.abs(pin.difference(robot.model, q, q_new)).max())
        q = q_new
        if change < tol:
            return q
    raise ConvergenceError("CoM-consistent postural reference", change, max_ticks)


def reference_iteration_radius(
    reference: ComConsistentPosture, q: np.ndarray, target: np.ndarray, eps: float = 1e-7
) -> float:
    """Spectral radius of q ↦ q ⊕ dq(q), one tick of the postural reference, at q.

    The map's Jacobian is taken on the tangent space by central differences with
    ``pin.integrate`` / ``pin.difference``; ``reference`` is left at its current state except
    for its CoM target.

    Args:
        reference: The postural reference (its Gauss–Newton solver and posture gain).
        q: Fixed point, shape (nq,).
        target: CoM target x_com^d, world frame, shape (3,) [m].
        eps: Finite-difference step [rad, m].
    """
    model, solver = reference.model, reference.solver
    reference._com_task.set_target(np.asarray(target, dtype=float))

    def tick(x: np.ndarray) -> np.ndarray:
        return pin.integrate(model, x, solver.step(x).copy())

    center = tick(q)
    jac = np.zeros((model.nv, model.nv))
    for i in range(model.nv):
        d = np.zeros(model.nv)
        d[i] = eps
        plus = tick(pin.integrate(model, q, d))
        minus = tick(pin.integrate(model, q, -d))
        jac[:, i] = (
            pin.difference(model, center, plus) - pin.difference(model, center, minus)
        ) / (2.0 * eps)
    return float(np.abs(np.linalg.eigvals(jac)).max())


def offset_stability(
    robot: Robot,
    contacts: tuple[str, ...],
    offset: np.ndarray,
    posture_gain: float | None = None,
    **options: Any,
) -> OffsetStability:
    """The ``default`` law held at a static CoM offset: equilibrium, max Re λ, reference radius.

    Args:
        robot: A floating-base :class:`wbc.Robot`.
        contacts: The feet in contact.
        offset: Δ, world frame, shape (3,) [m].
        posture_gain: α of the postural reference's pull (None: :data:`POSTURE_GAIN`)
            for :attr:`OffsetStability.reference_radius`; the equilibrium does not depend
            on it.
        **options: Passed to :func:`wbc.controllers.momentum_balance` (e.g. ``gains``,
            ``backend``).

    Raises:
        ConvergenceError: The postural reference did not settle at this offset.
    """
    offset = np.asarray(offset, dtype=float)
    nominal = momentum_balance(robot, contacts, law="default", **options)
    origin = nominal.com_desired0 + offset
    controller = momentum_balance(
        robot,
        contacts,
        law="default",
        com_reference=Constant(origin=(float(origin[0]), float(origin[1]), float(origin[2]))),
        **options,
    )
    q_eq = static_equilibrium(controller)
    lin = linearize(controller, equilibrium=q_eq)
    gain = POSTURE_GAIN if posture_gain is None else posture_gain
    probe = ComConsistentPosture(robot, controller.q_desired, contacts, posture_gain=gain)
    radius = reference_iteration_radius(probe, q_eq, origin)
    return OffsetStability(offset, origin, controller.q_desired.copy(), q_eq, lin, radius)
