"""Piecewise-constant-acceleration motions of one coordinate.

A profile is ``n`` segments ``[t_i, t_{i+1})`` (``t_0 = 0 < t_1 < … < t_n = T``) with a constant
acceleration ``A_i`` on each. Position and velocity are continuous by construction::

    v(t) = v_i + A_i (t − t_i),        p(t) = p_i + v_i (t − t_i) + ½ A_i (t − t_i)²,
    v_{i+1} = v_i + A_i Δ_i,           p_{i+1} = p_i + v_i Δ_i + ½ A_i Δ_i²,   Δ_i = t_{i+1} − t_i.

Starting at rest (``v_0 = 0``), the end state is linear in the accelerations::

    v(T) = Σ_i A_i Δ_i,        p(T) = p_0 + Σ_i A_i Δ_i (T − m_i),        m_i = (t_i + t_{i+1})/2

(the velocity gained on segment ``i`` is carried for ``T − t_{i+1}``, plus ``½ A_i Δ_i²``).
:func:`rest_to_rest_profile` uses this to eliminate the two end conditions ``v(T) = 0`` and
``p(T) = p_end`` analytically: the last two accelerations solve a 2×2 system whose determinant
``Δ_{n−1} Δ_n (m_{n−1} − m_n)`` is never zero for increasing times, so any choice of the other
``n − 2`` accelerations and of the switching times is a motion that ends at rest on target.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, require_finite


def check_breakpoints(name: str, breakpoints: ArrayLike) -> np.ndarray:
    """Return ``breakpoints`` as a float array after checking it starts at 0 and increases.

    Args:
        name: Name used in error messages.
        breakpoints: ``(t_0 = 0, t_1, …, t_n = T)``, shape (n + 1,) [s].

    Raises:
        InvalidParameter: Fewer than two entries, non-finite, ``t_0 ≠ 0``, or not strictly
            increasing.
    """
    t = np.asarray(breakpoints, dtype=float).reshape(-1)
    if t.size < 2:
        raise InvalidParameter(name, breakpoints, "needs at least two times (one segment)")
    require_finite(name, t)
    if t[0] != 0.0:
        raise InvalidParameter(name, breakpoints, "must start at t = 0")
    if np.any(np.diff(t) <= 0.0):
        raise InvalidParameter(name, breakpoints, "segment times must be strictly increasing")
    return t


@dataclass(frozen=True, eq=False)
class PiecewiseConstantAcceleration:
    """A 1-D motion with constant acceleration on each segment.

    Outside ``[0, T]`` the motion is extended with zero acceleration: before 0 it holds the
    initial state (``velocity0`` must then be 0 to be physical), after ``T`` it coasts at
    ``v(T)`` (which is 0 for the rest-to-rest profiles built here).

    Attributes:
        breakpoints: Segment boundaries ``(0, t_1, …, T)``, shape (n + 1,) [s].
        accelerations: ``A_i``, shape (n,) [m/s²].
        position0: ``p(0)`` [m].
        velocity0: ``v(0)`` [m/s].
    """

    breakpoints: np.ndarray
    accelerations: np.ndarray
    position0: float
    velocity0: float = 0.0
    _p: np.ndarray = field(init=False, repr=False)
    _v: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        t = check_breakpoints("breakpoints", self.breakpoints)
        acc = np.asarray(self.accelerations, dtype=float).reshape(-1)
        if acc.shape != (t.size - 1,):
            raise InvalidParameter(
                "accelerations", self.accelerations, f"needs one entry per segment ({t.size - 1})"
            )
        require_finite("accelerations", acc)
        require_finite("position0", self.position0)
        require_finite("velocity0", self.velocity0)
        dt = np.diff(t)
        v = np.concatenate([[self.velocity0], self.velocity0 + np.cumsum(acc * dt)])
        p = np.concatenate(
            [[self.position0], self.position0 + np.cumsum(v[:-1] * dt + 0.5 * acc * dt**2)]
        )
        object.__setattr__(self, "breakpoints", t)
        object.__setattr__(self, "accelerations", acc)
        object.__setattr__(self, "position0", float(self.position0))
        object.__setattr__(self, "velocity0", float(self.velocity0))
        object.__setattr__(self, "_p", p)
        object.__setattr__(self, "_v", v)

    @property
    def duration(self) -> float:
        """``T`` [s]."""
        return float(self.breakpoints[-1])

    @property
    def segments(self) -> int:
        """Number of segments ``n``."""
        return int(self.accelerations.size)

    @property
    def final_position(self) -> float:
        """``p(T)`` [m]."""
        return float(self._p[-1])

    @property
    def final_velocity(self) -> float:
        """``v(T)`` [m/s]."""
        return float(self._v[-1])

    def boundary_states(self) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities at the breakpoints, each shape (n + 1,) [m], [m/s]."""
        return self._p.copy(), self._v.copy()

    def evaluate(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity and acceleration at times ``t``.

        At a switching time the acceleration of the segment that starts there is returned.

        Args:
            t: Times, any shape [s].

        Returns:
            ``(p, v, a)``, each of the shape of ``t`` [m], [m/s], [m/s²].
        """
        t = np.asarray(t, dtype=float)
        bp = self.breakpoints
        i = np.clip(np.searchsorted(bp, t, side="right") - 1, 0, self.segments - 1)
        tau = np.clip(t, bp[0], bp[-1]) - bp[i]
        acc = self.accelerations[i]
        v = self._v[i] + acc * tau
        p = self._p[i] + self._v[i] * tau + 0.5 * acc * tau**2
        before = t < bp[0]
        after = t > bp[-1]
        extra = np.where(after, t - bp[-1], 0.0)
        p = p + v * extra
        a = np.where(before | after, 0.0, acc)
        return p, v, a

    def stationary_times(self) -> np.ndarray:
        """Per segment, the time where ``v = 0`` if it lies inside it, else its start.

        Together with the breakpoints these are the only candidates for the extremes of
        ``p`` (a quadratic on each segment), shape (n,) [s].
        """
        bp, acc, v = self.breakpoints, self.accelerations, self._v[:-1]
        safe = np.where(acc == 0.0, 1.0, acc)
        t = np.where(acc == 0.0, bp[:-1], bp[:-1] - v / safe)
        return np.clip(t, bp[:-1], bp[1:])

    def integral_of_squared_acceleration(self) -> float:
        """``∫₀ᵀ a² dt = Σ A_i² Δ_i`` [m²/s³]."""
        return float(np.sum(self.accelerations**2 * np.diff(self.breakpoints)))


def end_state_map(breakpoints: ArrayLike) -> np.ndarray:
    """The matrix ``E`` with ``(v(T), p(T) − p_0) = E A`` for a motion starting at rest.

    Args:
        breakpoints: ``(0, t_1, …, T)``, shape (n + 1,) [s].

    Returns:
        ``E``, shape (2, n): rows ``Δ_i`` and ``Δ_i (T − m_i)``.
    """
    t = check_breakpoints("breakpoints", breakpoints)
    dt = np.diff(t)
    mid = 0.5 * (t[1:] + t[:-1])
    return np.vstack([dt, dt * (t[-1] - mid)])


def rest_to_rest_profile(
    breakpoints: ArrayLike, free_accelerations: ArrayLike, start: float, end: float
) -> PiecewiseConstantAcceleration:
    """The profile from rest at ``start`` to rest at ``end`` with given first accelerations.

    The first ``n − 2`` accelerations are given; the last two are solved in closed form from
    ``v(T) = 0`` and ``p(T) = end`` (see the module docstring).

    Args:
        breakpoints: ``(0, t_1, …, T)``, shape (n + 1,) with ``n ≥ 2`` [s].
        free_accelerations: ``A_1 … A_{n−2}``, shape (n − 2,) [m/s²].
        start: ``p(0)`` [m].
        end: ``p(T)`` [m].

    Raises:
        InvalidParameter: Times not increasing, fewer than two segments, or wrong sizes.
    """
    t = check_breakpoints("breakpoints", breakpoints)
    n = t.size - 1
    if n < 2:
        raise InvalidParameter("breakpoints", breakpoints, "a rest-to-rest motion needs n ≥ 2")
    free = np.asarray(free_accelerations, dtype=float).reshape(-1)
    if free.shape != (n - 2,):
        raise InvalidParameter(
            "free_accelerations", free_accelerations, f"needs n − 2 = {n - 2} entries"
        )
    require_finite("free_accelerations", free)
    require_finite("start", start)
    require_finite("end", end)
    e = end_state_map(t)
    rhs = np.array([0.0, end - start]) - e[:, : n - 2] @ free
    last = np.linalg.solve(e[:, n - 2 :], rhs)
    return PiecewiseConstantAcceleration(t, np.concatenate([free, last]), start, 0.0)


def bang_bang_profile(start: float, end: float, duration: float) -> PiecewiseConstantAcceleration:
    """The rest-to-rest motion with one constant acceleration then its opposite.

    ``a = +4 (end − start)/T²`` on ``[0, T/2)`` and ``−4 (end − start)/T²`` on ``[T/2, T]``: the
    motion of least peak acceleration among rest-to-rest motions of duration ``T``.

    Raises:
        InvalidParameter: ``duration`` not positive, or non-finite positions.
    """
    if not (np.isfinite(duration) and duration > 0):
        raise InvalidParameter("duration", duration, "must be finite and > 0")
    acc = 4.0 * (end - start) / duration**2
    return PiecewiseConstantAcceleration(
        np.array([0.0, 0.5 * duration, duration]), np.array([acc, -acc]), start, 0.0
    )


def resample_profile(
    profile: PiecewiseConstantAcceleration, breakpoints: ArrayLike
) -> PiecewiseConstantAcceleration:
    """The same motion on a finer set of breakpoints that contains the profile's own.

    Raises:
        InvalidParameter: ``breakpoints`` does not contain every breakpoint of ``profile``.
    """
    t = check_breakpoints("breakpoints", breakpoints)
    for b in profile.breakpoints:
        if not np.any(np.isclose(t, b, rtol=0.0, atol=1e-12)):
            raise InvalidParameter(
                "breakpoints", breakpoints, f"must contain the profile's breakpoint {b:g}"
            )
    mid = 0.5 * (t[1:] + t[:-1])
    _, _, acc = profile.evaluate(mid)
    return PiecewiseConstantAcceleration(t, acc, profile.position0, profile.velocity0)
