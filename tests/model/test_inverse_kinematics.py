"""The Gauss–Newton kinematic solver and its tasks: Jacobians by finite differences on the
manifold (``pin.integrate``), the fixed point's optimality, priorities and weights."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import wbc
from wbc.exceptions import ConvergenceError, InvalidParameter
from wbc.model.inverse_kinematics import ComPositionTask, FramePlacementTask, GaussNewtonIK
from wbc.model.standing import ComOverSupportTask, SoleFlatTask


@pytest.fixture(scope="module")
def icub():
    return wbc.load_robot("icub", geometry=False)


def _evaluate(robot, task, q):
    model, data = robot.model, robot.model.createData()
    pin.jacobianCenterOfMass(model, data, q, False)
    pin.updateFramePlacements(model, data)
    err, jac = np.zeros(task.dim), np.zeros((task.dim, model.nv))
    task.compute(model, data, err, jac)
    return err, jac


def _perturbed(robot, seed, size=0.05):
    rng = np.random.default_rng(seed)
    return pin.integrate(robot.model, robot.q0, size * rng.standard_normal(robot.nv))


def _tasks(robot, q_target):
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, q_target)
    foot = robot.contact("l_sole")
    return {
        "frame": FramePlacementTask(foot.frame_id, data.oMf[foot.frame_id]),
        "com": ComPositionTask(
            pin.centerOfMass(model, data, q_target) + np.array([0.01, -0.02, 0.0])
        ),
        "sole": SoleFlatTask(foot, 0.01),
        "support": ComOverSupportTask([robot.contact(c) for c in robot.contacts]),
    }


@pytest.mark.parametrize("name", ["frame", "com", "sole", "support"])
def test_task_jacobian_matches_finite_differences_on_the_manifold(icub, name):
    """(e(q ⊕ ε δ) − e(q ⊖ ε δ)) / 2ε = J δ + O(ε²). The frame task's rotation rows use the
    frame Jacobian, exact only where the rotation error vanishes: it is checked at its
    target (translation rows everywhere)."""
    q = _perturbed(icub, 1)
    task = _tasks(icub, q if name == "frame" else icub.q0)[name]
    _, jac = _evaluate(icub, task, q)
    rng = np.random.default_rng(2)
    eps = 1e-6
    for _ in range(3):
        delta = rng.standard_normal(icub.nv)
        e_plus, _ = _evaluate(icub, task, pin.integrate(icub.model, q, eps * delta))
        e_minus, _ = _evaluate(icub, task, pin.integrate(icub.model, q, -eps * delta))
        fd = (e_plus - e_minus) / (2 * eps)
        # central difference: O(ε²) truncation, O(1e-16 / ε) round-off
        np.testing.assert_allclose(fd, jac @ delta, atol=1e-8 * max(1.0, np.abs(fd).max()))


def test_solution_meets_the_tasks_nearest_the_posture(icub):
    """At the fixed point e = 0 and the posture pull p lies in the row space of J (no motion
    in the tasks' null space brings q nearer q_ref): the first-order optimality of
    min ‖q_ref ⊖ q‖² s.t. e(q) = 0."""
    q_ref = _perturbed(icub, 3, 0.1)
    tasks = [SoleFlatTask(icub.contact(c), 0.0) for c in icub.contacts]
    tasks.append(ComOverSupportTask([icub.contact(c) for c in icub.contacts]))
    solver = GaussNewtonIK(icub.model, tasks, q_ref, damping=0.0, max_step=0.2)
    q = solver.solve(q_ref, tol=1e-12)
    assert solver.residual < 1e-12
    # solve() stops on the task residual; the pull's null-space part, a linear rate, is then
    # ≈ 1e-7 rad: a few more steps reach the fixed point
    for _ in range(5):
        q = pin.integrate(icub.model, q, solver.step(q))
    solver.linearize(q)
    assert solver.residual < 1e-12
    jac = solver.levels[0].jac
    pull = pin.difference(icub.model, q, q_ref)
    assert np.linalg.norm(pull) > 1e-2  # the tasks moved it: a real test of the projection
    null_part = pull - np.linalg.pinv(jac) @ (jac @ pull)
    assert np.linalg.norm(null_part) < 1e-10 * np.linalg.norm(pull)


def test_frozen_coordinates_do_not_move(icub):
    frozen = [10, 11]
    q_ref = _perturbed(icub, 4, 0.1)
    tasks = [ComOverSupportTask([icub.contact(c) for c in icub.contacts])]
    q = GaussNewtonIK(icub.model, tasks, q_ref, frozen_v=frozen, damping=0.0).solve(q_ref)
    moved = pin.difference(icub.model, q_ref, q)
    assert np.abs(moved[frozen]).max() == 0.0 and np.abs(moved).max() > 1e-4


def test_higher_priority_wins_a_conflict(icub):
    """Two CoM targets A (level 0) and B (level 1): the CoM goes to A; swapped, to B."""
    com0 = pin.centerOfMass(icub.model, icub.model.createData(), icub.q0)
    a, b = com0 + np.array([0.02, 0.0, 0.0]), com0 + np.array([0.0, 0.03, -0.01])
    for first, second in ((a, b), (b, a)):
        tasks = [ComPositionTask(first, priority=0), ComPositionTask(second, priority=1)]
        solver = GaussNewtonIK(icub.model, tasks, icub.q0, damping=0.0)
        q = icub.q0.copy()
        for _ in range(20):
            q = pin.integrate(icub.model, q, solver.step(q))
        com = pin.centerOfMass(icub.model, icub.model.createData(), q)
        np.testing.assert_allclose(com, first, atol=1e-10)


def test_weights_share_a_conflict_within_a_level(icub):
    """One level, CoM to A with weight 1 and to B with weight 3: least squares puts it at
    (A + 3 B) / 4."""
    com0 = pin.centerOfMass(icub.model, icub.model.createData(), icub.q0)
    a, b = com0 + np.array([0.02, 0.0, 0.0]), com0 + np.array([0.0, 0.02, 0.0])
    tasks = [ComPositionTask(a, weight=1.0), ComPositionTask(b, weight=3.0)]
    solver = GaussNewtonIK(icub.model, tasks, icub.q0, damping=0.0)
    q = icub.q0.copy()
    for _ in range(20):
        q = pin.integrate(icub.model, q, solver.step(q))
    com = pin.centerOfMass(icub.model, icub.model.createData(), q)
    np.testing.assert_allclose(com, (a + 3 * b) / 4, atol=1e-10)


def test_steps_are_capped_and_unreachable_targets_raise(icub):
    com0 = pin.centerOfMass(icub.model, icub.model.createData(), icub.q0)
    solver = GaussNewtonIK(
        icub.model,
        [ComPositionTask(com0 + np.array([5.0, 0, 0]))],
        icub.q0,
        damping=1e-12,
        max_step=0.1,
    )
    assert np.linalg.norm(solver.step(icub.q0)) == pytest.approx(0.1, rel=1e-12)
    with pytest.raises(ConvergenceError, match="kinematic tasks not met"):
        solver.solve(icub.q0, max_iterations=5)


@pytest.mark.parametrize(
    "kwargs",
    [
        {"tasks": []},
        {"damping": -1.0},
        {"damping": float("nan")},
        {"max_step": 0.0},
        {"posture_gain": 0.0},
        {"posture_gain": 1.5},
        {"posture_gain": float("nan")},
        {"limit_margin": -0.01},
        {"limit_zone": 0.0},
        {"limit_rate": 0.0},
        {"limit_rate": 1.5},
        {"limit_rate": float("nan")},
    ],
)
def test_bad_solver_arguments(icub, kwargs):
    args = {"tasks": [ComPositionTask(np.zeros(3))], **kwargs}
    with pytest.raises(InvalidParameter):
        GaussNewtonIK(icub.model, q_posture=icub.q0, **args)


def test_posture_gain_keeps_the_fixed_point(icub):
    """The posture gain α changes the rate of the pull, not where it ends: iCub's two feet held
    and the CoM moved 2 cm sideways (where plain Gauss–Newton still converges), α = 1 and
    α = 0.2 reach the same nearest configuration. Both iterate to a step below 1e-13; the
    damping λ = 1e-12 of the pseudo-inverse moves the fixed point by ≈ α λ/σ² ‖p‖ with
    σ² ≳ 1e-3 the smallest eigenvalue of J Jᵀ and ‖p‖ ≈ 0.1 (2e-10 measured), so they
    agree to 1e-9 (the radius of the α = 1 iteration here is 0.37)."""
    contacts = icub.contact_set("two-feet")
    q0 = icub.standing_configuration(contacts)
    model, data = icub.model, icub.model.createData()
    pin.framesForwardKinematics(model, data, q0)
    target = pin.centerOfMass(model, data, q0) + np.array([0.0, 0.02, 0.0])
    ends = []
    for alpha in (1.0, 0.2):
        feet = [
            FramePlacementTask(c.frame_id, data.oMf[c.frame_id])
            for c in icub.contact_list(contacts)
        ]
        solver = GaussNewtonIK(model, [*feet, ComPositionTask(target)], q0, posture_gain=alpha)
        q = q0.copy()
        for _ in range(2000):
            dq = solver.step(q)
            q = pin.integrate(model, q, dq)
            if np.abs(dq).max() < 1e-13:
                break
        assert np.abs(dq).max() < 1e-13
        ends.append(q)
    np.testing.assert_allclose(pin.difference(model, ends[0], ends[1]), 0.0, atol=1e-9)


def test_a_copied_solver_steps_like_the_original(icub):
    """Each level's task rows are views into its stacked buffers; a deep copy or unpickling
    makes them again in the copy (copied views would be arrays of their own, never read:
    the copy's step was then wrong). Same algorithm on the same inputs: bit-identical."""
    import copy
    import pickle

    q_ref = _perturbed(icub, 4, 0.1)
    tasks = [SoleFlatTask(icub.contact(c), 0.0) for c in icub.contacts]
    tasks.append(ComOverSupportTask([icub.contact(c) for c in icub.contacts]))
    solver = GaussNewtonIK(icub.model, tasks, q_ref, damping=1e-6, max_step=0.2)
    for clone in (copy.deepcopy(solver), pickle.loads(pickle.dumps(solver))):
        for level in clone.levels:
            for _, err, jac, _ in level.rows:
                assert np.shares_memory(err, level.err) and np.shares_memory(jac, level.jac)
        np.testing.assert_array_equal(clone.step(q_ref).copy(), solver.step(q_ref).copy())
