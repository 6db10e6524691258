"""Lumped flexible links, series-elastic joints and the URDF they are written to."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

import wbc
import wbc.analysis
from wbc.exceptions import InvalidParameter, JointNotFound, LinkNotFound
from wbc.model.elastic import (
    Beam,
    ElasticParams,
    FlexibleLink,
    SeriesElastic,
    add_elasticity,
    cantilever,
    cantilever_urdf,
    flexible_arm_urdf,
    read_annotations,
    write_annotations,
)
from wbc.model.urdf import urdf_differences
from wbc.resources import urdf_path

L, EI, RHO_A = 1.0, 2.0, 0.5


def full_mass_matrix(model: pin.Model, q: np.ndarray) -> np.ndarray:
    m = pin.crba(model, model.createData(), q)
    return np.triu(m) + np.triu(m, 1).T


# ----------------------------------------------------------------------------- statics
def tip_deflection(robot: wbc.Robot, force: float) -> float:
    """Solve K θ = J(θ)ᵀ F (gravity off) by fixed-point iteration; return the tip's y [m]."""
    model = robot.model
    data = model.createData()
    tip = robot.frame_id("beam_tip")
    f = np.array([0.0, force, 0.0])
    q = robot.q0.copy()
    for _ in range(50):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        jac = pin.getFrameJacobian(model, data, tip, pin.LOCAL_WORLD_ALIGNED)[:3]
        q_new = robot.rest + (jac[:, robot.elastic_v].T @ f) / robot.stiffness
        if np.max(np.abs(q_new - q)) < 1e-15:
            break
        q = q_new
    pin.framesForwardKinematics(model, data, q)
    return float(data.oMf[tip].translation[1])


def test_static_tip_deflection_converges_to_beam_theory() -> None:
    force = 1e-4  # [N]: deflection 1.7e-5 L, linear range
    exact = force * L**3 / (3 * EI)
    sizes = [2, 4, 8, 16, 32]
    errors = [abs(tip_deflection(cantilever(Beam(L, EI, RHO_A), n), force) - exact) / exact
              for n in sizes]  # fmt: skip
    slope = np.polyfit(np.log(sizes), np.log(errors), 1)[0]
    assert -2.2 < slope < -1.8
    assert errors[2] < 0.005
    # Midpoint rule: Σ (j − ½)² = N³/3 − N/12, so the deflection is exact·(1 − 1/(4N²)).
    np.testing.assert_allclose(errors, [1 / (4 * n**2) for n in sizes], rtol=1e-5)
    assert np.all(np.diff(errors) < 0)


def test_mass_matrix_matches_hand_assembled_chain() -> None:
    """Straight beam: M_ij = Σ_{b ≥ max(i, j)} m_b (x_b − s_i)(x_b − s_j) + I_b."""
    n, m_tip, i_tip = 5, 0.3, 2e-3
    robot = cantilever(Beam(L, EI, RHO_A, tip_mass=m_tip, tip_inertia=i_tip), n)
    h = L / n
    s = (np.arange(n) + 0.5) * h
    expected = np.zeros((n, n))
    for b in range(n):
        end = s[b + 1] if b + 1 < n else L
        length = end - s[b]
        pieces = [(RHO_A * length, 0.5 * (s[b] + end), RHO_A * length**3 / 12)]
        if b == n - 1:
            pieces.append((m_tip, L, i_tip))
        for m, x, inertia in pieces:
            r = x - s[: b + 1]
            expected[: b + 1, : b + 1] += m * np.outer(r, r) + inertia
    np.testing.assert_allclose(full_mass_matrix(robot.model, robot.q0), expected, atol=1e-14)


# ---------------------------------------------------------------------- URDF round trips
def test_flexible_arm_round_trip() -> None:
    e, rho, w, t, n = 210e9, 7850.0, 0.02, 0.002, 8
    urdf = flexible_arm_urdf()
    model = pin.buildModelFromXML(urdf)
    assert model.nv == 1 + n
    assert model.names[1] == "hub"
    total = sum(inertia.mass for inertia in model.inertias)
    assert total == pytest.approx(1.0 + rho * w * t * L + 0.3, rel=1e-14)
    params = read_annotations(urdf)
    assert list(params) == [f"arm_flex{i}_bend" for i in range(1, n + 1)]
    k = n * e * w * t**3 / 12 / L
    for p in params.values():
        assert p.stiffness == pytest.approx(k, rel=1e-14)
        assert p.rest == 0.0
    robot = wbc.model.build_robot(urdf, name="arm", floating_base=False, geometry=True)
    assert robot.actuated_joints == ("hub",)
    assert robot.torque_limits.tolist() == [10.0]
    # Damping ratio 1 % on the first mode with the hub clamped (the Rayleigh β definition).
    zeta = wbc.analysis.modal_analysis(robot, 1).damping_ratios[0]
    assert zeta == pytest.approx(0.01, rel=1e-9)
    # The hub turns about world z and the strip bends about world z: gravity does not load it.
    g = pin.computeGeneralizedGravity(robot.model, robot.model.createData(), robot.q0)
    np.testing.assert_allclose(g, 0.0, atol=1e-12)


def test_shipped_flexible_arm_is_the_generated_one() -> None:
    """The shipped file is what the generator writes here, number by number.

    Its damping goes through an eigen-decomposition (the first mode's rate), whose last bits
    differ between machines (…74259 here, …74227 elsewhere). The generator writes 12
    significant digits, so such a difference changes the text only when the value lies within
    a few ulps of a rounding boundary, and then by one unit of the 12th digit: the numbers are
    compared parsed, at COMPARISON_RTOL = 2e-11 (two such units), which a change of the model
    itself (a mass, a length, a stiffness: all far above 1e-11) still fails.
    """
    shipped = urdf_path("flexible_arm.urdf").read_text()
    assert urdf_differences(shipped, flexible_arm_urdf()) == []
    # and the comparison sees a last-digit change of the model, beyond the rounding
    nudged = flexible_arm_urdf(damping_ratio=0.01 * (1 + 1e-9))
    assert any("damping" in line for line in urdf_differences(shipped, nudged))


def test_cantilever_with_two_axes_and_torsion_round_trip() -> None:
    beam = Beam.rectangular(0.5, 0.03, 0.003, 70e9, 2700.0, shear_modulus=26e9, both_axes=True,
                            tip_mass=0.05, rayleigh_beta=1e-3)  # fmt: skip
    n = 4
    urdf = cantilever_urdf(beam, n)
    model = pin.buildModelFromXML(urdf)
    assert model.nv == 3 * n
    total = sum(inertia.mass for inertia in model.inertias)
    assert total == pytest.approx(2700.0 * 0.03 * 0.003 * 0.5 + 0.05, rel=1e-14)
    params = read_annotations(urdf)
    ei_z, ei_y = 70e9 * 0.03 * 0.003**3 / 12, 70e9 * 0.003 * 0.03**3 / 12
    a = 0.003 / 0.03
    gj = 26e9 * 0.03 * 0.003**3 * (1 / 3 - 0.21 * a * (1 - a**4 / 12))
    for i in range(1, n + 1):
        for tag, modulus in (("bend", ei_z), ("bend2", ei_y), ("twist", gj)):
            p = params[f"beam_flex{i}_{tag}"]
            assert p.stiffness == pytest.approx(n * modulus / 0.5, rel=1e-12)
            assert p.damping == pytest.approx(1e-3 * p.stiffness, rel=1e-12)
    robot = cantilever(beam, n)
    m = full_mass_matrix(robot.model, robot.q0)
    assert np.linalg.eigvalsh(m).min() > 0


def test_annotations_round_trip_and_replace() -> None:
    urdf = '<robot name="r"><link name="a"/></robot>'
    params = {"j1": ElasticParams(12.5, 0.25, 0.1), "j2": ElasticParams(3.0)}
    text = write_annotations(urdf, params)
    assert read_annotations(text) == params
    text = write_annotations(text, {"j1": ElasticParams(1.0)})
    assert read_annotations(text) == {"j2": params["j2"], "j1": ElasticParams(1.0)}


# ------------------------------------------------------------------------ iCub additions
@pytest.fixture(scope="module")
def icub_rigid() -> wbc.Robot:
    return wbc.load_robot("icub", geometry=False)


def ankles(stiffness: float, **kw: float) -> list[SeriesElastic]:
    return [SeriesElastic(f"{s}_ankle_pitch", stiffness=stiffness, **kw) for s in "lr"]


def rigid_coordinates(rigid: wbc.Robot, elastic: wbc.Robot) -> np.ndarray:
    """Velocity indices of ``elastic`` that correspond to ``rigid``'s, in rigid's order."""
    idx = list(range(6))
    for jid in range(2, rigid.model.njoints):
        idx.append(elastic.model.joints[elastic.joint_id(rigid.model.names[jid])].idx_v)
    return np.array(idx)


def test_icub_series_elastic_ankles(icub_rigid: wbc.Robot) -> None:
    robot = wbc.load_robot("icub", elastic=ankles(5000.0), geometry=False)
    assert (robot.nv, robot.na) == (31, 23)
    assert [e.name for e in robot.elastic_joints] == [
        "l_ankle_pitch_elastic",
        "r_ankle_pitch_elastic",
    ]
    assert set(robot.actuated_joints) == set(icub_rigid.actuated_joints)
    assert robot.mass == pytest.approx(icub_rigid.mass, rel=1e-14)
    # Standing configuration still valid: same soles and CoM as the rigid robot.
    d_el, d_rig = robot.model.createData(), icub_rigid.model.createData()
    pin.framesForwardKinematics(robot.model, d_el, robot.q0)
    pin.framesForwardKinematics(icub_rigid.model, d_rig, icub_rigid.q0)
    for sole in ("l_sole", "r_sole"):
        placement = d_el.oMf[robot.frame_id(sole)]
        assert abs(placement.translation[2]) < 1e-9
        np.testing.assert_allclose(placement.rotation[:, 2], [0, 0, 1], atol=1e-9)
        np.testing.assert_allclose(
            placement.homogeneous, d_rig.oMf[icub_rigid.frame_id(sole)].homogeneous, atol=1e-9
        )
    np.testing.assert_allclose(
        pin.centerOfMass(robot.model, d_el, robot.q0),
        pin.centerOfMass(icub_rigid.model, d_rig, icub_rigid.q0),
        atol=1e-12,
    )
    m = full_mass_matrix(robot.model, robot.q0)
    assert np.linalg.eigvalsh(m).min() > 0  # the rotor bodies keep M positive definite


def test_icub_series_elastic_converges_to_rigid(icub_rigid: wbc.Robot) -> None:
    """Static sag under gravity: k (q_e − rest) = −g_e(q) gives δ ~ 1/k, so g → g_rigid."""
    g_rigid = pin.computeGeneralizedGravity(
        icub_rigid.model, icub_rigid.model.createData(), icub_rigid.q0
    )
    errors = []
    for k in (1e3, 1e4, 1e5):
        robot = wbc.load_robot("icub", elastic=ankles(k, rotor_inertia=1e-9), geometry=False)
        idx = rigid_coordinates(icub_rigid, robot)
        data = robot.model.createData()
        q = robot.q0.copy()
        for _ in range(30):
            g = pin.computeGeneralizedGravity(robot.model, data, q)
            q[robot.elastic_q] = robot.rest - g[robot.elastic_v] / robot.stiffness
        g = pin.computeGeneralizedGravity(robot.model, data, q)
        assert np.max(np.abs(g[robot.elastic_v] + robot.stiffness * (q[robot.elastic_q]))) < 1e-9
        errors.append(np.max(np.abs(g[idx] - g_rigid)))
        if k == 1e5:  # and the mass matrix over the rigid coordinates, rotor inertia → 0
            m = full_mass_matrix(robot.model, robot.q0)[np.ix_(idx, idx)]
            m_rigid = full_mass_matrix(icub_rigid.model, icub_rigid.q0)
            np.testing.assert_allclose(m, m_rigid, atol=1e-8)
    assert errors[0] > 1e-4
    assert errors[1] < errors[0] / 8 and errors[2] < errors[1] / 8


def test_icub_flexible_upper_leg_keeps_mass_and_com(icub_rigid: wbc.Robot) -> None:
    n = 4
    robot = wbc.load_robot("icub", elastic=[FlexibleLink("l_upper_leg", n, EI=80.0)],
                           geometry=False)  # fmt: skip
    assert robot.nv == icub_rigid.nv + n
    assert robot.na == icub_rigid.na
    assert robot.mass == pytest.approx(icub_rigid.mass, rel=1e-14)
    d_el, d_rig = robot.model.createData(), icub_rigid.model.createData()
    # The joint whose body is l_upper_leg: the subtree from it holds the leg below the hip.
    hip = icub_rigid.model.frames[icub_rigid.frame_id("l_upper_leg")].parentJoint
    hip_name = icub_rigid.model.names[hip]
    pin.centerOfMass(icub_rigid.model, d_rig, icub_rigid.q0)
    pin.centerOfMass(robot.model, d_el, robot.q0)
    pin.framesForwardKinematics(robot.model, d_el, robot.q0)
    pin.framesForwardKinematics(icub_rigid.model, d_rig, icub_rigid.q0)
    jid = robot.joint_id(hip_name)
    assert d_el.mass[jid] == pytest.approx(d_rig.mass[hip], rel=1e-14)
    np.testing.assert_allclose(d_el.com[jid], d_rig.com[hip], atol=1e-12)
    np.testing.assert_allclose(d_el.com[0], d_rig.com[0], atol=1e-12)
    # The link alone: its bodies (the hip joint's own body and the flex joints') vs the URDF link.
    flex = [robot.joint_id(f"l_upper_leg_flex{i}_bend") for i in range(1, n + 1)]
    rigid_link = d_rig.oMi[hip].act(icub_rigid.model.inertias[hip])
    pieces = [d_el.oMi[j].act(robot.model.inertias[j]) for j in [jid, *flex]]
    total = pieces[0]
    for piece in pieces[1:]:
        total = total + piece
    assert total.mass == pytest.approx(rigid_link.mass, rel=1e-14)
    np.testing.assert_allclose(total.lever, rigid_link.lever, atol=1e-12)
    # Geometry unchanged at rest: the knee and the sole sit where they did.
    for frame in ("l_lower_leg", "l_sole"):
        np.testing.assert_allclose(
            d_el.oMf[robot.frame_id(frame)].homogeneous,
            d_rig.oMf[icub_rigid.frame_id(frame)].homogeneous,
            atol=1e-12,
        )
    m = full_mass_matrix(robot.model, robot.q0)
    assert np.linalg.eigvalsh(m).min() > 0


def test_flexible_link_with_a_slender_link_keeps_its_inertia() -> None:
    """A link whose transverse inertia exceeds the spread's: composite inertia is exact."""
    urdf = """<robot name="r"><link name="base"/>
      <link name="arm"><inertial><origin xyz="0.3 0.01 0" rpy="0 0 0.3"/><mass value="2"/>
        <inertia ixx="0.01" ixy="0.001" ixz="0" iyy="0.2" iyz="0" izz="0.21"/></inertial></link>
      <link name="hand"><inertial><mass value="0.5"/>
        <inertia ixx="1e-3" ixy="0" ixz="0" iyy="1e-3" iyz="0" izz="1e-3"/></inertial></link>
      <joint name="shoulder" type="revolute"><parent link="base"/><child link="arm"/>
        <axis xyz="0 0 1"/><limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
      <joint name="wrist" type="revolute"><parent link="arm"/><child link="hand"/>
        <origin xyz="0.5 0 0"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>"""
    rigid = pin.buildModelFromXML(urdf)
    flex_urdf = add_elasticity(urdf, [FlexibleLink("arm", 3, EI=10.0, rayleigh_beta=0.01)])
    flex = pin.buildModelFromXML(flex_urdf)
    params = read_annotations(flex_urdf)
    assert sorted(params) == [f"arm_flex{i}_bend" for i in (1, 2, 3)]
    assert all(p.stiffness == pytest.approx(3 * 10.0 / 0.5) for p in params.values())
    assert all(p.damping == pytest.approx(0.01 * p.stiffness) for p in params.values())
    q = np.zeros(flex.nv)
    m = full_mass_matrix(flex, q)
    rows = [0, flex.joints[flex.getJointId("wrist")].idx_v]
    np.testing.assert_allclose(m[np.ix_(rows, rows)], full_mass_matrix(rigid, np.zeros(2)),
                               atol=1e-12)  # fmt: skip
    # Bending about the wrist axis (z), joints along the link from the origin to the wrist.
    data = flex.createData()
    pin.forwardKinematics(flex, data, q)
    xs = [data.oMi[flex.getJointId(f"arm_flex{i}_bend")].translation for i in (1, 2, 3)]
    np.testing.assert_allclose(np.array(xs)[:, 0], [0.5 / 6, 0.25, 2.5 / 6], atol=1e-14)


def test_flexible_link_with_beam_replaces_the_mass() -> None:
    host = """<robot name="r"><link name="base"/><link name="l"/><link name="tip"/>
      <joint name="j" type="revolute"><parent link="base"/><child link="l"/><axis xyz="0 0 1"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint>
      <joint name="k" type="revolute"><parent link="l"/><child link="tip"/>
        <origin xyz="0 0 -0.4"/><axis xyz="0 1 0"/>
        <limit effort="1" velocity="1" lower="-1" upper="1"/></joint></robot>"""
    beam = Beam(0.4, 3.0, 0.7, tip_mass=0.2)
    text = add_elasticity(host, [FlexibleLink("l", 5, beam=beam)])
    model = pin.buildModelFromXML(text)
    assert sum(i.mass for i in model.inertias) == pytest.approx(0.7 * 0.4 + 0.2, rel=1e-14)
    assert model.nv == 2 + 5
    assert len(read_annotations(text)) == 5
    with pytest.raises(InvalidParameter, match=r"beam\.length"):
        add_elasticity(host, [FlexibleLink("l", 5, beam=Beam(0.5, 3.0, 0.7))])


# -------------------------------------------------------------------------- bad inputs
@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("length", {"length": 0.0}),
        ("length", {"length": -1.0}),
        ("length", {"length": math.nan}),
        ("EI", {"EI": 0.0}),
        ("EI", {"EI": (1.0, -2.0)}),
        ("EI", {"EI": (1.0, 2.0, 3.0)}),
        ("EI", {"EI": math.inf}),
        ("mass_per_length", {"mass_per_length": 0.0}),
        ("mass_per_length", {"mass_per_length": math.nan}),
        ("tip_mass", {"tip_mass": -0.1}),
        ("tip_mass", {"tip_mass": math.nan}),
        ("tip_inertia", {"tip_inertia": -1e-3}),
        ("GJ", {"GJ": -1.0, "polar_inertia_per_length": 1e-3}),
        ("polar_inertia_per_length", {"GJ": 1.0}),
        ("rayleigh_beta", {"rayleigh_beta": -1.0}),
        ("damping_ratio", {"damping_ratio": math.nan}),
        ("damping_ratio", {"rayleigh_beta": 0.01, "damping_ratio": 0.02}),
    ],
)
def test_bad_beam(field: str, kwargs: dict) -> None:
    args = {"length": L, "EI": EI, "mass_per_length": RHO_A, **kwargs}
    with pytest.raises(InvalidParameter) as err:
        Beam(**args)
    assert err.value.name == field
    assert field in str(err.value)


@pytest.mark.parametrize("segments", [0, -3, 2.5, True, "4"])
def test_bad_segments(segments: object) -> None:
    with pytest.raises(InvalidParameter, match="segments"):
        cantilever(Beam(L, EI, RHO_A), segments)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="segments"):
        FlexibleLink("l_upper_leg", segments, EI=1.0)  # type: ignore[arg-type]


def test_bad_cantilever_arguments() -> None:
    with pytest.raises(InvalidParameter, match="plane"):
        cantilever(Beam(L, EI, RHO_A), 3, plane="diagonal")
    with pytest.raises(InvalidParameter, match="beam"):
        cantilever(None, 3)  # type: ignore[arg-type]
    with pytest.raises(InvalidParameter, match="hub_inertia"):
        flexible_arm_urdf(hub_inertia=0.0)


@pytest.mark.parametrize(
    ("field", "kwargs"),
    [
        ("stiffness", {"stiffness": 0.0}),
        ("stiffness", {"stiffness": math.nan}),
        ("damping", {"stiffness": 1.0, "damping": -1.0}),
        ("rotor_inertia", {"stiffness": 1.0, "rotor_inertia": 0.0}),
    ],
)
def test_bad_series_elastic(field: str, kwargs: dict) -> None:
    with pytest.raises(InvalidParameter) as err:
        SeriesElastic("l_knee", **kwargs)
    assert err.value.name == field


def test_bad_flexible_link_arguments() -> None:
    with pytest.raises(InvalidParameter, match="EI"):
        FlexibleLink("l_upper_leg", 3)
    with pytest.raises(InvalidParameter, match="EI"):
        FlexibleLink("l_upper_leg", 3, EI=1.0, beam=Beam(L, EI, RHO_A))
    with pytest.raises(InvalidParameter, match="beam"):
        FlexibleLink("l_upper_leg", 3, beam=Beam(L, EI, RHO_A), rayleigh_beta=0.1)
    with pytest.raises(InvalidParameter, match="axis"):
        FlexibleLink("l_upper_leg", 3, EI=1.0, axis=(0.0, 0.0, 0.0))


def test_bad_additions_on_icub() -> None:
    text = wbc.model.robot_spec("icub").urdf_path.read_text()
    with pytest.raises(JointNotFound, match="l_ankle_pich") as err:
        add_elasticity(text, [SeriesElastic("l_ankle_pich", stiffness=1.0)])
    assert "l_ankle_pitch" in err.value.available
    with pytest.raises(JointNotFound, match="l_ankle_pich"):
        wbc.load_robot("icub", elastic=[SeriesElastic("l_ankle_pich", 1.0)], geometry=False)
    with pytest.raises(LinkNotFound, match="l_upper_lag") as err2:
        add_elasticity(text, [FlexibleLink("l_upper_lag", 2, EI=1.0)])
    assert "l_upper_leg" in err2.value.available
    with pytest.raises(InvalidParameter, match="l_leg_ft_sensor"):
        add_elasticity(text, [SeriesElastic("l_leg_ft_sensor", stiffness=1.0)])
    with pytest.raises(InvalidParameter, match="already"):
        add_elasticity(text, ankles(1.0)[:1] * 2)
    with pytest.raises(InvalidParameter, match="movable child"):
        add_elasticity(text, [FlexibleLink("l_hip_2", 2, EI=1.0)])
    with pytest.raises(InvalidParameter, match="perpendicular"):
        add_elasticity(text, [FlexibleLink("l_upper_leg", 2, EI=1.0, axis=(0, 1, 0))])
    with pytest.raises(InvalidParameter, match="additions"):
        add_elasticity(text, ["l_knee"])  # type: ignore[list-item]
    with pytest.raises(wbc.ConfigError):
        add_elasticity("<robot", [])
