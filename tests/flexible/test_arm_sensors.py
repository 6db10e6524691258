"""The arm's sensors agree with the simulator's sensor paths; noise is seeded and Gaussian."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import FrameNotFound, InvalidParameter, JointNotFound
from wbc.flexible import ArmSensors, SensorNoise
from wbc.simulation import Simulator


def test_readings_match_simulator_sensor_paths(arm):
    rng = np.random.default_rng(7)
    sensors = ArmSensors(arm)
    for _ in range(5):
        q = rng.uniform(-0.3, 0.3, arm.nq)
        v = rng.uniform(-1.0, 1.0, arm.nv)
        sim = Simulator(arm, contact_model="none", q0=q, v0=v)
        r = sensors.read(q, v)
        p = sensors.paths
        assert r.hub_angle == sim.read(p["hub_angle"])
        assert r.hub_rate == sim.read(p["hub_rate"])
        assert r.gauge_torque == pytest.approx(sim.read(p["gauge_torque"]), abs=1e-12)
        assert r.tip_position == pytest.approx([sim.read(p["tip_x"]), sim.read(p["tip_y"])])
        # the camera angle is the angle of the tip relative to the hub axis (origin)
        x, y = r.tip_position
        assert math.cos(r.tip_angle) * math.hypot(x, y) == pytest.approx(x)
        assert math.sin(r.tip_angle) * math.hypot(x, y) == pytest.approx(y)
        assert abs(r.tip_angle - r.hub_angle) < math.pi


def test_tip_angle_is_hub_angle_for_an_undeformed_link_and_unwraps(arm):
    sensors = ArmSensors(arm)
    q = np.zeros(arm.nq)
    for hub in (0.0, 1.0, 3.1, 3.3, -4.0):
        q[0] = hub
        assert sensors.tip_angle(q) == pytest.approx(hub, abs=1e-12)


def test_gauge_torque_is_first_joint_spring_damper(arm):
    sensors = ArmSensors(arm)
    e = arm.elastic_joints[0]
    q, v = np.zeros(arm.nq), np.zeros(arm.nv)
    q[e.idx_q], v[e.idx_v] = -0.01, 0.2
    assert sensors.read(q, v).gauge_torque == pytest.approx(e.stiffness * 0.01 - e.damping * 0.2)


def test_noise_is_reproducible_and_has_the_requested_spread(arm):
    noise = SensorNoise(hub_angle=1e-3, hub_rate=1e-2, gauge_torque=5e-3, tip_position=2e-3)
    q, v = np.zeros(arm.nq), np.zeros(arm.nv)
    a = ArmSensors(arm, noise=noise, seed=4).read(q, v)
    b = ArmSensors(arm, noise=noise, seed=4).read(q, v)
    assert a.hub_angle == b.hub_angle and a.gauge_torque == b.gauge_torque
    sensors = ArmSensors(arm, noise=noise, seed=5)
    samples = [sensors.read(q, v) for _ in range(2000)]
    hub = np.array([s.hub_angle for s in samples])
    torque = np.array([s.gauge_torque for s in samples])
    tip = np.array([s.tip_position for s in samples])
    assert np.std(hub) == pytest.approx(1e-3, rel=0.1)
    assert abs(np.mean(hub)) < 4 * 1e-3 / math.sqrt(2000)
    assert np.std(torque) == pytest.approx(5e-3, rel=0.1)
    assert np.std(tip[:, 1]) == pytest.approx(2e-3, rel=0.1)
    assert np.mean(tip[:, 0]) == pytest.approx(1.0, abs=1e-3)  # L = 1 m


def test_bad_sensor_setup(arm):
    with pytest.raises(JointNotFound):
        ArmSensors(arm, hub_joint="arm_flex1_bend")
    with pytest.raises(JointNotFound):
        ArmSensors(arm, gauge_joint="hub")
    with pytest.raises(FrameNotFound):
        ArmSensors(arm, tip_frame="nope")
    with pytest.raises(InvalidParameter):
        SensorNoise(gauge_torque=-1.0)
