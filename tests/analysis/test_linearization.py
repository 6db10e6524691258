"""Rigid closed-loop linearization: exact minimal coordinates, finite-difference Jacobian,
agreement with the nonlinear flow, and the paper's structural facts about the laws."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest
from scipy.linalg import expm

import wbc
from wbc.analysis.linearization import RigidClosedLoop, linearize
from wbc.controllers import momentum_balance
from wbc.exceptions import ConvergenceError, InvalidParameter

ONE, TWO = ("l_sole",), ("l_sole", "r_sole")
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def robot():
    return wbc.load_robot("icub", geometry=False)


@pytest.fixture(scope="module")
def controllers(robot):
    cache = {}

    def get(contacts, law, gains="nava2016"):
        key = (contacts, law, gains)
        if key not in cache:
            cache[key] = momentum_balance(robot, contacts, law, gains)
        return cache[key]

    return get


def feet_error(robot, q, welds, contacts):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    worst = 0.0
    for c, weld in zip(contacts, welds, strict=True):
        placement = data.oMf[robot.frame_id(c)]
        worst = max(
            worst,
            np.abs(placement.translation - weld.translation).max(),
            np.abs(pin.log3(placement.rotation @ weld.rotation.T)).max(),
        )
    return worst


def welds_of(robot, q, contacts):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return [data.oMf[robot.frame_id(c)].copy() for c in contacts]


@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
def test_configuration_keeps_the_feet_at_their_welds(robot, controllers, contacts):
    loop = RigidClosedLoop(controllers(contacts, "lemma2"))
    welds = welds_of(robot, loop.q_ref, contacts)  # the desired posture's feet, computed here
    assert loop.ns == (robot.nv - 6 if len(contacts) == 1 else robot.nv - 12)
    np.testing.assert_allclose(loop.basis.T @ loop.basis, np.eye(loop.ns), atol=1e-12)
    rng = np.random.default_rng(0)
    jq = loop.joint_q
    for _ in range(5):
        s = 0.05 * rng.standard_normal(loop.ns)
        q = loop.configuration(s)
        assert feet_error(robot, q, welds, contacts) < 1e-10
        # Exact coordinates: s = Zᵀ (q_j − q_j^d).
        np.testing.assert_allclose(loop.basis.T @ (q[jq] - loop.q_ref[jq]), s, atol=1e-10)
        np.testing.assert_allclose(np.linalg.norm(q[3:7]), 1.0, atol=1e-12)
    np.testing.assert_allclose(
        pin.difference(robot.model, loop.configuration(np.zeros(loop.ns)), loop.q_ref),
        0.0,
        atol=1e-12,
    )


@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
def test_velocity_keeps_the_feet_still_and_is_the_derivative_of_the_configuration(
    robot, controllers, contacts
):
    loop = RigidClosedLoop(controllers(contacts, "lemma2"))
    rng = np.random.default_rng(1)
    model, data = robot.model, robot.model.createData()
    for _ in range(3):
        s = 0.03 * rng.standard_normal(loop.ns)
        ds = rng.standard_normal(loop.ns)
        q = loop.configuration(s)
        v = loop.velocity(q, ds)
        pin.forwardKinematics(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for c in contacts:
            twist = pin.getFrameVelocity(model, data, robot.frame_id(c), LWA).vector
            np.testing.assert_allclose(twist, 0.0, atol=1e-10)
        np.testing.assert_allclose(loop.basis.T @ v[6:], ds, atol=1e-10)
        h = 1e-6
        fd = pin.difference(
            model, loop.configuration(s - h * ds), loop.configuration(s + h * ds)
        ) / (2 * h)
        np.testing.assert_allclose(v, fd, atol=1e-7 * np.abs(v).max())


@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
def test_state_matrix_matches_a_finite_difference_at_another_step(robot, controllers, contacts):
    ctrl = controllers(contacts, "default")
    # The check's error is the two differences' round-off, ∝ 1/step (see FD_STEP in
    # test_linearization_analytic.py): with A at 1e-6 it was 0.49 of the tolerance on two feet,
    # at 1e-4 it is 0.017 (0.05 on one foot), the 1e-5 directional difference dominating.
    lin = linearize(ctrl, eps=1e-4)
    n = lin.n_states
    assert lin.A.shape == (n, n) and n == 2 * lin.basis.shape[1]
    # Kinematic half: d(s)/dt = ṡ exactly.
    ns = n // 2
    np.testing.assert_allclose(lin.A[:ns, ns:], np.eye(ns), atol=1e-6)
    np.testing.assert_allclose(lin.A[:ns, :ns], 0.0, atol=1e-6)
    loop = RigidClosedLoop(ctrl)
    rng = np.random.default_rng(2)
    h = 1e-5
    for _ in range(3):
        d = rng.standard_normal(n)
        d /= np.linalg.norm(d)
        fd = (loop.rates(h * d) - loop.rates(-h * d)) / (2 * h)
        np.testing.assert_allclose(lin.A @ d, fd, atol=1e-4 * max(1.0, np.abs(fd).max()))
    # Eigenvalues are reported sorted by decreasing real part.
    assert np.all(np.diff(lin.eigenvalues.real) <= 1e-12)
    assert lin.max_real == pytest.approx(lin.eigenvalues.real[0])


def rk4(fun, x, dt, steps):
    for _ in range(steps):
        k1 = fun(x)
        k2 = fun(x + dt / 2 * k1)
        k3 = fun(x + dt / 2 * k2)
        k4 = fun(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return x


@pytest.mark.parametrize(
    ("contacts", "law"), [(ONE, "lemma2"), (TWO, "default"), (TWO, "classical")]
)
def test_linear_prediction_matches_the_nonlinear_flow(robot, controllers, contacts, law):
    """expm(A T) x₀ against RK4 on the nonlinear rates; the gap is second order in x₀."""
    ctrl = controllers(contacts, law)
    lin = linearize(ctrl)
    loop = RigidClosedLoop(ctrl)
    rng = np.random.default_rng(3)
    direction = rng.standard_normal(lin.n_states)
    duration, steps = 0.2, 40
    errors = []
    for amplitude in (1e-4, 1e-5):
        x0 = amplitude * direction
        nonlinear = rk4(loop.rates, x0, duration / steps, steps)
        linear = expm(lin.A * duration) @ x0
        assert np.linalg.norm(nonlinear - x0) > 0.1 * np.linalg.norm(x0)  # it did move
        errors.append(np.linalg.norm(nonlinear - linear) / np.linalg.norm(nonlinear))
    assert errors[1] < 1e-2
    assert errors[1] < 0.2 * errors[0]  # a wrong A would leave an amplitude-independent gap


@pytest.mark.parametrize("gains", ["nava2016", "uniform"])
def test_classical_law_has_three_zero_eigenvalues_on_one_foot(controllers, gains):
    """Without angular integral feedback, the closed loop has three marginal directions."""
    lin = linearize(controllers(ONE, "classical", gains))
    magnitudes = np.sort(np.abs(lin.eigenvalues))
    assert magnitudes[2] < 1e-3
    assert magnitudes[3] > 1e-1


@pytest.mark.parametrize("gains", ["nava2016", "uniform"])
@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
@pytest.mark.parametrize("law", ["lemma2", "default"])
def test_lemma2_and_default_laws_are_asymptotically_stable(controllers, law, contacts, gains):
    lin = linearize(controllers(contacts, law, gains))
    assert lin.max_real < 0
    assert lin.elapsed > 0


def test_non_floating_base_is_rejected(robot, controllers):
    ctrl = controllers(ONE, "lemma2")

    class Stub:
        contacts: tuple[str, ...] = ONE
        q_desired = ctrl.q_desired
        robot = replace(ctrl.robot, floating_base=False)

        def compute(self, t, q, v):
            return np.zeros(ctrl.robot.na)

    with pytest.raises(InvalidParameter):
        RigidClosedLoop(Stub())


def test_unreachable_coordinates_raise_convergence_error(controllers):
    loop = RigidClosedLoop(controllers(TWO, "lemma2"))
    with pytest.raises(ConvergenceError):
        loop.configuration(50.0 * np.ones(loop.ns))
