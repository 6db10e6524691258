"""One controller tick against the rigid-contact dynamics computed here with Pinocchio.

The torques τ = Φ f + t₀ must make the contacts carry exactly the wrenches f the QP chose,
with the feet not accelerating, and (status OK) the momentum change at the rate Ḣ* asked.
No simulation: the closed-loop regression runs live elsewhere.
"""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.controllers import ControllerStatus, MomentumBalanceController, momentum_balance
from wbc.exceptions import (
    ChoiceError,
    ConfigError,
    ContactNotFound,
    InvalidParameter,
    InvalidState,
)
from wbc.qp.contact_wrench_qp import ContactWrenchQP, WrenchSolution
from wbc.qp.problem import Solution
from wbc.references import Sinusoid

needs_kernels = pytest.mark.skipif(
    wbc.kernels.load() is None, reason="the compiled kernels are not installed"
)

ONE, TWO = ("l_sole",), ("l_sole", "r_sole")
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def robot():
    return wbc.load_robot("icub", geometry=False)


def perturbed_state(robot, contacts, seed, size=0.01):
    """Joints moved a little from the standing posture, the base keeping foot 0 in place;
    joint rates with the base velocity that keeps foot 0 still."""
    rng = np.random.default_rng(seed)
    q = (robot.q0_left_foot if len(contacts) == 1 else robot.q0).copy()
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q)
    weld = data.oMf[robot.frame_id(contacts[0])].copy()
    q[7:] += size * rng.standard_normal(robot.nq - 7)
    pin.framesForwardKinematics(model, data, q)
    base = pin.XYZQUATToSE3(q[:7])
    q[:7] = pin.SE3ToXYZQUAT(weld * data.oMf[robot.frame_id(contacts[0])].inverse() * base)
    v = np.zeros(robot.nv)
    v[6:] = 5 * size * rng.standard_normal(robot.nv - 6)
    jac = pin.computeFrameJacobian(model, data, q, robot.frame_id(contacts[0]), LWA)
    v[:6] = -np.linalg.solve(jac[:, :6], jac[:, 6:] @ v[6:])
    return q, v


def rigid_contact_dynamics(robot, contacts, q, v, tau):
    """(ν̇, f) of M ν̇ + h = B τ + Jᵀ f, J ν̇ + J̇ν = 0 (LOCAL_WORLD_ALIGNED wrenches)."""
    model, data = robot.model, robot.model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    bias = pin.rnea(model, data, q, v, np.zeros(robot.nv))
    pin.forwardKinematics(model, data, q, v, np.zeros(robot.nv))
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(c), LWA) for c in contacts])
    drift = np.concatenate(
        [
            pin.getFrameClassicalAcceleration(model, data, robot.frame_id(c), LWA).vector
            for c in contacts
        ]
    )
    nv, nf = robot.nv, jac.shape[0]
    tau_full = np.zeros(nv)
    tau_full[robot.actuated_v] = tau
    kkt = np.block([[mass, -jac.T], [jac, np.zeros((nf, nf))]])
    sol = np.linalg.solve(kkt, np.r_[tau_full - bias, -drift])
    return sol[:nv], sol[nv:], jac, drift


CASES = [(contacts, law) for contacts in (ONE, TWO) for law in ("classical", "lemma2", "default")]


@pytest.mark.parametrize(("contacts", "law"), CASES, ids=[f"{len(c)}-{law}" for c, law in CASES])
@pytest.mark.parametrize("welded", [False, True], ids=["unilateral", "welded"])
def test_torques_make_the_contacts_carry_the_chosen_wrenches(robot, contacts, law, welded):
    ctrl = momentum_balance(robot, contacts, law, welded=welded)
    for seed in (0, 1):
        q, v = perturbed_state(robot, contacts, seed)
        tau = ctrl.compute(0.0, q, v)
        status = ctrl.status
        assert isinstance(status, ControllerStatus)
        assert status.qp_status == "OK"
        assert tau.shape == (robot.na,) and np.all(np.isfinite(tau))
        acc, forces, jac, drift = rigid_contact_dynamics(robot, contacts, q, v, tau)
        np.testing.assert_allclose(forces, status.wrenches, atol=1e-6)
        np.testing.assert_allclose(jac @ acc + drift, 0.0, atol=1e-9)
        # The momentum rate of the resulting motion (Pinocchio's dh_G from ν̇) is Ḣ*.
        data = robot.model.createData()
        pin.computeCentroidalMomentumTimeVariation(robot.model, data, q, v, acc)
        np.testing.assert_allclose(data.dhg.vector, status.momentum_rate_desired, atol=1e-6)
        np.testing.assert_allclose(
            status.momentum_rate_achieved, status.momentum_rate_desired, atol=1e-6
        )
        # Status bookkeeping against direct computations.
        com = pin.centerOfMass(robot.model, data, q)
        np.testing.assert_allclose(status.com_error, com - ctrl.com_desired0, atol=1e-9)
        hg = pin.computeCentroidalMomentum(robot.model, data, q, v).vector
        if law != "default":
            np.testing.assert_allclose(status.momentum_error, hg, atol=1e-9)
            np.testing.assert_allclose(
                status.joint_error, q[robot.actuated_q] - ctrl.q_desired[robot.actuated_q]
            )


def test_soft_ticks_still_apply_the_chosen_wrenches(robot):
    """A fast base motion on one foot asks for more than friction and CoP allow: SOFT."""
    ctrl = momentum_balance(robot, ONE, "lemma2")
    q, _ = perturbed_state(robot, ONE, 1)
    v = 0.2 * np.random.default_rng(1).standard_normal(robot.nv)
    tau = ctrl.compute(0.0, q, v)
    assert ctrl.status.qp_status == "SOFT"
    _, forces, _, _ = rigid_contact_dynamics(robot, ONE, q, v, tau)
    np.testing.assert_allclose(forces, ctrl.status.wrenches, atol=1e-6)
    # the achieved rate is the one of the motion these torques make (Pinocchio's dh_G)
    acc = rigid_contact_dynamics(robot, ONE, q, v, tau)[0]
    data = robot.model.createData()
    pin.computeCentroidalMomentumTimeVariation(robot.model, data, q, v, acc)
    np.testing.assert_allclose(ctrl.status.momentum_rate_achieved, data.dhg.vector, atol=1e-6)
    assert np.abs(ctrl.status.momentum_rate_achieved - ctrl.status.momentum_rate_desired).max() > 1


def test_moving_reference_tick_is_consistent_with_the_contact_dynamics(robot):
    ctrl = momentum_balance(
        robot, TWO, "default", com_reference=Sinusoid(amplitude=0.02, frequency=0.5)
    )
    q, v = perturbed_state(robot, TWO, 3)
    for t in (0.0, 0.4, 0.8, 1.2):
        tau = ctrl.compute(t, q, v)
    assert ctrl.status.qp_status == "OK"
    acc, forces, _, _ = rigid_contact_dynamics(robot, TWO, q, v, tau)
    np.testing.assert_allclose(forces, ctrl.status.wrenches, atol=1e-6)
    data = robot.model.createData()
    pin.computeCentroidalMomentumTimeVariation(robot.model, data, q, v, acc)
    np.testing.assert_allclose(data.dhg.vector, ctrl.status.momentum_rate_desired, atol=1e-6)
    x_d = Sinusoid(amplitude=0.02, frequency=0.5).sample(1.2, ctrl.com_desired0)[0]
    com = pin.centerOfMass(robot.model, data, q)
    np.testing.assert_allclose(ctrl.status.com_error, com - x_d, atol=1e-12)


@pytest.mark.parametrize("backend", ["python", pytest.param("kernel", marks=needs_kernels)])
def test_torque_limits_are_respected(robot, backend):
    """Limits below what the unlimited tick asks of the ankles bind, and hold.

    Regression for a test that could not fail and did fail: with the URDF limits and a 3 cm
    perturbation no limit bound (|τ| ≤ 0.97 of them with or without the rows), but the soft
    QP took 242–253 of its 300 iterations in the compiled tick, so the last bits of its inputs
    (OpenBLAS's Sandybridge or Katmai kernels instead of Haswell) made it FAILED. Here the hard
    QP is infeasible (the ankles cannot give what the posture asks), the soft one converges in
    34–48 iterations (OpenBLAS Haswell, Sandybridge; proxsuite AVX2, SSE2) and keeps the
    torque rows: proxsuite stops at a primal residual ≤ eps_abs = 1e-9 N·m on them, so 1e-6
    N·m is round-off room (measured ≤ 1.2e-13); a limit ignored would be exceeded by 43 %.
    """
    q, v = perturbed_state(robot, TWO, 4)
    free = momentum_balance(robot, TWO, "lemma2", backend=backend).compute(0.0, q, v)
    ankles = [robot.actuated_joints.index(f"{side}_ankle_pitch") for side in "lr"]
    limits = robot.torque_limits.copy()
    limits[ankles] = 0.7 * np.abs(free[ankles])
    limited = dataclasses.replace(robot, torque_limits=limits)
    ctrl = momentum_balance(limited, TWO, "lemma2", torque_limits=True, backend=backend)
    tau = ctrl.compute(0.0, q, v)
    assert ctrl.status.qp_status in ("OK", "SOFT")
    assert np.all(np.abs(tau) <= limits + 1e-6)
    np.testing.assert_allclose(np.abs(tau[ankles]), limits[ankles], rtol=0, atol=1e-6)


# ---------------------------------------------------------------- never non-finite
def failing_solution(n):
    return Solution(False, "MAX_ITER_REACHED", np.full(n, np.nan), 300, 0.0, np.inf)


def make_qp_fail(ctrl, monkeypatch):
    """Every QP solve fails from now on: the hard one (Python or compiled) and the soft one."""
    n = ctrl.qp.n
    if ctrl.backend == "kernel":
        ctrl._kernel.set_qp_max_iter(1)  # one proxsuite iteration cannot reach 1e-9
    monkeypatch.setattr(ctrl.qp.hard, "solve", lambda *a, **k: failing_solution(n))
    monkeypatch.setattr(ctrl.qp.soft, "solve", lambda *a, **k: failing_solution(n))


BACKENDS = ["python", pytest.param("kernel", marks=needs_kernels)]


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_failed_qp_returns_the_last_safe_torques(robot, monkeypatch, backend):
    ctrl = momentum_balance(robot, TWO, "lemma2", backend=backend)
    q, v = perturbed_state(robot, TWO, 5)
    safe = ctrl.compute(0.0, q, v).copy()
    safe_wrenches = ctrl.status.wrenches.copy()
    make_qp_fail(ctrl, monkeypatch)
    q2, v2 = perturbed_state(robot, TWO, 6)
    tau = ctrl.compute(0.01, q2, v2)
    assert ctrl.status.qp_status == "FAILED"
    np.testing.assert_array_equal(tau, safe)
    np.testing.assert_array_equal(ctrl.status.wrenches, safe_wrenches)
    tau[:] = 1e9  # the returned array is a copy: it cannot corrupt the safe torques
    np.testing.assert_array_equal(ctrl.compute(0.02, q2, v2), safe)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_failed_first_tick_returns_zero_torques(robot, monkeypatch, backend):
    ctrl = momentum_balance(robot, ONE, "classical", backend=backend)
    make_qp_fail(ctrl, monkeypatch)
    tau = ctrl.compute(0.0, *perturbed_state(robot, ONE, 7))
    assert ctrl.status.qp_status == "FAILED"
    np.testing.assert_array_equal(tau, np.zeros(robot.na))


def test_non_finite_wrenches_reported_ok_are_not_used(robot, monkeypatch):
    # the Python tick's QP is replaced by one that lies (the compiled tick checks the same)
    ctrl = momentum_balance(robot, TWO, "default", backend="python")
    q, v = perturbed_state(robot, TWO, 8)
    safe = ctrl.compute(0.0, q, v).copy()
    bad = WrenchSolution("OK", np.full(12, np.nan), failing_solution(12))
    monkeypatch.setattr(ContactWrenchQP, "solve", lambda self, *a: bad)
    tau = ctrl.compute(0.01, q, v)
    assert np.all(np.isfinite(tau))
    np.testing.assert_array_equal(tau, safe)
    assert ctrl.status.qp_status == "FAILED"


# ---------------------------------------------------------------- bounded ticks
@pytest.mark.parametrize("backend", BACKENDS)
def test_an_infeasible_tick_is_bounded_and_answers_failed(robot, backend):
    """Regression: f_z ≥ 10⁶ N makes the hard QP infeasible and the soft one so badly scaled
    that proxsuite never converges; its soft solve once ran 357 264 iterations (≈ 2 s)
    against a cap of 300, because proxsuite's max_iter caps its outer loop only."""
    ctrl = momentum_balance(robot, TWO, min_normal_force=1e6, backend=backend, qp_max_iter=300)
    tau = ctrl.compute(0.0, robot.q0, np.zeros(robot.nv))
    assert ctrl.status.qp_status == "FAILED"
    np.testing.assert_array_equal(tau, np.zeros(robot.na))  # no safe torques yet: zero
    soft = ctrl.qp.last_solutions[-1]
    assert not soft.found and 0 < soft.iterations <= 300
    if backend == "python":
        hard = ctrl.qp.last_solutions[0]
        assert not hard.found
        assert ctrl.status.iterations == hard.iterations + soft.iterations <= 2 * 300


def test_an_unreachable_reference_gives_bounded_soft_or_failed_ticks(robot):
    """A 10 m CoM sinusoid cannot be followed: the run once hung in multi-second ticks.
    Now every tick's solves stay within their caps, the torques stay finite, and the QP
    answers SOFT or FAILED once the reference leaves the support."""
    cap = 100
    ctrl = momentum_balance(
        robot,
        TWO,
        com_reference=Sinusoid(amplitude=10.0, frequency=0.3, axis="y"),
        backend="python",
        qp_max_iter=cap,
    )
    sim = wbc.Simulator(robot, q0=ctrl.q_desired, backend="python")
    seen = set()
    try:
        for _ in range(450):  # it lost the support after ≈ 0.38 s when measured
            tau = ctrl.compute(sim.time, sim.q, sim.v)
            assert np.isfinite(tau).all()
            assert all(s.iterations <= cap for s in ctrl.qp.last_solutions)
            assert ctrl.status.iterations <= 2 * cap
            seen.add(ctrl.status.qp_status)
            sim.actuate(tau)
    except wbc.SimulationDiverged:
        pass  # the robot is thrown about: the point is that the ticks stay bounded
    assert seen & {"SOFT", "FAILED"}


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize("backend", BACKENDS)
def test_nan_state_raises(robot, backend):
    ctrl = momentum_balance(robot, TWO, "classical", backend=backend)
    q = robot.q0.copy()
    q[10] = np.nan
    with pytest.raises(InvalidState):
        ctrl.compute(0.0, q, np.zeros(robot.nv))
    v = np.zeros(robot.nv)
    v[3] = np.inf
    with pytest.raises(InvalidState):
        ctrl.compute(0.0, robot.q0, v)
    with pytest.raises(InvalidState):
        ctrl.compute(0.0, robot.q0[:-1], np.zeros(robot.nv))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("t", [math.inf, math.nan, "now", None, True, [0.0]])
def test_a_time_that_is_not_a_finite_number_raises(robot, backend, t):
    """``compute(inf, ...)`` with a sinusoid was a math domain error; nan passed silently."""
    ctrl = momentum_balance(robot, TWO, com_reference=Sinusoid(), backend=backend)
    with pytest.raises(InvalidParameter) as info:
        ctrl.compute(t, robot.q0, np.zeros(robot.nv))
    assert info.value.name == "t"


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(
    ("q", "v"),
    [("abc", None), (None, "abc"), ("q0", [object()] * 29), ("q0", True)],
    ids=["q-text", "v-text", "v-objects", "v-bool"],
)
def test_a_state_that_is_not_numbers_raises(robot, backend, q, v):
    ctrl = momentum_balance(robot, TWO, "classical", backend=backend)
    q = robot.q0 if q == "q0" else q
    v = np.zeros(robot.nv) if v is None else v
    with pytest.raises(InvalidState) as info:
        ctrl.compute(0.0, q, v)
    assert info.value.name in ("q", "v")


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("scale", [0.0, 2.0, 0.5, 1.0 + 1e-5])
def test_a_base_quaternion_that_is_not_unit_raises(robot, backend, scale):
    """×2 once gave a SOFT tick with 264 N·m and no error; zero stayed zero after a step."""
    ctrl = momentum_balance(robot, TWO, "classical", backend=backend)
    q = robot.q0.copy()
    q[3:7] *= scale
    with pytest.raises(InvalidState) as info:
        ctrl.compute(0.0, q, np.zeros(robot.nv))
    assert info.value.name == "q[3:7]"


def test_a_quaternion_within_the_documented_tolerance_is_accepted(robot):
    from wbc.model.robot import QUATERNION_TOLERANCE

    q = robot.q0.copy()
    q[3:7] *= 1.0 + 0.5 * QUATERNION_TOLERANCE
    robot.check_state(q)


def test_unknown_law_lists_the_laws(robot):
    with pytest.raises(ChoiceError) as info:
        momentum_balance(robot, TWO, "lemma3")
    assert info.value.available == ["classical", "default", "lemma2"]


def test_unknown_contact(robot):
    with pytest.raises(ContactNotFound) as info:
        momentum_balance(robot, ("l_sole", "r_foot"), "classical")
    assert info.value.available == ["l_sole", "r_sole"]


def test_one_foot_stands_on_the_declared_configuration(robot):
    """Either foot has a standing configuration (the right one once had none)."""
    for contact in robot.contacts:
        ctrl = momentum_balance(robot, (contact,), "classical")
        np.testing.assert_array_equal(ctrl.q_desired, robot.q0_one_foot[contact])


def test_one_foot_without_a_standing_configuration_needs_q_desired():
    """A posture declared for the left foot without a mirror rule: no right-foot stance."""
    from wbc.model import build_robot, robot_spec

    spec = robot_spec("icub")
    robot = build_robot(
        spec.urdf_path.read_text(), name="icub", floating_base=True, contacts=spec.contacts,
        locked_joints=spec.locked_joints, srdf=spec.srdf_path,
        standing_state=spec.standing_state, geometry=False,
        one_foot_posture={j: np.deg2rad(a) for j, a in spec.one_foot_posture_deg.items()},
        gain_presets=spec.gains, joint_groups=spec.joint_groups, contact_legs=spec.contact_legs,
    )  # fmt: skip
    assert robot.q0_right_foot is None
    with pytest.raises(ConfigError) as info:
        momentum_balance(robot, ("r_sole",), "classical")
    assert "q_desired" in str(info.value) and "l_sole" in str(info.value)
    # any given q_desired is used
    ctrl = MomentumBalanceController(robot, ("r_sole",), "classical", q_desired=robot.q0)
    np.testing.assert_array_equal(ctrl.q_desired, robot.q0)


@pytest.mark.parametrize(
    ("contacts", "options"),
    [
        (("l_sole", "l_sole"), {}),
        (("l_sole", "r_sole", "l_sole"), {}),
        (TWO, {"law": "classical", "posture_damping_ratio": 1.0}),
        (TWO, {"law": "lemma2", "posture_damping_ratio": 0.0}),
        (TWO, {"law": "lemma2", "posture_damping_ratio": float("nan")}),
    ],
)
def test_bad_options(robot, contacts, options):
    with pytest.raises(InvalidParameter):
        MomentumBalanceController(robot, contacts, **options)


def test_bad_q_desired(robot):
    with pytest.raises(InvalidState):
        MomentumBalanceController(robot, TWO, "lemma2", q_desired=np.full(robot.nq, np.nan))


@pytest.mark.parametrize("backend", ["python", pytest.param("kernel", marks=needs_kernels)])
def test_last_problem_is_not_overwritten_by_the_next_tick(robot, backend):
    """Regression: with the Python backend ``last_problem`` was the QP's working buffers, so a
    problem kept from one tick silently became the next tick's."""
    ctrl = momentum_balance(robot, TWO, backend=backend)
    q1, v1 = perturbed_state(robot, TWO, seed=1)
    q2, v2 = perturbed_state(robot, TWO, seed=2)
    ctrl.compute(0.0, q1, v1)
    kept = ctrl.last_problem
    snapshot = {key: np.array(getattr(kept, key)) for key in "HgAbClu"}
    ctrl.compute(0.001, q2, v2)
    second = ctrl.last_problem
    # the two ticks ask different problems (else this test could not fail) ...
    assert any(not np.array_equal(getattr(second, key), snapshot[key]) for key in "HgAbClu")
    # ... and the kept one still holds the first tick's, bit for bit
    for key in "HgAbClu":
        np.testing.assert_array_equal(getattr(kept, key), snapshot[key], err_msg=key)


@needs_kernels
def test_a_feasible_qp_the_compiled_tick_misses_is_solved_cold_in_python(robot):
    """The compiled solve capped at one proxsuite iteration cannot certify the hard QP: the
    fallback solves the same hard problem from a cold start in Python (status OK, not SOFT),
    giving the Python tick's torques (both solve the one convex QP to the 1e-9 KKT tolerance;
    the torques agree to 1e-6 N·m, the QP's scale times its tolerance, with margin)."""
    q, v = perturbed_state(robot, TWO, 5)
    compiled = momentum_balance(robot, TWO, "lemma2", backend="kernel")
    reference = momentum_balance(robot, TWO, "lemma2", backend="python")
    compiled._kernel.set_qp_max_iter(1)
    tau = compiled.compute(0.0, q, v)
    assert compiled.status.qp_status == "OK"
    np.testing.assert_allclose(tau, reference.compute(0.0, q, v), atol=1e-6)


@pytest.mark.parametrize("contacts", [("l_sole", "r_sole"), ("l_sole",)])
def test_the_desired_posture_is_the_controllers_own_copy(contacts):
    """q_desired defaults to the robot's standing configuration (robot.q0, or a one-foot
    one): writing into the controller's copy must not move the robot's, nor the caller's."""
    robot = wbc.load_robot("icub", geometry=False)  # its own: this test writes into arrays
    standing = robot.standing_configuration(contacts)
    before = standing.copy()
    ctrl = momentum_balance(robot, contacts)
    ctrl.q_desired[7] += 0.1
    np.testing.assert_array_equal(robot.standing_configuration(contacts), before)
    given = before.copy()
    momentum_balance(robot, contacts, q_desired=given).q_desired[7] += 0.1
    np.testing.assert_array_equal(given, before)
