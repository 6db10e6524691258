"""A safety layer between a controller and the drives: saturation, rate limit, encoder spikes.

What the iCub team puts between its whole-body controllers and the joints' torque loops,
here as a wrapper of any controller with ``compute(t, q, v) -> τ`` (na,). Each control
period k, with dt the period and τ_{k−1} the layer's last *output*:

1. **Encoder-spike rejection.** The actuated 1-DoF joints' measured positions q_k are
   compared with q̂_{k−1}, the position the layer passed on at k−1 (the last good
   measurement, or its extrapolation after a spike). A joint with |q_k,j − q̂_{k−1,j}| > s_j
   (``encoder_spike`` s [rad]; a non-finite reading too) made a jump no real joint makes in
   one period: the tick is a *spike*, and the controller is given instead the last good
   measurement (q_g, q̇_g, taken n periods ago) extrapolated with its velocity,
   q̂_k = q_g + n dt q̇_g, q̇̂_k = q̇_g, on the actuated joints (the base estimate is another
   sensor and is passed as measured). The default threshold is
   s_j = :data:`SPIKE_FACTOR` × q̇_max,j × dt (the URDF velocity limit; a joint without a
   finite positive limit is not checked). The first measurement is taken as good (there is
   nothing to compare it with).
2. **Stop.** More than ``max_spike_ticks`` consecutive spikes, or a non-finite torque from
   the controller, latch a stop: from then on the controller is no longer called and the
   output is the *safe torque* τ = sat(−K_d q̇) (``stop_damping`` K_d [N·m·s/rad], q̇ the
   measured actuated joint velocities, a non-finite one taken as 0, sat the URDF effort
   limits). Why damping: the stop is called because the joint positions can no longer be
   trusted, so a position hold (what a "stop" usually means) would servo on the faulty
   readings; zero torque lets the robot drop at free-fall speed. A damping torque needs
   only the velocity and only removes energy: it is what a powered-down joint whose motor
   windings are short-circuited (the drives' braking mode) does, so the robot folds slowly.
3. **Torque saturation** at the URDF effort limits L (``robot.torque_limits``; a limit that
   is not finite and positive is none): a = clip(u, −L, L).
4. **Torque-rate limit** relative to the last output (``torque_rate_limit`` r [N·m/s]):
   τ_k = clip(a, τ_{k−1} − r dt, τ_{k−1} + r dt). τ_{k−1} is within the limits, so τ_k is in
   both boxes. The first tick has no previous output (the layer cannot know what the
   drives hold) and is only saturated. The stop's safe torque is not rate limited: a stop
   is a deliberate step.

A step of height h in the command thus reaches the output as a ramp of slope r, reaching
h after ⌈h / (r dt)⌉ periods. Every event is counted in :class:`SafetyStatus`. With the
settings "off" (:meth:`SafetyLayer.off`) a finite command passes through bit for bit; a
non-finite one still stops (a controller never returns non-finite torques).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import InvalidParameter, require_integer, require_positive
from ..model.robot import Robot
from .wrapper import ControllerWrapper

SPIKE_FACTOR = 2.0
"""Default spike threshold s_j = SPIKE_FACTOR × q̇_max,j × dt [-]: at its velocity limit a
joint moves q̇_max dt in one period; a sample arriving one period late (jitter) makes that
two periods' motion in one difference, hence 2. A larger jump is not motion."""
DEFAULT_MAX_SPIKE_TICKS = 5
"""Consecutive spikes tolerated before the stop. Over n extrapolated periods the position
error grows as ½ |q̈| (n dt)²: 1.25e-3 rad for n = 5 at dt = 1 ms and |q̈| = 100 rad/s², the
order of an encoder's noise; beyond that the controller is flying blind."""
DEFAULT_STOP_DAMPING = 1.0
"""K_d of the stop's safe torque [N·m·s/rad] (a setting, not a measured motor constant)."""

STOP_SPIKES = "encoder_spikes"
"""Stop reason: more than ``max_spike_ticks`` consecutive encoder spikes."""
STOP_NONFINITE = "nonfinite_torque"
"""Stop reason: the controller returned a non-finite torque."""


def _per_joint(name: str, value: Any, na: int) -> np.ndarray:
    """A scalar or (na,) setting as an (na,) array of non-negative numbers (inf allowed)."""
    arr = np.asarray(value, dtype=float)
    if isinstance(value, bool) or arr.ndim > 1 or (arr.ndim == 1 and arr.size != na):
        raise InvalidParameter(name, value, f"must be a scalar or {na} numbers")
    if np.isnan(arr).any() or (arr < 0).any():
        raise InvalidParameter(name, value, "must be >= 0 (inf: off)")
    return np.broadcast_to(arr, (na,)).astype(float)


@dataclass(frozen=True)
class SafetyLayer:
    """Settings of a :class:`SafeController` (defaults: saturation and spike check on).

    Attributes:
        torque_rate_limit: r [N·m/s], scalar or per actuated joint, shape (na,); ``inf``
            (the default): no rate limit.
        saturate: Clip the torques at the URDF effort limits (``robot.torque_limits``).
        encoder_spike: Spike threshold s on |q_k − q̂_{k−1}| [rad], scalar or shape (na,);
            None (the default): :data:`SPIKE_FACTOR` × velocity limit × dt; ``inf``: off.
        max_spike_ticks: Consecutive spike ticks tolerated; one more latches the stop.
        stop_damping: K_d of the safe torque after a stop [N·m·s/rad], scalar or (na,).
    """

    torque_rate_limit: float | tuple[float, ...] = math.inf
    saturate: bool = True
    encoder_spike: float | tuple[float, ...] | None = None
    max_spike_ticks: int = DEFAULT_MAX_SPIKE_TICKS
    stop_damping: float | tuple[float, ...] = DEFAULT_STOP_DAMPING

    def __post_init__(self) -> None:
        for name in ("torque_rate_limit", "encoder_spike", "stop_damping"):
            value = getattr(self, name)
            if value is None:
                continue
            arr = np.asarray(value, dtype=float) if not isinstance(value, bool) else None
            if arr is None or arr.ndim > 1 or np.isnan(arr).any() or (arr < 0).any():
                raise InvalidParameter(name, value, "must be a number >= 0 or a list of them")
            if arr.ndim == 1:  # hashable, as a frozen dataclass should be
                object.__setattr__(self, name, tuple(float(x) for x in arr))
            else:
                object.__setattr__(self, name, float(arr))
        if not isinstance(self.saturate, bool):
            raise InvalidParameter("saturate", self.saturate, "must be true or false")
        require_integer("max_spike_ticks", self.max_spike_ticks, low=0)

    @classmethod
    def off(cls) -> SafetyLayer:
        """Every setting off: finite torques pass through unchanged."""
        return cls(torque_rate_limit=math.inf, saturate=False, encoder_spike=math.inf)


@dataclass(frozen=True)
class SafetyStatus:
    """What the safety layer did, after one tick.

    Attributes:
        controller: The wrapped controller's ``status`` (None when it has none); after a
            stop, that of the last tick it computed.
        q: Configuration the wrapped controller was given for ``controller``, shape (nq,)
            (the measurement, or its extrapolation on a spike tick).
        v: The velocity it was given, shape (nv,).
        spike: This tick was an encoder spike.
        stopped: The stop is latched (this tick's torque is the safe torque).
        stop_reason: :data:`STOP_SPIKES`, :data:`STOP_NONFINITE`, or ``""``.
        stop_tick: Index of the tick at which the stop latched (0 = first call), or None.
        stop_time: Time of that tick [s], or None.
        torque_saturated_ticks: Ticks at which a joint was clipped at its effort limit.
        rate_limited_ticks: Ticks at which a joint was limited by the torque rate.
        spike_ticks: Encoder-spike ticks.
        nonfinite_ticks: Ticks at which the controller returned a non-finite torque.
        ticks: Ticks computed so far.
    """

    controller: Any
    q: np.ndarray
    v: np.ndarray
    spike: bool
    stopped: bool
    stop_reason: str
    stop_tick: int | None
    stop_time: float | None
    torque_saturated_ticks: int
    rate_limited_ticks: int
    spike_ticks: int
    nonfinite_ticks: int
    ticks: int


class SafeController(ControllerWrapper):
    """A controller behind a :class:`SafetyLayer` (module docstring: the order of the steps).

    Args:
        controller: Any object with ``compute(t, q, v) -> τ`` (na,) [N·m] (and optionally
            ``status``), e.g. :func:`wbc.momentum_balance`.
        robot: The robot the torques drive (its ``torque_limits``, velocity limits and
            actuated joints); q and v are this robot's, shapes (nq,), (nv,).
        dt: Control period [s] (one ``compute`` per period).
        layer: The settings (default :class:`SafetyLayer`'s).

    Raises:
        InvalidParameter: dt not a positive number; a per-joint setting of the wrong size.
    """

    def __init__(
        self, controller: Any, robot: Robot, dt: float, layer: SafetyLayer | None = None
    ) -> None:
        self.controller = controller
        self.robot = robot
        self.dt = require_positive("dt", dt)
        self.layer = layer if layer is not None else SafetyLayer()
        na, model, lay = robot.na, robot.model, self.layer
        limits = np.asarray(robot.torque_limits, dtype=float).copy()
        limits[~np.isfinite(limits) | (limits <= 0)] = np.inf
        #: Effort limits L applied, shape (na,) [N·m] (inf: none, or saturation off).
        self.torque_limits = limits if lay.saturate else np.full(na, np.inf)
        self._limits = limits  # the safe torque stays within the URDF limits in any case
        #: r dt per joint, shape (na,) [N·m] (inf: no limit).
        self.rate_step = _per_joint("torque_rate_limit", lay.torque_rate_limit, na) * self.dt
        self.stop_damping = _per_joint("stop_damping", lay.stop_damping, na)
        iq, iv = np.asarray(robot.actuated_q), np.asarray(robot.actuated_v)
        one_dof = np.array(
            [model.joints[robot.joint_id(n)].nq == 1 for n in robot.actuated_joints]
        )
        if lay.encoder_spike is None:
            vmax = np.asarray(model.velocityLimit, dtype=float)[iv]
            vmax = np.where(np.isfinite(vmax) & (vmax > 0), vmax, np.inf)
            threshold = SPIKE_FACTOR * vmax * self.dt
        else:
            threshold = _per_joint("encoder_spike", lay.encoder_spike, na)
        threshold = np.where(one_dof, threshold, np.inf)  # only 1-DoF joints: q and q̇ align
        checked = np.isfinite(threshold)
        #: Spike thresholds of the checked joints [rad], with their q and v indices.
        self.spike_threshold = threshold[checked]
        self._iq, self._iv = iq[checked], iv[checked]
        self._va = np.asarray(robot.actuated_v)
        self.reset()

    def reset(self) -> None:
        """Forget the history: no last output, no last good measurement, no stop."""
        self._last_tau: np.ndarray | None = None
        self._good: tuple[np.ndarray, np.ndarray] | None = None  # (q_j, q̇_j) last good
        self._q_passed: np.ndarray | None = None  # q̂_{k-1} on the checked joints
        self._since_good = 0
        self._run = 0  # consecutive spikes
        self._k = 0
        self._counts = {"saturated": 0, "rate": 0, "spikes": 0, "nonfinite": 0}
        self._stop: tuple[str, int, float] | None = None
        self._status: SafetyStatus | None = None

    @property
    def stopped(self) -> bool:
        """The stop is latched."""
        return self._stop is not None

    @property
    def status(self) -> SafetyStatus | None:
        """The :class:`SafetyStatus` of the last tick (None before the first)."""
        return self._status

    def _latch(self, reason: str, t: float) -> None:
        if self._stop is None:
            self._stop = (reason, self._k, t)

    def _check_encoders(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, bool]:
        """(q, v) to give the controller, and whether this tick is a spike."""
        iq, iv = self._iq, self._iv
        if not iq.size:
            return q, v, False
        qj = q[iq]
        good, passed = self._good, self._q_passed
        spike = False  # the first measurement: nothing to compare it with
        if good is not None and passed is not None:
            jump = np.abs(qj - passed)
            spike = bool(np.any(~(jump <= self.spike_threshold)))  # NaN is a spike too
        if good is None or passed is None or not spike:
            self._good = (qj.copy(), v[iv].copy())
            self._since_good = 0
            self._q_passed = qj.copy()
            self._run = 0
            return q, v, False
        self._since_good += 1
        self._run += 1
        q_good, v_good = good
        q, v = q.copy(), v.copy()
        q[iq] = q_good + self._since_good * self.dt * v_good
        v[iv] = v_good
        self._q_passed = q[iq].copy()
        return q, v, True

    def _safe_torque(self, v: np.ndarray) -> np.ndarray:
        qdot = np.asarray(v, dtype=float)[self._va]
        qdot = np.where(np.isfinite(qdot), qdot, 0.0)
        return np.clip(-self.stop_damping * qdot, -self._limits, self._limits)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Safe actuator torques at time t, shape (na,) [N·m], always finite.

        Args:
            t: Time [s].
            q: Measured configuration, shape (nq,).
            v: Measured velocity, shape (nv,) (base twist in the LOCAL frame).
        """
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        counts = self._counts
        spike = False
        inner_status = self._status.controller if self._status is not None else None
        q_used = self._status.q if self._status is not None else q
        v_used = self._status.v if self._status is not None else v
        tau: np.ndarray | None = None
        if self._stop is None:
            q_c, v_c, spike = self._check_encoders(q, v)
            counts["spikes"] += spike
            if self._run > self.layer.max_spike_ticks:
                self._latch(STOP_SPIKES, t)
            else:
                u = np.array(self.controller.compute(t, q_c, v_c), dtype=float)
                inner_status = getattr(self.controller, "status", None)
                q_used, v_used = q_c, v_c
                if not np.isfinite(u).all():
                    counts["nonfinite"] += 1
                    self._latch(STOP_NONFINITE, t)
                else:
                    tau = self._limit(u)
        if tau is None:
            tau = self._safe_torque(v)
        self._last_tau = tau
        stop = self._stop
        self._status = SafetyStatus(
            controller=inner_status,
            q=q_used,
            v=v_used,
            spike=spike,
            stopped=stop is not None,
            stop_reason=stop[0] if stop else "",
            stop_tick=stop[1] if stop else None,
            stop_time=stop[2] if stop else None,
            torque_saturated_ticks=counts["saturated"],
            rate_limited_ticks=counts["rate"],
            spike_ticks=counts["spikes"],
            nonfinite_ticks=counts["nonfinite"],
            ticks=self._k + 1,
        )
        self._k += 1
        return tau

    def _limit(self, u: np.ndarray) -> np.ndarray:
        """Saturation, then the rate limit around the last output (finite u, shape (na,))."""
        limits = self.torque_limits
        a = np.clip(u, -limits, limits)
        if not np.array_equal(a, u):
            self._counts["saturated"] += 1
        last = self._last_tau
        if last is None:
            return a
        tau = np.clip(a, last - self.rate_step, last + self.rate_step)
        if not np.array_equal(tau, a):
            self._counts["rate"] += 1
        return tau

    def __repr__(self) -> str:
        return f"SafeController(layer={self.layer!r}, controller={self.controller!r})"
