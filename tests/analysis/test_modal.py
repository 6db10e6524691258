"""Modal analysis of lumped flexible beams against Euler–Bernoulli beam theory."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import brentq

import wbc
import wbc.analysis
from wbc.analysis import Modes, modal_analysis, natural_frequencies
from wbc.model.elastic import Beam, cantilever

L, EI, RHO_A = 1.0, 2.0, 0.5  # [m], [N·m²], [kg/m]


def clamped_free_frequencies(
    length: float, ei: float, rho_a: float, tip_mass: float = 0.0, n: int = 3
) -> np.ndarray:
    """Euler–Bernoulli clamped–free beam with a tip point mass M (no rotary inertia) [Hz].

    With w = A(cos βx − cosh βx) + B(sin βx − sinh βx) (clamped end) and, at x = L, zero moment
    w'' = 0 and the shear balance EI w''' = −M ω² w (ω² = EI β⁴/ρA), the determinant of the
    2×2 system in (A, B) reduces to
    1 + cos βL cosh βL + μ βL (cos βL sinh βL − sin βL cosh βL) = 0, μ = M/(ρA L).
    """
    mu = tip_mass / (rho_a * length)

    def equation(x: float) -> float:
        c, s, ch, sh = math.cos(x), math.sin(x), math.cosh(x), math.sinh(x)
        return 1.0 + c * ch + mu * x * (c * sh - s * ch)

    grid = np.linspace(0.05, 4.0 * n + 2.0, 4000)
    values = [equation(x) for x in grid]
    roots = [
        brentq(equation, a, b)
        for a, b, fa, fb in zip(grid[:-1], grid[1:], values[:-1], values[1:], strict=True)
        if fa * fb < 0
    ]
    beta_l = np.array(roots[:n])
    return beta_l**2 / (2.0 * math.pi * length**2) * math.sqrt(ei / rho_a)


def test_analytic_reference_is_the_textbook_one() -> None:
    beta_l = np.sqrt(clamped_free_frequencies(1.0, 1.0, 1.0) * 2.0 * math.pi)
    np.testing.assert_allclose(beta_l, [1.87510, 4.69409, 7.85476], atol=1e-5)


@pytest.mark.parametrize("tip_mass", [0.0, 0.3])
def test_frequencies_converge_at_second_order(tip_mass: float) -> None:
    beam = Beam(L, EI, RHO_A, tip_mass=tip_mass)
    exact = clamped_free_frequencies(L, EI, RHO_A, tip_mass)
    sizes = [4, 8, 16, 32]
    errors = np.array(
        [np.abs(natural_frequencies(cantilever(beam, n), 3) - exact) / exact for n in sizes]
    )
    slopes = [np.polyfit(np.log(sizes), np.log(errors[:, k]), 1)[0] for k in range(3)]
    for slope in slopes:
        assert -2.5 < slope < -1.7, slopes
    assert errors[1, 0] < 0.01  # f1 within 1 % at N = 8
    assert np.all(np.diff(errors, axis=0) < 0)


def test_one_segment_against_hand_computed_pendulum() -> None:
    """N = 1: one joint at L/2 carrying the outer half rod and the tip mass."""
    m_tip, i_tip = 0.2, 1e-3
    beam = Beam(L, EI, RHO_A, tip_mass=m_tip, tip_inertia=i_tip)
    m = RHO_A * L / 2
    inertia = m * (L / 4) ** 2 + m * (L / 2) ** 2 / 12 + m_tip * (L / 2) ** 2 + i_tip
    expected = math.sqrt((EI / L) / inertia) / (2 * math.pi)
    np.testing.assert_allclose(natural_frequencies(cantilever(beam, 1), 1), [expected], rtol=1e-12)


def test_vertical_plane_has_the_same_frequencies_with_gravity_off() -> None:
    beam = Beam(L, EI, RHO_A, tip_mass=0.1)
    horizontal = natural_frequencies(cantilever(beam, 6), 3)
    vertical = cantilever(beam, 6, plane="vertical")
    np.testing.assert_allclose(natural_frequencies(vertical, 3), horizontal, rtol=1e-10)
    import pinocchio as pin

    data = vertical.model.createData()
    pin.forwardKinematics(vertical.model, data, vertical.q0)
    for e in vertical.elastic_joints:  # bending axis = world y, beam along world x
        world_axis = data.oMi[e.joint_id].rotation @ np.array([0.0, 0.0, 1.0])
        np.testing.assert_allclose(np.abs(world_axis), [0.0, 1.0, 0.0], atol=1e-12)


def test_damping_ratio_sets_first_mode_and_rayleigh_scales_higher_ones() -> None:
    zeta = 0.02
    robot = cantilever(Beam(L, EI, RHO_A, tip_mass=0.3, damping_ratio=zeta), 8)
    modes = modal_analysis(robot)
    assert isinstance(modes, Modes)
    assert modes.frequencies.shape == (8,)
    assert modes.damping_ratios[0] == pytest.approx(zeta, rel=1e-9)
    # Stiffness-proportional damping: ζ_i = β ω_i / 2, so ζ_i / ζ_1 = f_i / f_1.
    np.testing.assert_allclose(
        modes.damping_ratios / zeta, modes.frequencies / modes.frequencies[0], rtol=1e-9
    )
    # Mass-normalized shapes: φᵀ M φ = I and φᵀ K φ = diag(ω²).
    import pinocchio as pin

    m = pin.crba(robot.model, robot.model.createData(), robot.q0)
    m = np.triu(m) + np.triu(m, 1).T
    phi = modes.shapes
    np.testing.assert_allclose(phi.T @ m @ phi, np.eye(8), atol=1e-9)
    omega2 = (2 * np.pi * modes.frequencies) ** 2
    np.testing.assert_allclose(phi.T @ np.diag(robot.stiffness) @ phi, np.diag(omega2), atol=1e-6)


def test_rayleigh_beta_gives_d_equal_beta_k() -> None:
    robot = cantilever(Beam(L, EI, RHO_A, rayleigh_beta=0.004), 5)
    np.testing.assert_allclose(robot.damping, 0.004 * robot.stiffness, rtol=1e-15)
    np.testing.assert_allclose(robot.stiffness, 5 * EI / L, rtol=1e-15)


@pytest.mark.parametrize("n", [0, -1, 6, 2.0, True, "3"])
def test_bad_mode_count(n: object) -> None:
    robot = cantilever(Beam(L, EI, RHO_A), 5)
    with pytest.raises(wbc.InvalidParameter, match="n=") as err:
        natural_frequencies(robot, n)  # type: ignore[arg-type]
    assert err.value.name == "n"


def test_robot_without_elastic_joints() -> None:
    rigid = wbc.load_robot("icub", geometry=False)
    with pytest.raises(wbc.WbcError, match="no elastic joints"):
        natural_frequencies(rigid)


def test_bad_linearization_state() -> None:
    robot = cantilever(Beam(L, EI, RHO_A), 3)
    with pytest.raises(wbc.InvalidState):
        modal_analysis(robot, q=np.zeros(2))


def test_public_names() -> None:
    assert wbc.analysis.__all__ == sorted(wbc.analysis.__all__)
    for name in wbc.analysis.__all__:
        assert hasattr(wbc.analysis, name)
