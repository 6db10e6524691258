"""Every link's mass and inertia are checked at load, naming the link."""

from __future__ import annotations

import numpy as np
import pytest

import wbc
from wbc.exceptions import ConfigError
from wbc.model.loading import build_robot
from wbc.model.urdf_physics import check_link_inertias


def two_links(mass: str = "1.0", inertia: str = 'ixx="0.1" iyy="0.1" izz="0.1"') -> str:
    """A pendulum of two links; ``mass`` and ``inertia`` go into the second one, "arm"."""
    return (
        '<robot name="p"><link name="base"><inertial><mass value="2"/>'
        '<inertia ixx="0.2" iyy="0.2" izz="0.2" ixy="0" ixz="0" iyz="0"/></inertial></link>'
        f'<link name="arm"><inertial><mass value="{mass}"/><inertia {inertia}/></inertial>'
        '</link><joint name="j" type="revolute"><parent link="base"/><child link="arm"/>'
        '<axis xyz="0 1 0"/><limit lower="-1" upper="1" effort="10" velocity="1"/></joint>'
        "</robot>"
    )


@pytest.mark.parametrize(
    ("mass", "inertia"),
    [
        ("nan", 'ixx="0.1" iyy="0.1" izz="0.1"'),  # once dropped by the parser: 1 kg lighter
        ("inf", 'ixx="0.1" iyy="0.1" izz="0.1"'),
        ("-1.0", 'ixx="0.1" iyy="0.1" izz="0.1"'),  # once a ConvergenceError far away
        ("heavy", 'ixx="0.1" iyy="0.1" izz="0.1"'),
        ("1.0", 'ixx="inf" iyy="0.1" izz="0.1"'),
        ("1.0", 'ixx="nan" iyy="0.1" izz="0.1"'),
        ("1.0", 'ixx="-0.1" iyy="0.1" izz="0.1"'),  # not positive semidefinite
        ("1.0", 'ixx="0.1" iyy="0.1" izz="0.1" ixy="0.2"'),  # indefinite by its product term
        ("1.0", 'ixx="0.01" iyy="0.01" izz="0.1"'),  # 0.01 + 0.01 < 0.1: no such body
    ],
)
def test_an_unphysical_link_is_refused_naming_it(mass, inertia):
    urdf = two_links(mass, inertia)
    with pytest.raises(ConfigError) as info:
        build_robot(urdf, name="p", floating_base=False, geometry=False)
    assert info.value.key == "arm" and "'arm'" in str(info.value)


@pytest.mark.parametrize(
    ("mass", "inertia"),
    [
        ("0", 'ixx="0" iyy="0" izz="0"'),  # a frame-only link (iCub's l_sole)
        ("0.1", 'ixx="0" iyy="0" izz="0"'),  # a point mass (iCub's l_wrist_1)
        ("0", 'ixx="0.01" iyy="0.01" izz="0.01"'),  # a massless rotor (SeriesElastic)
        ("1.0", 'ixx="0.05" iyy="0.05" izz="0.1"'),  # a flat disc: I1 + I2 = I3 exactly
        ("1.0", 'ixx="0.1" iyy="0.1" izz="0.2000000001"'),  # the disc within the tolerance
    ],
)
def test_limit_cases_of_real_bodies_are_accepted(mass, inertia):
    """The disc m r²/4, m r²/4, m r²/2 is the triangle inequality's equality case."""
    check_link_inertias(two_links(mass, inertia))


@pytest.mark.parametrize("name", wbc.list_robots())
def test_the_shipped_robots_pass(name):
    robot = wbc.load_robot(name, geometry=False)
    masses = [inertia.mass for inertia in robot.model.inertias]
    assert min(masses) >= 0 and np.isfinite(masses).all()


def test_a_registry_robot_with_a_bad_urdf_names_the_file(tmp_path, monkeypatch):
    import wbc.model.registry as registry

    (tmp_path / "urdf").mkdir()
    (tmp_path / "urdf" / "p.urdf").write_text(two_links("-2"))
    (tmp_path / "p.toml").write_text('name = "p"\nurdf = "p.urdf"\nfloating_base = false\n')
    monkeypatch.setattr(
        registry, "data_dir", lambda kind: tmp_path / "urdf" if kind == "urdf" else tmp_path
    )
    with pytest.raises(ConfigError) as info:
        wbc.load_robot("p", geometry=False)
    assert info.value.key == "arm" and "p.urdf" in info.value.where


def test_xml_that_does_not_parse():
    with pytest.raises(ConfigError, match="not valid XML"):
        check_link_inertias("<robot><link></robot>", "mine")
