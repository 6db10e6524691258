"""The heating-optimal lift: SLSQP over piecewise-constant-acceleration profiles."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ...exceptions import (
    InvalidParameter,
    require_positive,
)
from ...model.robot import Robot
from ..trajectories import (
    PiecewiseConstantAcceleration,
    check_breakpoints,
    rest_to_rest_profile,
)
from .dynamics import (
    LiftEvaluation,
    _check_weights,
    _gauss_nodes,
    compute_joint_torques,
    evaluate_lift,
)
from .joint_limits import joint_angle_bounds
from .kinematics import LifterKinematics
from .task import LiftTask, LiftTrajectory, check_task, comparison_trajectory

# --------------------------------------------------------------------------- optimization
_ANKLE_SHOULDER = [0, 2]  # joints bounded by their ranges (knee and elbow: by reach)


@dataclass(frozen=True, eq=False)
class LiftOptimization:
    """Result of :func:`optimize_lift`.

    Attributes:
        comparison: The comparison lift (also the initial guess).
        optimized: The optimized lift.
        comparison_evaluation: Its motor heating.
        optimized_evaluation: The optimized motor heating.
        success: SLSQP's success flag, and the joint limits hold along the whole lift.
        message: SLSQP's message (plus the joint-limit excess, if any).
        iterations: SLSQP iterations.
        evaluations: Trajectory evaluations (each an RNEA sweep), finite differences included.
        runtime: Wall-clock time of the optimization [s].
        max_constraint_violation: Largest violation of the inequality constraints (margins
            included) at the solution, in their own units ([rad], [N·m], [m]); ≤ 0 means all
            satisfied.
    """

    comparison: LiftTrajectory
    optimized: LiftTrajectory
    comparison_evaluation: LiftEvaluation
    optimized_evaluation: LiftEvaluation
    success: bool
    message: str
    iterations: int
    evaluations: int
    runtime: float
    max_constraint_violation: float

    @property
    def reduction(self) -> float:
        """``1 − PI_optimized / PI_comparison`` [-]."""
        return 1.0 - self.optimized_evaluation.pi / self.comparison_evaluation.pi


@dataclass
class _LiftProblem:
    """The decision-vector layout and the cached evaluation used by SLSQP.

    ``x = [A_1..A_{n−2} / g, a_1..a_{n−2} / g, d_1..d_n, s / PI_0]``: free body and load
    accelerations, segment weights ``d_i`` (durations ``Δ_i = T d_i / Σ_k d_k``, held at
    ``Σ d = 1`` by an equality constraint, so that every iterate, even one that violates the
    constraints slightly, is a valid increasing time sequence), and the epigraph variable.
    """

    robot: Robot
    task: LiftTask
    kinematics: LifterKinematics
    segments: int
    weights: np.ndarray
    nodes: int
    margin: float = 0.0
    pi_scale: float = 1.0
    evaluations: int = 0
    _data: Any = None
    _cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = field(default_factory=dict)
    _reach: tuple[tuple[float, float], tuple[float, float]] = field(init=False)

    ACC_SCALE = 9.81

    def __post_init__(self) -> None:
        d = self.task.load_offset_x
        legs = self.kinematics.leg_reach_limits()
        r_lo, r_hi = self.kinematics.arm_reach_limits()
        arms = (float(np.sqrt(max(r_lo**2 - d**2, 0.0))), float(np.sqrt(max(r_hi**2 - d**2, 0.0))))
        self._reach = (legs, arms)

    @property
    def n_free(self) -> int:
        return self.segments - 2

    @property
    def size(self) -> int:
        return 2 * self.n_free + self.segments + 1

    @property
    def duration_slice(self) -> slice:
        return slice(2 * self.n_free, 2 * self.n_free + self.segments)

    def trajectory(self, x: np.ndarray) -> LiftTrajectory:
        k = self.n_free
        T = self.task.duration
        d = x[self.duration_slice]
        bp = np.concatenate([[0.0], np.cumsum(d)]) * (T / d.sum())
        bp[-1] = T
        body = rest_to_rest_profile(
            bp, x[:k] * self.ACC_SCALE, self.task.body_start, self.task.body_end
        )
        load = rest_to_rest_profile(
            bp, x[k : 2 * k] * self.ACC_SCALE, self.task.load_start, self.task.load_end
        )
        return LiftTrajectory(self.task, body, load, self.kinematics)

    def encode(self, trajectory: LiftTrajectory, s: float) -> np.ndarray:
        k = self.n_free
        bp = trajectory.body.breakpoints
        return np.concatenate(
            [
                trajectory.body.accelerations[:k] / self.ACC_SCALE,
                trajectory.load.accelerations[:k] / self.ACC_SCALE,
                np.diff(bp) / self.task.duration,
                [s / self.pi_scale],
            ]
        )

    def evaluate(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(w_j ∫τ_j² / PI_0, sampled inequality constraints g ≥ 0)`` at ``x``."""
        key = x.tobytes()
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        self.evaluations += 1
        if self._data is None:
            self._data = self.robot.model.createData()
        traj = self.trajectory(x)
        bp = traj.body.breakpoints
        t, wt = _gauss_nodes(bp, self.nodes)
        # Y, Y − y and y are quadratic on each segment: their extremes (which bound the knee
        # and elbow angles, monotonic in them, and the load's height) are at breakpoints or
        # stationary points, which the samples include.
        relative = PiecewiseConstantAcceleration(
            bp,
            traj.body.accelerations - traj.load.accelerations,
            self.task.body_start - self.task.load_start,
        )
        stationary = [p.stationary_times() for p in (traj.body, relative, traj.load)]
        tc = np.concatenate([t, bp, *stationary])
        q, v, a = traj.joint_motion(tc, clip=True)
        tau = compute_joint_torques(self.robot, q, v, a, self._data)
        m = t.size
        heat = self.weights * (wt @ tau[:m] ** 2) / self.pi_scale
        kin = self.kinematics
        limit = np.asarray(self.robot.torque_limits)
        yb, yl = traj.heights(tc)
        # Knee and elbow limits as the equivalent reach bounds (informative even out of reach),
        # ankle and shoulder as bounds on their range over each part of each segment; all
        # tightened by the margin (see optimize_lift).
        legs, arms = self._reach
        lower, upper = joint_angle_bounds(traj, self.nodes)
        mu = self.margin
        g = np.concatenate(
            [
                (lower[:, _ANKLE_SHOULDER] - kin.lower[_ANKLE_SHOULDER] - mu).ravel(),
                (kin.upper[_ANKLE_SHOULDER] - upper[:, _ANKLE_SHOULDER] - mu).ravel(),
                yb - legs[0] - mu,
                legs[1] - yb - mu,
                (yb - yl) - arms[0] - mu,  # the load stays below the body centroid
                arms[1] - (yb - yl) - mu,
                ((limit - np.abs(tau[:m])) / limit).ravel(),  # torques: at the nodes only
                yl,  # the load stays above the floor
            ]
        )
        out = (heat, g)
        if len(self._cache) > 64:
            self._cache.clear()
        self._cache[key] = out
        return out

    def jacobian(self, x: np.ndarray, step: float = 1e-7) -> tuple[np.ndarray, np.ndarray]:
        """Forward-difference Jacobians of :meth:`evaluate` w.r.t. x (s excluded)."""
        h0, g0 = self.evaluate(x)
        jh = np.zeros((h0.size, x.size))
        jg = np.zeros((g0.size, x.size))
        for i in range(x.size - 1):
            xp = x.copy()
            xp[i] += step
            h, g = self.evaluate(xp)
            jh[:, i] = (h - h0) / step
            jg[:, i] = (g - g0) / step
        return jh, jg


def optimize_lift(
    robot: Robot,
    task: LiftTask,
    *,
    segments: int = 4,
    weights: ArrayLike | None = None,
    initial_breakpoints: ArrayLike | None = None,
    nodes_per_segment: int = 8,
    max_iterations: int = 200,
    tolerance: float = 1e-6,
    min_segment: float | None = None,
    max_acceleration: float = 40.0,
    callback: Callable[[LiftTrajectory], None] | None = None,
) -> LiftOptimization:
    """Minimize the heating of the weakest motor over piecewise-constant-acceleration lifts.

    Solves, with SLSQP (gradients by forward differences of one RNEA sweep per variable)::

        min s   over  A_1..A_{n−2}, a_1..a_{n−2}, d_1..d_n, s
        s.t.   w_j ∫₀ᵀ τ_j² dt ≤ s                 (epigraph of PI = max_j w_j ∫τ_j²)
               q_min + μ ≤ q(t) ≤ q_max − μ        ankle, shoulder: for all t (see below)
               R_leg,min + μ ≤ Y(t) ≤ R_leg,max − μ knee limits, for all t
               R_arm,min + μ ≤ Y(t) − y(t) ≤ R_arm,max − μ   elbow limits; load below the body
               |τ_j(t_k)| ≤ τ_max,j                torque limits at the samples t_k
               y(t) ≥ 0                             load above the floor, for all t
               Σ d_i = 1,  d_i ≥ min_segment / T,  |A_i|, |a_i| ≤ max_acceleration

    with segment durations ``Δ_i = T d_i / Σ d``. The last two accelerations of each profile
    are eliminated so that both end at rest on target
    (:func:`~wbc.planning.trajectories.rest_to_rest_profile`): the final positions and
    velocities hold to rounding for every iterate.

    **Joint limits along the whole lift.** The knee angle is a monotonic function of the
    body's distance from the ankle (``= Y``) and the elbow angle of the load's distance from
    the body (``√(d² + (Y − y)²)``), so their limits are bounds on ``Y`` and ``Y − y``; these
    (and ``y``) are quadratic on each segment and are checked at the breakpoints and at their
    stationary points, which makes the bounds hold for all ``t``. The ankle and shoulder
    limits bound the angles' ranges over each of ``nodes_per_segment`` equal parts of every
    segment, exact for the ankle and an enclosure for the shoulder
    (:mod:`wbc.planning.lifting.joint_limits`). SLSQP (Kraft's algorithm) stops successfully
    only when the absolute sum of the constraint violations is below ``ftol`` = ``tolerance``
    (scipy's documentation of ``ftol``), so every limit is
    tightened by the margin ``μ = tolerance`` (in [m] for the reach bounds, [rad] for the
    angles): at a successful stop the untightened limits hold for all t. This is checked on
    the result: if a joint limit is exceeded anywhere, ``success`` is False and the message
    says by how much. The torque limits are sampled at the ``t_k``, the Gauss–Legendre nodes
    of each segment plus the breakpoints and stationary points.

    The integrals use ``nodes_per_segment`` Gauss–Legendre nodes per segment, which keeps
    them smooth in the switching times (a fixed time grid would not: the torque jumps at a
    switch). The initial guess is the comparison lift written on ``segments`` segments
    (equal durations, or ``initial_breakpoints``, which must contain ``T/2``).

    Args:
        robot: The lifter (:func:`load_lifter`).
        task: Start, end and duration.
        segments: Number of segments ``n`` (≥ 2) shared by both profiles.
        weights: ``w_j``, shape (na,); :func:`default_weights` when None.
        initial_breakpoints: ``(0, t_1, …, T)``, shape (n + 1,) [s], for the initial guess.
        nodes_per_segment: Gauss–Legendre nodes per segment (quadrature and torque samples),
            and the number of parts of each segment for the ankle and shoulder ranges.
        max_iterations: SLSQP iteration limit.
        tolerance: SLSQP ``ftol`` on the normalized objective, and the joint-limit margin μ
            (> 0).
        min_segment: Shortest segment [s] (at ``Σ d = 1``); ``T/50`` when None.
        max_acceleration: Bound on every free acceleration [m/s²].
        callback: Called with the current lift after each iteration (an SLSQP iterate may
            violate the constraints, even be out of reach).

    Returns:
        The comparison and optimized lifts with their motor heating.

    Raises:
        UnreachableTarget: Start or end posture out of reach or outside joint limits.
        InvalidParameter: ``segments`` < 2 or odd without ``initial_breakpoints``,
            breakpoints not increasing / not spanning ``[0, T]`` / missing ``T/2``, bad
            weights, or the comparison lift itself violates the joint or torque limits.
    """
    from scipy.optimize import minimize  # scipy is a runtime dependency of wbc.planning

    kin = LifterKinematics.from_robot(robot)
    check_task(kin, task)
    w = _check_weights(robot, weights)
    n = int(segments)
    if n != segments or n < 2:
        raise InvalidParameter("segments", segments, "must be an integer >= 2")
    T = task.duration
    if initial_breakpoints is None:
        if n % 2:
            raise InvalidParameter(
                "segments",
                segments,
                "must be even (T/2 must be a switching time) unless initial_breakpoints is given",
            )
        bp0 = np.linspace(0.0, T, n + 1)
    else:
        bp0 = check_breakpoints("initial_breakpoints", initial_breakpoints)
        if bp0.size != n + 1 or not np.isclose(bp0[-1], T):
            raise InvalidParameter(
                "initial_breakpoints",
                initial_breakpoints,
                f"needs {n + 1} times from 0 to T={T:g}",
            )
        if not np.any(np.isclose(bp0, 0.5 * T)):
            raise InvalidParameter(
                "initial_breakpoints",
                initial_breakpoints,
                "must contain T/2 (the comparison's switch)",
            )
        bp0 = bp0.copy()
        bp0[-1] = T
    d_min = T / 50.0 if min_segment is None else require_positive("min_segment", min_segment)
    if np.min(np.diff(bp0)) < d_min:
        raise InvalidParameter(
            "initial_breakpoints", bp0.tolist(), f"segments must be at least {d_min:g} s long"
        )
    require_positive("max_acceleration", max_acceleration)

    comparison = comparison_trajectory(robot, task)
    comp_eval = evaluate_lift(robot, comparison, w)
    margin = require_positive("tolerance", tolerance)
    problem = _LiftProblem(robot, task, kin, n, w, int(nodes_per_segment), margin)
    problem.pi_scale = comp_eval.pi
    mid = 0.5 * (bp0[1:] + bp0[:-1])
    start = LiftTrajectory(
        task,
        PiecewiseConstantAcceleration(bp0, comparison.body.evaluate(mid)[2], task.body_start),
        PiecewiseConstantAcceleration(bp0, comparison.load.evaluate(mid)[2], task.load_start),
        kin,
    )
    x0 = problem.encode(start, comp_eval.pi * 1.0001)
    _, g0 = problem.evaluate(x0)
    if np.min(g0) < 0.0:
        raise InvalidParameter(
            "task", task, "the comparison lift already violates the joint, torque or floor limits"
        )

    k = problem.n_free
    a_bound = max_acceleration / problem.ACC_SCALE
    bounds = [(-a_bound, a_bound)] * (2 * k) + [(d_min / T, 1.0)] * n + [(0.0, None)]
    lin = np.zeros(problem.size)
    lin[problem.duration_slice] = 1.0

    def heat_con(x: np.ndarray) -> np.ndarray:
        return x[-1] - problem.evaluate(x)[0]

    def heat_jac(x: np.ndarray) -> np.ndarray:
        jh, _ = problem.jacobian(x)
        jac = -jh
        jac[:, -1] = 1.0
        return jac

    constraints = [
        {"type": "ineq", "fun": heat_con, "jac": heat_jac},
        {
            "type": "ineq",
            "fun": lambda x: problem.evaluate(x)[1],
            "jac": lambda x: problem.jacobian(x)[1],
        },
        {  # Σ d_i = 1: the segment weights are the durations / T
            "type": "eq",
            "fun": lambda x: np.array([lin @ x - 1.0]),
            "jac": lambda x: lin[None, :],
        },
    ]
    objective_grad = np.zeros(problem.size)
    objective_grad[-1] = 1.0
    iterations = 0

    def on_iteration(xk: np.ndarray) -> None:
        nonlocal iterations
        iterations += 1
        if callback is not None:
            callback(problem.trajectory(xk))

    t0 = time.perf_counter()
    res = minimize(
        lambda x: x[-1],
        x0,
        jac=lambda x: objective_grad,
        method="SLSQP",
        bounds=bounds,
        constraints=constraints,
        callback=on_iteration,
        options={"maxiter": int(max_iterations), "ftol": float(tolerance)},
    )
    runtime = time.perf_counter() - t0
    optimized = problem.trajectory(res.x)
    _, g = problem.evaluate(res.x)
    success, message = bool(res.success), str(res.message)
    # The guarantee, checked: the untightened joint limits over every part of every segment.
    lower, upper = joint_angle_bounds(optimized, problem.nodes)
    excess = float(max(np.max(kin.lower - lower), np.max(upper - kin.upper)))
    if excess > 0.0:
        success = False
        message += f"; the lift exceeds a joint limit by {excess:.3g} rad"
    return LiftOptimization(
        comparison=comparison,
        optimized=optimized,
        comparison_evaluation=comp_eval,
        optimized_evaluation=evaluate_lift(robot, optimized, w),
        success=success,
        message=message,
        iterations=int(res.get("nit", iterations)),
        evaluations=problem.evaluations,
        runtime=runtime,
        max_constraint_violation=float(-np.min(g)),
    )
