"""The optional disturbances of BalanceSpec: model errors, pushes, noise, gain scales."""

import math

import numpy as np
import pinocchio as pin
import pytest

from wbc.exceptions import FrameNotFound, InvalidParameter
from wbc.experiments.balance import BalanceSpec, controller_robot_for, gains_for, run_balance
from wbc.model.loading import load_robot


@pytest.fixture(scope="module")
def icub():
    return load_robot("icub", geometry=False)


def _com(robot, q):
    return pin.centerOfMass(robot.model, robot.model.createData(), q)


def test_no_model_error_returns_the_same_robot(icub):
    assert controller_robot_for(BalanceSpec(), icub) is icub


def test_mass_error_scales_the_mass_and_keeps_the_com(icub):
    believed = controller_robot_for(BalanceSpec(mass_error=0.2), icub)
    assert believed.mass == pytest.approx(1.2 * icub.mass)
    # independent of Pinocchio's CoM: Σ m_i p_i / Σ m_i from the joint placements
    data = icub.model.createData()
    pin.forwardKinematics(icub.model, data, icub.q0)
    masses = np.array([inertia.mass for inertia in believed.model.inertias])
    points = np.array(
        [data.oMi[j].act(believed.model.inertias[j].lever) for j in range(icub.model.njoints)]
    )
    np.testing.assert_allclose(masses @ points / masses.sum(), _com(icub, icub.q0), atol=1e-12)
    # the rotational inertia scales too, the true robot is untouched
    j = int(np.argmax(masses))
    np.testing.assert_allclose(
        believed.model.inertias[j].inertia, 1.2 * icub.model.inertias[j].inertia
    )
    assert icub.model.inertias[j].mass == pytest.approx(masses[j] / 1.2)


@pytest.mark.parametrize("link", [None, "chest", "root_link"])
def test_com_error_moves_the_whole_body_com_by_the_vector(icub, link):
    delta = np.array([0.01, -0.02, 0.005])
    spec = BalanceSpec(com_error=tuple(delta), com_error_link=link, mass_error=-0.1)
    believed = controller_robot_for(spec, icub)
    np.testing.assert_allclose(_com(believed, icub.q0) - _com(icub, icub.q0), delta, atol=1e-12)
    assert believed.mass == pytest.approx(0.9 * icub.mass)
    # at another configuration the error differs (it is a body's CoM that moved)
    rng = np.random.default_rng(0)
    q = pin.integrate(icub.model, icub.q0, 0.3 * rng.standard_normal(icub.nv))
    assert not np.allclose(_com(believed, q) - _com(icub, q), delta, atol=1e-4)


def test_com_error_link_must_exist(icub):
    with pytest.raises(FrameNotFound, match="no_such_link"):
        controller_robot_for(
            BalanceSpec(com_error=(0.01, 0, 0), com_error_link="no_such_link"), icub
        )


def test_gain_scales_keep_the_damping_ratio(icub):
    contacts = tuple(icub.contacts)
    base = gains_for(BalanceSpec(), icub, contacts)
    assert base is None  # the preset name is passed on untouched
    from wbc.controllers.gains import resolve_gains

    ref = resolve_gains(icub, None, contacts)
    scaled = gains_for(
        BalanceSpec(momentum_gain_scale=2.0, posture_gain_scale=4.0), icub, contacts
    )

    def zeta(kp, ki):  # s² + kp s + ki: ζ = kp / (2 √ki), ω = √ki
        return np.diag(kp) / (2 * np.sqrt(np.diag(ki)))

    m0, m1 = ref.momentum, scaled.momentum
    np.testing.assert_allclose(zeta(m1.kp_linear, m1.ki_linear), zeta(m0.kp_linear, m0.ki_linear))
    np.testing.assert_allclose(np.sqrt(np.diag(m1.ki_linear)), 2 * np.sqrt(np.diag(m0.ki_linear)))
    # posture: ζ ∝ kd / √kp unchanged, kp × 4
    np.testing.assert_allclose(
        np.diag(scaled.posture_kd) / np.sqrt(np.diag(scaled.posture_kp)),
        np.diag(ref.posture_kd) / np.sqrt(np.diag(ref.posture_kp)),
    )
    np.testing.assert_allclose(scaled.posture_kp, 4 * ref.posture_kp)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("push_force", (1.0, 2.0)),
        ("push_force", (1.0, math.nan, 0.0)),
        ("com_error", "abc"),
        ("push_duration", 0.0),
        ("push_start", -0.1),
        ("mass_error", -1.0),
        ("noise_q", -1e-3),
        ("noise_v", math.inf),
        ("momentum_gain_scale", 0.0),
        ("posture_gain_scale", True),
        ("seed", -1),  # was a numpy error
        ("seed", 1.5),
        ("seed", "1"),
        ("seed", True),
        ("elastic_ankles", -5.0),  # was a math domain error
        ("elastic_ankles", 0.0),
        ("elastic_ankles", "stiff"),
        ("frequency", 1e-308),  # was an OverflowError
        ("frequency", "0.3"),
        ("frequency", 501.0),  # above the Nyquist frequency of dt = 1 ms
        ("amplitude", True),
        ("amplitude", "big"),
        ("duration", math.nan),
        ("duration", 1e9),  # 1e12 ticks: more than MAX_TICKS
        ("dt", 1e-300),
        ("dt", True),
        ("push_force", (1.0, True, 0.0)),
        ("push_force", "abc"),
        ("robot", None),
        ("robot_file", 5),
        ("gains", 3),
    ],
)
def test_bad_disturbance_values_raise(field, value):
    with pytest.raises(InvalidParameter, match=field):
        BalanceSpec(**{field: value})


def test_vectors_given_as_lists_become_tuples():
    spec = BalanceSpec(push_force=[0, 10, 0], com_error=[0, 0, 0])
    assert spec.push_force == (0.0, 10.0, 0.0)
    hash(spec)


def test_a_lateral_push_moves_the_com_its_way_less_than_a_free_body():
    """During a push of F over T on a standing robot the CoM moves along F, by less than the
    free-fall displacement F T² / (2 m) (the feet resist it)."""
    force, t0, dur, end = 60.0, 0.05, 0.1, 0.2
    robot = load_robot("icub", geometry=False)
    runs = {}
    for sign in (+1, -1, 0):
        spec = BalanceSpec(
            amplitude=0.0,
            duration=end,
            push_force=(0.0, sign * force, 0.0),
            push_frame="chest",
            push_start=t0,
            push_duration=dur,
        )
        runs[sign] = run_balance(spec, robot=robot, keep_series=True).series["com"]
    dy_plus = runs[+1][-1, 1] - runs[0][-1, 1]
    dy_minus = runs[-1][-1, 1] - runs[0][-1, 1]
    free = force / robot.mass * (dur**2 / 2 + dur * (end - t0 - dur))
    assert 0 < dy_plus < free
    assert -free < dy_minus < 0
    assert dy_plus == pytest.approx(-dy_minus, rel=0.2)  # the robot is left-right symmetric


def test_noise_is_seeded_and_measured_on_the_true_state():
    base = {"duration": 0.1, "amplitude": 0.0, "seed": 2}
    clean = run_balance(BalanceSpec(**base)).to_json()
    a = run_balance(BalanceSpec(**base, noise_q=2e-3, noise_v=2e-2)).to_json()
    b = run_balance(BalanceSpec(**base, noise_q=2e-3, noise_v=2e-2)).to_json()
    c = run_balance(BalanceSpec(**{**base, "seed": 3}, noise_q=2e-3, noise_v=2e-2)).to_json()
    for key in ("com_rms_m", "com_max_m", "joint_error_max_rad", "momentum_error_max"):
        assert a[key] == pytest.approx(b[key], rel=1e-6)  # see test_runner: round-off
    assert a["joint_error_max_rad"] != c["joint_error_max_rad"]
    assert a["momentum_error_max"] != clean["momentum_error_max"]
