"""Sensor and actuator paths read back what Pinocchio computes independently."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import PathNotFound
from wbc.simulation import Simulator


@pytest.fixture
def moving(icub):
    sim = Simulator(icub, contact_model="rigid")
    rng = np.random.default_rng(7)
    sim.set_state(
        pin.integrate(icub.model, icub.q0, 0.1 * rng.standard_normal(icub.nv)),
        0.3 * rng.standard_normal(icub.nv),
    )
    return sim


def test_every_sensor_kind_matches_pinocchio(icub, moving):
    sim = moving
    model, data = icub.model, icub.model.createData()
    q, v = sim.q, sim.v
    pin.forwardKinematics(model, data, q, v)
    pin.updateFramePlacements(model, data)
    knee = model.joints[model.getJointId("l_knee")]
    hand, sole = model.getFrameId("r_hand"), model.getFrameId("l_sole")
    expected = {
        "icub.l_knee.angle": q[knee.idx_q],
        "icub.l_knee.anglerate": v[knee.idx_v],
        "icub.r_hand.position.x": data.oMf[hand].translation[0],
        "icub.r_hand.position.z": data.oMf[hand].translation[2],
        "icub.r_hand.velocity.y": pin.getFrameVelocity(
            model, data, hand, pin.LOCAL_WORLD_ALIGNED
        ).linear[1],
        "icub.r_hand.orientation.w": pin.Quaternion(data.oMf[hand].rotation).w,
        "icub.r_hand.orientation.x": pin.Quaternion(data.oMf[hand].rotation).x,
        "icub.com.y": pin.centerOfMass(model, model.createData(), q)[1],
        "icub.r_hand.z@icub.l_sole": data.oMf[hand].translation[2] - data.oMf[sole].translation[2],
    }
    indices = {path: sim.sensor(path) for path in expected}
    assert sim.sensor("icub.l_knee.angle") == indices["icub.l_knee.angle"]  # idempotent
    values = sim.sense()
    assert len(values) == len(expected)
    for path, value in expected.items():
        assert values[indices[path]] == pytest.approx(value, abs=1e-12), path
        assert sim.read(path) == pytest.approx(value, abs=1e-12), path


def test_torque_and_wrench_sensors(icub):
    sim = Simulator(icub, contact_model="rigid")
    u = np.linspace(-1, 1, icub.na)
    sim.actuate(u)
    knee = icub.actuated_joints.index("l_knee")
    assert sim.read("icub.l_knee.torque") == pytest.approx(u[knee])
    assert sim.actuator("icub.l_knee.torque") == knee
    assert sim.read("icub.r_sole.wrench.fz") == pytest.approx(sim.contact_wrenches["r_sole"][2])
    assert sim.read("icub.l_sole.wrench.ty") == pytest.approx(sim.contact_wrenches["l_sole"][4])


def test_sensors_are_valid_right_after_reset(icub):
    sim = Simulator(icub, contact_model="none")
    data = icub.model.createData()
    pin.framesForwardKinematics(icub.model, data, icub.q0)
    fid = icub.model.getFrameId("l_sole")
    assert sim.read("icub.l_sole.position.z") == pytest.approx(data.oMf[fid].translation[2])


def test_elastic_joint_torque_sensor(make_chain):
    robot = make_chain([0.2], [0.1], [30.0], damping=0.1, name="arm")
    sim = Simulator(robot, contact_model="none", q0=[0.2], v0=[1.0])
    assert sim.read("arm.j1.torque") == pytest.approx(-30.0 * 0.2 - 0.1 * 1.0)
    assert sim.actuate().shape == (0,)


@pytest.mark.parametrize(
    "path",
    [
        "icub.l_kne.angle",
        "robot.l_knee.angle",
        "icub.l_knee.angel",
        "icub.r_hand.position.q",
        "icub.nohand.velocity.x",
        "icub.r_hand.orientation.v",
        "icub.com.w",
        "icub.l_foot.wrench.fz",
        "icub.l_sole.wrench.fw",
        "icub.r_hand.x@icub.nowhere",
        "icub.r_hand.k@icub.l_sole",
        "",
    ],
)
def test_unknown_sensor_path_lists_choices(icub, path):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(PathNotFound) as info:
        sim.sensor(path)
    assert info.value.available
    assert path in str(info.value) or path == ""


def test_unknown_actuator_path_lists_actuators(icub):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(PathNotFound) as info:
        sim.actuator("icub.l_knee.angle")
    assert "icub.l_knee.torque" in info.value.available
    assert len(info.value.available) == icub.na
