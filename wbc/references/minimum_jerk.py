"""Minimum-jerk reference generators: one profile for the CoM, joint postures and frames.

The minimum-jerk transition from rest to rest over a duration T minimizes ∫ ‖x⃛‖² dt; its
normalized profile is the quintic

    s(τ) = 10 τ³ − 15 τ⁴ + 6 τ⁵,   τ = (t − t₀) / T clipped to [0, 1],

with s(0) = 0, s(1) = 1 and s', s'' zero at both ends (Flash and Hogan, 1985). Every
minimum-jerk reference of ``wbc`` is built on :func:`minimum_jerk_profile`:
:class:`wbc.references.MinimumJerk` (CoM offsets), :class:`MinimumJerkTrajectory` (vectors:
joint postures, positions) and :class:`MinimumJerkPlacement` (frame placements, SE(3)).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameter, require_finite, require_number, require_positive

#: Shortest minimum-jerk transition [s]: its acceleration grows as 1/T² (and 1/T² overflows
#: to a division by zero near T = 1e-154).
MIN_DURATION = 1e-9


def check_duration(name: str, value: float) -> float:
    """A transition duration [s] >= :data:`MIN_DURATION` (InvalidParameter otherwise)."""
    x = require_positive(name, value)
    if x < MIN_DURATION:
        raise InvalidParameter(name, value, f"must be >= {MIN_DURATION:g} s")
    return x


def minimum_jerk_profile(t: float, start: float, duration: float) -> tuple[float, float, float]:
    """The normalized profile s(t) ∈ [0, 1] and its time derivatives ṡ [1/s], s̈ [1/s²].

    Args:
        t: Time [s].
        start: t₀ [s].
        duration: T [s] (> 0).

    Returns:
        (s, ṡ, s̈): 0, 0, 0 before t₀ and 1, 0, 0 after t₀ + T.
    """
    tau = min(max((t - start) / duration, 0.0), 1.0)
    if tau in (0.0, 1.0):
        return tau, 0.0, 0.0
    s = tau**3 * (10 - 15 * tau + 6 * tau**2)
    ds = 30 * tau**2 * (1 - tau) ** 2 / duration
    dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / duration**2
    return s, ds, dds


def _vector(name: str, value: object) -> np.ndarray:
    require_finite(name, value)
    arr = np.array(value, dtype=float).reshape(-1)
    arr.flags.writeable = False
    return arr


@dataclass(frozen=True)
class MinimumJerkTrajectory:
    """x(t) = x₀ + s(t) (x₁ − x₀) for a vector x (a joint posture [rad], a position [m]).

    Attributes:
        initial: x₀, shape (n,).
        final: x₁, shape (n,).
        start: t₀ [s].
        duration: T [s].
    """

    initial: np.ndarray
    final: np.ndarray
    start: float = 0.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        initial = _vector("initial", self.initial)
        final = _vector("final", self.final)
        if initial.shape != final.shape:
            raise InvalidParameter(
                "final", self.final, f"must have the shape of initial, {initial.shape}"
            )
        object.__setattr__(self, "initial", initial)
        object.__setattr__(self, "final", final)
        object.__setattr__(self, "start", require_number("start", self.start))
        object.__setattr__(self, "duration", check_duration("duration", self.duration))

    @property
    def end(self) -> float:
        """t₀ + T [s]."""
        return self.start + self.duration

    def sample(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x, ẋ, ẍ) at time t [s], each shape (n,)."""
        s, ds, dds = minimum_jerk_profile(require_number("t", t), self.start, self.duration)
        delta = self.final - self.initial
        return self.initial + s * delta, ds * delta, dds * delta


@dataclass(frozen=True)
class MinimumJerkPlacement:
    """A frame placement moved by minimum jerk from ``initial`` to ``final`` (world frame).

    The translation follows p(t) = p₀ + s(t) (p₁ − p₀); the rotation turns about one fixed
    axis, R(t) = R₀ exp(s(t) φ) with φ = log(R₀ᵀ R₁) (the geodesic of SO(3)), so the angular
    velocity in world axes is ω = ṡ R₀ φ and its derivative s̈ R₀ φ.

    Attributes:
        initial: Placement at t₀ (world frame).
        final: Placement at t₀ + T (world frame).
        start: t₀ [s].
        duration: T [s].
    """

    initial: pin.SE3
    final: pin.SE3
    start: float = 0.0
    duration: float = 1.0
    _axis: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        for name in ("initial", "final"):
            if not isinstance(getattr(self, name), pin.SE3):
                raise InvalidParameter(name, getattr(self, name), "must be a pinocchio.SE3")
        object.__setattr__(self, "initial", self.initial.copy())
        object.__setattr__(self, "final", self.final.copy())
        object.__setattr__(self, "start", require_number("start", self.start))
        object.__setattr__(self, "duration", check_duration("duration", self.duration))
        phi = pin.log3(self.initial.rotation.T @ self.final.rotation)
        object.__setattr__(self, "_axis", phi)

    @property
    def end(self) -> float:
        """t₀ + T [s]."""
        return self.start + self.duration

    def sample(self, t: float) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
        """(placement, velocity, acceleration) at time t [s].

        Returns:
            The placement (world frame), its spatial velocity and acceleration, each shape
            (6,) [linear; angular] in LOCAL_WORLD_ALIGNED ([m/s, rad/s], [m/s², rad/s²]).
        """
        s, ds, dds = minimum_jerk_profile(require_number("t", t), self.start, self.duration)
        p0, p1 = self.initial.translation, self.final.translation
        rotation = self.initial.rotation @ pin.exp3(s * self._axis)
        placement = pin.SE3(rotation, p0 + s * (p1 - p0))
        w = self.initial.rotation @ self._axis
        velocity = np.concatenate([ds * (p1 - p0), ds * w])
        acceleration = np.concatenate([dds * (p1 - p0), dds * w])
        return placement, velocity, acceleration
