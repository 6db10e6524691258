"""The contact-wrench QP against closed-form solutions, scipy, and the contact physics."""

import math

import numpy as np
import pytest
from scipy.optimize import minimize

import wbc
from wbc.constraints import ContactWrenchConstraint
from wbc.exceptions import InfeasibleQP, InvalidParameter
from wbc.model.centroidal import CentroidalState
from wbc.qp.contact_wrench_qp import OK, SOFT, ContactWrenchQP

FMIN, MARGIN, FACETS = 10.0, 0.005, 4


@pytest.fixture(scope="module")
def robot():
    return wbc.load_robot("icub", geometry=False)


@pytest.fixture(scope="module")
def one_foot(robot):
    state = CentroidalState(robot, ("l_sole",))
    state.update(robot.q0_left_foot, np.zeros(robot.nv))
    return state


@pytest.fixture(scope="module")
def two_feet(robot):
    state = CentroidalState(robot, ("l_sole", "r_sole"))
    state.update(robot.q0, np.zeros(robot.nv))
    return state


def constraints_of(state):
    return [
        ContactWrenchConstraint(c, facets=FACETS, min_normal_force=FMIN, cop_margin=MARGIN)
        for c in state.contacts
    ]


def random_torque_map(rng, na, n):
    return rng.standard_normal((na, n)) * 0.05, rng.standard_normal(na) * 5.0


def admissible_violation(state, f):
    """Largest violation of the contact conditions, written from their definitions.

    Per contact, in its own frame: f_z ≥ f_min; tangential force inside the pyramid
    inscribed in the cone (facet normals at 2πi/n, inradius μ cos(π/n) f_z); CoP inside the
    sole shrunk by the margin; |τ_z| ≤ μ_t f_z.
    """
    worst = -math.inf
    for k, c in enumerate(state.contacts):
        rot = state.contact_rotations[k]
        force, torque = rot.T @ f[6 * k : 6 * k + 3], rot.T @ f[6 * k + 3 : 6 * k + 6]
        fz = force[2]
        worst = max(worst, FMIN - fz)
        for i in range(FACETS):
            th = 2 * math.pi * i / FACETS
            value = math.cos(th) * force[0] + math.sin(th) * force[1]
            worst = max(worst, value - c.friction * math.cos(math.pi / FACETS) * fz)
        (x0, x1), (y0, y1) = c.x_range, c.y_range
        cop_x_times_fz, cop_y_times_fz = -torque[1], torque[0]
        worst = max(
            worst,
            (x0 + MARGIN) * fz - cop_x_times_fz,
            cop_x_times_fz - (x1 - MARGIN) * fz,
            (y0 + MARGIN) * fz - cop_y_times_fz,
            cop_y_times_fz - (y1 - MARGIN) * fz,
            abs(torque[2]) - c.torsional_friction * fz,
        )
    return worst


def test_one_contact_without_active_inequalities_is_the_unique_momentum_solution(robot, one_foot):
    """X is 6×6 invertible: the momentum equality alone fixes f."""
    rng = np.random.default_rng(0)
    phi, t0 = random_torque_map(rng, robot.na, 6)
    hdot_star = np.array([1.0, -2.0, 3.0, 0.1, -0.2, 0.05])
    rhs = hdot_star - one_foot.gravity_wrench
    qp = ContactWrenchQP(constraints_of(one_foot), robot.na)
    result = qp.solve(phi, t0, one_foot.wrench_map, rhs, one_foot.contact_rotations)
    expected = np.linalg.solve(one_foot.wrench_map, rhs)
    assert admissible_violation(one_foot, expected) < -1e-3  # no inequality is active
    assert result.status == OK
    np.testing.assert_allclose(result.f, expected, atol=1e-6)
    # Physics: the total force is the weight plus m·ẍ_com, i.e. Ḣ = X f − m g e₃.
    np.testing.assert_allclose(one_foot.momentum_rate(result.f), hdot_star, atol=1e-6)


def kkt_solution(phi, t0, x_map, rhs, eps):
    """argmin ‖Φf + t₀‖² + ε‖f‖² s.t. X f = rhs, by its KKT system."""
    n = phi.shape[1]
    hess = 2 * (phi.T @ phi + eps * np.eye(n))
    kkt = np.block([[hess, x_map.T], [x_map, np.zeros((6, 6))]])
    return np.linalg.solve(kkt, np.r_[-2 * phi.T @ t0, rhs])[:n]


@pytest.mark.parametrize("eps", [1e-5, 1e-2])
def test_two_contacts_equality_only_is_the_kkt_minimum(robot, two_feet, eps):
    rng = np.random.default_rng(1)
    phi, t0 = random_torque_map(rng, robot.na, 12)
    rhs = np.array([0.5, 1.0, 2.0, 0.3, -0.1, 0.2]) - two_feet.gravity_wrench
    qp = ContactWrenchQP([], robot.na, n_contacts=2, regularization=eps)
    result = qp.solve(phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations)
    assert result.status == OK
    expected = kkt_solution(phi, t0, two_feet.wrench_map, rhs, eps)
    np.testing.assert_allclose(result.f, expected, rtol=1e-6, atol=1e-5)

    # And it is a minimum: feasible perturbations along the null space of X cost more.
    def cost(f):
        return np.sum((phi @ f + t0) ** 2) + eps * f @ f

    null = np.linalg.svd(two_feet.wrench_map)[2][6:].T
    for z in rng.standard_normal((5, 6)):
        assert cost(result.f + 1e-2 * null @ z) > cost(result.f)


def test_welded_mode_has_no_inequality_rows(robot, two_feet):
    qp = ContactWrenchQP([], robot.na, n_contacts=2)
    rng = np.random.default_rng(2)
    phi, t0 = random_torque_map(rng, robot.na, 12)
    prob = qp.problem(
        phi, t0, two_feet.wrench_map, -two_feet.gravity_wrench, two_feet.contact_rotations
    )
    assert prob.C.shape == (0, 12)
    assert prob.l.shape == prob.u.shape == (0,)
    assert prob.A.shape == (6, 12)
    # A tension (negative normal force) on one foot is allowed when welded.
    rhs = np.array([0, 0, 0, 0, 80.0, 0]) - two_feet.gravity_wrench  # large pitch moment
    result = qp.solve(phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations)
    assert result.status == OK
    np.testing.assert_allclose(two_feet.wrench_map @ result.f, rhs, atol=1e-6)


@pytest.mark.parametrize(
    "hdot_star",
    [
        np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0]),
        np.array([8.0, -5.0, 4.0, 0.5, 1.5, 0.3]),
        np.array([0.0, 25.0, 0.0, -6.0, 0.0, 0.0]),  # shifts weight: some rows active
    ],
    ids=["rest", "mixed", "lateral"],
)
def test_with_inequalities_the_solution_is_admissible_and_optimal(robot, two_feet, hdot_star):
    rng = np.random.default_rng(3)
    phi, t0 = random_torque_map(rng, robot.na, 12)
    rhs = hdot_star - two_feet.gravity_wrench
    qp = ContactWrenchQP(constraints_of(two_feet), robot.na)
    result = qp.solve(phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations)
    assert result.status == OK
    assert admissible_violation(two_feet, result.f) <= 1e-6
    np.testing.assert_allclose(two_feet.momentum_rate(result.f), hdot_star, atol=1e-6)
    assert qp.last_problem is not None
    assert qp.last_problem.C.shape == (2 * constraints_of(two_feet)[0].n_rows, 12)

    # Optimality against scipy's SLSQP on the same convex problem (independent solver).
    eps = qp.regularization

    def cost(f):
        return np.sum((phi @ f + t0) ** 2) + eps * f @ f

    ref = minimize(
        cost,
        np.linalg.lstsq(two_feet.wrench_map, rhs, rcond=None)[0],
        jac=lambda f: 2 * phi.T @ (phi @ f + t0) + 2 * eps * f,
        constraints=[
            {"type": "eq", "fun": lambda f: two_feet.wrench_map @ f - rhs},
            {"type": "ineq", "fun": lambda f: -admissible_rows(two_feet, f)},
        ],
        method="SLSQP",
        options={"ftol": 1e-12, "maxiter": 500},
    )
    assert ref.success
    assert cost(result.f) <= cost(ref.x) + 1e-6 * max(1.0, abs(cost(ref.x)))
    np.testing.assert_allclose(result.f, ref.x, atol=1e-3 * np.abs(ref.x).max())


def admissible_rows(state, f):
    """The same conditions as admissible_violation, as a vector of g(f) ≤ 0 rows."""
    rows = []
    for k, c in enumerate(state.contacts):
        rot = state.contact_rotations[k]
        force, torque = rot.T @ f[6 * k : 6 * k + 3], rot.T @ f[6 * k + 3 : 6 * k + 6]
        fz = force[2]
        rows.append(FMIN - fz)
        for i in range(FACETS):
            th = 2 * math.pi * i / FACETS
            rows.append(
                math.cos(th) * force[0]
                + math.sin(th) * force[1]
                - c.friction * math.cos(math.pi / FACETS) * fz
            )
        (x0, x1), (y0, y1) = c.x_range, c.y_range
        rows += [
            (x0 + MARGIN) * fz + torque[1],
            -torque[1] - (x1 - MARGIN) * fz,
            (y0 + MARGIN) * fz - torque[0],
            torque[0] - (y1 - MARGIN) * fz,
            torque[2] - c.torsional_friction * fz,
            -torque[2] - c.torsional_friction * fz,
        ]
    return np.array(rows)


def test_lateral_case_has_active_rows(robot, two_feet):
    """Guard for the test above: the "lateral" demand does touch the inequality set."""
    rng = np.random.default_rng(3)
    phi, t0 = random_torque_map(rng, robot.na, 12)
    rhs = np.array([0.0, 25.0, 0.0, -6.0, 0.0, 0.0]) - two_feet.gravity_wrench
    qp = ContactWrenchQP(constraints_of(two_feet), robot.na)
    f = qp.solve(phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations).f
    unconstrained = kkt_solution(phi, t0, two_feet.wrench_map, rhs, qp.regularization)
    assert admissible_violation(two_feet, unconstrained) > 1e-3
    assert np.max(admissible_rows(two_feet, f)) > -1e-6


def test_pulling_the_robot_up_is_soft_and_keeps_the_contacts_admissible(robot, two_feet):
    """Ḣ*_z = −2 m g asks for a negative total normal force: impossible with f_z ≥ f_min."""
    rng = np.random.default_rng(4)
    phi, t0 = random_torque_map(rng, robot.na, 12)
    hdot_star = np.array([0.0, 0.0, 2 * robot.mass * robot.gravity[2], 0.0, 0.0, 0.0])
    rhs = hdot_star - two_feet.gravity_wrench
    assert rhs[2] < 0
    qp = ContactWrenchQP(constraints_of(two_feet), robot.na)
    result = qp.solve(phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations)
    assert result.status == SOFT
    assert admissible_violation(two_feet, result.f) <= 1e-6
    # The least-squares momentum tracking pushes both normal forces to their minimum.
    normals = [
        (two_feet.contact_rotations[k].T @ result.f[6 * k : 6 * k + 3])[2] for k in range(2)
    ]
    np.testing.assert_allclose(normals, FMIN, atol=1e-2)
    # The next, feasible tick is solved hard again (the failure reset the warm start).
    ok = qp.solve(
        phi, t0, two_feet.wrench_map, -two_feet.gravity_wrench, two_feet.contact_rotations
    )
    assert ok.status == OK


def test_torque_limits_are_met_when_feasible_and_fail_when_not(robot, two_feet):
    rng = np.random.default_rng(5)
    phi, t0 = random_torque_map(rng, robot.na, 12)
    rhs = -two_feet.gravity_wrench
    free = ContactWrenchQP(constraints_of(two_feet), robot.na).solve(
        phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations
    )
    tau_free = phi @ free.f + t0
    limits = np.abs(tau_free) + 1.0
    worst = np.argmax(np.abs(tau_free))
    limits[worst] = 0.95 * abs(tau_free[worst])  # only this joint's limit binds
    limited = ContactWrenchQP(constraints_of(two_feet), robot.na, torque_limits=limits).solve(
        phi, t0, two_feet.wrench_map, rhs, two_feet.contact_rotations
    )
    assert limited.status == OK
    tau_limited = phi @ limited.f + t0
    assert np.all(np.abs(tau_limited) <= limits + 1e-6)
    assert abs(tau_limited[worst]) == pytest.approx(limits[worst], abs=1e-6)  # active
    assert np.abs(limited.f - free.f).max() > 1e-3  # the limit changed the answer
    # Torques that no wrench can reduce (Φ = 0, |t₀| > limit): neither hard nor soft works,
    # and the QP says so with InfeasibleQP, carrying the hard problem.
    qp = ContactWrenchQP(
        constraints_of(two_feet), robot.na, torque_limits=np.ones(robot.na), max_iter=100
    )
    t0_bad = np.full(robot.na, 5.0)
    with pytest.raises(InfeasibleQP) as err:
        qp.solve(0 * phi, t0_bad, two_feet.wrench_map, rhs, two_feet.contact_rotations)
    assert err.value.problem is qp.last_problem
    np.testing.assert_array_equal(err.value.problem.u[-robot.na :], 1.0 - t0_bad)
    hard, soft = qp.last_solutions
    assert not hard.found and not soft.found and err.value.status == soft.status


def test_bad_construction(robot, two_feet):
    cons = constraints_of(two_feet)
    with pytest.raises(InvalidParameter):
        ContactWrenchQP([], robot.na)  # no contact at all
    with pytest.raises(InvalidParameter):
        ContactWrenchQP([], robot.na, n_contacts=0)
    with pytest.raises(InvalidParameter):
        ContactWrenchQP(cons, robot.na, n_contacts=1)
    for eps in (0.0, -1e-5, float("nan")):
        with pytest.raises(InvalidParameter):
            ContactWrenchQP(cons, robot.na, regularization=eps)
