"""Discrete-time joint-limit bounds: hand-computed cases and viability of a double integrator."""

import math

import numpy as np
import pytest

import wbc
from wbc.constraints.joint_limits import (
    DEFAULT_ACCELERATION_LIMIT,
    AccelerationBounds,
    JointLimits,
    compute_acceleration_bounds,
)
from wbc.exceptions import InvalidParameter

# One joint: range [−1, 1] rad, |q̇| ≤ 10 rad/s, |a| ≤ 50 rad/s², dt = 10 ms (a long period,
# so that the discrete-time terms are not negligible next to the continuous ones).
Q_MIN, Q_MAX, V_MAX, A_MAX, DT = -1.0, 1.0, 10.0, 50.0, 0.01


def bounds(q, v, **kw):
    args = {"q_min": Q_MIN, "q_max": Q_MAX, "v_max": V_MAX, "a_max": A_MAX, "dt": DT} | kw
    return compute_acceleration_bounds(np.atleast_1d(q), np.atleast_1d(v), **args)


def test_a_joint_at_rest_in_the_middle_gets_the_acceleration_bound():
    b = bounds(0.0, 0.0)
    assert b.lower.tolist() == [-A_MAX] and b.upper.tolist() == [A_MAX]
    assert b.consistent and b.gap.tolist() == [0.0]


def test_a_joint_arriving_at_its_braking_boundary_must_brake_by_the_hand_computed_amount():
    """q̇ = 1 rad/s towards q_max from q = 0.985 rad, on the viability boundary.

    By hand: 0.985 + q̇ dt/2 + q̇²/(2 a_max) = 0.985 + 0.005 + 0.01 = q_max. The next
    velocity w must satisfy w dt + w²/(2 a_max) ≤ D = q_max − q − q̇ dt/2 = 0.01, i.e.
    w² + w − 1 ≤ 0, w ≤ (√5 − 1)/2, so a ≤ ((√5 − 1)/2 − 1)/dt = 50 (√5 − 3) ≈ −38.2
    rad/s². The position (a ≤ 100) and velocity (a ≤ 900) bounds are looser.
    """
    b = bounds(0.985, 1.0)
    assert b.upper[0] == pytest.approx(50.0 * (math.sqrt(5.0) - 3.0), rel=1e-12)
    assert b.lower[0] == -A_MAX
    # Braking at that bound, then at −a_max, stops the joint at q_max, not beyond.
    q, v, a = 0.985, 1.0, b.upper[0]
    peak = q
    for _ in range(20):
        q, v = q + DT * v + 0.5 * DT * DT * a, v + DT * a
        peak = max(peak, q)
        a = max(-A_MAX, -v / DT) if v > 0 else 0.0
    assert Q_MAX - 0.015 < peak <= Q_MAX + 1e-15 and v == pytest.approx(0.0, abs=1e-12)


def test_mirrored_states_get_mirrored_bounds():
    b, m = bounds(0.985, 1.0), bounds(-0.985, -1.0)
    assert m.lower[0] == pytest.approx(-b.upper[0], rel=1e-12)
    assert m.upper[0] == pytest.approx(-b.lower[0], rel=1e-12)


def test_at_the_position_limit_at_rest_the_joint_may_only_move_back():
    b = bounds(Q_MAX, 0.0)
    assert b.upper.tolist() == [0.0] and b.lower.tolist() == [-A_MAX]


def test_at_the_velocity_limit_the_joint_may_not_speed_up():
    # a ≤ (10 − 10)/dt = 0; a_max = 1000 so that the state is viable (braking distance
    # 0.05 + 0.05 rad from q = −0.5) and the position and viability bounds are far
    b = bounds(-0.5, V_MAX, a_max=1000.0)
    assert b.upper[0] == 0.0 and b.lower[0] == -1000.0


def test_an_unlimited_joint_gets_only_the_acceleration_bound():
    b = bounds([0.0, 5.0], [3.0, 50.0], q_min=-np.inf, q_max=np.inf, v_max=np.inf)
    np.testing.assert_array_equal(b.lower, [-A_MAX, -A_MAX])
    np.testing.assert_array_equal(b.upper, [A_MAX, A_MAX])
    # q_min ≥ q_max is "no range" (Pinocchio's convention), v_max ≤ 0 "no limit"
    b = bounds(7.0, 50.0, q_min=1.0, q_max=1.0, v_max=0.0)
    assert (b.lower[0], b.upper[0]) == (-A_MAX, A_MAX)


def test_a_joint_beyond_its_limit_is_pushed_back_at_the_acceleration_bound():
    """Outside the range the interval is empty: the rule returns the nearest point of ±a_max."""
    b = bounds(1.01, 0.0)
    # position: a ≤ 2 (1 − 1.01)/dt² = −200, below −a_max: the closest consistent point is −50
    assert b.lower.tolist() == [-A_MAX] and b.upper.tolist() == [-A_MAX]
    assert b.gap[0] == pytest.approx(150.0, rel=1e-12) and not b.consistent
    # A small excess: a ≤ 2 (1 − 1.0001)/dt² = −2, within a_max, and the interval is not empty
    b = bounds(1.0001, 0.0)
    assert b.upper[0] == pytest.approx(-2.0, rel=1e-9) and b.lower[0] == -A_MAX


def test_conflicting_bounds_meet_in_the_middle_and_are_never_nan():
    # A tiny range entered fast: the position bounds conflict with each other and with a_max.
    b = bounds([0.0, 0.0], [0.5, -0.5], q_min=-1e-4, q_max=1e-4, a_max=1e3)
    assert np.all(b.lower <= b.upper) and np.all(np.isfinite(b.lower))
    assert np.all(b.gap > 0)
    np.testing.assert_array_equal(b.lower, b.upper)
    # Beyond the velocity limit both ways: the velocity bound asks more than a_max.
    b = bounds([0.0, 0.0], [20.0, -20.0], a_max=1.0, q_min=-np.inf, q_max=np.inf)
    np.testing.assert_array_equal(b.upper, [-1.0, 1.0])
    np.testing.assert_array_equal(b.lower, b.upper)


def random_viable_states(rng, n):
    """n joints with random limits, a_max and a viable state each (rejection sampling)."""
    q_min = -rng.uniform(0.1, 2.0, n)
    q_max = rng.uniform(0.1, 2.0, n)
    v_max = rng.uniform(0.5, 5.0, n)
    a_max = rng.uniform(1.0, 100.0, n)
    q, v = np.zeros(n), np.zeros(n)
    todo = np.ones(n, dtype=bool)
    while todo.any():
        k = int(todo.sum())
        q[todo] = rng.uniform(q_min[todo], q_max[todo])
        v[todo] = rng.uniform(-v_max[todo], v_max[todo])
        up = q + np.maximum(v, 0) * (DT / 2 + np.maximum(v, 0) / (2 * a_max)) <= q_max
        down = q + np.minimum(v, 0) * (DT / 2 - np.minimum(v, 0) / (2 * a_max)) >= q_min
        todo &= ~(up & down)
        assert k > 0
    return q, v, q_min, q_max, v_max, a_max


@pytest.mark.parametrize("dt", [1e-3, 1e-2])
def test_the_worst_admissible_accelerations_never_leave_the_limits(dt):
    """Viability: 400 random viable joints, 2000 steps each of an adversarial double integrator.

    Each step takes an acceleration at a bound: the one towards the limit the joint moves to
    (the worst case for the position limits), a random bound one step in ten. Round-off: the
    adversary rides the boundaries exactly, so a state can be outside by the round-off of one
    update, |q| ε ≈ 2e-16 rad; through a ≤ 2 (q_max − q⁺)/dt² that is an empty interval of
    at most ≈ 4e-16/dt² (4e-10 rad/s² at 1 ms); allowed: 1e-12 rad and 1e-12 rad/s on the
    limits, and a gap of 1e3 ε/dt².
    """
    rng = np.random.default_rng(7)
    q, v, q_min, q_max, v_max, a_max = random_viable_states(rng, 400)
    limits = JointLimits(q_min, q_max, v_max, a_max)
    worst_pos, worst_vel, worst_gap = -np.inf, -np.inf, 0.0
    for _ in range(2000):
        b = limits.acceleration_bounds(q, v, dt)
        assert np.all(b.lower <= b.upper)
        worst_gap = max(worst_gap, float(b.gap.max()))
        towards_upper = v > 0
        towards_upper |= (v == 0) & (q > 0.5 * (q_min + q_max))
        flip = rng.random(q.size) < 0.1
        towards_upper ^= flip & (rng.random(q.size) < 0.5)
        a = np.where(towards_upper, b.upper, b.lower)
        q, v = q + dt * v + 0.5 * dt * dt * a, v + dt * a
        worst_pos = max(worst_pos, float(np.max(q - q_max)), float(np.max(q_min - q)))
        worst_vel = max(worst_vel, float(np.max(np.abs(v) - v_max)))
    assert worst_pos <= 1e-12
    assert worst_vel <= 1e-12
    assert worst_gap <= 1e3 * np.finfo(float).eps / dt**2


def test_the_limits_of_a_robot_come_from_its_urdf():
    robot = wbc.load_robot("icub", geometry=False)
    limits = JointLimits.from_robot(robot)
    model = robot.model
    np.testing.assert_array_equal(limits.lower, model.lowerPositionLimit[robot.actuated_q])
    np.testing.assert_array_equal(limits.upper, model.upperPositionLimit[robot.actuated_q])
    np.testing.assert_array_equal(limits.velocity, model.velocityLimit[robot.actuated_v])
    assert np.all(limits.acceleration == DEFAULT_ACCELERATION_LIMIT)
    q = robot.standing_configuration(("l_sole", "r_sole"))[robot.actuated_q]
    b = limits.acceleration_bounds(q, np.zeros(robot.na), 1e-3)
    assert isinstance(b, AccelerationBounds) and b.consistent
    # the standing posture is far from every limit: only the acceleration bound is active
    np.testing.assert_array_equal(b.upper, DEFAULT_ACCELERATION_LIMIT)
    with pytest.raises(InvalidParameter):
        JointLimits.from_robot(robot, acceleration=0.0)
    with pytest.raises(InvalidParameter):
        JointLimits.from_robot(robot, acceleration=np.ones(3))


def test_the_joint_limits_record_gives_the_functions_bounds():
    rng = np.random.default_rng(3)
    q_min, q_max = -rng.uniform(0.1, 1, 5), rng.uniform(0.1, 1, 5)
    q_min[0], q_max[1] = -np.inf, np.inf  # missing limits too
    v_max, a_max = np.array([1.0, np.inf, 2.0, 0.0, 3.0]), rng.uniform(1, 50, 5)
    limits = JointLimits(q_min, q_max, v_max, a_max)
    for _ in range(20):
        q, v = rng.uniform(-1.2, 1.2, 5), rng.uniform(-3, 3, 5)
        b = limits.acceleration_bounds(q, v, 2e-3)
        c = compute_acceleration_bounds(q, v, q_min, q_max, v_max, a_max, 2e-3)
        np.testing.assert_array_equal(b.lower, c.lower)
        np.testing.assert_array_equal(b.upper, c.upper)
    with pytest.raises(InvalidParameter):
        limits.acceleration_bounds(np.full(5, np.nan), np.zeros(5), 1e-3)
    with pytest.raises(InvalidParameter):
        limits.acceleration_bounds(np.zeros(5), np.zeros(5), 0.0)
    with pytest.raises(InvalidParameter):
        limits.acceleration_bounds(np.zeros(4), np.zeros(4), 1e-3)


@pytest.mark.parametrize(
    "kw",
    [{"dt": 0.0}, {"dt": math.nan}, {"a_max": -1.0}, {"a_max": math.inf}, {"q_min": math.nan}],
)
def test_invalid_arguments_raise(kw):
    with pytest.raises(InvalidParameter):
        bounds(0.0, 0.0, **kw)


def test_a_non_finite_state_or_wrong_shape_raises():
    with pytest.raises(InvalidParameter):
        bounds(math.nan, 0.0)
    with pytest.raises(InvalidParameter):
        bounds(0.0, math.inf)
    with pytest.raises(InvalidParameter):
        bounds([0.0, 0.0], 0.0, q_max=[1.0, 1.0, 1.0])
    with pytest.raises(InvalidParameter):
        compute_acceleration_bounds(np.zeros((2, 2)), 0.0, -1, 1, 1, 1, DT)
