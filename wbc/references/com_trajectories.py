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

from ..exceptions import ChoiceError, InvalidParameter, require_finite

_AXES = {"x": 0, "y": 1, "z": 2}


def _axis_index(axis: str) -> int:
    if axis not in _AXES:
        raise ChoiceError("axis", axis, _AXES)
    return _AXES[axis]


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
        """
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
        require_finite("amplitude", self.amplitude)
        if not (math.isfinite(self.frequency) and self.frequency > 0):
            raise InvalidParameter("frequency", self.frequency, "must be finite and > 0 [Hz]")
        if not (math.isfinite(self.ramp_periods) and self.ramp_periods >= 0):
            raise InvalidParameter("ramp_periods", self.ramp_periods, "must be >= 0")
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
            r, dr, ddr = _smoothstep(max(t, 0.0) / t_ramp)
            dr, ddr = dr / t_ramp, ddr / t_ramp**2
            s, ds, dds = r * s, dr * s + r * ds, ddr * s + 2 * dr * ds + r * dds
        out = np.zeros((3, 3))
        i = _AXES[self.axis]
        out[0, i] = s
        out[1, i] = ds
        out[2, i] = dds
        return out[0], out[1], out[2]


@dataclass(frozen=True)
class MinimumJerk(ComReference):
    """A minimum-jerk transition by ``displacement`` [m] from ``start`` [s] over ``duration``."""

    displacement: tuple[float, float, float] = (0.0, 0.0, 0.0)
    start: float = 0.0
    duration: float = 1.0

    def __post_init__(self) -> None:
        require_finite("displacement", self.displacement)
        if not math.isfinite(self.start):
            raise InvalidParameter("start", self.start, "must be finite [s]")
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InvalidParameter("duration", self.duration, "must be finite and > 0 [s]")

    def offset(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Offset along the displacement and its derivatives."""
        d = np.asarray(self.displacement, dtype=float)
        tau = min(max((t - self.start) / self.duration, 0.0), 1.0)
        s = tau**3 * (10 - 15 * tau + 6 * tau**2)
        ds = 30 * tau**2 * (1 - tau) ** 2 / self.duration
        dds = 60 * tau * (1 - tau) * (1 - 2 * tau) / self.duration**2
        if tau in (0.0, 1.0):
            ds = dds = 0.0
        return s * d, ds * d, dds * d


@dataclass(frozen=True)
class Steps(ComReference):
    """A sequence of minimum-jerk steps: ``displacements[i]`` starting at ``times[i]`` [s]."""

    displacements: tuple[tuple[float, float, float], ...] = ()
    times: tuple[float, ...] = ()
    duration: float = 0.5

    def __post_init__(self) -> None:
        if len(self.displacements) != len(self.times):
            raise InvalidParameter("times", self.times, "one start time per displacement")
        require_finite("times", self.times)
        for d in self.displacements:
            require_finite("displacements", d)
        if not (math.isfinite(self.duration) and self.duration > 0):
            raise InvalidParameter("duration", self.duration, "must be finite and > 0 [s]")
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


def _smoothstep(u: float) -> tuple[float, float, float]:
    """C² smooth step 6u⁵ − 15u⁴ + 10u³ on [0, 1] and its two derivatives (in u)."""
    u = min(max(u, 0.0), 1.0)
    return (
        u**3 * (10 - 15 * u + 6 * u * u),
        30 * u * u * (1 - u) ** 2,
        60 * u * (1 - u) * (1 - 2 * u),
    )
