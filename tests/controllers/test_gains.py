"""Gain presets against the published numbers, TOML loading, and every validation path."""

import math

import numpy as np
import pytest

import wbc
from wbc.controllers.gains import (
    BalanceGains,
    MomentumGains,
    contact_mode,
    gains_from_table,
    load_gains,
    preset_gains,
    resolve_gains,
)
from wbc.exceptions import ChoiceError, ConfigError, InvalidGain

LEG = ("hip_pitch", "hip_roll", "hip_yaw", "knee", "ankle_pitch", "ankle_roll")
ARM = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow")
TORSO = ("torso_pitch", "torso_roll", "torso_yaw")


@pytest.fixture(scope="module")
def robot():
    return wbc.load_robot("icub", geometry=False)


def posture_by_joint(robot, gains):
    diag = np.diag(gains.posture_kp)
    return dict(zip(robot.actuated_joints, diag, strict=True))


def expected_kp(torso, arm, legs=(), stance=None, swing=()):
    """Joint → stiffness for iCub, from per-group lists (stance: (side, values))."""
    out = {}
    for name, value in zip(TORSO, torso, strict=True):
        out[name] = value
    for side in "lr":
        for name, value in zip(ARM, arm, strict=True):
            out[f"{side}_{name}"] = value
    for side in "lr":
        values = legs
        if stance is not None:
            values = stance[1] if side == stance[0] else swing
        for name, value in zip(LEG, values, strict=True):
            out[f"{side}_{name}"] = value
    return out


def assert_momentum_nava2016(mom):
    """Nava et al. 2016: K_p = 2√K_i, K_i^L = 40, K_i^ω = 5 (diagonal)."""
    np.testing.assert_allclose(mom.kp_linear, 2 * math.sqrt(40) * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(mom.ki_linear, 40 * np.eye(3))
    np.testing.assert_allclose(mom.kp_angular, 2 * math.sqrt(5) * np.eye(3), rtol=1e-12)
    np.testing.assert_allclose(mom.ki_angular, 5 * np.eye(3))
    kp, ki = mom.kp, mom.ki
    np.testing.assert_array_equal(kp[:3, :3], mom.kp_linear)
    np.testing.assert_array_equal(kp[3:, 3:], mom.kp_angular)
    np.testing.assert_array_equal(kp[:3, 3:], 0)
    np.testing.assert_array_equal(ki[3:, 3:], mom.ki_angular)


@pytest.mark.parametrize(("foot", "side"), [("l_sole", "l"), ("r_sole", "r")])
def test_nava2016_one_foot(robot, foot, side):
    """Stance leg (70, 70, 65, 30, 10, 10), swing leg (20, 20, 20, 10, 10, 10), torso 20,
    arms (15, 15, 15, 5): the stance leg is the one carrying the contact."""
    gains = preset_gains(robot, "nava2016", (foot,))
    assert gains.name == "nava2016"
    expected = expected_kp(
        stance=(side, (70, 70, 65, 30, 10, 10)),
        swing=(20, 20, 20, 10, 10, 10),
        torso=(20, 20, 20),
        arm=(15, 15, 15, 5),
    )
    assert posture_by_joint(robot, gains) == pytest.approx(expected)
    np.testing.assert_array_equal(gains.posture_kp, np.diag(np.diag(gains.posture_kp)))
    np.testing.assert_allclose(gains.posture_kd, 0.5 * np.eye(robot.na))
    assert_momentum_nava2016(gains.momentum)


def test_nava2016_two_feet(robot):
    gains = preset_gains(robot, "nava2016", ("l_sole", "r_sole"))
    expected = expected_kp(legs=(35, 40, 10, 30, 5, 10), torso=(40, 40, 40), arm=(10, 10, 10, 5))
    assert posture_by_joint(robot, gains) == pytest.approx(expected)
    np.testing.assert_allclose(gains.posture_kd, 0.5 * np.eye(robot.na))
    assert_momentum_nava2016(gains.momentum)


@pytest.mark.parametrize("contacts", [("l_sole",), ("l_sole", "r_sole")])
def test_uniform_preset(robot, contacts):
    gains = preset_gains(robot, "uniform", contacts)
    np.testing.assert_allclose(gains.posture_kp, 20 * np.eye(robot.na))
    np.testing.assert_allclose(gains.posture_kd, 0.5 * np.eye(robot.na))
    assert_momentum_nava2016(gains.momentum)


def test_default_preset_is_the_declared_one(robot):
    default = preset_gains(robot, None, ("l_sole",))
    assert default.name == robot.gain_presets["default"] == "nava2016"
    np.testing.assert_array_equal(
        default.posture_kp, preset_gains(robot, "nava2016", ("l_sole",)).posture_kp
    )
    assert "nava2016" in repr(default)


TOML = """
[momentum]
kp_linear = [[3.0, 0.5, 0.0], [0.5, 3.0, 0.0], [0.0, 0.0, 4.0]]
ki_linear = [1.0, 2.0, 3.0]
kp_angular = 2.5
# ki_angular left out: zero

[one_foot]
posture_kd = 0.25

[one_foot.posture_kp]
stance_leg = 50
swing_leg = [1, 2, 3, 4, 5, 6]
torso = 7
l_arm = 8
r_arm = 8
r_elbow = 9.5

[two_feet]
posture_kp = 11.0
posture_kd = [%s]
"""


def write_toml(tmp_path, robot, name="mine.toml"):
    path = tmp_path / name
    kd = ", ".join(str(0.1 + 0.01 * i) for i in range(robot.na))
    path.write_text(TOML % kd)
    return path


def test_load_gains_from_a_toml_file(robot, tmp_path):
    path = write_toml(tmp_path, robot)
    gains = load_gains(path, robot, ("r_sole",))
    assert gains.name == "mine"
    np.testing.assert_allclose(
        gains.momentum.kp_linear, np.array([[3, 0.5, 0], [0.5, 3, 0], [0, 0, 4.0]])
    )
    np.testing.assert_allclose(gains.momentum.ki_linear, np.diag([1.0, 2.0, 3.0]))
    np.testing.assert_allclose(gains.momentum.kp_angular, 2.5 * np.eye(3))
    np.testing.assert_array_equal(gains.momentum.ki_angular, np.zeros((3, 3)))
    kp = posture_by_joint(robot, gains)
    for i, name in enumerate(LEG):
        assert kp[f"r_{name}"] == 50  # r_sole: the right leg is the stance leg
        assert kp[f"l_{name}"] == i + 1
    for name in TORSO:
        assert kp[name] == 7
    assert kp["l_elbow"] == 8 and kp["r_shoulder_pitch"] == 8
    assert kp["r_elbow"] == 9.5  # a joint name overrides its group
    np.testing.assert_allclose(gains.posture_kd, 0.25 * np.eye(robot.na))

    two = load_gains(str(path), robot, ("l_sole", "r_sole"))
    np.testing.assert_allclose(gains.posture_kd, 0.25 * np.eye(robot.na))
    np.testing.assert_allclose(two.posture_kp, 11 * np.eye(robot.na))
    np.testing.assert_allclose(np.diag(two.posture_kd), 0.1 + 0.01 * np.arange(robot.na))


def test_resolve_gains_accepts_objects_names_and_paths(robot, tmp_path):
    path = write_toml(tmp_path, robot)
    contacts = ("l_sole", "r_sole")
    from_path = resolve_gains(robot, path, contacts)
    from_str = resolve_gains(robot, str(path), contacts)
    np.testing.assert_array_equal(from_path.posture_kp, from_str.posture_kp)
    assert resolve_gains(robot, from_path, contacts) is from_path
    assert resolve_gains(robot, "uniform", contacts).name == "uniform"
    assert resolve_gains(robot, None, contacts).name == "nava2016"


# ---------------------------------------------------------------- bad inputs
def test_unknown_preset_lists_the_presets(robot):
    with pytest.raises(ChoiceError) as info:
        preset_gains(robot, "nava2061", ("l_sole",))
    assert info.value.available == ["nava2016", "uniform"]
    assert "nava2016" in str(info.value) and "uniform" in str(info.value)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("kp_linear", -1.0),
        ("kp_linear", 0.0),
        ("kp_linear", [[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),  # indefinite
        ("ki_linear", [[1.0, 0.5, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]),  # not symmetric
        ("kp_angular", [[1.0, 0.0], [0.0, 1.0]]),  # wrong shape
        ("kp_angular", [1.0, 2.0]),
        ("ki_angular", -0.1),  # semidefinite required
        ("ki_linear", math.nan),
        ("kp_linear", [1.0, math.inf, 1.0]),
    ],
)
def test_bad_momentum_gains(field, value):
    values = {"kp_linear": 1.0, "ki_linear": 1.0, "kp_angular": 1.0, "ki_angular": 0.0}
    values[field] = value
    with pytest.raises(InvalidGain) as info:
        MomentumGains.from_values(**values)
    assert info.value.name == field


def test_semidefinite_angular_integral_is_accepted():
    mom = MomentumGains.from_values(1.0, 1.0, 1.0, [0.0, 1.0, 0.0])
    np.testing.assert_array_equal(mom.ki_angular, np.diag([0.0, 1.0, 0.0]))


def table(**posture):
    return {
        "momentum": {"kp_linear": 1.0, "ki_linear": 1.0, "kp_angular": 1.0},
        "two_feet": {"posture_kp": 1.0, "posture_kd": 1.0, **posture},
    }


def test_missing_joint_values_are_listed(robot):
    groups = {"l_leg": 1, "r_leg": 1, "torso": 1, "l_arm": 1}  # no r_arm
    with pytest.raises(InvalidGain) as info:
        gains_from_table(robot, table(posture_kp=groups), ("l_sole", "r_sole"))
    assert "r_elbow" in str(info.value) and "r_shoulder_pitch" in str(info.value)
    assert "l_elbow" not in str(info.value)


@pytest.mark.parametrize(
    "posture",
    [
        {"posture_kp": [1.0, 2.0]},  # wrong number of values
        {"posture_kp": -3.0},  # not positive definite
        {"posture_kd": 0.0},
        {"posture_kp": {"l_leg": 1, "r_leg": 1, "torso": -1, "l_arm": 1, "r_arm": 1}},
    ],
    ids=["short-list", "negative", "zero-damping", "negative-group"],
)
def test_bad_posture_gains(robot, posture):
    with pytest.raises(InvalidGain):
        gains_from_table(robot, table(**posture), ("l_sole", "r_sole"))


def test_a_group_list_of_the_wrong_length_is_an_invalid_gain(robot):
    groups = {"l_leg": 1, "r_leg": 1, "torso": [1, 2], "l_arm": 1, "r_arm": 1}
    with pytest.raises(InvalidGain):
        gains_from_table(robot, table(posture_kp=groups), ("l_sole", "r_sole"))


def test_unknown_group_lists_the_groups(robot):
    with pytest.raises(ChoiceError) as info:
        gains_from_table(robot, table(posture_kp={"l_legs": 1}), ("l_sole", "r_sole"))
    assert "l_leg" in info.value.available and "torso" in info.value.available


def test_stance_leg_is_unknown_with_two_feet(robot):
    with pytest.raises(ChoiceError):
        gains_from_table(robot, table(posture_kp={"stance_leg": 1}), ("l_sole", "r_sole"))


def test_a_missing_mode_table_is_a_config_error(robot):
    with pytest.raises(ConfigError) as info:
        gains_from_table(robot, table(), ("l_sole",))  # no one_foot table
    assert "one_foot" in str(info.value)


@pytest.mark.parametrize("missing", ["kp_linear", "posture_kp"])
def test_a_missing_gain_key_is_a_config_error(robot, missing):
    tab = table()
    tab["momentum"].pop(missing, None)
    tab["two_feet"].pop(missing, None)
    with pytest.raises(ConfigError):
        gains_from_table(robot, tab, ("l_sole", "r_sole"))


def test_toml_syntax_error_is_a_config_error(robot, tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text("[momentum]\nkp_linear = = 3\n")
    with pytest.raises(ConfigError) as info:
        load_gains(path, robot, ("l_sole",))
    assert str(path) in str(info.value)


def test_missing_file_is_a_config_error(robot, tmp_path):
    with pytest.raises(ConfigError):
        load_gains(tmp_path / "nope.toml", robot, ("l_sole",))


@pytest.mark.parametrize("contacts", [(), ("l_sole", "r_sole", "l_sole")])
def test_presets_exist_for_one_or_two_feet_only(robot, contacts):
    with pytest.raises(InvalidGain):
        contact_mode(contacts)
    with pytest.raises(InvalidGain):
        preset_gains(robot, "uniform", contacts)


def test_resolve_rejects_gains_of_another_robot_size(robot):
    mom = MomentumGains.from_values(1.0, 1.0, 1.0)
    wrong = BalanceGains(mom, np.eye(3), np.eye(3))
    with pytest.raises(InvalidGain):
        resolve_gains(robot, wrong, ("l_sole",))


def test_a_damping_of_another_size_than_the_stiffness_is_refused_at_construction():
    mom = MomentumGains.from_values(1.0, 1.0, 1.0)
    with pytest.raises(InvalidGain) as info:
        BalanceGains(mom, np.eye(23), np.eye(3))
    assert info.value.name == "posture_kd"


# ---------------------------------------------------------------- classes of bad files
GOOD_FILE = """\
[momentum]
kp_linear = 3.0
ki_linear = 1.0
kp_angular = 2.0

[two_feet]
posture_kp = 10.0
posture_kd = 1.0
"""


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("kp_linear = 3.0", 'kp_linear = "fast"', "kp_linear"),  # was a ValueError
        ("kp_linear = 3.0", "kp_linear = true", "kp_linear"),
        ("kp_linear = 3.0", "kp_linear = [[1, 0, 0], [0, 1]]", "kp_linear"),  # ragged
        ("kp_linear = 3.0", "kp_linear = [[[1]]]", "kp_linear"),
        ("kp_linear = 3.0", "kp_linear = nan", "kp_linear"),
        ("kp_linear = 3.0", "kp_linear = -3.0", "kp_linear"),  # not positive definite
        ("kp_linear = 3.0", "kp_linear = { a = 1 }", "kp_linear"),
        (
            "[momentum]\nkp_linear = 3.0\nki_linear = 1.0\nkp_angular = 2.0\n",
            "momentum = 5\n",
            "momentum",
        ),  # was a TypeError
        ("[two_feet]\n", "[two_feet]\nposture_kq = 1.0\n", "posture_kq"),
        ("posture_kp = 10.0", 'posture_kp = "stiff"', "posture_kp"),
        ("posture_kp = 10.0", "posture_kp = { torso = 'a' }", "torso"),
        ("posture_kp = 10.0", "posture_kp = { torso = [1, [2]] }", "torso"),
        ("posture_kp = 10.0", "posture_kp = { torsos = 1.0 }", "posture_kp group"),
        ("posture_kd = 1.0", "posture_kd = [1.0, 2.0]", "posture_kd"),
    ],
)
def test_a_bad_gain_file_names_the_file_and_the_key(robot, tmp_path, old, new, key):
    assert old in GOOD_FILE
    path = tmp_path / "bad.toml"
    path.write_text(GOOD_FILE.replace(old, new))
    with pytest.raises(ConfigError) as info:
        load_gains(path, robot, ("l_sole", "r_sole"))
    assert info.value.key == key and str(path) in str(info.value)


def test_the_good_gain_file_loads(robot, tmp_path):
    path = tmp_path / "good.toml"
    path.write_text(GOOD_FILE)
    gains = load_gains(path, robot, ("l_sole", "r_sole"))
    np.testing.assert_array_equal(gains.momentum.kp_linear, 3.0 * np.eye(3))


def test_a_gain_file_that_is_not_utf8(robot, tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(GOOD_FILE.encode() + b"# r\xe9glage\n")
    with pytest.raises(ConfigError) as info:
        load_gains(path, robot, ("l_sole", "r_sole"))
    assert "UTF-8" in str(info.value) and str(path) in str(info.value)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("posture_kp", -np.eye(3)),  # a negative K_p was accepted
        ("posture_kp", np.full((3, 3), np.nan)),  # NaN was found only at the first tick
        ("posture_kp", np.eye(3)[:2]),
        ("posture_kp", "stiff"),
        ("posture_kp", 5.0),
        ("posture_kd", np.zeros((3, 3))),
        ("posture_kd", np.array([[1.0, 0.5, 0], [0, 1, 0], [0, 0, 1]])),
        ("momentum", {"kp_linear": 1.0}),
    ],
)
def test_a_hand_built_balance_gains_is_validated_at_construction(field, value):
    values = {
        "momentum": MomentumGains.from_values(1.0, 1.0, 1.0),
        "posture_kp": np.eye(3),
        "posture_kd": np.eye(3),
        field: value,
    }
    with pytest.raises(InvalidGain) as info:
        BalanceGains(**values)
    assert info.value.name == field


@pytest.mark.parametrize(
    ("field", "value"),
    [("kp_linear", -np.eye(3)), ("ki_linear", np.nan), ("kp_angular", "x"), ("ki_angular", True)],
)
def test_a_hand_built_momentum_gains_is_validated_at_construction(field, value):
    values = {k: np.eye(3) for k in ("kp_linear", "ki_linear", "kp_angular", "ki_angular")}
    values[field] = value
    with pytest.raises(InvalidGain) as info:
        MomentumGains(**values)
    assert info.value.name == field
