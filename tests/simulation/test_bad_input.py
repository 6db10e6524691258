"""Every bad input is a clear WbcError; a blow-up names its time and joint."""

from __future__ import annotations

import numpy as np
import pytest

from wbc.exceptions import (
    ChoiceError,
    ContactNotFound,
    FrameNotFound,
    InvalidParameter,
    InvalidState,
    SimulationDiverged,
)
from wbc.simulation import Simulator


@pytest.mark.parametrize("dt", [0.0, -1e-3, float("nan"), "fast"])
def test_bad_dt(icub, dt):
    with pytest.raises(InvalidParameter):
        Simulator(icub, dt=dt)


@pytest.mark.parametrize("substeps", [0, -2, 1.5, True])
def test_bad_substeps(icub, substeps):
    with pytest.raises(InvalidParameter):
        Simulator(icub, substeps=substeps)


def test_unknown_contact_model(icub):
    with pytest.raises(ChoiceError) as info:
        Simulator(icub, contact_model="soft")
    assert "frictional" in str(info.value)


def test_unknown_contact_name(icub):
    with pytest.raises(ContactNotFound):
        Simulator(icub, contact_model="rigid", contacts=("l_foot",))


def test_bad_initial_state_and_gravity(icub):
    with pytest.raises(InvalidState):
        Simulator(icub, q0=np.zeros(3))
    with pytest.raises(InvalidState):
        Simulator(icub, v0=np.full(icub.nv, np.nan))
    with pytest.raises(InvalidParameter):
        Simulator(icub, gravity=[0, 0])
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(InvalidState):
        sim.set_state(icub.q0, np.zeros(icub.nv + 1))


@pytest.mark.parametrize("u", [np.zeros(3), np.full(23, np.nan), np.full(23, np.inf)])
def test_bad_actuator_vector(icub, u):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(InvalidParameter):
        sim.actuate(u)
    assert sim.time == 0.0


def test_bad_push(icub):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(FrameNotFound):
        sim.add_push("nose", [1, 0, 0], start=0.0, duration=0.1)
    with pytest.raises(InvalidParameter):
        sim.add_push("l_sole", [1, 0], start=0.0, duration=0.1)
    with pytest.raises(InvalidParameter):
        sim.add_push("l_sole", [1, 0, 0], start=0.0, duration=0.0)


def test_torque_clipping_is_reported(icub):
    sim = Simulator(icub, contact_model="rigid")
    u = np.zeros(icub.na)
    u[3] = 10 * icub.torque_limits[3]
    sim.actuate(u)
    assert sim.clipped[3] and sim.clipped.sum() == 1
    assert sim.applied_torque[3] == pytest.approx(icub.torque_limits[3])
    assert sim.clip_count == 1
    sim.actuate(np.zeros(icub.na))
    assert not sim.clipped.any() and sim.clip_count == 1


def test_velocity_blow_up_names_time_and_joint(icub):
    """Free fall with max_velocity = 1 m/s: v_z = g t crosses 1 at t = ceil(1/(g h)) h."""
    sim = Simulator(icub, contact_model="none", max_velocity=1.0)
    zero = sim.actuate()
    with pytest.raises(SimulationDiverged) as info:
        for _ in range(1000):
            sim.actuate(zero)
    expected = np.ceil(1.0 / (9.81 * 1e-3)) * 1e-3
    assert info.value.time == pytest.approx(expected, abs=1.5e-3)
    assert info.value.joint == "root_joint"
    assert np.all(np.isfinite(sim.q)) and np.abs(sim.v).max() <= 1.0  # last good state kept


def test_unstable_controller_diverges_with_joint_name(make_chain):
    """An explicit PD far beyond the sampling limit (kp h² / I ≫ 4) blows up in joint j2."""
    robot = make_chain([1.0, 0.01], [0.5, 0.1], effort=1e15)
    sim = Simulator(robot, contact_model="none", q0=[0.0, 0.1])
    with pytest.raises(SimulationDiverged) as info:
        for _ in range(1000):
            q = sim.q
            sim.actuate([0.0, -1e4 * q[1]])
    assert info.value.joint == "j2"
    assert 0 < info.value.time < 1.0
    assert "j2" in str(info.value) and "t=" in str(info.value)
