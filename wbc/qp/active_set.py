"""A QP's solution on the last solution's active set, verified by the optimality conditions.

A control loop solves nearly the same QP every tick, and most ticks its *active set* (which
inequality rows hold with equality) does not change: the contact-wrench QP of a balancing
robot, swaying on two feet, has none active for seconds. Given a guess W of active rows, each
with its side (upper or lower bound), the QP

    min ½ xᵀ H x + gᵀ x   s.t.   A x = b,   l ≤ C x ≤ u

reduces to the equality-constrained QP with E = [A; C_W], d = [b; bound_W]::

    H x + g + Eᵀ λ = 0,   E x = d   ⇒   (E H⁻¹ Eᵀ) λ = −E H⁻¹ g − d,   x = −H⁻¹ (g + Eᵀ λ)

(Schur complement, both systems by Cholesky; H ≻ 0, which the contact QP's regularisation
ε guarantees). Its answer is the QP's solution exactly when the KKT conditions hold: every
row outside W within its bounds, and the multiplier of each row of W of its side's sign
(z ≥ 0 on an upper bound, z ≤ 0 on a lower one: proxsuite's convention, H x + g + Aᵀ y +
Cᵀ z = 0), both within ``eps``. With H ≻ 0 the solution
is unique, so a verified answer is *the* solution, to round-off (an iterative solver's is so
to its ``eps_abs``); when the check fails (the active set changed), the caller runs its
solver. This is the first step of every primal active-set method (Nocedal & Wright, §16.5)
without its iterations: the check costs two small Cholesky factorisations, about what one
proxsuite iteration costs, where a warm proxsuite solve takes 5–7.

The compiled kernel runs the same steps, tolerances and guards
(``wbc/qp/active_set.hpp``, given :data:`PIVOT_RATIO_MIN`); this module is their tested
reference.
"""

from __future__ import annotations

import math

import eigenpy
import numpy as np

from .problem import Problem

_LLT_OK = eigenpy.ComputationInfo.Success

PIVOT_RATIO_MIN = 1e-6
"""Smallest ratio of the Cholesky factor's smallest to largest diagonal entry, for H and for
E H⁻¹ Eᵀ [-]: below it (a condition number above ≈ 1e12) the rows of W are nearly dependent,
their multipliers not unique, and the guess is left to the solver."""


def active_sides(z: np.ndarray, eps: float) -> np.ndarray:
    """The active set of a solution, from its inequality multipliers.

    Args:
        z: Multipliers of the rows l ≤ C x ≤ u, shape (n_in,) (proxsuite's sign convention:
            > 0 on an upper bound, < 0 on a lower one).
        eps: Multipliers within ±eps count as inactive (a weakly active row is then only
            checked, not imposed).

    Returns:
        Per row +1 (upper bound active), −1 (lower bound active) or 0, shape (n_in,), int8.
    """
    sides = np.zeros(z.shape, dtype=np.int8)
    sides[z > eps] = 1
    sides[z < -eps] = -1
    return sides


def solve_on_active_set(
    problem: Problem, sides: np.ndarray, eps: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """The QP's solution if ``sides`` is its active set, else None (module docstring).

    Args:
        problem: The QP; H must be positive definite (else None).
        sides: The guessed active set, shape (n_in,) (:func:`active_sides`).
        eps: Tolerance of the checks: on the rows outside the set (primal feasibility) and
            on the sign of the set's multipliers (dual feasibility), in the rows' and the
            multipliers' own units (proxsuite's ``eps_abs`` is the same kind of bound).

    Returns:
        (x (n,), y (n_eq,), z (n_in,)): the solution and its multipliers (z zero outside the
        set), or None when H or E H⁻¹ Eᵀ is not safely positive definite, or a KKT condition
        fails.
    """
    H, A, C = problem.H, problem.A, problem.C
    rows = np.flatnonzero(sides)
    n_eq = A.shape[0]
    m = n_eq + rows.size
    if m > H.shape[0]:
        return None  # more rows than variables: E H⁻¹ Eᵀ is singular
    factor_h = eigenpy.LLT(H)
    if not _well_posed(factor_h):
        return None
    if rows.size:
        E = np.vstack((A, C[rows]))
        d = np.concatenate(
            (problem.b, np.where(sides[rows] > 0, problem.u[rows], problem.l[rows]))
        )
    else:  # the common case: no inequality active
        E, d = A, problem.b
    # H⁻¹ [Eᵀ, g] (eigenpy returns (n,) for one column and (1, 1) for a 1-vector: reshape)
    solved = factor_h.solve(np.column_stack((E.T, problem.g))).reshape(H.shape[0], m + 1)
    if m:
        schur = E @ solved[:, :m]  # E H⁻¹ Eᵀ
        factor_k = eigenpy.LLT(schur)
        if not _well_posed(factor_k):
            return None
        multipliers = factor_k.solve(-(E @ solved[:, m]) - d).reshape(m)
        x = -(solved[:, m] + solved[:, :m] @ multipliers)
    else:
        multipliers = np.zeros(0)
        x = -solved[:, 0]
    if not math.isfinite(x.sum()):
        return None
    z = np.zeros(C.shape[0])
    if rows.size:
        z[rows] = multipliers[n_eq:]
        if np.any(sides[rows] * z[rows] < -eps):
            return None  # a row of W pulls the wrong way: it should leave the set
    if C.shape[0]:
        cx = C @ x
        violation = np.maximum(cx - problem.u, problem.l - cx)
        violation[rows] = 0.0  # the rows of W hold by construction
        if violation.max() > eps:
            return None  # a row outside W is violated: it should join the set
    return x, multipliers[:n_eq].copy(), z


def _well_posed(factor: eigenpy.LLT) -> bool:
    """The factorisation succeeded with a diagonal ratio of at least :data:`PIVOT_RATIO_MIN`."""
    if factor.info() != _LLT_OK:
        return False
    diagonal = np.abs(factor.matrixL().diagonal())
    return bool(diagonal.min() >= PIVOT_RATIO_MIN * diagonal.max())
