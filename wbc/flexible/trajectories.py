"""Smooth scalar references with derivatives up to the 4th (snap), for flatness-based control.

Flatness-based feedforward for a flexible link (see :mod:`wbc.flexible.arm_controllers`)
computes the hub angle from the tip reference and its 2nd derivative, and the hub torque from
its 4th: θ_m* = y + ÿ/ω₀², u* = J_m θ̈_m* + J_t ÿ needs y⁽⁴⁾. A reference that is to be
inverted must therefore be C⁴ (its snap continuous), including where it starts and stops.

Two references are provided, both evaluated as the row ``[y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾]``:

* :class:`RestToRest`: ``y(t) = y_0 + (y_1 − y_0) S_n((t − t_0)/T)`` with the smoothstep
  polynomial of degree 2n + 1 whose derivatives 1…n vanish at both ends,
  ``S_n(x) = x^{n+1} Σ_{k=0}^{n} C(n+k, k) C(2n+1, n−k) (−x)^k``; n = 4 (the default) is the
  degree-9 polynomial ``126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹``, C⁴ on the whole real line.
  ``order`` n says how many derivatives are continuous.
* :class:`Sinusoid`: ``y(t) = y_0 + w(t) A sin(2π f (t − t_0))`` with an optional C⁴ fade-in
  window ``w(t) = S_4((t − t_0)/T_ramp)`` (Leibniz rule for the derivatives), so that the arm
  can start from rest.
"""

from __future__ import annotations

import math
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, require_number, require_positive

#: Number of derivatives every reference returns (position, velocity, ..., snap).
N_DERIVATIVES = 5


def smoothstep_coefficients(order: int) -> np.ndarray:
    """Coefficients of the rest-to-rest polynomial S_n, lowest power first, shape (2n + 2,).

    S_n(0) = 0, S_n(1) = 1 and its derivatives 1…n vanish at x = 0 and x = 1.

    Args:
        order: n >= 1 (1: cubic, 2: quintic, 3: degree 7, 4: degree 9).

    Raises:
        InvalidParameter: ``order`` is not an integer >= 1.
    """
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or order < 1:
        raise InvalidParameter("order", order, "must be an integer >= 1")
    n = int(order)
    coeffs = np.zeros(2 * n + 2)
    for k in range(n + 1):
        coeffs[n + 1 + k] = math.comb(n + k, k) * math.comb(2 * n + 1, n - k) * (-1) ** k
    return coeffs


@runtime_checkable
class Reference(Protocol):
    """A scalar reference y(t) with derivatives: what the arm controllers track.

    Attributes:
        order: Number of continuous derivatives (a C⁴ reference has order >= 4).
    """

    order: int

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾]`` at time t [s], shape (5,) [rad, rad/s, …]."""
        ...


def sample(reference: Reference, times: ArrayLike) -> np.ndarray:
    """Evaluate ``reference`` at each time, shape (N, 5): columns y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾."""
    t = np.asarray(times, dtype=float).reshape(-1)
    return np.array([reference.evaluate(float(ti)) for ti in t]).reshape(len(t), N_DERIVATIVES)


class RestToRest:
    """Rest-to-rest move from ``start`` to ``goal`` in ``duration`` seconds, C^order.

    ``y(t) = start + (goal − start) S_n((t − t0)/T)`` on [t0, t0 + T], constant outside, with
    S_n from :func:`smoothstep_coefficients`; velocity, acceleration, jerk and snap (up to
    ``order``) are zero at both ends, so the whole signal is C^order. Derivatives above
    ``order`` are returned as well (they jump at the ends).

    Args:
        start: y_0 [rad].
        goal: y_1 [rad].
        duration: T > 0 [s].
        t0: Start time [s].
        order: n >= 1 continuous derivatives (4 for flatness-based control).

    Raises:
        InvalidParameter: Non-positive or non-finite duration, non-finite start/goal/t0, or
            ``order`` not an integer >= 1.
    """

    def __init__(
        self,
        start: float,
        goal: float,
        duration: float,
        t0: float = 0.0,
        order: int = 4,
    ) -> None:
        self.start = require_number("start", start)
        self.goal = require_number("goal", goal)
        self.duration = require_positive("duration", duration)
        self.t0 = require_number("t0", t0)
        coeffs = smoothstep_coefficients(order)
        self.order = int(order)
        self._polys = [np.polynomial.Polynomial(coeffs)]
        for _ in range(N_DERIVATIVES - 1):
            self._polys.append(self._polys[-1].deriv())

    @property
    def t_end(self) -> float:
        """End of the move t0 + T [s]."""
        return self.t0 + self.duration

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾]`` at time t [s], shape (5,)."""
        out = np.zeros(N_DERIVATIVES)
        x = (float(t) - self.t0) / self.duration
        if x <= 0.0:
            out[0] = self.start
            return out
        if x >= 1.0:
            out[0] = self.goal
            return out
        span = self.goal - self.start
        for k, poly in enumerate(self._polys):
            out[k] = span * float(poly(x)) / self.duration**k
        out[0] += self.start
        return out

    def __repr__(self) -> str:
        return (
            f"RestToRest(start={self.start:g}, goal={self.goal:g}, duration={self.duration:g}, "
            f"t0={self.t0:g}, order={self.order})"
        )


class Sinusoid:
    """``y(t) = offset + w(t) · amplitude · sin(2π f (t − t0))``, with a C⁴ fade-in w.

    With ``ramp`` = 0, w = 1 and the sine runs for every t (C^∞, but it does not start from
    rest). With ``ramp`` > 0, w(t) = S_4((t − t0)/ramp) rises from 0 (before t0) to 1 (after
    t0 + ramp): the signal starts at rest and is C⁴ everywhere.

    Args:
        amplitude: A [rad].
        frequency: f > 0 [Hz].
        offset: y_0 [rad].
        t0: Phase origin and start of the fade-in [s].
        ramp: Fade-in duration [s], >= 0.

    Raises:
        InvalidParameter: Non-positive frequency, negative ramp, or non-finite values.
    """

    order = 4

    def __init__(
        self,
        amplitude: float,
        frequency: float,
        offset: float = 0.0,
        t0: float = 0.0,
        ramp: float = 0.0,
    ) -> None:
        self.amplitude = require_number("amplitude", amplitude)
        self.frequency = require_positive("frequency", frequency)
        self.offset = require_number("offset", offset)
        self.t0 = require_number("t0", t0)
        self.ramp = require_positive("ramp", ramp, allow_zero=True)
        self._window = RestToRest(0.0, 1.0, self.ramp, self.t0) if self.ramp > 0 else None

    def evaluate(self, t: float) -> np.ndarray:
        """Return ``[y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾]`` at time t [s], shape (5,)."""
        w = 2.0 * math.pi * self.frequency
        phase = w * (float(t) - self.t0)
        s, c = math.sin(phase), math.cos(phase)
        # d^k/dt^k sin(phase) = w^k sin(phase + k π/2)
        sine = self.amplitude * np.array([s, w * c, -(w**2) * s, -(w**3) * c, w**4 * s])
        if self._window is None:
            out = sine
        else:
            win = self._window.evaluate(t)
            out = np.array(
                [
                    sum(math.comb(k, j) * win[j] * sine[k - j] for j in range(k + 1))
                    for k in range(N_DERIVATIVES)
                ]
            )
        out[0] += self.offset
        return out

    def __repr__(self) -> str:
        return (
            f"Sinusoid(amplitude={self.amplitude:g}, frequency={self.frequency:g}, "
            f"offset={self.offset:g}, t0={self.t0:g}, ramp={self.ramp:g})"
        )


def require_smooth(reference: Reference, order: int = 4) -> Reference:
    """Return ``reference`` if it is at least C^order, else raise InvalidParameter.

    Raises:
        InvalidParameter: No ``evaluate`` method, or ``reference.order < order``.
    """
    if not callable(getattr(reference, "evaluate", None)):
        raise InvalidParameter(
            "reference", reference, "needs evaluate(t) -> [y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾]"
        )
    have = getattr(reference, "order", None)
    if not isinstance(have, (int, np.integer)) or have < order:
        raise InvalidParameter(
            "reference.order",
            have,
            f"must be >= {order}: flatness-based feedforward differentiates the reference "
            f"{order} times (use RestToRest(..., order=4) or Sinusoid)",
        )
    return reference
