"""The dynamic lifter: model, profiles, inverse kinematics/dynamics, optimizer, playback."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import ConfigError, InvalidGain, InvalidParameter, WbcError
from wbc.model.loading import build_robot
from wbc.model.urdf import urdf_differences
from wbc.planning import (
    ComputedTorqueTracker,
    LifterKinematics,
    LiftTask,
    PiecewiseConstantAcceleration,
    UnreachableTarget,
    bang_bang_profile,
    comparison_trajectory,
    compute_joint_torques,
    end_state_map,
    evaluate_lift,
    lifter_urdf,
    load_lifter,
    optimize_lift,
    rest_to_rest_profile,
    simulate_playback,
)
from wbc.planning.lifting import BODY_FRAME, LIFTER_JOINTS, LOAD_FRAME, URDF_FILENAME
from wbc.resources import urdf_path

G = 9.81
EXAMPLE = Path(__file__).resolve().parents[2] / "examples" / "lifter_dynamic_lift.py"


@pytest.fixture(scope="module")
def robot() -> wbc.Robot:
    return load_lifter()


@pytest.fixture(scope="module")
def kin(robot: wbc.Robot) -> LifterKinematics:
    return LifterKinematics.from_robot(robot)


@pytest.fixture(scope="module")
def optimization(robot: wbc.Robot):
    return optimize_lift(robot, LiftTask())


# --------------------------------------------------------------------------- model
def test_shipped_urdf_is_the_generator_default() -> None:
    """Compared as parsed values, not text (see test_shipped_flexible_arm_is_the_generated_one)."""
    assert urdf_differences(urdf_path(URDF_FILENAME).read_text(), lifter_urdf()) == []


@pytest.mark.parametrize("load_mass", [5.0, 20.0, 35.0])
def test_masses_and_structure(load_mass: float) -> None:
    r = load_lifter(load_mass)
    assert r.actuated_joints == LIFTER_JOINTS
    assert not r.floating_base
    assert r.mass == pytest.approx(38.0 + load_mass, abs=1e-12)
    data = r.model.createData()
    # standing straight (q = 0): legs 0.8 m, arms hanging 0.6 m below the body centroid
    pin.framesForwardKinematics(r.model, data, np.zeros(4))
    np.testing.assert_allclose(data.oMf[r.frame_id(BODY_FRAME)].translation, [0, 0, 0.8])
    np.testing.assert_allclose(data.oMf[r.frame_id(LOAD_FRAME)].translation, [0, 0, 0.2])
    # the load's mass sits at the load frame
    load = r.model.frames[r.frame_id(LOAD_FRAME)]
    elbow = r.model.getJointId("elbow")
    assert load.parentJoint == elbow
    assert r.model.inertias[elbow].mass == pytest.approx(2.0 + load_mass)


def test_kinematics_rejects_other_robots() -> None:
    bad = lifter_urdf().replace('<axis xyz="0.0 1.0 0.0" />', '<axis xyz="1 0 0"/>')
    assert bad != lifter_urdf()
    with pytest.raises(ConfigError):
        LifterKinematics.from_robot(build_robot(bad, name="x", floating_base=False))


# --------------------------------------------------------------------------- kinematics
@pytest.mark.parametrize("offset", [0.0, 0.12])
def test_inverse_kinematics_matches_pinocchio(robot, kin, offset: float) -> None:
    """IK, then Pinocchio FK / frame Jacobian / classical acceleration give back the task."""
    rng = np.random.default_rng(3)
    n = 25
    yb = rng.uniform(0.35, 0.78, n)
    yl = yb - rng.uniform(0.2, 0.5, n)
    pb = np.stack([np.zeros(n), yb], axis=1)
    pl = np.stack([np.full(n, offset), yl], axis=1)
    vb, vl, ab, al = (np.stack([np.zeros(n), rng.normal(size=n)], axis=1) for _ in range(4))
    q, v, a = kin.inverse_kinematics(pb, pl, vb, vl, ab, al)
    model, data = robot.model, robot.model.createData()
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for k in range(n):
        pin.forwardKinematics(model, data, q[k], v[k], a[k])
        pin.updateFramePlacements(model, data)
        for frame, p, vel, acc in ((BODY_FRAME, pb, vb, ab), (LOAD_FRAME, pl, vl, al)):
            fid = robot.frame_id(frame)
            x = data.oMf[fid].translation
            np.testing.assert_allclose([x[0], x[2]], p[k], atol=1e-9)
            lin_v = pin.getFrameVelocity(model, data, fid, lwa).linear
            np.testing.assert_allclose([lin_v[0], lin_v[2]], vel[k], atol=1e-9)
            lin_a = pin.getFrameClassicalAcceleration(model, data, fid, lwa).linear
            np.testing.assert_allclose([lin_a[0], lin_a[2]], acc[k], atol=1e-8)
    # documented branches: knee in front (q_knee < 0), elbow in front (q_elbow > 0)
    assert np.all(q[:, 1] < 0) and np.all(q[:, 3] > 0)


def test_reach_limits_are_the_knee_and_elbow_limits(robot, kin) -> None:
    legs = kin.leg_reach_limits()
    arms = kin.arm_reach_limits()
    for bound, expected_knee in ((legs[0], kin.lower[1]), (legs[1], kin.upper[1])):
        q, _, _ = kin.inverse_kinematics([0.0, bound], [0.0, bound - 0.4])
        assert q[1] == pytest.approx(expected_knee, abs=1e-7)
    for bound, expected_elbow in ((arms[0], kin.upper[3]), (arms[1], kin.lower[3])):
        q, _, _ = kin.inverse_kinematics([0.0, 0.7], [0.0, 0.7 - bound])
        assert q[3] == pytest.approx(expected_elbow, abs=1e-7)


# --------------------------------------------------------------------------- profiles
def test_rest_to_rest_profile_continuity_and_closed_forms() -> None:
    rng = np.random.default_rng(7)
    bp = np.concatenate([[0.0], np.sort(rng.uniform(0.1, 1.9, 5)), [2.0]])
    prof = rest_to_rest_profile(bp, rng.normal(0, 3, 4), 0.3, 1.1)
    eps = 1e-9
    p_lo, v_lo, _ = prof.evaluate(bp[1:-1] - eps)
    p_hi, v_hi, _ = prof.evaluate(bp[1:-1] + eps)
    np.testing.assert_allclose(p_lo, p_hi, atol=1e-8)
    np.testing.assert_allclose(v_lo, v_hi, atol=1e-7)
    p, v, _ = prof.evaluate(np.array([0.0, 2.0]))
    np.testing.assert_allclose(p, [0.3, 1.1], atol=1e-12)
    np.testing.assert_allclose(v, [0.0, 0.0], atol=1e-12)
    # integrate the acceleration numerically (independent of the closed-form states)
    t = np.linspace(0.0, 2.0, 400_001)
    p_t, v_t, a_t = prof.evaluate(t)
    v_num = np.concatenate([[0.0], np.cumsum(0.5 * (a_t[1:] + a_t[:-1]) * np.diff(t))])
    p_num = 0.3 + np.concatenate([[0.0], np.cumsum(0.5 * (v_num[1:] + v_num[:-1]) * np.diff(t))])
    np.testing.assert_allclose(v_t, v_num, atol=1e-3)
    np.testing.assert_allclose(p_t, p_num, atol=1e-4)
    # ∫a² = Σ A_i² Δ_i and the end-state map
    assert np.sum(0.5 * (a_t[1:] ** 2 + a_t[:-1] ** 2) * np.diff(t)) == pytest.approx(
        prof.integral_of_squared_acceleration(), rel=1e-3
    )
    np.testing.assert_allclose(end_state_map(bp) @ prof.accelerations, [0.0, 0.8], atol=1e-12)
    # extremes of p are at breakpoints or stationary times
    cand = np.concatenate([bp, prof.stationary_times()])
    assert prof.evaluate(cand)[0].max() == pytest.approx(p_t.max(), abs=1e-9)
    assert prof.evaluate(cand)[0].min() == pytest.approx(p_t.min(), abs=1e-9)


def test_bang_bang_closed_form() -> None:
    """Δ = 0.5 m in T = 1.5 s: a = ±4Δ/T², peak speed 2Δ/T, ∫a² = 16Δ²/T³."""
    prof = bang_bang_profile(0.1, 0.6, 1.5)
    np.testing.assert_allclose(prof.accelerations, [4 * 0.5 / 1.5**2, -4 * 0.5 / 1.5**2])
    _, v, _ = prof.evaluate(0.75)
    assert v == pytest.approx(2 * 0.5 / 1.5)
    assert prof.integral_of_squared_acceleration() == pytest.approx(16 * 0.25 / 1.5**3)
    assert prof.final_position == pytest.approx(0.6)
    assert prof.final_velocity == pytest.approx(0.0, abs=1e-15)


# --------------------------------------------------------------------------- dynamics
def test_rnea_torques_equal_crba_plus_nle(robot, kin) -> None:
    rng = np.random.default_rng(11)
    q = rng.uniform(kin.lower, kin.upper, (10, 4))
    v = rng.normal(size=(10, 4))
    a = rng.normal(size=(10, 4))
    tau = compute_joint_torques(robot, q, v, a)
    data = robot.model.createData()
    for k in range(10):
        m = pin.crba(robot.model, data, q[k])
        m = np.triu(m) + np.triu(m, 1).T
        h = pin.nonLinearEffects(robot.model, data, q[k], v[k])
        np.testing.assert_allclose(tau[k], m @ a[k] + h, atol=1e-9)


@pytest.mark.parametrize("load_mass", [10.0, 20.0])
def test_static_torques_balance_gravity(kin, load_mass: float) -> None:
    """At rest: τ_ankle = −M g x_com and τ_shoulder = −m_arm+load g (x_sub − x_shoulder)."""
    r = load_lifter(load_mass)
    q, _, _ = kin.inverse_kinematics([0.0, 0.6], [0.1, 0.25])
    tau = compute_joint_torques(r, q[None], np.zeros((1, 4)), np.zeros((1, 4)))[0]
    data = r.model.createData()
    com = pin.centerOfMass(r.model, data, q)
    assert tau[0] == pytest.approx(-r.mass * G * com[0], rel=1e-12)
    sh, el = r.model.getJointId("shoulder"), r.model.getJointId("elbow")
    pin.forwardKinematics(r.model, data, q)
    bodies = [r.model.inertias[j] for j in (sh, el)]
    x = [data.oMi[j].act(body.lever)[0] for j, body in zip((sh, el), bodies, strict=True)]
    m = [body.mass for body in bodies]
    assert sum(m) == pytest.approx(4.0 + load_mass)
    x_sh = data.oMi[sh].translation[0]
    moment = G * sum(mi * (xi - x_sh) for mi, xi in zip(m, x, strict=True))
    assert tau[2] == pytest.approx(-moment, rel=1e-12)


def test_quadrature_matches_a_fine_uniform_grid(robot) -> None:
    traj = comparison_trajectory(robot, LiftTask())
    ev = evaluate_lift(robot, traj)
    t = np.linspace(0.0, traj.duration, 20_001)
    q, v, a = traj.joint_motion(t)
    tau = compute_joint_torques(robot, q, v, a)
    np.testing.assert_allclose(ev.integrals, np.trapezoid(tau**2, t, axis=0), rtol=1e-4)
    assert ev.pi == pytest.approx(np.max(ev.weights * ev.integrals))


# --------------------------------------------------------------------------- optimizer
def test_comparison_is_simultaneous_bang_bang(robot) -> None:
    task = LiftTask()
    traj = comparison_trajectory(robot, task)
    T = task.duration
    for prof, d in (
        (traj.body, task.body_end - task.body_start),
        (traj.load, task.load_end - task.load_start),
    ):
        np.testing.assert_allclose(prof.breakpoints, [0, T / 2, T])
        np.testing.assert_allclose(prof.accelerations, [4 * d / T**2, -4 * d / T**2])


def test_optimizer_lowers_pi_by_20_percent(optimization) -> None:
    res = optimization
    comp, opt = res.comparison_evaluation, res.optimized_evaluation
    assert res.success, res.message
    assert opt.pi <= 0.8 * comp.pi
    assert res.reduction >= 0.2
    assert opt.pi == pytest.approx(np.max(opt.weights * opt.integrals))
    # the weakest motors (arms, weight 4) heat less too
    assert opt.integrals[3] < comp.integrals[3]


def test_optimized_lift_meets_its_constraints(robot, kin, optimization) -> None:
    traj = optimization.optimized
    task = traj.task
    for prof, end in ((traj.body, task.body_end), (traj.load, task.load_end)):
        assert prof.final_position == pytest.approx(end, abs=1e-12)
        assert prof.final_velocity == pytest.approx(0.0, abs=1e-12)
        assert prof.velocity0 == 0.0
        assert np.all(np.diff(prof.breakpoints) > 0)
    # The joint limits hold along the whole lift, not only at the optimizer's samples: checked
    # on a dense grid (20001 times, 75 µs apart, none of them an optimizer sample) and at
    # the breakpoints and the stationary points of Y and y. The optimizer tightens every limit by
    # its tolerance (1e-6) and stops only below that violation, so the limits hold exactly;
    # the 1e-12 rad allowed here is the rounding of the inverse kinematics (arccos next to the
    # knee stop amplifies 1e-16 in its argument by 1/sin(0.1) ≈ 10).
    assert optimization.success, optimization.message
    t = np.linspace(0.0, traj.duration, 20001)
    stationary = traj.body.stationary_times(), traj.load.stationary_times()
    q_extra, _, _ = traj.joint_motion(np.concatenate([traj.breakpoints(), *stationary]))
    q, v, a = traj.joint_motion(t)
    for qs in (q, q_extra):
        assert np.all(qs >= kin.lower - 1e-12), (qs.min(axis=0) - kin.lower).tolist()
        assert np.all(qs <= kin.upper + 1e-12), (kin.upper - qs.max(axis=0)).tolist()
    tau = compute_joint_torques(robot, q, v, a)
    assert np.all(np.abs(tau) <= robot.torque_limits * 1.001)
    # forward kinematics at T puts the load on target
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q[-1])
    p = data.oMf[robot.frame_id(LOAD_FRAME)].translation
    np.testing.assert_allclose([p[0], p[2]], [task.load_offset_x, task.load_end], atol=1e-9)


# --------------------------------------------------------------------------- playback
def _euler_playback(robot, traj, dt=1e-3, settle=0.3) -> np.ndarray:
    """Semi-implicit Euler with pin.aba (independent of wbc.simulation)."""
    tracker = ComputedTorqueTracker(robot, traj, kp=400.0, kd=40.0)
    model, data = robot.model, robot.model.createData()
    q, v, _ = tracker.reference(0.0)
    v = v.copy()
    for k in range(round((traj.duration + settle) / dt)):
        tau = tracker.compute(k * dt, q, v)
        v = v + dt * pin.aba(model, data, q, v, tau)
        q = q + dt * v
    return q


def test_playback_reaches_the_load_target(robot, optimization) -> None:
    traj = optimization.optimized
    q = _euler_playback(robot, traj)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    p = data.oMf[robot.frame_id(LOAD_FRAME)].translation
    err = np.hypot(p[0] - traj.task.load_offset_x, p[2] - traj.task.load_end)
    assert err < 5e-3


@pytest.mark.skipif(importlib.util.find_spec("wbc.simulation") is None, reason="no simulator")
def test_playback_on_the_wbc_simulator(robot, optimization) -> None:
    pb = simulate_playback(robot, optimization.optimized)
    assert pb.final_load_error < 5e-3
    assert pb.load[0, 1] == pytest.approx(LiftTask().load_start, abs=1e-9)


# --------------------------------------------------------------------------- bad input
@pytest.fixture
def no_optimization(monkeypatch):
    import scipy.optimize

    def fail(*args, **kwargs):
        raise AssertionError("the optimizer must not start")

    monkeypatch.setattr(scipy.optimize, "minimize", fail)


@pytest.mark.parametrize("mass", [0.0, -5.0, float("nan")])
def test_non_positive_load_mass(mass: float) -> None:
    with pytest.raises(InvalidParameter):
        load_lifter(mass)
    with pytest.raises(InvalidParameter):
        lifter_urdf(mass)


@pytest.mark.parametrize(
    "task",
    [
        LiftTask(body_end=0.85),  # legs too short
        LiftTask(load_start=-0.1),  # arms too short at the start
        LiftTask(body_end=0.7995),  # reachable but past the knee stop
        LiftTask(load_end=0.75),  # elbow past its limit (load too close to the body)
    ],
)
def test_infeasible_targets(robot, no_optimization, task: LiftTask) -> None:
    with pytest.raises(UnreachableTarget) as err:
        optimize_lift(robot, task)
    assert isinstance(err.value, WbcError)
    with pytest.raises(UnreachableTarget):
        comparison_trajectory(robot, task)


@pytest.mark.parametrize(
    "breakpoints",
    [[0.0, 0.75, 0.5, 1.0, 1.5], [0.0, 0.4, 0.75, 0.75, 1.5], [0.1, 0.4, 0.75, 1.0, 1.5]],
)
def test_segment_times_not_increasing(robot, no_optimization, breakpoints) -> None:
    with pytest.raises(InvalidParameter, match=r"increasing|start at t = 0"):
        optimize_lift(robot, LiftTask(), initial_breakpoints=breakpoints)
    with pytest.raises(InvalidParameter):
        PiecewiseConstantAcceleration(np.array(breakpoints), np.zeros(4), 0.0)
    with pytest.raises(InvalidParameter):
        rest_to_rest_profile(breakpoints, np.zeros(2), 0.0, 1.0)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"segments": 1},
        {"segments": 5},  # odd without breakpoints: T/2 is not a switching time
        {"initial_breakpoints": [0.0, 0.3, 0.6, 1.0, 1.5]},  # no T/2
        {"initial_breakpoints": [0.0, 0.5, 1.5]},  # wrong count
        {"weights": [1.0, 1.0, -1.0, 1.0]},
        {"weights": [1.0, 1.0]},
    ],
)
def test_bad_optimizer_options(robot, no_optimization, kwargs) -> None:
    with pytest.raises(InvalidParameter):
        optimize_lift(robot, LiftTask(), **kwargs)


def test_bad_task_and_gains(robot) -> None:
    with pytest.raises(InvalidParameter):
        LiftTask(duration=0.0)
    with pytest.raises(InvalidParameter):
        LiftTask(body_start=float("inf"))
    traj = comparison_trajectory(robot, LiftTask())
    with pytest.raises(InvalidGain):
        ComputedTorqueTracker(robot, traj, kp=-1.0)
    with pytest.raises(InvalidGain):
        ComputedTorqueTracker(robot, traj, kd=[1.0, 2.0])
    with pytest.raises(InvalidParameter):
        PiecewiseConstantAcceleration(np.array([0.0, 1.0]), np.zeros(2), 0.0)


# --------------------------------------------------------------------------- example
def _load_example():
    spec = importlib.util.spec_from_file_location("lifter_dynamic_lift", EXAMPLE)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_example_smoke(tmp_path: Path, capsys) -> None:
    example = _load_example()
    out_json = tmp_path / "lift.json"
    argv = ["--duration", "1.0", "--seed", "1", "--json", str(out_json)]
    if importlib.util.find_spec("matplotlib") is not None:
        argv += ["--plot", str(tmp_path / "lift.png")]
    out = example.main(argv)
    data = json.loads(out_json.read_text())
    assert set(data) >= {
        "pi_comparison",
        "pi_optimized",
        "integral_tau2_comparison",
        "integral_tau2_optimized",
        "final_load_error_m",
    }
    assert set(data["integral_tau2_optimized"]) == set(LIFTER_JOINTS)
    assert data["pi_optimized"] < data["pi_comparison"]
    assert data["final_load_error_m"] < 5e-3
    assert out["pi_optimized"] == data["pi_optimized"]
    assert "PI = max_j w_j" in capsys.readouterr().out
    if "--plot" in argv:
        assert (tmp_path / "lift.png").stat().st_size > 0
