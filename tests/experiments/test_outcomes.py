"""Honest outcomes: a fall is seen on the true state, separately from a blow-up or the
joint-error stop."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.experiments.balance import BalanceSpec, run_balance
from wbc.experiments.outcomes import (
    GROUND_CLEARANCE_M,
    SOLE_LIFT_M,
    SOLE_TILT_RAD,
    FallDetector,
    LimitMonitor,
)


@pytest.fixture(scope="module")
def robot():
    return wbc.load_robot("icub", geometry=False)


def moved(robot, q, placement):
    """q with the whole robot moved rigidly by ``placement`` (world frame)."""
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q)
    base = placement * data.oMi[1]
    out = q.copy()
    out[:7] = pin.SE3ToXYZQUAT(base)
    return out


def test_standing_is_not_a_fall(robot):
    feet = tuple(robot.contacts)
    assert FallDetector(robot, feet, robot.q0).causes(robot.q0) == ()
    one = robot.q0_left_foot
    assert FallDetector(robot, feet[:1], one).causes(one) == ()


def test_a_lifted_or_tilted_sole_is_a_lost_contact(robot):
    feet = tuple(robot.contacts)
    detector = FallDetector(robot, feet, robot.q0)
    up = pin.SE3(np.eye(3), np.array([0.0, 0.0, 1.5 * SOLE_LIFT_M]))
    assert detector.causes(moved(robot, robot.q0, up)) == ("contact_lost",)
    just = pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5 * SOLE_LIFT_M]))
    assert detector.causes(moved(robot, robot.q0, just)) == ()
    # rotate the robot about the left sole's x axis: its origin stays, its normal tilts
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    sole = data.oMf[robot.contact(feet[0]).frame_id]
    for angle, lost in ((1.2 * SOLE_TILT_RAD, True), (0.8 * SOLE_TILT_RAD, False)):
        turn = pin.SE3(pin.rpy.rpyToMatrix(angle, 0.0, 0.0), np.zeros(3))
        about_sole = pin.SE3(np.eye(3), sole.translation) * turn
        about_sole = about_sole * pin.SE3(np.eye(3), -sole.translation)
        q = moved(robot, robot.q0, about_sole)
        single = FallDetector(robot, feet[:1], robot.q0)
        assert ("contact_lost" in single.causes(q)) is lost


def test_a_sinking_robot_drops_and_then_touches_the_ground(robot):
    detector = FallDetector(robot, (), robot.q0)  # no stance sole to lose
    knee = robot.model.getJointId("l_knee")
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, robot.q0)
    knee_height = data.oMi[knee].translation[2] - detector.ground_z
    q = robot.q0.copy()
    q[2] -= knee_height - 2 * GROUND_CLEARANCE_M  # knees just above the clearance
    assert "body_on_ground" not in detector.causes(q)
    q[2] -= 1.5 * GROUND_CLEARANCE_M  # knees inside it
    causes = detector.causes(q)
    assert "body_on_ground" in causes
    assert {"com_drop", "base_drop"} <= set(causes)  # 0.2 m down on a 0.6 m high base
    small = robot.q0.copy()
    small[2] -= 0.05
    assert detector.causes(small) == ()


def test_the_lowest_point_is_the_lowest_watched_frame_or_joint(robot):
    """lowest_point checks each distinct point once, on the joint placements; the reference
    is Pinocchio's own placement of every watched frame and joint (framesForwardKinematics).
    Both are t + R p in double precision: equal to 1e-12 m."""
    model, data = robot.model, robot.model.createData()
    detector = FallDetector(robot, ["l_sole", "r_sole"], robot.q0)
    rng = np.random.default_rng(0)
    for _ in range(20):
        q = pin.integrate(model, robot.q0, rng.normal(size=model.nv))
        pin.framesForwardKinematics(model, data, q)
        heights = [data.oMi[j].translation[2] for j in detector.watched_joints]
        heights += [data.oMf[i].translation[2] for i in detector.watched_frames]
        assert detector.lowest_point(q) == pytest.approx(min(heights), abs=1e-12)


def test_a_hard_chest_push_is_a_fall_not_a_divergence():
    """Regression: after a 2000 N, 0.2 s push on the chest the run stopped at 0.52 s with
    diverged=True and fell=False: the 1 rad joint-error stop fired before a fall was
    looked for. Now it is a fall (the robot is thrown off its feet: 400 N·s on 33 kg)."""
    spec = BalanceSpec(
        duration=3.0, push_force=(2000.0, 0.0, 0.0), push_frame="chest", push_duration=0.2
    )
    result = run_balance(spec, progress=False)
    assert result.fell and not result.diverged and not result.bounded
    assert result.fall_cause in ("contact_lost", "com_drop", "base_drop", "body_on_ground")
    assert spec.push_start <= result.fell_at_s < spec.duration
    assert result.duration_s == pytest.approx(result.fell_at_s + spec.dt)  # stops at the fall


def test_a_short_quiet_run_is_bounded_with_bounded_ticks():
    result = run_balance(BalanceSpec(duration=0.3), progress=False)
    assert result.bounded and not result.joint_error_stop
    assert result.fell_at_s is None and result.fall_cause == ""
    # a warm-started, well-posed stance QP needs 1–5 iterations (measured); the cap is 300
    assert 0 < result.qp_iterations_max <= 10
    assert result.to_json()["bounded"] is True


def test_the_limit_monitor_keeps_the_closest_approach(robot):
    model = robot.model
    iq, iv = np.asarray(robot.actuated_q), np.asarray(robot.actuated_v)
    lower, upper = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
    monitor = LimitMonitor(robot)
    v = np.zeros(robot.nv)
    monitor.update(robot.q0, v)
    q = robot.q0[iq]
    assert monitor.position_margin_min == pytest.approx(min((q - lower).min(), (upper - q).min()))
    assert monitor.velocity_ratio_max == 0.0
    beyond = robot.q0.copy()
    beyond[iq[3]] = upper[3] + 0.05  # 0.05 rad past one limit
    v[iv[2]] = -1.5 * model.velocityLimit[iv[2]]
    monitor.update(beyond, v)
    assert monitor.position_margin_min == pytest.approx(-0.05)
    assert monitor.velocity_ratio_max == pytest.approx(1.5)
    monitor.update(robot.q0, np.zeros(robot.nv))  # a later, calmer state keeps the extremes
    assert monitor.position_margin_min == pytest.approx(-0.05)
