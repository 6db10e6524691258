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


# ---------------------------------------------------------------- classes of bad input
@pytest.mark.parametrize(
    ("options", "name"),
    [
        ({"dt": True}, "dt"),  # once ran with dt = 1 s
        ({"dt": "1e-3"}, "dt"),
        ({"max_velocity": False}, "max_velocity"),
        ({"max_velocity": "fast"}, "max_velocity"),
        ({"gravity": "down"}, "gravity"),
        ({"gravity": [0, 0, True]}, "gravity"),
        ({"contacts": 5}, "contacts"),
        ({"contacts": "l_sole"}, "contacts"),  # a string is not a list of names
        ({"contacts": [5]}, "contact"),
    ],
)
def test_bad_simulator_options_name_the_option(icub, options, name):
    with pytest.raises(InvalidParameter) as info:
        Simulator(icub, **options)
    assert info.value.name == name


@pytest.mark.parametrize("robot", [None, "icub", 42])
def test_the_robot_must_be_a_robot(robot):
    """``wbc.Simulator(None)`` was an AttributeError deep inside."""
    with pytest.raises(InvalidParameter) as info:
        Simulator(robot)
    assert info.value.name == "robot"


@pytest.mark.parametrize("seed", [-1, 1.5, "1", True, [1, 2], 2.0])
def test_bad_seeds_name_the_seed(icub, seed):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(InvalidParameter) as info:
        sim.reset(seed=seed)
    assert info.value.name == "seed"


@pytest.mark.parametrize("u", ["zero", b"0", True, None, [object()] * 23, {"a": 1}])
def test_actuator_input_that_is_not_numbers(icub, u):
    sim = Simulator(icub, contact_model="none")
    if u is None:  # no input: the zero vector, not a step
        assert sim.actuate(u).shape == (icub.na,)
        return
    with pytest.raises(InvalidParameter) as info:
        sim.actuate(u)
    assert info.value.name == "u" and sim.time == 0.0


@pytest.mark.parametrize(
    ("args", "name"),
    [
        ((None, [1, 0, 0]), "frame"),  # was a Boost.Python ArgumentError
        ((42, [1, 0, 0]), "frame"),
        (("l_sole", None), "force"),
        (("l_sole", "up"), "force"),
        (("l_sole", [1, 0, True]), "force"),
        (("l_sole", [1, 0, 0], "abc"), "torque"),
        (("l_sole", [1, 0, 0], None, "soon"), "start"),
        (("l_sole", [1, 0, 0], None, 0.0, True), "duration"),
    ],
)
def test_wrong_type_push_arguments(icub, args, name):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(InvalidParameter) as info:
        sim.add_push(*args)
    assert info.value.name == name


@pytest.mark.parametrize("scale", [0.0, 2.0, -1.0 + 1e-3])
def test_set_state_refuses_a_base_quaternion_that_is_not_unit(icub, scale):
    """A zero quaternion was accepted by set_state and stayed zero after a step."""
    sim = Simulator(icub, contact_model="none")
    q = icub.q0.copy()
    q[3:7] *= scale
    with pytest.raises(InvalidState) as info:
        sim.set_state(q)
    assert info.value.name == "q[3:7]"
    with pytest.raises(InvalidState):
        Simulator(icub, q0=q)


@pytest.mark.parametrize(
    ("call", "name"),
    [("frame_id", 42), ("frame_id", None), ("joint_id", None), ("joint_id", 3.0)],
)
def test_robot_lookups_refuse_names_that_are_not_strings(icub, call, name):
    with pytest.raises(InvalidParameter) as info:
        getattr(icub, call)(name)
    assert info.value.name in ("frame", "joint")
