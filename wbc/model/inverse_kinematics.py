"""Kinematic least squares: residual tasks on the configuration manifold, solved by Gauss–Newton.

A task is a residual e(q) ∈ ℝᵐ to drive to zero and its Jacobian J(q) = ∂e/∂q, shape
(m, nv), taken on the tangent space (a motion dq moves q to q ⊕ dq = ``pin.integrate(q, dq)``
and e to e + J dq to first order). Tasks are grouped in priority levels (0 first); the rows
of a task are scaled by √weight inside its level. Below every level lies the pull toward a
reference posture q_ref, p = q_ref ⊖ q = ``pin.difference(q, q_ref)``, taken with a gain
α ∈ (0, 1] (``posture_gain``). One Gauss–Newton step is the hierarchy, started from the pull,

    dq₀ = α p,   P₀ = I,
    dqᵢ = dqᵢ₋₁ + (Jᵢ Pᵢ₋₁)⁺ (−eᵢ − Jᵢ dqᵢ₋₁),   Pᵢ = Pᵢ₋₁ − (Jᵢ Pᵢ₋₁)⁺ (Jᵢ Pᵢ₋₁),

so that level i is met as well as it can be without disturbing levels < i, and the posture
is pulled in the null space of all of them; with one level, dq = α p + J⁺ (−e − α J p). The
step is then scaled to a maximum norm and applied as q ← q ⊕ dq.

The tasks are met by a Newton step whatever α; the pull is a fixed-point iteration whose fixed
point (e = 0 and p orthogonal to the tasks' manifold: the nearest configuration meeting them)
does not depend on α. Its rate does: linearized at the fixed point, the step maps an error in
the tasks' null space by I − α (I + K), where K is the curvature of the tasks' manifold weighted
by the pull's length (Gauss–Newton neglects it). With α = 1 the eigenvalues are −k (k of K):
the iteration oscillates, and diverges once an eigenvalue k passes 1 (a flip bifurcation,
which the CoM-consistent postural reference of iCub on two feet meets at a lateral CoM
offset of 3.4 cm, :data:`wbc.tasks.posture_reference.POSTURE_GAIN`). An α < 2 / (1 + k_max)
keeps it a contraction. Coordinates listed as frozen
(e.g. elastic joints) do not move: their Jacobian columns are dropped.

With one level, the pseudo-inverse J⁺ is the damped one, Jᵀ (J Jᵀ + λ I)⁻¹ by Cholesky, when
the damping λ is positive (cheap, for a step per control tick), or the SVD pseudo-inverse
dropping singular values below ``rcond`` σ_max when λ = 0 (exact, for solves to a tight
residual tolerance: damping leaves a residual of order λ at the fixed point). With several
levels, every (Jᵢ Pᵢ₋₁)⁺ is a truncated SVD whose cut-off is relative to the unprojected Jᵢ,
so that a direction already taken by a higher level is not inverted from round-off.

Joint limits (``limit_margin`` > 0, ``limit_zone``): the tasks' correction is weighted so that
it avoids the joints near their URDF limits. With d_j the distance of joint j to its nearer
limit, s_j = smoothstep((d_j − margin) / zone) (clipped to [0, 1], floored at
:data:`LIMIT_SCALE_FLOOR`; 1 farther than margin + zone from both limits) and S = diag(s), the
step is taken in z = S⁻¹ dq: every level's Jacobian becomes J S, the pull S⁻¹ α p, and
dq = S z. With one level that is dq = α p + S (J S)⁺ (−e − α J p), the weighted least-norm
correction (weights 1 / s_j²): a joint within the margin of a limit is left to the pull,
which goes toward the reference posture. Where every s_j = 1 the step is the unweighted one,
bit for bit (no scaling is applied). Only joints of one configuration coordinate with finite
limits are weighted.

With ``limit_rate`` β < 1 the step uses S filtered over the steps, S_k = S_{k−1} +
β (S(q_k) − S_{k−1}) (from I), instead of S(q_k). Why: S(q) is steep in the band, and with S
read at each step's q the fixed point (p_j = s_j² (Jᵀ μ)_j: a joint's distance to its nominal
angle is its weight times its share of the tasks' multiplier) can repel; iCub's CoM 1–2 cm
beyond a sole's centre on two feet then makes q^d move 7–13 mrad a step without settling,
although postures that meet it 0.02 rad inside every limit exist. With S nearly constant
over a step the iteration is the weighted one, a contraction, and S follows q slowly; it
settles there (β = 0.01). Once every joint is out of the band again and the filtered S is
within :data:`LIMIT_SCALE_SNAP` of I, the step is the unweighted one again, bit for bit.

The kinematics are refreshed once per linearization (``pin.jacobianCenterOfMass``, which
also runs the forward kinematics and the joint Jacobians, then ``pin.updateFramePlacements``);
tasks read ``data`` and never call the kinematics themselves.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Protocol

import numpy as np
import pinocchio as pin

from ..exceptions import ConvergenceError, InvalidParameter
from .centroidal import solve_spd
from .workspace import PinocchioWorkspace

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

LIMIT_SCALE_FLOOR = 1e-3
"""The smallest column scale s_j of a joint at (or past) its limit margin: its share of the
tasks' correction is s_j² = 10⁻⁶ of an unweighted joint's (module docstring)."""


LIMIT_SCALE_SNAP = 1e-12
"""With ``limit_rate`` < 1: the filtered column scales are reset to exactly 1 (no scaling)
once they are this close to 1 and no joint is in the band (module docstring)."""


def limit_scales(
    q: np.ndarray,
    q_index: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    margin: float,
    zone: float,
) -> np.ndarray:
    """The column scales s_j of the limited joints at q (module docstring), shape (n,).

    Args:
        q: Configuration, shape (nq,).
        q_index: The configuration index of each limited joint, shape (n,).
        lower: Their lower limits, shape (n,) [rad or m].
        upper: Their upper limits, shape (n,).
        margin: Distance to a limit below which s = floor [rad or m].
        zone: Width of the band over which s rises from the floor to 1 [rad or m].
    """
    values = q[q_index]
    distance = np.minimum(values - lower, upper - values)
    x = np.clip((distance - margin) / zone, 0.0, 1.0)
    return np.maximum(x * x * (3.0 - 2.0 * x), LIMIT_SCALE_FLOOR)


class KinematicTask(Protocol):
    """A residual e(q), shape (dim,), and its tangent-space Jacobian, shape (dim, nv).

    Attributes:
        dim: Number of residual rows.
        weight: Scale of the rows within the task's level (rows × √weight) [-].
        priority: Level, 0 first.
    """

    dim: int
    weight: float
    priority: int

    def compute(self, model: pin.Model, data: pin.Data, err: np.ndarray, jac: np.ndarray) -> None:
        """Write e into ``err`` (dim,) and J into ``jac`` (dim, nv) from ``data``'s kinematics."""
        ...


class FramePlacementTask:
    """A frame at a target placement: e = [p − p*; log₃(R R*ᵀ)], LOCAL_WORLD_ALIGNED rows.

    The Jacobian is the frame's LOCAL_WORLD_ALIGNED Jacobian (the rotation rows are exact at
    e = 0, where J_log₃ = I; Gauss–Newton converges as long as the error stays small).

    Args:
        frame_id: Pinocchio frame index.
        target: Target placement in the world frame.
        weight: Row scale within the level.
        priority: Level, 0 first.
    """

    dim = 6

    def __init__(self, frame_id: int, target: pin.SE3, weight: float = 1.0, priority: int = 0):
        self.frame_id = int(frame_id)
        self.target = target.copy()
        self._rotation_t = target.rotation.T.copy()
        self.weight = float(weight)
        self.priority = int(priority)

    def compute(self, model: pin.Model, data: pin.Data, err: np.ndarray, jac: np.ndarray) -> None:
        """Write e = [p − p*; log₃(R R*ᵀ)] [m, rad] and J, the LWA frame Jacobian."""
        placement = data.oMf[self.frame_id]
        err[:3] = placement.translation - self.target.translation
        err[3:] = pin.log3(placement.rotation @ self._rotation_t)
        jac[:] = pin.getFrameJacobian(model, data, self.frame_id, _LWA)

    def __repr__(self) -> str:
        return f"FramePlacementTask(frame_id={self.frame_id}, weight={self.weight:g})"


class ComPositionTask:
    """The centre of mass at a target: e = x_com − x_com*, world frame [m], J = J_com.

    Args:
        target: x_com*, world frame, shape (3,) [m] (:meth:`set_target` moves it).
        weight: Row scale within the level.
        priority: Level, 0 first.
    """

    dim = 3

    def __init__(self, target: np.ndarray, weight: float = 1.0, priority: int = 0) -> None:
        self.target = np.array(target, dtype=float)
        self.weight = float(weight)
        self.priority = int(priority)

    def set_target(self, target: np.ndarray) -> None:
        """Move x_com*, world frame, shape (3,) [m]."""
        self.target = np.asarray(target, dtype=float)

    def compute(self, model: pin.Model, data: pin.Data, err: np.ndarray, jac: np.ndarray) -> None:
        """Write e = x_com − x_com* [m] and J = ∂x_com/∂q, shape (3, nv)."""
        jac[:] = data.Jcom
        err[:] = data.com[0] - self.target

    def __repr__(self) -> str:
        return f"ComPositionTask(target={self.target.tolist()}, weight={self.weight:g})"


class _Level:
    """The stacked rows of the tasks of one priority (buffers reused every step)."""

    def __init__(self, tasks: list[KinematicTask], nv: int) -> None:
        self.tasks = tasks
        self.offsets = np.cumsum([0] + [t.dim for t in tasks]).tolist()
        m = self.offsets[-1]
        self.err = np.zeros(m)
        self.jac = np.zeros((m, nv))
        self.gram = np.zeros((m, m))
        self.diag = np.arange(m) * (m + 1)  # flat indices of the diagonal
        self.rows = self._rows()

    def _rows(self) -> list[tuple[KinematicTask, np.ndarray, np.ndarray, float]]:
        """(task, its rows of err, its rows of jac, √weight): views into err and jac."""
        bounds = zip(self.tasks, self.offsets[:-1], self.offsets[1:], strict=True)
        return [(t, self.err[a:b], self.jac[a:b], math.sqrt(t.weight)) for t, a, b in bounds]

    def __setstate__(self, state: dict[str, object]) -> None:
        """Unpickling and deep copies: the row views are made again into the copied buffers.

        A copied view would be an array of its own, which the solver never reads.
        """
        self.__dict__.update(state)
        self.rows = self._rows()


class GaussNewtonIK(PinocchioWorkspace):
    """Damped Gauss–Newton on the configuration manifold over prioritized residual tasks.

    See the module docstring for the step. Typical uses: :meth:`solve` to a residual
    tolerance (standing configurations), or one :meth:`step` per control tick warm-started
    from the previous solution (a reference that follows a moving target).

    Args:
        model: Pinocchio model (a private ``Data`` is made).
        tasks: The residual tasks (at least one).
        q_posture: Reference posture q_ref pulled toward in the null space, shape (nq,).
        frozen_v: Velocity indices that must not move (their columns are dropped).
        damping: λ ≥ 0 of the damped pseudo-inverse; 0: SVD pseudo-inverse with ``rcond``.
        rcond: Relative cut-off of the SVD pseudo-inverse (only with damping = 0).
        max_step: Largest norm of a step [rad, m on the tangent space]; longer steps are
            scaled down (keeps the secondary posture pull from overshooting far away).
        posture_gain: α ∈ (0, 1], the gain of the posture pull (module docstring): 1 is
            plain Gauss–Newton; below 1 the pull converges where plain Gauss–Newton
            oscillates, to the same fixed point.
        limit_margin: Keep the tasks' correction off the joints within this distance of
            their URDF limits [rad or m] (module docstring); 0: no weighting.
        limit_zone: Width of the band beyond the margin where the weighting fades out
            [rad or m] (used with ``limit_margin`` > 0).
        limit_rate: β ∈ (0, 1] of the filter of the column scales over the steps (module
            docstring); 1: the scales at each step's q.

    Raises:
        InvalidParameter: No task, a negative damping, a non-positive max_step, a
            posture_gain outside (0, 1], a negative limit_margin, a non-positive
            limit_zone or a limit_rate outside (0, 1].
    """

    def __init__(
        self,
        model: pin.Model,
        tasks: Sequence[KinematicTask],
        q_posture: np.ndarray,
        frozen_v: Sequence[int] | np.ndarray = (),
        damping: float = 1e-12,
        rcond: float = 1e-10,
        max_step: float = math.inf,
        posture_gain: float = 1.0,
        limit_margin: float = 0.0,
        limit_zone: float = 0.05,
        limit_rate: float = 1.0,
    ) -> None:
        if not tasks:
            raise InvalidParameter("tasks", tasks, "needs at least one task")
        if not (damping >= 0.0):
            raise InvalidParameter("damping", damping, "must be >= 0")
        if not (max_step > 0.0):
            raise InvalidParameter("max_step", max_step, "must be > 0")
        if not (0.0 < posture_gain <= 1.0):
            raise InvalidParameter("posture_gain", posture_gain, "must be in (0, 1]")
        if not (math.isfinite(limit_margin) and limit_margin >= 0.0):
            raise InvalidParameter("limit_margin", limit_margin, "must be finite and >= 0")
        if not (math.isfinite(limit_zone) and limit_zone > 0.0):
            raise InvalidParameter("limit_zone", limit_zone, "must be finite and > 0")
        if not (0.0 < limit_rate <= 1.0):
            raise InvalidParameter("limit_rate", limit_rate, "must be in (0, 1]")
        self.model = model
        self.data = model.createData()
        self.tasks = list(tasks)
        self.q_posture = np.array(q_posture, dtype=float)
        self.damping = float(damping)
        self.rcond = float(rcond)
        self.max_step = float(max_step)
        self.posture_gain = float(posture_gain)
        priorities = sorted({t.priority for t in self.tasks})
        self.levels = [
            _Level([t for t in self.tasks if t.priority == p], model.nv) for p in priorities
        ]
        self.free = np.setdiff1d(np.arange(model.nv), np.asarray(frozen_v, dtype=int))
        # all coordinates free: plain slices instead of fancy indexing
        self._all_free = len(self.free) == model.nv
        self._dq = np.zeros(model.nv)
        self.limit_margin = float(limit_margin)
        self.limit_zone = float(limit_zone)
        self.limit_rate = float(limit_rate)
        self.scale_state: np.ndarray | None = None  # the filtered S (limit_rate < 1)
        # the weighted joints: one configuration coordinate, finite limits, free
        position = {int(i): k for k, i in enumerate(self.free)}
        q_idx, v_idx, low, high = [], [], [], []
        for joint in list(model.joints)[1:]:
            if joint.nq != 1 or joint.nv != 1 or joint.idx_v not in position:
                continue
            lo, hi = model.lowerPositionLimit[joint.idx_q], model.upperPositionLimit[joint.idx_q]
            if math.isfinite(lo) and math.isfinite(hi) and hi > lo:
                q_idx.append(joint.idx_q)
                v_idx.append(position[joint.idx_v])
                low.append(lo)
                high.append(hi)
        self._limited = (
            np.array(q_idx, dtype=int),
            np.array(v_idx, dtype=int),
            np.array(low, dtype=float),
            np.array(high, dtype=float),
        )

    def linearize(self, q: np.ndarray) -> None:
        """Refresh the kinematics at q and every level's residual and Jacobian."""
        model, data = self.model, self.data
        pin.jacobianCenterOfMass(model, data, q, False)  # FK, joint Jacobians, CoM, J_com
        pin.updateFramePlacements(model, data)
        for level in self.levels:
            for task, err, jac, scale in level.rows:
                task.compute(model, data, err, jac)
                if scale != 1.0:
                    err *= scale
                    jac *= scale

    @property
    def residual(self) -> float:
        """Norm of the stacked residual of every level at the last linearization."""
        errs = [level.err for level in self.levels]
        return float(np.linalg.norm(errs[0] if len(errs) == 1 else np.concatenate(errs)))

    def _pinv_apply(self, level: _Level, a: np.ndarray, rhs: np.ndarray) -> np.ndarray:
        """A⁺ rhs for the first level (see the module docstring), A of shape (m, n_free)."""
        if self.damping > 0.0:
            gram = np.matmul(a, a.T, out=level.gram)
            gram.flat[level.diag] += self.damping
            return a.T @ solve_spd(gram, rhs)
        return np.linalg.pinv(a, rcond=self.rcond) @ rhs

    def _projected_pinv(self, jac: np.ndarray, a: np.ndarray) -> np.ndarray:
        """(J P)⁺ by truncated SVD, singular values below ``rcond`` σ_max(J) dropped.

        The cut-off is relative to the unprojected J: a direction that the higher levels
        already take (J P ≈ 0 up to round-off) is not inverted, which a relative cut-off
        on J P itself, or a damping of order 1e-12, would amplify.
        """
        scale = float(np.linalg.norm(jac, 2))
        top = float(np.linalg.norm(a, 2))
        if top <= self.rcond * scale:
            return np.zeros((a.shape[1], a.shape[0]))
        return np.linalg.pinv(a, rcond=self.rcond * scale / top)

    def direction(self, q: np.ndarray) -> np.ndarray:
        """The step on the free coordinates, shape (n_free,), from q linearized last.

        The first level uses the solver's pseudo-inverse (damped or SVD); the projected
        lower levels, a truncated SVD (:meth:`_projected_pinv`).
        """
        pull = pin.difference(self.model, q, self.q_posture)
        if not self._all_free:
            pull = pull[self.free]
        if self.posture_gain != 1.0:
            pull *= self.posture_gain
        scale = self._step_scales(q)
        step = pull if scale is None else pull / scale
        projector: np.ndarray | None = None  # P_{i-1}; None: the identity
        # The SVD path works on a fresh (m, n_free) copy, as the standing solver always has:
        # LAPACK's round-off depends on the buffer's memory layout, and the standing
        # configuration feeds every closed-loop result, so it is kept bit for bit.
        view = self._all_free and self.damping > 0.0
        for i, level in enumerate(self.levels):
            jac = level.jac if view else level.jac[:, self.free]
            if scale is not None:
                jac = jac * scale
            rhs = jac @ step
            np.add(rhs, level.err, out=rhs)
            np.negative(rhs, out=rhs)
            last = i + 1 == len(self.levels)
            if projector is None and last:
                step = step + self._pinv_apply(level, jac, rhs)
                break
            if projector is None:
                a, a_pinv = jac, np.linalg.pinv(jac, rcond=self.rcond)
                projector = np.eye(len(self.free))
            else:
                a = jac @ projector
                a_pinv = self._projected_pinv(jac, a)
            step = step + a_pinv @ rhs
            projector = projector - a_pinv @ a
        return step if scale is None else step * scale

    @property
    def limits(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The weighted joints' (q index, index among the free coordinates, lower, upper).

        Each shape (n,): joints of one configuration coordinate with finite limits.
        """
        return self._limited

    def column_scales(self, q: np.ndarray) -> np.ndarray | None:
        """S's diagonal on the free coordinates at q, shape (n_free,), or None where it is I."""
        if self.limit_margin <= 0.0 or not len(self._limited[0]):
            return None
        q_idx, v_idx, low, high = self._limited
        s = limit_scales(q, q_idx, low, high, self.limit_margin, self.limit_zone)
        if (s == 1.0).all():
            return None
        scale = np.ones(len(self.free))
        scale[v_idx] = s
        return scale

    def _step_scales(self, q: np.ndarray) -> np.ndarray | None:
        """The scales this step uses: S(q), or its filter with ``limit_rate`` < 1."""
        target = self.column_scales(q)
        if self.limit_rate >= 1.0:
            return target
        state = self.scale_state
        if state is None:
            if target is None:
                return None
            state = self.scale_state = np.ones(len(self.free))
        if target is None:
            state += self.limit_rate * (1.0 - state)
            if float(np.abs(1.0 - state).max()) < LIMIT_SCALE_SNAP:
                self.scale_state = None
                return None
        else:
            state += self.limit_rate * (target - state)
        return state

    def step(self, q: np.ndarray) -> np.ndarray:
        """Linearize at q and return the tangent step dq, shape (nv,) (the buffer is reused).

        Zero on the frozen coordinates; its norm is at most ``max_step``.
        """
        self.linearize(q)
        step = self.direction(q)
        if self.max_step < math.inf:
            step = min(1.0, self.max_step / max(float(np.linalg.norm(step)), 1e-300)) * step
        dq = self._dq
        if self._all_free:
            dq[:] = step
        else:
            dq[self.free] = step
        return dq

    def solve(
        self,
        q: np.ndarray,
        tol: float = 1e-12,
        max_iterations: int = 200,
        what: str = "kinematic tasks not met",
    ) -> np.ndarray:
        """Iterate from q until the residual norm is below ``tol``; return q, shape (nq,).

        Args:
            q: Initial guess, shape (nq,).
            tol: Threshold on the residual norm (units of the tasks' rows).
            max_iterations: Steps allowed.
            what: Message of the ConvergenceError.

        Raises:
            ConvergenceError: The residual stayed above ``tol`` for ``max_iterations`` steps.
        """
        q = np.array(q, dtype=float)
        for _ in range(max_iterations):
            dq = self.step(q)
            if self.residual < tol:
                return q
            q = pin.integrate(self.model, q, dq)
        raise ConvergenceError(what, self.residual, max_iterations)

    def __repr__(self) -> str:
        return (
            f"GaussNewtonIK(levels={[len(level.tasks) for level in self.levels]}, "
            f"damping={self.damping:g}, max_step={self.max_step:g}, "
            f"posture_gain={self.posture_gain:g})"
        )
