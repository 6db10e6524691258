"""The contact-wrench QP of momentum-based balancing, assembled in this one place.

Decision vector (the only layout in wbc): f = (f_1, …, f_nc) ∈ R^{6 n_c}, each f_k = (force,
torque) at contact frame k's origin, expressed LOCAL_WORLD_ALIGNED.

Hard problem::

    min_f ‖Φ f + t₀‖² + ε ‖f‖²
    s.t.  X f = Ḣ* − (m g, 0)            (momentum task)
          G_k f_k ≤ h_k                   (friction pyramid, f_z ≥ f_min, CoP, torsion)
          τ_min ≤ Φ f + t₀ ≤ τ_max        (optional actuated torque limits)
          E f = e                         (optional: wrenches the torques can produce)

where τ(f) = Φ f + t₀ is the affine torque map of the controller. The rows E f = e appear
when passive (elastic) joints make some contact wrenches unreachable by any actuator torque.

With joint-acceleration rows (the joint position and velocity limits kept in discrete time,
:mod:`wbc.constraints.joint_limits`) the decision vector is x = (f, δ), δ ∈ R^na a torque
correction acting through the null-space projector N_Λ of the contact constraints, so that
τ = Φ f + t₀ + N_Λ δ, and the problem is::

    min_{f,δ} ‖Φ f + t₀‖² + ε ‖f‖² + w_δ ‖δ‖²
    s.t.  the rows above, the torque-limit rows on Φ f + t₀ + N_Λ δ,
          a_lo ≤ D f + D_δ δ + d ≤ a_hi   (q̈_a(f, δ) of the actuated joints)

N_Λ δ changes neither the contact accelerations (Λ N_Λ = 0) nor the momentum rate (X f + m g),
so the momentum task and the contacts are kept; it gives the joint-limit rows the authority
over the joint accelerations that f alone lacks (with both feet fixed the internal wrenches
move no joint, and on one foot the momentum task fixes f). δ appears in the cost alone, so
where the rows are inactive δ = 0 and f is the solution without them: the law is unchanged
away from the limits.

When the problem is infeasible the soft problem moves the momentum equality into the cost
with weight w (status ``SOFT``); when that fails too, :meth:`ContactWrenchQP.solve` raises
:class:`~wbc.exceptions.InfeasibleQP` carrying the hard problem, and the caller keeps its last
safe torques (the controller's status ``FAILED``). Each solve is capped in iterations (and
optionally in time): see :class:`~wbc.qp.ProxQPSolver`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ..constraints.contact_wrench import ContactWrenchConstraint
from ..exceptions import InfeasibleQP, InvalidParameter
from .problem import INFINITY, Problem, Solution
from .proxqp_solver import MAX_ITER_IN, ProxQPSolver

OK, SOFT, FAILED = "OK", "SOFT", "FAILED"
STATUSES = (OK, SOFT, FAILED)


@dataclass(frozen=True)
class WrenchSolution:
    """Result of :meth:`ContactWrenchQP.solve`.

    Attributes:
        status: ``"OK"`` (hard problem solved) or ``"SOFT"`` (momentum tracked in least
            squares). With no certified solution :meth:`ContactWrenchQP.solve` raises
            :class:`~wbc.exceptions.InfeasibleQP` instead; ``"FAILED"`` is the controller's
            status for that tick.
        f: Contact wrenches, LOCAL_WORLD_ALIGNED, shape (6 n_c,) [N, N·m].
        solution: The last solver answer (hard or soft problem).
        torque_correction: N_Λ δ, shape (na,) [N·m], to add to Φ f + t₀ (None: a QP
            without joint-acceleration rows).
    """

    status: str
    f: np.ndarray
    solution: Solution
    torque_correction: np.ndarray | None = None


@dataclass(frozen=True)
class JointRows:
    """The joint-acceleration rows of one tick: a_lo ≤ D f + D_δ δ + d ≤ a_hi.

    Attributes:
        wrench_map: D, shape (m, 6 n_c) [rad/s² per N or N·m].
        null_projector: N_Λ, shape (na, na): the correction torque is N_Λ δ [N·m].
        correction_map: D_δ (= S M⁻¹ B N_Λ for the rows' joints S), shape (m, na).
        lower: a_lo − d, shape (m,) [rad/s²].
        upper: a_hi − d, shape (m,) [rad/s²].
    """

    wrench_map: np.ndarray
    null_projector: np.ndarray
    correction_map: np.ndarray
    lower: np.ndarray
    upper: np.ndarray


class ContactWrenchQP:
    """Fixed-structure, warm-started contact-wrench QP (see the module docstring).

    Args:
        constraints: One :class:`ContactWrenchConstraint` per active contact, or an empty
            sequence for welded (bilateral) contacts, whose wrenches are unconstrained.
        n_torques: Number of actuated torques na.
        n_contacts: Number of contacts n_c (default: one per constraint).
        n_consistency: Number of rows of E f = e (passive directions of the torque map).
        torque_limits: |τ| bounds, shape (na,) [N·m], or None for no torque-limit rows.
        n_joint_rows: Number of joint-acceleration rows (0: none, and no δ), filled at each
            tick from :meth:`solve`'s ``joint_rows`` (:class:`JointRows`).
        correction_weight: w_δ, the weight of ‖δ‖² relative to ‖τ‖².
        regularization: ε, the weight of ‖f‖² relative to ‖τ‖².
        soft_weight: w, the weight of the momentum error in the soft problem.
        max_iter: Cap on the iterations of each solve (hard, then soft): a tick costs at most
            2 max_iter iterations, 3 max_iter with :attr:`cold_retry` or when the compiled
            tick's own hard solve came first (:class:`~wbc.qp.ProxQPSolver`).
        max_iter_in: Cap on the inner iterations of one proxsuite outer iteration.
        time_limit: Wall-clock cap of each solve [s], or None (default: the iteration cap
            alone bounds the cost, reproducibly).
    """

    def __init__(
        self,
        constraints: Sequence[ContactWrenchConstraint],
        n_torques: int,
        *,
        n_contacts: int | None = None,
        n_consistency: int = 0,
        torque_limits: np.ndarray | None = None,
        n_joint_rows: int = 0,
        correction_weight: float = 1.0,
        regularization: float = 1e-5,
        soft_weight: float = 1e4,
        max_iter: int = 300,
        max_iter_in: int = MAX_ITER_IN,
        time_limit: float | None = None,
    ) -> None:
        nc = len(constraints) if n_contacts is None else n_contacts
        if nc < 1:
            raise InvalidParameter("contacts", (), "the wrench QP needs at least one contact")
        if constraints and len(constraints) != nc:
            raise InvalidParameter("constraints", len(constraints), f"give one per contact ({nc})")
        if not regularization > 0:
            raise InvalidParameter("regularization", regularization, "must be > 0")
        self.constraints = list(constraints)
        self.n = 6 * nc
        self.n_torques = n_torques
        self.regularization = regularization
        self.soft_weight = soft_weight
        rows = [c.n_rows for c in self.constraints]
        self._offsets = np.concatenate([[0], np.cumsum(rows)]).astype(int)
        n_wrench_rows = int(self._offsets[-1])
        n_torque_rows = n_torques if torque_limits is not None else 0
        if n_joint_rows < 0:
            raise InvalidParameter("n_joint_rows", n_joint_rows, "must be >= 0")
        n_in = n_wrench_rows + n_torque_rows + n_joint_rows
        if not correction_weight > 0:
            raise InvalidParameter("correction_weight", correction_weight, "must be > 0")
        self.n_joint_rows = n_joint_rows
        self.correction_weight = correction_weight
        self._joint_row0 = n_wrench_rows + n_torque_rows
        #: Size of the decision vector x: 6 n_c, plus na for δ with joint rows.
        self.n_x = self.n + (n_torques if n_joint_rows else 0)
        self.torque_limits = None if torque_limits is None else np.asarray(torque_limits, float)
        self._C = np.zeros((n_in, self.n))
        self._l = np.full(n_in, -INFINITY)
        self._u = np.zeros(n_in)
        for k, c in enumerate(self.constraints):
            self._u[self._offsets[k] : self._offsets[k + 1]] = c.upper
        self._n_wrench_rows = n_wrench_rows
        self._H = np.zeros((self.n, self.n))
        self._g = np.zeros(self.n)
        self._H_diag = np.arange(self.n) * (self.n + 1)  # flat indices of H's diagonal
        # Rotated constraint rows of every contact in one batched product, when the contacts
        # have the same number of rows: W_k = [G_k,f; G_k,τ] Rᵀ of shape (2 r, 3), scattered
        # into C by precomputed flat indices.
        self._batched = bool(self.constraints) and len(set(rows)) == 1
        if self._batched:
            r = rows[0]
            self._g_stack = np.stack(
                [np.vstack([c.G_local[:, :3], c.G_local[:, 3:]]) for c in self.constraints]
            )
            self._rot_t = np.zeros((nc, 3, 3))
            self._c_rows = np.zeros((nc, 2 * r, 3))
            idx = np.zeros((nc, 2 * r, 3), dtype=np.intp)
            for k in range(nc):
                for half in range(2):
                    row = self._offsets[k] + np.arange(r)[:, None]
                    col = 6 * k + 3 * half + np.arange(3)[None, :]
                    idx[k, half * r : (half + 1) * r] = row * self.n + col
            self._c_index = idx.ravel()
        self.n_consistency = n_consistency
        caps = {"max_iter": max_iter, "max_iter_in": max_iter_in, "time_limit": time_limit}
        if n_joint_rows:  # the (f, δ) problem's arrays; the f blocks are copied in
            self._Hx = np.zeros((self.n_x, self.n_x))
            self._Hx[self.n :, self.n :] = 2.0 * correction_weight * np.eye(n_torques)
            self._gx = np.zeros(self.n_x)
            self._Cx = np.zeros((n_in, self.n_x))
            self._Ax = np.zeros((6 + n_consistency, self.n_x))
        n_x = self.n_x
        self.hard = ProxQPSolver(n_x, 6 + n_consistency, n_in, **caps)  # type: ignore[arg-type]
        self.soft = ProxQPSolver(n_x, n_consistency, n_in, **caps)  # type: ignore[arg-type]
        #: Retry a failed hard solve once from a cold start before the soft problem (off by
        #: default). Contact transitions turn it on: with a contact's f_z bounds at (or near)
        #: [0, 0] the warm-started proxsuite sometimes reports a feasible problem infeasible.
        self.cold_retry = False
        #: Extra cost w_i f_i² per wrench component, shape (6 n_c,), or None (the default):
        #: contact transitions use it to unload a leaving contact's tangential forces too.
        self.wrench_weights: np.ndarray | None = None
        #: The last hard problem: it holds this QP's working buffers, which the next
        #: :meth:`problem` call overwrites (``Problem.copy`` to keep one).
        self.last_problem: Problem | None = None
        #: The solver answers of the last :meth:`solve` (hard, then soft if it ran).
        self.last_solutions: tuple[Solution, ...] = ()

    def set_normal_force_bounds(self, k: int, f_min: float, f_max: float | None = None) -> None:
        """Set contact k's bounds f_min ≤ f_z ≤ f_max [N] (contact frame) for the next solves.

        Args:
            k: Index of the contact.
            f_min: Lower bound, the unilaterality row.
            f_max: Upper bound (needs a constraint built with ``max_normal_force``); None:
                leave it.

        Raises:
            InvalidParameter: No such contact, bounds not ordered, or no f_max row.
        """
        if not self.constraints or not 0 <= k < len(self.constraints):
            raise InvalidParameter("k", k, "no such constrained contact in this QP")
        c, row = self.constraints[k], int(self._offsets[k])
        if f_max is not None and c.max_normal_force is None:
            raise InvalidParameter("f_max", f_max, "this contact has no f_max row")
        if not (0.0 <= f_min <= (INFINITY if f_max is None else f_max)):
            raise InvalidParameter("f_min", f_min, f"must satisfy 0 <= f_min <= f_max={f_max}")
        self._u[row] = -f_min
        if f_max is not None:
            self._u[row + c.n_rows - 1] = min(f_max, INFINITY)

    def problem(
        self,
        phi: np.ndarray,
        t0: np.ndarray,
        wrench_map: np.ndarray,
        rhs: np.ndarray,
        rotations: np.ndarray,
        consistency: tuple[np.ndarray, np.ndarray] | None = None,
        joint_rows: JointRows | None = None,
    ) -> Problem:
        """The hard problem for this tick (also used to inspect what the QP was asked).

        Args:
            phi: Φ, shape (na, 6 n_c).
            t0: t₀, shape (na,) [N·m].
            wrench_map: X, shape (6, 6 n_c).
            rhs: Ḣ* − (m g, 0), shape (6,).
            rotations: Contact frame orientations, shape (n_c, 3, 3).
            consistency: (E, e), shapes (n_consistency, 6 n_c) and (n_consistency,).
            joint_rows: The joint-acceleration rows (needed with ``n_joint_rows``).
        """
        eps = self.regularization
        np.matmul(phi.T, phi, out=self._H)
        self._H *= 2.0
        self._H.flat[self._H_diag] += 2.0 * eps
        if self.wrench_weights is not None:
            self._H.flat[self._H_diag] += 2.0 * self.wrench_weights
        np.matmul(phi.T, t0, out=self._g)
        self._g *= 2.0
        if self._batched:
            # G_local · blkdiag(Rᵀ, Rᵀ) of every contact (ContactWrenchConstraint.world_matrix)
            np.copyto(self._rot_t, np.swapaxes(rotations, 1, 2))
            np.matmul(self._g_stack, self._rot_t, out=self._c_rows)
            self._C.flat[self._c_index] = self._c_rows.ravel()
        else:
            for k, c in enumerate(self.constraints):
                rows = slice(self._offsets[k], self._offsets[k + 1])
                cols = slice(6 * k, 6 * k + 6)
                c.world_matrix(rotations[k], out=self._C[rows, cols])
        if self.torque_limits is not None:
            r = self._n_wrench_rows
            rows = slice(r, r + self.n_torques)
            self._C[rows] = phi
            self._l[rows] = -self.torque_limits - t0
            self._u[rows] = self.torque_limits - t0
        if self.n_joint_rows:
            if joint_rows is None:
                raise InvalidParameter("joint_rows", None, "this QP needs its joint rows")
            r = self._joint_row0
            self._C[r:] = joint_rows.wrench_map
            self._l[r:] = joint_rows.lower
            self._u[r:] = joint_rows.upper
        a_eq, b_eq = wrench_map, rhs
        if self.n_consistency:
            if consistency is None:
                raise InvalidParameter("consistency", None, "this QP needs the E f = e rows")
            a_eq = np.vstack([wrench_map, consistency[0]])
            b_eq = np.concatenate([rhs, consistency[1]])
        if self.n_joint_rows and joint_rows is not None:
            n = self.n
            self._Hx[:n, :n] = self._H
            self._gx[:n] = self._g
            self._Cx[:, :n] = self._C
            if self.torque_limits is not None:
                r = self._n_wrench_rows
                self._Cx[r : r + self.n_torques, n:] = joint_rows.null_projector
            self._Cx[self._joint_row0 :, n:] = joint_rows.correction_map
            self._Ax[:, :n] = a_eq
            return Problem(self._Hx, self._gx, self._Ax, b_eq, self._Cx, self._l, self._u)
        return Problem(self._H, self._g, a_eq, b_eq, self._C, self._l, self._u)

    def solve(
        self,
        phi: np.ndarray,
        t0: np.ndarray,
        wrench_map: np.ndarray,
        rhs: np.ndarray,
        rotations: np.ndarray,
        consistency: tuple[np.ndarray, np.ndarray] | None = None,
        joint_rows: JointRows | None = None,
    ) -> WrenchSolution:
        """Solve for the contact wrenches (arguments as in :meth:`problem`).

        Raises:
            InfeasibleQP: Neither the hard nor the soft problem was solved within the caps;
                ``err.problem`` is the hard problem, ``err.status`` the soft solver's status.
            InvalidParameter: Non-finite data or a bound l > u (:meth:`Problem.check`).
        """
        prob = self.problem(phi, t0, wrench_map, rhs, rotations, consistency, joint_rows)
        return self.solve_problem(prob, joint_rows)

    def solve_problem(
        self,
        prob: Problem,
        joint_rows: JointRows | None = None,
        *,
        cold: bool = False,
        check: bool = True,
    ) -> WrenchSolution:
        """Solve a hard problem of this QP (:meth:`problem`'s), then its soft one if needed.

        Args:
            prob: The hard problem (e.g. the compiled tick's, which it did not certify).
            joint_rows: Its joint-acceleration rows (with ``n_joint_rows``).
            cold: Forget the hard solver's warm start first.
            check: Validate the data first (:meth:`Problem.check`).

        Raises:
            InfeasibleQP: As :meth:`solve`.
            InvalidParameter: As :meth:`solve` (with ``check``).
        """
        self.last_problem = prob
        self.last_solutions = ()
        if cold:
            self.hard.reset()
        sol = self.hard.solve(prob, check=check)
        self.last_solutions = (sol,)
        if not sol.found and self.cold_retry:
            sol = self.hard.solve(prob, check=False)  # the failed solve reset it: a cold start
            self.last_solutions = (*self.last_solutions, sol)
        if sol.found:
            return self._solution(OK, sol, joint_rows)
        return self.solve_soft(prob, joint_rows)

    def _solution(
        self, status: str, sol: Solution, joint_rows: JointRows | None
    ) -> WrenchSolution:
        """The answer as f (and N_Λ δ with joint rows)."""
        n = self.n
        if self.n_joint_rows and joint_rows is not None:
            correction = joint_rows.null_projector @ sol.x[n:]
            return WrenchSolution(status, sol.x[:n], sol, correction)
        return WrenchSolution(status, sol.x, sol)

    def solve_soft(self, prob: Problem, joint_rows: JointRows | None = None) -> WrenchSolution:
        """The soft problem of a hard ``prob`` that was not solved: status SOFT, or raise.

        The momentum rows (the first six equalities, X f = Ḣ* − (m g, 0)) move into the
        cost with weight w; the other equalities and the inequalities stay hard (the
        joint-acceleration rows too; ``joint_rows``, when the QP has them, maps δ back).

        Raises:
            InfeasibleQP: The soft problem was not solved either (``err.problem`` is
                ``prob``; the soft solver's answer is the last of :attr:`last_solutions`).
        """
        w = self.soft_weight
        wrench_map, rhs = prob.A[:6], prob.b[:6]
        soft = Problem(
            prob.H + 2.0 * w * wrench_map.T @ wrench_map,
            prob.g - 2.0 * w * wrench_map.T @ rhs,
            prob.A[6:],
            prob.b[6:],
            prob.C,
            prob.l,
            prob.u,
        )
        sol = self.soft.solve(soft, check=False)
        self.last_solutions = (*self.last_solutions, sol)
        if sol.found:
            return self._solution(SOFT, sol, joint_rows)
        raise InfeasibleQP(
            f"contact-wrench QP: no certified solution, hard or soft (soft solver: "
            f"{sol.status} after {sol.iterations} iterations, primal residual "
            f"{sol.primal_residual:.3g})",
            problem=prob,
            status=sol.status,
        )
