"""The disturbance observer: its residual is the model's missing generalized force."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.analysis import RigidClosedLoop, linearize, linearize_disturbance_observed
from wbc.controllers import DisturbanceObserver
from wbc.exceptions import ConfigError, InvalidParameter
from wbc.experiments.balance import BalanceSpec, controller_robot_for, run_balance
from wbc.simulation.actuation import ActuatorModel

CONTACTS = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub", geometry=False)


class ConstantTorque:
    """A stand-in controller that sends the same torques every tick."""

    def __init__(self, robot: wbc.Robot, tau: np.ndarray, contacts: tuple[str, ...]) -> None:
        self.robot, self.tau, self.contacts = robot, tau, contacts
        self.q_desired = robot.q0
        self.status: Any = None

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        return self.tau.copy()


def test_residual_follows_the_first_order_lag(icub: wbc.Robot) -> None:
    # a constant measured state and constant torques and wrenches: p is constant, so the
    # missing generalized force is d = −(Sᵀ τ + k) and the discrete observer is the Euler
    # recursion r_k = r_{k−1} + K Δt (d − r_{k−1}), r_k = d (1 − (1 − K Δt)^k) exactly
    rng = np.random.default_rng(5)
    tau = rng.uniform(-5, 5, icub.na)
    wrenches = rng.uniform(-50, 50, (2, 6))
    observer = DisturbanceObserver(
        ConstantTorque(icub, tau, CONTACTS), lambda: wrenches, bandwidth=10.0, correct=False
    )
    q, v = icub.q0, np.zeros(icub.nv)
    _, known = observer.generalized_terms(q, v, wrenches)
    d = -(known + icub.actuation_matrix @ tau)
    dt = 1e-3
    for k in range(301):
        sent = observer.compute(k * dt, q, v)
        np.testing.assert_array_equal(sent, tau)  # estimate only
        # roundoff of a 300-term sum of terms of |d| ≈ 10² N·m: 1e-9 relative is far above it
        np.testing.assert_allclose(
            observer.residual, d * (1 - (1 - 10.0 * dt) ** k), atol=1e-9 * np.abs(d).max()
        )
    # and the continuous lag 1 − e^(−K t) within the Euler step's O(K² Δt t) error
    np.testing.assert_allclose(
        observer.residual, d * -np.expm1(-10.0 * 0.3), atol=2e-3 * np.abs(d).max()
    )


def test_residual_vanishes_on_the_true_dynamics_at_first_order(icub: wbc.Robot) -> None:
    # a free-floating iCub (no contact) tumbling under constant torques in the simulator:
    # no disturbance, so r is the discretization's error only, O(Δt): halving Δt halves it.
    # A wrong ṗ (Cν instead of Cᵀν, a sign, a frame) would leave an O(1) residual instead.
    tau = np.random.default_rng(1).uniform(-0.3, 0.3, icub.na)
    worst = []
    for dt in (1e-3, 5e-4):
        sim = wbc.Simulator(icub, dt=dt, contacts=(), q0=icub.q0)
        observer = DisturbanceObserver(
            ConstantTorque(icub, tau, CONTACTS), lambda: np.zeros((2, 6)), correct=False
        )
        peak, speed = 0.0, 0.0
        for k in range(round(0.3 / dt)):
            sim.step(observer.compute(k * dt, sim.q, sim.v))
            peak = max(peak, float(np.abs(observer.residual).max()))
            speed = max(speed, float(np.abs(sim.v).max()))
        worst.append(peak)
    assert speed > 5.0  # the robot does move fast: Coriolis terms matter
    # first order: the ratio is 2 up to the O(Δt²) terms (measured 2.007)
    assert 1.8 < worst[0] / worst[1] < 2.2, worst
    # small against the gravity torques it balances (≈ 10² N·m on the legs)
    assert worst[0] < 1.5


def test_observer_learns_and_cancels_a_gain_error(icub: wbc.Robot) -> None:
    # two feet, standing still, the torque loop of the joint that carries most 20 % strong
    controller = wbc.momentum_balance(icub, CONTACTS)
    tau0 = controller.compute(0.0, controller.q_desired, np.zeros(icub.nv))
    knee = int(np.argmax(np.abs(tau0)))
    gains = np.ones(icub.na)
    gains[knee] = 1.2
    sim = wbc.Simulator(
        icub,
        dt=1e-3,
        contact_model="frictional",
        q0=controller.q_desired,
        contacts=CONTACTS,
        actuator=ActuatorModel(gains=tuple(gains)),
    )
    rows = [sim.contact_names.index(c) for c in CONTACTS]
    observer = DisturbanceObserver(controller, lambda: sim.measure().wrenches[rows])
    for k in range(1500):
        tau = observer.compute(k * 1e-3, sim.q, sim.v)
        sim.step(tau)
    law = controller.compute(1.5, sim.q, sim.v)  # the law's torque at the last state
    tau = observer.torque(1.5, sim.q, sim.v, observer.residual)
    act = icub.actuated_v
    # the knee's residual is the 20 % excess of what it sends, (g − 1) τ: after 1.5 s at
    # 10 rad/s the lag has learnt it to e^-15, the rest is the drift of τ over the 0.1 s lag
    # and the frictional feet's compliance (measured 0.3 %; 2 % allowed)
    excess = (gains - 1.0) * tau
    assert abs(excess[knee]) > 0.5  # a real torque error [N·m] (iCub stands on straight legs)
    np.testing.assert_allclose(observer.residual[act][knee], excess[knee], rtol=0.02)
    # the applied torque g τ is the law's
    np.testing.assert_allclose(gains[knee] * tau[knee], law[knee], rtol=0.02)
    # the other joints see no error (measured 2e-4 of it: velocity and contact transients)
    others = np.delete(observer.residual[act], knee)
    assert np.abs(others).max() < 0.01 * abs(excess[knee])


def test_correction_makes_the_true_robot_rest_where_the_model_does(icub: wbc.Robot) -> None:
    # the controller's model is wrong (every link's mass spread by 0.2, the whole-body CoM
    # 15 mm off in x and y); at rest its torques hold the MODEL still on rigid feet. On the
    # true robot the missing generalized force at rest is r = ĝ − g (every row, the base's
    # included); with the correction δτ(r) the true robot is still too, its feet carrying
    # the difference. Checked on the rigid contacts' KKT dynamics of each model, which is
    # independent of the observer's formulas.
    spec = BalanceSpec(com_error=(0.015, -0.015, 0.0), mass_spread=0.2, error_seed=3)
    believed = controller_robot_for(spec, icub)
    controller = wbc.momentum_balance(believed, CONTACTS)
    q, v = controller.q_desired, np.zeros(icub.nv)
    tau = controller.compute(0.0, q, v)
    model_loop, true_loop = (
        RigidClosedLoop(controller),
        RigidClosedLoop(wbc.momentum_balance(icub, CONTACTS)),
    )
    a_model, f_model = model_loop.contact_dynamics(q, v, tau)
    assert np.abs(a_model).max() < 1e-8  # the law's equilibrium on its model
    a_plain, _ = true_loop.contact_dynamics(q, v, tau)
    assert np.abs(a_plain).max() > 1e-2  # the true robot moves under the model's torques
    observer = DisturbanceObserver(controller, lambda: f_model)
    gravity = [
        pin.computeGeneralizedGravity(r.model, r.model.createData(), q) for r in (believed, icub)
    ]
    residual = gravity[0] - gravity[1]
    corrected = tau + observer.correction(residual, observer.feet_jacobian(q))
    a_true, f_true = true_loop.contact_dynamics(q, v, corrected)
    # the KKT solve's roundoff on terms of 10² N·m through inertias of 10⁻³ kg·m² (measured
    # 2e-11, against 49 rad/s² without the correction)
    assert np.abs(a_true).max() < 1e-7
    # the feet carry the model's error: the true weight, the true CoM over the net CoP
    weight = [pin.computeTotalMass(r.model) * 9.81 for r in (believed, icub)]
    assert f_true[:, 2].sum() == pytest.approx(weight[1], rel=1e-3)
    assert abs(f_true[:, 2].sum() - f_model[:, 2].sum()) > 1.0


@pytest.mark.parametrize("contacts", [CONTACTS, ("l_sole",)])
def test_observer_keeps_the_law_stable_at_rest(icub: wbc.Robot, contacts: tuple[str, ...]) -> None:
    law = linearize(wbc.momentum_balance(icub, contacts))
    observer = DisturbanceObserver(
        wbc.momentum_balance(icub, contacts), lambda: np.zeros((len(contacts), 6))
    )
    lin = linearize_disturbance_observed(observer)
    n = 2 * lin.basis.shape[1]
    # r does not depend on the loop's state on the exact model: the block is the finite
    # differences' error of ṗ (eps 1e-6 on terms of 10² N·m, times K_o: measured 4e-7)
    assert np.abs(lin.A[n:, :n]).max() < 1e-4
    np.testing.assert_allclose(np.diag(lin.A[n:, n:]), -observer.bandwidth, rtol=1e-6)
    # so the spectrum is the law's and −K_o, nv times
    eig = lin.eigenvalues
    assert np.sum(np.abs(eig + observer.bandwidth) < 1e-3) >= icub.nv
    # each of the law's eigenvalues is kept, to the finite differences' sensitivity on its
    # clustered modes (measured 1.6e-3 1/s)
    for e in law.eigenvalues:
        assert np.min(np.abs(eig - e)) < 1e-2 * max(1.0, abs(e))
    assert abs(eig.real.max() - law.eigenvalues.real.max()) < 1e-4


def test_closed_loop_observer_holds_a_gain_spread() -> None:
    # 10 % per-joint gain errors (issue #16's level), the 3 cm sinusoid: today's law gives
    # way (joint error past 1 rad at 0.70 s); with the observer it holds (measured: max
    # joint error 0.17 rad over 5 s)
    spec = BalanceSpec(duration=1.5, gain_spread=0.1, error_seed=740963)
    plain = run_balance(spec)
    assert plain.joint_error_stop
    observed = run_balance(BalanceSpec(**{**spec.__dict__, "disturbance_observer": True}))
    assert observed.bounded
    assert observed.joint_error_max_rad < 0.3
    assert observed.qp_status_counts == {"OK": 1500}


def test_observer_rejects_bad_input(icub: wbc.Robot) -> None:
    controller = wbc.momentum_balance(icub, CONTACTS)
    for bad in (0.0, -1.0, float("nan"), float("inf"), "10"):
        with pytest.raises(InvalidParameter):
            DisturbanceObserver(controller, lambda: np.zeros((2, 6)), bandwidth=bad)  # type: ignore[arg-type]
    fixed = SimpleNamespace(robot=SimpleNamespace(floating_base=False, name="arm"), contacts=())
    with pytest.raises(ConfigError):
        DisturbanceObserver(fixed, lambda: np.zeros((0, 6)))
    with pytest.raises(InvalidParameter):
        BalanceSpec(disturbance_observer="on")  # type: ignore[arg-type]


def test_closed_loop_observers_take_the_true_com_to_the_reference() -> None:
    # a 20 mm lateral CoM-model error (the hard direction: iCub's soles are narrow), the
    # 3 cm lateral sinusoid: today's law stops within 0.3 s. With the disturbance observer
    # and the CoM observer's shift the true CoM comes within 5 mm of the commanded
    # reference from 1.9 s on (measured 0.9 mm at 3 s; the shift's lags of 2 rad/s set the
    # pace)
    spec = BalanceSpec(duration=3.0, com_error=(0.0, 0.02, 0.0))
    assert run_balance(BalanceSpec(**{**spec.__dict__, "duration": 0.5})).joint_error_stop
    result = run_balance(
        BalanceSpec(**{**spec.__dict__, "disturbance_observer": True, "observer": True}),
        keep_series=True,
    )
    assert result.bounded and result.qp_status_counts == {"OK": 3000}
    assert result.series is not None
    icub = wbc.load_robot("icub", geometry=False)
    data = icub.model.createData()
    t = np.array(result.series["time"])
    late = t >= 2.5
    true = np.array([pin.centerOfMass(icub.model, data, q) for q in result.series["q"]])
    error = np.linalg.norm((true - np.array(result.series["com_ref"]))[:, :2], axis=1)
    assert error[:100].max() > 15e-3  # the error is there at the start
    assert error[late].max() < 5e-3
