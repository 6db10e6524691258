"""Centroidal state against independent algorithms and finite differences on the manifold."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.model.centroidal import CentroidalState

ROBOTS = {"icub": ("l_sole", "r_sole"), "talos": ("left_sole_link", "right_sole_link")}


@pytest.fixture(scope="module", params=sorted(ROBOTS))
def robot(request):
    return wbc.load_robot(request.param, geometry=False)


def random_state(robot, seed=0):
    rng = np.random.default_rng(seed)
    q = pin.integrate(robot.model, robot.q0, 0.2 * rng.standard_normal(robot.nv))
    v = 0.5 * rng.standard_normal(robot.nv)
    return q, v


def test_momentum_matches_sum_over_bodies(robot):
    """H recomputed body by body (m_i v_i, I_i ω_i + r_i × m_i v_i) about the CoM."""
    state = CentroidalState(robot, ROBOTS[robot.name])
    q, v = random_state(robot)
    state.update(q, v)
    model, data = robot.model, robot.model.createData()
    pin.forwardKinematics(model, data, q, v)
    com = pin.centerOfMass(model, data, q)
    lin, ang = np.zeros(3), np.zeros(3)
    for i in range(1, model.njoints):
        inertia = model.inertias[i]
        o_m_i = data.oMi[i]
        rot = o_m_i.rotation
        c_world = o_m_i.act(inertia.lever)
        omega = rot @ data.v[i].angular
        v_c = rot @ (data.v[i].linear + np.cross(data.v[i].angular, inertia.lever))
        lin += inertia.mass * v_c
        ang += rot @ inertia.inertia @ rot.T @ omega + np.cross(c_world - com, inertia.mass * v_c)
    np.testing.assert_allclose(state.momentum, np.r_[lin, ang], atol=1e-10)
    np.testing.assert_allclose(state.com, com, atol=1e-12)
    hg = pin.computeCentroidalMomentum(model, data, q, v)
    np.testing.assert_allclose(state.momentum, hg.vector, atol=1e-10)


def test_momentum_rate_equals_finite_difference_of_momentum(robot):
    """Ḣ = X f + m g along the motion that the wrenches f (and any joint torques) produce."""
    contacts = ROBOTS[robot.name]
    state = CentroidalState(robot, contacts)
    q, v = random_state(robot, seed=1)
    rng = np.random.default_rng(2)
    f = rng.standard_normal(6 * len(contacts)) * 50
    tau = np.zeros(robot.nv)
    tau[6:] = rng.standard_normal(robot.nv - 6) * 5  # internal torques do not change H
    state.update(q, v)
    a = np.linalg.solve(state.M, tau + state.J.T @ f - state.h)
    expected = state.momentum_rate(f)

    def momentum(t):
        qt = pin.integrate(robot.model, q, t * v + 0.5 * t * t * a)
        vt = v + t * a
        other = CentroidalState(robot, contacts)
        other.update(qt, vt)
        return other.momentum

    # Random wrenches on light links give large accelerations: the O(ε²) truncation needs a
    # small ε (measured: error 1.7e-3 at ε = 1e-5, 1.7e-5 at ε = 1e-6).
    eps = 1e-6
    fd = (momentum(eps) - momentum(-eps)) / (2 * eps)
    np.testing.assert_allclose(fd, expected, rtol=1e-6, atol=1e-4)
    data = robot.model.createData()
    pin.computeCentroidalMomentumTimeVariation(robot.model, data, q, v, a)
    np.testing.assert_allclose(data.dhg.vector, expected, atol=1e-8)


def test_contact_jacobian_and_drift_by_finite_differences(robot):
    """J ν and J̇ν (LOCAL_WORLD_ALIGNED) against the frame motion along q(t) = q ⊕ t ν."""
    contacts = ROBOTS[robot.name]
    state = CentroidalState(robot, contacts)
    q, v = random_state(robot, seed=3)
    state.update(q, v)
    model, data = robot.model, robot.model.createData()

    def frame(t, k):
        qt = pin.integrate(model, q, t * v)
        pin.forwardKinematics(model, data, qt, v)
        pin.updateFramePlacements(model, data)
        fid = state.contacts[k].frame_id
        placement = data.oMf[fid].copy()
        omega = pin.getFrameVelocity(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        return placement, omega.angular.copy()

    eps = 1e-4
    for k in range(len(contacts)):
        (p0, _), (pp, wp), (pm, wm) = frame(0, k), frame(eps, k), frame(-eps, k)
        vel = state.J[6 * k : 6 * k + 6] @ v
        lin_fd = (pp.translation - pm.translation) / (2 * eps)
        rot_fd = pin.log3(pp.rotation @ pm.rotation.T) / (2 * eps)
        np.testing.assert_allclose(vel[:3], lin_fd, rtol=1e-6, atol=1e-6)
        np.testing.assert_allclose(vel[3:], rot_fd, rtol=1e-6, atol=1e-6)
        acc = state.Jdot_v[6 * k : 6 * k + 6]
        lin_acc_fd = (pp.translation - 2 * p0.translation + pm.translation) / eps**2
        np.testing.assert_allclose(acc[:3], lin_acc_fd, rtol=1e-4, atol=1e-3)
        np.testing.assert_allclose(acc[3:], (wp - wm) / (2 * eps), rtol=1e-5, atol=1e-5)


def test_compute_all_terms_leaves_the_zero_acceleration_kinematics(robot):
    """The compiled tick takes J̇ν from computeAllTerms' data.a (no second kinematic pass).

    pin 4.1's computeAllTerms runs its RNEA pass with q̈ = 0; this guards that assumption
    against a pin update: the frames' classical accelerations equal those of a forward
    kinematics pass at (q, ν, 0), the definition CentroidalState uses. Same operations in
    the same order, so equal to the last bit here; 1e-12 leaves room for a reordering.
    """
    model = robot.model
    q, v = random_state(robot, seed=5)
    after_cat, after_fk = model.createData(), model.createData()
    pin.computeAllTerms(model, after_cat, q, v)
    pin.updateFramePlacements(model, after_cat)
    pin.forwardKinematics(model, after_fk, q, v, np.zeros(robot.nv))
    pin.updateFramePlacements(model, after_fk)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for name in ROBOTS[robot.name]:
        fid = model.getFrameId(name)
        drift = pin.getFrameClassicalAcceleration(model, after_cat, fid, lwa).vector
        expected = pin.getFrameClassicalAcceleration(model, after_fk, fid, lwa).vector
        assert np.linalg.norm(expected) > 0.1  # a state that has a drift
        np.testing.assert_allclose(drift, expected, rtol=0, atol=1e-12 * np.abs(expected).max())


def test_block_diagonal_identity(robot):
    """Tᵀ M T = blkdiag(M_bb, M̄_j), J T = [J_b, J̄_j], Tᵀ h = (h_b, h̄_j)."""
    state = CentroidalState(robot, ROBOTS[robot.name])
    state.update(*random_state(robot, seed=4))
    m_bar, h_bar, j_bar = state.block_diagonal()
    t = state.base_transform()
    mt = t.T @ state.M @ t
    np.testing.assert_allclose(mt[:6, 6:], 0, atol=1e-10)
    np.testing.assert_allclose(mt[6:, 6:], m_bar, atol=1e-10)
    np.testing.assert_allclose(mt[:6, :6], state.M[:6, :6], atol=1e-12)
    np.testing.assert_allclose((t.T @ state.h)[6:], h_bar, atol=1e-10)
    np.testing.assert_allclose((state.J @ t)[:, 6:], j_bar, atol=1e-10)
    assert np.all(np.linalg.eigvalsh(m_bar) > 0)


def test_block_diagonal_independent_of_base_velocity_representation(robot):
    """Expressing the base twist in another frame (ν' = Y ν) leaves M̄_j, h̄_j, J̄_j unchanged."""
    state = CentroidalState(robot, ROBOTS[robot.name])
    state.update(*random_state(robot, seed=5))
    m_bar, h_bar, j_bar = state.block_diagonal()
    rng = np.random.default_rng(6)
    y = np.eye(robot.nv)
    y[:6, :6] = pin.SE3.Random().action  # base twist in another frame
    y[:6, 6:] = rng.standard_normal((6, robot.nv - 6))  # and mixed with joint rates
    y_inv = np.linalg.inv(y)
    m2 = y_inv.T @ state.M @ y_inv
    h2 = y_inv.T @ state.h
    j2 = state.J @ y_inv
    g = np.linalg.solve(m2[:6, :6], m2[:6, 6:])
    np.testing.assert_allclose(m2[6:, 6:] - m2[6:, :6] @ g, m_bar, rtol=1e-8, atol=1e-8)
    hb = np.linalg.solve(m2[:6, :6], h2[:6])
    np.testing.assert_allclose(h2[6:] - m2[6:, :6] @ hb, h_bar, rtol=1e-8, atol=1e-7)
    np.testing.assert_allclose(j2[:, 6:] - j2[:, :6] @ g, j_bar, rtol=1e-8, atol=1e-8)


def test_unknown_contact_is_reported():
    robot = wbc.load_robot("icub", geometry=False)
    with pytest.raises(wbc.ContactNotFound, match="l_sol") as err:
        CentroidalState(robot, ["l_sol"])
    assert "l_sole" in err.value.available
