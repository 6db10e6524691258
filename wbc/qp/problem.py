"""A dense quadratic program you can inspect, and the solution record a solver returns."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import InvalidParameter

INFINITY = 1e20
"""Bound used for "no bound" (proxsuite's convention for one-sided rows)."""


@dataclass
class Problem:
    """min ½ xᵀ H x + gᵀ x  s.t.  A x = b,  l ≤ C x ≤ u.

    Attributes:
        H: Cost Hessian, symmetric positive semidefinite, shape (n, n).
        g: Cost gradient, shape (n,).
        A: Equality matrix, shape (n_eq, n).
        b: Equality right-hand side, shape (n_eq,).
        C: Inequality matrix, shape (n_in, n).
        l: Lower bounds, shape (n_in,); −INFINITY for none.
        u: Upper bounds, shape (n_in,); +INFINITY for none.
    """

    H: np.ndarray
    g: np.ndarray
    A: np.ndarray
    b: np.ndarray
    C: np.ndarray
    l: np.ndarray  # noqa: E741 - the standard name
    u: np.ndarray

    @property
    def n(self) -> int:
        """Number of variables."""
        return int(self.H.shape[0])

    def copy(self) -> Problem:
        """A problem with its own copies of every array."""
        return Problem(
            *(np.array(x) for x in (self.H, self.g, self.A, self.b, self.C, self.l, self.u))
        )

    def check(self) -> None:
        """Raise InvalidParameter when data are non-finite or a lower bound exceeds its upper.

        proxsuite 0.8 reports SOLVED for a box with l > u: this check runs before it.
        """
        n, n_eq, n_in = self.n, self.A.shape[0], self.C.shape[0]
        # One tuple comparison on the hot path; the loop only to name the culprit.
        shapes = (
            self.H.shape,
            self.g.shape,
            self.A.shape,
            self.b.shape,
            self.C.shape,
            self.l.shape,
            self.u.shape,
        )
        expected = ((n, n), (n,), (n_eq, n), (n_eq,), (n_in, n), (n_in,), (n_in,))
        if shapes != expected:
            for name, shape, want in zip("HgAbClu", shapes, expected, strict=True):
                if shape != want:
                    raise InvalidParameter(name, shape, f"must have shape {want}")
        # One reduction per array: this runs every control tick.
        total = self.H.sum() + self.g.sum() + self.A.sum() + self.b.sum() + self.C.sum()
        if not math.isfinite(total):
            for name in ("H", "g", "A", "b", "C"):
                if not np.all(np.isfinite(getattr(self, name))):
                    raise InvalidParameter(name, "non-finite entries", "QP data must be finite")
        if not (self.l <= self.u).all():
            if np.isnan(self.l).any() or np.isnan(self.u).any():
                raise InvalidParameter("l/u", "NaN", "QP bounds must not be NaN")
            bad = np.flatnonzero(self.l > self.u)
            raise InvalidParameter(
                "l", self.l[bad], f"lower bound above upper bound in rows {bad.tolist()}"
            )

    def equality_residual(self, x: np.ndarray) -> float:
        """Largest |A x − b|."""
        r = self.A @ x
        r -= self.b
        return float(np.abs(r, out=r).max(initial=0.0))

    def inequality_violation(self, x: np.ndarray) -> float:
        """Largest violation of l ≤ C x ≤ u."""
        cx = self.C @ x
        return max(float((self.l - cx).max(initial=0.0)), float((cx - self.u).max(initial=0.0)))

    def objective(self, x: np.ndarray) -> float:
        """½ xᵀ H x + gᵀ x."""
        return float(0.5 * x @ self.H @ x + self.g @ x)


@dataclass(frozen=True)
class Solution:
    """What a solver returned, after our own checks.

    Attributes:
        found: True when x is finite and meets every constraint within tolerance.
        status: The solver's status (e.g. "PROXQP_SOLVED"), "ACTIVE_SET" (the last
            solution's active set verified optimal, :mod:`wbc.qp.active_set`), or our
            verdict ("RESIDUAL_TOO_LARGE", "NON_FINITE", "TIME_LIMIT").
        x: The primal solution, shape (n,).
        iterations: Solver iterations: proxsuite's total inner (Newton) steps, at most the
            solver's ``max_iter`` (0 for "ACTIVE_SET").
        solve_time: Wall time of the solve [s].
        primal_residual: Largest equality or inequality violation found by our check.
    """

    found: bool
    status: str
    x: np.ndarray
    iterations: int
    solve_time: float
    primal_residual: float
