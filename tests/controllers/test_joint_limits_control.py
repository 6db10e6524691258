"""The controller's opt-in joint limits: the QP rows, a closed loop driven onto a limit, the
linearization at rest, and the backends."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.analysis.linearization import linearize
from wbc.exceptions import ConfigError, InvalidParameter
from wbc.experiments.outcomes import FallDetector, LimitMonitor
from wbc.qp.contact_wrench_qp import OK, SOFT

BOTH = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def tick_pieces(ctrl, q, v):
    """(Φ, t₀, N_Λ, Ḣ*) of one Python tick at (q, v), as the controller builds them."""
    state = ctrl.state
    state.update(q, v)
    _, hdot_star = ctrl._momentum_rate_desired(state, 0.0)
    phi, t0, _ = ctrl._torque_map(state, q, v, ctrl._buffers)
    return phi.copy(), t0.copy(), ctrl._buffers.null.copy(), hdot_star


def accelerations_by_aba(robot, q, v, tau, state, f):
    """ν̇ from Pinocchio's ABA (a second algorithm: the rows use M⁻¹ by Cholesky)."""
    generalized = robot.actuation_matrix @ tau + state.J.T @ f
    return pin.aba(robot.model, robot.model.createData(), q, v, generalized)


def test_an_active_row_is_met_by_a_null_space_torque_that_keeps_momentum_and_contacts(icub):
    """Bound one joint's acceleration 2 rad/s² below what the law gives it; the QP meets the
    row with N_Λ δ, the momentum rate and the feet's accelerations unchanged (checked with
    ABA, a second algorithm: the rows use M⁻¹ from a Cholesky factorization)."""
    ctrl = wbc.momentum_balance(icub, BOTH, joint_limits=True, joint_acceleration_limit=1e4)
    rng = np.random.default_rng(4)
    q = ctrl.q_desired.copy()
    q[icub.actuated_q] += rng.uniform(-0.02, 0.02, icub.na)  # a posture error: the law acts
    v = np.zeros(icub.nv)
    v[icub.actuated_v] = rng.uniform(-0.05, 0.05, icub.na)
    phi, t0, null, hdot_star = tick_pieces(ctrl, q, v)
    state = ctrl.state
    rows = ctrl._joint_rows(state, phi, t0, null)
    args = (phi, t0, state.wrench_map, hdot_star - state.gravity_wrench, state.contact_rotations)
    free = ctrl.qp.solve(*args, None, rows)
    assert free.status == OK and np.abs(free.torque_correction).max() < 1e-6  # inactive
    tau_free = phi @ free.f + t0 + free.torque_correction
    acc_free = accelerations_by_aba(icub, q, v, tau_free, state, free.f)
    j = 16  # l_shoulder_roll: a_hi = the law's acceleration − 2 rad/s²
    upper = rows.upper.copy()
    upper[j] += acc_free[icub.actuated_v][j] - 2.0 - ctrl.last_joint_bounds.upper[j]
    bound = type(rows)(rows.wrench_map, null, rows.correction_map, rows.lower, upper)
    res = ctrl.qp.solve(*args, None, bound)
    assert res.status == OK
    tau = phi @ res.f + t0 + res.torque_correction
    acc = accelerations_by_aba(icub, q, v, tau, state, res.f)
    # the row is met and active; tolerance: the QP's 1e-9 residual through D (entries ≲ 1e3)
    assert acc[icub.actuated_v][j] == pytest.approx(acc_free[icub.actuated_v][j] - 2.0, abs=1e-5)
    # momentum: X f = Ḣ* − m g in both (the rate does not depend on τ)
    np.testing.assert_allclose(state.wrench_map @ res.f, state.wrench_map @ free.f, atol=1e-6)
    # the feet do not accelerate: J ν̇ + J̇ ν = 0 in both (the damped Λ⁺, λ² = 1e-10)
    np.testing.assert_allclose(state.J @ acc + state.Jdot_v, 0.0, atol=1e-5)
    np.testing.assert_allclose(state.J @ acc_free + state.Jdot_v, 0.0, atol=1e-5)
    # it was the correction that did it, not a change of f alone
    assert np.abs(res.torque_correction).max() > 1e-3


def test_the_soft_fallback_keeps_the_joint_rows_hard(icub):
    """A momentum rate the contacts cannot give (pulling the robot up, Ḣ*_z = −2 m g) and an
    active joint row: the soft problem gives up the momentum, not the row."""
    ctrl = wbc.momentum_balance(icub, BOTH, joint_limits=True, joint_acceleration_limit=1e4)
    q, v = ctrl.q_desired.copy(), np.zeros(icub.nv)
    phi, t0, null, _ = tick_pieces(ctrl, q, v)
    state = ctrl.state
    rows = ctrl._joint_rows(state, phi, t0, null)
    pull = np.array([0.0, 0.0, 2 * icub.mass * icub.gravity[2], 0.0, 0.0, 0.0])
    args = (phi, t0, state.wrench_map, pull - state.gravity_wrench, state.contact_rotations)

    def joint_accelerations(res):
        tau = phi @ res.f + t0 + res.torque_correction
        return accelerations_by_aba(icub, q, v, tau, state, res.f)[icub.actuated_v]

    wide = ctrl.qp.solve(*args, None, rows)  # a_max = 1e4: no row active
    assert wide.status == SOFT
    j = 16
    target = joint_accelerations(wide)[j] - 3.0
    upper = rows.upper.copy()
    upper[j] += target - ctrl.last_joint_bounds.upper[j]  # a_hi = 3 rad/s² below it
    bound = type(rows)(rows.wrench_map, null, rows.correction_map, rows.lower, upper)
    res = ctrl.qp.solve(*args, None, bound)
    assert res.status == SOFT
    assert joint_accelerations(res)[j] == pytest.approx(target, abs=1e-5)  # as above
    assert (state.wrench_map @ res.f)[2] > args[3][2] + 1.0  # the momentum is not met


def test_inactive_rows_change_nothing(icub):
    """At a perturbed state far from the limits δ = 0: the torques are the law's."""
    ctrl = wbc.momentum_balance(icub, BOTH, joint_limits=True)
    free = wbc.momentum_balance(icub, BOTH, backend="python")
    rng = np.random.default_rng(5)
    for _ in range(3):
        q = ctrl.q_desired.copy()
        q[icub.actuated_q] += rng.uniform(-0.01, 0.01, icub.na)
        v = np.zeros(icub.nv)
        tau, tau_free = ctrl.compute(0.0, q, v), free.compute(0.0, q, v)
        assert ctrl.last_joint_bounds is not None and ctrl.last_joint_bounds.consistent
        # proxsuite's 1e-9 KKT tolerance on f and δ, through Φ (entries ≲ 1) and N_Λ (≤ 1)
        np.testing.assert_allclose(tau, tau_free, atol=1e-6)


def run_loop(robot, ctrl, duration):
    q0 = robot.standing_configuration(BOTH)
    sim = wbc.Simulator(robot, dt=ctrl.control_period, q0=q0)
    monitor, fall = LimitMonitor(robot), FallDetector(robot, BOTH, q0)
    statuses = set()

    def watch(tick):
        monitor.update(tick.q, tick.v)
        statuses.add(tick.status.qp_status)

    wbc.run(sim, ctrl, duration, callbacks=[watch])
    monitor.update(sim.q, sim.v)
    return monitor, fall.check(sim.q), statuses, ctrl.status.com_error


def test_a_posture_beyond_a_limit_is_stopped_at_the_limit_and_the_robot_balances(icub):
    """q^d with the left elbow at 0 rad (its range starts at 0.096 rad).

    Without the rows the ``default`` law's reference, moving the posture towards q^d with
    the feet fixed, takes the left shoulder pitch 0.052 rad past its upper limit (0.087 rad)
    within 1 s. With them every joint stays inside. The margin here is 1e-5 rad, not the
    default 1e-3: above the 1.7e-7 rad overshoot of holding the torque rather than the
    acceleration over a period (measured with no margin), and below the 2.7e-4 rad the
    shoulder, arriving at 0.27 rad/s, travels in one period, so that bounds that forgot the
    velocity would fail here (with the default margin: +9.998e-4 rad).
    """
    q_d = icub.standing_configuration(BOTH).copy()
    q_d[icub.model.joints[icub.joint_id("l_elbow")].idx_q] = 0.0
    today = wbc.momentum_balance(icub, BOTH, q_desired=q_d)
    monitor, fell, _, _ = run_loop(icub, today, 1.0)
    assert monitor.position_margin_min < -0.04 and fell == ""  # the premise
    ctrl = wbc.momentum_balance(
        icub, BOTH, q_desired=q_d, joint_limits=True, joint_limit_margin=1e-5
    )
    assert ctrl.backend == "python"
    monitor, fell, statuses, com_error = run_loop(icub, ctrl, 1.0)
    assert monitor.position_margin_min >= 0.0
    assert monitor.velocity_ratio_max <= 1.0
    assert fell == "" and statuses == {OK}
    assert np.linalg.norm(com_error) < 5e-3  # it still balances: the CoM held to 5 mm


def test_the_rest_spectrum_is_unchanged_by_inactive_rows(icub):
    """At the standing rest state the limits are far: the linearization is the law's.

    Same finite-difference step as the stability suite (1e-4). With the rows the QP has δ
    too, which proxsuite returns as zero to its tolerance, not exactly: A moved by 2.6e-5
    (measured; 1.5e-7 of max |A| = 176; the tolerance 1e-9 over the step, through M⁻¹),
    allowed 1e-4. The slowest eigenvalue, simple, moved by 7e-8 1/s, allowed 1e-6: far
    inside the suite's 5 %, and the law's guarantee (max real part < 0) holds. (A cluster
    of nearly repeated eigenvalues at −6.32 1/s moves by up to 6e-3 for that change of A,
    as it does by 4e-5 between the Python and compiled ticks: it is not compared.)
    """
    with_rows = linearize(wbc.momentum_balance(icub, BOTH, joint_limits=True), eps=1e-4)
    without = linearize(wbc.momentum_balance(icub, BOTH, backend="python"), eps=1e-4)
    assert with_rows.max_real < 0
    assert with_rows.max_real == pytest.approx(without.max_real, abs=1e-6)
    assert np.abs(with_rows.A - without.A).max() < 1e-4


def test_the_compiled_tick_refuses_joint_limits_by_name(icub):
    with pytest.raises(ConfigError, match="joint_limits"):
        wbc.momentum_balance(icub, BOTH, joint_limits=True, backend="kernel")
    assert wbc.momentum_balance(icub, BOTH, joint_limits=True).backend == "python"
    ctrl = wbc.momentum_balance(icub, BOTH)
    assert ctrl.joint_limits is None and ctrl.qp.n_joint_rows == 0 and ctrl.qp.n_x == 12


@pytest.mark.parametrize(
    "kw",
    [
        {"control_period": 0.0},
        {"joint_acceleration_limit": -1.0},
        {"joint_limit_margin": -1e-3},
    ],
)
def test_bad_joint_limit_options_raise(icub, kw):
    with pytest.raises(InvalidParameter):
        wbc.momentum_balance(icub, BOTH, joint_limits=True, **kw)
