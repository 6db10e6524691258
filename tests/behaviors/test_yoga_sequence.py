"""The YOGA++ sequence driven by recorded sensor values, with a recording controller.

No simulation: a stand-in simulator serves sensor values (the soles' forces from a recorded
series, the rest tracking the commanded references perfectly), and a stand-in controller
records the calls of the run-time task and contact API. The test checks the phase order,
that the unloading and the touchdown wait for the measured forces, and the commands sent.
"""

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.behaviors import YogaBehavior
from wbc.behaviors.yoga import APPROACH_HEIGHT, TOUCHDOWN_FORCE
from wbc.model import robot_spec

DT = 0.01


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


class FakeTask:
    def __init__(self, robot, frame, name):
        self.frame, self.name = frame, name
        self.target: pin.SE3 | None = None

    def set_target(self, placement, velocity, acceleration):
        self.target = placement.copy()


class FakeController:
    def __init__(self, robot):
        self.robot = robot
        self.q_desired = robot.q0.copy()
        self.tasks: dict[str, FakeTask] = {}
        self.calls: list[tuple[Any, ...]] = []
        self.com_reference = None
        self.posture: dict[str, float] = {}

    def add_task(self, task, weight=1.0, priority=1):
        self.tasks[task.name] = task
        self.calls.append(("add_task", task.name))

    def remove_task(self, name, transition_time=0.5):
        del self.tasks[name]
        self.calls.append(("remove_task", name))

    def add_contact(self, name, transition_time, t):
        self.calls.append(("add_contact", name, transition_time, t))

    def remove_contact(self, name, transition_time, t):
        self.calls.append(("remove_contact", name, transition_time, t))

    def posture_reference(self):
        qa = self.q_desired[self.robot.actuated_q].copy()
        for i, j in enumerate(self.robot.actuated_joints):
            qa[i] = self.posture.get(j, qa[i])
        return qa, np.zeros_like(qa)

    def posture_reference_state(self):
        q = self.q_desired.copy()
        model = self.robot.model
        for j, a in self.posture.items():
            q[model.joints[model.getJointId(j)].idx_q] = a
        return q, np.zeros(model.nv), np.zeros(model.nv)

    def set_posture(self, joints, duration=0.0, t=None):
        self.posture.update(joints)
        self.calls.append(("set_posture", dict(joints), duration, t))


class FakeSim:
    """Sensors: f_z from ``forces(t)``, the rest as if every reference were tracked."""

    def __init__(self, robot, controller, forces):
        self.robot, self.controller, self.forces = robot, controller, forces
        self.q = robot.q0.copy()
        self.time = 0.0
        self.paths: list[str] = []
        self.behavior: YogaBehavior | None = None

    def sensor(self, path):
        self.paths.append(path)
        return len(self.paths) - 1

    def sense(self):
        robot, ctrl = self.robot, self.controller
        model, data = robot.model, robot.model.createData()
        pin.framesForwardKinematics(model, data, self.q)
        out = []
        for path in self.paths:
            parts = path.split(".")
            if parts[-2] == "wrench":
                out.append(self.forces(self.time, parts[1]))
            elif parts[1] == "com":
                ref = self.behavior._com_reference.sample(self.time)[0]
                out.append(ref["xyz".index(parts[2])])
            elif parts[-1] == "angle":
                jid = model.getJointId(parts[1])
                home = self.q[model.joints[jid].idx_q]
                out.append(ctrl.posture.get(parts[1], home))
            else:  # frame position: the task's target if tracked, else where it stands
                task = ctrl.tasks.get("swing")
                frame = parts[1]
                if task is not None and task.frame == frame and task.target is not None:
                    p = task.target.translation
                else:
                    p = data.oMf[model.getFrameId(frame)].translation
                out.append(p["xyz".index(parts[3])])
        return np.array(out)


@dataclass
class Tick:
    t: float
    sim: FakeSim


def _run(robot, forces, postures=2, side="left", n=20000):
    ctrl = FakeController(robot)
    sim = FakeSim(robot, ctrl, forces)
    behavior = YogaBehavior(
        robot, ctrl, sim, side=side, postures=postures, frame_task_factory=FakeTask
    )
    sim.behavior = behavior
    for k in range(n):
        sim.time = (k + 1) * DT
        if behavior(Tick(k * DT, sim)):
            break
    return behavior, ctrl


def test_left_sequence_waits_for_the_measured_forces(icub):
    """The right foot's f_z stays at 150 N until 9 s (past the unloading ramp), so the
    unloading ends at 9 s; it reads 0 N in the air and rises at 0.5 N/tick from 40 s, long
    after the descent began: touchdown is the first tick above 50 N."""
    weight = icub.mass * 9.81
    touch_start = 40.0

    def forces(t, contact):
        if contact == "l_sole":
            return weight
        if t < 9.0:
            return 150.0
        if t < touch_start:
            return 0.0
        return 0.5 * round((t - touch_start) / DT)

    behavior, ctrl = _run(icub, forces)
    spec = robot_spec("icub").yoga
    names = [p["name"] for p in behavior.machine.phase_log()]
    assert names == [
        "two_feet",
        "com_to_left",
        "unload_r_sole",
        "lift_r_sole",
        "balance_left",
        "yoga_left_1_knee_up",
        "yoga_left_2_leg_forward",
        "prepare_r_sole",
        "touchdown_r_sole",
        "load_r_sole",
        "com_to_middle_left",
        "done",
    ]
    phases = {p["name"]: p for p in behavior.machine.phase_log()}
    assert phases["unload_r_sole"]["end_s"] == pytest.approx(9.0, abs=1e-9)
    first_above = touch_start + DT * (math.floor(TOUCHDOWN_FORCE / 0.5) + 1)
    assert phases["touchdown_r_sole"]["end_s"] == pytest.approx(first_above, abs=1e-9)
    assert phases["com_to_left"]["end_s"] - phases["com_to_left"]["start_s"] == pytest.approx(
        spec.com_duration, abs=DT + 1e-9
    )
    # the commands, in order: contact out, swing task in (lift) until the foot has landed
    kinds = [c[0] for c in ctrl.calls if c[0] != "set_posture"]
    assert kinds == ["remove_contact", "add_task", "add_contact", "remove_task"]
    removal = next(c for c in ctrl.calls if c[0] == "remove_contact")
    assert removal[1:] == ("r_sole", spec.contact_transition, phases["unload_r_sole"]["start_s"])
    postures = [c for c in ctrl.calls if c[0] == "set_posture"]
    knee_up = postures[1]  # after the freeze
    assert knee_up[1] == pytest.approx(
        {j: math.radians(a) for j, a in spec.postures[0].joints_deg.items()}
    )
    assert knee_up[2] == spec.postures[0].duration
    # preparing the touchdown sends every joint to q^d as it was at the freeze (the frame task
    # holds the foot, so the swing leg's angles follow the stance leg and torso: with those at
    # their start values the leg settled 5.7° off in closed loop), and the way back sends
    # every joint to its start
    prepare, back = postures[-2], postures[-1]
    home = dict(zip(icub.actuated_joints, ctrl.q_desired[icub.actuated_q], strict=True))
    assert set(prepare[1]) == set(icub.actuated_joints)
    assert prepare[1] == pytest.approx(home)  # the stand-in's q^d at the freeze: the start
    assert prepare[3] == pytest.approx(phases["prepare_r_sole"]["start_s"], abs=1e-9)
    assert back[1] == pytest.approx(home)
    # the CoM went over the left sole's centre and came back
    x_left = behavior._sole_center("l_sole")
    mid = phases["com_to_middle_left"]["start_s"]
    np.testing.assert_allclose(behavior._com_reference.sample(mid)[0][:2], x_left[:2], atol=1e-12)
    np.testing.assert_allclose(
        behavior._com_reference.sample(1e9)[0], behavior._com_home, atol=1e-12
    )


def test_descent_goes_to_just_above_the_start_then_down(icub):
    """The swing target during touchdown: minimum jerk to 1 cm above the foot's starting
    placement, then down at the approach speed (the feet are placed by sensing, not time)."""

    def forces(t, contact):
        return 0.0 if contact == "r_sole" and t > 5.0 else 300.0

    behavior, ctrl = _run(icub, forces, postures=1, n=4000)
    assert behavior.machine.state == "touchdown_r_sole"
    target = ctrl.tasks["swing"].target
    start = behavior._feet0["r_sole"]
    assert target.translation[2] < start.translation[2] + APPROACH_HEIGHT
    np.testing.assert_allclose(target.translation[:2], start.translation[:2], atol=1e-12)
    np.testing.assert_allclose(target.rotation, start.rotation, atol=1e-12)


def test_right_side_uses_the_mirrored_postures(icub):
    def forces(t, contact):
        return 0.0 if contact == "l_sole" and t > 5.0 else 300.0

    behavior, ctrl = _run(icub, forces, postures=1, side="right", n=1500)
    names = [p["name"] for p in behavior.machine.phase_log()]
    assert names[:6] == [
        "two_feet",
        "com_to_right",
        "unload_l_sole",
        "lift_l_sole",
        "balance_right",
        "yoga_right_1_knee_up",
    ]
    knee_up = [c for c in ctrl.calls if c[0] == "set_posture"][1][1]
    assert set(knee_up) == {"l_hip_pitch", "l_knee"}  # pitch joints: same angles
    assert knee_up["l_knee"] == pytest.approx(math.radians(-70.0))


def test_the_swing_references_keep_a_continuous_velocity():
    """The descent speeds up and the touchdown stop slows down at constant acceleration:
    velocity continuous (a one-tick step of 1 cm/s spiked q̈^d), position the integral of
    velocity (trapezoidal rule over 1e-4 s steps; exact for these piecewise-linear speeds
    up to the kink, so 1e-9 m), and rest after the stop."""
    from wbc.behaviors import StoppingReference
    from wbc.behaviors.yoga import APPROACH_SPEED, SPEED_RAMP
    from wbc.references import MinimumJerkPlacement

    start = pin.SE3(np.eye(3), np.array([0.0, -0.07, 0.05]))
    final = pin.SE3(np.eye(3), np.array([0.0, -0.07, 0.01]))
    descent = wbc.behaviors.SwingReference(
        MinimumJerkPlacement(start, final, 0.0, 1.0), approach_speed=APPROACH_SPEED
    )
    ts = np.arange(0.9, 1.3, 1e-4)
    z = np.array([descent.sample(t)[0].translation[2] for t in ts])
    vz = np.array([descent.sample(t)[1][2] for t in ts])
    assert np.abs(np.diff(vz)).max() < APPROACH_SPEED * 1e-4 / SPEED_RAMP * 1.01 + 1e-6
    np.testing.assert_allclose(vz[-1], -APPROACH_SPEED, atol=1e-15)
    integral = z[0] + np.concatenate([[0.0], np.cumsum(0.5 * (vz[1:] + vz[:-1]) * 1e-4)])
    np.testing.assert_allclose(z, integral, atol=1e-9)

    velocity = np.array([0.0, 0.0, -APPROACH_SPEED])
    stop = StoppingReference(final, velocity, 2.0, SPEED_RAMP)
    p, v, a = stop.sample(2.0)
    np.testing.assert_allclose(p.translation, final.translation, atol=1e-15)
    np.testing.assert_allclose(v[:3], velocity, atol=1e-15)
    np.testing.assert_allclose(a[:3], -velocity / SPEED_RAMP, atol=1e-12)
    p_end, v_end, a_end = stop.sample(2.0 + SPEED_RAMP + 0.5)
    assert not v_end.any() and not a_end.any()
    # distance to rest: v T / 2 at constant deceleration
    np.testing.assert_allclose(
        p_end.translation - final.translation, velocity * SPEED_RAMP / 2, atol=1e-15
    )
