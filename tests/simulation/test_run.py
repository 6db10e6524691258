"""The closed-loop run helper and its log."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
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
    log = run(
        sim, ConstantTorque(np.zeros(icub.na)), 1.0, callbacks=[lambda tick: tick.sim.time >= 0.01]
    )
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


class RecordingController(ConstantTorque):
    """Constant torque that remembers the states it was given."""

    def __init__(self, tau):
        super().__init__(tau)
        self.seen = []

    def compute(self, t, q, v):
        self.seen.append((t, q.copy(), v.copy()))
        return super().compute(t, q, v)


def test_callbacks_see_each_period_in_order_with_the_true_and_measured_state(icub):
    """The documented order: measure → compute → actuate → log → callbacks(tick)."""
    sim = Simulator(icub, contact_model="rigid")
    controller = RecordingController(np.zeros(icub.na))
    offset = 1e-3 * np.arange(icub.nv)

    def measure(t, q, v):
        return pin.integrate(icub.model, q, offset), v + offset

    ticks = []
    log = run(sim, controller, 0.005, callbacks=[ticks.append], measure=measure)
    assert [tick.k for tick in ticks] == list(range(5))
    for k, tick in enumerate(ticks):
        t, q_seen, v_seen = controller.seen[k]
        assert tick.t == t == log.time[k]
        np.testing.assert_array_equal(tick.q, log.q[k])  # the true state is logged
        np.testing.assert_array_equal(tick.q_measured, q_seen)  # the controller got this
        np.testing.assert_array_equal(tick.v_measured, v_seen)
        np.testing.assert_allclose(pin.difference(icub.model, tick.q, q_seen), offset, atol=1e-12)
        np.testing.assert_allclose(tick.v_measured - tick.v, offset, rtol=0, atol=1e-15)
        np.testing.assert_array_equal(tick.tau, log.tau[k])
        assert tick.status == log.status[k] == f"call {k + 1}"
        assert tick.sim is sim
    # a tick's arrays are its own: later periods did not overwrite the first one's
    assert not np.array_equal(ticks[0].q, ticks[-1].q)


def test_every_callback_runs_in_the_period_one_of_them_stops(icub):
    sim = Simulator(icub, contact_model="none")
    seen = []
    log = run(
        sim,
        ConstantTorque(np.zeros(icub.na)),
        1.0,
        callbacks=[lambda tick: tick.k == 2, lambda tick: seen.append(tick.k)],
    )
    assert len(log) == 3 and seen == [0, 1, 2]


def test_no_callback_sees_the_period_that_diverged(icub):
    sim = Simulator(icub, contact_model="none", max_velocity=0.5)
    seen = []
    with pytest.raises(SimulationDiverged) as info:
        run(sim, ConstantTorque(np.zeros(icub.na)), 1.0, callbacks=[lambda t: seen.append(t.k)])
    assert len(seen) == len(info.value.log) > 0
    assert seen == list(range(len(seen)))


def _starve_admm(sim, iterations):
    """Cap the frictional model's ADMM iterations (and rebuild the kernel, which copies the
    settings when it is made)."""
    sim._contact.settings.max_iterations = iterations
    if sim._kernel is not None:
        sim._kernel = sim._make_kernel("kernel")
    sim.reset()  # no warm start: from the last converged impulses one iteration may do


@pytest.mark.parametrize("backend", ["python", "kernel"])
def test_unconverged_contact_solves_are_reported(icub, backend):
    """Regression: the frictional ADMM's ``converged`` flag was computed and dropped. With
    one ADMM iteration per solve from a cold start the tolerances (1e-7) are not met, and
    the log says so;
    with the default cap, standing still converges every period."""
    if backend == "kernel" and wbc.kernels.load() is None:
        pytest.skip("the compiled kernels are not installed")
    zero = ConstantTorque(np.zeros(icub.na))
    sim = Simulator(icub, contact_model="frictional", backend=backend)
    log = run(sim, zero, 0.02)
    assert log.contact_converged.dtype == bool and log.contact_converged.all()
    assert log.unconverged_steps == 0
    _starve_admm(sim, 1)
    # from a cold start, the first few solves (6 here) stop at the cap; after that, the
    # warm start already meets the tolerances (0 iterations)
    log = run(sim, zero, 0.003)
    assert not sim.contact_converged
    assert log.unconverged_steps == len(log) == 3
    sim.reset()
    assert sim.contact_converged  # reset forgets the last solve
    rigid = run(Simulator(icub, contact_model="rigid", backend=backend), zero, 0.01)
    assert rigid.contact_converged.all()
