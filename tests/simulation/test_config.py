"""TOML simulation files: constants with a safe evaluator, key checking, line numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import ChoiceError, ConfigError
from wbc.simulation import evaluate, load_simulation

VALID = """\
[constants]
length = 2.0
radius = 0.1
density = 1000
mass = "length*pi*radius^2*density"
force = "-mass / 10 + sqrt(16)"

[robot]
name = "icub"

[simulation]
dt = "1/500"
substeps = 2
contact_model = "rigid"
contacts = ["l_sole", "r_sole"]

[initial_state]
configuration = "q0"

[[push]]
frame = "root_link"
force = [0, "force", 0]
start = "2*dt_push"
duration = 0.1
"""


def write(tmp_path, text):
    path = tmp_path / "sim.toml"
    path.write_text(text)
    return path


def test_expression_evaluator_against_math():
    names = {"length": 2.0, "radius": 0.1, "density": 1000.0}
    assert evaluate("length*pi*radius^2*density", names) == pytest.approx(
        2.0 * math.pi * 0.01 * 1000
    )
    assert evaluate("-2^2") == -4.0
    assert evaluate("(1 + 2) * 3 / 4 - +1") == pytest.approx(1.25)
    assert evaluate("exp(log(3)) + cos(0) + sin(0) + tan(0) + abs(-2) + e") == pytest.approx(
        6 + math.e
    )


@pytest.mark.parametrize(
    "expression",
    [
        "__import__('os')",
        "().__class__",
        "radius.real",
        "lambda: 1",
        "[1, 2]",
        "x[0]",
        "open('f')",
        "sqrt(x=1)",
        "1 if 1 else 2",
        "'text'",
        "1 < 2",
        "2 ^^ 3",
        "unknown_name * 2",
        "1 / 0",
        "9^9^9",
        "(" * 500 + "1" + ")" * 500,
    ],
)
def test_unsafe_or_bad_expressions_are_config_errors(expression):
    with pytest.raises(ConfigError):
        evaluate(expression, {"radius": 1.0})


def test_valid_file_builds_the_simulator(tmp_path):
    text = VALID.replace('start = "2*dt_push"', "start = 0.2")
    sim = load_simulation(write(tmp_path, text))
    assert sim.dt == pytest.approx(1 / 500) and sim.substeps == 2
    assert sim.contact_model == "rigid"
    mass = 2.0 * math.pi * 0.01 * 1000
    (push,) = sim.pushes
    np.testing.assert_allclose(push.force, [0, -mass / 10 + 4, 0])
    assert push.start == 0.2 and push.duration == 0.1
    np.testing.assert_allclose(sim.q, sim.robot.q0)


def test_unknown_name_in_a_push_names_the_line(tmp_path):
    with pytest.raises(ConfigError) as info:
        load_simulation(write(tmp_path, VALID))
    assert "dt_push" in str(info.value)
    assert info.value.where.endswith(":23")


def test_unsafe_constant_names_its_line(tmp_path):
    text = VALID.replace("radius = 0.1", "radius = \"__import__('os').getcwd()\"")
    with pytest.raises(ConfigError) as info:
        load_simulation(write(tmp_path, text))
    assert info.value.where.endswith(":3")


def test_constants_only_see_earlier_constants(tmp_path):
    text = VALID.replace("length = 2.0", 'length = "radius * 20"')
    with pytest.raises(ConfigError) as info:
        load_simulation(write(tmp_path, text))
    assert "radius" in str(info.value) and info.value.where.endswith(":2")


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("substeps = 2", "substep = 2", "substep"),
        ('name = "icub"', 'name = "icub"\nurdf_path = "x"', "urdf_path"),
        ("duration = 0.1", "length_s = 0.1", "length_s"),
        ("[initial_state]", "[initial]", "initial"),
    ],
)
def test_unknown_keys_are_named_with_the_valid_ones(tmp_path, old, new, key):
    with pytest.raises(ConfigError) as info:
        load_simulation(write(tmp_path, VALID.replace(old, new)))
    assert key in str(info.value) and "valid" in str(info.value)


def test_bad_values(tmp_path):
    with pytest.raises(ChoiceError):
        load_simulation(write(tmp_path, VALID.replace('"rigid"', '"soft"')))
    with pytest.raises(ConfigError):
        load_simulation(write(tmp_path, VALID.replace("substeps = 2", "substeps = 1.5")))
    with pytest.raises(ConfigError):
        load_simulation(write(tmp_path, "[robot\nname="))
    with pytest.raises(ConfigError):
        load_simulation(tmp_path / "missing.toml")


# ---------------------------------------------------------------- classes of bad values
@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("substeps = 2", 'substeps = "1e308*10"', "substeps"),  # was an OverflowError
        ("substeps = 2", "substeps = 1e9", "substeps"),
        ("substeps = 2", "substeps = true", "substeps"),
        ("substeps = 2", 'substeps = "2.5"', "substeps"),
        ('contacts = ["l_sole", "r_sole"]', "contacts = 5", "contacts"),  # was a TypeError
        ('contacts = ["l_sole", "r_sole"]', "contacts = [1, 2]", "contacts"),
        ('name = "icub"', 'name = "icub"\nlocked_joints = 5', "locked_joints"),
        ('name = "icub"', "name = 5", "name"),
        ('dt = "1/500"', "dt = true", "dt"),
        ('dt = "1/500"', "dt = [1]", "dt"),
        ('dt = "1/500"', "dt = nan", "dt"),
        ('dt = "1/500"', 'dt = "-1/500"', "dt"),
        ('contact_model = "rigid"', "contact_model = 1", "contact_model"),
        ("duration = 0.1", "duration = inf", "duration"),
        ('force = [0, "force", 0]', 'force = [0, "force"]', "force"),
        ('force = [0, "force", 0]', "force = 5", "force"),
        ('configuration = "q0"', "configuration = [1, 2]", "configuration"),
        ('configuration = "q0"', 'configuration = "q0"\nseed = -1', "seed"),
        ('configuration = "q0"', 'configuration = "q0"\nseed = 1.5', "seed"),
        ("density = 1000", 'density = "1e308*10"', "density"),
    ],
)
def test_bad_values_name_the_file_and_key(tmp_path, old, new, key):
    assert old in VALID
    path = write(tmp_path, VALID.replace(old, new).replace("2*dt_push", "0.5"))
    with pytest.raises(ConfigError) as info:
        load_simulation(path)
    assert info.value.key == key and str(path) in str(info.value)
    assert key in str(info.value)


@pytest.mark.parametrize(
    "text",
    ["[robot]\nname = 'icub'\npush = [1, 2]\n", "push = [1, 2]\n", "push = 5\n"],
    ids=["in-robot", "array-of-numbers", "number"],
)
def test_push_must_be_an_array_of_tables(tmp_path, text):
    """``push = [1, 2]`` was a TypeError."""
    path = write(tmp_path, text + ("" if "[robot]" in text else "[robot]\nname = 'icub'\n"))
    with pytest.raises(ConfigError) as info:
        load_simulation(path)
    assert info.value.key == "push" and str(path) in str(info.value)


def test_a_file_that_is_not_utf8_names_the_file_and_line(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(b'[robot]\nname = "icub"\n# caf\xe9\n')
    with pytest.raises(ConfigError) as info:
        load_simulation(path)
    assert "UTF-8" in str(info.value) and info.value.where == f"{path}:3"


@pytest.mark.parametrize(
    "configuration, contact", [("q0_left_foot", "l_sole"), ("q0_right_foot", "r_sole")]
)
def test_one_foot_initial_configuration(tmp_path, configuration, contact):
    text = (
        '[robot]\nname = "icub"\n[simulation]\ncontact_model = "rigid"\n'
        f'contacts = ["{contact}"]\n[initial_state]\nconfiguration = "{configuration}"\n'
    )
    sim = load_simulation(write(tmp_path, text))
    np.testing.assert_array_equal(sim.q, sim.robot.q0_one_foot[contact])
