"""proxsuite's dense ProxQP behind the small :class:`Problem` / :class:`Solution` interface."""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import proxsuite

from ..exceptions import InvalidParameter
from .problem import Problem, Solution

_SOLVED = proxsuite.proxqp.QPSolverOutput.PROXQP_SOLVED
_STATUS_NAMES: dict[Any, str] = {}
"""proxsuite status → its name ("PROXQP_SOLVED"), filled as statuses are met."""


def _status_name(status: Any) -> str:
    name = _STATUS_NAMES.get(status)
    if name is None:
        name = _STATUS_NAMES[status] = str(status).rsplit(".", 1)[-1]
    return name


class ProxQPSolver:
    """A warm-started dense ProxQP for problems of a fixed structure.

    The problem sizes are fixed at construction; each :meth:`solve` updates the data and
    starts from the previous solution. The answer is checked here, not trusted: status,
    finiteness and primal residuals. proxsuite 0.8 reports an infeasible inequality set as
    MAX_ITER_REACHED (hence the iteration cap) and SOLVED for a box with l > u (hence
    :meth:`Problem.check`).

    Args:
        n: Number of variables.
        n_eq: Number of equality rows.
        n_in: Number of inequality rows.
        eps_abs: Absolute tolerance on the KKT residuals.
        max_iter: Iteration cap.
        tolerance: Largest primal residual accepted by our own check.
    """

    def __init__(
        self,
        n: int,
        n_eq: int,
        n_in: int,
        *,
        eps_abs: float = 1e-9,
        max_iter: int = 200,
        tolerance: float = 1e-6,
    ) -> None:
        self.n, self.n_eq, self.n_in = n, n_eq, n_in
        self.tolerance = tolerance
        self.eps_abs = eps_abs
        self.max_iter = max_iter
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
        if not self._initialized:
            qp.settings.initial_guess = proxsuite.proxqp.InitialGuess.NO_INITIAL_GUESS
            qp.init(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u)
            self._initialized = True
            qp.solve()
            qp.settings.initial_guess = (
                proxsuite.proxqp.InitialGuess.WARM_START_WITH_PREVIOUS_RESULT
            )
        else:
            qp.update(problem.H, problem.g, problem.A, problem.b, problem.C, problem.l, problem.u)
            qp.solve()
        elapsed = time.perf_counter() - start
        info = qp.results.info
        x = np.array(qp.results.x)
        raw_status = info.status
        status = _status_name(raw_status)
        if not np.isfinite(x).all():
            return Solution(False, "NON_FINITE", x, int(info.iter), elapsed, np.inf)
        residual = max(problem.equality_residual(x), problem.inequality_violation(x))
        solved = raw_status == _SOLVED
        found = solved and residual <= self.tolerance
        if solved and not found:
            status = "RESIDUAL_TOO_LARGE"
        if not found:
            self.reset()
        return Solution(found, status, x, int(info.iter), elapsed, residual)

    def reset(self) -> None:
        """Forget the warm start (the next solve starts cold)."""
        self._initialized = False
        self._qp = proxsuite.proxqp.dense.QP(self.n, self.n_eq, self.n_in)
        settings = self._qp.settings
        settings.eps_abs = self.eps_abs
        settings.eps_rel = 0.0
        settings.max_iter = self.max_iter
        settings.verbose = False
        settings.compute_timings = False
