"""The proxsuite adapter against closed-form QP solutions, and its own checks."""

import time

import numpy as np
import pytest

from wbc.exceptions import InvalidParameter
from wbc.qp import INFINITY, Problem, ProxQPSolver, Solution


def spd(rng, n, cond=10.0):
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    return q @ np.diag(np.geomspace(1.0, cond, n)) @ q.T


def no_inequalities(n):
    return np.zeros((0, n)), np.zeros(0), np.zeros(0)


def box_problem(h_diag, g, lower, upper):
    n = len(g)
    return Problem(np.diag(h_diag), g, np.zeros((0, n)), np.zeros(0), np.eye(n), lower, upper)


def test_equality_qp_matches_its_kkt_solution():
    rng = np.random.default_rng(0)
    n, m = 8, 3
    h, g = spd(rng, n), rng.standard_normal(n)
    a, b = rng.standard_normal((m, n)), rng.standard_normal(m)
    kkt = np.block([[h, a.T], [a, np.zeros((m, m))]])
    expected = np.linalg.solve(kkt, np.r_[-g, b])[:n]
    solver = ProxQPSolver(n, m, 0)
    problem = Problem(h, g, a, b, *no_inequalities(n))
    before = time.perf_counter()
    sol = solver.solve(problem)
    outer = time.perf_counter() - before
    assert isinstance(sol, Solution)
    assert sol.found and sol.status == "PROXQP_SOLVED"
    np.testing.assert_allclose(sol.x, expected, atol=1e-8)
    assert sol.primal_residual <= 1e-8
    assert 0 < sol.iterations <= solver.max_iter
    # solve_time is in seconds and times this one solve: it fits inside the span measured
    # around the call on the same monotonic clock (a µs or a cumulative time would not)
    assert 0 < sol.solve_time <= outer


def test_box_qp_matches_the_projection_of_the_unconstrained_minimum():
    """With a diagonal Hessian, the box-constrained minimum is clip(−H⁻¹g, l, u)."""
    rng = np.random.default_rng(1)
    n = 10
    h_diag = rng.uniform(0.5, 5, n)
    g = rng.standard_normal(n) * 3
    lower = -0.4 * np.ones(n)
    upper = 0.4 * np.ones(n)
    lower[0], upper[1] = -INFINITY, INFINITY  # one-sided rows
    expected = np.clip(-g / h_diag, lower, upper)
    assert np.sum((expected == lower) | (expected == upper)) >= 3  # some bounds are active
    sol = ProxQPSolver(n, 0, n).solve(box_problem(h_diag, g, lower, upper))
    assert sol.found
    np.testing.assert_allclose(sol.x, expected, atol=1e-8)


def test_infeasible_inequalities_are_reported_not_found_within_the_cap():
    """x₀ ≥ 1 and x₀ ≤ −1: proxsuite 0.8 says MAX_ITER_REACHED, the adapter says not found."""
    n = 3
    c = np.zeros((2, n))
    c[:, 0] = 1.0
    prob = Problem(
        np.eye(n),
        np.zeros(n),
        np.zeros((0, n)),
        np.zeros(0),
        c,
        np.array([1.0, -INFINITY]),
        np.array([INFINITY, -1.0]),
    )
    solver = ProxQPSolver(n, 0, 2, max_iter=150)
    start = time.perf_counter()
    sol = solver.solve(prob)
    assert time.perf_counter() - start < 5.0
    assert not sol.found
    assert sol.status != "PROXQP_SOLVED"
    assert sol.iterations <= 150
    assert sol.primal_residual >= 0.5  # it cannot be closer than 1 to both rows


def test_a_feasible_contact_qp_is_not_declared_infeasible():
    """The hard QP of an arriving sole's first loaded tick (f_z in [0.05, 1.39] N).

    Recorded from ``tests/controllers/test_runtime_stack.py`` (t = 0.801 s of the T = 0.4 s
    remove/add run), where proxsuite's default ``eps_primal_inf`` (1e-4) reported it
    PRIMAL_INFEASIBLE on some last-bit variants of the data (the controller's FAILED tick).
    Feasibility is checked independently by an LP (HiGHS); the adapter must then solve it to
    its own residual check (1e-6, far above the 1e-9 KKT tolerance).
    """
    from pathlib import Path

    from scipy.optimize import linprog

    data = np.load(Path(__file__).parent / "data" / "arriving_sole_qp.npz")
    prob = Problem(*(data[k] for k in ("H", "g", "A", "b", "C", "l", "u")))
    finite = prob.l > -INFINITY
    lp = linprog(
        np.zeros(prob.n),
        A_ub=np.vstack([prob.C, -prob.C[finite]]),
        b_ub=np.concatenate([prob.u, -prob.l[finite]]),
        A_eq=prob.A,
        b_eq=prob.b,
        bounds=(None, None),
        method="highs",
    )
    assert lp.status == 0  # a feasible point exists
    rng = np.random.default_rng(1)
    for trial in range(20):
        # the failure depended on the data's last bits: relative perturbations of 1e-13
        h = prob.H * (1.0 + 1e-13 * rng.standard_normal(prob.H.shape)) if trial else prob.H
        variant = Problem(0.5 * (h + h.T), prob.g, prob.A, prob.b, prob.C, prob.l, prob.u)
        sol = ProxQPSolver(prob.n, 6, prob.C.shape[0], max_iter=300).solve(variant)
        assert sol.found, (trial, sol.status, sol.iterations, sol.primal_residual)


def test_lower_above_upper_raises_before_solving():
    n = 4
    prob = box_problem(np.ones(n), np.zeros(n), np.zeros(n), np.ones(n))
    prob.l[2] = 2.0  # l > u on row 2
    with pytest.raises(InvalidParameter) as info:
        prob.check()
    assert "[2]" in str(info.value)
    solver = ProxQPSolver(n, 0, n)

    class Untouchable:
        def __getattr__(self, name):
            raise AssertionError(f"the solver was used ({name}) before the data were checked")

    real = solver._qp
    solver._qp = Untouchable()
    with pytest.raises(InvalidParameter):
        solver.solve(prob)
    solver._qp = real
    prob.l[2] = 0.0
    sol = solver.solve(prob)
    assert sol.found
    np.testing.assert_allclose(sol.x, 0.0, atol=1e-9)


@pytest.mark.parametrize("field", ["H", "g", "A", "b", "C", "l", "u"])
def test_nan_data_raise(field):
    n = 3
    rng = np.random.default_rng(2)
    prob = Problem(
        spd(rng, n),
        rng.standard_normal(n),
        np.ones((1, n)),
        np.ones(1),
        np.eye(n),
        -np.ones(n),
        np.ones(n),
    )
    getattr(prob, field).flat[0] = np.nan
    with pytest.raises(InvalidParameter):
        ProxQPSolver(n, 1, n).solve(prob)


@pytest.mark.parametrize("field", ["H", "g", "A", "b", "C"])
def test_infinite_matrix_data_raise(field):
    n = 2
    prob = box_problem(np.ones(n), np.zeros(n), -np.ones(n), np.ones(n))
    if field in ("A", "b"):
        prob.A, prob.b = np.ones((1, n)), np.zeros(1)
    getattr(prob, field).flat[0] = np.inf
    with pytest.raises(InvalidParameter):
        prob.check()


def test_warm_start_gives_the_cold_answer_on_slowly_changing_problems():
    rng = np.random.default_rng(3)
    n, m, n_in = 6, 2, 6
    h0 = spd(rng, n)
    a = rng.standard_normal((m, n))
    g0, dg = rng.standard_normal(n), rng.standard_normal(n)
    warm = ProxQPSolver(n, m, n_in)
    warm_iters = cold_iters = 0
    for k in range(30):
        s = 0.02 * k
        prob = Problem(
            h0 + s * np.eye(n),
            g0 + s * dg,
            a,
            np.array([0.1 * np.sin(s), 0.2]),
            np.eye(n),
            -0.3 * np.ones(n),
            0.3 * np.ones(n),
        )
        sol_w = warm.solve(prob)
        sol_c = ProxQPSolver(n, m, n_in).solve(prob)
        assert sol_w.found and sol_c.found
        # two stops at eps_abs = 1e-9 on the KKT residuals from different starts, H's smallest
        # eigenvalue ≥ 1, its condition ≤ 10, six active bounds at most: measured ≤ 3.6e-8, the
        # same with proxsuite's SSE2 and AVX2 builds (the solver does not use BLAS)
        np.testing.assert_allclose(sol_w.x, sol_c.x, atol=1e-7)
        assert prob.inequality_violation(sol_w.x) <= 1e-7
        assert prob.equality_residual(sol_w.x) <= 1e-7
        if k:
            warm_iters += sol_w.iterations
            cold_iters += sol_c.iterations
    assert warm_iters <= cold_iters


def test_after_a_failure_the_next_solve_is_cold_and_correct():
    n = 2
    solver = ProxQPSolver(n, 0, n, max_iter=50)
    bad = box_problem(np.ones(n), np.zeros(n), np.array([1.0, -INFINITY]), np.array([1.0, 1.0]))
    bad.C = np.array([[1.0, 0.0], [1.0, 0.0]])
    bad.u[1] = -1.0  # x₀ = 1 and x₀ ≤ −1
    assert not solver.solve(bad).found
    good = box_problem(np.array([1.0, 2.0]), np.array([-0.5, 4.0]), -np.ones(n), np.ones(n))
    sol = solver.solve(good)
    assert sol.found
    np.testing.assert_allclose(sol.x, [0.5, -1.0], atol=1e-9)


def test_our_residual_check_overrides_a_solved_status():
    """A tolerance no answer can meet: the status becomes RESIDUAL_TOO_LARGE, not found."""
    n = 2
    prob = box_problem(np.ones(n), np.array([-3.0, 0.0]), -np.ones(n), np.ones(n))
    sol = ProxQPSolver(n, 0, n, tolerance=-1.0).solve(prob)
    assert not sol.found
    assert sol.status == "RESIDUAL_TOO_LARGE"


def test_problem_helpers_against_direct_formulas():
    rng = np.random.default_rng(4)
    n = 5
    h, g = spd(rng, n), rng.standard_normal(n)
    a, b = rng.standard_normal((2, n)), rng.standard_normal(2)
    c = rng.standard_normal((3, n))
    x = rng.standard_normal(n)
    cx = c @ x
    lower, upper = cx + np.array([0.5, -1.0, -2.0]), cx + np.array([1.0, 0.0, 0.25])
    prob = Problem(h, g, a, b, c, lower, upper)
    assert prob.n == n
    assert prob.objective(x) == pytest.approx(0.5 * x @ h @ x + g @ x)
    assert prob.equality_residual(x) == pytest.approx(np.abs(a @ x - b).max())
    assert prob.inequality_violation(x) == pytest.approx(0.5)  # row 0 is 0.5 below its lower


def test_a_problem_of_the_wrong_size_raises_invalid_parameter():
    n = 3
    prob = Problem(
        np.eye(n),
        np.zeros(n),
        np.zeros((0, n)),
        np.zeros(0),
        np.eye(2, n),
        -np.ones(2),
        np.ones(2),
    )
    with pytest.raises(InvalidParameter):
        ProxQPSolver(n, 0, n).solve(prob)


# ---------------------------------------------------------------- bounded cost
def badly_scaled_problem():
    """f ≥ 10⁶ with a Hessian of condition 10¹² and eps_abs = 1e-9: proxsuite cannot converge.

    Each of its outer iterations then spends many inner (Newton) steps: 20 outer iterations
    took 6428 steps when measured, which is how a cap of 300 once let 357 264 through.
    """
    rng = np.random.default_rng(0)
    n = 12
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    h = q @ np.diag(np.geomspace(1e-4, 1e8, n)) @ q.T
    g = 1e4 * rng.standard_normal(n)
    return Problem(
        h, g, np.zeros((0, n)), np.zeros(0), np.eye(n), np.full(n, 1e6), np.full(n, INFINITY)
    )


def test_the_badly_scaled_problem_needs_many_inner_steps_per_outer_iteration():
    """Guard for the cap tests: proxsuite's own max_iter caps outer iterations only."""
    import proxsuite

    p = badly_scaled_problem()
    qp = proxsuite.proxqp.dense.QP(p.n, 0, p.n)
    qp.settings.eps_abs, qp.settings.eps_rel, qp.settings.max_iter = 1e-9, 0.0, 20
    qp.init(p.H, p.g, None, None, p.C, p.l, p.u)
    qp.solve()
    assert qp.results.info.iter > 10 * 20  # far more steps than the 20 "iterations" asked


@pytest.mark.parametrize("max_iter,max_iter_in", [(300, 10), (100, 1), (60, 59), (1000, 30)])
def test_the_iteration_cap_bounds_the_total_iterations(max_iter, max_iter_in):
    solver = ProxQPSolver(12, 0, 12, max_iter=max_iter, max_iter_in=max_iter_in)
    assert solver.max_iter_outer * (max_iter_in + 1) <= max_iter
    for _ in range(3):  # cold, then after the reset a failure causes
        sol = solver.solve(badly_scaled_problem())
        assert not sol.found and sol.status == "PROXQP_MAX_ITER_REACHED"
        assert 0 < sol.iterations <= max_iter


def test_a_zero_time_limit_stops_after_one_chunk():
    """The clock is read between chunks of CHUNK_OUTER outer iterations: a limit of 0 s
    stops after the first chunk whatever the machine's speed (no wall-clock assertion)."""
    solver = ProxQPSolver(12, 0, 12, max_iter=300, max_iter_in=10, time_limit=0.0)
    sol = solver.solve(badly_scaled_problem())
    assert not sol.found and sol.status == "TIME_LIMIT"
    assert 0 < sol.iterations <= ProxQPSolver.CHUNK_OUTER * (10 + 1)


def test_a_generous_time_limit_changes_neither_the_answer_nor_the_cap():
    rng = np.random.default_rng(5)
    n = 8
    h, g = spd(rng, n, cond=1e3), 5 * rng.standard_normal(n)
    prob = box_problem(np.ones(n), g, -0.2 * np.ones(n), 0.2 * np.ones(n))
    prob.H = h
    plain = ProxQPSolver(n, 0, n).solve(prob)
    chunked = ProxQPSolver(n, 0, n, time_limit=1e6).solve(prob)
    assert plain.found and chunked.found
    # both certified to eps_abs = 1e-9 on the KKT residuals of a problem with cond(H) = 1e3
    np.testing.assert_allclose(chunked.x, plain.x, atol=1e-6)
    capped = ProxQPSolver(12, 0, 12, max_iter=120, time_limit=1e6).solve(badly_scaled_problem())
    assert capped.status == "PROXQP_MAX_ITER_REACHED" and capped.iterations <= 120


@pytest.mark.parametrize(
    "kwargs",
    [
        {"max_iter": 10, "max_iter_in": 10},
        {"max_iter_in": 0},
        {"max_iter": 2.5},
        {"time_limit": -1.0},
        {"time_limit": float("nan")},
    ],
)
def test_bad_caps_raise(kwargs):
    with pytest.raises(InvalidParameter):
        ProxQPSolver(2, 0, 2, **kwargs)


def test_a_pickled_or_copied_solver_solves_like_the_original():
    """proxsuite's solver object is not copied (an unpickled one crashed the process in its
    next solve): the copy makes its own, keeps the settings and starts cold. Both solve the
    KKT system to proxsuite's eps_abs (1e-9 on the residuals; κ(H) = 10): 1e-8 apart."""
    import copy
    import pickle

    rng = np.random.default_rng(1)
    n, m = 6, 2
    h, g = spd(rng, n), rng.standard_normal(n)
    problem = Problem(
        h, g, rng.standard_normal((m, n)), rng.standard_normal(m), *no_inequalities(n)
    )
    solver = ProxQPSolver(n, m, 0, max_iter=60)
    first = solver.solve(problem)
    for clone in (pickle.loads(pickle.dumps(solver)), copy.deepcopy(solver)):
        assert clone._qp is not solver._qp and clone.max_iter == 60
        again = clone.solve(problem)
        assert again.found
        np.testing.assert_allclose(again.x, first.x, atol=1e-8)
    assert solver.solve(problem).found  # the original still works
