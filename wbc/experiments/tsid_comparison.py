"""TSID beside wbc's tick: one stance, one CoM reference, the same recorded states (issue #15).

TSID (Del Prete et al., https://github.com/stack-of-tasks/tsid, ``tsid`` 1.10) is the
reference open-source task-space inverse-dynamics library on Pinocchio. This module builds
the TSID formulation that does the job of :func:`wbc.momentum_balance` (balance on the given
feet while the CoM follows a reference) and times its tick interleaved with wbc's tick on the
same recorded states. TSID is optional: when it cannot be imported, or its formulation
cannot be built, the comparison is skipped with the reason and NaN numbers.

**The TSID formulation** (``InverseDynamicsFormulationAccForce``, decision variables the
accelerations ν̇ (nv,) and four corner forces per foot (12,), solved by
``SolverHQuadProgFast``, TSID's eiquadprog active-set solver):

* priority 0 (hard): the floating-base rows of the dynamics and, per foot, a ``Contact6d`` at
  the sole frame (LOCAL axes) with
  - motion gains K_p = K_d = 0: the sole's spatial acceleration J ν̇ + J̇ ν = 0, the rigid
    contact wbc's torque map assumes;
  - contact points: the sole's corners shrunk by wbc's ``cop_margin``, normal +z;
  - friction coefficient μ' = μ cos(π/facets), the coefficient of wbc's inscribed pyramid
    (with wbc's 4 facets, the same |f_x|, |f_y| ≤ μ' f_z, here per corner);
  - total normal force in [f_min, f_max], wbc's ``min_normal_force`` and
    ``max_normal_force`` (no bound: :data:`NO_MAX_NORMAL_FORCE`).

  Each corner force in its pyramid makes exactly wbc's pyramid, CoP and corner-torsion rows
  (wbc's are the sole's corners without margin plus CoP rows with it; TSID's corners with the
  margin are a subset of that set); only wbc's torsion row |τ_z| ≤ μ_t f_z has no TSID
  counterpart.
* priority 1 (weighted): ``TaskComEquality``, x_com tracking wbc's CoM reference sampled at t
  (position, velocity and acceleration; weight :data:`COM_WEIGHT`), ``TaskJointPosture`` to
  wbc's q_desired (weight :data:`POSTURE_WEIGHT`), and each contact's force regularisation
  (TSID's, weight :data:`FORCE_REGULARIZATION_WEIGHT`).

**Gains, chosen comparable.** wbc's linear momentum task Ḣ*_L = m ẍ_d − K_p^L m (ẋ − ẋ_d) −
K_i^L m (x − x_d) is a CoM acceleration ẍ* = ẍ_d − K_i^L (x − x_d) − K_p^L (ẋ − ẋ_d): TSID's CoM
task gets K_p = diag(K_i^L) [1/s²] and K_d = diag(K_p^L) [1/s]. wbc's posture gains of the
M̄-weighted laws act per unit inertia, i.e. as joint accelerations q̈* = −K̂_p e − K̂_d ė: the
posture task gets K_p = diag(K̂_p) and K_d = diag(K̂_d) (the controller's, with ζ = 1 for the
``default`` law).

**What differs, honestly.** TSID solves one QP over accelerations and forces, the CoM and
posture tasks traded by weights, no angular-momentum task, the posture to the constant
q_desired. wbc solves a QP over the contact wrenches only (the momentum task Ḣ(f) = Ḣ* hard,
angular part with its integral), its torques minimise ‖τ‖², the posture acts in the contacts'
null space, and its ``default`` law's postural reference follows the CoM reference. So the
torques differ (reported as their relative difference) while both keep the feet's wrenches
admissible and accelerate the CoM alike, which :func:`compare_with_tsid` checks on the
wrenches the torques induce.

**The timed tick.** TSID: ``computeProblemData`` (which runs Pinocchio's computeAllTerms and
the tasks), ``solve`` and ``getActuatorForces``; its CoM reference is set before, untimed
(sampling wbc's Python :class:`~wbc.references.Sinusoid` and setting it costs ≈ 20–25 µs,
which is not TSID's work). wbc: ``compute(t, q, v)``, which includes sampling that same
reference, so the ratio leans, by that much, in TSID's favour. Both are timed with the same
clock around one Python call each, interleaved in blocks of states (as
:func:`wbc.experiments.benchmark.run_benchmark` does) so that the ratio compares work done at
the same machine speed.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from importlib import metadata
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers.momentum_balance_controller import (
    MomentumBalanceController,
    momentum_balance,
)
from ..exceptions import InvalidParameter
from ..model.robot import Robot
from ..references.com_trajectories import ComReference

COM_WEIGHT = 1.0
"""Weight of TSID's CoM task [-] (the reference of the weights)."""
POSTURE_WEIGHT = 1e-3
"""Weight of TSID's posture task [-]: small, so that the posture yields to the CoM (wbc: null
space), as in TSID's own humanoid examples."""
FORCE_REGULARIZATION_WEIGHT = 1e-5
"""Weight of each Contact6d's force regularisation [-] (TSID's examples)."""
NO_MAX_NORMAL_FORCE = 1e9
"""f_max given to TSID when wbc's constraint has none [N] (TSID needs a finite bound)."""
WARMUP = 20
"""States ticked by both before the timing (wbc warms its QP on as many)."""
CHECKED_STATES = 10
"""Recorded states, evenly spaced, on which the torques are compared and their wrenches checked."""
Record = tuple[float, np.ndarray, np.ndarray]
"""A recorded state (t [s], q (nq,), ν (nv,))."""

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_KEYS = (
    "tsid_tick_median_us",
    "tsid_wbc_tick_median_us",
    "tsid_over_wbc",
    "tsid_torque_relative_difference",
    "tsid_com_acceleration_difference",
    "tsid_cone_violation",
    "tsid_wbc_cone_violation",
)


def _version(tsid: Any) -> str:
    """TSID's version: its bindings have no ``__version__``, its distribution has one."""
    try:
        return str(getattr(tsid, "__version__", None) or metadata.version("tsid"))
    except metadata.PackageNotFoundError:
        return "(version unknown)"


def skipped(reason: str) -> dict[str, Any]:
    """The comparison's result when it cannot run: ``tsid`` says why, every number is NaN."""
    return {"tsid": f"skipped: {reason}", **dict.fromkeys(_KEYS, math.nan)}


class TsidBalance:
    """TSID's formulation of a :class:`MomentumBalanceController`'s job (module docstring).

    Args:
        tsid: The imported ``tsid`` module.
        controller: The wbc controller whose robot, feet, contact constraints, gains, CoM
            reference and q_desired are mirrored.

    Attributes:
        last_status: The HQP status of the last :meth:`tick` (0: optimal).
        not_optimal: How many ticks' HQP status was not optimal.
    """

    def __init__(self, tsid: Any, controller: MomentumBalanceController) -> None:
        robot = controller.robot
        self._tsid = tsid
        self.robot = robot
        self.com_reference = controller.com_reference
        self.wrapper = tsid.RobotWrapper(robot.model, tsid.FLOATING_BASE_SYSTEM, False)
        self.formulation = tsid.InverseDynamicsFormulationAccForce("tsid", self.wrapper, False)
        q_d = controller.q_desired
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, q_d)
        self.contacts = []
        for constraint in controller.wrench_constraints:
            surface = constraint.contact
            m = constraint.cop_margin
            points = surface.corners()
            points[:, 0] = np.clip(points[:, 0], surface.x_range[0] + m, surface.x_range[1] - m)
            points[:, 1] = np.clip(points[:, 1], surface.y_range[0] + m, surface.y_range[1] - m)
            f_max = constraint.max_normal_force
            contact = tsid.Contact6d(
                surface.name,
                self.wrapper,
                surface.frame,
                np.ascontiguousarray(points.T),
                np.array([0.0, 0.0, 1.0]),
                surface.friction * math.cos(math.pi / constraint.facets),
                constraint.min_normal_force,
                NO_MAX_NORMAL_FORCE if f_max is None else f_max,
            )
            contact.setKp(np.zeros(6))
            contact.setKd(np.zeros(6))
            contact.setReference(data.oMf[surface.frame_id])
            self.formulation.addRigidContact(contact, FORCE_REGULARIZATION_WEIGHT, 1.0, 0)
            self.contacts.append(contact)
        gains = controller.momentum_gains
        self.com_task = tsid.TaskComEquality("com", self.wrapper)
        self.com_task.setKp(np.diag(gains.ki_linear).copy())
        self.com_task.setKd(np.diag(gains.kp_linear).copy())
        self.formulation.addMotionTask(self.com_task, COM_WEIGHT, 1, 0.0)
        na = robot.nv - 6
        self.posture_task = tsid.TaskJointPosture("posture", self.wrapper)
        self.posture_task.setKp(np.diag(controller.posture_task.kp).copy())
        self.posture_task.setKd(np.diag(controller.posture_task.kd).copy())
        posture = tsid.TrajectorySample(na)
        posture.value(q_d[7:].copy())
        posture.derivative(np.zeros(na))
        posture.second_derivative(np.zeros(na))
        self.posture_task.setReference(posture)
        self.formulation.addMotionTask(self.posture_task, POSTURE_WEIGHT, 1, 0.0)
        self._com_sample = tsid.TrajectorySample(3)
        self.solver = tsid.SolverHQuadProgFast("hqp")
        self.solver.resize(self.formulation.nVar, self.formulation.nEq, self.formulation.nIn)
        self.last_status = -1
        self.not_optimal = 0
        self._last: Any = None

    def tick(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """TSID's actuator torques at (t, q, ν), shape (nv − 6,) [N·m].

        The CoM reference at t (:meth:`set_com_reference`), then :meth:`torques`.
        """
        self.set_com_reference(t)
        return self.torques(t, q, v)

    def set_com_reference(self, t: float) -> None:
        """Give the CoM task wbc's reference (x_d, ẋ_d, ẍ_d) at time t [s] (world frame)."""
        x, dx, ddx = self.com_reference.sample(t)
        sample = self._com_sample
        sample.value(x)
        sample.derivative(dx)
        sample.second_derivative(ddx)
        self.com_task.setReference(sample)

    def torques(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques τ at (t, q, ν), shape (nv − 6,) [N·m]: TSID's timed tick.

        ``computeProblemData``, ``solve`` and ``getActuatorForces`` (the CoM reference set).
        """
        problem = self.formulation.computeProblemData(t, q, v)
        solution = self.solver.solve(problem)
        self.last_status = solution.status
        self.not_optimal += solution.status != 0
        self._last = solution
        return np.asarray(self.formulation.getActuatorForces(solution))

    def wrenches(self) -> np.ndarray:
        """The last tick's contact wrenches in TSID's QP, LOCAL sole frames, shape (6 n_c,).

        Each is the force generator matrix (corner forces to the wrench at the sole frame
        origin) applied to the contact's four corner forces.
        """
        out = []
        for contact in self.contacts:
            corners = self.formulation.getContactForce(contact.name, self._last)
            out.append(np.asarray(contact.getForceGeneratorMatrix) @ np.asarray(corners))
        return np.concatenate(out)


def induced_contact_wrenches(
    robot: Robot, feet: Sequence[str], q: np.ndarray, v: np.ndarray, tau: np.ndarray
) -> np.ndarray:
    """The wrenches rigid feet exert when the actuators apply τ at (q, ν).

    Independent of both controllers: the contact dynamics M ν̇ + h = Sᵀ τ + Jᵀ f with the
    feet's accelerations J ν̇ + J̇ ν = 0 give (J M⁻¹ Jᵀ) f = J M⁻¹ (h − Sᵀ τ) − J̇ ν.

    Args:
        robot: The robot.
        feet: The contacts, shape of the result (6 len(feet),).
        q: Configuration, shape (nq,).
        v: Velocity ν, shape (nv,).
        tau: Actuator torques, shape (na,) [N·m].

    Returns:
        [f; τ] of each foot at its frame origin, LOCAL_WORLD_ALIGNED, shape (6 n_c,) [N, N·m].
    """
    model = robot.model
    data = model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.nle(model, data, q, v)
    pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac, drift = [], []
    for name in feet:
        fid = robot.contact(name).frame_id
        jac.append(pin.getFrameJacobian(model, data, fid, _LWA))
        drift.append(pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector)
    J, gamma = np.vstack(jac), np.concatenate(drift)
    generalized = np.zeros(robot.nv)
    generalized[robot.actuated_v] = tau
    minv_jt = np.linalg.solve(mass, J.T)
    minv_rest = np.linalg.solve(mass, bias - generalized)
    return np.asarray(np.linalg.solve(J @ minv_jt, J @ minv_rest - gamma))


def cone_violation(
    controller: MomentumBalanceController, q: np.ndarray, wrenches: np.ndarray
) -> float:
    """Largest row of G w − h of wbc's contact-wrench constraints [N or N·m per row].

    ≤ 0: every wrench is admissible (friction pyramid, f_min, CoP, torsion, corner torsion).

    Args:
        controller: Holds the constraints (``wrench_constraints``), one per foot.
        q: Configuration, shape (nq,) (the soles' orientations).
        wrenches: LOCAL_WORLD_ALIGNED wrenches at the sole frames, shape (6 n_c,).
    """
    model = controller.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    worst = -math.inf
    for k, constraint in enumerate(controller.wrench_constraints):
        rotation = data.oMf[constraint.contact.frame_id].rotation
        residual = constraint.world_matrix(rotation) @ wrenches[6 * k : 6 * k + 6]
        worst = max(worst, float(np.max(residual - constraint.upper)))
    return worst


def compare_with_tsid(
    robot: Robot,
    feet: Sequence[str],
    states: Sequence[Record],
    com_reference: ComReference,
    block: int = 25,
) -> dict[str, Any]:
    """Time TSID's tick against wbc's on the same recorded states; compare their torques.

    The wbc controller is ``momentum_balance(robot, feet, com_reference=com_reference,
    welded=False)`` (the benchmark's, compiled tick when the kernels are installed); TSID's
    formulation mirrors it (module docstring). Both tick :data:`WARMUP` states first, then
    every state, interleaved in blocks of ``block`` states.

    Args:
        robot: The robot.
        feet: The contacts in use (one or two soles).
        states: (t [s], q (nq,), ν (nv,)) along the benchmark's closed loop.
        com_reference: The CoM reference of that loop (offsets from the standing CoM).
        block: States per block of the interleaved timing.

    Returns:
        ``tsid``: ``"tsid VERSION (...)"`` or ``"skipped: ..."`` with the reason (not
        importable, or the formulation could not be built or failed on the first states: the
        exception's type and message).
        ``tsid_tick_median_us`` and ``tsid_wbc_tick_median_us``: the medians of both ticks
        [µs]; ``tsid_over_wbc``: their ratio. ``tsid_torque_relative_difference``: median of
        ‖τ_TSID − τ_wbc‖ / ‖τ_wbc‖ over :data:`CHECKED_STATES` states. On the same states,
        from the wrenches each controller's torques induce (:func:`induced_contact_wrenches`):
        ``tsid_com_acceleration_difference``, the median of ‖ẍ_com^TSID − ẍ_com^wbc‖ / g
        (= ‖Σf^TSID − Σf^wbc‖ / (m g): both track the same CoM reference with the same
        gains, so this is small where the torques do the same job); ``tsid_cone_violation``
        and ``tsid_wbc_cone_violation``, their largest :func:`cone_violation`. All NaN when
        skipped.

    Raises:
        InvalidParameter: No recorded state, or ``block`` < 1.
    """
    if not states:
        raise InvalidParameter("states", states, "needs at least one recorded state")
    if not (isinstance(block, int) and block >= 1):
        raise InvalidParameter("block", block, "must be an integer >= 1")
    try:
        import tsid
    except Exception as err:  # missing, or an ABI mismatch (the PyPI wheel with pin 4.1.0)
        return skipped(f"tsid not importable ({type(err).__name__}: {err})")
    controller = momentum_balance(robot, feet, com_reference=com_reference, welded=False)
    try:
        peer = TsidBalance(tsid, controller)
        for t, q, v in states[:WARMUP]:
            peer.tick(t, q, v)
    except Exception as err:  # TSID's bindings raise plain RuntimeError / ArgumentError
        return skipped(
            f"the TSID formulation could not be built or solved ({type(err).__name__}: {err})"
        )
    for t, q, v in states[:WARMUP]:
        controller.compute(t, q, v)

    picks = set(np.linspace(0, len(states) - 1, min(CHECKED_STATES, len(states))).astype(int))
    torques: dict[int, list[np.ndarray]] = {int(i): [] for i in picks}
    wbc_times: list[float] = []
    tsid_times: list[float] = []
    peer.not_optimal = 0
    for first in range(0, len(states), block):
        indices = range(first, min(first + block, len(states)))
        for tsid_turn, samples in ((False, wbc_times), (True, tsid_times)):
            for i in indices:
                t, q, v = states[i]
                if tsid_turn:  # untimed: wbc's Python reference, not TSID's work (≈ 20 µs)
                    peer.set_com_reference(t)
                begin = time.perf_counter()
                tau = peer.torques(t, q, v) if tsid_turn else controller.compute(t, q, v)
                samples.append(time.perf_counter() - begin)
                if i in torques:
                    torques[i].append(tau.copy())

    differences: list[float] = []
    com_differences: list[float] = []
    weight = pin.computeTotalMass(robot.model) * float(np.linalg.norm(robot.model.gravity.linear))
    violations: list[float] = []
    wbc_violations: list[float] = []
    for i, (tau_wbc, tau_tsid) in torques.items():
        _, q, v = states[i]
        differences.append(float(np.linalg.norm(tau_tsid - tau_wbc) / np.linalg.norm(tau_wbc)))
        forces = []
        for tau, out in ((tau_tsid, violations), (tau_wbc, wbc_violations)):
            wrenches = induced_contact_wrenches(robot, feet, q, v, tau)
            out.append(cone_violation(controller, q, wrenches))
            forces.append(wrenches.reshape(-1, 6)[:, :3].sum(axis=0))
        # m ẍ_com = Σ f + m g: the net forces' difference is m times the CoM accelerations'
        com_differences.append(float(np.linalg.norm(forces[0] - forces[1])) / weight)
    tsid_us = float(np.median(tsid_times)) * 1e6
    wbc_us = float(np.median(wbc_times)) * 1e6
    status = f"tsid {_version(tsid)} (SolverHQuadProgFast) against wbc's {controller.backend}"
    if peer.not_optimal:
        status += f"; {peer.not_optimal} of {len(tsid_times)} TSID solves not optimal"
    return {
        "tsid": status,
        "tsid_tick_median_us": tsid_us,
        "tsid_wbc_tick_median_us": wbc_us,
        "tsid_over_wbc": tsid_us / wbc_us,
        "tsid_torque_relative_difference": float(np.median(differences)),
        "tsid_com_acceleration_difference": float(np.median(com_differences)),
        "tsid_cone_violation": max(violations),
        "tsid_wbc_cone_violation": max(wbc_violations),
    }
