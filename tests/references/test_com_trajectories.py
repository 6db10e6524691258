"""CoM references against finite differences, closed forms and their input checks."""

import math

import numpy as np
import pytest

from wbc.exceptions import ChoiceError, InvalidParameter, WbcError
from wbc.references import Constant, MinimumJerk, Sinusoid, Steps

ORIGIN = np.array([0.01, -0.02, 0.53])
H = 1e-5  # central-difference step [s]


def central_difference(fun, t, h=H):
    return (fun(t + h) - fun(t - h)) / (2 * h)


def check_derivatives(ref, times, rtol=1e-6):
    """ẋ and ẍ from sample() against central differences of x and ẋ."""
    for t in times:
        _, dx, ddx = ref.sample(t, ORIGIN)
        fd_dx = central_difference(lambda s: ref.sample(s, ORIGIN)[0], t)
        fd_ddx = central_difference(lambda s: ref.sample(s, ORIGIN)[1], t)
        scale_v = max(1.0, float(np.abs(dx).max()))
        scale_a = max(1.0, float(np.abs(ddx).max()))
        np.testing.assert_allclose(dx, fd_dx, atol=rtol * scale_v, err_msg=f"ẋ at t={t}")
        np.testing.assert_allclose(ddx, fd_ddx, atol=10 * rtol * scale_a, err_msg=f"ẍ at t={t}")


# ---------------------------------------------------------------- Sinusoid
@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("ramp", [0.0, 0.5, 1.0, 2.0])
def test_sinusoid_derivatives_match_finite_differences(axis, ramp):
    ref = Sinusoid(amplitude=0.05, frequency=0.7, axis=axis, ramp_periods=ramp)
    period = 1 / 0.7
    # Inside the ramp, across it and after it (avoid straddling the ramp end by < H).
    times = [0.013, 0.2 * period, 0.61 * period, 1.37 * period, 2.9 * period, 3.3 * period]
    check_derivatives(ref, times)


@pytest.mark.parametrize("ramp", [0.5, 1.0, 3.0])
def test_sinusoid_starts_at_rest_at_the_origin(ramp):
    ref = Sinusoid(amplitude=0.04, frequency=0.3, axis="y", ramp_periods=ramp)
    x, dx, ddx = ref.sample(0.0, ORIGIN)
    np.testing.assert_array_equal(x, ORIGIN)
    np.testing.assert_array_equal(dx, np.zeros(3))
    np.testing.assert_array_equal(ddx, np.zeros(3))
    # Before t = 0 it rests as well (no jump when a simulation starts a little early).
    x, dx, ddx = ref.sample(-0.5, ORIGIN)
    np.testing.assert_array_equal(x, ORIGIN)
    np.testing.assert_array_equal(dx, np.zeros(3))


@pytest.mark.parametrize("ramp", [0.0, 1.0, 1.5])
def test_sinusoid_equals_plain_sine_after_the_ramp(ramp):
    a, f = 0.03, 0.45
    ref = Sinusoid(amplitude=a, frequency=f, axis="x", ramp_periods=ramp)
    w = 2 * math.pi * f
    for t in np.linspace(ramp / f, ramp / f + 3 / f, 17):
        x, dx, ddx = ref.sample(t, ORIGIN)
        np.testing.assert_allclose(x, ORIGIN + np.array([a * math.sin(w * t), 0, 0]), atol=1e-15)
        np.testing.assert_allclose(dx, [a * w * math.cos(w * t), 0, 0], atol=1e-15)
        np.testing.assert_allclose(ddx, [-a * w * w * math.sin(w * t), 0, 0], atol=1e-14)


def test_sinusoid_without_ramp_starts_with_the_sine_velocity():
    a, f = 0.03, 0.3
    _, dx, _ = Sinusoid(amplitude=a, frequency=f, ramp_periods=0.0).sample(0.0, ORIGIN)
    np.testing.assert_allclose(dx, [0, 2 * math.pi * f * a, 0])


def test_sinusoid_ramp_end_is_twice_continuously_differentiable():
    ref = Sinusoid(amplitude=0.03, frequency=0.3, ramp_periods=1.0)
    t_end, d = 1 / 0.3, 1e-7
    before, after = ref.sample(t_end - d, ORIGIN), ref.sample(t_end + d, ORIGIN)
    for k, tol in enumerate((1e-8, 1e-8, 1e-7)):
        np.testing.assert_allclose(before[k], after[k], atol=tol)


def test_sinusoid_amplitude_stays_within_the_requested_amplitude():
    """The smooth-step ramp r(t) ∈ [0, 1] never overshoots a."""
    ref = Sinusoid(amplitude=0.02, frequency=1.3, axis="z", ramp_periods=2.0)
    xs = np.array([ref.sample(t, ORIGIN)[0][2] - ORIGIN[2] for t in np.linspace(0, 4, 801)])
    assert np.abs(xs).max() <= 0.02 + 1e-15
    assert np.abs(xs).max() > 0.0199


# ---------------------------------------------------------------- MinimumJerk / Steps
def test_minimum_jerk_derivatives_and_boundary_values():
    d = (0.02, -0.05, 0.01)
    ref = MinimumJerk(displacement=d, start=0.3, duration=0.8)
    check_derivatives(ref, [0.1, 0.31, 0.5, 0.7, 1.05, 1.3])
    x0, dx0, ddx0 = ref.sample(0.3, ORIGIN)
    x1, dx1, ddx1 = ref.sample(1.1, ORIGIN)
    np.testing.assert_allclose(x0, ORIGIN, atol=1e-16)
    np.testing.assert_allclose(x1, ORIGIN + d, atol=1e-16)
    for arr in (dx0, ddx0, dx1, ddx1):
        np.testing.assert_allclose(arr, 0.0, atol=1e-15)
    # Closed form of the minimum-jerk profile: peak velocity 15/8 · d / T at mid-time.
    _, dx_mid, ddx_mid = ref.sample(0.7, ORIGIN)
    np.testing.assert_allclose(dx_mid, 1.875 * np.array(d) / 0.8, rtol=1e-12)
    np.testing.assert_allclose(ddx_mid, 0.0, atol=1e-14)


def test_minimum_jerk_velocity_integrates_to_the_displacement():
    d = np.array([0.0, 0.04, -0.01])
    ref = MinimumJerk(displacement=tuple(d), start=0.0, duration=0.6)
    ts = np.linspace(-0.1, 0.8, 9001)
    vel = np.array([ref.sample(t, ORIGIN)[1] for t in ts])
    integral = np.sum((vel[1:] + vel[:-1]) / 2 * np.diff(ts)[:, None], axis=0)
    np.testing.assert_allclose(integral, d, atol=1e-8)


def test_steps_are_the_sum_of_minimum_jerk_steps():
    disp = ((0.0, 0.02, 0.0), (0.01, -0.02, 0.0), (0.0, 0.0, -0.03))
    ref = Steps(displacements=disp, times=(0.0, 0.3, 1.5), duration=0.5)  # first two overlap
    check_derivatives(ref, [0.1, 0.25, 0.4, 0.79, 1.2, 1.7, 2.5])
    x_end, dx_end, _ = ref.sample(3.0, ORIGIN)
    np.testing.assert_allclose(x_end, ORIGIN + np.sum(disp, axis=0), atol=1e-15)
    np.testing.assert_allclose(dx_end, 0.0, atol=1e-15)
    # Between the second and the third step, the CoM rests at the partial sum.
    x_mid, dx_mid, _ = ref.sample(1.0, ORIGIN)
    np.testing.assert_allclose(x_mid, ORIGIN + np.sum(disp[:2], axis=0), atol=1e-15)
    np.testing.assert_allclose(dx_mid, 0.0, atol=1e-15)


def test_constant_is_the_origin():
    x, dx, ddx = Constant().sample(2.0, ORIGIN)
    np.testing.assert_array_equal(x, ORIGIN)
    assert not dx.any() and not ddx.any()


# ---------------------------------------------------------------- origin handling
def test_own_origin_wins_over_the_given_one_and_with_origin_keeps_it():
    own = (0.1, 0.2, 0.3)
    ref = Sinusoid(origin=own)
    np.testing.assert_array_equal(ref.sample(0.0, ORIGIN)[0], own)
    assert ref.with_origin(ORIGIN) is ref
    anchored = Sinusoid().with_origin(ORIGIN)
    np.testing.assert_array_equal(anchored.sample(0.0)[0], ORIGIN)


def test_sample_without_any_origin_raises():
    with pytest.raises(InvalidParameter):
        Sinusoid().sample(0.0)
    with pytest.raises(InvalidParameter):
        Constant().sample(0.0, np.zeros(2))


# ---------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    ("kwargs", "error", "name"),
    [
        ({"axis": "w"}, ChoiceError, "w"),
        ({"axis": "Y"}, ChoiceError, "Y"),
        ({"frequency": 0.0}, InvalidParameter, "frequency"),
        ({"frequency": -1.0}, InvalidParameter, "frequency"),
        ({"frequency": math.nan}, InvalidParameter, "frequency"),
        ({"frequency": math.inf}, InvalidParameter, "frequency"),
        ({"amplitude": math.nan}, InvalidParameter, "amplitude"),
        ({"amplitude": math.inf}, InvalidParameter, "amplitude"),
        ({"ramp_periods": -0.1}, InvalidParameter, "ramp_periods"),
        ({"ramp_periods": math.nan}, InvalidParameter, "ramp_periods"),
        ({"amplitude": "big"}, InvalidParameter, "amplitude"),  # strings are not numbers
        ({"amplitude": True}, InvalidParameter, "amplitude"),  # nor are booleans
        ({"frequency": "0.3"}, InvalidParameter, "frequency"),
        ({"frequency": 1e-308}, InvalidParameter, "frequency"),  # its period overflows
        ({"frequency": 1e200}, InvalidParameter, "frequency"),  # a (2π f)² overflows
        ({"ramp_periods": None}, InvalidParameter, "ramp_periods"),
        ({"axis": 1}, ChoiceError, "1"),
    ],
)
def test_sinusoid_bad_inputs(kwargs, error, name):
    with pytest.raises(error) as info:
        Sinusoid(**kwargs)
    err = info.value
    assert isinstance(err, WbcError)
    assert isinstance(err, ChoiceError | InvalidParameter)
    assert err.name == name
    if isinstance(err, ChoiceError):
        assert err.available == ["x", "y", "z"]
        assert "choose one of [x, y, z]" in str(err)


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"duration": 0.0}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"duration": math.nan}, "duration"),
        ({"displacement": (0.0, math.nan, 0.0)}, "displacement"),
        ({"duration": 1e-200}, "duration"),  # once a ZeroDivisionError in 1/T²
        ({"duration": "1"}, "duration"),
        ({"duration": True}, "duration"),
        ({"displacement": (0.0, 0.01)}, "displacement"),
        ({"displacement": "abc"}, "displacement"),
        ({"start": "now"}, "start"),
        ({"start": math.inf}, "start"),
    ],
)
def test_minimum_jerk_bad_inputs(kwargs, name):
    with pytest.raises(InvalidParameter) as info:
        MinimumJerk(**kwargs)
    assert info.value.name == name


@pytest.mark.parametrize(
    "times", [(0.0, 0.0), (1.0, 0.5), (0.0, 2.0, 1.0)], ids=["equal", "decreasing", "unsorted"]
)
def test_steps_times_must_increase(times):
    disp = tuple((0.0, 0.01, 0.0) for _ in times)
    with pytest.raises(InvalidParameter) as info:
        Steps(displacements=disp, times=times)
    assert info.value.name == "times"


def test_steps_need_one_time_per_displacement():
    with pytest.raises(InvalidParameter) as info:
        Steps(displacements=((0.0, 0.01, 0.0),), times=(0.0, 1.0))
    assert info.value.name == "times"


def test_minimum_jerk_rejects_a_non_finite_start():
    with pytest.raises(InvalidParameter):
        MinimumJerk(displacement=(0.0, 0.01, 0.0), start=math.nan)


def test_steps_reject_nan_times():
    with pytest.raises(InvalidParameter):
        Steps(displacements=((0.0, 0.01, 0.0), (0.0, 0.01, 0.0)), times=(math.nan, 1.0))


@pytest.mark.parametrize(
    "kwargs",
    [
        {"displacements": ((0.0, 0.01, 0.0),), "times": (0.0,), "duration": 0.0},
        {"displacements": ((0.0, math.nan, 0.0),), "times": (0.0,)},
    ],
    ids=["zero-duration", "nan-displacement"],
)
def test_steps_validate_their_data_at_construction(kwargs):
    with pytest.raises(InvalidParameter):
        Steps(**kwargs)


@pytest.mark.parametrize(
    "reference",
    [Sinusoid(), Constant(), MinimumJerk(displacement=(0.0, 0.01, 0.0)), Steps()],
    ids=["sinusoid", "constant", "minimum-jerk", "steps"],
)
@pytest.mark.parametrize("t", [math.inf, -math.inf, math.nan, "now", True, None, [0.0]])
def test_sample_refuses_a_time_that_is_not_a_finite_number(reference, t):
    """``sample(inf)`` of a sinusoid was a math domain error; nan was silently accepted."""
    with pytest.raises(InvalidParameter) as info:
        reference.sample(t, origin=np.zeros(3))
    assert info.value.name == "t"


@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"times": ("a",), "displacements": ((0.0, 0.0, 0.0),)}, "times"),
        ({"times": (0.0,), "displacements": ((0.0, "x", 0.0),)}, "displacements"),
        ({"times": (0.0,), "displacements": ((0.0, 0.0),)}, "displacements"),
        ({"times": 5, "displacements": ()}, "times"),
        ({"duration": 1e-300}, "duration"),
    ],
)
def test_steps_bad_inputs(kwargs, name):
    with pytest.raises(InvalidParameter) as info:
        Steps(**kwargs)
    assert info.value.name == name
