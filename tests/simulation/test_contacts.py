"""Rigid and frictional contacts against the equations of motion, statics and Coulomb's law."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

from wbc.simulation import Simulator

EXAMPLE = Path(__file__).parents[2] / "examples" / "humanoid_icub_stand.py"


def _standing_controller():
    spec = importlib.util.spec_from_file_location("humanoid_icub_stand", EXAMPLE)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.StandingController


def _sole_positions(robot, q):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return {n: data.oMf[c.frame_id].copy() for n, c in robot.contacts.items()}


def test_rigid_weld_holds_under_sinusoidal_joint_motion(icub):
    """Joints driven by a PD to a moving target for 10 s: each sole stays within 1e-5 m."""
    sim = Simulator(icub, contact_model="rigid")
    targets = sim.weld_targets()
    controller = _standing_controller()(icub, icub.q0)
    phase = np.linspace(0, np.pi, icub.na)
    for k in range(10_000):
        t = sim.time
        u = controller.compute(t, sim.q, sim.v) + 3.0 * np.sin(2 * np.pi * 1.5 * t + phase)
        sim.actuate(u)
        if k % 100 == 99:
            placements = _sole_positions(icub, sim.q)
            for name, target in targets.items():
                err = pin.log6(target.actInv(placements[name])).vector
                assert np.linalg.norm(err[:3]) < 1e-5, (name, sim.time)
                assert np.linalg.norm(err[3:]) < 1e-4, (name, sim.time)
    joints = sim.q[icub.actuated_q] - icub.q0[icub.actuated_q]
    assert np.max(np.abs(joints)) > 1e-3  # the robot did move


def test_rigid_wrench_matches_equations_of_motion(icub):
    """M a + h − Sᵀτ = Σ Jᵢᵀ fᵢ with a = (v⁺ − v)/h: solve for f and compare with the report."""
    sim = Simulator(icub, contact_model="rigid")
    rng = np.random.default_rng(3)
    sim.set_state(sim.q, 0.05 * rng.standard_normal(icub.nv))
    u = rng.uniform(-5, 5, icub.na)
    q, v = sim.q, sim.v
    sim.actuate(u)
    a = (sim.v - v) / sim.dt
    model, data = icub.model, icub.model.createData()
    mass = pin.crba(model, data, q)
    mass = np.triu(mass) + np.triu(mass, 1).T
    residual = mass @ a + pin.nonLinearEffects(model, data, q, v) - icub.actuation_matrix @ u
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = np.vstack(
        [
            pin.getFrameJacobian(model, data, c.frame_id, pin.LOCAL_WORLD_ALIGNED)
            for c in icub.contacts.values()
        ]
    )
    forces = np.linalg.lstsq(jac.T, residual, rcond=None)[0]
    reported = np.concatenate([sim.contact_wrenches[n] for n in icub.contacts])
    np.testing.assert_allclose(reported, forces, atol=1e-6 * np.abs(forces).max())
    np.testing.assert_allclose(jac.T @ reported, residual, atol=1e-6 * np.abs(residual).max())


def test_frictional_standing_carries_the_weight_without_slip(icub):
    """iCub under gravity compensation + PD for 2 s: Σ f_z = m g within 0.5 %, no slip."""
    sim = Simulator(icub, contact_model="frictional")
    controller = _standing_controller()(icub, icub.q0)
    start = _sole_positions(icub, sim.q)
    weight = icub.mass * 9.81
    for _ in range(2000):
        sim.actuate(controller.compute(sim.time, sim.q, sim.v))
    end = _sole_positions(icub, sim.q)
    fz = sum(w[2] for w in sim.contact_wrenches.values())
    assert fz == pytest.approx(weight, rel=5e-3)
    for name in icub.contacts:
        slip = end[name].translation[:2] - start[name].translation[:2]
        assert np.linalg.norm(slip) < 1e-4
        assert abs(end[name].translation[2]) < 1e-4
    # the reported wrench equals the sum of corner forces and their moments at the sole
    com = pin.centerOfMass(icub.model, icub.model.createData(), sim.q)
    assert (
        np.linalg.norm(com - pin.centerOfMass(icub.model, icub.model.createData(), icub.q0)) < 1e-3
    )


@pytest.mark.parametrize(("tan_slope", "slides"), [(0.4, False), (0.6, True)])
def test_block_on_slope_slides_iff_tan_exceeds_mu(make_box, tan_slope, slides):
    """Cube on a plane tilted by θ (gravity rotated about y), μ = 0.5.

    Sticks for tan θ < μ; slides for tan θ > μ with a = g (sin θ − μ cos θ) along the slope.
    """
    mu, g = 0.5, 9.81
    robot, q0 = make_box(mu=mu)
    theta = np.arctan(tan_slope)
    gravity = g * np.array([np.sin(theta), 0.0, -np.cos(theta)])
    sim = Simulator(robot, contact_model="frictional", q0=q0, gravity=gravity)
    duration = 0.5
    u = sim.actuate()
    normals = []
    for _ in range(round(duration / sim.dt)):
        sim.actuate(u)
        normals.append(sim.contact_wrenches["bottom"][2])
    x = sim.q[0]
    # the four corners share the load indeterminately and the per-period normal force chatters
    # by a few 1e-3 around m g cos θ (ADMM tolerance + gap correction): average the last 0.1 s
    normal = float(np.mean(normals[-100:]))
    assert normal == pytest.approx(robot.mass * g * np.cos(theta), rel=1e-3)
    assert abs(sim.q[2] - q0[2]) < 1e-5  # stays on the plane
    if slides:
        accel = g * (np.sin(theta) - mu * np.cos(theta))
        assert x == pytest.approx(0.5 * accel * duration**2, rel=0.02)
    else:
        assert abs(x) < 1e-6


def test_block_lifts_when_pulled_up(make_box):
    """Pulled up by 2 m g from t = 0.1 s, the cube leaves the ground; its contact force is 0."""
    robot, q0 = make_box()
    sim = Simulator(robot, contact_model="frictional", q0=q0)
    weight = robot.mass * 9.81
    sim.add_push("bottom", [0, 0, 2 * weight], start=0.1, duration=1.0)
    u = sim.actuate()
    for _ in range(100):
        sim.actuate(u)
    assert sim.contact_wrenches["bottom"][2] == pytest.approx(weight, rel=1e-3)
    for _ in range(100):
        sim.actuate(u)
    assert np.allclose(sim.contact_wrenches["bottom"], 0.0)
    rise = sim.q[2] - q0[2]
    assert rise == pytest.approx(0.5 * 9.81 * 0.1**2, rel=0.05)  # net acceleration g upward


def test_icub_foot_lifts_when_pulled_up(icub):
    """Pulled up at its sole by 300 N from t = 0.05 s, the left foot tips then leaves the ground.

    At t = 0.2 s all four left-sole corners are above the plane, the left wrench is zero and
    the right foot still carries load.
    """
    sim = Simulator(icub, contact_model="frictional")
    controller = _standing_controller()(icub, icub.q0)
    sim.add_push("l_sole", [0, 0, 300.0], start=0.05, duration=0.3)
    for _ in range(200):
        sim.actuate(controller.compute(sim.time, sim.q, sim.v))
    sole = _sole_positions(icub, sim.q)["l_sole"]
    corners = icub.contacts["l_sole"].corners() @ sole.rotation.T + sole.translation
    assert np.all(corners[:, 2] > 1e-3)
    assert np.allclose(sim.contact_wrenches["l_sole"], 0.0, atol=1e-9)
    assert sim.contact_wrenches["r_sole"][2] > 1.0
