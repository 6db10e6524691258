"""The three arm controllers on the lumped 8-segment arm in the wbc simulator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidGain, InvalidParameter
from wbc.flexible import (
    ArmRun,
    ArmSensors,
    DampedFlatnessController,
    FlatnessController,
    HubGains,
    RestToRest,
    RigidHubController,
    SensorNoise,
    Sinusoid,
    fit_damped_sinusoid,
    simulate_arm,
    static_tip_stiffness,
    virtual_damper,
)

MOVE, MOVE_TIME, DURATION = 0.5, 1.0, 4.0


@pytest.fixture(scope="module")
def setup(arm, identification):
    model = identification.model
    gains = HubGains.from_bandwidth(model.total_inertia, 30.0)
    return ArmSensors(arm), gains, model


@pytest.fixture(scope="module")
def move_runs(arm, setup):
    sensors, gains, model = setup
    ref = RestToRest(0.0, MOVE, MOVE_TIME)
    controllers = {
        "rigid": RigidHubController(sensors, ref, gains, model.total_inertia),
        "flatness": FlatnessController(sensors, ref, gains, model),
        "damped": DampedFlatnessController(sensors, ref, gains, model, stiffness_ratio=0.5),
    }
    return {
        name: simulate_arm(arm, c, DURATION, move_end=MOVE_TIME) for name, c in controllers.items()
    }


def test_rigid_baseline_rings_with_the_amplitude_of_the_move(move_runs):
    rigid = move_runs["rigid"]
    assert 0.2 * MOVE < rigid.residual_vibration() < 2 * MOVE
    # it rings at the clamped-hub first mode (the stiff hub loop acts as a clamp)
    after = rigid.time > MOVE_TIME
    fit = fit_damped_sinusoid(rigid.time[after], rigid.tip_angle[after])
    assert fit.omega_n == pytest.approx(4.747, rel=0.05)


def test_flatness_cuts_the_residual_vibration_by_more_than_20(move_runs):
    rigid, flat = move_runs["rigid"], move_runs["flatness"]
    assert rigid.residual_vibration() / flat.residual_vibration() > 20
    assert rigid.tracking_rms() / flat.tracking_rms() > 10
    assert abs(flat.tip_angle[-1] - MOVE) < 5e-3


def test_virtual_damping_shortens_the_settling(move_runs):
    flat, damped = move_runs["flatness"], move_runs["damped"]
    t_damped = damped.settling_time(1e-3)
    assert math.isfinite(t_damped)
    # when the damped tip has settled, the undamped one still rings outside the band ...
    late = flat.time > MOVE_TIME + t_damped
    assert np.max(np.abs(flat.tip_angle[late] - MOVE)) > 1e-3
    # ... and its extrapolated settling time (fitted decay envelope) is longer
    assert t_damped < flat.settling_time(1e-3, extrapolate=True)
    assert move_runs["rigid"].residual_vibration() / damped.residual_vibration() > 20


def test_sinusoid_tracking(arm, setup):
    sensors, gains, model = setup
    ref = Sinusoid(0.2, 0.5, ramp=1.0)
    rigid = simulate_arm(
        arm, RigidHubController(sensors, ref, gains, model.total_inertia), 3.0, move_end=3.0
    )
    flat = simulate_arm(arm, FlatnessController(sensors, ref, gains, model), 3.0, move_end=3.0)
    assert rigid.tracking_rms() / flat.tracking_rms() > 20


def _ring_down(arm, setup, kappa):
    sensors, gains, model = setup
    _, shape, _ = static_tip_stiffness(arm)
    q0 = np.zeros(arm.nq)
    q0[arm.elastic_q] = 0.01 * shape  # 10 mrad tip deflection, reference at rest
    c = DampedFlatnessController(sensors, RestToRest(0, 0, 1.0), gains, model, kappa)
    run = simulate_arm(arm, c, 3.0, move_end=0.0, q0=q0)
    keep = run.time > 0.3
    return fit_damped_sinusoid(run.time[keep], run.tip_angle[keep]), run


def test_compromise_parameter_trades_hub_accuracy_for_damping(arm, setup):
    soft_fit, soft = _ring_down(arm, setup, 0.3)
    stiff_fit, stiff = _ring_down(arm, setup, 3.0)
    # the arm alone has ζ = 0.01; both add damping, the softer virtual spring much more
    assert stiff_fit.zeta > 0.03
    assert soft_fit.zeta > 3 * stiff_fit.zeta
    # ... at the price of a hub that gives way more
    assert np.max(np.abs(soft.hub_angle)) > 2 * np.max(np.abs(stiff.hub_angle))
    # and the hub returns to its reference once the link is at rest (Δ → 0)
    assert abs(soft.hub_angle[-1]) < 1e-3


def test_noisy_sensors_still_damp(arm, setup):
    _, gains, model = setup
    noise = SensorNoise(hub_angle=1e-4, hub_rate=1e-3, gauge_torque=2e-3, tip_position=5e-4)
    sensors = ArmSensors(arm, noise=noise, seed=11)
    ref = RestToRest(0.0, MOVE, MOVE_TIME)
    run = simulate_arm(
        arm, DampedFlatnessController(sensors, ref, gains, model), 3.0, move_end=MOVE_TIME
    )
    assert run.residual_vibration() < 0.02
    assert math.isfinite(run.settling_time(2e-3, hold=0.5))


def test_virtual_damper_maximizes_the_loss_at_the_first_mode(setup):
    """Spring K in series with (k_v ∥ d_v): loss = Im/Re of the complex stiffness."""
    _, _, model = setup
    k = model.stiffness
    for kappa in (0.3, 1.0, 3.0):
        k_v, d_opt = virtual_damper(model, kappa)
        omega = model.omega0 * (kappa / (1 + kappa)) ** 0.25

        def loss(d, k_v=k_v, omega=omega):
            branch = k_v + 1j * omega * d
            stiffness = k * branch / (k + branch)
            return stiffness.imag / stiffness.real

        grid = np.geomspace(d_opt / 30, d_opt * 30, 2001)
        assert grid[np.argmax([loss(d) for d in grid])] == pytest.approx(d_opt, rel=0.01)
        assert loss(d_opt) == pytest.approx(1 / (2 * math.sqrt(kappa * (1 + kappa))), rel=1e-9)


def test_status_and_reset(arm, setup):
    sensors, gains, model = setup
    ref = RestToRest(0.0, MOVE, MOVE_TIME)
    c = DampedFlatnessController(sensors, ref, gains, model)
    q, v = np.zeros(arm.nq), np.zeros(arm.nv)
    q[1] = -0.01  # loaded gauge: the virtual spring-damper starts to yield
    c.compute(0.0, q, v)
    c.compute(0.001, q, v)
    assert c.status.correction != 0.0
    assert c.status.reading is not None and c.status.reading.gauge_torque > 0
    c.compute(0.0, q, v)  # time went back: restart
    assert c.status.correction == 0.0
    u = RigidHubController(sensors, ref, gains, model.total_inertia).compute(0.5, q, v)
    y = ref.evaluate(0.5)
    expected = model.total_inertia * y[2] + gains.stiffness * y[0] + gains.damping * y[1]
    assert u == pytest.approx([expected])


def test_arm_run_measures_on_a_synthetic_decay():
    t = np.arange(0.0, 8.0, 1e-3)
    sigma, omega = 0.5, 5.0
    tip = np.where(
        t < 1.0, 0.0, 1.0 + 0.01 * np.exp(-sigma * (t - 1.0)) * np.cos(omega * (t - 1.0))
    )
    run = ArmRun(t, tip, tip, np.where(t < 1.0, 0.0, 1.0), 0 * t, move_end=1.0, goal=1.0)
    assert run.residual_vibration() == pytest.approx(0.01, rel=1e-3)
    analytic = math.log(10.0) / sigma  # envelope 0.01 e^{−σ t} reaches 1e-3
    # the last excursion is a peak of the cosine within half a period before the envelope
    assert analytic - math.pi / omega - 1e-3 < run.settling_time(1e-3) <= analytic
    assert run.settling_time(1e-3, hold=3.0) == math.inf  # not in the band long enough
    n = 3000
    short = ArmRun(t[:n], tip[:n], tip[:n], tip[:n], 0 * t[:n], move_end=1.0, goal=1.0)
    assert short.settling_time(1e-3) == math.inf
    assert short.settling_time(1e-3, extrapolate=True) == pytest.approx(analytic, rel=0.01)


def test_bad_controller_input(arm, setup):
    sensors, gains, model = setup
    move = RestToRest(0.0, 0.5, 1.0)
    with pytest.raises(InvalidGain):
        HubGains(-1.0, 1.0)
    with pytest.raises(InvalidGain):
        HubGains(1.0, -1.0)
    with pytest.raises(InvalidGain):
        HubGains(0.0, 1.0)
    with pytest.raises(InvalidGain):
        HubGains.from_bandwidth(0.4, -30.0)
    with pytest.raises(InvalidGain):
        HubGains.from_bandwidth(-0.4, 30.0)
    with pytest.raises(InvalidParameter, match="order"):
        FlatnessController(sensors, RestToRest(0, 0.5, 1.0, order=3), gains, model)
    with pytest.raises(InvalidParameter, match="order"):
        DampedFlatnessController(sensors, RestToRest(0, 0.5, 1.0, order=2), gains, model)
    with pytest.raises(InvalidGain):
        DampedFlatnessController(sensors, move, gains, model, stiffness_ratio=0.0)
    with pytest.raises(InvalidGain):
        DampedFlatnessController(sensors, move, gains, model, virtual_damping=-1.0)
    with pytest.raises(InvalidGain):
        FlatnessController(sensors, move, (100.0, 10.0), model)
    with pytest.raises(InvalidParameter):
        FlatnessController(sensors, move, gains, "model")
    with pytest.raises(InvalidParameter):
        RigidHubController("sensors", move, gains, 0.4)
    with pytest.raises(InvalidParameter):
        RigidHubController(sensors, move, gains, -0.4)
    with pytest.raises(InvalidParameter):
        simulate_arm(arm, FlatnessController(sensors, move, gains, model), 0.0, move_end=1.0)
