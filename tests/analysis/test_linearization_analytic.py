"""The two linearizations of the balancing closed loop agree: finite differences of the
nonlinear closed-loop dynamics and the analytic matrices built from the law's structure."""

import numpy as np
import pytest

import wbc
from wbc.analysis.linearization import linearize, linearize_analytic
from wbc.controllers import momentum_balance

FD_STEP = 1e-4
"""Finite-difference step [rad, rad/s], not linearize's default 1e-6. The central difference's
error is round-off, ∝ u ‖ẋ‖ / step (the rates cancel large gravity and inertia terms): max |ΔA|
/ max |A| = 1.7e-5 at 1e-6 and 6.5e-8 at 1e-4 (truncation, ∝ step², appears only at 1e-3).
A simple eigenvalue moves by about κ ‖ΔA‖ (≤ 1e-4 of |λ| here), but the "uniform" preset is
critically damped (K_d = 2 √K_p: a double root −√K_p per postural mode, a 2×2 Jordan block)
and there the rightmost eigenvalue moves roughly as the square root of ‖ΔA‖: at 1e-6 it was off by
0.037 1/s on two feet, 82 % of the 2 % tolerance, leaving the last bits of the round-off (other
BLAS kernels, CPUs, libm) to decide; at 1e-4 by 0.0047 1/s (10 % of it; one foot 3 %, the
other ten cases ≤ 0.1 %)."""


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


@pytest.mark.parametrize("law", ["classical", "lemma2", "default"])
@pytest.mark.parametrize("contacts", [("l_sole",), ("l_sole", "r_sole")], ids=["one", "two"])
@pytest.mark.parametrize("gains", ["nava2016", "uniform"])
def test_analytic_and_finite_difference_linearizations_agree(icub, law, contacts, gains):
    controller = momentum_balance(icub, contacts, law=law, gains=gains)
    fd = linearize(controller, eps=FD_STEP)
    an = linearize_analytic(controller)
    assert an.A.shape == fd.A.shape
    scale = np.abs(fd.A).max()
    # measured ≤ 8.5e-8 at FD_STEP (the step's truncation reaches 1.7e-6 at 1e-3)
    assert np.abs(fd.A - an.A).max() < 1e-4 * scale
    # 2 % catches a 4 % gain error (the postural eigenvalues go as √K_p); see FD_STEP for why
    # the critically damped preset needs the larger step
    assert an.max_real == pytest.approx(fd.max_real, rel=2e-2, abs=1e-3)


def test_classical_zero_eigenvalues_are_exact_in_the_analytic_model(icub):
    """With K_i^ω = 0 nothing restores the three angular integrals: exactly zero."""
    an = linearize_analytic(momentum_balance(icub, ("l_sole",), law="classical"))
    # eig's backward error is u ‖A‖ ≈ 2e-12 (‖A‖ ≈ 1e4): measured 2.2e-13, every BLAS kernel
    assert np.sort(np.abs(an.eigenvalues))[:3].max() < 1e-9


def test_analytic_linearization_rejects_elastic_robots():
    robot = wbc.load_robot(
        "icub", geometry=False, elastic=[wbc.elastic.SeriesElastic("l_ankle_pitch", 5000.0)]
    )
    with pytest.raises(wbc.ConfigError, match="elastic"):
        linearize_analytic(momentum_balance(robot, ("l_sole", "r_sole")))
