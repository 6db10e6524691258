"""The robot registry is consistent and its robots stand as declared."""

import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.model import list_robots, robot_spec
from wbc.model.loading import build_robot


@pytest.fixture(scope="module", params=list_robots())
def robot(request):
    return wbc.load_robot(request.param, geometry=False)


def test_registry_lists_declared_robots():
    assert {"g1", "icub", "talos"} <= set(list_robots())


@pytest.mark.parametrize("name", list_robots())
def test_every_declared_file_and_frame_exists(name):
    spec = robot_spec(name)
    assert spec.urdf_path.is_file()
    if spec.srdf:
        assert spec.srdf_path.is_file()
    model = pin.buildModelFromUrdf(str(spec.urdf_path))
    for joint in spec.locked_joints:
        assert model.existJointName(joint), joint
    for frame in spec.frames:  # declared frames hang on URDF links and are new
        assert model.existBodyName(frame.parent), frame.parent
        assert not model.existFrame(frame.name), frame.name
    declared = {f.name for f in spec.frames}
    for joint in [*spec.one_foot_posture_deg, *spec.standing_posture_deg]:
        assert model.existJointName(joint), joint
    for contact in spec.contacts:
        assert model.existFrame(contact.frame) or contact.frame in declared, contact.frame
        assert contact.x[0] < contact.x[1] and contact.y[0] < contact.y[1]
        assert contact.friction > 0 and contact.torsional_friction >= 0
        if contact.mesh:
            assert spec.resolve(contact.mesh).is_file()


def test_icub_is_the_papers_23_dof_model():
    robot = wbc.load_robot("icub", geometry=False)
    assert robot.nv == 29 and robot.na == 23
    assert not any("wrist" in j for j in robot.actuated_joints)
    assert robot.torque_limits.shape == (23,) and np.all(robot.torque_limits > 0)


def _sole_state(robot, q):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    com = pin.centerOfMass(robot.model, data, q)
    return data, com


def _cross2(a, b):
    return a[0] * b[1] - a[1] * b[0]


def _inside_convex_polygon(point, corners):
    """Point-in-polygon for counter-clockwise convex corners (n, 2)."""
    n = len(corners)
    for i in range(n):
        a, b = corners[i], corners[(i + 1) % n]
        if _cross2(b - a, point - a) < 0:
            return False
    return True


def _convex_hull(points):
    pts = sorted(map(tuple, points))
    lower, upper = [], []
    for p in pts:
        while (
            len(lower) >= 2
            and _cross2(np.subtract(lower[-1], lower[-2]), np.subtract(p, lower[-2])) <= 0
        ):
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while (
            len(upper) >= 2
            and _cross2(np.subtract(upper[-1], upper[-2]), np.subtract(p, upper[-2])) <= 0
        ):
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def test_standing_configuration_soles_flat_and_com_inside(robot):
    data, com = _sole_state(robot, robot.q0)
    corners = []
    for contact in robot.contacts.values():
        placement = data.oMf[contact.frame_id]
        world = contact.corners() @ placement.rotation.T + placement.translation
        np.testing.assert_allclose(world[:, 2], 0.0, atol=1e-6)
        corners.append(world[:, :2])
    hull = _convex_hull(np.vstack(corners))
    assert _inside_convex_polygon(com[:2], hull)
    assert com[2] > 0.3


def _one_foot_residual(robot, q):
    """Tasks of the one-foot configuration: left sole flat at z = 0, CoM over its centre."""
    left = next(iter(robot.contacts.values()))
    data, com = _sole_state(robot, q)
    placement = data.oMf[left.frame_id]
    centre = placement.act(left.center)
    rot = placement.rotation
    return np.array([rot[2, 0], rot[2, 1], placement.translation[2], *(com[:2] - centre[:2])])


def test_one_foot_configuration(robot):
    """On either foot: that sole flat on z = 0, the CoM over its centre, the other foot off the
    ground (where the posture puts it, or both soles flat with the declared lift)."""
    spec = robot_spec(robot.name)
    assert set(robot.q0_one_foot) == set(robot.contacts)
    assert robot.q0_left_foot is robot.q0_one_foot[next(iter(robot.contacts))]
    for which in ("left-foot", "right-foot"):
        (stance_name,) = robot.contact_set(which)
        stance = robot.contact(stance_name)
        swing = next(c for c in robot.contacts.values() if c.name != stance_name)
        q = robot.standing_configuration((stance_name,))
        data, com = _sole_state(robot, q)
        ps, pw = data.oMf[stance.frame_id], data.oMf[swing.frame_id]
        sole = stance.corners() @ ps.rotation.T + ps.translation
        np.testing.assert_allclose(sole[:, 2], 0, atol=1e-6)
        lifted = swing.corners() @ pw.rotation.T + pw.translation
        if spec.one_foot_posture_deg:  # the swing foot is where the posture puts it
            assert lifted[:, 2].min() > 0.01
        else:
            np.testing.assert_allclose(lifted[:, 2], spec.swing_foot_lift, atol=1e-6)
        assert _inside_convex_polygon(com[:2], sole[:, :2])
        np.testing.assert_allclose(com[:2], ps.act(stance.center)[:2], atol=1e-6)


def test_one_foot_configuration_is_the_closest_to_the_declared_posture():
    """iCub's one-foot posture is declared (the paper's setup): the configuration is the
    point of the task manifold nearest to it, so the offset to the declared posture is
    orthogonal to every motion that keeps the tasks (null space of the task Jacobian, taken
    by finite differences on the manifold)."""
    robot = wbc.load_robot("icub", geometry=False)
    model, q = robot.model, robot.q0_left_foot
    posture = robot_spec("icub").one_foot_posture_deg
    q_ref = robot.q0.copy()  # the loader's reference: the two-feet stance with the posture
    for joint, angle in posture.items():
        q_ref[model.joints[model.getJointId(joint)].idx_q] = np.deg2rad(angle)
    eps = 1e-6
    jac = np.column_stack(
        [
            (
                _one_foot_residual(robot, pin.integrate(model, q, eps * e))
                - _one_foot_residual(robot, pin.integrate(model, q, -eps * e))
            )
            / (2 * eps)
            for e in np.eye(model.nv)
        ]
    )
    _, sv, vt = np.linalg.svd(jac)
    null = vt[np.sum(sv > 1e-9) :].T
    offset = pin.difference(model, q, q_ref)
    assert np.abs(offset[6:]).max() > np.deg2rad(2)  # the tasks did move the posture...
    assert np.linalg.norm(null.T @ offset) < 1e-5 * np.linalg.norm(offset)  # ...along normals


@pytest.mark.parametrize(
    "posture, error, match",
    [
        (  # a straight swing leg under an upright pelvis
            {"r_knee": 0.0, "r_hip_pitch": 0.0, "r_hip_roll": 0.0, "l_hip_roll": 0.0},
            wbc.ConfigError,
            "lowest corner of 'r_sole'",
        ),
        ({"no_such_joint": 0.0}, wbc.JointNotFound, "no_such_joint"),
        ({"r_knee": float("nan")}, wbc.ConfigError, "r_knee"),
    ],
)
def test_bad_one_foot_posture_is_refused(posture, error, match):
    spec = robot_spec("icub")
    with pytest.raises(error, match=match):
        build_robot(
            spec.urdf_path.read_text(),
            name="icub",
            floating_base=True,
            contacts=spec.contacts,
            locked_joints=spec.locked_joints,
            srdf=spec.srdf_path,
            standing_state=spec.standing_state,
            package_dirs=spec.package_dirs,
            geometry=False,
            one_foot_posture=posture,
        )


def _collada_vertices(path):
    root = ET.parse(path).getroot()
    ns = root.tag.split("}")[0] + "}"
    up = root.find(f"{ns}asset/{ns}up_axis")
    arrays = [
        np.array(e.text.split(), float).reshape(-1, 3)
        for e in root.iter(f"{ns}float_array")
        if "position" in e.get("id", "")
    ]
    pts = np.vstack(arrays)
    if up is not None and up.text.strip() == "Y_UP":
        pts = pts @ np.array([[1, 0, 0], [0, 0, -1], [0, 1, 0.0]]).T
    return pts


def test_icub_sole_rectangles_match_the_foot_meshes():
    """The declared rectangles are the measured bottom of the collision meshes (±2 mm)."""
    spec = robot_spec("icub")
    robot = wbc.load_robot("icub", geometry=True)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    geom_data = robot.collision_model.createData()
    pin.updateGeometryPlacements(robot.model, data, robot.collision_model, geom_data)
    for declared in spec.contacts:
        contact = robot.contact(declared.name)
        mesh = spec.resolve(declared.mesh)
        index = next(
            i
            for i, g in enumerate(robot.collision_model.geometryObjects)
            if g.meshPath.endswith(mesh.name)
        )
        local = _collada_vertices(mesh)
        world = local @ geom_data.oMg[index].rotation.T + geom_data.oMg[index].translation
        sole = data.oMf[contact.frame_id]
        in_sole = (world - sole.translation) @ sole.rotation
        assert abs(in_sole[:, 2].min()) < 1e-3  # the sole plane is the mesh's bottom
        np.testing.assert_allclose(in_sole[:, 0].min(), contact.x_range[0], atol=2e-3)
        np.testing.assert_allclose(in_sole[:, 0].max(), contact.x_range[1], atol=2e-3)
        np.testing.assert_allclose(in_sole[:, 1].min(), contact.y_range[0], atol=2e-3)
        np.testing.assert_allclose(in_sole[:, 1].max(), contact.y_range[1], atol=2e-3)


@pytest.mark.parametrize("name", list_robots())
def test_geometry_is_loaded_for_visualization(name):
    robot = wbc.load_robot(name)
    assert robot.visual_model.ngeoms > 10
    # primitives (boxes, cylinders) carry their kind as meshPath; meshes a file path
    objects = robot.visual_model.geometryObjects
    meshes = [g.meshPath for g in objects if isinstance(g.geometry, pin.hppfcl.BVHModelBase)]
    assert meshes and all(Path(m).is_file() for m in meshes)


# ---------------------------------------------------------------- bad input
def test_unknown_robot_lists_choices():
    with pytest.raises(wbc.RobotNotFound) as err:
        wbc.load_robot("icbu")
    assert "icub" in str(err.value) and "icbu" in str(err.value)
    assert isinstance(err.value, wbc.WbcError)


def test_unknown_locked_joint():
    with pytest.raises(wbc.JointNotFound, match="l_knees") as err:
        wbc.load_robot("icub", locked_joints=["l_knees"], geometry=False)
    assert "l_knee" in err.value.available


def test_extra_locked_joint_reduces_the_model():
    robot = wbc.load_robot("icub", locked_joints=["torso_yaw"], geometry=False)
    assert robot.nv == 28 and "torso_yaw" not in robot.actuated_joints


def test_unknown_contact_frame():
    spec = robot_spec("icub")
    bad = wbc.model.ContactSpec("foot", "l_sol", (0, 1), (0, 1), 0.5, 0.0)
    with pytest.raises(wbc.FrameNotFound, match="l_sol") as err:
        build_robot(
            spec.urdf_path.read_text(),
            name="x",
            floating_base=True,
            contacts=[bad],
            geometry=False,
        )
    assert "l_sole" in err.value.available


def test_missing_urdf(tmp_path, monkeypatch):
    (tmp_path / "ghost.toml").write_text('name = "ghost"\nurdf = "ghost.urdf"\n')
    import wbc.model.registry as registry

    monkeypatch.setattr(registry, "data_dir", lambda name: tmp_path)
    with pytest.raises(wbc.ResourceNotFound, match=r"ghost\.urdf"):
        wbc.load_robot("ghost")


def test_registry_file_with_unknown_key(tmp_path, monkeypatch):
    (tmp_path / "typo.toml").write_text('name = "typo"\nurdf = "x.urdf"\nfloting_base = true\n')
    import wbc.model.registry as registry

    monkeypatch.setattr(registry, "data_dir", lambda name: tmp_path)
    with pytest.raises(wbc.ConfigError, match="floting_base"):
        robot_spec("typo")


@pytest.mark.parametrize(
    "text,match",
    [
        ("swing_foot_lift = 0.03\n[one_foot_posture_deg]\nl_knee = -20.0\n", "not both"),
        ('[one_foot_posture_deg]\nl_knee = "bent"\n', "one_foot_posture_deg"),
        ("[one_foot_posture_deg]\nl_knee = nan\n", "l_knee: expected a finite number"),
    ],
)
def test_registry_one_foot_posture_is_validated(tmp_path, monkeypatch, text, match):
    (tmp_path / "bad.toml").write_text('name = "bad"\nurdf = "x.urdf"\n' + text)
    import wbc.model.registry as registry

    monkeypatch.setattr(registry, "data_dir", lambda name: tmp_path)
    with pytest.raises(wbc.ConfigError, match=match):
        robot_spec("bad")


@pytest.mark.parametrize(
    "text,match",
    [
        ('mirror_prefixes = ["l_"]\n', "mirror_prefixes"),
        ('mirror_prefixes = ["l_", "l_"]\n', "mirror_prefixes"),
        ("[standing_posture_deg]\nl_knee = inf\n", "l_knee: expected a finite number"),
        ("[frames.sole]\nxyz = [0, 0, 0]\n", r"\[frames.sole\] parent: missing required key"),
        ('[frames.sole]\nparent = "foot"\nxyz = [0, 0]\n', "xyz: expected a list of 3 numbers"),
        ('[frames.sole]\nparent = "foot"\nxyz = [0, 0, nan]\n', "xyz: expected a finite"),
        ('[frames.sole]\nparent = "foot"\nrpy = "up"\n', "rpy: expected a list of 3 numbers"),
        ('[frames.sole]\nparent = "foot"\norigin = [0, 0, 0]\n', "unknown key 'origin'"),
        ("[frames.sole]\nparent = 3\n", "parent: expected a string"),
        ("frames = 3\n", "frames: expected a table"),
    ],
)
def test_registry_frames_and_postures_are_validated(tmp_path, monkeypatch, text, match):
    (tmp_path / "bad.toml").write_text('name = "bad"\nurdf = "x.urdf"\n' + text)
    import wbc.model.registry as registry

    monkeypatch.setattr(registry, "data_dir", lambda name: tmp_path)
    with pytest.raises(wbc.ConfigError, match=match):
        robot_spec("bad")


@pytest.mark.parametrize(
    "frame, error, match",
    [
        (wbc.model.FrameSpec("sole", "no_such_link"), wbc.exceptions.LinkNotFound, "no_such"),
        (wbc.model.FrameSpec("l_sole", "l_ankle_2"), wbc.ConfigError, "exists in the URDF"),
    ],
)
def test_bad_declared_frame_is_refused(frame, error, match):
    spec = robot_spec("icub")
    with pytest.raises(error, match=match):
        build_robot(
            spec.urdf_path.read_text(), name="icub", floating_base=True, frames=[frame],
            geometry=False,
        )  # fmt: skip


def test_declared_frame_is_placed_on_its_link():
    """G1's sole frames: 35 mm under the ankle roll link's origin, axes parallel to it."""
    robot = wbc.load_robot("g1", geometry=False)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    for side in ("left", "right"):
        link = data.oMf[robot.frame_id(f"{side}_ankle_roll_link")]
        sole = data.oMf[robot.frame_id(f"{side}_sole")]
        offset = link.actInv(sole)
        np.testing.assert_allclose(offset.translation, [0, 0, -0.035], atol=1e-12)
        np.testing.assert_allclose(offset.rotation, np.eye(3), atol=1e-12)


def test_nan_state_is_rejected():
    robot = wbc.load_robot("icub", geometry=False)
    q = robot.q0.copy()
    q[10] = np.nan
    with pytest.raises(wbc.InvalidState, match="finite"):
        robot.check_state(q)
    with pytest.raises(wbc.InvalidState, match="shape"):
        robot.check_state(q[:5])


def test_missing_mesh_is_reported_with_its_path():
    urdf = """<robot name="m"><link name="a"><visual><geometry>
      <mesh filename="package://example-robot-data/robots/none/ghost.dae"/></geometry></visual>
      <inertial><mass value="1"/><inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/>
      </inertial></link></robot>"""
    with pytest.raises(wbc.ResourceNotFound, match="ghost"):
        build_robot(urdf, name="m", floating_base=False, package_dirs=["/nonexistent"])


# ---------------------------------------------------------------- names are not paths
@pytest.mark.parametrize(
    "name",
    ["../robots/icub", "./icub", "robots/icub", "icub.toml", "/tmp/icub", "", 5],
)
def test_a_robot_name_is_a_registry_key_never_a_path(name):
    """``load_robot("../robots/icub")`` used to read robots/../robots/icub.toml."""
    with pytest.raises(wbc.RobotNotFound) as info:
        wbc.load_robot(name, geometry=False)
    assert "icub" in info.value.available


def test_a_declaration_file_needs_the_path_argument(tmp_path):
    source = Path(robot_spec("icub").file)
    copy = tmp_path / "my_icub.toml"
    copy.write_text(source.read_text().replace('name = "icub"', 'name = "my_icub"'))
    robot = wbc.load_robot(path=copy, geometry=False)
    reference = wbc.load_robot("icub", geometry=False)
    assert robot.name == "my_icub" and robot.nv == reference.nv
    np.testing.assert_array_equal(robot.q0, reference.q0)
    with pytest.raises(wbc.InvalidParameter):
        wbc.load_robot("icub", path=copy)
    with pytest.raises(wbc.InvalidParameter):
        wbc.load_robot()


@pytest.mark.parametrize(
    ("old", "new", "key"),
    [
        ("floating_base = true", "floating_base = 1", "floating_base"),
        ("friction = 0.3333", 'friction = "high"', "friction"),
        ("friction = 0.3333", "friction = -0.1", "friction"),
        ("x = [-0.029, 0.127]", "x = [-0.029]", "x"),
        ("x = [-0.029, 0.127]", 'x = ["a", 0.127]', "x"),
        ("torsional_friction = 0.0133", "torsional_friction = nan", "torsional_friction"),
        ('frame = "l_sole"', "frame = 3", "frame"),
        ('"r_wrist_prosup", "r_wrist_pitch", "r_wrist_yaw",', "3,", "locked_joints"),
        ("torso_pitch = -10.0", 'torso_pitch = "-10"', "torso_pitch"),
        ('l_sole = "l_leg"', "l_sole = 1", "l_sole"),
        ('urdf = "', 'urdfs = "', "urdfs"),
        ("[contacts.l_sole]", "[contacts.l_sole]\nmass = 1", "mass"),
    ],
)
def test_a_bad_declaration_names_the_file_line_and_key(tmp_path, old, new, key):
    text = Path(robot_spec("icub").file).read_text()
    assert old in text
    path = tmp_path / "bad.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(wbc.ConfigError) as info:
        wbc.load_robot(path=path, geometry=False)
    assert info.value.key == key and info.value.where.startswith(f"{path}:")
