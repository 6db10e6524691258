"""Integrator and elastic joints against closed-form and eigen-analysis references."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
import scipy.linalg
from conftest import energy

from wbc.simulation import Simulator


def test_free_fall_matches_discrete_and_continuous_solutions(icub):
    """Semi-implicit Euler: z_n = z_0 − g h² n(n+1)/2 exactly; −g t²/2 up to g h t / 2."""
    dt, n = 1e-3, 400
    sim = Simulator(icub, dt=dt, contact_model="none")
    model, data = icub.model, icub.model.createData()
    g = float(-icub.gravity[2])
    z0 = pin.centerOfMass(model, data, sim.q)[2]
    zero = sim.actuate()
    heights = []
    for _ in range(n):
        sim.actuate(zero)
        heights.append(pin.centerOfMass(model, data, sim.q)[2])
    steps = np.arange(1, n + 1)
    discrete = z0 - g * dt**2 * steps * (steps + 1) / 2
    np.testing.assert_allclose(heights, discrete, atol=1e-10, rtol=0)
    t = steps * dt
    continuous = z0 - g * t**2 / 2
    assert np.all(np.abs(np.array(heights) - continuous) <= g * dt * t / 2 + 1e-10)
    assert sim.time == pytest.approx(n * dt)


def test_substeps_split_the_period(icub):
    """dt = 2 ms with 2 substeps equals two 1 ms steps (zero-order hold on the input)."""
    a = Simulator(icub, dt=2e-3, substeps=2, contact_model="none")
    b = Simulator(icub, dt=1e-3, contact_model="none")
    u = np.full(icub.na, 0.5)
    for _ in range(5):
        a.actuate(u)
        b.actuate(u)
        b.actuate(u)
    np.testing.assert_allclose(a.q, b.q, atol=1e-14)
    np.testing.assert_allclose(a.v, b.v, atol=1e-13)
    assert a.time == pytest.approx(b.time)


def test_spring_pendulum_energy_is_bounded_without_drift(make_chain):
    """Undamped elastic pendulum under gravity, 10 s at 1 kHz.

    With the spring's h²k added to the inertia and its force at the current state, the scheme
    is symplectic Euler on a 1-DoF system of constant inertia: it conserves a modified energy,
    so the true energy oscillates with relative amplitude ≈ hω/2 and does not drift. Asserted:
    max |E − E₀| ≤ hω E_osc (E_osc the oscillation energy), and the error envelope over the
    last second is no larger (within 5 %) than over the first second.
    """
    m, ell, k = 1.0, 0.5, 20.0
    robot = make_chain([m], [ell], [k])
    inertia = m * ell**2 + 1e-6 * m
    omega = np.sqrt((k + m * 9.81 * ell) / inertia)
    dt = 1e-3
    sim = Simulator(robot, dt=dt, contact_model="none", q0=[0.3])
    e0 = energy(robot, sim.q, sim.v)
    u = sim.actuate()
    energies = np.empty(10_000)
    for i in range(len(energies)):
        sim.actuate(u)
        energies[i] = energy(robot, sim.q, sim.v)
    scale = abs(e0 - energy(robot, np.zeros(1), np.zeros(1)))  # oscillation energy
    assert np.max(np.abs(energies - e0)) / scale <= dt * omega
    # no secular drift: the error envelope of the last second is that of the first second
    first = np.max(np.abs(energies[:1000] - e0))
    last = np.max(np.abs(energies[-1000:] - e0))
    assert last <= 1.05 * first


def test_damped_decay_matches_damping_ratio(make_chain):
    """Logarithmic decrement of a damped elastic joint (no gravity) vs ζ = d / (2√(kI))."""
    m, ell, k, zeta = 0.5, 0.2, 50.0, 0.05
    inertia = m * ell**2 + 1e-6 * m
    d = 2 * zeta * np.sqrt(k * inertia)
    robot = make_chain([m], [ell], [k], damping=d)
    sim = Simulator(robot, dt=1e-3, contact_model="none", q0=[0.1], gravity=[0, 0, 0])
    u = sim.actuate()
    qs = np.empty(3000)
    for i in range(len(qs)):
        sim.actuate(u)
        qs[i] = sim.q[0]
    peaks = [qs[i] for i in range(1, len(qs) - 1) if qs[i - 1] < qs[i] >= qs[i + 1]]
    assert len(peaks) >= 5
    delta = np.log(peaks[0] / peaks[4]) / 4
    zeta_sim = delta / np.sqrt(4 * np.pi**2 + delta**2)
    assert zeta_sim == pytest.approx(zeta, rel=0.02)


def _frequency(signal: np.ndarray, dt: float) -> float:
    """Frequency [Hz] from the mean period between upward zero crossings (interpolated)."""
    s = signal - signal.mean()
    idx = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    times = (idx + s[idx] / (s[idx] - s[idx + 1])) * dt
    return float(1.0 / np.mean(np.diff(times)))


def test_two_dof_free_oscillation_matches_eigen_analysis(make_chain):
    """Released along its first mode, a 2-DoF elastic chain oscillates at ω₁ of K x = ω² M x."""
    robot = make_chain([0.4, 0.3], [0.3, 0.25], [40.0, 15.0])
    model, data = robot.model, robot.model.createData()
    mass = pin.crba(model, data, np.zeros(2))
    mass = np.triu(mass) + np.triu(mass, 1).T
    omegas2, modes = scipy.linalg.eigh(np.diag(robot.stiffness), mass)
    expected = np.sqrt(omegas2) / (2 * np.pi)
    dt = 1e-3
    sim = Simulator(robot, dt=dt, contact_model="none", q0=1e-3 * modes[:, 0], gravity=[0, 0, 0])
    u = sim.actuate()
    qs = np.empty((4000, 2))
    for i in range(len(qs)):
        sim.actuate(u)
        qs[i] = sim.q
    assert _frequency(qs[:, 0], dt) == pytest.approx(expected[0], rel=2e-3)
    # and the second mode for good measure
    sim = Simulator(robot, dt=dt, contact_model="none", q0=1e-3 * modes[:, 1], gravity=[0, 0, 0])
    for i in range(len(qs)):
        sim.actuate(u)
        qs[i] = sim.q
    assert _frequency(qs[:, 0], dt) == pytest.approx(expected[1], rel=5e-3)


def test_stiff_elastic_joint_is_stable_at_one_millisecond(make_chain):
    """k = 1e5 N·m/rad on 0.1 kg at 0.1 m (ω ≈ 1e4 rad/s, hω ≈ 10) stays bounded for 3 s.

    Explicit symplectic Euler is stable only for hω < 2 and would blow up within a few steps.
    With the implicit inertia the discrete frequency is ω/√(1 + h²ω²) < 1/h and a modified
    energy is conserved: at hω ≈ 10 it differs from the true one by tens of %, so the test
    asserts stability, not accuracy: amplitude within 1.2 q₀, energy within 1.5 E₀, and the
    envelope of the last 0.3 s no larger (within 1e-4, sampling) than that of the first.
    """
    robot = make_chain([0.1], [0.1], [1e5])
    sim = Simulator(robot, dt=1e-3, contact_model="none", q0=[0.01])
    e0 = energy(robot, sim.q, sim.v)
    u = sim.actuate()
    qs, energies = np.empty(3000), np.empty(3000)
    for i in range(len(qs)):
        sim.actuate(u)
        qs[i] = abs(sim.q[0])
        energies[i] = energy(robot, sim.q, sim.v)
    assert qs.max() <= 1.2 * 0.01
    assert energies.max() <= 1.5 * e0
    assert qs[-300:].max() <= qs[:300].max() * (1 + 1e-4)
    assert energies[-300:].max() <= energies[:300].max() * (1 + 1e-4)
