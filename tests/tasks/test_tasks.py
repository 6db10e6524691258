"""Momentum and posture tasks and the feet-fixed maps, against Pinocchio and finite
differences of feet-fixed motions built by placing the base with SE3 algebra."""

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import ChoiceError, ContactNotFound, InvalidGain, InvalidParameter
from wbc.model.centroidal import CentroidalState
from wbc.tasks import (
    MomentumTask,
    PostureTask,
    com_consistent_posture_map,
    feet_fixed_momentum_map,
)
from wbc.tasks.feet_fixed import closure_matrix, feet_jacobian
from wbc.tasks.posture_reference import ComConsistentPosture

ONE, TWO = ("l_sole",), ("l_sole", "r_sole")
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@pytest.fixture(scope="module")
def robot():
    return wbc.load_robot("icub", geometry=False)


def nominal(robot, contacts):
    return robot.q0_left_foot if len(contacts) == 1 else robot.q0


def joint_q(robot):
    model = robot.model
    return np.array([model.joints[j].idx_q for j in range(2, model.njoints)])


def placements(robot, q, contacts):
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return [data.oMf[robot.frame_id(c)].copy() for c in contacts]


def place_base(robot, q, foot, weld):
    """q with its base moved so that frame ``foot`` is exactly at ``weld`` (SE3 algebra)."""
    q = q.copy()
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    base = pin.XYZQUATToSE3(q[:7])
    q[:7] = pin.SE3ToXYZQUAT(weld * data.oMf[robot.frame_id(foot)].inverse() * base)
    return q


def feet_fixed_velocity(robot, q, contacts, dqj, h=1e-6):
    """ν for joint rates q̇_j with foot 0 fixed, by central differences on the manifold."""
    weld = placements(robot, q, contacts[:1])[0]
    jq = joint_q(robot)

    def moved(sign):
        qq = q.copy()
        qq[jq] += sign * h * dqj
        return place_base(robot, qq, contacts[0], weld)

    return pin.difference(robot.model, moved(-1), moved(+1)) / (2 * h)


def random_spd(rng, n, low=0.5, high=5.0):
    basis, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return basis @ np.diag(rng.uniform(low, high, n)) @ basis.T


def null_space(mat, tol=1e-9):
    _, sv, vt = np.linalg.svd(mat)
    rank = int(np.sum(sv > tol * sv[0]))
    return vt[rank:].T


# ---------------------------------------------------------------- feet-fixed maps
@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
def test_feet_fixed_momentum_map_equals_centroidal_momentum_of_feet_fixed_motion(robot, contacts):
    rng = np.random.default_rng(len(contacts))
    q = nominal(robot, contacts)
    jg = feet_fixed_momentum_map(robot, q, contacts)
    assert jg.shape == (6, robot.nv - 6)
    closure = closure_matrix(robot, feet_jacobian(robot, q, contacts))
    if len(contacts) == 1:
        np.testing.assert_allclose(closure, 0.0, atol=1e-10)
        directions = rng.standard_normal((4, robot.nv - 6))
    else:
        basis = null_space(closure)
        assert basis.shape[1] == robot.nv - 6 - 6  # the loop removes six joint freedoms
        directions = (basis @ rng.standard_normal((basis.shape[1], 4))).T
    data = robot.model.createData()
    for dqj in directions:
        nu = feet_fixed_velocity(robot, q, contacts, dqj)
        np.testing.assert_allclose(nu[6:], dqj, atol=1e-8)
        # Every foot is fixed (the second one only by the closure of the chain).
        pin.forwardKinematics(robot.model, data, q, nu)
        pin.updateFramePlacements(robot.model, data)
        for c in contacts:
            twist = pin.getFrameVelocity(robot.model, data, robot.frame_id(c), LWA).vector
            np.testing.assert_allclose(twist, 0.0, atol=1e-7)
        h = pin.computeCentroidalMomentum(robot.model, data, q, nu).vector
        np.testing.assert_allclose(jg @ dqj, h, atol=1e-7 * max(1.0, np.abs(h).max()))


def min_norm_feet_fixed_com_motion(robot, q, contacts, weight, dx):
    """argmin ½ Δq_jᵀ W Δq_j over full ν s.t. every foot fixed, J_com ν = Δx (KKT)."""
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    jac = np.vstack([pin.getFrameJacobian(model, data, robot.frame_id(c), LWA) for c in contacts])
    jcom = pin.jacobianCenterOfMass(model, data, q)
    a = np.vstack([jac, jcom])
    nv = robot.nv
    cost = np.zeros((nv, nv))
    cost[6:, 6:] = weight
    kkt = np.block([[cost, a.T], [a, np.zeros((a.shape[0], a.shape[0]))]])
    rhs = np.r_[np.zeros(nv), np.zeros(jac.shape[0]), dx]
    return np.linalg.lstsq(kkt, rhs, rcond=None)[0][:nv]


@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
@pytest.mark.parametrize("metric", ["identity", "random"])
def test_com_consistent_posture_map(robot, contacts, metric):
    rng = np.random.default_rng(7)
    q = nominal(robot, contacts)
    nj = robot.nv - 6
    weight = np.eye(nj) if metric == "identity" else random_spd(rng, nj)
    pmap = com_consistent_posture_map(robot, q, contacts, weight)
    assert pmap.shape == (nj, 3)
    com0 = pin.centerOfMass(robot.model, robot.model.createData(), q)
    feet0 = placements(robot, q, contacts)
    for dx in np.eye(3) + 0.3 * rng.standard_normal((3, 3)):
        # The smallest weighted motion, from an independent KKT over the full velocity.
        nu = min_norm_feet_fixed_com_motion(robot, q, contacts, weight, dx)
        np.testing.assert_allclose(pmap @ dx, nu[6:], atol=1e-8 * np.abs(nu).max())
        # First order: integrate a small step of the feet-fixed velocity with this Δq_j;
        # the errors per unit step shrink in proportion to the step (they are second order).
        com_errors, foot_errors = [], []
        for step in (1e-4, 1e-5):
            dqj = pmap @ dx * step
            jac0 = pin.computeFrameJacobian(
                robot.model, robot.model.createData(), q, robot.frame_id(contacts[0]), LWA
            )
            vb = -np.linalg.solve(jac0[:, :6], jac0[:, 6:] @ dqj)
            q_new = pin.integrate(robot.model, q, np.r_[vb, dqj])
            com = pin.centerOfMass(robot.model, robot.model.createData(), q_new)
            foot_motion = max(
                max(
                    np.linalg.norm(f.translation - f0.translation),
                    np.abs(pin.log3(f.rotation @ f0.rotation.T)).max(),
                )
                for f, f0 in zip(placements(robot, q_new, contacts), feet0, strict=True)
            )
            com_errors.append(np.linalg.norm(com - com0 - step * dx) / step)
            foot_errors.append(foot_motion / step)
        assert com_errors[0] < 1e-2 * np.linalg.norm(dx)
        assert foot_errors[0] < 1e-2
        assert com_errors[1] < 0.2 * com_errors[0]
        assert foot_errors[1] < 0.2 * foot_errors[0] or foot_errors[0] < 1e-9


# ---------------------------------------------------------------- MomentumTask
def random_state(robot, seed):
    rng = np.random.default_rng(seed)
    q = pin.integrate(robot.model, robot.q0, 0.1 * rng.standard_normal(robot.nv))
    v = 0.3 * rng.standard_normal(robot.nv)
    return q, v


def test_momentum_task_formula_without_angular_integral(robot):
    rng = np.random.default_rng(10)
    kp = random_spd(rng, 6)
    ki = np.zeros((6, 6))
    ki[:3, :3] = random_spd(rng, 3)
    task = MomentumTask(robot, kp, ki, "none", robot.q0, TWO)
    q, v = random_state(robot, 11)
    state = CentroidalState(robot, TWO)
    state.update(q, v)
    x_d, dx_d, ddx_d = rng.standard_normal((3, 3)) * [[0.01], [0.05], [0.3]]
    x_d = x_d + pin.centerOfMass(robot.model, robot.model.createData(), q)
    out = task.compute(state, x_d, dx_d, ddx_d)

    data = robot.model.createData()
    m = pin.computeTotalMass(robot.model)
    h = pin.computeCentroidalMomentum(robot.model, data, q, v).vector
    com = pin.centerOfMass(robot.model, data, q)
    h_d = np.r_[m * dx_d, 0, 0, 0]
    integral = np.r_[m * (com - x_d), 0, 0, 0]
    expected = np.r_[m * ddx_d, 0, 0, 0] - kp @ (h - h_d) - ki @ integral
    np.testing.assert_allclose(out, expected, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose(task.error, h - h_d, atol=1e-10)
    np.testing.assert_allclose(task.integral, integral, atol=1e-12)

    # With a desired angular momentum and its rate.
    l_d, dl_d = rng.standard_normal(3), rng.standard_normal(3)
    out = task.compute(state, x_d, dx_d, ddx_d, angular_desired=(l_d, dl_d))
    h_d[3:] = l_d
    expected = np.r_[m * ddx_d, dl_d] - kp @ (h - h_d) - ki @ integral
    np.testing.assert_allclose(out, expected, rtol=1e-10, atol=1e-10)
    assert "none" in repr(task)


def test_momentum_task_angular_integral_is_the_feet_fixed_momentum_of_the_posture_error(robot):
    """lemma2: I_ω = J_G^ω(q^d)(q_j − q_j^d); J_G^ω from finite differences of feet-fixed
    motions (one foot, so every joint direction keeps the foot fixed)."""
    rng = np.random.default_rng(12)
    q_d = robot.q0_left_foot
    kp, ki = random_spd(rng, 6), random_spd(rng, 6)
    task = MomentumTask(robot, kp, ki, "lemma2", q_d, ONE)
    nj = robot.nv - 6
    data = robot.model.createData()
    a_g = pin.computeCentroidalMap(robot.model, data, q_d)
    jg_ang = np.column_stack(
        [a_g[3:] @ feet_fixed_velocity(robot, q_d, ONE, e) for e in np.eye(nj)]
    )
    q = q_d.copy()
    jq = joint_q(robot)
    q[jq] += 0.02 * rng.standard_normal(nj)
    v = 0.1 * rng.standard_normal(robot.nv)
    state = CentroidalState(robot, ONE)
    state.update(q, v)
    com_d = pin.centerOfMass(robot.model, data, q_d)
    zero = np.zeros(3)
    out = task.compute(state, com_d, zero, zero)
    m = robot.mass
    integral = np.r_[m * (state.com - com_d), jg_ang @ (q[jq] - q_d[jq])]
    h = pin.computeCentroidalMomentum(robot.model, data, q, v).vector
    np.testing.assert_allclose(task.integral, integral, atol=1e-7)
    np.testing.assert_allclose(out, -kp @ h - ki @ integral, atol=1e-6)
    # A moving posture reference: the integral is measured from it.
    ref = q_d[jq] + 0.01
    task.compute(state, com_d, zero, zero, q_joints_desired=ref)
    np.testing.assert_allclose(task.integral[3:], jg_ang @ (q[jq] - ref), atol=1e-7)


def test_classical_momentum_task_rejects_an_angular_integral_gain(robot):
    ki = np.eye(6)
    with pytest.raises(InvalidGain):
        MomentumTask(robot, np.eye(6), ki, "none", robot.q0, TWO)
    ki[3:, 3:] = 0.0
    MomentumTask(robot, np.eye(6), ki, "none", robot.q0, TWO)  # accepted


def test_unknown_angular_integral(robot):
    with pytest.raises(ChoiceError) as info:
        MomentumTask(robot, np.eye(6), np.eye(6), "lemma3", robot.q0, TWO)
    assert info.value.available == ["lemma2", "none"]


# ---------------------------------------------------------------- PostureTask
@pytest.mark.parametrize("law", ["classical", "lemma2"])
def test_posture_task_is_affine_in_the_wrenches(law):
    rng = np.random.default_rng(20)
    na, nf = 7, 12
    kp, kd = np.diag(rng.uniform(1, 50, na)), np.diag(rng.uniform(0.1, 2, na))
    e, de, acc = rng.standard_normal((3, na))
    h_bar, m_bar = rng.standard_normal(na), random_spd(rng, na)
    j_bar = rng.standard_normal((nf, na))
    basis = null_space(rng.standard_normal((3, na)))
    proj = basis @ basis.T
    task = PostureTask(kp, kd, law)
    assert task.dim == na
    c, psi = task.compute(e, de, h_bar, j_bar, m_bar, proj, acc)
    np.testing.assert_array_equal(psi, -j_bar.T)
    if law == "classical":
        expected = h_bar - kp @ e - kd @ de
    else:
        expected = h_bar - kp @ proj @ m_bar @ e - kd @ proj @ m_bar @ de + proj @ m_bar @ acc
    np.testing.assert_allclose(c, expected, atol=1e-12)
    f = rng.standard_normal(nf)
    np.testing.assert_allclose(c + psi @ f, expected - j_bar.T @ f, atol=1e-12)
    assert law in repr(task)


def test_unknown_posture_law():
    with pytest.raises(ChoiceError):
        PostureTask(np.eye(2), np.eye(2), "lemma1")


# ---------------------------------------------------------------- ComConsistentPosture
@pytest.mark.parametrize("contacts", [ONE, TWO], ids=["one-foot", "two-feet"])
def test_com_consistent_posture_reaches_the_target_with_the_feet_in_place(robot, contacts):
    q_nom = nominal(robot, contacts)
    ref = ComConsistentPosture(robot, q_nom, contacts)
    data = robot.model.createData()
    com0 = pin.centerOfMass(robot.model, data, q_nom)
    feet0 = placements(robot, q_nom, contacts)
    target = com0 + np.array([0.005, 0.02, -0.01])
    # Gauss-Newton with a pull of gain α = 0.05 to the nominal posture: linear rate, at worst
    # 1 − α per tick in the tasks' null space (≈ 0.95; 600 ticks: 1e-13 of the 2 cm move)
    for _ in range(600):
        q = ref.update(0.0, target)
    np.testing.assert_allclose(pin.centerOfMass(robot.model, data, q), target, atol=1e-9)
    for foot, foot0 in zip(placements(robot, q, contacts), feet0, strict=True):
        np.testing.assert_allclose(foot.translation, foot0.translation, atol=1e-9)
        np.testing.assert_allclose(pin.log3(foot.rotation @ foot0.rotation.T), 0, atol=1e-9)
    np.testing.assert_array_equal(ref.velocity, 0.0)  # t did not advance
    # q^d is a function of the target: going back returns the nominal posture.
    for _ in range(600):
        q = ref.update(0.0, com0)
    np.testing.assert_allclose(pin.difference(robot.model, q, q_nom), 0.0, atol=1e-8)


def joint_margins(robot, q):
    """Every actuated joint's distance to its nearer URDF limit at q [rad], shape (na,)."""
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    a = robot.actuated_q
    return np.minimum(q[a] - lo[a], hi[a] - q[a])


@pytest.mark.parametrize("dy", [0.05, -0.05, 0.08])
def test_com_consistent_posture_keeps_off_the_joint_limits(robot, dy):
    # iCub's CoM 5 cm to the side of its two feet's middle: the nearest posture to the
    # nominal one has r_hip_roll at 0.315 rad, past its 0.297 limit (unweighted, below);
    # the weighted reference meets the CoM and the feet and keeps every joint inside
    from wbc.tasks.posture_reference import LIMIT_MARGIN

    q_nom = robot.q0
    data = robot.model.createData()
    target = pin.centerOfMass(robot.model, data, q_nom) + np.array([0.0, dy, 0.0])
    feet0 = placements(robot, q_nom, TWO)
    weighted = ComConsistentPosture(robot, q_nom, TWO, limit_margin=LIMIT_MARGIN)
    plain = ComConsistentPosture(robot, q_nom, TWO)
    for _ in range(1500):  # (1 − α)^1500: converged
        q, q_plain = weighted.update(0.0, target), plain.update(0.0, target)
    if abs(dy) == 0.05:
        assert joint_margins(robot, q_plain).min() < -0.015  # the unweighted one passes a limit
    # the smoothstep weight leaves a joint in the band a small share: it settles inside the
    # margin's band, not on its edge (measured 0.038 and 0.034 rad at 5 and 8 cm)
    assert joint_margins(robot, q).min() > LIMIT_MARGIN
    np.testing.assert_allclose(pin.centerOfMass(robot.model, data, q), target, atol=1e-9)
    for foot, foot0 in zip(placements(robot, q, TWO), feet0, strict=True):
        np.testing.assert_allclose(foot.translation, foot0.translation, atol=1e-9)


@pytest.mark.parametrize("sole", ["l_sole", "r_sole"])
def test_com_consistent_posture_reaches_either_sole_inside_the_limits(robot, sole):
    # Issue 15's "CoM over either sole's centre" on two feet: the unweighted reference gets
    # there with the far hip roll 0.2 rad past its 0.297 limit; the weighted one meets the
    # CoM and the feet with every joint more than LIMIT_MARGIN inside (measured 0.0325 rad on
    # either side). Such postures exist: a bounded least-squares solve (SLSQP, every joint
    # bounded 0.1 rad inside its limits) finds one too (scratch check, not repeated here).
    from wbc.tasks.posture_reference import LIMIT_MARGIN

    q_nom = robot.q0
    model, data = robot.model, robot.model.createData()
    com0 = pin.centerOfMass(model, data, q_nom).copy()
    pin.framesForwardKinematics(model, data, q_nom)
    contact = robot.contact(sole)
    centre = data.oMf[contact.frame_id].act(contact.center)
    goal = com0.copy()
    goal[:2] = centre[:2]
    feet0 = placements(robot, q_nom, TWO)
    weighted = ComConsistentPosture(robot, q_nom, TWO, limit_margin=LIMIT_MARGIN)
    plain = ComConsistentPosture(robot, q_nom, TWO)
    n = 3000  # 3 s of 1 ms ticks by minimum jerk, as the closed loops move it
    for k in range(n + 1500):  # then (1 − α)^1500: converged
        s = min(k / n, 1.0)
        target = com0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * (goal - com0)
        q, q_plain = weighted.update(k * 1e-3, target), plain.update(k * 1e-3, target)
    assert joint_margins(robot, q_plain).min() < -0.15
    assert joint_margins(robot, q).min() > LIMIT_MARGIN
    np.testing.assert_allclose(pin.centerOfMass(model, data, q), goal, atol=1e-9)
    for foot, foot0 in zip(placements(robot, q, TWO), feet0, strict=True):
        np.testing.assert_allclose(foot.translation, foot0.translation, atol=1e-9)
        np.testing.assert_allclose(foot.rotation, foot0.rotation, atol=1e-9)


def _held_beyond_the_left_sole(robot, reference, extra, ticks):
    """Move the CoM target by minimum jerk (3 s) to ``extra`` [m] beyond the left sole's
    centre, hold it; the largest per-tick step of q^d over the last 500 ticks [rad] and q^d."""
    q_nom = robot.q0
    model, data = robot.model, robot.model.createData()
    com0 = pin.centerOfMass(model, data, q_nom).copy()
    pin.framesForwardKinematics(model, data, q_nom)
    contact = robot.contact("l_sole")
    goal = com0.copy()
    goal[:2] = data.oMf[contact.frame_id].act(contact.center)[:2] + np.array([0.0, extra])
    worst, q_prev = 0.0, None
    for k in range(ticks):
        s = min(k / 3000, 1.0)
        q = reference.update(k * 1e-3, com0 + (10 * s**3 - 15 * s**4 + 6 * s**5) * (goal - com0))
        if q_prev is not None and k >= ticks - 500:
            worst = max(worst, float(np.abs(pin.difference(model, q_prev, q)).max()))
        q_prev = q.copy()
    return worst, q, goal


def test_filtered_limit_weights_settle_beyond_the_sole_centre(robot):
    # 2 cm beyond the left sole's centre (12.6 cm from the feet's middle, inside the support
    # polygon shrunk by 1 cm): with the weights read at each step's q the reference keeps
    # moving (13 mrad a tick measured: the weighted fixed point repels); with the filter
    # (LIMIT_RATE) it settles (no step at all once the target is held and met), the CoM and
    # the feet met and every joint LIMIT_MARGIN inside its limits (0.031 rad measured).
    from wbc.tasks.posture_reference import LIMIT_MARGIN

    feet0 = placements(robot, robot.q0, TWO)
    filtered = ComConsistentPosture(robot, robot.q0, TWO, limit_margin=LIMIT_MARGIN)
    worst, q, goal = _held_beyond_the_left_sole(robot, filtered, 0.02, 6000)
    assert worst < 1e-9
    assert joint_margins(robot, q).min() > LIMIT_MARGIN
    com = pin.centerOfMass(robot.model, robot.model.createData(), q)
    np.testing.assert_allclose(com[:2], goal[:2], atol=1e-9)
    for foot, foot0 in zip(placements(robot, q, TWO), feet0, strict=True):
        np.testing.assert_allclose(foot.translation, foot0.translation, atol=1e-9)
    unfiltered = ComConsistentPosture(robot, robot.q0, TWO, limit_margin=LIMIT_MARGIN)
    unfiltered.solver.limit_rate = 1.0
    assert _held_beyond_the_left_sole(robot, unfiltered, 0.02, 6000)[0] > 1e-3


def test_filtered_limit_weights_return_to_the_unweighted_step(robot):
    # into the band (the CoM over the left sole) and back to the middle: once every joint is
    # out of the band and the filtered weights are within LIMIT_SCALE_SNAP of 1, the steps
    # are the unweighted ones again, bit for bit
    from wbc.model.inverse_kinematics import GaussNewtonIK
    from wbc.tasks.posture_reference import LIMIT_MARGIN

    q_nom = robot.q0
    weighted = ComConsistentPosture(robot, q_nom, TWO, limit_margin=LIMIT_MARGIN)
    _held_beyond_the_left_sole(robot, weighted, 0.0, 4000)
    assert weighted.solver.scale_state is not None  # the band was entered
    com0 = pin.centerOfMass(robot.model, robot.model.createData(), q_nom)
    for k in range(4000, 8000):  # back to the middle: (1 − β)^k reaches the snap
        weighted.update(k * 1e-3, com0 + np.array([0.0, 1e-9 * (k % 2), 0.0]))
    assert weighted.solver.scale_state is None
    q = weighted.q.copy()
    plain = GaussNewtonIK(
        robot.model,
        weighted.solver.tasks,
        q_nom,
        robot.elastic_v,
        damping=weighted.solver.damping,
        posture_gain=weighted.solver.posture_gain,
    )
    np.testing.assert_array_equal(weighted.solver.step(q), plain.step(q))


def test_com_consistent_posture_is_unweighted_away_from_the_limits(robot):
    # a 3 cm lateral CoM motion keeps every joint farther than the weighting's band: the
    # weighted reference is the unweighted one bit for bit (no scaling is applied at all)
    from wbc.tasks.posture_reference import LIMIT_MARGIN

    q_nom = robot.q0
    com0 = pin.centerOfMass(robot.model, robot.model.createData(), q_nom)
    weighted = ComConsistentPosture(robot, q_nom, TWO, limit_margin=LIMIT_MARGIN)
    plain = ComConsistentPosture(robot, q_nom, TWO)
    for k in range(800):
        target = com0 + np.array([0.0, 0.03 * np.sin(2 * np.pi * 0.3 * k * 1e-3), 0.0])
        q = weighted.update(k * 1e-3, target)
        assert weighted.solver.column_scales(q) is None
        np.testing.assert_array_equal(q, plain.update(k * 1e-3, target))


def test_com_consistent_posture_velocity_is_the_finite_difference(robot):
    q_nom = robot.q0
    ref = ComConsistentPosture(robot, q_nom, TWO, iterations=3)
    data = robot.model.createData()
    com0 = pin.centerOfMass(robot.model, data, q_nom)
    dt, w, a = 0.01, 2.0, 0.02
    q_prev, v_prev = None, None
    for k in range(8):
        t = k * dt
        target = com0 + np.array([0.0, a * np.sin(w * t), 0.0])
        q = ref.update(t, target).copy()
        if q_prev is not None:
            fd = pin.difference(robot.model, q_prev, q) / dt
            np.testing.assert_allclose(ref.velocity, fd, atol=1e-12)
            # At the midpoint, the velocity moves the CoM along the target (to O(dt²)) and
            # keeps the feet fixed.
            q_mid = pin.integrate(robot.model, q_prev, 0.5 * dt * ref.velocity)
            pin.computeJointJacobians(robot.model, data, q_mid)
            pin.updateFramePlacements(robot.model, data)
            jcom = pin.jacobianCenterOfMass(robot.model, data, q_mid)
            expected_dx = [0.0, a * w * np.cos(w * (t - dt / 2)), 0.0]
            np.testing.assert_allclose(jcom @ ref.velocity, expected_dx, atol=1e-4 * a * w)
            for c in TWO:
                jac = pin.getFrameJacobian(robot.model, data, robot.frame_id(c), LWA)
                assert np.abs(jac @ ref.velocity).max() < 1e-4 * a * w
            if v_prev is not None and k >= 3:
                np.testing.assert_allclose(ref.acceleration, (fd - v_prev) / dt, atol=1e-9)
            v_prev = fd
        q_prev = q


def test_com_consistent_posture_bad_inputs(robot):
    for iterations in (0, -1, 1.5):
        with pytest.raises(InvalidParameter):
            ComConsistentPosture(robot, robot.q0, TWO, iterations=iterations)  # type: ignore[arg-type]
    with pytest.raises(ContactNotFound):
        ComConsistentPosture(robot, robot.q0, ("l_foot",))


def test_com_consistent_posture_acceleration_starts_as_soon_as_two_velocities_exist(robot):
    ref = ComConsistentPosture(robot, robot.q0, TWO, iterations=3)
    com0 = pin.centerOfMass(robot.model, robot.model.createData(), robot.q0)
    dt, velocities = 0.01, []
    for k in range(3):
        t = k * dt
        ref.update(t, com0 + np.array([0.0, 0.5 * 0.2 * t * t, 0.0]))  # ÿ = 0.2 m/s²
        velocities.append(ref.velocity.copy())
    expected = (velocities[2] - velocities[1]) / dt
    assert np.abs(expected).max() > 1e-3
    np.testing.assert_allclose(ref.acceleration, expected, atol=1e-9)


def test_reference_limits_need_the_default_law(robot):
    from wbc.controllers import momentum_balance
    from wbc.experiments.balance import BalanceSpec

    for law in ("classical", "lemma2"):
        with pytest.raises(InvalidParameter):
            momentum_balance(robot, TWO, law, reference_limits=True)
        with pytest.raises(InvalidParameter):
            BalanceSpec(law=law, reference_limits=True)
    with pytest.raises(InvalidParameter):
        momentum_balance(robot, TWO, reference_limits="on")
