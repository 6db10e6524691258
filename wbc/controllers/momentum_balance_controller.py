"""Momentum-based balancing (Nava, Romano, Nori, Pucci, IROS 2016), as a two-layer stack.

Layer 1, the centroidal momentum task, asks the contact wrenches f for Ḣ* (see
:class:`wbc.tasks.MomentumTask`); layer 2, the postural task τ₀, acts in the null space of
the contact constraints. With Λ = J M⁻¹ B and its null-space projector N_Λ,

    τ(f) = Λ⁺ (J M⁻¹ (h − Jᵀ f) − J̇ν) + N_Λ τ₀(f) = Φ f + t₀,

and f comes from the contact-wrench QP (:class:`wbc.qp.ContactWrenchQP`), which minimises
‖τ(f)‖² subject to the momentum task and the contact constraints.

Laws:

* ``classical``: no angular-momentum integral (K_i^ω = 0), classical posture.
* ``lemma2``: the paper's Lemma 2 literally: angular integral J_G^ω(q_j^d)(q_j − q_j^d) and
  postural gains K̂ N_Λ M̄_j, with a constant postural reference q_j^d.
* ``default``: Lemma 2 with references consistent with the CoM reference. The postural
  reference follows the CoM: q^d(t) is the configuration nearest the nominal q^d(0) that
  keeps the feet at their nominal placements and puts the CoM at x_com^d(t), tracked by
  Gauss–Newton steps on the configuration manifold warm-started from the previous tick
  (:class:`wbc.tasks.posture_reference.ComConsistentPosture`). It is not a linear map
  q_j^d(0) + P (x_com^d(t) − x_com^d(0)): only to first order is it the smallest motion (the
  Euclidean norm on the tangent space, base included) that moves the CoM by
  x_com^d(t) − x_com^d(0) with the feet fixed. The angular integral is
  measured from it, J_G^ω (q_j − q_j^d(t)), and the desired angular momentum is the one the
  reference motion carries, L_d = J_G^ω q̇_j^d. The postural damping is K̂_d = 2 ζ √K̂_p
  (ζ = 1): with the M̄_j-weighted posture it acts per unit inertia, so it damps every joint
  alike. At rest (constant CoM reference) the structure is ``lemma2``'s and keeps its
  guarantee; under CoM motion the posture, the CoM task and the angular integral agree on
  one equilibrium, which the literal ``lemma2`` loses.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from .. import kernels
from ..constraints.contact_wrench import ContactWrenchConstraint
from ..constraints.joint_limits import (
    DEFAULT_ACCELERATION_LIMIT,
    AccelerationBounds,
    JointLimits,
)
from ..exceptions import (
    ChoiceError,
    ConfigError,
    InfeasibleQP,
    InvalidParameter,
    require_number,
    require_positive,
)
from ..model.centroidal import CentroidalState, solve_spd
from ..model.inverse_kinematics import LIMIT_SCALE_FLOOR, LIMIT_SCALE_SNAP
from ..model.robot import QUATERNION_TOLERANCE, Robot
from ..model.workspace import PinocchioWorkspace
from ..qp.active_set import PIVOT_RATIO_MIN
from ..qp.contact_wrench_qp import FAILED, OK, ContactWrenchQP, JointRows, WrenchSolution
from ..qp.problem import INFINITY, Problem, Solution
from ..references.com_trajectories import ComReference, Constant
from ..tasks.momentum_task import MomentumTask
from ..tasks.posture_reference import (
    GN_CONVERGED,
    GN_DAMPING,
    LIMIT_MARGIN,
    ComConsistentPosture,
)
from ..tasks.posture_task import PostureTask
from .gains import BalanceGains, MomentumGains, resolve_gains, with_stiffness_floor
from .runtime_stack import PINV_DAMPING, RuntimeChanges, RuntimeStack, TorqueMapBuffers

LAWS = ("default", "classical", "lemma2")


@dataclass
class ControllerStatus:
    """What the controller did at its last tick.

    Attributes:
        qp_status: ``"OK"`` (hard QP solved), ``"SOFT"`` (momentum tracked in least
            squares) or ``"FAILED"`` (the QP raised :class:`~wbc.exceptions.InfeasibleQP`,
            or the torques were not finite: the last safe torques were returned).
        momentum_rate_desired: Ḣ*, world axes at the CoM, shape (6,) [N, N·m].
        momentum_rate_achieved: Ḣ(f) = X f + (m g, 0) of the chosen wrenches, shape (6,).
        wrenches: Contact wrenches f, LOCAL_WORLD_ALIGNED, shape (6 n_c,).
        solve_time: Time spent in the QP solver [s].
        tick_time: Time of the whole :meth:`compute` call [s].
        stage_times: Time of each stage [s]: dynamics (state update), assembly (tasks and
            the affine torque map), QP (build and solve), torque map (τ = Φ f + t₀, checks;
            with the compiled tick, also the Python around the call: the CoM reference and
            this status).
        iterations: QP solver iterations of the tick (hard plus soft solve), each solve
            capped (``qp_max_iter``).
        com: x_com of the state the tick saw, world frame, shape (3,) [m].
        com_error: x_com − x_com^d, world frame, shape (3,) [m].
        joint_error: q_a − q_a^d, shape (na,) [rad].
        momentum_error: H̃ = H − H_d, shape (6,).
        active_contacts: The contacts in the QP at this tick (ramping ones included).
    """

    qp_status: str = OK
    momentum_rate_desired: np.ndarray = field(default_factory=lambda: np.zeros(6))
    momentum_rate_achieved: np.ndarray = field(default_factory=lambda: np.zeros(6))
    wrenches: np.ndarray = field(default_factory=lambda: np.zeros(0))
    solve_time: float = 0.0
    tick_time: float = 0.0
    stage_times: tuple[float, float, float, float] = (0.0, 0.0, 0.0, 0.0)
    iterations: int = 0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    com_error: np.ndarray = field(default_factory=lambda: np.zeros(3))
    joint_error: np.ndarray = field(default_factory=lambda: np.zeros(0))
    momentum_error: np.ndarray = field(default_factory=lambda: np.zeros(6))
    active_contacts: tuple[str, ...] = ()


def _give_reference(kernel: Any, reference: ComReference) -> bool:
    """Give ``reference`` to the compiled tick's sampler; False: it is sampled in Python.

    The kernel samples the standard references (:meth:`ComReference._compiled`) anchored at
    an origin; it is told "none" for any other.
    """
    compiled = reference._compiled() if reference.origin is not None else None
    if compiled is None:
        kernel.set_com_reference("none", np.zeros(3), np.zeros(0))
        return False
    kind, parameters = compiled
    kernel.set_com_reference(kind, reference._origin_array, np.array(parameters, float))
    return True


class MomentumBalanceController(PinocchioWorkspace, RuntimeChanges):
    """Momentum-based balancing controller; ``compute(t, q, v) -> τ`` over actuated joints.

    Args:
        robot: The robot (floating base).
        contacts: Names of the contacts in use (one or two feet).
        law: ``"default"``, ``"classical"`` or ``"lemma2"`` (module docstring).
        gains: Gains: a :class:`BalanceGains`, a preset name, a TOML path, or None for the
            robot's declared default preset.
        com_reference: CoM reference, offsets from the desired posture's CoM (world frame).
        q_desired: Desired posture q^d, shape (nq,); default the robot's standing
            configuration on these contacts.
        facets: Friction pyramid faces.
        min_normal_force: f_min [N].
        cop_margin: CoP margin inside the soles [m].
        torque_limits: Add the URDF actuated torque limits to the QP.
        joint_limits: Keep the actuated joints within their URDF position and velocity
            limits in discrete time: rows a_lo ≤ q̈_a ≤ a_hi in the QP, with q̈_a the
            actuated joints' accelerations M⁻¹ (B τ + Jᵀ f − h) and the bounds of
            :class:`wbc.constraints.JointLimits` for the state of the tick, and a torque
            correction N_Λ δ in the contacts' null space that the QP may add to τ where the
            rows need it (:mod:`wbc.qp.contact_wrench_qp`; δ = 0 where they are inactive).
            Python tick only: ``backend="auto"`` then runs in Python, ``"kernel"`` raises
            ConfigError. Where the limits cannot all be kept the hard QP is infeasible and
            the soft fallback keeps these rows hard too (they are inequalities): the tick is
            then ``SOFT`` (momentum tracking given up) or ``FAILED`` (last torques held).
        joint_acceleration_limit: a_max, the acceleration the joints may use to brake before
            their limits (and the bound |q̈_a| ≤ a_max of every tick with ``joint_limits``),
            scalar or shape (na,) [rad/s²]; default
            :data:`wbc.constraints.joint_limits.DEFAULT_ACCELERATION_LIMIT` (its docstring
            says how it was chosen).
        joint_limit_margin: The joint-limit rows keep this far inside each end of every
            URDF range [rad] (:meth:`wbc.constraints.JointLimits.from_robot`): the rows
            count on an acceleration held over the period, the robot holds its torque. On
            iCub (1 ms) a joint driven onto its limit passed the exact bound by 1.7e-7 rad;
            the default 1e-3 rad (0.06°) is far above that.
        control_period: dt, the period over which the torques (and the accelerations the
            joint-limit rows count on) are held [s]: the simulator's ``dt``.
        welded: The feet are welded to the ground (bilateral contacts, as in the rigid
            simulator): no friction, unilaterality or CoP rows in the QP.
        posture_damping_ratio: ζ of the postural damping K̂_d = 2 ζ √K̂_p, replacing the
            preset's K_d (meaningful with the M̄_j-weighted posture of ``lemma2`` and
            ``default``, where the damping acts per unit inertia). None: the preset's K_d for
            ``classical`` and ``lemma2``, ζ = 1 for ``default``.
        qp_max_iter: Iteration cap of each contact-wrench QP solve (hard, then soft), so a
            tick runs at most 2 qp_max_iter solver iterations (:class:`wbc.qp.ProxQPSolver`).
            The compiled tick's hard solve gets the same outer-loop cap; its inner loop keeps
            proxsuite's default (1500 per outer iteration).
        qp_time_limit: Wall-clock cap of each QP solve [s] (None: none, the default, so runs
            are reproducible; the iteration cap bounds the cost). Applies to the Python
            solves (with the compiled tick: the soft fallback).
        posture_stiffness_floor: k_min [N·m/rad]: every joint's postural stiffness at q^d is
            at least k_min (:func:`wbc.controllers.gains.with_stiffness_floor`; M̄-weighted
            laws only). 0, the default: the preset's gains.
        reference_limits: Keep the ``default`` law's postural reference q^d off the URDF
            joint limits: its Gauss–Newton correction is weighted away from the joints
            within :data:`wbc.tasks.posture_reference.LIMIT_MARGIN` (+ ``LIMIT_ZONE``) of a
            limit (both ticks). Off by default (``LIMIT_MARGIN``'s docstring says why).
    """

    def __init__(
        self,
        robot: Robot,
        contacts: Sequence[str] = ("l_sole", "r_sole"),
        law: str = "default",
        gains: BalanceGains | str | Path | None = None,
        com_reference: ComReference | None = None,
        q_desired: np.ndarray | None = None,
        *,
        facets: int = 4,
        min_normal_force: float = 10.0,
        cop_margin: float = 0.005,
        torque_limits: bool = False,
        joint_limits: bool = False,
        joint_acceleration_limit: float | np.ndarray = DEFAULT_ACCELERATION_LIMIT,
        joint_limit_margin: float = 1e-3,
        control_period: float = 1e-3,
        posture_damping_ratio: float | None = None,
        welded: bool = False,
        backend: str = "auto",
        qp_max_iter: int = 300,
        qp_time_limit: float | None = None,
        posture_stiffness_floor: float = 0.0,
        reference_limits: bool = False,
    ) -> None:
        if law not in LAWS:
            raise ChoiceError("law", law, LAWS)
        if not robot.floating_base:
            raise ConfigError("momentum balancing needs a floating-base robot", robot.name)
        contacts = tuple(contacts)
        surfaces = robot.contact_list(contacts)
        if len(set(contacts)) != len(contacts) or len(contacts) not in (1, 2):
            raise InvalidParameter("contacts", contacts, "give one or two distinct contacts")
        self.robot = robot
        self.contacts = contacts
        self.law = law
        self.gains = resolve_gains(robot, gains, contacts)
        if q_desired is None:
            q_desired = robot.standing_configuration(contacts)
        q_desired, _ = robot.check_state(q_desired)
        # a copy: the default is the robot's own standing configuration (robot.q0, or a
        # one-foot one), and the caller's array stays theirs
        q_desired = np.array(q_desired, dtype=float)
        self.q_desired = q_desired
        momentum = self.gains.momentum
        ki = momentum.ki
        if law == "classical":
            ki[3:, 3:] = 0.0
            momentum = MomentumGains(
                momentum.kp_linear, momentum.ki_linear, momentum.kp_angular, np.zeros((3, 3))
            )
        self.momentum_gains = momentum
        self.state = CentroidalState(robot, contacts)
        if posture_stiffness_floor != 0 and law == "classical":
            raise InvalidParameter(
                "posture_stiffness_floor",
                posture_stiffness_floor,
                "only for the M̄-weighted posture (lemma2, default)",
            )
        if posture_stiffness_floor != 0:
            self.state.update(q_desired, np.zeros(robot.nv))
            m_bar = np.diag(self.state.block_diagonal()[0])[robot.actuated_v - robot.n_base]
            self.gains = with_stiffness_floor(self.gains, m_bar, posture_stiffness_floor)
        self.momentum_task = MomentumTask(
            robot,
            momentum.kp,
            ki,
            "none" if law == "classical" else "lemma2",
            q_desired,
            contacts,
        )
        if posture_damping_ratio is None and law == "default":
            posture_damping_ratio = 1.0
        posture_kd = self.gains.posture_kd
        if posture_damping_ratio is not None:
            if law == "classical":
                raise InvalidParameter(
                    "posture_damping_ratio",
                    posture_damping_ratio,
                    "only for the M̄-weighted posture (lemma2, default): the classical "
                    "posture's damping must respect the joints' inertia spread",
                )
            if not (np.isfinite(posture_damping_ratio) and posture_damping_ratio > 0):
                raise InvalidParameter(
                    "posture_damping_ratio", posture_damping_ratio, "must be finite and > 0"
                )
            posture_kd = np.diag(
                2.0 * posture_damping_ratio * np.sqrt(np.diag(self.gains.posture_kp))
            )
        self.posture_task = PostureTask(
            self.gains.posture_kp,
            posture_kd,
            "classical" if law == "classical" else "lemma2",
        )
        wrench_constraints = [
            # corner_torsion: only wrenches that four corner forces can produce (a foot
            # unloading with its CoP near an edge slid otherwise)
            ContactWrenchConstraint(
                s,
                facets=facets,
                min_normal_force=min_normal_force,
                cop_margin=cop_margin,
                corner_torsion=True,
            )
            for s in surfaces
        ]
        self.welded = welded
        self.wrench_constraints = wrench_constraints
        self.control_period = require_positive("control_period", control_period)
        #: The joint limits the QP keeps (None without ``joint_limits``).
        self.joint_limits: JointLimits | None = (
            JointLimits.from_robot(robot, joint_acceleration_limit, joint_limit_margin)
            if joint_limits
            else None
        )
        #: The joint-acceleration bounds of the last tick (None without ``joint_limits``).
        self.last_joint_bounds: AccelerationBounds | None = None
        self.qp = ContactWrenchQP(
            [] if welded else wrench_constraints,
            robot.na,
            n_contacts=len(surfaces),
            n_consistency=self._n_passive(robot, surfaces),
            torque_limits=robot.torque_limits if torque_limits else None,
            n_joint_rows=robot.na if joint_limits else 0,
            max_iter=qp_max_iter,
            time_limit=qp_time_limit,
        )
        data = robot.model.createData()
        self.com_desired0 = pin.centerOfMass(robot.model, data, q_desired).copy()
        reference = com_reference if com_reference is not None else Constant()
        self.com_reference = reference.with_origin(self.com_desired0)
        nb = robot.n_base
        self._act = robot.actuated_v
        self._act_j = robot.actuated_v - nb
        self._act_grid = np.ix_(self._act_j, self._act_j)
        self.qa_desired0 = q_desired[robot.actuated_q]
        self._joint_q = self.momentum_task._joint_q
        if not isinstance(reference_limits, bool):
            raise InvalidParameter("reference_limits", reference_limits, "must be True or False")
        if reference_limits and law != "default":
            raise InvalidParameter(
                "reference_limits", reference_limits, "only the default law has a reference"
            )
        self._posture_reference = (
            ComConsistentPosture(
                robot,
                q_desired,
                contacts,
                limit_margin=LIMIT_MARGIN if reference_limits else 0.0,
            )
            if law == "default"
            else None
        )
        self._qa_d = self.qa_desired0.copy()
        self._dqa_d = np.zeros(robot.na)
        self._ddqa_d: np.ndarray | None = None
        self._ref_data = robot.model.createData()
        self._last_tau = np.zeros(robot.na)
        self._kernel_ticks = 0
        # Per-tick buffers (the tick allocates as little as it can).
        na, nc6, nv = robot.na, 6 * len(contacts), robot.nv
        self._nc6 = nc6
        self._act_q = robot.actuated_q
        self._act_v = robot.actuated_v
        self._all_actuated = bool(np.array_equal(self._act_j, np.arange(nv - nb)))
        self._act_cols = slice(nb, nv) if self._all_actuated else self._act
        self._buffers = TorqueMapBuffers(na, nc6, nv, self.qp.n_consistency)
        self._ref_rates = np.zeros((nv, 2))
        self._eye_a = np.eye(na)
        self._pending_status: tuple[Any, ...] | None = None
        self.status = ControllerStatus(
            wrenches=np.zeros(6 * len(contacts)),
            joint_error=np.zeros(robot.na),
            active_contacts=contacts,
        )
        self._t_last: float | None = None
        # tasks, posture changes and contact transitions (wbc.controllers.runtime_stack)
        self._runtime: RuntimeStack | None = None
        self._kernel_args = (backend, ki, posture_kd, wrench_constraints)
        #: (kernel, CoM reference, sampled by the kernel): the reference last given to it
        self._sampled: tuple[Any, ComReference | None, bool] = (None, None, False)
        self._kernel = self._make_kernel(*self._kernel_args)
        self.backend = "python" if self._kernel is None else "kernel"

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/copy support: the compiled kernel and Pinocchio's workspaces are rebuilt.

        They are not copied: see __setstate__ and :mod:`wbc.model.workspace`.
        """
        if self._runtime is not None:
            self._runtime.leave_kernel()  # the Python reference and tasks are made current
        state = super().__getstate__()
        state["_kernel"] = None
        state["_sampled"] = (None, None, False)
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Rebuild the compiled kernel from the configuration.

        A copy keeps the configuration, not the compiled tick's warm state: like a new
        controller, its first tick starts the QP cold and the ``default`` law's postural
        reference from the nominal posture. Where the kernels are not installed, ``"auto"``
        falls back to the Python tick.
        """
        super().__setstate__(state)
        if state["backend"] == "kernel":
            self._kernel = self._make_kernel(*self._kernel_args)
            self._kernel_ticks = 0
            self.backend = "python" if self._kernel is None else "kernel"

    def _kernel_module(self, backend: str) -> Any:
        """The compiled kernels' module for this configuration, or None (see ``backend``)."""
        robot = self.robot
        supported = not robot.elastic_joints and self._all_actuated and robot.nq == robot.na + 7
        why_not = "robots with elastic or unactuated joints (the Python tick handles them)"
        if supported and self.joint_limits is not None:
            supported = False
            why_not = (
                "joint_limits=True (the compiled tick has no joint-limit rows): use "
                "backend='auto' or 'python'"
            )
        return kernels.resolve(backend, supported, "MomentumBalanceController", why_not)

    def _make_kernel(
        self,
        backend: str,
        ki: np.ndarray,
        posture_kd: np.ndarray,
        constraints: Sequence[ContactWrenchConstraint],
    ) -> Any:
        """The compiled tick for this configuration, or None (see ``backend``)."""
        module = self._kernel_module(backend)
        if module is None:
            return None
        kernel, self._kernel_out, self._kv = self._build_kernel(
            module, self.contacts, constraints, self.momentum_task.angular_map
        )
        return kernel

    def _build_kernel(
        self,
        module: Any,
        contacts: tuple[str, ...],
        constraints: Sequence[ContactWrenchConstraint],
        angular_map: np.ndarray,
    ) -> tuple[Any, np.ndarray, dict[str, slice | int]]:
        """A compiled tick on ``contacts``: (kernel, its output buffer, the buffer's fields).

        ``constraints``: one per contact (unused when welded); ``angular_map``: J_G^ω of
        the angular integral, shape (3, na).
        """
        robot = self.robot
        _, ki, posture_kd, _ = self._kernel_args
        frame_ids = np.array([robot.contact(c).frame_id for c in contacts], np.int32)
        kernel = module.MomentumBalanceKernel(
            robot.model, frame_ids, module.Law.names[self.law], self.welded
        )
        ref = self._posture_reference
        alpha = 1.0 if ref is None else ref.solver.posture_gain
        kernel.set_numerics(PINV_DAMPING, INFINITY, GN_DAMPING, GN_CONVERGED, alpha)
        kernel.set_quaternion_tolerance(QUATERNION_TOLERANCE)  # BAD_STATE beyond it
        if ref is not None:  # the reference's joint-limit weighting (GaussNewtonIK)
            q_index, v_index, lower, upper = ref.solver.limits
            kernel.set_reference_limits(
                q_index.astype(np.int32),
                v_index.astype(np.int32),
                lower,
                upper,
                ref.solver.limit_margin,
                ref.solver.limit_zone,
                LIMIT_SCALE_FLOOR,
                ref.solver.limit_rate,
                LIMIT_SCALE_SNAP,
            )
        self._codes = module.Code  # the compiled tick's result codes (defined in its C++)
        kernel.set_momentum_gains(np.asarray(self.momentum_task.kp, float), np.asarray(ki, float))
        kernel.set_posture_gains(self.posture_task.kp, np.asarray(posture_kd, float))
        kernel.set_desired(self.q_desired, np.ascontiguousarray(angular_map))
        qp, solver = self.qp, self.qp.hard
        kernel.set_qp(
            [] if self.welded else [np.array(c.G_local, float) for c in constraints],
            [] if self.welded else [np.array(c.upper, float) for c in constraints],
            np.zeros(0) if qp.torque_limits is None else qp.torque_limits,
            qp.regularization,
            solver.max_iter_outer,  # proxsuite's settings.max_iter (the outer loop)
            solver.max_iter_in,  # and its settings.max_iter_in (each inner loop)
            solver.eps_abs,
            solver.eps_infeasible,
            solver.tolerance,
        )
        kernel.set_active_set(solver.active_set, PIVOT_RATIO_MIN)
        out = np.zeros(kernel.output_size())
        na, n = robot.na, 6 * len(contacts)
        sizes = [("tau", na), ("f", n), ("hdot_star", 6), ("hdot", 6), ("h_error", 6)]
        sizes += [("com", 3), ("com_error", 3), ("joint_error", na), ("qa_d", na), ("dqa_d", na)]
        sizes += [("solve_time", 0), ("iterations", 0), ("residual", 0), ("stages", 4)]
        views: dict[str, slice | int] = {}
        i = 0
        for name, size in sizes:
            views[name] = slice(i, i + size) if size else i
            i += max(size, 1)
        return kernel, out, views

    @staticmethod
    def _n_passive(robot: Robot, surfaces: Sequence[object]) -> int:
        """Rank lost by Λ = J M⁻¹ B to the passive joints (0 without elastic joints)."""
        return min(len(robot.elastic_joints), 6 * len(surfaces))

    def posture_reference(self) -> tuple[np.ndarray, np.ndarray]:
        """(q_a^d, q̇_a^d) of the last tick over the actuated joints, shapes (na,)."""
        if self._kernel is not None and self._kernel_ticks:
            out, kv = self._kernel_out, self._kv
            return out[kv["qa_d"]].copy(), out[kv["dqa_d"]].copy()
        return self._qa_d.copy(), self._dqa_d.copy()

    def posture_reference_state(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """The ``default`` law's full postural reference (q^d, ν^d, ν̇^d) after the last tick.

        Shapes (nq,), (nv,), (nv,) (copies); None for the laws with a constant reference.
        """
        if self._kernel is not None:
            state = self._kernel.posture_reference()
            if state is None:
                return None
            q_d, v_d, a_d = state
            return np.array(q_d), np.array(v_d), np.array(a_d)
        ref = self._posture_reference
        if ref is None:
            return None
        return ref.q.copy(), ref.velocity.copy(), ref.acceleration.copy()

    @property
    def last_problem(self) -> Problem | None:
        """The hard contact-wrench QP of the last tick (None before the first tick).

        An independent copy with either backend: the next tick does not change it.
        """
        if self._kernel is None:
            last = self.qp.last_problem
            # the QP assembles each tick's problem in the same buffers: copy them
            return None if last is None else last.copy()
        if not self._kernel_ticks:
            return None
        return Problem(*(np.array(x) for x in self._kernel.problem()))

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Torques τ for the actuated joints at time t, shape (na,) [N·m].

        Args:
            t: Time [s].
            q: Configuration, shape (nq,).
            v: Velocity ν, shape (nv,) (free-flyer twist in the base's LOCAL frame).

        Raises:
            InvalidParameter: t is not a finite number.
            InvalidState: q or v not numbers, of the wrong size or non-finite, or a base
                quaternion that is not unit (see :meth:`Robot.check_state`).
        """
        t = require_number("t", t)
        self._t_last = t
        if self._runtime is not None:
            return self._runtime.compute(t, q, v)
        if self._kernel is not None:
            return self._compute_kernel(t, q, v)
        start = time.perf_counter()
        q, v = self.robot.check_state(q, v)
        state = self.state
        state.update(q, v)
        t_dynamics = time.perf_counter()
        x_d, hdot_star = self._momentum_rate_desired(state, t)
        phi, t0, consistency = self._torque_map(state, q, v, self._buffers)
        t_assembly = time.perf_counter()
        return self._finish_tick(
            phi,
            t0,
            consistency,
            state,
            hdot_star,
            x_d,
            q,
            (start, t_dynamics, t_assembly),
            self._buffers.null,
        )

    def _momentum_rate_desired(
        self, state: CentroidalState, t: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """(x_com^d, Ḣ*) at t; moves the ``default`` law's postural reference to t."""
        x_d, dx_d, ddx_d = self.com_reference.sample(t)
        ref = self._posture_reference
        if ref is not None:
            q_d = ref.update(t, x_d)
            self._qa_d = q_d[self.robot.actuated_q]
            self._dqa_d = ref.velocity[self._act]
            self._ddqa_d = ref.acceleration[self._act]
            a_g = pin.computeCentroidalMap(self.robot.model, self._ref_data, q_d)
            rates = self._ref_rates
            rates[:, 0] = ref.velocity
            rates[:, 1] = ref.acceleration
            angular_rates = a_g[3:] @ rates  # (L_d, L̇_d) = J_G^ω (q̇^d, q̈^d)
            angular = (angular_rates[:, 0], angular_rates[:, 1])
            hdot_star = self.momentum_task.compute(
                state, x_d, dx_d, ddx_d, q_d[self._joint_q], angular
            )
        else:
            hdot_star = self.momentum_task.compute(state, x_d, dx_d, ddx_d)
        return x_d, hdot_star

    def _finish_tick(
        self,
        phi: np.ndarray,
        t0: np.ndarray,
        consistency: tuple[np.ndarray, np.ndarray] | None,
        state: CentroidalState,
        hdot_star: np.ndarray,
        x_d: np.ndarray,
        q: np.ndarray,
        times: tuple[float, float, float],
        null: np.ndarray,
    ) -> np.ndarray:
        """Solve the QP for f, τ = Φ f + t₀, and the status (FAILED: the last safe τ).

        ``null`` is N_Λ of the torque map, shape (na, na), used with joint limits: τ then
        has the QP's correction N_Λ δ added.
        """
        start, t_dynamics, t_assembly = times
        joint_rows = None
        if self.joint_limits is not None:
            joint_rows = self._joint_rows(state, phi, t0, null)
        try:
            result = self.qp.solve(
                phi,
                t0,
                state.wrench_map,
                hdot_star - state.gravity_wrench,
                state.contact_rotations,
                consistency,
                joint_rows,
            )
        except InfeasibleQP:
            result = None
        previous = self.status
        status = ControllerStatus(
            wrenches=previous.wrenches,
            momentum_rate_achieved=previous.momentum_rate_achieved,
            active_contacts=self.contacts,
        )
        solutions = self.qp.last_solutions
        status.qp_status = FAILED if result is None else result.status
        status.solve_time = sum(s.solve_time for s in solutions)
        status.iterations = sum(s.iterations for s in solutions)
        status.momentum_rate_desired = hdot_star.copy()
        status.com = state.com.copy()
        status.com_error = state.com - x_d
        status.joint_error = q[self.robot.actuated_q] - self._qa_d
        status.momentum_error = self.momentum_task.error.copy()
        t_qp = time.perf_counter()
        tau = self._last_tau if result is None else phi @ result.f + t0
        if result is not None and result.torque_correction is not None:
            tau = tau + result.torque_correction
        if result is None or not np.isfinite(tau).all():
            status.qp_status = FAILED
            tau = self._last_tau.copy()
        else:
            status.wrenches = result.f.copy()
            status.momentum_rate_achieved = state.momentum_rate(result.f)
            self._last_tau = tau
        end = time.perf_counter()
        status.tick_time = end - start
        status.stage_times = (
            t_dynamics - start,
            t_assembly - t_dynamics,
            t_qp - t_assembly,
            end - t_qp,
        )
        self.status = status
        return tau

    def _joint_rows(
        self, state: CentroidalState, phi: np.ndarray, t0: np.ndarray, null: np.ndarray
    ) -> JointRows:
        """The joint-limit rows of the QP, q̈_a(f, δ) = D f + D_δ δ + d.

        With τ = Φ f + t₀ + N_Λ δ, ν̇ = M⁻¹ (B τ + Jᵀ f − h), so over the actuated rows S_a:
        D = S_a M⁻¹ (B Φ + Jᵀ), shape (na, 6 n_c), D_δ = S_a M⁻¹ B N_Λ, shape (na, na), and
        d = S_a M⁻¹ (B t₀ − h), shape (na,) [rad/s²]; the bounds are those of the state of
        the tick (``state.q``, ``state.v``).
        """
        limits = self.joint_limits
        if limits is None:  # pragma: no cover - only called with joint limits
            raise RuntimeError("no joint limits")
        act = self._act
        minv_a = state.mass_matrix_inverse()[act]  # S_a M⁻¹, (na, nv)
        minv_aa = minv_a[:, act]  # S_a M⁻¹ B
        d_map = minv_aa @ phi + minv_a @ state.J.T
        drift = minv_aa @ t0 - minv_a @ state.h
        bounds = limits.acceleration_bounds(
            state.q[self._act_q], state.v[act], self.control_period
        )
        self.last_joint_bounds = bounds
        return JointRows(d_map, null, minv_aa @ null, bounds.lower - drift, bounds.upper - drift)

    def _torque_map(
        self, state: CentroidalState, q: np.ndarray, v: np.ndarray, buf: TorqueMapBuffers
    ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, np.ndarray] | None]:
        """(Φ, t₀, consistency) of τ(f) = Φ f + t₀ on the contacts of ``state``.

        Uses the postural reference of this tick (``_qa_d``, ``_dqa_d``, ``_ddqa_d``).
        Φ has shape (na, 6 n_c), t₀ (na,); consistency is None or (E, e) for the QP.
        """
        act_j = self._act_j
        nc6 = buf.nc6
        # J M⁻¹ (one sparse Cholesky of M, in Pinocchio), then J M⁻¹ [Jᵀ, h]
        jm = np.matmul(state.J, state.mass_matrix_inverse(), out=buf.jm)
        jt_h = buf.jt_h
        jt_h[:, :nc6] = state.J.T
        jt_h[:, nc6] = state.h
        jmjh = np.matmul(jm, jt_h, out=buf.jmjh)  # [J M⁻¹ Jᵀ, J M⁻¹ h]
        lam = jm[:, self._act_cols]  # Λ = J M⁻¹ B, (6 n_c, na)
        m_bar_j, h_bar_j, j_bar_j = state.block_diagonal()
        if self._all_actuated:
            m_bar, h_bar, j_bar = m_bar_j, h_bar_j, j_bar_j
        else:
            m_bar = m_bar_j[self._act_grid]
            h_bar, j_bar = h_bar_j[act_j], j_bar_j[:, act_j]
        consistency = None
        weighted = self.law == "default"
        if buf.n_consistency:
            # Passive joints: Λ loses rank. Truncated (weighted) pseudo-inverse, and the QP keeps
            # to the wrenches the actuators can produce: U_⊥ᵀ (J M⁻¹ (h − Jᵀ f) − J̇ν) = 0.
            chol = np.linalg.cholesky(m_bar) if weighted else np.eye(self.robot.na)
            u, sv, vt = np.linalg.svd(lam @ chol, full_matrices=True)
            rank = nc6 - buf.n_consistency
            lam_pinv = chol @ (vt[:rank].T / sv[:rank]) @ u[:, :rank].T
            u_perp = u[:, rank:].T
            consistency = (
                -u_perp @ jmjh[:, :nc6],
                -u_perp @ (jmjh[:, nc6] - state.Jdot_v),
            )
        else:
            # weighted (default): the dynamically consistent inverse, weighted by M̄_a, spends
            # no torque where the joints are light (arms), which the plain inverse would use
            # as reaction wheels. Λ⁺ = W Λᵀ (Λ W Λᵀ + λ² I)⁻¹, W = M̄_a or I, (na, 6 n_c).
            lw = np.matmul(lam, m_bar, out=buf.lw) if weighted else lam
            gram = np.matmul(lw, lam.T, out=buf.gram)
            gram.flat[buf.gram_diag] += PINV_DAMPING
            lam_pinv = solve_spd(gram, lw).T
        null = np.matmul(lam_pinv, lam, out=buf.null)
        np.subtract(self._eye_a, null, out=null)  # N_Λ = I − Λ⁺ Λ
        qa_d, dqa_d = self._qa_d, self._dqa_d
        c0, psi = self.posture_task.compute(
            q[self._act_q] - qa_d,
            v[self._act_v] - dqa_d,
            h_bar,
            j_bar,
            m_bar,
            null,
            self._ddqa_d,
        )
        # [Φ, t₀] = Λ⁺ [−J M⁻¹ Jᵀ, J M⁻¹ h − J̇ν] + N_Λ [Ψ, c]
        lam_rhs, post = buf.lam_rhs, buf.post
        np.negative(jmjh[:, :nc6], out=lam_rhs[:, :nc6])
        np.subtract(jmjh[:, nc6], state.Jdot_v, out=lam_rhs[:, nc6])
        post[:, :nc6] = psi
        post[:, nc6] = c0
        phi_t0 = np.matmul(lam_pinv, lam_rhs, out=buf.phi_t0)
        phi_t0 += np.matmul(null, post, out=buf.post_out)
        phi, t0 = phi_t0[:, :nc6], phi_t0[:, nc6]
        buf.lam_pinv = lam_pinv
        return phi, t0, consistency

    def _compute_kernel(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """:meth:`compute` by the compiled tick (same results; see :mod:`wbc.kernels`)."""
        start = time.perf_counter()
        kernel, out, reference = self._kernel, self._kernel_out, self.com_reference
        sampled = self._sampled
        if sampled[0] is not kernel or sampled[1] is not reference:
            sampled = self._sampled = (kernel, reference, _give_reference(kernel, reference))
        try:
            # sizes, finiteness and the base quaternion's norm are checked by the kernel
            if sampled[2]:  # the kernel samples the reference (com_trajectories.hpp)
                code = kernel.compute_sampled(t, q, v, out)
            else:
                x_d, dx_d, ddx_d = reference.sample(t)
                code = kernel.compute(t, q, v, x_d, dx_d, ddx_d, out)
        except (TypeError, ValueError):  # not float vectors of the right size: convert
            q, v = self.robot.check_state(q, v)  # raises InvalidState, naming what is wrong
            x_d, dx_d, ddx_d = reference.sample(t)
            code = kernel.compute(t, q, v, x_d, dx_d, ddx_d, out)
        if code == self._codes.BAD_STATE:
            self.robot.check_state(q, v)  # raises InvalidState, naming what is wrong
            raise InvalidParameter("com_reference", t, "the CoM reference is not finite here")
        self._kernel_ticks += 1
        # One copy of the kernel's output per tick; the status fields are views into it.
        snap = out.copy()
        if code == self._codes.OK:
            tau = snap[self._kv["tau"]]
            self._last_tau = tau
            # the status is made from the copy when it is read (most loops read it seldom)
            self._pending_status = (snap, self._kv, self.contacts, time.perf_counter() - start)
            return tau
        status = self._kernel_status(snap, self._kv, self.contacts, 0.0)
        previous = self.status
        status.wrenches = previous.wrenches
        status.momentum_rate_achieved = previous.momentum_rate_achieved
        tau = self._kernel_fallback(code, status)
        status.tick_time = time.perf_counter() - start
        d, a, qp, _ = status.stage_times
        status.stage_times = (d, a, qp, status.tick_time - d - a - qp)
        self.status = status
        return tau

    @property
    def status(self) -> ControllerStatus:
        """What the controller did at its last tick (:class:`ControllerStatus`)."""
        pending = self._pending_status
        if pending is not None:
            self._status = self._kernel_status(*pending)
            self._pending_status = None
        return self._status

    @status.setter
    def status(self, value: ControllerStatus) -> None:
        self._status = value
        self._pending_status = None

    @staticmethod
    def _kernel_status(
        snap: np.ndarray, kv: dict[str, Any], contacts: tuple[str, ...], tick_time: float
    ) -> ControllerStatus:
        """The status of a compiled tick from its output (status OK; views into ``snap``)."""
        d, a, qp, _ = snap[kv["stages"]].tolist()
        return ControllerStatus(
            qp_status=OK,
            momentum_rate_desired=snap[kv["hdot_star"]],
            momentum_rate_achieved=snap[kv["hdot"]],
            wrenches=snap[kv["f"]],
            solve_time=float(snap[kv["solve_time"]]),
            tick_time=tick_time,
            stage_times=(d, a, qp, tick_time - d - a - qp),
            iterations=int(snap[kv["iterations"]]),
            com=snap[kv["com"]],
            com_error=snap[kv["com_error"]],
            joint_error=snap[kv["joint_error"]],
            momentum_error=snap[kv["h_error"]],
            active_contacts=contacts,
        )

    def _kernel_fallback(self, code: int, status: ControllerStatus) -> np.ndarray:
        """The compiled tick did not certify the hard QP: soft problem here, or FAILED."""
        problem = self.last_problem
        if problem is None:  # pragma: no cover - compute() ran, so there is a problem
            raise RuntimeError("no QP after a compiled tick")
        if code == self._codes.BAD_DATA:
            problem.check()  # raises InvalidParameter naming the bad data, as in Python
        status.qp_status = FAILED
        if code == self._codes.NOT_FOUND:
            # first the hard problem from a cold start (the warm-started compiled solve can
            # miss a feasible problem: Talos' yoga, one tick of 36 000, solved cold in 8
            # iterations), then the soft one
            result: WrenchSolution | None
            try:
                result = self.qp.solve_problem(problem, cold=True, check=False)
            except InfeasibleQP:
                result = None
            solutions: tuple[Solution, ...] = self.qp.last_solutions
            for solution in solutions:
                status.solve_time += solution.solve_time
                status.iterations += solution.iterations
            if result is None:
                return self._last_tau.copy()
            phi, t0 = (np.array(x) for x in self._kernel.torque_map())
            tau = phi @ result.f + t0
            if np.isfinite(tau).all():
                status.qp_status = result.status
                status.wrenches = result.f.copy()
                status.momentum_rate_achieved = problem.A[:6] @ result.f + (
                    self.state.gravity_wrench
                )
                self._last_tau = tau
                return tau.copy()
        return self._last_tau.copy()

    def __repr__(self) -> str:
        return (
            f"MomentumBalanceController(robot={self.robot.name!r}, contacts={self.contacts}, "
            f"law={self.law!r}, gains={self.gains.name!r}, backend={self.backend!r})"
        )


def momentum_balance(
    robot: Robot,
    contacts: Sequence[str] = ("l_sole", "r_sole"),
    law: str = "default",
    gains: BalanceGains | str | Path | None = None,
    com_reference: ComReference | None = None,
    **options: object,
) -> MomentumBalanceController:
    """A momentum-based balancing controller with the robot's presets.

    Args:
        robot: A floating-base robot, e.g. ``wbc.load_robot("icub")``.
        contacts: The feet in contact, e.g. ``("l_sole",)`` or ``("l_sole", "r_sole")``.
        law: ``"default"``, ``"classical"`` or ``"lemma2"``.
        gains: None (the robot's default preset, declared in ``robots/``), a preset name
            (``"nava2016"``, ``"uniform"``), a TOML file, or a :class:`BalanceGains`.
        com_reference: e.g. ``wbc.references.Sinusoid(amplitude=0.03, frequency=0.3,
            axis="y")``; default: hold the CoM.
        **options: Passed to :class:`MomentumBalanceController`.

    Raises:
        ContactNotFound: A contact is not declared for the robot.
        ChoiceError: Unknown law or gain preset.
        InvalidGain: Gains of the wrong shape or not positive definite.
    """
    return MomentumBalanceController(
        robot,
        contacts,
        law,
        gains,
        com_reference,
        **options,  # type: ignore[arg-type]
    )
