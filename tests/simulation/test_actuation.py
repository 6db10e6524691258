"""The actuator model against analytic solutions: first-order lag, gain error, stick–slip."""

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidParameter
from wbc.simulation import Simulator
from wbc.simulation.actuation import Actuator, ActuatorModel, joint_friction

DT = 1e-3
MASS, LENGTH = 2.0, 0.5
INERTIA = MASS * LENGTH**2 + 1e-6 * MASS  # point mass at LENGTH, plus the link's tiny i_yy


@pytest.fixture
def joint(make_chain):
    """One revolute joint with a bob, no gravity: an isolated inertia I about its axis."""
    robot = make_chain([MASS], [LENGTH], effort=1e6)

    def simulator(**actuator):
        return Simulator(
            robot,
            dt=DT,
            contact_model="none",
            gravity=np.zeros(3),
            actuator=ActuatorModel(**actuator),
            backend="python",
        )

    return simulator


def test_lag_step_response_is_the_analytic_first_order_solution():
    """τ(t) = u (1 − e^{−t/T}) at the period ends; the mean over each period is the
    exact integral of it over the period divided by dt (both to round-off)."""
    tau_c = 0.02
    act = Actuator(ActuatorModel(time_constant=tau_c), na=1, dt=DT)
    for k in range(200):
        mean = act.motor_torque([3.0])[0]
        t0, t1 = k * DT, (k + 1) * DT
        assert act.torque[0] == pytest.approx(3.0 * (1 - math.exp(-t1 / tau_c)), abs=1e-13)
        integral = 3.0 * (DT - tau_c * (math.exp(-t0 / tau_c) - math.exp(-t1 / tau_c)))
        assert mean == pytest.approx(integral / DT, abs=1e-12)


def test_a_lagging_torque_drives_the_joint_as_the_analytic_impulse(joint):
    """Free joint, torque u (1 − e^{−t/T}): ν(t) = (u/I) (t − T (1 − e^{−t/T})). The engine
    holds each period's mean torque, whose impulse is exact, and a free joint's velocity
    integrates the impulse exactly: equal to round-off."""
    tau_c, u = 0.01, 0.4
    sim = joint(time_constant=tau_c)
    for k in range(1, 101):
        sim.actuate([u])
        t = k * DT
        expected = u / INERTIA * (t - tau_c * (1 - math.exp(-t / tau_c)))
        assert sim.v[0] == pytest.approx(expected, rel=1e-9, abs=1e-15)
    assert sim.applied_torque[0] < u  # the lag is visible: after 10 T it is within e^{-10}
    assert sim.applied_torque[0] == pytest.approx(u, rel=1e-4)


def test_gain_factors_are_seeded_within_their_spread_or_given():
    model = ActuatorModel(gain_spread=0.1, seed=4)
    g = model.gain_factors(500)
    assert np.all((g >= 0.9) & (g <= 1.1))
    assert g.min() < 0.91 and g.max() > 1.09  # 500 uniform draws cover the interval
    np.testing.assert_array_equal(g, ActuatorModel(gain_spread=0.1, seed=4).gain_factors(500))
    assert not np.array_equal(g, ActuatorModel(gain_spread=0.1, seed=5).gain_factors(500))
    act = Actuator(ActuatorModel(gains=(0.8, 1.25)), na=2, dt=DT)
    np.testing.assert_array_equal(act.motor_torque([10.0, 10.0]), [8.0, 12.5])


def test_torque_below_the_coulomb_level_sticks(joint):
    """Constant torque 0.6 c from rest: static friction holds the joint, exactly."""
    c = 0.5
    sim = joint(coulomb=c)
    q0 = sim.q
    for _ in range(500):
        sim.actuate([0.6 * c])
        assert sim.v[0] == 0.0
        assert sim.actuation.friction[0] == pytest.approx(-0.6 * c, abs=1e-15)
    np.testing.assert_array_equal(sim.q, q0)


def test_torque_above_the_coulomb_level_slides_at_the_analytic_acceleration(joint):
    """Constant torque 2 c: ν(t) = (u − c) t / I (exact for semi-implicit Euler at constant
    acceleration), q(t_n) = q₀ + a h² n(n+1)/2 (its discrete position), friction −c."""
    c, u = 0.5, 1.0
    sim = joint(coulomb=c)
    a = (u - c) / INERTIA
    q0 = sim.q[0]
    for n in range(1, 301):
        sim.actuate([u])
        assert sim.v[0] == pytest.approx(a * n * DT, rel=1e-12)
        assert sim.actuation.friction[0] == pytest.approx(-c, abs=1e-15)
    assert sim.q[0] - q0 == pytest.approx(a * DT**2 * 300 * 301 / 2, rel=1e-12)


def test_friction_stops_a_moving_joint_and_never_reverses_it(joint):
    """Spinning at ν₀ with no torque: Coulomb friction decelerates at c/I, the joint stops
    at t* = I ν₀ / c (within one step) and stays at rest; ν never changes sign."""
    c, v0 = 0.5, 1.0
    sim = joint(coulomb=c)
    sim.set_state(sim.q, [v0])
    t_stop = INERTIA * v0 / c
    for k in range(1, round(2 * t_stop / DT)):
        sim.actuate([0.0])
        v = sim.v[0]
        assert v >= -1e-15  # the stopping step cancels p − h w (p / h w): round-off only
        t = k * DT
        if t < t_stop - DT:
            assert v == pytest.approx(v0 - c / INERTIA * t, rel=1e-9)
        elif t > t_stop + DT:
            assert abs(v) <= 1e-15


def test_viscous_friction_reaches_the_analytic_terminal_velocity(joint):
    """u > c with viscous b: ν → (u − c)/b; implicit viscous friction has exactly this fixed
    point, and follows (u − c)/b (1 − e^{−b t/I}) to O(h b/I) (≈ 1 % here)."""
    c, b, u = 0.2, 5.0, 1.0
    sim = joint(coulomb=c, viscous=b)
    terminal = (u - c) / b
    rate = b / INERTIA
    for k in range(1, 3001):
        sim.actuate([u])
        if k == 500:
            t = k * DT
            assert sim.v[0] == pytest.approx(terminal * (1 - math.exp(-rate * t)), rel=0.01)
    assert sim.v[0] == pytest.approx(terminal, rel=1e-9)


def test_joint_friction_formula_cases():
    w, h = np.array([2.0, 2.0, 2.0, 2.0]), 0.01
    p = np.array([0.0, 0.01, -0.5, 0.5])  # rest, sticks (|p| ≤ h w c = 0.02), slips ±
    tau = joint_friction(p, w, h, coulomb=1.0, viscous=0.0)
    np.testing.assert_allclose(tau, [0.0, -0.5, 1.0, -1.0])
    v_next = p + h * w * tau
    assert np.all(v_next * p >= 0)  # never reversed


def test_the_ideal_model_changes_nothing(joint, make_chain):
    robot = make_chain([MASS], [LENGTH], effort=1e6)
    plain = Simulator(robot, dt=DT, contact_model="none", backend="python")
    ideal = Simulator(
        robot, dt=DT, contact_model="none", backend="python", actuator=ActuatorModel()
    )
    assert ideal.actuation is None
    for _ in range(50):
        plain.actuate([0.3])
        ideal.actuate([0.3])
    np.testing.assert_array_equal(plain.q, ideal.q)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"time_constant": -0.01},
        {"coulomb": float("nan")},
        {"viscous": -1.0},
        {"gain_spread": 1.0},
        {"gains": (1.0, 0.0)},
    ],
)
def test_bad_actuator_models_raise(kwargs):
    with pytest.raises(InvalidParameter):
        ActuatorModel(**kwargs)
