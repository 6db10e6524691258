"""A frame task of the kinematic reference stack: position and/or orientation of any frame.

A :class:`FrameTask` does not ask the robot for an acceleration. It shapes the *reference*
q^d(t) of the stable law (the ``default`` law's postural reference, solved every tick by
:class:`wbc.model.inverse_kinematics.GaussNewtonIK` together with the feet and the CoM): the
frame's reference placement x^d(t) follows the user's target x*(t) through the PD filter

    ẍ^d = a* + K_d (v* − ẋ^d) + K_p (x* ⊖ x^d),

(run on the error e = x* ⊖ x^d once per controller tick, semi-implicit Euler, rotations by
the exponential map; :meth:`FrameTask.advance`), and the kinematic stack puts the frame of
q^d at x^d. Every quantity is
LOCAL_WORLD_ALIGNED, linear rows first: [p; θ] with θ = log₃(R* R^dᵀ). With the feed-forward
(v*, a*) of a target that moves consistently and x^d started on it, x^d follows x* exactly
(up to the integration); the gains set how a target that jumps is joined (critically
damped by default, K_d = 2 √K_p). Since q^d(t) is a function of time only (never of the
measured state), the closed loop keeps the stable law's structure (see the README).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from ..exceptions import ConfigError, InvalidGain, InvalidParameter, require_number
from ..model.robot import Robot
from ..model.workspace import PinocchioWorkspace

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
MASKS = {
    "xyz": (True, True, True, False, False, False),
    "rpy": (False, False, False, True, True, True),
    "all": (True,) * 6,
}
"""Named masks: rows of [linear; angular], LOCAL_WORLD_ALIGNED."""


def parse_mask(mask: str | Sequence[bool]) -> np.ndarray:
    """The 6 row flags of ``mask`` (a name of :data:`MASKS` or 6 bools), shape (6,).

    Raises:
        InvalidParameter: Not a known name, not 6 bools, or no axis selected.
    """
    if isinstance(mask, str):
        if mask not in MASKS:
            raise InvalidParameter("mask", mask, f"choose one of {sorted(MASKS)} or 6 bools")
        return np.array(MASKS[mask], dtype=bool)
    flags = list(mask) if isinstance(mask, Sequence | np.ndarray) else None
    if (
        flags is None
        or len(flags) != 6
        or not all(isinstance(f, bool | np.bool_) for f in flags)
        or not any(flags)
    ):
        raise InvalidParameter(
            "mask", mask, "must be 'xyz', 'rpy', 'all' or 6 bools [lin; ang], one True at least"
        )
    return np.array(flags, dtype=bool)


def _gain(name: str, value: float) -> float:
    try:
        x = require_number(name, value)
    except InvalidParameter as err:
        raise InvalidGain(name, value, "must be a finite number >= 0") from err
    if x < 0:
        raise InvalidGain(name, value, "must be >= 0")
    return x


class FrameTask(PinocchioWorkspace):
    """A frame's placement (masked axes) in the kinematic reference stack.

    Args:
        robot: The robot.
        frame: Name of any frame of the model.
        mask: ``"xyz"`` (position), ``"rpy"`` (orientation), ``"all"``, or 6 bools over
            [linear; angular] LOCAL_WORLD_ALIGNED axes.
        kp: K_p of the reference filter [1/s²], ≥ 0.
        kd: K_d [1/s], ≥ 0; None: critically damped, 2 √K_p.
        name: The task's name in the controller (default: ``frame``).
        tracking_kp: K_p [1/s²] of the task's tracking at the dynamic level too (None, the
            default: the task shapes the reference q^d only). With it the controller's torque
            map asks the *measured* frame for ẍ = ẍ^d + K_d (ẋ^d − ẋ) + K_p (x^d ⊖ x) in
            the null space of the contacts, above the posture
            (:meth:`wbc.controllers.runtime_stack.RuntimeStack.compute`).
        tracking_kd: Its K_d [1/s]; None: critically damped, 2 √K_p.

    Attributes:
        dim: Number of selected rows.
        weight: Row scale within its priority level (set by the controller's ``add_task``).
        priority: Level, 0 first (set by ``add_task``; the feet and CoM are level 0).

    Raises:
        FrameNotFound: Unknown frame.
        InvalidParameter: Bad mask or name.
        InvalidGain: Negative or non-finite gains.
    """

    def __init__(
        self,
        robot: Robot,
        frame: str,
        mask: str | Sequence[bool] = "all",
        kp: float = 100.0,
        kd: float | None = None,
        name: str | None = None,
        tracking_kp: float | None = None,
        tracking_kd: float | None = None,
    ) -> None:
        self.robot = robot
        self.frame = frame
        self.frame_id = robot.frame_id(frame)
        self.mask = parse_mask(mask)
        self.dim = int(self.mask.sum())
        self.kp = _gain("kp", kp)
        self.kd = 2.0 * math.sqrt(self.kp) if kd is None else _gain("kd", kd)
        self.tracking_kp = None if tracking_kp is None else _gain("tracking_kp", tracking_kp)
        if tracking_kd is not None and tracking_kp is None:
            raise InvalidParameter("tracking_kd", tracking_kd, "needs tracking_kp")
        self.tracking_kd = (
            None
            if self.tracking_kp is None
            else 2.0 * math.sqrt(self.tracking_kp)
            if tracking_kd is None
            else _gain("tracking_kd", tracking_kd)
        )
        if name is None:
            name = frame
        if not isinstance(name, str) or not name:
            raise InvalidParameter("name", name, "must be a non-empty string")
        self.name = name
        self.weight = 1.0
        self.priority = 1
        self._target: pin.SE3 | None = None
        self._target_velocity = np.zeros(6)
        self._target_acceleration = np.zeros(6)
        # reference state of the filter (x^d, ẋ^d, ẍ^d), LWA
        self._reference: pin.SE3 | None = None
        self._reference_velocity = np.zeros(6)
        self._reference_acceleration = np.zeros(6)
        # the compiled tick that runs the filter (kernel, index), and the target it has
        self._remote: tuple[Any, int] | None = None
        self._target_version = 0
        self._pushed_version = -1
        self._error = np.zeros(6)
        self._error_rate = np.zeros(6)
        self._last: tuple[pin.SE3, np.ndarray, np.ndarray] = (
            pin.SE3.Identity(),
            *np.zeros((2, 6)),
        )
        self._data = robot.model.createData()

    # ------------------------------------------------------------------ target
    def set_target(
        self,
        placement: pin.SE3,
        velocity: np.ndarray | Sequence[float] | None = None,
        acceleration: np.ndarray | Sequence[float] | None = None,
    ) -> None:
        """Set the target x* (world frame) and its feed-forward (v*, a*), LWA, shapes (6,).

        Raises:
            InvalidParameter: Not an SE3, or feed-forward not 6 finite numbers.
        """
        if not isinstance(placement, pin.SE3):
            raise InvalidParameter("placement", placement, "must be a pinocchio.SE3")
        if not (np.isfinite(placement.homogeneous).all()):
            raise InvalidParameter("placement", placement, "must be finite")
        self._target = placement.copy()
        self._target_velocity = self._twist("velocity", velocity)
        self._target_acceleration = self._twist("acceleration", acceleration)
        self._target_version += 1

    @staticmethod
    def _twist(name: str, value: object) -> np.ndarray:
        if value is None:
            return np.zeros(6)
        try:
            arr = np.asarray(value, dtype=float).reshape(-1)
        except (TypeError, ValueError) as err:
            raise InvalidParameter(name, value, "must be 6 numbers [lin; ang]") from err
        if arr.shape != (6,) or not np.isfinite(arr).all():
            raise InvalidParameter(name, value, "must be 6 finite numbers [lin; ang]")
        return arr

    @property
    def target(self) -> pin.SE3:
        """The target placement x* (a copy).

        Raises:
            ConfigError: The target was never set.
        """
        return self._require_target().copy()

    def _require_target(self) -> pin.SE3:
        if self._target is None:
            raise ConfigError(f"frame task {self.name!r}: set_target() was never called")
        return self._target

    # --------------------------------------------------------- reference filter
    @property
    def reference(self) -> pin.SE3 | None:
        """The reference x^d the kinematic stack puts the frame at (world).

        None before the task is added to a controller.
        """
        self._pull()
        return self._reference

    @property
    def reference_velocity(self) -> np.ndarray:
        """ẋ^d, LOCAL_WORLD_ALIGNED [lin; ang], shape (6,) [m/s, rad/s]."""
        self._pull()
        return self._reference_velocity

    @property
    def reference_acceleration(self) -> np.ndarray:
        """ẍ^d, LOCAL_WORLD_ALIGNED [lin; ang], shape (6,) [m/s², rad/s²]."""
        self._pull()
        return self._reference_acceleration

    def _filter_state(self) -> tuple[Any, ...]:
        """(x^d, ẋ^d, ẍ^d, e, ė, x*_prev, v*_prev, a*_prev): the filter's whole state."""
        return (
            self._reference,
            self._reference_velocity,
            self._reference_acceleration,
            self._error,
            self._error_rate,
            *self._last,
        )

    def _bind(self, kernel: Any, index: int) -> None:
        """Hand the filter to a compiled tick (its task ``index``); it runs there from now."""
        kernel.set_task_state(index, *self._filter_state())
        self._remote = (kernel, index)
        self._push_target()

    def _push_target(self) -> None:
        """Give the compiled tick the target now set."""
        if self._remote is None:  # pragma: no cover - callers check
            return
        kernel, index = self._remote
        kernel.set_task_target(
            index, self._require_target(), self._target_velocity, self._target_acceleration
        )
        self._pushed_version = self._target_version

    def _pull(self) -> None:
        """Refresh the Python copy of the filter from the compiled tick that runs it."""
        if self._remote is None:
            return
        kernel, index = self._remote
        ref, ref_v, ref_a, e, de, last_x, last_v, last_a = kernel.task_state(index)
        self._reference = ref
        self._reference_velocity[:] = ref_v
        self._reference_acceleration[:] = ref_a
        self._error[:] = e
        self._error_rate[:] = de
        self._last = (last_x, np.array(last_v, dtype=float), np.array(last_a, dtype=float))

    def _unbind(self, pull: bool) -> None:
        """Take the filter back from the compiled tick (its state with ``pull``)."""
        if pull:
            self._pull()
        self._remote = None

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/copy support: the filter's state, without the compiled tick's handle."""
        self._pull()
        state = super().__getstate__()
        state["_remote"] = None
        return state

    def start(self, placement: pin.SE3) -> None:
        """Start the reference at ``placement``, at rest (where q^d has the frame)."""
        target = self._require_target()
        self._remote = None
        self._reference = placement.copy()
        self._reference_velocity[:] = 0.0
        self._reference_acceleration[:] = 0.0
        self._error = self.placement_error(target, placement)
        self._error_rate = self._target_velocity.copy()
        self._last = (
            target.copy(),
            self._target_velocity.copy(),
            self._target_acceleration.copy(),
        )

    def advance(self, dt: float) -> None:
        """Move the reference by dt [s] toward the target now set.

        The filter runs on the error e = x* ⊖ x^d: ë = −K_d ė − K_p e (semi-implicit Euler),
        x^d = x* ⊖ e, ẋ^d = v* − ė, ẍ^d = a* − ë. The part of the target's motion that its
        last feed-forward predicted, x*_prev ⊕ (v* dt + a* dt²/2), is followed exactly; the
        rest (a retarget, a jump) enters e, so x^d stays continuous and joins the target
        through the PD dynamics.
        """
        target = self._require_target()
        if self._reference is None:
            raise ConfigError(f"frame task {self.name!r} is not in a controller")
        if dt <= 0.0:
            return
        x_prev, v_prev, a_prev = self._last
        predicted = pin.SE3(
            pin.exp3(dt * v_prev[3:] + 0.5 * dt * dt * a_prev[3:]) @ x_prev.rotation,
            x_prev.translation + dt * v_prev[:3] + 0.5 * dt * dt * a_prev[:3],
        )
        e, de = self._error, self._error_rate
        dde = -self.kd * de - self.kp * e
        de += dt * dde
        # the unpredicted part of the target's motion: its position enters e now, its
        # velocity enters ė from now on (so x^d and ẋ^d stay continuous)
        e += self.placement_error(target, predicted) + dt * de
        de += self._target_velocity - (v_prev + dt * a_prev)
        self._reference.translation = target.translation - e[:3]
        self._reference.rotation = pin.exp3(-e[3:]) @ target.rotation
        self._reference_velocity[:] = self._target_velocity - de
        self._reference_acceleration[:] = self._target_acceleration - dde
        self._last = (
            target.copy(),
            self._target_velocity.copy(),
            self._target_acceleration.copy(),
        )

    @staticmethod
    def placement_error(a: pin.SE3, b: pin.SE3) -> np.ndarray:
        """The difference a ⊖ b = [p_a − p_b; log₃(R_a R_bᵀ)], world axes, (6,) [m, rad]."""
        out = np.empty(6)
        out[:3] = a.translation - b.translation
        out[3:] = pin.log3(a.rotation @ b.rotation.T)
        return out

    # ------------------------------------------------------- kinematic residual
    def compute(self, model: pin.Model, data: pin.Data, err: np.ndarray, jac: np.ndarray) -> None:
        """The stack's residual e = mask(x(q) ⊖ x^d) (dim,) and J (dim, nv), from ``data``."""
        ref = self._reference if self._reference is not None else self._require_target()
        placement = data.oMf[self.frame_id]
        err[:] = self.placement_error(placement, ref)[self.mask]
        jac[:] = pin.getFrameJacobian(model, data, self.frame_id, _LWA)[self.mask]

    def error(self, q: np.ndarray) -> np.ndarray:
        """mask(x(q) ⊖ x*): the frame of q against the target, shape (dim,) [m, rad].

        Raises:
            ConfigError: The target was never set.
        """
        target = self._require_target()
        q, _ = self.robot.check_state(q)
        pin.framesForwardKinematics(self.robot.model, self._data, q)
        return self.placement_error(self._data.oMf[self.frame_id], target)[self.mask]

    def jacobian(self, q: np.ndarray) -> np.ndarray:
        """The selected rows of the frame's LWA Jacobian at q, shape (dim, nv)."""
        q, _ = self.robot.check_state(q)
        model, data = self.robot.model, self._data
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        return pin.getFrameJacobian(model, data, self.frame_id, _LWA)[self.mask]

    def __repr__(self) -> str:
        axes = "".join("xyzXYZ"[i] if m else "-" for i, m in enumerate(self.mask))
        return (
            f"FrameTask(name={self.name!r}, frame={self.frame!r}, mask={axes!r}, "
            f"kp={self.kp:g}, kd={self.kd:g}, weight={self.weight:g}, priority={self.priority})"
        )
