"""The minimum-jerk generators against the quintic's analytic boundary conditions."""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import InvalidParameter
from wbc.references import (
    MinimumJerk,
    MinimumJerkPlacement,
    MinimumJerkTrajectory,
    minimum_jerk_profile,
)

T0, T = 0.3, 1.7


def test_profile_boundary_conditions_and_analytic_extrema():
    """s(t0) = 0, s(t0+T) = 1, ṡ = s̈ = 0 at both ends; s(mid) = 1/2, ṡ_max = 15/(8T),
    s̈_max = 10 √3 / (3 T²) at τ = (3 − √3)/6 (roots of s''' = 60 (1 − 6τ + 6τ²) / T³)."""
    assert minimum_jerk_profile(T0, T0, T) == (0.0, 0.0, 0.0)
    assert minimum_jerk_profile(T0 + T, T0, T) == (1.0, 0.0, 0.0)
    assert minimum_jerk_profile(T0 - 5.0, T0, T) == (0.0, 0.0, 0.0)
    assert minimum_jerk_profile(T0 + 5.0, T0, T) == (1.0, 0.0, 0.0)
    s, ds, dds = minimum_jerk_profile(T0 + T / 2, T0, T)
    # a handful of float operations on O(1) numbers: a few ulps
    assert s == pytest.approx(0.5, abs=1e-15)
    assert ds == pytest.approx(15 / (8 * T), rel=1e-14)
    assert dds == pytest.approx(0.0, abs=1e-14)
    tau = (3 - math.sqrt(3)) / 6
    _, _, dds = minimum_jerk_profile(T0 + tau * T, T0, T)
    assert dds == pytest.approx(10 * math.sqrt(3) / (3 * T**2), rel=1e-13)


def test_profile_derivatives_by_central_differences():
    """ṡ and s̈ are the time derivatives of s: central differences with h = 1e-5 s have a
    truncation error ≈ h² s''' / 6 ≈ 1e-9 and a rounding error ≈ 1e-16 / h ≈ 1e-11."""
    h = 1e-5
    for t in np.linspace(T0 + 0.01, T0 + T - 0.01, 13):
        s_m, ds_m, _ = minimum_jerk_profile(t - h, T0, T)
        s_p, ds_p, _ = minimum_jerk_profile(t + h, T0, T)
        _, ds, dds = minimum_jerk_profile(t, T0, T)
        assert ds == pytest.approx((s_p - s_m) / (2 * h), abs=1e-8)
        assert dds == pytest.approx((ds_p - ds_m) / (2 * h), abs=1e-7)


def test_com_minimum_jerk_is_the_same_profile():
    """The CoM reference uses the one implementation: offset = s(t) d."""
    d = np.array([0.0, 0.1, -0.02])
    ref = MinimumJerk(displacement=tuple(d), start=T0, duration=T)
    for t in (T0, T0 + 0.4, T0 + T / 2, T0 + T):
        s, ds, dds = minimum_jerk_profile(t, T0, T)
        x, dx, ddx = ref.offset(t)
        np.testing.assert_array_equal(x, s * d)
        np.testing.assert_array_equal(dx, ds * d)
        np.testing.assert_array_equal(ddx, dds * d)


def test_vector_trajectory_ends_at_rest_on_its_targets():
    x0, x1 = np.array([0.1, -0.4, 2.0]), np.array([0.5, 0.6, -1.0])
    traj = MinimumJerkTrajectory(x0, x1, start=T0, duration=T)
    x, dx, ddx = traj.sample(T0)
    np.testing.assert_array_equal(x, x0)
    np.testing.assert_array_equal(dx, 0.0)
    x, dx, ddx = traj.sample(traj.end)
    np.testing.assert_allclose(x, x1, rtol=0, atol=1e-15)  # x0 + 1·(x1 − x0): one rounding
    np.testing.assert_array_equal(ddx, 0.0)
    x, dx, _ = traj.sample(T0 + T / 2)
    np.testing.assert_allclose(x, (x0 + x1) / 2, rtol=0, atol=1e-15)
    np.testing.assert_allclose(dx, 15 / (8 * T) * (x1 - x0), rtol=1e-14)


def test_placement_boundaries_velocity_and_geodesic():
    """Ends on ``final``; ω is the world angular velocity: R(t+h) R(t−h)ᵀ = exp(2h ω) up to
    O(h³); ω stays along R₀ φ (one fixed axis)."""
    rng = np.random.default_rng(3)
    start = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    final = pin.SE3(pin.exp3(rng.normal(size=3)), rng.normal(size=3))
    traj = MinimumJerkPlacement(start, final, start=T0, duration=T)
    m, v, a = traj.sample(T0 - 1.0)
    assert m.isApprox(start, 1e-12) and not v.any() and not a.any()
    m, v, a = traj.sample(T0 + T)
    assert m.isApprox(final, 1e-12)  # exp(log(R0ᵀ R1)) to rounding
    h = 1e-6
    for t in (T0 + 0.2, T0 + 0.9, T0 + 1.5):
        m_m, _, _ = traj.sample(t - h)
        m_p, _, _ = traj.sample(t + h)
        _, v, a = traj.sample(t)
        # linear part: central difference, truncation ≈ h² p''' ≈ 1e-12
        np.testing.assert_allclose(
            v[:3], (m_p.translation - m_m.translation) / (2 * h), rtol=0, atol=1e-8
        )
        omega = pin.log3(m_p.rotation @ m_m.rotation.T) / (2 * h)
        np.testing.assert_allclose(v[3:], omega, rtol=0, atol=1e-7)
        axis = start.rotation @ pin.log3(start.rotation.T @ final.rotation)
        assert np.linalg.norm(np.cross(v[3:], axis)) < 1e-12 * np.linalg.norm(axis) ** 2 + 1e-12
        _, v_m, _ = traj.sample(t - h)
        _, v_p, _ = traj.sample(t + h)
        np.testing.assert_allclose(a, (v_p - v_m) / (2 * h), rtol=0, atol=1e-6)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"initial": [0.0, 1.0], "final": [0.0]},
        {"initial": [0.0], "final": [math.nan]},
        {"initial": [0.0], "final": [1.0], "duration": 0.0},
        {"initial": [0.0], "final": [1.0], "duration": 1e-12},
        {"initial": [0.0], "final": [1.0], "start": math.inf},
    ],
)
def test_vector_trajectory_refuses_bad_input(kwargs):
    with pytest.raises(InvalidParameter):
        MinimumJerkTrajectory(**kwargs)


def test_placement_refuses_non_se3():
    with pytest.raises(InvalidParameter, match="SE3"):
        MinimumJerkPlacement(np.eye(4), pin.SE3.Identity())  # type: ignore[arg-type]
