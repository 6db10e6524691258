"""The two linearizations of the balancing closed loop agree: finite differences of the
nonlinear closed-loop dynamics and the analytic matrices built from the law's structure."""

import numpy as np
import pytest

import wbc
from wbc.analysis.linearization import linearize, linearize_analytic
from wbc.controllers import momentum_balance


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


@pytest.mark.parametrize("law", ["classical", "lemma2", "default"])
@pytest.mark.parametrize("contacts", [("l_sole",), ("l_sole", "r_sole")], ids=["one", "two"])
@pytest.mark.parametrize("gains", ["nava2016", "uniform"])
def test_analytic_and_finite_difference_linearizations_agree(icub, law, contacts, gains):
    controller = momentum_balance(icub, contacts, law=law, gains=gains)
    fd = linearize(controller)
    an = linearize_analytic(controller)
    assert an.A.shape == fd.A.shape
    scale = np.abs(fd.A).max()
    assert np.abs(fd.A - an.A).max() < 1e-4 * scale
    assert an.max_real == pytest.approx(fd.max_real, rel=2e-2, abs=1e-3)


def test_classical_zero_eigenvalues_are_exact_in_the_analytic_model(icub):
    """With K_i^ω = 0 nothing restores the three angular integrals: exactly zero."""
    an = linearize_analytic(momentum_balance(icub, ("l_sole",), law="classical"))
    assert np.sort(np.abs(an.eigenvalues))[:3].max() < 1e-9


def test_analytic_linearization_rejects_elastic_robots():
    robot = wbc.load_robot(
        "icub", geometry=False, elastic=[wbc.elastic.SeriesElastic("l_ankle_pitch", 5000.0)]
    )
    with pytest.raises(wbc.ConfigError, match="elastic"):
        linearize_analytic(momentum_balance(robot, ("l_sole", "r_sole")))
