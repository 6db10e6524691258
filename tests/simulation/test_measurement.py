"""The measurement model: exact quantization and delay, seeded noise statistics."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import InvalidParameter
from wbc.simulation import Simulator
from wbc.simulation.measurement import MeasurementModel, Sensors


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def joint_indices(robot):
    model = robot.model
    joints = [model.joints[j] for j in range(2, model.njoints)]
    return np.array([j.idx_q for j in joints]), np.array([j.idx_v for j in joints])


def samples(robot, model, n):
    sensors = Sensors(model, robot, n_contacts=2)
    q, v, w = robot.q0, np.zeros(robot.nv), np.zeros((2, 6))
    return sensors, [sensors.sample(q, v, w, 0.0) for _ in range(n)]


def check_gaussian(x, sigma):
    """Sample mean and std of N iid N(0, σ²) draws: |mean| < 5 σ/√N, and the std's relative
    error below 5/√(2N) (its standard error is ≈ σ/√(2N)): fails with probability < 1e-6."""
    x = np.asarray(x).ravel()
    n = x.size
    assert abs(x.mean()) < 5 * sigma / np.sqrt(n)
    assert abs(x.std() / sigma - 1) < 5 / np.sqrt(2 * n)


def test_encoder_quantization_is_exact(icub):
    res = 2 * np.pi / 2**14  # a 14-bit encoder
    iq, _ = joint_indices(icub)
    rng = np.random.default_rng(0)
    sensors = Sensors(MeasurementModel(encoder_resolution=res), icub, 2)
    for _ in range(20):
        q = icub.q0.copy()
        q[iq] += rng.uniform(-0.5, 0.5, iq.size)
        got = sensors.sample(q, np.zeros(icub.nv), np.zeros((2, 6)), 0.0).q
        np.testing.assert_array_equal(got[iq], res * np.round(q[iq] / res))
        assert np.all(np.abs(got[iq] - q[iq]) <= res / 2)
        np.testing.assert_array_equal(got[:7], q[:7])  # the base is not an encoder


def test_joint_noise_statistics(icub):
    iq, iv = joint_indices(icub)
    _, out = samples(icub, MeasurementModel(encoder_noise=1e-4, velocity_noise=1e-2, seed=1), 400)
    check_gaussian([s.q[iq] - icub.q0[iq] for s in out], 1e-4)
    check_gaussian([s.v[iv] for s in out], 1e-2)
    assert all(np.array_equal(s.q[:7], icub.q0[:7]) for s in out)


def test_base_estimate_noise_statistics(icub):
    model = MeasurementModel(
        base_position_noise=0.002, base_orientation_noise=0.01, base_velocity_noise=0.05, seed=2
    )
    _, out = samples(icub, model, 4000)
    check_gaussian([s.q[:3] - icub.q0[:3] for s in out], 0.002)
    rotation = pin.Quaternion(icub.q0[3:7]).toRotationMatrix()
    angles = [pin.log3(rotation.T @ pin.Quaternion(s.q[3:7]).toRotationMatrix()) for s in out]
    check_gaussian(angles, 0.01)  # R̂ = R exp(n): log(Rᵀ R̂) = n exactly (|n| < π)
    check_gaussian([s.v[:6] for s in out], 0.05)
    assert all(abs(np.linalg.norm(s.q[3:7]) - 1) < 1e-12 for s in out)


def test_force_torque_sensor_bias_is_constant_and_noise_white(icub):
    model = MeasurementModel(
        force_noise=1.0, torque_noise=0.05, force_bias=3.0, torque_bias=0.2, seed=3
    )
    sensors, out = samples(icub, model, 3000)
    bias = sensors.bias
    assert np.all(np.abs(bias[:, :3]) <= 3.0) and np.all(np.abs(bias[:, 3:]) <= 0.2)
    assert np.abs(bias).min() > 0  # drawn, not zero
    errors = np.array([s.wrenches - bias for s in out])  # true wrenches are zero
    check_gaussian(errors[:, :, :3], 1.0)
    check_gaussian(errors[:, :, 3:], 0.05)


def test_the_same_seed_gives_the_same_measurements(icub):
    model = MeasurementModel(encoder_noise=1e-3, force_bias=1.0, seed=7)
    _, a = samples(icub, model, 5)
    _, b = samples(icub, model, 5)
    _, c = samples(icub, MeasurementModel(encoder_noise=1e-3, force_bias=1.0, seed=8), 5)
    assert all(np.array_equal(x.q, y.q) for x, y in zip(a, b, strict=True))
    assert not np.array_equal(a[0].q, c[0].q)


@pytest.mark.parametrize("delay", [1, 3])
def test_the_controller_sees_the_state_of_exactly_n_ticks_ago(icub, delay):
    sim = Simulator(
        icub,
        contact_model="none",
        measurement=MeasurementModel(delay_ticks=delay),
        backend="python",
    )
    truth = []
    for k in range(10):
        truth.append((sim.q, sim.v))
        got = sim.measure()
        assert got.time == pytest.approx(max(k - delay, 0) * sim.dt)  # when it was taken
        np.testing.assert_array_equal(sim.measure().q, got.q)  # a second call: same sample
        q_then, v_then = truth[max(k - delay, 0)]
        np.testing.assert_array_equal(got.q, q_then)
        np.testing.assert_array_equal(got.v, v_then)
        sim.actuate(np.full(icub.na, 0.5))  # free fall with torques: the state changes
    assert not np.array_equal(truth[-1][1], truth[-1 - delay][1])


def test_without_a_model_measure_is_the_true_state(icub):
    sim = Simulator(icub, backend="python")
    sim.actuate(np.zeros(icub.na))
    m = sim.measure()
    np.testing.assert_array_equal(m.q, sim.q)
    np.testing.assert_array_equal(m.v, sim.v)
    np.testing.assert_array_equal(m.wrenches, sim.contact_wrenches_array)
    assert Simulator(icub, measurement=MeasurementModel()).measurement is None


@pytest.mark.parametrize(
    "kwargs",
    [{"encoder_noise": -1.0}, {"force_bias": float("inf")}, {"delay_ticks": 1.5},
     {"delay_ticks": -1}],
)  # fmt: skip
def test_bad_measurement_models_raise(kwargs):
    with pytest.raises(InvalidParameter):
        MeasurementModel(**kwargs)


def test_wbc_run_feeds_the_controller_the_measurement_and_logs_the_truth(icub):
    class Recorder:
        def __init__(self):
            self.seen = []

        def compute(self, t, q, v):
            self.seen.append(q.copy())
            return np.zeros(icub.na)

    sim = Simulator(
        icub, contact_model="none", measurement=MeasurementModel(delay_ticks=2), backend="python"
    )
    ctrl = Recorder()
    log = wbc.run(sim, ctrl, duration=0.01, log=True)
    np.testing.assert_array_equal(ctrl.seen[5], log.q[3])  # two ticks late
    np.testing.assert_array_equal(ctrl.seen[0], log.q[0])


def test_sense_reports_the_measurement(icub):
    res = 1e-3
    sim = Simulator(
        icub,
        measurement=MeasurementModel(encoder_resolution=res, force_bias=2.0),
        backend="python",
    )
    angle = sim.sensor("icub.l_knee.angle")
    fz = sim.sensor("icub.l_sole.wrench.fz")
    sim.actuate(np.zeros(icub.na))
    values = sim.sense()
    knee = icub.model.joints[icub.model.getJointId("l_knee")].idx_q
    assert values[angle] == res * np.round(sim.q[knee] / res)
    assert values[angle] != sim.q[knee]  # a real angle is not on the 1 mrad grid
    i = list(sim.contact_names).index("l_sole")
    bias = sim.measurement.bias[i, 2]
    assert values[fz] == pytest.approx(sim.contact_wrenches_array[i, 2] + bias, abs=1e-12)


def test_an_encoder_spike_hits_one_joint_for_its_samples_only(icub):
    """spike_tick = 3, spike_ticks = 2 on r_knee: samples 3 and 4 read q + 0.5 there, every
    other sample and joint is the true state exactly; a reset restarts the spike's clock."""
    model = MeasurementModel(spike_size=0.5, spike_tick=3, spike_ticks=2, spike_joint="r_knee")
    assert not model.ideal and MeasurementModel(spike_tick=3, spike_joint="r_knee").ideal
    sensors, out = samples(icub, model, 7)
    knee = icub.model.joints[icub.joint_id("r_knee")].idx_q
    for k, s in enumerate(out):
        expected = icub.q0.copy()
        expected[knee] += 0.5 if k in (3, 4) else 0.0
        np.testing.assert_array_equal(s.q, expected)
    sensors.reset()
    got = [sensors.sample(icub.q0, np.zeros(icub.nv), np.zeros((2, 6)), 0.0).q for _ in range(4)]
    assert got[3][knee] == icub.q0[knee] + 0.5
    with pytest.raises(wbc.JointNotFound):
        Sensors(MeasurementModel(spike_size=0.5, spike_joint="no_knee"), icub, 2)
    with pytest.raises(InvalidParameter):
        MeasurementModel(spike_ticks=-1)
