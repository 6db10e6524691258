"""Tasks, postures and contacts changed while the momentum-balance controller runs.

The frame tasks and the nominal posture shape the *reference* of the stable law: the
``default`` law's configuration trajectory q^d(t) (with ν^d, ν̇^d), solved every tick by the
kinematic stack of :class:`wbc.tasks.posture_reference.ComConsistentPosture` (feet held and
CoM at priority 0, then the user's :class:`wbc.tasks.FrameTask` rows, the nominal posture
pulled in the null space). The dynamic layer (momentum task, contact-wrench QP, torque map,
posture in the null space of Λ) is the controller's own, unchanged.

A contact transition of duration T takes two halves, so that τ stays continuous:

* ``remove``: (1) the contact's normal-force bounds ramp linearly to zero, f_min from the
  QP's minimum (10 N) and f_max from the f_z it carried when the ramp started (its CoP and
  friction rows are kept: they scale with f_z, so f_max = 0 makes the whole wrench zero);
  (2) with its wrench held at zero, the torque map blends from the map with the contact
  (Λ, N_Λ, J̄ of both feet) to the map without it, τ = (1 − s) τ_with(f) + s τ_without(f),
  and so does the angular-momentum integral's map J_G^ω; at s = 1 the contact leaves the
  QP and the reference holds the foot where q^d has it (a hold task on the axes no user
  task controls).
* ``add``: the same backwards: (1) the contact joins the QP with its wrench held at zero and
  the maps blend from "without" to "with"; the reference fixes the foot where q^d has it;
  (2) f_max ramps from 0 to m g and f_min from 0 to the QP's minimum.

Both maps keep the stance feet at zero acceleration for a given f, so any blend does too,
and with the contact's wrench at zero the two maps describe the same closed loop. A
transition time of 0 is the abrupt switch (the contact enters or leaves the QP at once).

The compiled tick (``backend`` ``"auto"`` or ``"kernel"``) runs every tick it can: a fixed
stance with no transition due or under way and no task tracked by the torque map
(``tracking_kp``). Frame tasks, their targets and filters, the hierarchy of priorities, the
nominal posture's motions and J_G^ω at q^d are all compiled (momentum_balance_kernel.cpp,
one kernel per stance, made at its first use). A transition, a tracked task or a change of
the stack runs the Python tick, which first takes the kernel's state (q^d, ν^d, ν̇^d, the
limit weights, every task's filter); the next compiled tick gets it back, so the reference
is continuous through every hand-over. ``backend`` says which tick ran last.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pinocchio as pin

from .. import kernels
from ..exceptions import (
    ChoiceError,
    ConfigError,
    InvalidParameter,
    require_integer,
    require_number,
    require_positive,
)
from ..model.centroidal import CentroidalState, solve_spd
from ..model.workspace import PinocchioWorkspace
from ..qp.contact_wrench_qp import ContactWrenchQP
from ..references.com_trajectories import MinimumJerk
from ..tasks.feet_fixed import BASE_DAMPING, feet_fixed_momentum_map
from ..tasks.frame_task import FrameTask

if TYPE_CHECKING:
    from .momentum_balance_controller import MomentumBalanceController

TRANSITION_KINDS = ("add", "remove")
PINV_DAMPING = 1e-10
"""λ² of the damped pseudo-inverses of the torque map, Λ⁺ = Λᵀ (Λ Λᵀ + λ² I)⁻¹ (Λ Λᵀ has
entries ≈ 10–10⁴) and that of the tracked frame tasks (the controller's tick and this one)."""
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
GRAVITY = 9.81
"""g [m/s²] for the robot's weight m g, the scale of the normal-force bounds."""
FREE_FACTOR = 10.0
"""f_max of a contact that is not ramping, in robot weights (never binding; a finite bound,
as proxsuite's infeasibility detection misfires on warm starts with 1e20 rows)."""
HOLD_KP = 400.0
"""K_p [1/s²] of the hold of a ramping contact's sole (see RuntimeStack._foot_hold)."""
HOLD_KD = 40.0
"""K_d [1/s] of that hold (critically damped: 2 √K_p)."""
UNLOAD_WEIGHT = 1.0
"""Weight w [(N·m)²/N²] of a ramping contact's wrench in the QP cost, times its unloaded
fraction: the tangential forces and moments of a leaving contact go to zero with f_z
instead of riding the friction pyramid's edge (where the foot slips)."""


class TorqueMapBuffers:
    """Work arrays of the affine torque map for one contact set (6 n_c wrench rows).

    Args:
        na: Actuated joints.
        nc6: 6 n_c.
        nv: Velocity size.
        n_consistency: Rows of the passive-joint consistency E f = e (0 without elastic joints).
    """

    def __init__(self, na: int, nc6: int, nv: int, n_consistency: int = 0) -> None:
        self.nc6 = nc6
        self.n_consistency = n_consistency
        self.jm = np.zeros((nc6, nv))
        self.jmjh = np.zeros((nc6, nc6 + 1))
        self.jt_h = np.zeros((nv, nc6 + 1))
        self.lw = np.zeros((nc6, na))
        self.gram = np.zeros((nc6, nc6))
        self.gram_diag = np.arange(nc6) * (nc6 + 1)
        self.null = np.zeros((na, na))
        self.lam_rhs = np.zeros((nc6, nc6 + 1))
        self.post = np.zeros((na, nc6 + 1))
        self.post_out = np.zeros((na, nc6 + 1))
        self.phi_t0 = np.zeros((na, nc6 + 1))
        #: Λ⁺ of the last torque map, shape (na, 6 n_c)
        self.lam_pinv = np.zeros((na, nc6))


@dataclass
class ContactTransition:
    """A scheduled contact change.

    Attributes:
        name: The contact.
        kind: ``"add"`` or ``"remove"``.
        t_start: Start [s] (NaN until the next tick, when none was given).
        t_end: End [s] (t_start + duration).
        duration: The transition time [s].
        f_start: f_z [N] of a leaving contact when its ramp started (None before).
    """

    name: str
    kind: str
    t_start: float
    t_end: float
    duration: float
    f_start: float | None = None


class _ContactSet:
    """The per-stance pieces of the tick: state, QP, torque-map buffers, J_G^ω."""

    def __init__(self, ctrl: MomentumBalanceController, contacts: tuple[str, ...], caps: bool):
        robot = ctrl.robot
        self.contacts = contacts
        self.state = CentroidalState(robot, contacts)
        template = ctrl.wrench_constraints[0]
        weight = robot.mass * GRAVITY
        constraints = [
            dataclasses.replace(
                template, contact=s, max_normal_force=FREE_FACTOR * weight if caps else None
            )
            for s in robot.contact_list(contacts)
        ]
        old = ctrl.qp
        self.qp = ContactWrenchQP(
            [] if ctrl.welded else constraints,
            robot.na,
            n_contacts=len(contacts),
            torque_limits=old.torque_limits,
            n_joint_rows=old.n_joint_rows,
            correction_weight=old.correction_weight,
            regularization=old.regularization,
            soft_weight=old.soft_weight,
            max_iter=old.hard.max_iter,
            max_iter_in=old.hard.max_iter_in,
            time_limit=old.hard.time_limit,
        )
        self.qp.cold_retry = caps
        self.constraints = constraints
        self.buffers: TorqueMapBuffers = TorqueMapBuffers(robot.na, 6 * len(contacts), robot.nv)
        self.angular_map = feet_fixed_momentum_map(robot, ctrl.q_desired, contacts)[3:]

    @classmethod
    def own(cls, ctrl: MomentumBalanceController) -> _ContactSet:
        """The controller's construction-time pieces (no f_max rows)."""
        self = cls.__new__(cls)
        self.contacts = ctrl.contacts
        self.state, self.qp, self.buffers = ctrl.state, ctrl.qp, ctrl._buffers
        self.constraints = list(ctrl.wrench_constraints)
        self.angular_map = ctrl.momentum_task.angular_map
        return self


@dataclass
class CompiledTick:
    """The compiled tick of one stance: its kernel, output buffer and the buffer's fields."""

    contacts: tuple[str, ...]
    kernel: Any
    out: np.ndarray
    views: dict[str, slice | int]


class RuntimeStack(PinocchioWorkspace):
    """Run-time tasks, posture and contacts of one controller (see the module docstring).

    Made by the controller at its first run-time change; the controller's public methods
    (``add_task``, ``remove_task``, ``set_posture``, ``add_contact``, ``remove_contact``)
    delegate here and :meth:`compute` becomes its tick.
    """

    def __init__(self, ctrl: MomentumBalanceController) -> None:
        if ctrl.robot.elastic_joints:
            raise ConfigError(
                "run-time tasks and contacts are not implemented for robots with elastic "
                "joints (the passive-joint consistency rows change with the stance)",
                ctrl.robot.name,
            )
        self.ctrl = ctrl
        self.robot = ctrl.robot
        self.tasks: dict[str, FrameTask] = {}
        self.transitions: dict[str, ContactTransition] = {}
        self._sets: dict[tuple[tuple[str, ...], bool], _ContactSet] = {
            (ctrl.contacts, False): _ContactSet.own(ctrl)
        }
        ref = ctrl._posture_reference
        self._feet: dict[str, pin.SE3] = {}
        if ref is not None:
            for c, placement in zip(ctrl.contacts, ref.feet, strict=True):
                self._feet[c] = placement.copy()
        self._released: list[str] = []  # contacts removed at run time (held in q^d)
        self._posture: tuple[np.ndarray, np.ndarray, float, float] | None = None
        self._f_min = float(ctrl.wrench_constraints[0].min_normal_force)
        self._unload: dict[str, float] = {}
        self._holds: dict[str, pin.SE3] = {}  # sole placements held during a transition
        self._map_data = self.robot.model.createData()  # J_G^ω at q^d (_angular_map)
        # the compiled ticks, one per stance, and the one running (None: Python's tick)
        self._module = None if ctrl._kernel is None else ctrl._kernel_module(ctrl._kernel_args[0])
        self._kernels: dict[tuple[str, ...], CompiledTick] = {}
        self._active: CompiledTick | None = None
        self._bound: list[FrameTask] = []  # the reference's tasks, in the kernel's order
        self._tracking = False  # a task tracked by the torque map (the Python tick's)
        self._fallback = (ctrl.state, ctrl.qp)  # the running kernel's stance, in Python
        if ctrl._kernel is not None:
            own = CompiledTick(ctrl.contacts, ctrl._kernel, ctrl._kernel_out, ctrl._kv)
            self._kernels[ctrl.contacts] = self._active = own
        self.leave_kernel()

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/copy support: the compiled ticks are not copied (made again when used)."""
        self.leave_kernel()
        state = super().__getstate__()
        state["_kernels"] = {}
        state["_module"] = self._module is not None  # the module itself is not picklable
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore; the compiled ticks are made again at their first use."""
        super().__setstate__(state)
        self._module = kernels.load() if self._module else None

    # ------------------------------------------------------- compiled tick
    def leave_kernel(self) -> None:
        """Take the compiled tick's state into the Python reference and tasks, and stop it.

        The next tick the kernel can run gives the state back (:meth:`_enter_kernel`).
        """
        ctrl, active = self.ctrl, self._active
        if active is None:
            return
        kernel = active.kernel
        ref = ctrl._posture_reference
        if ctrl._kernel_ticks and ref is not None:
            q_d, v_d, a_d = (np.array(x, dtype=float) for x in kernel.posture_reference())
            ref.q = q_d
            ref.velocity[:] = v_d
            ref.acceleration[:] = a_d
            t_ref, calls, residual, target = kernel.reference_clock()
            ref._t = None if math.isnan(t_ref) else float(t_ref)
            ref._calls = int(calls)
            ref._residual = float(residual)
            target = np.array(target, dtype=float)
            ref._target = target if np.isfinite(target).all() else None
            scales = kernel.reference_scales()  # the filtered limit weights go on too
            ref.solver.scale_state = None if scales is None else np.array(scales, float)
            ctrl._qa_d = ref.q[self.robot.actuated_q]
            ctrl._dqa_d = ref.velocity[ctrl._act]
            ctrl._ddqa_d = ref.acceleration[ctrl._act]
        for task in self._bound:
            task._unbind(pull=bool(ctrl._kernel_ticks))
        self._bound = []
        self._active = None
        ctrl._kernel = None
        ctrl._kernel_ticks = 0
        ctrl.backend = "python"

    def _python_needed(self, t: float) -> bool:
        """Whether the tick at t is Python's.

        It is with no kernel, a transition due or under way, or a task tracked by the torque
        map.
        """
        if self._module is None:
            return True
        for tr in self.transitions.values():
            if math.isnan(tr.t_start) or t >= tr.t_start:
                return True
        return self._tracking

    def _enter_kernel(self, contacts: tuple[str, ...]) -> bool:
        """Give the compiled tick of ``contacts`` the Python state; False if it cannot run."""
        ctrl = self.ctrl
        ref = ctrl._posture_reference
        if ref is not None and tuple(self._feet) != contacts:
            return False  # feet held in q^d that are not the stance's: Python's tick
        compiled = self._kernels.get(contacts)
        if compiled is None:
            cs = self._contact_set(contacts, False)
            kernel, out, views = ctrl._build_kernel(
                self._module, contacts, cs.constraints, cs.angular_map
            )
            compiled = self._kernels[contacts] = CompiledTick(contacts, kernel, out, views)
        kernel = compiled.kernel
        if ref is not None:
            tasks = sorted(ref.tasks, key=lambda task: task.priority)  # stable: level order
            kernel.set_stack(
                [self._feet[c] for c in contacts],
                [
                    (
                        t.frame_id,
                        np.flatnonzero(t.mask).astype(np.int32),
                        t.weight,
                        t.priority,
                        t.kp,
                        t.kd,
                    )
                    for t in tasks
                ],
                ref.solver.rcond,
                BASE_DAMPING,
            )
            for i, task in enumerate(tasks):
                task._bind(kernel, i)
            self._bound = tasks
            kernel.set_nominal(ref.q_nominal)
            scales = ref.solver.scale_state
            kernel.set_reference_state(
                ref.q,
                ref.velocity,
                ref.acceleration,
                math.nan if ref._t is None else ref._t,
                ref._calls,
                ref._residual,
                np.full(3, math.nan) if ref._target is None else ref._target,
                np.zeros(0) if scales is None else scales,
            )
        cs = self._contact_set(contacts, False)
        self._fallback = (cs.state, cs.qp)
        ctrl._kernel, ctrl._kernel_out, ctrl._kv = kernel, compiled.out, compiled.views
        ctrl._kernel_ticks = 0
        ctrl.backend = "kernel"
        self._active = compiled
        return True

    def _compute_compiled(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The tick by the stance's kernel (entered), with the targets and nominal pushed."""
        ctrl = self.ctrl
        for task in self._bound:
            if task._target_version != task._pushed_version:
                task._push_target()
        if self._posture is not None:
            self._move_nominal(t)
            ref = ctrl._posture_reference
            if ref is not None:
                ctrl._kernel.set_nominal(ref.q_nominal)
        ctrl.state, ctrl.qp = self._fallback  # the soft fallback's
        return ctrl._compute_kernel(t, q, v)

    def _move_nominal(self, t: float) -> None:
        """Move the nominal posture of a posture motion to t (ended after its duration)."""
        ref = self.ctrl._posture_reference
        if ref is None or self._posture is None:
            return
        if self._posture[2] == -math.inf:
            self._posture = (*self._posture[:2], t, self._posture[3])
        ref.set_nominal(self._nominal_at(t))
        if t >= self._posture[2] + self._posture[3]:
            self._posture = None

    # -------------------------------------------------------------- set-up
    def _reference(self, what: str) -> Any:
        ref = self.ctrl._posture_reference
        if ref is None:
            raise ConfigError(
                f"{what} shapes the default law's postural reference; this controller's law "
                f"is {self.ctrl.law!r}"
            )
        return ref

    def _contact_set(self, contacts: tuple[str, ...], caps: bool) -> _ContactSet:
        key = (contacts, caps)
        if key not in self._sets:
            self._sets[key] = _ContactSet(self.ctrl, contacts, caps)
        return self._sets[key]

    def _ordered(self, names: set[str]) -> tuple[str, ...]:
        return tuple(c for c in self.robot.contacts if c in names)

    def _reconfigure(self) -> None:
        """Rebuild the kinematic stack: feet, holds of released feet, user tasks."""
        ref = self.ctrl._posture_reference
        if ref is None:
            return
        feet = [(self.robot.contact(c).frame_id, p) for c, p in self._feet.items()]
        holds: list[FrameTask] = []
        for name in self._released:
            fid = self.robot.contact(name).frame_id
            covered = np.zeros(6, dtype=bool)
            for task in self.tasks.values():
                if task.frame_id == fid:
                    covered |= task.mask
            if covered.all():
                continue
            frame = self.robot.model.frames[fid].name
            hold = FrameTask(
                self.robot, frame, [bool(x) for x in ~covered], 0.0, 0.0, f"hold {name}"
            )
            placement = ref.placement(fid)
            hold.set_target(placement)
            hold.start(placement)
            hold.priority = 0
            holds.append(hold)
        ref.configure(feet, [*holds, *self.tasks.values()])
        self._tracking = any(task.tracking_kp is not None for task in self.tasks.values())

    # --------------------------------------------------------------- tasks
    def add_task(self, task: FrameTask, weight: float = 1.0, priority: int = 1) -> None:
        """Add a frame task; its reference starts where q^d has the frame (no jump)."""
        self.leave_kernel()
        ref = self._reference("a frame task")
        if not isinstance(task, FrameTask):
            raise InvalidParameter("task", task, "must be a wbc.tasks.FrameTask")
        if task.robot is not self.robot:
            raise InvalidParameter("task", task, "was made for another robot")
        if task.name in self.tasks:
            raise InvalidParameter("task", task.name, "a task of that name is already added")
        weight = require_positive("weight", weight)
        priority = require_integer("priority", priority, low=0)
        task.target  # noqa: B018 - raises ConfigError when never set
        task.weight, task.priority = weight, priority
        task.start(ref.placement(task.frame_id))
        self.tasks[task.name] = task
        self._reconfigure()

    def remove_task(self, name: str, transition_time: float = 0.5) -> None:
        """Remove the task ``name``; the directions it held return to the nominal posture.

        The nominal posture restarts from the present q^d and goes back to the nominal one
        by minimum jerk over ``transition_time`` (the null-space pull would otherwise move
        q^d there within ≈ 1/α ticks, α the reference's posture gain). A released foot the
        task moved is held where q^d has it.
        """
        self.leave_kernel()
        if name not in self.tasks:
            raise ChoiceError("task", str(name), self.tasks)
        duration = require_positive("transition_time", transition_time, allow_zero=True)
        ref = self.ctrl._posture_reference
        del self.tasks[name]
        self._reconfigure()
        if ref is not None and duration > 0.0:
            final = ref.q_nominal if self._posture is None else self._posture[1]
            self._posture = (ref.q.copy(), np.array(final, dtype=float), -math.inf, duration)

    def set_posture(
        self,
        q_joints: dict[str, float] | np.ndarray,
        duration: float = 0.0,
        t: float | None = None,
    ) -> None:
        """Move the nominal posture by minimum jerk over ``duration`` [s] from time t."""
        self.leave_kernel()
        ref = self._reference("set_posture")
        robot, model = self.robot, self.robot.model
        duration = require_positive("duration", duration, allow_zero=True)
        t_start = self._start_time(t)
        if math.isnan(t_start):
            t_start = -math.inf  # the next tick's time (set by that tick)
        moving = self._posture is not None and t_start != -math.inf
        current = self._nominal_at(t_start) if moving else ref.q_nominal
        target = np.array(current, dtype=float)
        if isinstance(q_joints, dict):
            for joint, angle in q_joints.items():
                jid = robot.joint_id(joint)
                if model.joints[jid].nq != 1:
                    raise InvalidParameter("q_joints", joint, "only one-coordinate joints")
                target[model.joints[jid].idx_q] = require_number(joint, angle)
        else:
            arr = np.asarray(q_joints, dtype=float).reshape(-1)
            if arr.shape != (robot.na,) or not np.isfinite(arr).all():
                raise InvalidParameter(
                    "q_joints", q_joints, f"must be {robot.na} finite angles (actuated joints)"
                )
            target[robot.actuated_q] = arr
        lower, upper = model.lowerPositionLimit, model.upperPositionLimit
        joints = robot.actuated_q
        # only the joints this call moves: the standing solver may leave an untouched joint
        # a hair outside its limits (Talos' grippers, 2e-5 deg above 0)
        moved = target[joints] != np.asarray(current, dtype=float)[joints]
        bad = moved & ((target[joints] < lower[joints]) | (target[joints] > upper[joints]))
        if bad.any():
            names = [robot.actuated_joints[int(i)] for i in np.flatnonzero(bad)]
            raise InvalidParameter("q_joints", names, "outside the joint position limits")
        self._posture = (np.array(current, dtype=float), target, t_start, duration)

    def _nominal_at(self, t: float) -> np.ndarray:
        if self._posture is None:
            raise ConfigError("no posture motion")  # pragma: no cover - callers check
        q_from, q_to, t0, duration = self._posture
        if duration <= 0.0:
            s = 1.0 if t >= t0 else 0.0
        else:
            s = float(MinimumJerk((1.0, 0.0, 0.0), t0, duration).offset(t)[0][0])
        return np.asarray(pin.interpolate(self.robot.model, q_from, q_to, s))

    # ------------------------------------------------------------ contacts
    @staticmethod
    def _start_time(t: float | None) -> float:
        """The start time given, or NaN: the next tick's time (set by that tick)."""
        return math.nan if t is None else require_number("t", t)

    def _check_transition(self, name: str, transition_time: float) -> float:
        self.robot.contact(name)  # ContactNotFound for an undeclared contact
        if self.ctrl.welded:
            raise ConfigError(
                "contact transitions need unilateral contacts (welded=False): welded feet "
                "cannot leave the ground"
            )
        if self.transitions:
            busy = next(iter(self.transitions))
            raise InvalidParameter("contact", name, f"one transition at a time ({busy!r} runs)")
        return require_positive("transition_time", transition_time, allow_zero=True)

    def remove_contact(self, name: str, transition_time: float, t: float | None) -> None:
        """Schedule the removal of an active contact (module docstring)."""
        self.leave_kernel()
        duration = self._check_transition(name, transition_time)
        if name not in self.ctrl.contacts:
            raise InvalidParameter("contact", name, f"not active (active: {self.ctrl.contacts})")
        if len(self.ctrl.contacts) < 2:
            raise InvalidParameter("contact", name, "the last contact cannot leave")
        t0 = self._start_time(t)
        self.transitions[name] = ContactTransition(name, "remove", t0, t0 + duration, duration)

    def add_contact(self, name: str, transition_time: float, t: float | None) -> None:
        """Schedule the arrival of a declared contact (module docstring)."""
        self.leave_kernel()
        duration = self._check_transition(name, transition_time)
        if name in self.ctrl.contacts:
            raise InvalidParameter("contact", name, "already active")
        t0 = self._start_time(t)
        self.transitions[name] = ContactTransition(name, "add", t0, t0 + duration, duration)

    def _advance_schedule(self, t: float) -> None:
        """Apply the set changes due at t (arrivals at their start, removals at their end)."""
        ctrl = self.ctrl
        ref = ctrl._posture_reference
        for tr in list(self.transitions.values()):
            if math.isnan(tr.t_start):
                tr.t_start, tr.t_end = t, t + tr.duration
            if t < tr.t_start:
                continue
            active = set(ctrl.contacts)
            if tr.kind == "add" and tr.name not in active:
                ctrl.contacts = self._ordered(active | {tr.name})
                if ref is not None:
                    self._feet[tr.name] = ref.placement(self.robot.contact(tr.name).frame_id)
                    self._feet = {c: self._feet[c] for c in self._ordered(set(self._feet))}
                if tr.name in self._released:
                    self._released.remove(tr.name)
                self._reconfigure()
            if t >= tr.t_end:
                if tr.kind == "remove":
                    ctrl.contacts = self._ordered(active - {tr.name})
                    self._feet.pop(tr.name, None)
                    self._released.append(tr.name)
                    self._reconfigure()
                del self.transitions[tr.name]
                self._holds.pop(tr.name, None)

    def _normal_force(self, name: str, state: CentroidalState) -> float:
        """f_z [N] of contact ``name`` at the last tick, contact frame of ``state``.

        m g when the last tick did not have the contact (or no tick ran yet).
        """
        f = self.ctrl.status.wrenches
        contacts = self.ctrl.status.active_contacts
        here = [c.name for c in state.contacts]
        if name in contacts and name in here and f.shape == (6 * len(contacts),):
            k = contacts.index(name)
            rotation = state.contact_rotations[here.index(name)]
            return float((rotation.T @ f[6 * k : 6 * k + 3])[2])
        return self.robot.mass * GRAVITY

    def _phase(self, t: float) -> tuple[dict[str, tuple[float, float]], tuple[str, float] | None]:
        """Normal-force bounds per ramping contact, and (contact, weight of "without")."""
        bounds: dict[str, tuple[float, float]] = {}
        blend: tuple[str, float] | None = None
        self._unload = {}
        for tr in self.transitions.values():
            if not tr.t_start <= t < tr.t_end:
                continue
            half = 0.5 * (tr.t_end - tr.t_start)
            first = t < tr.t_start + half
            s = (t - tr.t_start) / half if first else (t - tr.t_start - half) / half
            s = min(max(s, 0.0), 1.0)
            if tr.kind == "remove":
                if first:
                    f_start = self._f_min if tr.f_start is None else tr.f_start
                    bounds[tr.name] = ((1.0 - s) * self._f_min, (1.0 - s) * f_start)
                    self._unload[tr.name] = s
                else:
                    bounds[tr.name] = (0.0, 0.0)
                    blend = (tr.name, s)
                    self._unload[tr.name] = 1.0
            elif first:
                bounds[tr.name] = (0.0, 0.0)
                blend = (tr.name, 1.0 - s)
                self._unload[tr.name] = 1.0
            else:
                self._unload[tr.name] = 1.0 - s
                f_top = self.robot.mass * GRAVITY
                bounds[tr.name] = (s * self._f_min, max(s * f_top, s * self._f_min))
        return bounds, blend

    def _foot_hold(
        self, cs: _ContactSet, contacts: tuple[str, ...], bounds: dict[str, tuple[float, float]]
    ) -> np.ndarray:
        """Λ⁺ a* for the ramping contacts: a PD on their motion, shape (na,) [N·m].

        The torque map holds a contact at zero acceleration, J v̇ = 0, which leaves a velocity
        it picked up (a sole slipping as its load falls) uncorrected. For a ramping contact
        the map asks J v̇ = a* = −K_d J ν − K_p (x ⊖ x_0) instead (x_0 its placement when
        the transition started), zero while it sticks.
        """
        a_star = np.zeros(6 * len(contacts))
        state = cs.state
        for k, name in enumerate(contacts):
            if name not in bounds:
                continue
            hold = self._holds.get(name)
            placement = pin.SE3(state.contact_rotations[k], state.contact_positions[k])
            if hold is None:
                hold = self._holds[name] = placement
            err = FrameTask.placement_error(placement, hold)
            rows = slice(6 * k, 6 * k + 6)
            velocity = state.J[rows] @ state.v
            a_star[rows] = -HOLD_KD * velocity - HOLD_KP * err
        return cs.buffers.lam_pinv @ a_star

    def _track_frames(
        self, cs: _ContactSet, phi: np.ndarray, t0: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(Φ', t₀'): the frame tasks with ``tracking_kp`` tracked by the torque map too.

        For the stacked rows of those tasks (frames that are not active contacts, masked
        axes, LOCAL_WORLD_ALIGNED), J_s, the measured frames are asked for
        a* = ẍ^d + K_d (ẋ^d − J_s ν) + K_p (x^d ⊖ x), the reference (x^d, ẋ^d, ẍ^d) being the
        task's own (what the kinematic stack tracks). With τ(f) = Φ f + t₀ the contacts'
        map, the frames' accelerations are ẍ_s = Λ_s τ + J_s M⁻¹ (J_cᵀ f − h) + J̇_s ν
        (Λ_s = J_s M⁻¹ B) = G f + g₀ + J̇_s ν. The correction τ' = τ + N_Λ P (a* − J̇_s ν −
        G f − g₀), P = W Aᵀ (A W Aᵀ + λ² I)⁻¹ with A = Λ_s N_Λ and W = M̄_a (as Λ⁺), meets
        them in the contacts' null space: the contacts' accelerations and the momentum rate
        (X f) are unchanged, and the posture keeps the directions the tasks leave. The result
        is still affine in f, so the QP (and its torque cost) sees the corrected map.
        """
        state, ctrl = cs.state, self.ctrl
        frames = {c.frame_id for c in state.contacts}
        tasks = [
            task
            for task in self.tasks.values()
            if task.tracking_kp is not None
            and task.reference is not None
            and task.frame_id not in frames
        ]
        if not tasks:
            return phi, t0
        model, data = state.model, state.data
        jac, rhs = [], []
        for task in tasks:
            fid, mask = task.frame_id, task.mask
            j_full = pin.getFrameJacobian(model, data, fid, _LWA)
            jdot_v = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).vector
            err = FrameTask.placement_error(task.reference, data.oMf[fid])
            a_star = (
                task.reference_acceleration
                + task.tracking_kd * (task.reference_velocity - j_full @ state.v)
                + task.tracking_kp * err
            )
            jac.append(j_full[mask])
            rhs.append((a_star - jdot_v)[mask])
        j_s, r = np.vstack(jac), np.concatenate(rhs)
        jm = j_s @ state.mass_matrix_inverse()
        lam_s = jm[:, ctrl._act_cols]
        null = cs.buffers.null
        a = lam_s @ null
        m_bar = state.block_diagonal()[0]
        w = m_bar if ctrl._all_actuated else m_bar[ctrl._act_grid]
        aw = a @ w
        gram = aw @ a.T
        gram.flat[:: gram.shape[0] + 1] += PINV_DAMPING
        gain = null @ solve_spd(gram, aw).T  # N_Λ P, (na, m)
        g = lam_s @ phi + jm @ state.J.T
        g0 = lam_s @ t0 - jm @ state.h
        return phi - gain @ g, t0 + gain @ (r - g0)

    def _angular_map(self, cs: _ContactSet) -> np.ndarray:
        """J_G^ω of the angular integral for the stance of ``cs``, at the present q^d.

        The ``default`` law's reference moves (postures, stances, frame tasks), and a map
        left at the q^d of an earlier stance or posture no longer gives that posture the
        closed loop linearized at it: iCub on the left foot with a tracked swing sole in the
        arms-wide yoga posture has max Re λ = +1.06 1/s with J_G^ω of the two-feet
        construction posture, +0.52 with that of the one-foot standing configuration, and
        −2.14 with J_G^ω at the posture; in YOGA++ the arms left q^d by up to 4.6 rad. The
        other laws keep the map of the stance's construction.
        """
        ref = self.ctrl._posture_reference
        if ref is None:
            return cs.angular_map
        momentum = feet_fixed_momentum_map(self.robot, ref.q, cs.contacts, self._map_data)
        cs.angular_map = momentum[3:]
        return cs.angular_map

    # ---------------------------------------------------------------- tick
    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """The controller's tick with the run-time stack (see the module docstring)."""
        import time

        ctrl = self.ctrl
        python = self._python_needed(t)
        if python:
            self.leave_kernel()
        elif self._active is not None and self._active.contacts == ctrl.contacts:
            return self._compute_compiled(t, q, v)
        start = time.perf_counter()
        q, v = self.robot.check_state(q, v)
        self._advance_schedule(t)
        if not python:
            self.leave_kernel()
            if self._enter_kernel(ctrl.contacts):
                return self._compute_compiled(t, q, v)
        contacts = ctrl.contacts
        ramping = any(tr.t_start <= t < tr.t_end for tr in self.transitions.values())
        cs = self._contact_set(contacts, ramping)
        ctrl.state, ctrl.qp = cs.state, cs.qp
        cs.state.update(q, v)
        for tr in self.transitions.values():
            if tr.kind == "remove" and tr.f_start is None and t >= tr.t_start:
                # a slack of f_min above the present f_z: the bound becomes active a few
                # ticks later, not at once (a degenerate start that proxsuite's warm start
                # misreads as infeasible)
                tr.f_start = max(self._normal_force(tr.name, cs.state), 0.0) + self._f_min
        bounds, blend = self._phase(t)
        without: _ContactSet | None = None
        if blend is not None:
            without = self._contact_set(tuple(c for c in contacts if c != blend[0]), False)
            without.state.update(q, v)
            s = blend[1]
            angular = (1.0 - s) * self._angular_map(cs) + s * self._angular_map(without)
        else:
            angular = self._angular_map(cs)
        ctrl.momentum_task.angular_map = angular
        self._move_nominal(t)
        t_dynamics = time.perf_counter()
        x_d, hdot_star = ctrl._momentum_rate_desired(cs.state, t)
        phi, t0, consistency = ctrl._torque_map(cs.state, q, v, cs.buffers)
        if bounds:
            t0 = t0 + self._foot_hold(cs, contacts, bounds)
        if consistency is None:
            phi, t0 = self._track_frames(cs, phi, t0)
        if blend is not None and without is not None:
            s = blend[1]
            phi_w, t0_w, consistency_w = ctrl._torque_map(without.state, q, v, without.buffers)
            if consistency_w is None:
                # a task on the blended contact's frame is tracked in the "without" map only:
                # its tracking fades in (remove) or out (add) with the blend
                phi_w, t0_w = self._track_frames(without, phi_w, t0_w)
            cols = np.concatenate(
                [np.arange(6 * k, 6 * k + 6) for k, c in enumerate(contacts) if c != blend[0]]
            )
            phi = (1.0 - s) * phi
            phi[:, cols] += s * phi_w
            t0 = (1.0 - s) * t0 + s * t0_w
        if bounds and not ctrl.welded:
            weights = np.zeros(6 * len(contacts))
            for k, name in enumerate(contacts):
                f_free = FREE_FACTOR * self.robot.mass * GRAVITY
                f_min, f_max = bounds.get(name, (self._f_min, f_free))
                cs.qp.set_normal_force_bounds(k, f_min, f_max)
                if name in bounds:
                    # f_x, f_y, τ_z, LOCAL_WORLD_ALIGNED (the soles are about level)
                    weights[[6 * k, 6 * k + 1, 6 * k + 3, 6 * k + 4, 6 * k + 5]] = (
                        UNLOAD_WEIGHT * self._unload[name]
                    )
            cs.qp.wrench_weights = weights
        t_assembly = time.perf_counter()
        return ctrl._finish_tick(
            phi,
            t0,
            consistency,
            cs.state,
            hdot_star,
            x_d,
            q,
            (start, t_dynamics, t_assembly),
            cs.buffers.null,
        )


class RuntimeChanges:
    """The run-time API of :class:`~wbc.controllers.MomentumBalanceController` (a mixin).

    Every method delegates to the controller's :class:`RuntimeStack`, made at the first call.
    """

    _runtime: RuntimeStack | None
    _posture_reference: Any
    law: str
    contacts: tuple[str, ...]

    # ------------------------------------------------- run-time tasks and contacts
    def _stack(self, what: str | None = None) -> RuntimeStack:
        """The run-time stack, made at the first change (module docstring: which tick runs)."""
        if what is not None and self._posture_reference is None:
            raise ConfigError(
                f"{what} shapes the default law's postural reference; this controller's law "
                f"is {self.law!r}"
            )
        if self._runtime is None:
            self._runtime = RuntimeStack(self)  # type: ignore[arg-type]
        return self._runtime

    def add_task(self, task: FrameTask, weight: float = 1.0, priority: int = 1) -> None:
        """Add a frame task to the reference's kinematic stack, while running.

        Its reference starts where q^d has the frame, at rest, and then follows the task's
        target through the task's PD filter (:mod:`wbc.tasks.frame_task`).

        Args:
            task: The task; its target must be set.
            weight: Row scale within its priority level (> 0).
            priority: Level (0: with the feet and the CoM; larger: in their null space).

        Raises:
            ConfigError: The target was never set, or the law is not ``default``.
            InvalidParameter: A task of that name exists, or a bad weight or priority.
        """
        self._stack("a frame task").add_task(task, weight, priority)

    def remove_task(self, name: str, transition_time: float = 0.5) -> None:
        """Remove the task ``name``, continuously.

        The directions it held go back to the nominal posture by minimum jerk over
        ``transition_time`` [s] (0: in one tick); a released foot is held where q^d has it.

        Raises:
            ChoiceError: No task of that name.
            InvalidParameter: transition_time < 0.
        """
        self._stack("a frame task").remove_task(name, transition_time)

    @property
    def tasks(self) -> dict[str, FrameTask]:
        """The frame tasks added at run time, name -> task (a new dict)."""
        return {} if self._runtime is None else dict(self._runtime.tasks)

    def set_posture(
        self,
        q_joints: dict[str, float] | np.ndarray,
        duration: float = 0.0,
        t: float | None = None,
    ) -> None:
        """Move the nominal posture of the ``default`` law's reference, by minimum jerk.

        Args:
            q_joints: Joint name -> angle [rad] (other joints unchanged), or the actuated
                joints' angles in model order, shape (na,).
            duration: Duration of the minimum-jerk motion [s] (0: at once, a step).
            t: Start [s] (None: the last tick's time).

        Raises:
            JointNotFound: Unknown joint.
            InvalidParameter: Wrong size, non-finite, outside the joint limits, or duration < 0.
            ConfigError: The law is not ``default``.
        """
        self._stack("set_posture").set_posture(q_joints, duration, t)

    def remove_contact(
        self, name: str, transition_time: float = 0.5, t: float | None = None
    ) -> None:
        """Let contact ``name`` leave over ``transition_time`` [s] from t (torques continuous).

        First half: its normal-force bounds ramp to zero (CoP and friction rows kept); second
        half: the torque map blends to the one without it; then it leaves the QP. 0: the
        abrupt switch. See :mod:`wbc.controllers.runtime_stack`.

        Raises:
            ContactNotFound: Not a declared contact.
            InvalidParameter: Not active, the last contact, another transition running, or
                transition_time < 0.
            ConfigError: Welded (bilateral) contacts.
        """
        self._stack().remove_contact(name, transition_time, t)

    def add_contact(self, name: str, transition_time: float = 0.5, t: float | None = None) -> None:
        """Bring contact ``name`` in over ``transition_time`` [s] from t (the reverse ramp).

        The contact's placement is taken where the postural reference q^d has it at t.

        Raises:
            ContactNotFound: Not a declared contact.
            InvalidParameter: Already active, another transition running, or
                transition_time < 0.
            ConfigError: Welded (bilateral) contacts.
        """
        self._stack().add_contact(name, transition_time, t)

    @property
    def active_contacts(self) -> tuple[str, ...]:
        """The contacts in the QP (ramping ones included)."""
        return self.contacts

    @property
    def contact_transitions(self) -> dict[str, tuple[str, float, float]]:
        """Scheduled or running transitions: name -> (``"add"|"remove"``, t_start, t_end)."""
        if self._runtime is None:
            return {}
        return {n: (tr.kind, tr.t_start, tr.t_end) for n, tr in self._runtime.transitions.items()}
