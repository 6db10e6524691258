"""proxsuite's dense ProxQP behind the small :class:`Problem` / :class:`Solution` interface."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import proxsuite

from ..exceptions import InvalidParameter, require_positive
from .active_set import active_sides, solve_on_active_set
from .problem import Problem, Solution

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_MAX_ITER = proxsuite.proxqp.QPSolverOutput.PROXQP_MAX_ITER_REACHED
_STATUS_NAMES: dict[Any, str] = {}
"""proxsuite status → its name ("PROXQP_SOLVED"), filled as statuses are met."""


def _status_name(status: Any) -> str:
    name = _STATUS_NAMES.get(status)
    if name is None:
        name = _STATUS_NAMES[status] = str(status).rsplit(".", 1)[-1]
    return name


MAX_ITER_IN = 20
"""Default cap on proxsuite's inner (semi-smooth Newton) iterations per outer iteration.

With 5, the soft contact-wrench solve was erratic: on one problem whose data differed only in
their last bits (the memory layout of BLAS's buffers), it converged in 45 iterations or hit
the 300-iteration cap (``tests/controllers/test_controller_math.py``,
``test_torque_limits_are_respected``); with 20 it converges in 54–59 every time, and the hard
QP of a normal tick, 1–5 iterations in all, never meets the cap."""

EPS_INFEASIBLE = 1e-9
"""proxsuite's ``eps_primal_inf``: how nearly exact a primal-infeasibility certificate must be.

proxsuite's default, 1e-4, declared feasible contact QPs infeasible: on the first tick an
arriving sole's f_z bounds leave [0, 0] ([0.05, 1.39] N beside a 2780 N cap), a cold
proxsuite returned PRIMAL_INFEASIBLE after 7 iterations with a primal residual of 278 N, where
an LP (HiGHS) finds the set feasible and proxsuite with 1e-6 or tighter solves it in 16
(``tests/qp/test_proxqp_solver.py``; the same report upstream: Simple-Robotics/proxsuite#445).
At the KKT tolerance (``eps_abs``) a false certificate needs the residuals' own precision; a
truly infeasible problem then runs to the iteration cap (≤ ``max_iter``) instead of stopping
early, as proxsuite 0.8 does on most of them anyway."""


class ProxQPSolver:
    """A warm-started dense ProxQP for problems of a fixed structure.

    The problem sizes are fixed at construction; each :meth:`solve` updates the data and
    starts from the previous solution. The answer is checked here, not trusted: status,
    finiteness and primal residuals. proxsuite 0.8 reports an infeasible inequality set as
    MAX_ITER_REACHED (hence the iteration cap) and SOLVED for a box with l > u (hence
    :meth:`Problem.check`).

    Bounded cost: proxsuite's ``settings.max_iter`` caps its *outer* (proximal) loop only;
    each outer iteration runs up to ``settings.max_iter_in`` (default 1500) semi-smooth Newton
    steps, and ``results.info.iter`` (what :attr:`Solution.iterations` reports) counts those
    steps. A cap of 300 "iterations" left as ``max_iter`` therefore allowed 300 × 1501 Newton
    steps (357 264 were measured, ≈ 2 s, on a badly scaled soft contact QP). Here
    ``max_iter`` caps the reported total: the inner loop gets ``max_iter_in`` steps, and
    proxsuite is called with ⌊budget / (max_iter_in + 1)⌋ outer iterations (it adds at most
    max_iter_in + 1 steps per outer iteration), then, while it stops on that cap with budget
    left, called again from its own result with what remains. So
    ``Solution.iterations ≤ max_iter`` always. A well-posed contact QP needs 1–5 steps.

    **The last active set first.** After a solve that was found, the next one first tries
    the previous solution's active set (:func:`wbc.qp.active_set.solve_on_active_set`, its
    KKT conditions checked to ``eps_abs``): when it holds, the answer is the QP's exact
    solution with no proxsuite iteration (status ``"ACTIVE_SET"``, 0 iterations) and is
    handed to proxsuite as its next warm start; when it does not, proxsuite solves as before.
    ``active_set=False`` turns the shortcut off.

    ``time_limit`` adds a wall-clock cap: the solve then runs in chunks of
    :attr:`CHUNK_OUTER` outer iterations, each warm-started from the previous chunk, and stops
    with status ``"TIME_LIMIT"`` once the elapsed time exceeds the limit (checked between
    chunks, so the overshoot is at most one chunk: ≤ CHUNK_OUTER (max_iter_in + 1) steps).
    It is off by default: a wall-clock cap makes results depend on the machine's load, the
    iteration cap bounds the cost deterministically.

    Args:
        n: Number of variables.
        n_eq: Number of equality rows.
        n_in: Number of inequality rows.
        eps_abs: Absolute tolerance on the KKT residuals.
        max_iter: Cap on the total number of (inner) iterations of one solve.
        tolerance: Largest primal residual accepted by our own check.
        max_iter_in: Cap on the inner iterations of one outer iteration.
        time_limit: Wall-clock cap of one solve [s], or None for none.
        eps_infeasible: proxsuite's ``eps_primal_inf`` (:data:`EPS_INFEASIBLE`).
        active_set: Try the last solution's active set before proxsuite.

    Raises:
        InvalidParameter: ``max_iter < max_iter_in + 1``, ``max_iter_in < 1``, or a
            ``time_limit`` that is not a number ≥ 0.
    """

    #: Outer iterations per chunk when a time limit is set.
    CHUNK_OUTER = 2

    def __init__(
        self,
        n: int,
        n_eq: int,
        n_in: int,
        *,
        eps_abs: float = 1e-9,
        max_iter: int = 200,
        tolerance: float = 1e-6,
        max_iter_in: int = MAX_ITER_IN,
        time_limit: float | None = None,
        eps_infeasible: float = EPS_INFEASIBLE,
        active_set: bool = True,
    ) -> None:
        self.n, self.n_eq, self.n_in = n, n_eq, n_in
        self.active_set = bool(active_set)
        #: The last found solution's active set (None: none yet, or forgotten by reset()).
        self._sides: np.ndarray | None = None
        self.eps_infeasible = require_positive("eps_infeasible", eps_infeasible)
        self.tolerance = tolerance
        self.eps_abs = eps_abs
        if isinstance(max_iter_in, bool) or not isinstance(max_iter_in, int) or max_iter_in < 1:
            raise InvalidParameter("max_iter_in", max_iter_in, "must be an integer >= 1")
        if (
            isinstance(max_iter, bool)
            or not isinstance(max_iter, int)
            or max_iter < max_iter_in + 1
        ):
            raise InvalidParameter(
                "max_iter", max_iter, f"must be an integer >= max_iter_in + 1 = {max_iter_in + 1}"
            )
        if time_limit is not None:
            time_limit = require_positive("time_limit", time_limit, allow_zero=True)
        self.max_iter = max_iter
        self.max_iter_in = max_iter_in
        #: proxsuite's outer-loop cap, so that max_iter_outer × (max_iter_in + 1) ≤ max_iter.
        self.max_iter_outer = max_iter // (max_iter_in + 1)
        self.time_limit = time_limit
        self._initialized = False
        self._qp: Any = None
        self.reset()

    def solve(self, problem: Problem, *, check: bool = True) -> Solution:
        """Solve ``problem`` (same sizes as at construction), warm-started.

        Args:
            problem: The QP.
            check: Validate the data first (:meth:`Problem.check`).
        """
        if check:
            problem.check()
        if (problem.n, problem.A.shape[0], problem.C.shape[0]) != (self.n, self.n_eq, self.n_in):
            raise InvalidParameter(
                "problem",
                (problem.n, problem.A.shape[0], problem.C.shape[0]),
                f"this solver is sized for (n, n_eq, n_in) = {(self.n, self.n_eq, self.n_in)}",
            )
        qp = self._qp
        start = time.perf_counter()
        if self._sides is not None:
            shortcut = solve_on_active_set(problem, self._sides, self.eps_abs)
            if shortcut is not None:
                x, y, z = shortcut
                residual = max(problem.equality_residual(x), problem.inequality_violation(x))
                if residual <= self.tolerance:
                    results = qp.results  # proxsuite's next warm start
                    results.x, results.y, results.z = x, y, z
                    self._sides = active_sides(z, self.eps_abs)
                    elapsed = time.perf_counter() - start
                    return Solution(True, "ACTIVE_SET", x.copy(), 0, elapsed, residual)
        if not self._initialized:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.init(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u)
            self._initialized = True
            iterations, timed_out = self._run(qp, start)
            qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
        else:
            qp.update(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u)
            iterations, timed_out = self._run(qp, start)
        elapsed = time.perf_counter() - start
        info = qp.results.info
        x = np.array(qp.results.x)
        raw_status = info.status
        status = "TIME_LIMIT" if timed_out else _status_name(raw_status)
        if not np.isfinite(x).all():
            self.reset()
            return Solution(False, "NON_FINITE", x, iterations, elapsed, np.inf)
        residual = max(problem.equality_residual(x), problem.inequality_violation(x))
        solved = raw_status == _SOLVED
        found = solved and residual <= self.tolerance
        if solved and not found:
            status = "RESIDUAL_TOO_LARGE"
        if not found:
            self.reset()
        elif self.active_set:
            self._sides = active_sides(np.asarray(qp.results.z), self.eps_abs)
        return Solution(found, status, x, iterations, elapsed, residual)

    def _run(self, qp: Any, start: float) -> tuple[int, bool]:
        """Run proxsuite under the caps; return (total inner iterations, stopped by the clock).

        Each call to proxsuite gets as many outer iterations as the remaining budget allows
        in the worst case (⌊budget / (max_iter_in + 1)⌋, at most CHUNK_OUTER with a time
        limit); while it stops on its outer cap with budget left, the solve continues from
        its own result (warm start), so the budget is used but never exceeded.
        """
        limit = self.time_limit
        settings = qp.settings
        first = settings.initial_guess
        per_outer = self.max_iter_in + 1
        budget = self.max_iter
        iterations = 0
        timed_out = False
        while True:
            outer = budget // per_outer
            if limit is not None:
                outer = min(outer, self.CHUNK_OUTER)
            settings.max_iter = outer
            qp.solve()
            used = int(qp.results.info.iter)
            iterations += used
            budget -= used
            settings.initial_guess = proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            if qp.results.info.status != _MAX_ITER or budget < per_outer:
                break
            if limit is not None and time.perf_counter() - start > limit:
                timed_out = True
                break
        settings.max_iter = self.max_iter_outer
        settings.initial_guess = first
        return iterations, timed_out

    def __getstate__(self) -> dict[str, Any]:
        """Pickle/copy support: proxsuite's solver object is not copied; the copy starts cold.

        An unpickled proxsuite 0.8.0 solver crashes the process in its next solve.
        """
        state = self.__dict__.copy()
        state["_qp"] = None
        return state

    def __setstate__(self, state: dict[str, Any]) -> None:
        """Restore the settings and make a new proxsuite solver (cold start)."""
        self.__dict__.update(state)
        self.reset()

    def reset(self) -> None:
        """Forget the warm start and the active set (the next solve starts cold)."""
        self._initialized = False
        self._sides = None
        self._qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in)
        settings = self._qp.settings
        settings.eps_abs = self.eps_abs
        settings.eps_rel = 0.0
        settings.eps_primal_inf = self.eps_infeasible
        settings.max_iter = self.max_iter_outer
        settings.max_iter_in = self.max_iter_in
        settings.verbose = False
        settings.compute_timings = False
