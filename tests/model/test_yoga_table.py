"""The ``[yoga]`` table of ``robots/*.toml``: declared robots, and every bad input refused."""

import pytest

import wbc
from wbc.behaviors import yoga_postures
from wbc.exceptions import ConfigError, InvalidParameter, JointNotFound
from wbc.model import YogaSpec, read_robot_spec, robot_spec

YOGA_ROBOTS = ("icub", "talos", "g1")
GOOD = """
[yoga]
lift_height = 0.05
[[yoga.postures]]
name = "knee_up"
duration = 2.0
hold = 0.5
joints_deg = { r_knee = -60.0, r_hip_pitch = 40.0 }
"""


@pytest.mark.parametrize("name", YOGA_ROBOTS)
def test_declared_yoga_has_eight_postures_within_the_joint_limits(name):
    """At least 8 postures (the issue's minimum), every joint actuated and every angle in
    its limits on the first foot, and on the second through the mirror when declared."""
    robot = wbc.load_robot(name, geometry=False)
    spec = robot_spec(name)
    assert spec.yoga is not None and len(spec.yoga.postures) >= 8
    assert spec.yoga.lift_height >= 0.05
    stances = list(robot.contacts)[: 2 if spec.mirror_prefixes else 1]
    for stance in stances:
        postures = yoga_postures(robot, spec.yoga, stance, spec.mirror_prefixes)
        assert [p[0] for p in postures] == [p.name for p in spec.yoga.postures]
        touched = {j for _, joints, _, _ in postures for j in joints}
        assert touched & set(robot.joint_groups["r_leg" if stance == stances[0] else "l_leg"])


def test_talos_right_side_is_refused_without_a_mirror():
    robot = wbc.load_robot("talos", geometry=False)
    with pytest.raises(ConfigError, match="mirror_prefixes"):
        yoga_postures(robot, robot_spec("talos").yoga, "right_sole_link", ())


def test_a_good_table_reads_as_declared(tmp_path):
    path = tmp_path / "robot.toml"
    path.write_text('urdf = "x.urdf"\n' + GOOD)
    spec = read_robot_spec(path).yoga
    assert isinstance(spec, YogaSpec)
    assert spec.lift_height == 0.05 and spec.com_duration == 3.0  # given, and the default
    assert spec.swing_tracking_kp == 400.0
    path.write_text(
        'urdf = "x.urdf"\n' + GOOD.replace("lift_height", "swing_tracking_kp = 0.0\nlift_height")
    )
    assert read_robot_spec(path).yoga.swing_tracking_kp == 0.0
    (posture,) = spec.postures
    assert (posture.name, posture.duration, posture.hold) == ("knee_up", 2.0, 0.5)
    assert posture.joints_deg == {"r_knee": -60.0, "r_hip_pitch": 40.0}


@pytest.mark.parametrize(
    "old,new,match",
    [
        ('name = "knee_up"', 'name = ""', "name: expected a non-empty name"),
        ("duration = 2.0", "duration = 0.0", "duration: expected a number > 0"),
        ("duration = 2.0", 'duration = "2"', "duration: expected a"),
        ("hold = 0.5", "hold = -1.0", "hold: expected a number >= 0"),
        ("r_knee = -60.0", 'r_knee = "bent"', "r_knee: expected a"),
        ("r_knee = -60.0", "r_knee = nan", "r_knee: expected a finite number"),
        ("joints_deg = { r_knee = -60.0, r_hip_pitch = 40.0 }", "joints_deg = {}", "at least"),
        ("hold = 0.5", "hodl = 0.5", "unknown key 'hodl'"),
        ("lift_height = 0.05", "lift_height = 0.0", "lift_height: expected a number > 0"),
        ("lift_height = 0.05", "lift = 0.05", "unknown key 'lift'"),
        ("lift_height = 0.05", "swing_tracking_kp = -1.0", "swing_tracking_kp: expected a"),
        ('name = "knee_up"\n', "", "name: missing required key"),
    ],
)
def test_a_bad_table_names_the_file_line_and_key(tmp_path, old, new, match):
    path = tmp_path / "bad.toml"
    text = 'urdf = "x.urdf"\n' + GOOD
    assert old in text
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(ConfigError, match=match) as info:
        read_robot_spec(path)
    assert str(path) in info.value.where


@pytest.mark.parametrize(
    "text,match",
    [
        ("[yoga]\nlift_height = 0.05\n", "postures: missing required key"),
        ("[yoga]\npostures = []\n", "at least one"),
        ("yoga = 3\n", "yoga: expected a table"),
        (GOOD + '[[yoga.postures]]\nname = "knee_up"\njoints_deg = { r_knee = 0.0 }\n', "once"),
    ],
)
def test_a_bad_yoga_structure_is_refused(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text('urdf = "x.urdf"\n' + text)
    with pytest.raises(ConfigError, match=match):
        read_robot_spec(path)


def test_unknown_joints_and_angles_out_of_limits_are_refused():
    """Checked against the model (the registry does not load the URDF)."""
    robot = wbc.load_robot("icub", geometry=False)
    base = robot_spec("icub").yoga
    from dataclasses import replace

    from wbc.model import YogaPosture

    ghost = replace(base, postures=(YogaPosture("x", {"r_knees": -10.0}),))
    with pytest.raises(JointNotFound, match="r_knees"):
        yoga_postures(robot, ghost, "l_sole", ("l_", "r_"))
    too_far = replace(base, postures=(YogaPosture("x", {"r_knee": 60.0}),))  # limit 23 deg
    with pytest.raises(InvalidParameter, match="joint limits"):
        yoga_postures(robot, too_far, "l_sole", ("l_", "r_"))
    locked = replace(base, postures=(YogaPosture("x", {"r_wrist_pitch": 0.0}),))
    with pytest.raises(JointNotFound):
        yoga_postures(robot, locked, "l_sole", ("l_", "r_"))
