"""The active-set shortcut against closed-form solutions, the KKT system and proxsuite."""

import numpy as np

from wbc.qp import INFINITY, Problem, ProxQPSolver
from wbc.qp.active_set import active_sides, solve_on_active_set

EPS = 1e-9


def spd(rng, n, cond=10.0):
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return q @ np.diag(np.geomspace(1.0, cond, n)) @ q.T


def box(h_diag, g, lower, upper):
    n = len(g)
    return Problem(np.diag(h_diag), g, np.zeros((0, n)), np.zeros(0), np.eye(n), lower, upper)


def box_case():
    """A box QP whose minimum clip(−g/h, l, u) has upper, lower and inactive rows."""
    h = np.array([1.0, 2.0, 4.0, 0.5])
    g = np.array([-3.0, 3.0, 0.4, 0.1])
    lower, upper = -np.ones(4), np.ones(4)
    return box(h, g, lower, upper), np.clip(-g / h, lower, upper), np.array([1, -1, 0, 0])


def test_the_right_active_set_gives_the_closed_form_box_minimum():
    problem, expected, sides = box_case()
    x, y, z = solve_on_active_set(problem, sides, EPS)
    # the equality QP is diagonal here: exact to a few ulps
    np.testing.assert_allclose(x, expected, rtol=0, atol=1e-14)
    assert y.shape == (0,)
    # stationarity H x + g + z = 0 gives the multipliers: z_0 = 3 − 1 = 2 > 0 on the upper
    # bound, z_1 = −(3 − 2) = −1 < 0 on the lower one, zero off the set
    np.testing.assert_allclose(z, -(problem.H @ x + problem.g), atol=1e-14)
    np.testing.assert_array_equal(active_sides(z, EPS), sides)


def test_a_wrong_active_set_is_refused():
    problem, _, sides = box_case()
    extra = sides.copy()
    extra[2] = 1  # row 2 is not at its bound: forcing it there needs a multiplier < 0
    assert solve_on_active_set(problem, extra, EPS) is None
    missing = sides.copy()
    missing[0] = 0  # without row 0, x_0 = 3 > 1 violates its upper bound
    assert solve_on_active_set(problem, missing, EPS) is None
    wrong_side = sides.copy()
    wrong_side[0] = -1  # x_0 pinned at its lower bound pulls the wrong way
    assert solve_on_active_set(problem, wrong_side, EPS) is None


def test_one_active_row_and_no_equality():
    """The smallest systems (one column, one multiplier) keep their shapes."""
    h, g = np.array([2.0, 1.0]), np.array([-4.0, 1.0])
    problem = box(h, g, -np.ones(2), np.ones(2))  # minimum (2, −1) clipped to (1, −1)
    x, _, z = solve_on_active_set(problem, np.array([1, -1], np.int8), EPS)
    np.testing.assert_allclose(x, [1.0, -1.0], atol=1e-15)
    one = box(h, np.array([-4.0, 0.5]), -np.ones(2), np.ones(2))  # (2, −0.5) → (1, −0.5)
    x, _, z = solve_on_active_set(one, np.array([1, 0], np.int8), EPS)
    assert x.shape == (2,) and z.shape == (2,)
    np.testing.assert_allclose(x, [1.0, -0.5], atol=1e-15)
    np.testing.assert_allclose(z, [2.0, 0.0], atol=1e-15)  # −(H x + g)_0 = −(2 − 4)


def test_dependent_or_too_many_rows_are_left_to_the_solver():
    rng = np.random.default_rng(3)
    n = 4
    c = rng.standard_normal((2, n))
    c = np.vstack((c, c[0]))  # row 2 repeats row 0: E H⁻¹ Eᵀ is singular
    problem = Problem(
        spd(rng, n), rng.standard_normal(n), np.zeros((0, n)), np.zeros(0), c,
        -np.ones(3), np.ones(3),
    )  # fmt: skip
    assert solve_on_active_set(problem, np.array([1, 0, 1], np.int8), EPS) is None
    square = Problem(
        np.eye(2), np.zeros(2), np.ones((1, 2)), np.ones(1), np.eye(2), -np.ones(2), np.ones(2)
    )
    assert solve_on_active_set(square, np.array([1, 1], np.int8), EPS) is None  # 3 rows > 2


def test_agrees_with_the_full_kkt_system_and_proxsuite_on_a_general_qp():
    rng = np.random.default_rng(7)
    n, n_eq, n_in = 12, 4, 20
    a, c = rng.standard_normal((n_eq, n)), rng.standard_normal((n_in, n))
    inside = rng.standard_normal(n)  # a strictly feasible point: the QP is feasible
    problem = Problem(
        spd(rng, n, cond=100.0),
        5.0 * rng.standard_normal(n),  # a pull away from it: some rows become active
        a,
        a @ inside,
        c,
        -INFINITY * np.ones(n_in),
        c @ inside + rng.uniform(0.1, 0.5, n_in),
    )
    solver = ProxQPSolver(n, n_eq, n_in, eps_abs=1e-10, active_set=False)
    reference = solver.solve(problem)
    assert reference.found
    sides = active_sides(np.asarray(solver._qp.results.z), EPS)
    assert 0 < np.count_nonzero(sides) <= n - n_eq  # the test needs active rows
    x, y, z = solve_on_active_set(problem, sides, EPS)
    # an independent factorisation: the full KKT matrix by LU
    rows = np.flatnonzero(sides)
    E = np.vstack((problem.A, problem.C[rows]))
    m = E.shape[0]
    kkt = np.block([[problem.H, E.T], [E, np.zeros((m, m))]])
    solution = np.linalg.solve(kkt, np.r_[-problem.g, problem.b, problem.u[rows]])
    # both backward stable; cond(KKT) here ≲ 1e4, so agreement to ≈ 1e-12 relative
    scale = np.abs(solution).max()
    np.testing.assert_allclose(x, solution[:n], atol=1e-10 * scale)
    np.testing.assert_allclose(y, solution[n : n + n_eq], atol=1e-10 * scale)
    np.testing.assert_allclose(z[rows], solution[n + n_eq :], atol=1e-10 * scale)
    # proxsuite stops at eps_abs = 1e-10 on the KKT residuals; H's condition 100 and the
    # rows' scale bound its error on x to ≈ 1e-8
    np.testing.assert_allclose(x, reference.x, atol=1e-7)


def test_proxqp_solver_takes_the_shortcut_while_the_active_set_holds():
    problem, expected, _ = box_case()
    solver = ProxQPSolver(4, 0, 4)
    first = solver.solve(problem)
    assert first.status == "PROXQP_SOLVED" and first.iterations > 0
    np.testing.assert_allclose(first.x, expected, atol=1e-7)
    # a small change of g keeps the active set: exact answer, no proxsuite iteration
    problem.g[2] = 0.8
    second = solver.solve(problem)
    assert second.found and second.status == "ACTIVE_SET" and second.iterations == 0
    np.testing.assert_allclose(second.x, np.clip(-problem.g / np.diag(problem.H), -1, 1), atol=0)
    # row 2 now hits its lower bound: the shortcut is refused and proxsuite solves
    problem.g[2] = 8.0
    third = solver.solve(problem)
    assert third.found and third.status == "PROXQP_SOLVED" and third.iterations > 0
    np.testing.assert_allclose(third.x, [1.0, -1.0, -1.0, -0.2], atol=1e-7)
    # and the new set is the next guess
    fourth = solver.solve(problem)
    assert fourth.status == "ACTIVE_SET"
    np.testing.assert_allclose(fourth.x, [1.0, -1.0, -1.0, -0.2], atol=1e-14)


def test_the_shortcut_can_be_turned_off_and_is_forgotten_on_reset():
    problem, _, _ = box_case()
    off = ProxQPSolver(4, 0, 4, active_set=False)
    assert [off.solve(problem).status for _ in range(2)] == ["PROXQP_SOLVED"] * 2
    on = ProxQPSolver(4, 0, 4)
    on.solve(problem)
    on.reset()
    assert on.solve(problem).status == "PROXQP_SOLVED"
