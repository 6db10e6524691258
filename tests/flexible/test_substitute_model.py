"""Substitute model: formula and identification vs modal analysis; flatness inversion exact."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from wbc.analysis import modal_analysis, natural_frequencies
from wbc.exceptions import ConvergenceError, InvalidParameter
from wbc.flexible import (
    RestToRest,
    Sinusoid,
    SubstituteModel,
    fit_damped_sinusoid,
    static_tip_stiffness,
    substitute_model_from_beam,
)
from wbc.model.elastic import Beam

# the shipped arm (wbc.model.elastic.flexible_arm_urdf defaults)
L, W, T, E, RHO, M_TIP, J_HUB, N = 1.0, 0.02, 0.002, 210e9, 7850.0, 0.3, 0.05, 8
EI = E * W * T**3 / 12
RHO_A = RHO * W * T


@pytest.fixture(scope="module")
def formula():
    beam = Beam.rectangular(L, W, T, E, RHO, tip_mass=M_TIP, damping_ratio=0.01)
    return substitute_model_from_beam(beam, J_HUB, gauge_position=L / (2 * N))


def test_formula_model_values(formula):
    assert formula.stiffness == pytest.approx(3 * EI / L)
    assert formula.tip_inertia == pytest.approx((M_TIP + 33 / 140 * RHO_A * L) * L**2)
    # rigid-body inertia about the hub kept exact: hub + rod about its end + tip mass
    assert formula.total_inertia == pytest.approx(J_HUB + RHO_A * L**3 / 3 + M_TIP * L**2)
    assert formula.damping_ratio == pytest.approx(0.01)
    assert formula.gauge_gain == pytest.approx(1 - 1 / 16)


def test_formula_frequency_vs_modal_analysis(arm, formula):
    omega_modal = 2 * math.pi * natural_frequencies(arm, 1)[0]
    assert formula.omega0 == pytest.approx(omega_modal, rel=0.05)


def test_static_stiffness_matches_midpoint_rule_compliance(arm):
    # elastic.py: tip deflection F L³/(3EI) (1 − 1/(4N²)) for the midpoint-lumped beam
    k, shape, length = static_tip_stiffness(arm)
    assert length == pytest.approx(L)
    assert k == pytest.approx(3 * EI / L / (1 - 1 / (4 * N**2)), rel=1e-9)
    # the static shape is monotone (bending under a tip load: largest at the root)
    assert np.all(shape < 0) or np.all(shape > 0)
    assert np.all(np.diff(np.abs(shape)) < 0)


def test_identified_model_vs_modal_analysis(arm, identification):
    modes = modal_analysis(arm, 1)
    omega_modal = 2 * math.pi * modes.frequencies[0]
    model = identification.model
    assert model.omega0 == pytest.approx(omega_modal, rel=0.01)
    assert identification.gauge_fit.omega_n == pytest.approx(omega_modal, rel=0.01)
    assert model.damping_ratio == pytest.approx(modes.damping_ratios[0], rel=0.05)
    assert identification.tip_fit.log_decrement_zeta == pytest.approx(0.01, rel=0.1)
    # J_total from CRBA equals the analytic rigid inertia about the hub
    assert identification.total_inertia == pytest.approx(J_HUB + RHO_A * L**3 / 3 + M_TIP * L**2)
    # gauge at the first joint (s = L/16) reads close to (1 − s/L) of the coupling torque
    assert model.gauge_gain == pytest.approx(15 / 16, rel=0.05)
    # the fit explains the ring-down (residual ≪ amplitude)
    assert identification.tip_fit.residual_rms < 1e-3 * identification.tip_fit.amplitude


def test_fit_recovers_a_synthetic_damped_sinusoid():
    rng = np.random.default_rng(3)
    t = np.arange(0.3, 5.0, 1e-3)
    omega_d, sigma = 7.3, 0.21
    x = 0.02 + np.exp(-sigma * (t - t[0])) * (
        0.5 * np.cos(omega_d * (t - t[0])) - 0.2 * np.sin(omega_d * (t - t[0]))
    )
    fit = fit_damped_sinusoid(t, x)
    assert fit.omega_d == pytest.approx(omega_d, rel=1e-8)
    assert fit.sigma == pytest.approx(sigma, rel=1e-6)
    assert (fit.offset, fit.cos_amplitude, fit.sin_amplitude) == pytest.approx((0.02, 0.5, -0.2))
    np.testing.assert_allclose(fit(t - t[0]), x, atol=1e-9)
    noisy = fit_damped_sinusoid(t, x + 0.01 * rng.standard_normal(len(t)))
    assert noisy.omega_n == pytest.approx(math.hypot(omega_d, sigma), rel=1e-3)
    assert noisy.zeta == pytest.approx(sigma / math.hypot(omega_d, sigma), rel=0.05)


def test_fit_bad_input():
    with pytest.raises(InvalidParameter):
        fit_damped_sinusoid([0, 1, 2], [0, 1, 0])
    with pytest.raises(InvalidParameter):
        fit_damped_sinusoid(np.arange(10.0), np.arange(9.0))
    with pytest.raises(InvalidParameter):
        fit_damped_sinusoid(np.arange(10.0)[::-1], np.sin(np.arange(10.0)))
    with pytest.raises(InvalidParameter):
        fit_damped_sinusoid(np.arange(10.0), np.full(10, np.nan))
    t = np.linspace(0, 3, 300)
    with pytest.raises(ConvergenceError):
        fit_damped_sinusoid(t, np.sin(4 * t) * np.exp(-0.1 * t), max_iterations=1, tolerance=0)


def _simulate_open_loop(model, reference, t_end):
    """Integrate the 2-mass substitute model under the feedforward torque u*(t) alone."""

    def rhs(t, x):
        return model.derivative(x, model.feedforward(reference.evaluate(t)).torque)

    ff0 = model.feedforward(reference.evaluate(0.0))
    x0 = [ff0.hub_angle, ff0.tip_angle, ff0.hub_rate, ff0.tip_rate]
    t_eval = np.linspace(0.0, t_end, 301)
    sol = solve_ivp(rhs, (0.0, t_end), x0, t_eval=t_eval, rtol=1e-11, atol=1e-13, max_step=0.01)
    assert sol.success
    return sol


@pytest.mark.parametrize("damping_ratio", [0.0, 0.05])
@pytest.mark.parametrize(
    "reference", [RestToRest(0.0, 0.5, 1.0), Sinusoid(0.2, 0.5, ramp=1.0)], ids=["move", "sine"]
)
def test_flatness_feedforward_is_exact_on_the_substitute_model(formula, damping_ratio, reference):
    model = formula.with_damping_ratio(damping_ratio)
    sol = _simulate_open_loop(model, reference, 3.0)
    flat = np.array([reference.evaluate(t) for t in sol.t])
    tip_ref = flat[:, 0] + model.damping / model.stiffness * flat[:, 1]  # z + (D/K) ż
    hub_ref = [model.feedforward(f).hub_angle for f in flat]
    np.testing.assert_allclose(sol.y[1], tip_ref, atol=1e-7)
    np.testing.assert_allclose(sol.y[0], hub_ref, atol=1e-7)
    if damping_ratio == 0.0:  # the flat output is then the tip angle itself
        np.testing.assert_allclose(sol.y[1], flat[:, 0], atol=1e-7)


def test_rigid_feedforward_leaves_the_substitute_model_ringing(formula):
    """Control: the rigid torque J_total ÿ on the same model does not track (test can fail)."""
    model = formula.with_damping_ratio(0.0)
    ref = RestToRest(0.0, 0.5, 1.0)

    def rhs(t, x):
        return model.derivative(x, model.total_inertia * ref.evaluate(t)[2])

    sol = solve_ivp(rhs, (0, 3), [0, 0, 0, 0], t_eval=np.linspace(2, 3, 101), rtol=1e-10)
    assert np.max(np.abs(sol.y[1] - 0.5)) > 0.05


def test_flatness_steady_state_sine_matches_transfer_function(formula):
    """θ_t/θ_m = (K + Ds)/(J_t s² + Ds + K): feed θ_m* for a pure sine and compare phasors."""
    model = formula.with_damping_ratio(0.05)
    ref = Sinusoid(0.2, 0.4)
    w = 2 * math.pi * 0.4
    s = 1j * w
    k, d, j = model.stiffness, model.damping, model.tip_inertia
    # phasors of z, θ_m* from the feedforward at two quadrature instants
    hub = complex(model.feedforward(ref.evaluate(0.0)).hub_angle,
                  -model.feedforward(ref.evaluate(0.25 / 0.4)).hub_angle)  # fmt: skip
    tip = complex(model.feedforward(ref.evaluate(0.0)).tip_angle,
                  -model.feedforward(ref.evaluate(0.25 / 0.4)).tip_angle)  # fmt: skip
    assert tip / hub == pytest.approx((k + d * s) / (j * s**2 + d * s + k), rel=1e-9)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"hub_inertia": -1.0, "tip_inertia": 1.0, "stiffness": 1.0},
        {"hub_inertia": 1.0, "tip_inertia": 0.0, "stiffness": 1.0},
        {"hub_inertia": 1.0, "tip_inertia": 1.0, "stiffness": -2.0},
        {"hub_inertia": 1.0, "tip_inertia": 1.0, "stiffness": 1.0, "damping": -0.1},
        {"hub_inertia": 1.0, "tip_inertia": 1.0, "stiffness": 1.0, "gauge_gain": 0.0},
    ],
)
def test_bad_substitute_model_raises(kwargs):
    with pytest.raises(InvalidParameter):
        SubstituteModel(**kwargs)


def test_bad_formula_and_identification_input(arm, formula):
    beam = Beam.rectangular(L, W, T, E, RHO, tip_mass=M_TIP)
    with pytest.raises(InvalidParameter):
        substitute_model_from_beam(beam, -0.1)
    with pytest.raises(InvalidParameter):
        substitute_model_from_beam(beam, 0.05, gauge_position=L)
    with pytest.raises(InvalidParameter):
        formula.feedforward([0.0, 1.0])
    from wbc.flexible import identify_substitute_model

    with pytest.raises(InvalidParameter):
        identify_substitute_model(arm, duration=0.0)
    with pytest.raises(InvalidParameter):
        identify_substitute_model(arm, duration=1.0, settle=2.0)
    with pytest.raises(InvalidParameter):
        identify_substitute_model(arm, deflection=-0.01)
