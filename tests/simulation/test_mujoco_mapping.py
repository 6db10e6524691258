"""MuJoCo's model of the robots against Pinocchio's: the mapping of the two engines.

MuJoCo builds its model from the same URDF with its own importer, so agreement checks both
parsers and the convention map (joint order by name, quaternion order, base linear velocity
in the world frame for MuJoCo, LOCAL for Pinocchio). Both engines compute in double precision
with recursive O(n) algorithms: the mass matrix, bias forces, CoM and placements agree to
~1e-15 relative (measured: ≤ 4e-15), forward dynamics to cond(M)·1e-16 (measured: ≤ 1e-11
on iCub, whose light links make M ill-conditioned). The 1e-8 bound of issue #17 leaves
three orders of magnitude for other machines and library versions, and is still far below
any modelling difference (a 1 g mass error or a 0.1 mm offset changes M by > 1e-5).
What differs by design is out of both sides: contacts (MuJoCo's probes use the unconstrained
acceleration), URDF joint damping and friction (zeroed in MuJoCo, ignored by Pinocchio's
algorithms), armature (zero in both).
"""

from __future__ import annotations

import sys

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import ChoiceError
from wbc.model.elastic import SeriesElastic
from wbc.simulation.disturbances import make_push

pytest.importorskip("mujoco")

from wbc.simulation.mujoco_engine import MujocoEngine
from wbc.simulation.mujoco_model import MujocoOptions

RTOL = 1e-8
STATES = 20


def _engine(robot: wbc.Robot, contact_model: str = "none", **options: object) -> MujocoEngine:
    names = list(robot.contacts)
    return MujocoEngine(
        robot,
        h=1e-3,
        substeps=1,
        contact_model=contact_model,
        contact_names=names,
        active_contacts=names,
        gravity=robot.gravity,
        torque_limits=np.full(robot.na, np.inf),
        options=options or None,
    )


def _random_state(robot: wbc.Robot, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """Joints ±0.6 rad around the standing posture, any base pose, velocities ±1."""
    model = robot.model
    q = pin.integrate(model, robot.q0, rng.uniform(-0.6, 0.6, model.nv))
    if robot.floating_base:
        q[0:3] = rng.uniform(-1.0, 1.0, 3)
        quat = rng.standard_normal(4)
        q[3:7] = quat / np.linalg.norm(quat)  # any orientation, (x, y, z, w)
    return q, rng.uniform(-1.0, 1.0, model.nv)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-300))


ROBOTS = {
    "icub": lambda: wbc.load_robot("icub", geometry=False),
    "talos": lambda: wbc.load_robot("talos", geometry=False),
    "g1": lambda: wbc.load_robot("g1", geometry=False),
    # a joint locked away from zero: the MuJoCo body must turn by the locked angle
    "icub-elbow-locked": lambda: wbc.load_robot(
        "icub", locked_joints=("l_elbow", "r_shoulder_roll"), geometry=False
    ),
}


@pytest.mark.parametrize("name", list(ROBOTS))
def test_dynamics_of_the_two_engines_agree(name: str) -> None:
    robot = ROBOTS[name]()
    engine = _engine(robot)
    model, data = robot.model, robot.model.createData()
    assert engine.model.nv == model.nv and engine.model.nq == model.nq
    assert engine.model.nu == robot.na
    rng = np.random.default_rng(17)
    worst = dict.fromkeys(("M", "h", "com", "feet", "aba"), 0.0)
    for _ in range(STATES):
        q, v = _random_state(robot, rng)
        tau = np.zeros(model.nv)
        tau[robot.actuated_v] = rng.uniform(-5.0, 5.0, robot.na)
        mass = pin.crba(model, data, q)
        mass = np.triu(mass) + np.triu(mass, 1).T
        worst["M"] = max(worst["M"], _rel(engine.mass_matrix(q), mass))
        worst["h"] = max(
            worst["h"], _rel(engine.bias_forces(q, v), pin.rnea(model, data, q, v, 0 * v))
        )
        worst["com"] = max(
            worst["com"], _rel(engine.center_of_mass(q), pin.centerOfMass(model, data, q))
        )
        pin.framesForwardKinematics(model, data, q)
        for contact in robot.contacts.values():
            expected = data.oMf[contact.frame_id]
            got = engine.frame_placement(q, contact.frame_id)
            error = max(
                np.linalg.norm(got.translation - expected.translation)
                / np.linalg.norm(expected.translation),
                np.linalg.norm(pin.log3(expected.rotation.T @ got.rotation)),
            )
            worst["feet"] = max(worst["feet"], error)
        worst["aba"] = max(
            worst["aba"],
            _rel(engine.forward_dynamics(q, v, tau), pin.aba(model, data, q, v, tau)),
        )
    assert max(worst.values()) <= RTOL, worst


def test_locked_joints_are_not_in_mujoco() -> None:
    robot = ROBOTS["icub-elbow-locked"]()
    engine = _engine(robot)
    names = {engine.model.joint(j).name for j in range(engine.model.njnt)}
    assert "l_elbow" not in names and "l_wrist_pitch" not in names
    assert set(robot.actuated_joints) <= names


def test_elastic_joints_are_mujoco_springs() -> None:
    """Series-elastic ankles: MuJoCo's passive force is −k (q − q_rest) − d q̇, k and d declared."""
    robot = wbc.load_robot(
        "icub",
        geometry=False,
        elastic=[
            SeriesElastic("l_ankle_pitch", stiffness=500.0, damping=3.0),
            SeriesElastic("r_ankle_pitch", stiffness=800.0, damping=1.0),
        ],
    )
    engine = _engine(robot)
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, v = _random_state(robot, rng)
        tau = np.zeros(model.nv)
        tau[robot.actuated_v] = rng.uniform(-3.0, 3.0, robot.na)
        expected = pin.aba(model, data, q, v, tau + robot.elastic_torque(q, v))
        assert _rel(engine.forward_dynamics(q, v, tau), expected) <= RTOL


def test_contact_wrenches_are_mujocos_constraint_forces() -> None:
    """Σ J_soleᵀ w_sole (Pinocchio's Jacobians, LOCAL_WORLD_ALIGNED) = MuJoCo's qfrc_constraint.

    This checks each sole wrench's sign, its force and its moment about the sole origin against
    MuJoCo's own generalized constraint force, mapped by τ = Tᵀ τ_mj (round-off only).
    """
    robot = wbc.load_robot("icub", geometry=False)
    engine = _engine(robot, "frictional")
    model, data = robot.model, robot.model.createData()
    controller = wbc.momentum_balance(robot, tuple(robot.contacts))
    q, v = controller.q_desired.copy(), np.zeros(robot.nv)
    # a push on the sole's own body must not count as a contact force
    push = make_push(
        "l_sole", robot.frame_id("l_sole"), [5.0, -3.0, 2.0], [0.1, 0.0, 0.2], 0.25, 1.0
    )
    for k in range(300):  # standing, the soft contacts settled
        q_start = q
        tau = controller.compute(k * 1e-3, q, v)
        q, v, wrenches, _ = engine.advance(q, v, tau, [push], k * 1e-3)
    names = list(robot.contacts)
    generalized = np.zeros(robot.nv)
    for k, name in enumerate(names):
        jac = pin.computeFrameJacobian(
            model, data, q_start, robot.contact(name).frame_id, pin.LOCAL_WORLD_ALIGNED
        )
        generalized += jac.T @ wrenches[k]
    t = engine.state_map.velocity_map(_qpos(engine, q_start))
    mujoco_force = t.T @ engine.data.qfrc_constraint
    assert engine.data.ncon == 8  # the four corners of each sole box
    assert _rel(generalized, mujoco_force) <= 1e-9
    total = wrenches.sum(axis=0)
    # standing still: the soles carry the weight and the push (to the residual motion of the
    # settled robot: its vertical CoM acceleration is about 1 mm/s², 1e-4 g)
    assert total[2] == pytest.approx(robot.mass * 9.81 - 2.0, rel=1e-3)  # pushed up by 2 N


def _qpos(engine: MujocoEngine, q: np.ndarray) -> np.ndarray:
    qpos = np.zeros(engine.model.nq)
    engine.state_map.to_mujoco(q, np.zeros(engine.robot.nv), qpos, np.zeros(engine.model.nv))
    return qpos


def test_state_map_round_trip() -> None:
    robot = wbc.load_robot("talos", geometry=False)
    engine = _engine(robot)
    rng = np.random.default_rng(5)
    q, v = _random_state(robot, rng)
    qpos, qvel = np.zeros(engine.model.nq), np.zeros(engine.model.nv)
    engine.state_map.to_mujoco(q, v, qpos, qvel)
    assert qpos[3] == q[6] and np.array_equal(qpos[4:7], q[3:6])  # w first in MuJoCo
    rotation = pin.Quaternion(q[3:7]).toRotationMatrix()
    assert np.allclose(qvel[0:3], rotation @ v[0:3], rtol=0, atol=1e-14)  # world frame
    back_q, back_v = engine.state_map.from_mujoco(qpos, qvel)
    assert np.allclose(back_q, q, rtol=0, atol=1e-15)
    assert np.allclose(back_v, v, rtol=0, atol=1e-14)


def test_missing_mujoco_names_the_extra(monkeypatch: pytest.MonkeyPatch) -> None:
    robot = wbc.load_robot("icub", geometry=False)
    monkeypatch.setitem(sys.modules, "mujoco", None)  # import mujoco now raises ImportError
    with pytest.raises(wbc.MissingDependency, match=r'pip install "wbc\[mujoco\]"'):
        wbc.Simulator(robot, engine="mujoco")


def test_bad_engine_input() -> None:
    robot = wbc.load_robot("icub", geometry=False)
    with pytest.raises(ChoiceError, match="engine"):
        wbc.Simulator(robot, engine="bullet")
    with pytest.raises(ChoiceError, match="frictional"):
        wbc.Simulator(robot, engine="mujoco", contact_model="rigid")
    with pytest.raises(wbc.InvalidParameter, match="engine_options"):
        wbc.Simulator(robot, engine_options={"solref": (0.02, 1.0)})  # not for engine="wbc"
    with pytest.raises(wbc.InvalidParameter, match="solref"):
        wbc.Simulator(robot, engine="mujoco", engine_options={"softness": 1.0})
    with pytest.raises(wbc.InvalidParameter, match="solimp"):
        MujocoOptions(solimp=(0.9, 0.95))
    with pytest.raises(ChoiceError, match="integrator"):
        MujocoOptions(integrator="leapfrog")


def test_options_reach_the_mujoco_model() -> None:
    """URDF joint limits (MuJoCo's parse against Pinocchio's), motors, soles and settings."""
    robot = wbc.load_robot("talos", geometry=False)
    engine = _engine(robot, "frictional", joint_limits=True, condim=4, friction=0.5)
    mj, model = engine.model, robot.model
    for name in robot.actuated_joints:
        jnt = mj.joint(name)
        idx_q = model.joints[model.getJointId(name)].idx_q
        assert jnt.limited[0]
        expected = [model.lowerPositionLimit[idx_q], model.upperPositionLimit[idx_q]]
        assert np.allclose(jnt.range, expected, rtol=0, atol=1e-12)
    assert mj.nu == robot.na and not mj.actuator_ctrllimited.any()  # the test passes inf
    for contact in robot.contacts.values():
        geom = mj.geom(f"wbc_sole_{contact.name}")
        (x0, x1), (y0, y1) = contact.x_range, contact.y_range
        assert np.allclose(geom.size[:2], [(x1 - x0) / 2, (y1 - y0) / 2])
        assert geom.condim[0] == 4
        assert np.allclose(geom.friction[:2], [0.5, contact.torsional_friction])
    assert mj.opt.noslip_iterations == 10 and mj.opt.timestep == 1e-3
    limited = wbc.Simulator(robot, engine="mujoco")._engine.model  # clip_torques: URDF limits
    assert limited.actuator_ctrllimited.all()
    assert np.allclose(limited.actuator_ctrlrange[:, 1], robot.torque_limits)
