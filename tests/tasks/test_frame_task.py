"""FrameTask: input checks, residual and Jacobian, and a frame of the reference following a target.

The Jacobian is checked against finite differences on the manifold (``pin.integrate``); the
reference's tracking against forward kinematics of q^d and against the analytic solution of
the filter's error dynamics; the closed loop against the issue's 5 mm tracking requirement.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import ConfigError, FrameNotFound, InvalidGain, InvalidParameter
from wbc.tasks import FrameTask


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub")


def _placement(robot: wbc.Robot, q: np.ndarray, frame: str) -> pin.SE3:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return data.oMf[robot.frame_id(frame)].copy()


def test_bad_input_raises(icub: wbc.Robot) -> None:
    with pytest.raises(FrameNotFound):
        FrameTask(icub, "no_such_frame")
    for mask in ("xy", [True] * 5, [False] * 6, [1, 0, 0, 0, 0, 0], 3):
        with pytest.raises(InvalidParameter):
            FrameTask(icub, "r_hand", mask=mask)  # type: ignore[arg-type]
    with pytest.raises(InvalidGain):
        FrameTask(icub, "r_hand", kp=-1.0)
    with pytest.raises(InvalidGain):
        FrameTask(icub, "r_hand", kp=10.0, kd=-1.0)
    with pytest.raises(InvalidGain):
        FrameTask(icub, "r_hand", kp=math.nan)
    task = FrameTask(icub, "r_hand")
    with pytest.raises(ConfigError, match="set_target"):
        task.error(icub.q0)
    with pytest.raises(ConfigError):
        task.target  # noqa: B018
    with pytest.raises(InvalidParameter):
        task.set_target(np.eye(4))  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter):
        task.set_target(pin.SE3.Identity(), velocity=np.zeros(5))
    with pytest.raises(InvalidParameter):
        task.set_target(pin.SE3.Identity(), acceleration=[math.inf] * 6)


def test_mask_dim_and_repr(icub: wbc.Robot) -> None:
    assert FrameTask(icub, "r_hand", mask="xyz").dim == 3
    assert FrameTask(icub, "r_hand", mask="rpy").dim == 3
    assert FrameTask(icub, "r_hand", mask=[True, False, True, False, False, True]).dim == 3
    task = FrameTask(icub, "r_hand", mask="all", kp=100.0, name="hand")
    assert task.dim == 6
    assert task.kd == pytest.approx(20.0)  # critically damped: 2 √K_p
    text = repr(task)
    assert "hand" in text and "kp=100" in text and "kd=20" in text and "r_hand" in text


def test_error_and_jacobian_against_finite_differences(icub: wbc.Robot) -> None:
    """e(q ⊕ ε δ) − e(q) = ε J δ + O(ε²), at the target (where log₃'s Jacobian is I)."""
    rng = np.random.default_rng(3)
    q = icub.q0
    task = FrameTask(icub, "r_hand", mask=[True, True, False, True, False, True])
    task.set_target(_placement(icub, q, "r_hand"))
    assert np.abs(task.error(q)).max() < 1e-14
    jac = task.jacobian(q)
    assert jac.shape == (4, icub.nv)
    eps = 1e-6
    for _ in range(3):
        delta = rng.standard_normal(icub.nv)
        fd = (task.error(pin.integrate(icub.model, q, eps * delta)) - task.error(q)) / eps
        # remainder O(ε |δ|² · curvature) with |δ| ≈ 6 and lever arms ≤ 1 m: < 1e-4
        np.testing.assert_allclose(fd, jac @ delta, atol=1e-4)
    # a displaced target: the position rows are the plain difference
    target = _placement(icub, q, "r_hand")
    target.translation = target.translation + np.array([0.01, -0.02, 0.03])
    task = FrameTask(icub, "r_hand", mask="xyz")
    task.set_target(target)
    np.testing.assert_allclose(task.error(q), [-0.01, 0.02, -0.03], atol=1e-15)


def _moving_target(p0: pin.SE3, t: float, amplitude: float, omega: float) -> tuple:
    """y(t) = a (1 − cos ω t): starts at rest, with its exact velocity and acceleration."""
    target = p0.copy()
    target.translation = p0.translation + np.array([0.0, amplitude * (1 - math.cos(omega * t)), 0])
    velocity = np.zeros(6)
    velocity[1] = amplitude * omega * math.sin(omega * t)
    acceleration = np.zeros(6)
    acceleration[1] = amplitude * omega**2 * math.cos(omega * t)
    return target, velocity, acceleration


def test_reference_and_closed_loop_follow_a_moving_target(icub: wbc.Robot) -> None:
    """The hand of q^d follows a target moving 3 cm; in closed loop the hand follows too.

    Reference: with the feed-forward, the filter follows the target's predicted motion
    exactly; what it does not predict is the jump of the target's acceleration at the start
    (a ω² = 0.3 m/s²), which enters the error as a velocity dt · Δa and decays: |e| ≤
    dt Δa / (ω_n e) with ω_n = √K_p = 20 (critically damped), 5.5e-6 m. The one
    Gauss–Newton step per tick leaves the frame of q^d within the step's quadratic residual
    (the target moves ≤ 0.1 mm per tick): 1e-5 m covers both. Closed loop: the issue's
    requirement for a swing frame, 5 mm.
    """
    robot = icub
    ctrl = wbc.momentum_balance(robot, backend="python")
    sim = wbc.Simulator(robot, dt=0.001)
    for _ in range(50):
        sim.actuate(ctrl.compute(sim.time, sim.q, sim.v))
    q_ref = ctrl.posture_reference_state()
    assert q_ref is not None
    p0 = _placement(robot, q_ref[0], "r_hand")
    task = FrameTask(robot, "r_hand", mask="xyz", kp=400.0, name="hand")
    task.set_target(p0)
    ctrl.add_task(task)
    assert ctrl.backend == "python" and set(ctrl.tasks) == {"hand"}
    t_start = sim.time
    amplitude, omega = 0.015, 2 * math.pi * 0.7
    worst_ref, worst_closed, excursion = 0.0, 0.0, 0.0
    for _ in range(800):
        target, vel, acc = _moving_target(p0, sim.time - t_start, amplitude, omega)
        task.set_target(target, vel, acc)
        sim.actuate(ctrl.compute(sim.time, sim.q, sim.v))
        assert ctrl.status.qp_status == "OK"
        state = ctrl.posture_reference_state()
        assert state is not None
        ref = _placement(robot, state[0], "r_hand").translation
        worst_ref = max(worst_ref, float(np.abs(ref - target.translation).max()))
        # the measured hand, one period later, against the target of this tick
        hand = _placement(robot, sim.q, "r_hand").translation
        worst_closed = max(worst_closed, float(np.abs(hand - target.translation).max()))
        excursion = max(excursion, abs(hand[1] - p0.translation[1]))
    assert worst_ref < 1e-5
    assert worst_closed < 5e-3
    # the hand did travel the target's 3 cm (its peak is at t = π/ω = 0.71 s)
    assert excursion > 0.9 * 2 * amplitude
