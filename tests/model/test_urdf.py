"""Reading and writing URDF (wbc.model.urdf): number format, parsed comparison, edits."""

from __future__ import annotations

import pinocchio as pin
import pytest

from wbc.exceptions import ConfigError, InvalidParameter
from wbc.model.annotations import ElasticParams, read_annotations, write_annotations
from wbc.model.elastic import SeriesElastic, flexible_arm_urdf
from wbc.model.urdf import (
    COMPARISON_RTOL,
    edit_urdf,
    format_number,
    read_urdf,
    urdf_differences,
    write_urdf,
)

ARM = """<robot name="r"><link name="base"/>
  <link name="arm"><inertial><origin xyz="0.25 0 0" rpy="0 0 0.3"/><mass value="2"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.2" iyz="0" izz="0.21"/></inertial></link>
  <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
    <origin xyz="0 0 0.1" rpy="0.1 0.2 0.3"/><axis xyz="0 0 1"/>
    <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
  <gazebo reference="arm"><material>Gazebo/Grey</material></gazebo></robot>"""


def test_format_number() -> None:
    # the damping that differed between machines in its 16th digit (#13), both ways
    assert format_number(0.09437316353374259) == "0.0943731635337"
    assert format_number(0.09437316353374227) == "0.0943731635337"
    assert format_number(-0.0) == "0.0"
    assert format_number(2.0) == "2.0"
    assert format_number(1 / 3, digits=None) == repr(1 / 3)
    assert format_number(6.607083333333335e-07) == "6.60708333333e-07"


def test_differences_are_parsed_numbers_at_the_stated_tolerance() -> None:
    text = flexible_arm_urdf()
    assert urdf_differences(text, text) == []
    # a flip of the 12th digit at mantissa 1 (the largest relative one) passes ...
    flipped = text.replace('stiffness="22.4"', 'stiffness="22.4000000001"')
    assert flipped != text
    assert abs(22.4000000001 / 22.4 - 1) < COMPARISON_RTOL
    assert urdf_differences(text, flipped) == []
    # ... a change of the 11th does not, nor a renamed joint or a missing element
    assert urdf_differences(text, text.replace('stiffness="22.4"', 'stiffness="22.400000001"'))
    assert urdf_differences(text, text.replace("arm_flex3_bend", "arm_flex3_bent"))
    assert urdf_differences(text, text.replace('<link name="base" />', ""))


def test_read_write_round_trip_keeps_the_model() -> None:
    text = write_urdf(read_urdf(ARM), digits=None)
    assert "gazebo" not in text  # extensions Pinocchio does not read are dropped
    a, b = pin.buildModelFromXML(ARM), pin.buildModelFromXML(text)
    assert list(a.names) == list(b.names)
    # the rpy → matrix → rpy round trip of yourdfpy costs at most a few ulps
    assert (a.jointPlacements[1].inverse() * b.jointPlacements[1]).isIdentity(1e-15)
    assert a.inertias[1].isApprox(b.inertias[1], 1e-15)


def test_edits_keep_existing_annotations() -> None:
    annotated = write_annotations(ARM, {"shoulder": ElasticParams(3.0, 0.1)})
    edited = edit_urdf(annotated, [SeriesElastic("shoulder", stiffness=50.0)])
    assert read_annotations(edited) == {
        "shoulder": ElasticParams(3.0, 0.1),
        "shoulder_elastic": ElasticParams(50.0, 0.0, 0.0),
    }


@pytest.mark.parametrize("text", ["<robot", "<link name='a'/>", "<robot><link/></robot>"])
def test_bad_urdf(text: str) -> None:
    with pytest.raises(ConfigError):
        read_urdf(text)
    with pytest.raises(ConfigError):
        edit_urdf(text, [])


def test_bad_edit() -> None:
    with pytest.raises(InvalidParameter, match="additions"):
        edit_urdf(ARM, [42])  # type: ignore[list-item]


def test_comment_cannot_end_the_comment() -> None:
    with pytest.raises(ValueError, match="--"):
        write_urdf(read_urdf(ARM), comment="a -- b")
