"""Bounds on the lifter's joint angles that hold along a whole lift, not only at samples.

Along a lift the body centroid is at (0, Y(t)) and the load at (d, y(t)); Y, y and their
difference Z = Y − y are quadratic on each segment of the profiles. Each joint angle is a
function of these heights (see :mod:`wbc.planning.lifting.kinematics`):

* knee ``q₁ = −θ_leg(Y)`` and elbow ``q₃ = θ_arm(√(d² + Z²))``, each monotonic in its height;
* ankle ``q₀ = φ₁(Y)``, the shank's absolute angle, a function of Y alone;
* shoulder ``q₂ = φ₃(Z) − φ₂(Y)``, the upper arm's absolute angle minus the thigh's.

On a time interval, the range of a quadratic height is spanned by its values at the interval's
ends and at its stationary point if that lies inside; the range of a function of one height is
spanned by its values at that height range's ends and at the function's critical heights inside
it. The critical heights depend on the geometry only: ``dφ/ds = 0`` for a two-link chain
reaching (p_x, s) is a cubic in ``c = cos θ`` (see :func:`_critical_heights`). This gives
the exact range of the ankle, knee and elbow angles over every interval, and for the shoulder
the enclosure ``[min φ₃ − max φ₂, max φ₃ − min φ₂]``, conservative by at most the variation of
φ₂ over the interval; the intervals are each segment cut into equal sub-intervals, so that
this looseness shrinks with their number.
"""

from __future__ import annotations

import numpy as np
from numpy.polynomial import Polynomial

from ..trajectories import PiecewiseConstantAcceleration
from .kinematics import LifterKinematics, _two_link_ik
from .task import LiftTrajectory


def _critical_heights(l1: float, l2: float, px: float) -> np.ndarray:
    """Candidate heights s > 0 where an absolute link angle of the chain has ``dφ/ds = 0``.

    For the chain ``l1 u(φ₁) + l2 u(φ₂) = (p_x, s)`` with ``θ = |φ₂ − φ₁|``, ``c = cos θ``
    and ``s² = l1² + l2² + 2 l1 l2 c − p_x²``, ``dφ₁/ds = 0`` implies
    ``(l2 + l1 c)² s² = p_x² l1² (1 − c²)`` and ``dφ₂/ds = 0`` implies
    ``(l1 + l2 c)² s² = p_x² l2² (1 − c²)`` (both branches, squared). The returned heights
    come from every root of both cubics, real part taken, so they are a superset of the
    critical heights: evaluated after clipping into a height range that the lift spans, an
    extra candidate is a value the lift attains, so it never loosens a bound.

    Returns:
        Heights, shape (k,) [m].
    """
    s2 = Polynomial([l1**2 + l2**2 - px**2, 2.0 * l1 * l2])
    one_minus_c2 = Polynomial([1.0, 0.0, -1.0])
    roots: list[np.ndarray] = []
    for a, b in ((l2, l1), (l1, l2)):
        cubic = Polynomial([a, b]) ** 2 * s2 - px**2 * b**2 * one_minus_c2
        roots.append(np.real(cubic.roots()))
    c = np.concatenate(roots)
    return np.sqrt(np.maximum(s2(c), 0.0))


def _height_ranges(
    profile: PiecewiseConstantAcceleration, subdivisions: int
) -> tuple[np.ndarray, np.ndarray]:
    """Exact (min, max) of a profile's position on each segment cut into equal parts.

    Returns:
        Two arrays of shape (segments · subdivisions,) [m].
    """
    bp = profile.breakpoints
    frac = np.linspace(0.0, 1.0, subdivisions + 1)
    edges = bp[:-1, None] + np.diff(bp)[:, None] * frac[None, :]
    lo, hi = edges[:, :-1].ravel(), edges[:, 1:].ravel()
    stationary = np.clip(np.repeat(profile.stationary_times(), subdivisions), lo, hi)
    # the stationary point of the segment is that of each of its parts (one quadratic)
    p = profile.evaluate(np.stack([lo, hi, stationary]))[0]
    return p.min(axis=0), p.max(axis=0)


def _angle_ranges(
    l1: float, l2: float, px: float, branch: float, lo: np.ndarray, hi: np.ndarray
) -> tuple[np.ndarray, ...]:
    """Ranges of the chain's angles over each height range [lo_k, hi_k] of its target (p_x, s).

    Returns:
        (min φ₁, max φ₁, min φ₂, max φ₂, min (φ₂ − φ₁), max (φ₂ − φ₁)), each shape (K,)
        [rad]. The relative angle is monotonic in the distance √(p_x² + s²), hence in s > 0,
        so its extremes are at the range's ends, which are among the candidates.
    """
    critical = _critical_heights(l1, l2, px)
    candidates = np.concatenate(
        [lo[None, :], hi[None, :], np.clip(critical[:, None], lo[None, :], hi[None, :])]
    )
    shape = candidates.shape
    s = candidates.ravel()
    p = np.stack([np.full_like(s, px), s], axis=1)
    zero = np.zeros_like(p)
    phi, _, _ = _two_link_ik(l1, l2, p, zero, zero, branch, True)
    phi1, phi2 = phi[:, 0].reshape(shape), phi[:, 1].reshape(shape)
    rel = phi2 - phi1
    return (phi1.min(axis=0), phi1.max(axis=0), phi2.min(axis=0), phi2.max(axis=0),
            rel.min(axis=0), rel.max(axis=0))  # fmt: skip


def joint_angle_bounds(
    trajectory: LiftTrajectory, subdivisions: int = 8
) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of the joint angles over every part of every segment of a lift.

    Exact for the ankle, knee and elbow; an enclosure for the shoulder (module docstring).
    Out-of-reach heights (an optimizer iterate) are clipped to the straight chain, as in
    :meth:`~wbc.planning.lifting.kinematics.LifterKinematics.inverse_kinematics`.

    Args:
        trajectory: The lift.
        subdivisions: Equal parts per segment (≥ 1).

    Returns:
        ``(lower, upper)``, each shape (segments · subdivisions, 4) [rad], joints in
        :data:`~wbc.planning.lifting.LIFTER_JOINTS` order: for every t in part k,
        ``lower[k] ≤ q(t) ≤ upper[k]``.
    """
    kin: LifterKinematics = trajectory.kinematics
    body, load = trajectory.body, trajectory.load
    relative = PiecewiseConstantAcceleration(
        body.breakpoints,
        body.accelerations - load.accelerations,
        trajectory.task.body_start - trajectory.task.load_start,
    )
    y_lo, y_hi = _height_ranges(body, subdivisions)
    z_lo, z_hi = _height_ranges(relative, subdivisions)
    d = trajectory.task.load_offset_x
    # legs: (0, Y) = l1 u(φ₁) + l2 u(φ₂), knee behind (branch −1); arms: (−d, Z), branch +1
    leg = _angle_ranges(kin.shank, kin.thigh, 0.0, -1.0, y_lo, y_hi)
    arm = _angle_ranges(kin.upper_arm, kin.forearm, -d, 1.0, z_lo, z_hi)
    # ankle φ₁, knee φ₂ − φ₁, shoulder φ₃ − φ₂ (enclosure), elbow φ₄ − φ₃
    lower = np.stack([leg[0], leg[4], arm[0] - leg[3], arm[4]], axis=1)
    upper = np.stack([leg[1], leg[5], arm[1] - leg[2], arm[5]], axis=1)
    return lower, upper
