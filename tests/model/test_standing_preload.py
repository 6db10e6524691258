"""Preloaded springs: the standing configuration of an elastic robot is a static equilibrium."""

import numpy as np
import pinocchio as pin

import wbc


def test_preloaded_series_elastic_ankles_carry_the_standing_load():
    robot = wbc.load_robot(
        "icub",
        geometry=False,
        preload_springs=True,
        elastic=[wbc.elastic.SeriesElastic(j, 5000.0) for j in ("l_ankle_pitch", "r_ankle_pitch")],
    )
    model, data = robot.model, robot.model.createData()
    q = robot.q0
    assert np.all(np.abs(q[robot.elastic_q]) > 1e-5)  # really deflected
    g = pin.computeGeneralizedGravity(model, data, q)
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = np.vstack(
        [
            pin.getFrameJacobian(model, data, c.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            for c in robot.contacts.values()
        ]
    )
    f = np.linalg.lstsq(jac[:, :6].T, g[:6], rcond=None)[0]
    spring = robot.elastic_torque(q, np.zeros(robot.nv))
    # static balance of every elastic row: g = Jᵀ f + τ_spring there
    np.testing.assert_allclose(
        (g - jac.T @ f)[robot.elastic_v], spring[robot.elastic_v], atol=1e-6
    )
    for c in robot.contacts.values():  # soles still flat on the ground
        placement = data.oMf[c.frame_id]
        world = c.corners() @ placement.rotation.T + placement.translation
        np.testing.assert_allclose(world[:, 2], 0.0, atol=1e-6)
