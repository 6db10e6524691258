"""The CoM-offset observer: it learns a wrong model's offset, and is neutral on the exact one."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.controllers import ComOffsetObserver
from wbc.controllers.gains import with_stiffness_floor
from wbc.exceptions import InvalidParameter
from wbc.experiments.balance import BalanceSpec, controller_robot_for, run_balance

CONTACTS = ("l_sole", "r_sole")


@pytest.fixture(scope="module")
def icub() -> wbc.Robot:
    return wbc.load_robot("icub", geometry=False)


def static_wrenches(robot: wbc.Robot, q: np.ndarray) -> np.ndarray:
    """Contact wrenches that hold the TRUE robot at rest at q, shared by the two feet.

    Independent of the observer's formula: the two feet carry equal forces and the foot
    torques that make the total wrench about the world origin equal to minus gravity's
    (m g ẑ at the true CoM c): Σ f_i = m g ẑ, Σ p_i × f_i + τ_i = c × m g ẑ. Shape (2, 6).
    """
    model, data = robot.model, robot.model.createData()
    com = pin.centerOfMass(model, data, q)
    pin.updateFramePlacements(model, data)
    weight = pin.computeTotalMass(model) * np.linalg.norm(model.gravity.linear)
    force = np.array([0.0, 0.0, weight / 2])
    moment = np.cross(com, 2 * force)
    feet = [data.oMf[robot.contact(c).frame_id].translation for c in CONTACTS]
    for p in feet:
        moment -= np.cross(p, force)
    return np.array([np.concatenate([force, moment / 2]) for _ in feet])


def test_observer_converges_to_the_injected_offset(icub: wbc.Robot) -> None:
    # the controller's model has its whole-body CoM 20 mm forward and 10 mm left at q0
    spec = BalanceSpec(com_error=(0.02, 0.01, 0.0))
    believed = controller_robot_for(spec, icub)
    controller = wbc.momentum_balance(believed, CONTACTS)
    q = controller.q_desired
    truth = static_wrenches(icub, q)
    observer = ComOffsetObserver(controller, lambda: truth)  # lags at 10 rad/s, shift's at 2
    v = np.zeros(icub.nv)
    for k in range(4001):  # 4 s at 1 kHz
        observer.compute(k * 1e-3, q, v)
    model_com = pin.centerOfMass(believed.model, believed.model.createData(), q)
    true_com = pin.centerOfMass(icub.model, icub.model.createData(), q)
    injected = (model_com - true_com)[:2]
    # the offset is exactly what the CoM error was built to be at q0 (scaled masses aside)
    np.testing.assert_allclose(injected, [0.02, 0.01], atol=1e-9)
    # the two fast lags leave (1 + 40) e^-40 of the step after 4 s: rounding; the estimate
    # divides by the model's weight, exact here (the CoM error keeps the masses)
    np.testing.assert_allclose(observer.offset[:2], injected, atol=1e-9)
    # the controller is driven to put its model CoM at x_d + ê
    x_d = controller.com_reference.sample(4.0)[0] - observer.reference.shift
    # the shift's own two lags (2 rad/s) on the fast estimate leave ≈ (1 + 8) e^-8 ≈ 3e-3
    # of the step after 4 s (plus the fast lags' 0.1 s delay: < 5e-3 in all)
    np.testing.assert_allclose(observer.reference.shift[:2], injected, atol=5e-3 * 0.02)
    assert np.linalg.norm(x_d - controller.com_desired0) < 1e-12  # Constant reference


def test_observer_is_neutral_on_the_exact_model(icub: wbc.Robot) -> None:
    plain = wbc.momentum_balance(icub, CONTACTS)
    observed = wbc.momentum_balance(icub, CONTACTS)
    q = plain.q_desired
    truth = static_wrenches(icub, q)
    for feedforward in (False, True):
        observer = ComOffsetObserver(observed, lambda: truth, feedforward=feedforward)
        # a constant measured state (q^d, a small twist): L is constant, so L̇ = 0 and the
        # residual is the static wrenches' rounding
        v = 1e-3 * np.random.default_rng(3).standard_normal(icub.nv)
        for k in range(50):
            tau_plain = plain.compute(k * 1e-3, q, v)
            tau_obs = observer.compute(k * 1e-3, q, v)
            # the residual of the exact static wrenches is rounding (~1e-13 N·m on 300 N), so
            # the shift is ~1e-15 m and Δτ ~1e-13 N·m: the torques agree to rounding
            np.testing.assert_allclose(tau_obs, tau_plain, atol=1e-9)
        assert np.abs(observer.residual).max() < 1e-9


@pytest.mark.parametrize("contacts", [CONTACTS, ("l_sole",)])
def test_observer_keeps_the_law_stable_at_rest(icub: wbc.Robot, contacts: tuple[str, ...]) -> None:
    from wbc.analysis import linearize, linearize_observed

    law = linearize(wbc.momentum_balance(icub, contacts, welded=True))
    observer = ComOffsetObserver(
        wbc.momentum_balance(icub, contacts, welded=True), lambda: np.zeros((len(contacts), 6))
    )
    observed = linearize_observed(observer)
    assert observed.n_states == law.n_states + 12
    assert observed.max_real < 0
    # the slowest mode is the law's or the shift's lags (-ω_s), to the central differences'
    # accuracy (O(eps²) truncation, O(1e-16/eps) rounding on rates of ~10³)
    slowest = max(law.max_real, -observer.shift_bandwidth)
    assert abs(observed.max_real - slowest) < 1e-3 * abs(slowest)
    # every eigenvalue of the law is still one of the loop's (relative distance; the
    # observer's coupling through L̇ moves them by a few 1e-3 at most, measured 2.3e-3)
    for lam in law.eigenvalues:
        assert np.min(np.abs(observed.eigenvalues - lam)) < 1e-2 * max(1.0, abs(lam))


def test_observer_rejects_bad_input(icub: wbc.Robot) -> None:
    controller = wbc.momentum_balance(icub, CONTACTS)
    with pytest.raises(InvalidParameter):
        ComOffsetObserver(controller, lambda: np.zeros((2, 6)), bandwidth=0.0)
    with pytest.raises(InvalidParameter):
        ComOffsetObserver(controller, lambda: np.zeros((2, 6)), bandwidth=float("nan"))
    with pytest.raises(InvalidParameter):
        ComOffsetObserver(controller, lambda: np.zeros((2, 6)), shift_bandwidth=-1.0)
    with pytest.raises(InvalidParameter):
        BalanceSpec(observer="on")  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter):
        BalanceSpec(posture_stiffness_floor=-1.0)


def test_stiffness_floor_raises_only_the_soft_joints(icub: wbc.Robot) -> None:
    base = wbc.momentum_balance(icub, CONTACTS)
    kp0 = np.diag(base.gains.posture_kp)
    base.state.update(base.q_desired, np.zeros(icub.nv))
    m_bar = np.diag(base.state.block_diagonal()[0])
    floor = float(np.median(kp0 * m_bar))  # half the joints are softer than this
    floored = wbc.momentum_balance(icub, CONTACTS, posture_stiffness_floor=floor)
    kp1 = np.diag(floored.gains.posture_kp)
    np.testing.assert_array_equal(kp1, np.maximum(kp0, floor / m_bar))
    assert (kp1 * m_bar >= floor * (1 - 1e-12)).all()
    assert (kp1 > kp0).any() and (kp1 == kp0).any()
    same = with_stiffness_floor(base.gains, m_bar, 0.0)
    assert same is base.gains
    with pytest.raises(InvalidParameter):
        with_stiffness_floor(base.gains, m_bar, -1.0)
    with pytest.raises(InvalidParameter):
        wbc.momentum_balance(icub, CONTACTS, posture_stiffness_floor=float("inf"))
    with pytest.raises(InvalidParameter):
        wbc.momentum_balance(icub, CONTACTS, law="classical", posture_stiffness_floor=10.0)


def test_closed_loop_observer_removes_a_small_com_error() -> None:
    # CI-sized: 6 s, two feet, frictional, holding still, the model's CoM 2 mm forward
    # (within what the law tolerates uncorrected). Without the observer the true CoM sits
    # ~2 mm off the reference (the model's CoM is driven onto it); with it, the reference
    # shift removes it.
    common = dict(duration=6.0, amplitude=0.0, com_error=(0.002, 0.0, 0.0))
    plain = run_balance(BalanceSpec(**common), progress=False)  # type: ignore[arg-type]
    observed = run_balance(BalanceSpec(**common, observer=True), progress=False)  # type: ignore[arg-type]
    assert plain.bounded and observed.bounded
    assert plain.true_com_error_max_m is not None and observed.true_com_error_max_m is not None
    assert plain.true_com_error_max_m > 1.5e-3
    # what is left after 5 s: the shift's lags at 2 rad/s leave (1 + 10) e^-10 ≈ 5e-4 of
    # the step (1e-3 mm), plus the law's own error at rest (0.015 mm measured without any
    # model error); 0.1 mm is 5 % of the error removed (measured 0.004 mm)
    assert observed.true_com_error_max_m < 1e-4
    # and the wrench feed-forward keeps the posture: less joint error than uncorrected
    assert observed.joint_error_max_rad < plain.joint_error_max_rad
