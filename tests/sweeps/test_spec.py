import math

import numpy as np
import pytest

from wbc.exceptions import ConfigError
from wbc.experiments.balance import BalanceSpec
from wbc.sweeps import load_sweep, parse_sweep, resolve_parameters
from wbc.sweeps.spec import parameter_names


def test_grid_is_the_cartesian_product_in_order():
    spec = parse_sweep(
        {
            "base": {"duration": 0.2},
            "grid": {"law": ["default", "classical"], "amplitude": [1, 2, 3]},
        }
    )
    points = spec.points()
    assert len(spec) == len(points) == 6
    assert [p["run"] for p in points] == list(range(6))
    assert [(p["law"], p["amplitude"]) for p in points] == [
        (law, a) for law in ("default", "classical") for a in (1, 2, 3)
    ]
    assert all(p["duration"] == 0.2 for p in points)


def test_linspace_and_range_forms():
    spec = parse_sweep(
        {
            "grid": {
                "amplitude": {"linspace": [0.0, 0.1, 5]},
                "frequency": {"range": [0.2, 1.0, 0.2]},
            }
        }
    )
    np.testing.assert_allclose(spec.grid["amplitude"], np.linspace(0, 0.1, 5))
    np.testing.assert_allclose(spec.grid["frequency"], [0.2, 0.4, 0.6, 0.8])


def test_random_samples_are_seeded_in_range_and_crossed_with_the_grid():
    table = {
        "grid": {"law": ["default", "classical"]},
        "random": {
            "n": 50,
            "seed": 3,
            "mass_error": {"uniform": [-0.1, 0.2]},
            "seed_run": {"integers": [0, 5]},
            "noise_q": {"loguniform": [1e-4, 1e-2]},
            "gains": {"choice": ["nava2016", "uniform"]},
        },
    }
    spec = parse_sweep(table)
    points = spec.points()
    assert len(points) == 100
    first, second = points[:50], points[50:]
    # the same samples for every grid point (common random numbers)
    assert [p["mass_error"] for p in first] == [p["mass_error"] for p in second]
    assert all(-0.1 <= p["mass_error"] <= 0.2 for p in points)
    assert all(p["seed_run"] in range(5) for p in points)
    assert all(1e-4 <= p["noise_q"] <= 1e-2 for p in points)
    assert {p["gains"] for p in points} == {"nava2016", "uniform"}
    assert parse_sweep(table).points() == points
    other = parse_sweep({**table, "random": {**table["random"], "seed": 4}}).points()
    assert [p["mass_error"] for p in other] != [p["mass_error"] for p in points]


@pytest.mark.parametrize(
    ("table", "named"),
    [
        ({"grid": {"amplitud": [0.01]}}, "amplitud"),
        ({"base": {"pushforce": 1.0}}, "pushforce"),
        ({"random": {"n": 2, "mass_eror": {"uniform": [0, 1]}}}, "mass_eror"),
        ({"grid": {"amplitude": []}}, "amplitude"),
        ({"grid": {"amplitude": {"linspace": [0.0, 0.1, 0]}}}, "amplitude"),
        ({"grid": {"frequency": {"range": [1.0, 0.5, 0.1]}}}, "frequency"),
        ({"random": {"n": 2, "mass_error": {"uniform": [0.2, 0.1]}}}, "mass_error"),
        ({"random": {"n": 2, "gains": {"choice": []}}}, "gains"),
        ({"random": {"n": 2, "seed_run": {"integers": [3, 3]}}}, "seed_run"),
        ({"random": {"n": 0, "mass_error": {"uniform": [0, 1]}}}, "n"),
        ({"random": {"n": 2, "mass_error": {"gamma": [1, 1]}}}, "gamma"),
        ({"grids": {}}, "grids"),
        ({"grid": {"amplitude": 0.01}}, "amplitude"),
        ({"grid": {"law": ["default"]}, "plot": {"x": "frequency"}}, "frequency"),
        (
            {"grid": {"mass_error": [0.1]}, "random": {"n": 1, "mass_error": {"uniform": [0, 1]}}},
            "mass_error",
        ),
    ],
)
def test_bad_specs_fail_naming_the_culprit(table, named):
    with pytest.raises(ConfigError, match=named):
        parse_sweep(table)


def test_load_sweep_names_the_file(tmp_path):
    path = tmp_path / "bad.toml"
    path.write_text("[grid]\namplitude = []\n")
    with pytest.raises(ConfigError, match=r"bad\.toml.*amplitude"):
        load_sweep(path)
    path.write_text("[grid\n")
    with pytest.raises(ConfigError, match=r"bad\.toml"):
        load_sweep(path)
    with pytest.raises(ConfigError):
        load_sweep(tmp_path / "missing.toml")


def test_every_balance_field_is_a_parameter():
    names = set(parameter_names())
    assert set(BalanceSpec.__dataclass_fields__) <= names


def test_resolve_parameters_folds_aliases():
    kwargs = resolve_parameters(
        {"run": 3, "push_impulse_y": 6.0, "push_duration": 0.2, "com_error_x": 0.01, "seed_run": 7}
    )
    assert kwargs["push_force"] == (0.0, 30.0, 0.0)  # F = impulse / duration
    assert kwargs["com_error"] == (0.01, 0.0, 0.0)
    assert kwargs["seed"] == 7 and "run" not in kwargs
    spec = BalanceSpec(**kwargs)
    assert math.hypot(*spec.push_force) * spec.push_duration == pytest.approx(6.0)
    # the default push duration is used when the sweep does not set it
    kwargs = resolve_parameters({"push_impulse_x": 1.0, "push_force_z": -5.0})
    assert kwargs["push_force"] == (1.0 / BalanceSpec.push_duration, 0.0, -5.0)
    with pytest.raises(ConfigError, match="bogus"):
        resolve_parameters({"bogus": 1})


def test_example_specs_parse(pytestconfig):
    folder = pytestconfig.rootpath / "examples" / "sweeps"
    files = sorted(folder.glob("*.toml"))
    assert {f.stem for f in files} >= {"smoke", "push_lateral", "stability_one_foot_rigid"}
    for path in files:
        spec = load_sweep(path)
        points = spec.points()
        assert len(points) == len(spec) >= 1
        for point in points[:3]:
            BalanceSpec(**resolve_parameters(point))  # every value is valid
    assert len(load_sweep(folder / "smoke.toml")) == 4


# ---------------------------------------------------------------- classes of bad specs
@pytest.mark.parametrize(
    ("text", "key"),
    [
        ("[grid]\namplitude = { range = [0, nan, 0.01] }\n", "amplitude"),  # was a traceback
        ("[grid]\namplitude = { range = [0, 0.1, inf] }\n", "amplitude"),
        ("[grid]\namplitude = { range = [0, 1e308, 1e-308] }\n", "amplitude"),  # huge count
        ("[grid]\namplitude = { range = [0, 1, 0] }\n", "amplitude"),
        ('[grid]\namplitude = { linspace = ["a", 0.03, 3] }\n', "amplitude"),
        ("[grid]\namplitude = { linspace = [0, 0.03, 1e12] }\n", "amplitude"),  # was a MemoryError
        ("[grid]\namplitude = { linspace = [0, 0.03, 1000000000000] }\n", "amplitude"),
        ("[grid]\namplitude = { linspace = [0, 0.03, true] }\n", "amplitude"),
        ("[grid]\namplitude = { linspace = [0, 0.03] }\n", "amplitude"),
        ('[grid]\namplitude = { range = "0:1" }\n', "amplitude"),
        ("[grid]\namplitude = [0.01]\n[plot]\nby = 5\n", "by"),  # was a TypeError
        ("[grid]\namplitude = [0.01]\n[plot]\nx = 5\n", "x"),
        ("[grid]\namplitude = [0.01]\n[plot]\nkind = 1\n", "kind"),
        ("[random]\nn = 2\nseed_run = { integers = [0, 1e30] }\n", "seed_run"),  # overflow
        ("[random]\nn = 2\nseed_run = { integers = [0, 100000000000000000000] }\n", "seed_run"),
        ("[random]\nn = 2\nseed_run = { integers = [0.5, 3] }\n", "seed_run"),
        ("[random]\nn = 2\nmass_error = { uniform = [0, nan] }\n", "mass_error"),
        ('[random]\nn = 2\nmass_error = { uniform = ["a", 1] }\n', "mass_error"),
        ("[random]\nn = 2\nmass_error = { normal = [0, true] }\n", "mass_error"),
        ("[random]\nn = 1e12\nmass_error = { uniform = [0, 1] }\n", "n"),
        ("[random]\nn = 10000000\nmass_error = { uniform = [0, 1] }\n", "n"),
        ("[random]\nn = 2\nseed = -1\nmass_error = { uniform = [0, 1] }\n", "seed"),
        ('[base]\namplitude = "big"\n', "amplitude"),
        ("[base]\nseed = -1\n", "seed"),
        ("[base]\nfrequency = 1e-308\n", "frequency"),
        ("[base]\nelastic_ankles = -5.0\n", "elastic_ankles"),
        ('[base]\nlaw = "magic"\n', "law"),
        ("[sweep]\nname = 5\n", "name"),
        ("[base]\npush_impulse_y = 'a'\n", None),
    ],
)
def test_a_bad_spec_names_the_file_and_key_before_any_run(tmp_path, text, key):
    path = tmp_path / "bad.toml"
    path.write_text(text)
    with pytest.raises(ConfigError) as info:
        load_sweep(path)
    assert str(path) in str(info.value)
    if key is not None:
        assert info.value.key == key and key in str(info.value)


def test_a_grid_over_the_run_limit_is_refused_before_its_points_exist():
    from wbc.sweeps.spec import MAX_RUNS

    side = 1 + int(MAX_RUNS**0.5)
    grid = {"amplitude": {"linspace": [0, 0.01, side]}, "frequency": {"linspace": [1, 2, side]}}
    with pytest.raises(ConfigError, match=str(MAX_RUNS)):
        parse_sweep({"grid": grid})


def test_a_base_value_valid_with_the_swept_values_is_accepted():
    """2 kHz is above the Nyquist frequency of the default dt, not of the swept 0.1 ms."""
    spec = parse_sweep({"base": {"frequency": 2000.0}, "grid": {"dt": [1e-4]}})
    assert len(spec) == 1
    with pytest.raises(ConfigError) as info:
        parse_sweep({"base": {"frequency": 2000.0}, "grid": {"dt": [1e-3]}})
    assert info.value.key == "frequency"
