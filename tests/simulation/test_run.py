"""The closed-loop run helper and its log."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import InvalidParameter, SimulationDiverged
from wbc.simulation import Log, Simulator, run


class ConstantTorque:
    def __init__(self, tau):
        self.tau = np.asarray(tau, dtype=float)
        self.calls = 0
        self.status = "start"

    def compute(self, t, q, v):
        self.calls += 1
        self.status = f"call {self.calls}"
        return self.tau


def test_log_records_state_torque_com_and_status(icub):
    sim = Simulator(icub, contact_model="rigid")
    tau = np.zeros(icub.na)
    tau[0] = 1e4  # clipped every period
    controller = ConstantTorque(tau)
    log = run(sim, controller, 0.05)
    assert isinstance(log, Log) and len(log) == 50
    np.testing.assert_allclose(log.time, np.arange(50) * 1e-3)
    np.testing.assert_allclose(log.q[0], icub.q0)
    data = icub.model.createData()
    np.testing.assert_allclose(log.com[10], pin.centerOfMass(icub.model, data, log.q[10]))
    assert np.all(log.clipped == 1)
    assert np.all(log.tau_applied[:, 0] == icub.torque_limits[0])
    assert log.status[0] == "call 1" and log.status[-1] == "call 50"
    assert log.wrenches["l_sole"].shape == (50, 6)
    np.testing.assert_array_equal(log.wrenches["l_sole"][-1], sim.contact_wrenches["l_sole"])
    d = log.to_dict()
    assert d["q"].shape == (50, icub.nq) and "wrench.r_sole" in d
    assert sim.time == pytest.approx(0.05)


def test_callback_stops_the_run(icub):
    sim = Simulator(icub, contact_model="none")
    log = run(sim, ConstantTorque(np.zeros(icub.na)), 1.0, callbacks=[lambda s: s.time >= 0.01])
    assert len(log) == 10


def test_divergence_keeps_the_partial_log(icub):
    sim = Simulator(icub, contact_model="none", max_velocity=0.5)
    with pytest.raises(SimulationDiverged) as info:
        run(sim, ConstantTorque(np.zeros(icub.na)), 1.0)
    assert 0 < len(info.value.log) < 1000


def test_bad_run_arguments(icub):
    sim = Simulator(icub, contact_model="none")
    with pytest.raises(InvalidParameter):
        run(sim, ConstantTorque(np.zeros(icub.na)), 0.0)
    with pytest.raises(InvalidParameter):
        run(sim, object(), 0.1)


def test_reset_with_seed_is_reproducible(icub):
    sim = Simulator(icub, contact_model="none")
    sim.reset(seed=4)
    q1, v1 = sim.q, sim.v
    sim.reset(seed=4)
    np.testing.assert_array_equal(sim.q, q1)
    np.testing.assert_array_equal(sim.v, v1)
    delta = q1[7:] - icub.q0[7:]
    assert 0 < np.abs(delta).max() <= Simulator.perturbation[0]
    np.testing.assert_array_equal(q1[:7], icub.q0[:7])
    sim.reset()
    np.testing.assert_array_equal(sim.q, icub.q0)
    assert sim.time == 0.0
