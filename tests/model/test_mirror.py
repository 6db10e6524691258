"""Standing on the right foot: the mirror image of the left-foot stance, on every robot."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.analysis.linearization import linearize
from wbc.controllers import momentum_balance
from wbc.model import list_robots, mirror_joint_name, robot_spec
from wbc.model.mirror import mirror_signs

S = np.diag([1.0, -1.0, 1.0])  # reflection across the sagittal plane (world y = 0)
MIRRORED = [n for n in list_robots() if robot_spec(n).mirror_prefixes]


@pytest.fixture(scope="module", params=list_robots())
def robot(request):
    return wbc.load_robot(request.param, geometry=False)


def test_mirror_joint_names():
    assert mirror_joint_name("l_knee", ("l_", "r_")) == "r_knee"
    assert mirror_joint_name("r_knee", ("l_", "r_")) == "l_knee"
    assert mirror_joint_name("torso_roll", ("l_", "r_")) == "torso_roll"
    assert mirror_joint_name("left_hip_roll_joint", ("left_", "right_")) == "right_hip_roll_joint"


def test_mirror_signs_follow_the_axes():
    """G1 declares the same axis on both sides (roll and yaw flip, pitch does not); iCub's URDF
    already mirrors its leg and arm axes (every pair keeps its sign); on both, a joint of the
    sagittal plane maps onto itself, negated when it rolls or yaws."""
    g1 = wbc.load_robot("g1", geometry=False)
    signs = mirror_signs(g1.model, g1.q0, g1.actuated_joints, ("left_", "right_"))
    for joint, s in signs.items():
        expected = 1.0 if ("pitch" in joint or "knee" in joint or "elbow" in joint) else -1.0
        assert s == expected, joint
    icub = wbc.load_robot("icub", geometry=False)
    signs = mirror_signs(icub.model, icub.q0, icub.actuated_joints, ("l_", "r_"))
    for joint, s in signs.items():
        expected = -1.0 if joint in ("torso_roll", "torso_yaw") else 1.0
        assert s == expected, joint


def test_joints_that_are_not_mirror_images_are_refused():
    icub = wbc.load_robot("icub", geometry=False)
    with pytest.raises(wbc.ConfigError, match="not mirror images"):  # pitch axis onto roll
        mirror_signs(icub.model, icub.q0, ["l_hip_pitch"], ("l_hip_pitch", "r_hip_roll"))
    with pytest.raises(wbc.JointNotFound, match="x_knee"):
        mirror_signs(icub.model, icub.q0, ["l_knee"], ("l_", "x_"))


@pytest.mark.parametrize("name", MIRRORED)
def test_right_foot_stance_is_the_mirror_image_of_the_left(name):
    """Forward kinematics, independent of the sign rule: every joint origin seen from the
    stance sole on the right foot is the mirror image of its mirror joint's seen from the left
    sole on the left foot. The models are symmetric to a fraction of a millimetre (measured:
    0.19 mm on iCub, 0.23 mm on G1, from the solver's pull towards a not exactly symmetric
    two-feet stance); one mirrored angle with the wrong sign moves links by centimetres."""
    robot = wbc.load_robot(name, geometry=False)
    prefixes = robot_spec(name).mirror_prefixes
    model = robot.model
    (left,), (right,) = robot.contact_set("left-foot"), robot.contact_set("right-foot")
    dl, dr = model.createData(), model.createData()
    pin.framesForwardKinematics(model, dl, robot.q0_left_foot)
    pin.framesForwardKinematics(model, dr, robot.q0_right_foot)
    sole_l, sole_r = dl.oMf[robot.contact(left).frame_id], dr.oMf[robot.contact(right).frame_id]
    worst = 0.0
    for j in range(1, model.njoints):
        k = model.getJointId(mirror_joint_name(model.names[j], prefixes))
        p_left = sole_l.actInv(dl.oMi[j].translation)
        p_right = sole_r.actInv(dr.oMi[k].translation)
        worst = max(worst, float(np.linalg.norm(p_left - S @ p_right)))
    assert worst < 1e-3


def test_right_foot_stance_loads_flat_with_the_com_over_the_sole(robot):
    """The stance the issue found missing: ``--contacts right-foot`` builds a controller."""
    (right,) = robot.contact_set("right-foot")
    controller = momentum_balance(robot, (right,))
    q = controller.q_desired
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    sole = data.oMf[robot.contact(right).frame_id]
    np.testing.assert_allclose(sole.rotation[2], [0, 0, 1], atol=1e-9)  # flat
    np.testing.assert_allclose(sole.translation[2], 0.0, atol=1e-9)  # on the ground
    com = pin.centerOfMass(robot.model, data, q)
    np.testing.assert_allclose(com[:2], sole.act(robot.contact(right).center)[:2], atol=1e-9)


def test_contact_sets_name_the_declared_feet(robot):
    names = list(robot.contacts)
    assert robot.contact_set("two-feet") == tuple(names)
    assert robot.contact_set("left-foot") == (names[0],)
    assert robot.contact_set("right-foot") == (names[1],)
    with pytest.raises(wbc.exceptions.ChoiceError, match="right-foot"):
        robot.contact_set("right")


def _symmetrized(robot, prefixes):
    """``robot`` with each body's mass distribution averaged with its mirror body's (world
    frame at the two-feet stance, mirrored across y = 0): an inertially symmetric model."""
    model = pin.Model(robot.model)
    data = model.createData()
    pin.forwardKinematics(model, data, robot.q0)
    inertias = {}
    for j in range(1, model.njoints):
        k = model.getJointId(mirror_joint_name(model.names[j], prefixes))
        rj, rk = data.oMi[j].rotation, data.oMi[k].rotation
        inertia_j = rj @ model.inertias[j].inertia @ rj.T
        inertia_k = rk @ model.inertias[k].inertia @ rk.T
        lever = 0.5 * (data.oMi[j].act(model.inertias[j].lever))
        lever += 0.5 * S @ data.oMi[k].act(model.inertias[k].lever)
        inertia = pin.Inertia(model.inertias[j])
        inertia.inertia = rj.T @ (0.5 * (inertia_j + S @ inertia_k @ S)) @ rj
        inertia.lever = rj.T @ (lever - data.oMi[j].translation)
        inertias[j] = inertia
    for j, inertia in inertias.items():
        model.inertias[j] = inertia
    fields = {name: getattr(robot, name) for name in robot.__dataclass_fields__}
    fields["model"] = model
    return wbc.model.Robot(**fields)


def _spectrum(robot, contact):
    # step 1e-4, not linearize's 1e-6: see FD_STEP in tests/analysis/test_linearization_analytic.py
    controller = momentum_balance(robot, (contact,), law="default")
    ev = linearize(controller, eps=1e-4).eigenvalues
    return np.sort(ev.real)[::-1]


@pytest.mark.parametrize("name, symmetrize", [("g1", False), ("icub", True)])
def test_right_foot_spectrum_matches_the_left(name, symmetrize):
    """By symmetry the linearized closed loop on the right foot has the left foot's spectrum.

    The models are not exactly symmetric, and the measured gaps say where it comes from:
    * iCub: the real-part gap is 0.46 1/s on the slowest pair (max Re λ −1.509 on the left
      foot, −1.047 on the right) because icub_reduced.urdf gives the right leg's links zero
      rotational inertia (the left leg's are 5e-4 to 7e-3 kg·m²). With every body's mass
      distribution averaged with its mirror body's the gap falls to 0.013 1/s;
    * G1, inertially symmetric as shipped: 4e-4 1/s (max Re λ −2.2329 and −2.2325).
    The 0.013 1/s left on iCub is the kinematic asymmetry (the stances mirror each other to
    0.2 mm, 0.02°) amplified by the eigenvalues' sensitivity; 0.03 1/s is 2.3× that (the
    mirror map itself is guarded by forward kinematics above). With linearize's default step
    1e-6 G1's gap was 0.011 1/s, all of it finite-difference round-off splitting a double root
    (its rightmost eigenvalues are critically damped pairs): their last bits, not the robot's
    symmetry, then set the gap. iCub's is the same to 2e-4 at either step and on any BLAS.
    """
    robot = wbc.load_robot(name, geometry=False)
    if symmetrize:
        robot = _symmetrized(robot, robot_spec(name).mirror_prefixes)
    (left,), (right,) = robot.contact_set("left-foot"), robot.contact_set("right-foot")
    ev_left, ev_right = _spectrum(robot, left), _spectrum(robot, right)
    assert ev_left[0] < 0 and ev_right[0] < 0
    np.testing.assert_allclose(ev_right, ev_left, atol=0.03)


def test_icub_right_foot_is_stable_with_the_real_model():
    """The shipped (asymmetric) iCub: the default law is stable on either foot."""
    icub = wbc.load_robot("icub", geometry=False)
    for which in ("left-foot", "right-foot"):
        assert _spectrum(icub, icub.contact_set(which)[0])[0] < -0.5


def test_a_joint_locked_on_one_side_keeps_its_mirror_at_the_standing_value():
    """Locking r_elbow drops it from the mirrored posture (it once had no joint to go to)."""
    icub = wbc.load_robot("icub", locked_joints=["r_elbow"], geometry=False)
    assert "r_elbow" not in icub.actuated_joints
    q = icub.q0_right_foot
    angles = dict(zip(icub.actuated_joints, icub.joint_positions(q), strict=True))
    full = wbc.load_robot("icub", geometry=False)
    q_full = full.joint_positions(full.q0_right_foot)
    full_angles = dict(zip(full.actuated_joints, q_full, strict=True))
    # with r_elbow free, l_elbow takes r_elbow's left-foot 45°; locked, it keeps its standing
    # value
    assert abs(angles["l_elbow"] - full_angles["l_elbow"]) > np.deg2rad(5)
