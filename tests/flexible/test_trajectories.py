"""C⁴ references: boundary conditions and derivatives against finite differences."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import InvalidParameter
from wbc.flexible import RestToRest, Sinusoid, require_smooth, sample, smoothstep_coefficients


def _fd_check(ref, times, h=1e-5, rtol=1e-5):
    """Each derivative k+1 is the central difference of derivative k."""
    for t in times:
        plus, minus = ref.evaluate(t + h), ref.evaluate(t - h)
        here = ref.evaluate(t)
        fd = (plus[:-1] - minus[:-1]) / (2 * h)
        scale = np.maximum(np.abs(here[1:]), 1.0)
        np.testing.assert_allclose(fd / scale, here[1:] / scale, atol=rtol)


def test_degree_nine_polynomial_is_the_textbook_one():
    # 126x⁵ − 420x⁶ + 540x⁷ − 315x⁸ + 70x⁹ (rest-to-rest with 4 vanishing derivatives)
    expected = [0, 0, 0, 0, 0, 126, -420, 540, -315, 70]
    np.testing.assert_array_equal(smoothstep_coefficients(4), expected)
    np.testing.assert_array_equal(smoothstep_coefficients(2), [0, 0, 0, 10, -15, 6])


@pytest.mark.parametrize("order", [1, 2, 3, 4, 6])
def test_smoothstep_boundary_conditions_by_polynomial_algebra(order):
    poly = np.polynomial.Polynomial(smoothstep_coefficients(order))
    assert poly(0.0) == pytest.approx(0.0, abs=1e-12)
    assert poly(1.0) == pytest.approx(1.0, abs=1e-12)
    d = poly
    for _ in range(order):
        d = d.deriv()
        assert d(0.0) == pytest.approx(0.0, abs=1e-9)
        assert d(1.0) == pytest.approx(0.0, abs=1e-9)
    # symmetry S(x) + S(1 − x) = 1
    x = np.linspace(0, 1, 11)
    np.testing.assert_allclose(poly(x) + poly(1 - x), 1.0, atol=1e-12)


def test_rest_to_rest_ends_at_rest_and_is_c4():
    ref = RestToRest(0.2, 0.7, 1.3, t0=0.4)
    start, end = ref.evaluate(ref.t0), ref.evaluate(ref.t_end)
    np.testing.assert_allclose(start, [0.2, 0, 0, 0, 0], atol=1e-9)
    np.testing.assert_allclose(end, [0.7, 0, 0, 0, 0], atol=1e-9)
    # continuity of every returned derivative across the ends (C⁴)
    for t in (ref.t0, ref.t_end):
        np.testing.assert_allclose(ref.evaluate(t - 1e-9), ref.evaluate(t + 1e-9), atol=1e-5)
    # derivatives agree with finite differences inside the move
    _fd_check(ref, np.linspace(0.45, 1.65, 13))
    # the mean velocity is (goal − start)/T: ∫ẏ dt by the trapezoidal rule
    t = np.linspace(0.4, 1.7, 4001)
    y = sample(ref, t)
    assert np.trapezoid(y[:, 1], t) == pytest.approx(0.5, rel=1e-6)


def test_low_order_move_has_a_jump_in_the_first_omitted_derivative():
    ref = RestToRest(0.0, 1.0, 1.0, order=2)  # quintic: jerk jumps at the ends
    jump = ref.evaluate(1e-9)[3] - ref.evaluate(-1e-9)[3]
    assert abs(jump) == pytest.approx(60.0, rel=1e-6)  # S''' (0) = 6·10


def test_sinusoid_derivatives_and_fade_in():
    plain = Sinusoid(0.3, 0.7, offset=0.1)
    t = 0.37
    w = 2 * math.pi * 0.7
    np.testing.assert_allclose(
        plain.evaluate(t)[[0, 2, 4]],
        [0.1 + 0.3 * math.sin(w * t), -0.3 * w**2 * math.sin(w * t), 0.3 * w**4 * math.sin(w * t)],
        rtol=1e-12,
    )
    _fd_check(plain, np.linspace(0.0, 2.0, 9))
    ramped = Sinusoid(0.3, 0.7, ramp=1.2)
    np.testing.assert_allclose(ramped.evaluate(-0.1), 0.0, atol=1e-15)
    np.testing.assert_allclose(ramped.evaluate(1e-9), 0.0, atol=1e-6)
    _fd_check(ramped, np.linspace(0.05, 1.9, 12))
    np.testing.assert_allclose(ramped.evaluate(2.5), plain.evaluate(2.5) - [0.1, 0, 0, 0, 0])


@pytest.mark.parametrize(
    "make",
    [
        lambda: RestToRest(0, 1, 0.0),
        lambda: RestToRest(0, 1, -1.0),
        lambda: RestToRest(0, 1, float("nan")),
        lambda: RestToRest(0, 1, 1.0, order=0),
        lambda: RestToRest(0, 1, 1.0, order=2.5),
        lambda: RestToRest(0, float("inf"), 1.0),
        lambda: Sinusoid(1.0, 0.0),
        lambda: Sinusoid(1.0, 1.0, ramp=-1.0),
        lambda: smoothstep_coefficients(True),
    ],
)
def test_bad_reference_parameters_raise(make):
    with pytest.raises(InvalidParameter):
        make()


def test_require_smooth_rejects_low_order_and_non_references():
    with pytest.raises(InvalidParameter, match="order"):
        require_smooth(RestToRest(0, 1, 1.0, order=3))
    with pytest.raises(InvalidParameter):
        require_smooth(object())
    ref = RestToRest(0, 1, 1.0)
    assert require_smooth(ref) is ref
