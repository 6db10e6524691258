"""Joint position and velocity limits kept in discrete time, as bounds on joint accelerations.

After the ideas of A. Del Prete, "Joint Position and Velocity Bounds in Discrete-Time
Acceleration/Torque Control of Robot Manipulators", IEEE RA-L 3(1), 2018: a controller that
holds the joint acceleration a constant over a control period dt moves each joint as

    q⁺ = q + dt q̇ + dt²/2 a,        q̇⁺ = q̇ + dt a,

and bounding only q⁺ and q̇⁺ is not enough: a joint that arrives fast can be inside its range
at the next tick yet unable to stop before the limit with the accelerations |a| ≤ a_max it
has. Per joint, the bounds [a_lo, a_hi] here are the intersection of

1. the acceleration bound, |a| ≤ a_max;
2. the position limits, q_min ≤ q⁺ ≤ q_max;
3. the velocity limit, |q̇⁺| ≤ q̇_max;
4. viability: the next state can still stop before either position limit, in discrete time,
   with |a| ≤ a_max. Towards the upper limit (q̇ > 0) the condition used is

       q + q̇ dt/2 + q̇² / (2 a_max) ≤ q_max,

   the continuous-time braking distance q̇²/(2 a_max) plus q̇ dt/2, which covers the last,
   partial period of a stop in discrete time. It is invariant: from a state that meets it,
   braking at a = −a_max (or a = −q̇/dt, which stops the joint in one period, when
   q̇ < a_max dt) reaches a next state that meets it again, inside every limit. On the next
   velocity w = q̇⁺ ≥ 0 the condition reads w dt + w²/(2 a_max) ≤ D with
   D = q_max − q − q̇ dt/2, so

       w ≤ w*(D) = 2 a_max D / (a_max dt + √(a_max² dt² + 2 a_max D))      (D ≥ 0),

   i.e. a ≤ (w* − q̇)/dt. The lower limit is the mirror image. Where D < 0 (the state
   itself is not viable) w* = 0 and the position bound 2 is the tighter one.

From a viable state (inside both position limits, |q̇| ≤ q̇_max, and meeting 4 for both
limits) the intersection is never empty: it contains the braking acceleration above. From a
state that is not viable (started outside a limit, or arriving too fast) it can be empty; the
bounds returned are then the single acceleration in [−a_max, a_max] nearest the middle of the
empty interval (a_lo + a_hi)/2, which is the acceleration within the joint's capability that
exceeds the two conflicting bounds by the least (both by the same amount, unless a_max clips
it): a joint beyond its upper limit is pushed back at −a_max (or less, when that is enough).
:attr:`AccelerationBounds.gap` reports how empty the interval was (0 where consistent).

Joints without a finite range (lower ≥ upper, or an infinite bound) get no position or
viability bound, joints without a finite positive velocity limit no velocity bound; the
acceleration bound always applies, so every bound returned is finite.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter
from ..model.robot import Robot

DEFAULT_ACCELERATION_LIMIT = 50.0
"""Default a_max [rad/s²]: what a joint may use to brake before its limits (every joint).

A fraction of what the actuators can give: on iCub standing on both feet, τ_max,j / M̄_jj
(the torque limit over the joint's diagonal entry of Lemma 1's M̄_j, base free) is at
least 237 rad/s² (torso pitch; ≥ 269 for the legs, ≥ 1300 for the arms), so braking at a
fifth of it leaves most of the torque to gravity, balance and the coupling between joints.
The braking distance from 1 rad/s is then 1 cm of joint travel (q̇²/(2 a_max)) plus q̇ dt/2.
"""


@dataclass(frozen=True)
class AccelerationBounds:
    """Per-joint bounds a_lo ≤ a ≤ a_hi on the joint accelerations of the next period.

    Attributes:
        lower: a_lo, shape (n,) [rad/s²].
        upper: a_hi, shape (n,) [rad/s²], with ``lower <= upper`` everywhere.
        gap: How far the intersection was from consistent, max(a_lo − a_hi, 0) before the
            rule of the module docstring, shape (n,) [rad/s²]; 0 for a viable state.
    """

    lower: np.ndarray
    upper: np.ndarray
    gap: np.ndarray

    @property
    def consistent(self) -> bool:
        """True when no joint needed the rule for an empty interval."""
        return not bool(np.any(self.gap > 0.0))


def _as_array(name: str, value: ArrayLike, n: int) -> np.ndarray:
    arr = np.broadcast_to(np.asarray(value, dtype=float), (n,)).copy()
    if np.isnan(arr).any():
        raise InvalidParameter(name, value, "must not be NaN")
    return arr


NO_LIMIT = 1e100
"""Stands for a missing position or velocity limit inside the computation [rad, rad/s]: every
bound it gives is far beyond a_max, and it stays finite (an infinite distance would make the
stopping velocity inf/inf)."""


def _stop_velocity(distance: np.ndarray, a_max: np.ndarray, dt: float) -> np.ndarray:
    """w*(D): the largest next velocity [rad/s] from which the joint stops within D [rad].

    The root of w dt + w²/(2 a_max) = max(D, 0), in the form without cancellation.
    """
    d = np.maximum(distance, 0.0)
    ad = a_max * dt
    return 2.0 * a_max * d / (ad + np.sqrt(ad * ad + 2.0 * a_max * d))


def _bounds(
    q: np.ndarray,
    v: np.ndarray,
    q_min: np.ndarray,
    q_max: np.ndarray,
    v_max: np.ndarray,
    a_max: np.ndarray,
    dt: float,
) -> AccelerationBounds:
    """The bounds, from checked arrays of shape (n,) with every limit finite (NO_LIMIT)."""
    drift = q + dt * v  # q⁺ at a = 0
    half = q + 0.5 * dt * v
    # 1. |a| ≤ a_max; 2. position: q_min ≤ drift + dt²/2 a ≤ q_max
    upper = np.minimum(a_max, 2.0 * (q_max - drift) / (dt * dt))
    lower = np.maximum(-a_max, 2.0 * (q_min - drift) / (dt * dt))
    # 3. velocity: −v_max ≤ q̇ + dt a ≤ v_max
    np.minimum(upper, (v_max - v) / dt, out=upper)
    np.maximum(lower, (-v_max - v) / dt, out=lower)
    # 4. viability: q̇⁺ ≤ w*(q_max − q − q̇ dt/2), q̇⁺ ≥ −w*(q − q_min + q̇ dt/2)
    np.minimum(upper, (_stop_velocity(q_max - half, a_max, dt) - v) / dt, out=upper)
    np.maximum(lower, (-_stop_velocity(half - q_min, a_max, dt) - v) / dt, out=lower)
    gap = np.maximum(lower - upper, 0.0)
    empty = gap > 0.0
    if empty.any():
        middle = np.clip(0.5 * (lower[empty] + upper[empty]), -a_max[empty], a_max[empty])
        lower[empty] = middle
        upper[empty] = middle
    return AccelerationBounds(lower, upper, gap)


def _checked_limits(
    n: int, q_min: ArrayLike, q_max: ArrayLike, v_max: ArrayLike, a_max: ArrayLike
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(q_min, q_max, v_max, a_max) of shape (n,), missing limits as ±NO_LIMIT."""
    try:
        lo_q, hi_q = _as_array("q_min", q_min, n), _as_array("q_max", q_max, n)
        vmax, amax = _as_array("v_max", v_max, n), _as_array("a_max", a_max, n)
    except InvalidParameter:
        raise
    except ValueError as err:
        raise InvalidParameter("limits", str(err), f"must broadcast to shape ({n},)") from err
    if not (np.isfinite(amax).all() and (amax > 0).all()):
        raise InvalidParameter("a_max", a_max, "must be finite and > 0")
    ranged = np.isfinite(lo_q) & np.isfinite(hi_q) & (hi_q > lo_q)
    lo_q = np.where(ranged, np.clip(lo_q, -NO_LIMIT, NO_LIMIT), -NO_LIMIT)
    hi_q = np.where(ranged, np.clip(hi_q, -NO_LIMIT, NO_LIMIT), NO_LIMIT)
    vmax = np.where(np.isfinite(vmax) & (vmax > 0), np.minimum(vmax, NO_LIMIT), NO_LIMIT)
    return lo_q, hi_q, vmax, amax


def compute_acceleration_bounds(
    q: ArrayLike,
    v: ArrayLike,
    q_min: ArrayLike,
    q_max: ArrayLike,
    v_max: ArrayLike,
    a_max: ArrayLike,
    dt: float,
) -> AccelerationBounds:
    """Bounds on the joint accelerations held over the next period (module docstring).

    Args:
        q: Joint positions, shape (n,) [rad].
        v: Joint velocities, shape (n,) [rad/s].
        q_min: Lower position limits, shape (n,) or scalar [rad]; −inf, or q_min ≥ q_max:
            no range.
        q_max: Upper position limits, shape (n,) or scalar [rad].
        v_max: Velocity limits |q̇| ≤ v_max, shape (n,) or scalar [rad/s]; inf or ≤ 0:
            none.
        a_max: Acceleration bound |a| ≤ a_max, also the deceleration that viability counts
            on, shape (n,) or scalar [rad/s²], finite and > 0 (e.g.
            :data:`DEFAULT_ACCELERATION_LIMIT`).
        dt: Control period over which the acceleration is held [s], > 0.

    Returns:
        The bounds, never empty and finite.

    Raises:
        InvalidParameter: dt or a_max not finite and positive, NaN or non-finite state,
            wrong shapes.
    """
    q_arr = np.atleast_1d(np.asarray(q, dtype=float))
    if q_arr.ndim != 1:
        raise InvalidParameter("q", q_arr.shape, "must have shape (n,)")
    n = q_arr.shape[0]
    try:
        v_arr = _as_array("v", v, n)
    except ValueError as err:
        raise InvalidParameter("v", np.shape(v), f"must have shape ({n},)") from err
    if not (np.isfinite(q_arr).all() and np.isfinite(v_arr).all()):
        raise InvalidParameter("q/v", "non-finite", "the joint state must be finite")
    if not (math.isfinite(dt) and dt > 0):
        raise InvalidParameter("dt", dt, "must be finite and > 0")
    return _bounds(q_arr, v_arr, *_checked_limits(n, q_min, q_max, v_max, a_max), dt)


@dataclass(frozen=True)
class JointLimits:
    """Position, velocity and acceleration limits of a set of joints.

    Attributes:
        lower: Lower position limits, shape (n,) [rad] (−inf: none).
        upper: Upper position limits, shape (n,) [rad] (inf: none).
        velocity: Velocity limits, shape (n,) [rad/s] (inf: none).
        acceleration: a_max, shape (n,) [rad/s²] (finite, > 0).
    """

    lower: np.ndarray
    upper: np.ndarray
    velocity: np.ndarray
    acceleration: np.ndarray
    _checked: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = field(
        init=False, repr=False, compare=False
    )

    @classmethod
    def from_robot(
        cls,
        robot: Robot,
        acceleration: ArrayLike = DEFAULT_ACCELERATION_LIMIT,
        margin: float = 0.0,
    ) -> JointLimits:
        """The URDF limits of the actuated joints (the order of ``robot.actuated_joints``).

        Joints with more than one configuration coordinate (continuous joints) get no
        position range; a URDF range with lower ≥ upper (Pinocchio's "none") neither.

        Args:
            robot: The robot.
            acceleration: a_max, shape (na,) or scalar [rad/s²], finite and > 0.
            margin: Kept inside each end of every range [rad], ≥ 0: the bounds hold for a
                double integrator, and a robot's acceleration is not exactly constant over a
                period (the torque is). At most a quarter of a range is taken off.

        Raises:
            InvalidParameter: ``acceleration`` not finite and positive, or of the wrong
                shape, or ``margin`` not finite and ≥ 0.
        """
        if not (math.isfinite(margin) and margin >= 0):
            raise InvalidParameter("margin", margin, "must be finite and >= 0")
        model = robot.model
        iq, iv = np.asarray(robot.actuated_q), np.asarray(robot.actuated_v)
        lower = np.array(model.lowerPositionLimit[iq], dtype=float)
        upper = np.array(model.upperPositionLimit[iq], dtype=float)
        single = np.array([model.joints[robot.joint_id(j)].nq == 1 for j in robot.actuated_joints])
        none = ~single | ~(upper > lower)
        lower[none], upper[none] = -np.inf, np.inf
        inset = np.minimum(margin, 0.25 * (upper - lower))
        lower, upper = lower + inset, upper - inset
        velocity = np.array(model.velocityLimit[iv], dtype=float)
        velocity[~(np.isfinite(velocity) & (velocity > 0))] = np.inf
        try:
            acc = np.broadcast_to(np.asarray(acceleration, dtype=float), (robot.na,)).copy()
        except ValueError as err:
            raise InvalidParameter(
                "acceleration", acceleration, f"give a scalar or shape ({robot.na},)"
            ) from err
        if not (np.isfinite(acc).all() and (acc > 0).all()):
            raise InvalidParameter("acceleration", acceleration, "must be finite and > 0")
        return cls(lower, upper, velocity, acc)

    def __post_init__(self) -> None:
        n = np.shape(self.lower)[0] if np.ndim(self.lower) == 1 else -1
        if n < 0:
            raise InvalidParameter("lower", np.shape(self.lower), "must have shape (n,)")
        checked = _checked_limits(n, self.lower, self.upper, self.velocity, self.acceleration)
        object.__setattr__(self, "_checked", checked)

    @property
    def n(self) -> int:
        """Number of joints."""
        return int(np.shape(self.lower)[0])

    def acceleration_bounds(self, q: ArrayLike, v: ArrayLike, dt: float) -> AccelerationBounds:
        """:func:`compute_acceleration_bounds` with these limits, checked at construction.

        Args:
            q: Joint positions, shape (n,) [rad], finite.
            v: Joint velocities, shape (n,) [rad/s], finite.
            dt: Control period [s], > 0.

        Raises:
            InvalidParameter: q or v not of shape (n,) or not finite, or dt not positive.
        """
        q_arr, v_arr = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        if q_arr.shape != (self.n,) or v_arr.shape != (self.n,):
            raise InvalidParameter("q/v", (q_arr.shape, v_arr.shape), f"give shape ({self.n},)")
        if not (math.isfinite(float(q_arr.sum() + v_arr.sum())) and math.isfinite(dt) and dt > 0):
            return compute_acceleration_bounds(
                q_arr, v_arr, self.lower, self.upper, self.velocity, self.acceleration, dt
            )  # raises, naming what is wrong
        return _bounds(q_arr, v_arr, *self._checked, dt)
