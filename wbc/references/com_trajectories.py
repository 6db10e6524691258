"""Centre-of-mass reference trajectories x_d(t) with their first two derivatives.

Each reference is a frozen dataclass with ``sample(t) -> (x, ẋ, ẍ)`` in the world frame
([m], [m/s], [m/s²]), given as offsets from an origin (usually the standing CoM) set with
``origin`` or by the controller at construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from ..exceptions import (
    ChoiceError,
    InvalidParameter,
    require_finite,
    require_number,
    require_positive,
)
from .minimum_jerk import check_duration, minimum_jerk_profile

_AXES = {"x": 0, "y": 1, "z": 2}
#: Accepted sinusoid frequencies [Hz]: outside, the period 1/f or the acceleration a (2π f)²
#: leave the range where the closed loop's arithmetic means anything (and soon overflow).
FREQUENCY_RANGE = (1e-9, 1e9)


def _axis_index(axis: str) -> int:
    if not isinstance(axis, str) or axis not in _AXES:
        raise ChoiceError("axis", str(axis), _AXES)
    return _AXES[axis]


def _vector3(name: str, value: object) -> tuple[float, float, float]:
    require_finite(name, value)
    arr = np.asarray(value, dtype=float).reshape(-1)
    if arr.shape != (3,):
        raise InvalidParameter(name, value, "must be 3 numbers [m]")
    return (float(arr[0]), float(arr[1]), float(arr[2]))


def _duration(name: str, value: float) -> float:
    return check_duration(name, value)


@dataclass(frozen=True)
class ComReference:
    """Base class: a CoM trajectory around ``origin`` (world frame [m])."""

    origin: tuple[float, float, float] | None = field(default=None, kw_only=True)

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offset from the origin and its derivatives at time t [s], each shape (3,)."""
        raise NotImplementedError

    def sample(
        self, t: float, origin: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x_d, ẋ_d, ẍ_d) at time t [s], world frame, each shape (3,).

        Args:
            t: Time [s].
            origin: Used when the reference has no ``origin`` of its own, shape (3,) [m].

        Raises:
            InvalidParameter: t is not a finite number; no 3-D origin.
        """
        t = require_number("t", t)
        if self.origin is not None:
            base = self._origin_array
        else:
            base = np.asarray(origin, dtype=float)
            if base.shape != (3,):
                raise InvalidParameter("origin", origin, "a CoM reference needs a 3-D origin")
        x, dx, ddx = self.offset(t)
        return base + x, dx, ddx

    @cached_property
    def _origin_array(self) -> np.ndarray:
        """``origin`` as an array, shape (3,) (computed once: sample() runs every tick)."""
        base = np.asarray(self.origin, dtype=float)
        if base.shape != (3,):
            raise InvalidParameter("origin", self.origin, "a CoM reference needs a 3-D origin")
        return base

    def _compiled(self) -> tuple[str, tuple[float, ...]] | None:
        """(kind, parameters) for the compiled tick's sampler, or None: sampled in Python.

        The kinds and their parameters are those of ``com_trajectories.hpp`` (the same
        formulas, tested against :meth:`sample`); a subclass that overrides :meth:`offset`
        is sampled in Python whatever its base.
        """
        return None

    def with_origin(self, origin: np.ndarray) -> ComReference:
        """A copy anchored at ``origin`` (world frame [m]) unless it has one already."""
        if self.origin is not None:
            return self
        from dataclasses import replace

        x, y, z = (float(o) for o in origin)
        return replace(self, origin=(x, y, z))


@dataclass(frozen=True)
class Constant(ComReference):
    """Hold the CoM at the origin."""

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Zero offset, velocity and acceleration."""
        z = np.zeros(3)
        return z, z.copy(), z.copy()

    def _compiled(self) -> tuple[str, tuple[float, ...]] | None:
        return ("constant", ()) if type(self).offset is Constant.offset else None


@dataclass(frozen=True)
class Sinusoid(ComReference):
    """x_d = origin + a sin(2π f t) e_axis, started without a velocity jump.

    A plain sine starts with velocity 2π f a. To start from rest, the amplitude is ramped in
    by a C² smooth-step over ``ramp_periods`` periods (0 disables it): the trajectory is then
    exactly the sine after the ramp.

    Attributes:
        amplitude: a [m].
        frequency: f [Hz].
        axis: "x", "y" or "z" (world axes).
        ramp_periods: Length of the amplitude ramp, in periods.
    """

    amplitude: float = 0.03
    frequency: float = 0.3
    axis: str = "y"
    ramp_periods: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", require_number("amplitude", self.amplitude))
        low, high = FREQUENCY_RANGE
        frequency = require_positive("frequency", self.frequency)
        if not low <= frequency <= high:
            raise InvalidParameter(
                "frequency", self.frequency, f"must be in [{low:g}, {high:g}] Hz"
            )
        object.__setattr__(self, "frequency", frequency)
        ramp = require_positive("ramp_periods", self.ramp_periods, allow_zero=True)
        object.__setattr__(self, "ramp_periods", ramp)
        _axis_index(self.axis)

    @property
    def period(self) -> float:
        """1/f [s]."""
        return 1.0 / self.frequency

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offset along the axis and its derivatives."""
        a, w = self.amplitude, 2.0 * math.pi * self.frequency
        sin, cos = math.sin(w * t), math.cos(w * t)
        s, ds, dds = a * sin, a * w * cos, -a * w * w * sin
        t_ramp = self.ramp_periods / self.frequency
        if t_ramp > 0 and t < t_ramp:
            r, dr, ddr = minimum_jerk_profile(t, 0.0, t_ramp)
            s, ds, dds = r * s, dr * s + r * ds, ddr * s + 2 * dr * ds + r * dds
        out = np.zeros((3, 3))
        i = _AXES[self.axis]
        out[0, i] = s
        out[1, i] = ds
        out[2, i] = dds
        return out[0], out[1], out[2]

    def _compiled(self) -> tuple[str, tuple[float, ...]] | None:
        if type(self).offset is not Sinusoid.offset:
            return None
        return "sinusoid", (self.amplitude, self.frequency, _AXES[self.axis], self.ramp_periods)


@dataclass(frozen=True)
class MinimumJerk(ComReference):
    """A minimum-jerk transition by ``displacement`` [m] from ``start`` [s] over ``duration``."""

    displacement: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start: float = 0.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "displacement", _vector3("displacement", self.displacement))
        object.__setattr__(self, "start", require_number("start", self.start))
        object.__setattr__(self, "duration", _duration("duration", self.duration))

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offset along the displacement and its derivatives."""
        d = np.asarray(self.displacement, dtype=float)
        s, ds, dds = minimum_jerk_profile(t, self.start, self.duration)
        return s * d, ds * d, dds * d

    def _compiled(self) -> tuple[str, tuple[float, ...]] | None:
        if type(self).offset is not MinimumJerk.offset:
            return None
        return "minimum_jerk", (*self.displacement, self.start, self.duration)


@dataclass(frozen=True)
class Steps(ComReference):
    """A sequence of minimum-jerk steps: ``displacements[i]`` starting at ``times[i]`` [s]."""

    displacements: tuple[tuple[float, float, float], ...] = ()
    times: tuple[float, ...] = ()
    duration: float = 0.5

    def __post_init__(self) -> None:
        try:
            pairs = len(self.displacements) == len(self.times)
        except TypeError as err:
            raise InvalidParameter("times", self.times, "must be a list of times [s]") from err
        if not pairs:
            raise InvalidParameter("times", self.times, "one start time per displacement")
        times = tuple(require_number("times", t) for t in self.times)
        object.__setattr__(self, "times", times)
        steps = tuple(_vector3("displacements", d) for d in self.displacements)
        object.__setattr__(self, "displacements", steps)
        object.__setattr__(self, "duration", _duration("duration", self.duration))
        if any(b <= a for a, b in zip(self.times, self.times[1:], strict=False)):
            raise InvalidParameter("times", self.times, "must be strictly increasing")

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sum of the minimum-jerk steps."""
        x, dx, ddx = np.zeros(3), np.zeros(3), np.zeros(3)
        for d, t0 in zip(self.displacements, self.times, strict=True):
            a, b, c = MinimumJerk(displacement=d, start=t0, duration=self.duration).offset(t)
            x += a
            dx += b
            ddx += c
        return x, dx, ddx
