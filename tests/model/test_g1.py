"""Unitree G1 as declared in robots/g1.toml: soles from the collision geometry, limits, stances."""

import xml.etree.ElementTree as ET

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.analysis.linearization import linearize
from wbc.controllers import momentum_balance
from wbc.model import robot_spec


@pytest.fixture(scope="module")
def g1():
    return wbc.load_robot("g1", geometry=True)


def test_g1_is_the_29_dof_model_without_hands(g1):
    assert g1.na == 29 and g1.nv == 35
    assert not any("hand" in j for j in g1.actuated_joints)
    assert g1.mass == pytest.approx(33.34, abs=0.01)


def test_torque_limits_are_the_urdf_efforts(g1):
    """Read independently from the URDF's <limit effort=...> attributes."""
    root = ET.parse(robot_spec("g1").urdf_path).getroot()
    effort = {
        j.get("name"): float(j.find("limit").get("effort"))
        for j in root.iter("joint")
        if j.get("type") == "revolute"
    }
    np.testing.assert_array_equal(g1.torque_limits, [effort[j] for j in g1.actuated_joints])


def test_standing_posture_has_the_knees_bent(g1):
    angles = dict(zip(g1.actuated_joints, np.rad2deg(g1.joint_positions(g1.q0)), strict=True))
    for side in ("left", "right"):
        assert angles[f"{side}_knee_joint"] > 15.0  # the declared 17.2° made exact: 18.4°


def _sphere_bottoms_in_sole_frame(robot, contact):
    """Lowest points of the collision spheres of the sole's link, in the sole frame [m]."""
    model, geom = robot.model, robot.collision_model
    data, gdata = model.createData(), geom.createData()
    pin.framesForwardKinematics(model, data, robot.q0)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    sole = data.oMf[contact.frame_id]
    body = model.frames[contact.frame_id].parentJoint
    points = []
    for i, obj in enumerate(geom.geometryObjects):
        if obj.parentJoint != body:
            continue
        assert isinstance(obj.geometry, pin.hppfcl.Sphere), obj.name  # G1's feet: spheres
        centre = sole.actInv(gdata.oMg[i].translation)
        down = sole.rotation.T @ np.array([0.0, 0.0, -1.0])  # world down, in the sole frame
        points.append(centre + obj.geometry.radius * down)
    return np.array(points)


@pytest.mark.parametrize("side", ["left_sole", "right_sole"])
def test_sole_rectangle_is_the_collision_footprint(g1, side):
    """The foot collision spheres (through Pinocchio's GeometryModel) touch the sole plane,
    and the declared rectangle is the largest one inside their footprint: x from heel to toe,
    y the narrower (heel) pair's half-width."""
    contact = g1.contact(side)
    bottoms = _sphere_bottoms_in_sole_frame(g1, contact)
    assert len(bottoms) == 4
    np.testing.assert_allclose(bottoms[:, 2], 0.0, atol=1e-9)  # the sole plane, z = 0
    xs = np.unique(np.round(bottoms[:, 0], 9))
    assert contact.x_range == pytest.approx((xs.min(), xs.max()), abs=1e-9)
    half_widths = [np.abs(bottoms[np.isclose(bottoms[:, 0], x), 1]).min() for x in xs]
    width = min(half_widths)
    assert contact.y_range == pytest.approx((-width, width), abs=1e-9)
    # every corner of the rectangle lies in the footprint's convex hull (a support polygon)
    from scipy.spatial import Delaunay

    hull = Delaunay(bottoms[:, :2])
    assert np.all(hull.find_simplex(contact.corners()[:, :2], tol=1e-12) >= 0)


@pytest.mark.parametrize("which", ["two-feet", "left-foot", "right-foot"])
def test_default_law_is_stable_in_every_stance(g1, which):
    """Measured max Re λ: −2.176 (two feet), −2.231 (left), −2.225 (right) 1/s."""
    controller = momentum_balance(g1, g1.contact_set(which), law="default")
    assert linearize(controller).max_real < -1.0
