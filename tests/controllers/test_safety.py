"""The safety layer: rate-limit ramps, URDF saturation, encoder spikes, the latched stop."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wbc
from wbc.controllers import SafeController, SafetyLayer, momentum_balance
from wbc.controllers.safety import SPIKE_FACTOR, STOP_NONFINITE, STOP_SPIKES
from wbc.exceptions import InvalidParameter

DT = 1e-3


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub", geometry=False)


class Scripted:
    """A controller that returns the torques of a script, one row per call."""

    def __init__(self, torques: np.ndarray) -> None:
        self.torques = np.asarray(torques, dtype=float)
        self.k = 0
        self.status = "scripted"

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        tau = self.torques[self.k]
        self.k += 1
        return tau.copy()


def states(robot: wbc.Robot, n: int) -> tuple[np.ndarray, np.ndarray]:
    """A smooth joint motion about q0: q_j = q0_j + 0.02 sin(2π·2 t + j), q̇ its derivative."""
    t = DT * np.arange(n)[:, None]
    phase = np.arange(robot.na)[None, :]
    q = np.tile(robot.q0, (n, 1))
    v = np.zeros((n, robot.nv))
    w = 2 * math.pi * 2.0
    q[:, robot.actuated_q] += 0.02 * np.sin(w * t + phase)
    v[:, robot.actuated_v] = 0.02 * w * np.cos(w * t + phase)
    return q, v


def drive(controller, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.array([controller.compute(k * DT, q[k], v[k]) for k in range(len(q))])


def test_a_torque_step_comes_out_as_a_ramp_of_the_limit_slope(icub):
    """u steps 0 → h at tick 5 (joint 0) and 0 → −h (joint 1): the output climbs by exactly
    r dt per tick, n = ⌊h / (r dt)⌋ = 10 limited ticks, then holds h. r dt = 1 N·m is a
    power of two and the partial sums are integers, so the ramp is exact in floating point."""
    r, h, n_ticks = 1000.0, 10.5, 20
    u = np.zeros((n_ticks, icub.na))
    u[5:, 0], u[5:, 1] = h, -h
    safe = SafeController(Scripted(u), icub, DT, SafetyLayer(torque_rate_limit=r))
    q, v = states(icub, n_ticks)
    tau = drive(safe, q, v)
    ramp = np.minimum(np.maximum(np.arange(n_ticks) - 4, 0) * r * DT, h)
    np.testing.assert_array_equal(tau[:, 0], ramp)
    np.testing.assert_array_equal(tau[:, 1], -ramp)
    np.testing.assert_array_equal(tau[:, 2:], 0.0)
    assert safe.status.rate_limited_ticks == 10
    assert np.abs(np.diff(tau, axis=0)).max() == r * DT


def test_per_joint_rate_limits_and_the_first_tick_is_not_rate_limited(icub):
    limits = np.linspace(100.0, 2300.0, icub.na)
    start = np.full(icub.na, 5.0)  # the first tick: passed (only saturated)
    u = np.vstack([start, start + 50.0])
    safe = SafeController(Scripted(u), icub, DT, SafetyLayer(torque_rate_limit=tuple(limits)))
    tau = drive(safe, *states(icub, 2))
    np.testing.assert_array_equal(tau[0], start)
    # τ_1 = 5 + r dt is rounded to the spacing of doubles near 5 (2⁻⁵⁰ ≈ 8.9e-16), and so is
    # the difference τ_1 − τ_0 that recovers r dt: one such rounding at most
    np.testing.assert_allclose(tau[1] - tau[0], limits * DT, rtol=0, atol=np.spacing(5.0))


def test_torques_saturate_at_the_urdf_effort_limits(icub):
    limits = icub.torque_limits
    u = np.vstack([2 * limits, -3 * limits, 0.5 * limits])
    safe = SafeController(Scripted(u), icub, DT)
    tau = drive(safe, *states(icub, 3))
    np.testing.assert_array_equal(tau, np.vstack([limits, -limits, 0.5 * limits]))
    assert safe.status.torque_saturated_ticks == 2 and safe.status.rate_limited_ticks == 0


def test_the_default_spike_threshold_is_the_velocity_limit_times_dt_times_the_factor(icub):
    safe = SafeController(Scripted(np.zeros((1, icub.na))), icub, DT)
    vmax = icub.model.velocityLimit[icub.actuated_v]  # iCub's URDF: 100 rad/s everywhere
    np.testing.assert_array_equal(safe.spike_threshold, SPIKE_FACTOR * vmax * DT)


@pytest.fixture(scope="module")
def balance_inputs(icub):
    """Recorded-like states of a smooth motion, made exactly linear at tick K (q_K =
    q_{K−1} + dt q̇_{K−1}, q̇_K = q̇_{K−1}), so that the layer's extrapolation of the last
    good sample is the spike-free sample itself, bit for bit."""
    n, k = 40, 20
    q, v = states(icub, n)
    q[k], v[k] = q[k - 1].copy(), v[k - 1].copy()
    q[k, icub.actuated_q] += DT * v[k - 1, icub.actuated_v]
    return q, v, k


def controller(icub):
    return momentum_balance(icub, icub.contact_set("two-feet"))


def test_an_isolated_encoder_spike_changes_nothing_in_the_torques(icub, balance_inputs):
    """Open loop on the states: a 0.5 rad spike on r_knee at tick K. Behind the layer the
    torques are those of the spike-free stream exactly (the tick is computed from the
    extrapolation, which equals the true sample here); without it they jump (measured
    ≈ 6 N·m on the hips)."""
    q, v, k = balance_inputs
    spiked = q.copy()
    spiked[k, icub.model.joints[icub.joint_id("r_knee")].idx_q] += 0.5
    clean = drive(SafeController(controller(icub), icub, DT), q, v)
    safe = SafeController(controller(icub), icub, DT)
    got = drive(safe, spiked, v)
    np.testing.assert_array_equal(got, clean)
    assert safe.status.spike_ticks == 1 and not safe.status.stopped
    raw = drive(controller(icub), spiked, v)
    assert np.abs(raw[k] - clean[k]).max() > 1.0  # what the layer removed


def test_a_persistent_spike_latches_the_damping_stop_at_the_predicted_tick(icub):
    """Spikes from tick 10 on, max_spike_ticks = 3: ticks 10, 11, 12 are tolerated, tick 13
    (the 4th consecutive spike) stops; from there the output is −K_d q̇ within the limits,
    also after the encoder recovers (tick 30), and the controller is no longer called."""
    n, first, m, kd = 40, 10, 3, 2.0
    q, v = states(icub, n)
    joint = icub.model.joints[icub.joint_id("l_elbow")].idx_q
    q[first:30, joint] += 1.0
    inner = Scripted(np.full((n, icub.na), 3.0))
    layer = SafetyLayer(max_spike_ticks=m, stop_damping=kd)
    safe = SafeController(inner, icub, DT, layer)
    tau = drive(safe, q, v)
    stop = first + m
    np.testing.assert_array_equal(tau[:stop], 3.0)
    expected = np.clip(-kd * v[stop:][:, icub.actuated_v], -icub.torque_limits, icub.torque_limits)
    np.testing.assert_array_equal(tau[stop:], expected)
    s = safe.status
    assert (s.stopped, s.stop_reason, s.stop_tick) == (True, STOP_SPIKES, stop)
    assert s.stop_time == pytest.approx(stop * DT, abs=1e-15)
    assert s.spike_ticks == m + 1 and inner.k == stop  # not called from the stop on


def test_a_non_finite_torque_stops_and_never_reaches_the_output(icub):
    u = np.zeros((5, icub.na))
    u[2, 4] = np.nan
    safe = SafeController(Scripted(u), icub, DT, SafetyLayer.off())
    q, v = states(icub, 5)
    tau = drive(safe, q, v)
    assert np.isfinite(tau).all()
    np.testing.assert_array_equal(tau[2:], -v[2:][:, icub.actuated_v])  # K_d = 1 N·m·s/rad
    s = safe.status
    assert (s.stop_reason, s.stop_tick, s.nonfinite_ticks) == (STOP_NONFINITE, 2, 1)


def test_with_every_setting_off_the_torques_pass_through_bit_for_bit(icub, balance_inputs):
    q, v, k = balance_inputs
    spiked = q.copy()
    spiked[k, icub.actuated_q[3]] += 0.5  # not checked when the spike detection is off
    bare = drive(controller(icub), spiked, v)
    safe = SafeController(controller(icub), icub, DT, SafetyLayer.off())
    np.testing.assert_array_equal(drive(safe, spiked, v), bare)
    huge = np.random.default_rng(0).normal(0.0, 1e4, (10, icub.na))
    passed = drive(SafeController(Scripted(huge), icub, DT, SafetyLayer.off()), q[:10], v[:10])
    np.testing.assert_array_equal(passed, huge)
    assert safe.status.controller is not None and safe.status.spike_ticks == 0


def test_bad_settings_raise(icub):
    for kwargs in (
        {"torque_rate_limit": -1.0},
        {"torque_rate_limit": float("nan")},
        {"encoder_spike": [[0.1]]},
        {"saturate": 1},
        {"max_spike_ticks": 1.5},
        {"max_spike_ticks": -1},
        {"stop_damping": True},
    ):
        with pytest.raises(InvalidParameter):
            SafetyLayer(**kwargs)
    with pytest.raises(InvalidParameter):  # a per-joint setting of the wrong size
        SafeController(Scripted(np.zeros((1, 3))), icub, DT, SafetyLayer(torque_rate_limit=(1, 2)))
    with pytest.raises(InvalidParameter):
        SafeController(Scripted(np.zeros((1, 3))), icub, 0.0)
