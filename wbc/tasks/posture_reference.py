"""A postural reference that is exactly consistent with a moving CoM reference."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameter
from ..model.inverse_kinematics import (
    ComPositionTask,
    FramePlacementTask,
    GaussNewtonIK,
    KinematicTask,
)
from ..model.robot import Robot
from ..model.workspace import PinocchioWorkspace

GN_DAMPING = 1e-12
"""Damping λ of the Gauss–Newton step's J Jᵀ + λ I (the compiled tick gets it from here)."""
GN_CONVERGED = 1e-12
"""Largest step [rad] after which a repeated CoM target is taken as solved (no new step)."""
POSTURE_GAIN = 0.05
"""α of the reference's pull toward the nominal posture, dq = α p + J⁺ (−e − α J p).

Plain Gauss–Newton (α = 1) tracks the nearest configuration by a fixed-point iteration
whose null-space error is multiplied by −k each tick, k the curvature of the feet-and-CoM
manifold weighted by the distance to the nominal posture (it grows with the CoM offset). On
iCub's two feet the largest k passes 1 at a lateral CoM offset of 3.4 cm: there q^d starts
to alternate tick by tick with a growing amplitude, its finite-difference acceleration
q̈^d ≈ δ/dt² feeds the posture and the angular momentum reference, and the ankle torques
explode within 40 ms while the joints have hardly moved (issue 15, "Known obstacle"). With
α the factor is 1 − α (1 + k); k reaches 7.1 with the CoM over either sole's centre and 21
at the front outer corners of the support polygon shrunk by 1 cm, and α = 0.05 keeps the
iteration a contraction up to k = 39 (the tasks themselves are still met by the full
Newton step; the directions the curvature does not touch converge by 1 − α per tick, so
the reference trails the nearest configuration by ≈ 1/α ticks in the tasks' null space).
:func:`wbc.analysis.com_offset.reference_iteration_radius` measures the radius.
"""

LIMIT_MARGIN = 0.02
"""With ``reference_limits`` (:class:`wbc.controllers.MomentumBalanceController`), the
reference keeps the tasks' correction off a joint within this distance of its URDF limits
[rad] (:class:`wbc.model.inverse_kinematics.GaussNewtonIK`'s ``limit_margin``).

Why: the nearest posture to the nominal one that puts iCub's CoM 5 cm to the side of its
two feet's middle has ``r_hip_roll`` at 0.315 rad, past its 0.297 limit (the CoM 3 cm off
and a 2 cm model error, issue #16), and the robot follows the reference there. With the
weighting the other joints (the other hip, the ankles, the torso) take that share, and the
smoothstep leaves the joint settling inside the band (5 and 8 cm: ≥ 0.038 and 0.034 rad from every
limit). 0.02 rad plus the band: the joints track q^d to a few hundredths of a radian under
the issue's hardware errors (the 20 mm ±y runs then stay 0.039 rad inside).

Off by default. The unweighted reference puts the CoM over either sole's centre with
``l_hip_roll`` or ``r_hip_roll`` 0.20–0.23 rad *past* its limit, which the simulator does
not stop; the weighted one gets there with every joint ≥ 0.0325 rad inside, and 1–2 cm
farther out with ≥ 0.031 rad (with the weights filtered, :data:`LIMIT_RATE`)."""
LIMIT_RATE = 0.01
"""β of the filter of the limit weighting's column scales over the reference's steps
(:class:`wbc.model.inverse_kinematics.GaussNewtonIK`'s ``limit_rate``): S follows the joints
with a time constant of 100 ticks, so that the weighted step is a contraction with the
weights it has (read at each tick's q, the weighted fixed point can repel: q^d then moves
7–13 mrad a tick with the CoM 1–2 cm beyond a sole's centre on two feet, and settles with
the filter, every joint ≥ 0.03 rad inside its limits)."""
LIMIT_ZONE = 0.04
"""Width of the band beyond :data:`LIMIT_MARGIN` over which the weighting fades out [rad]:
joints farther than 0.06 rad from both limits are not weighted. iCub's standing posture
has every joint at least 0.093 rad inside (the shoulder pitches) and the 3 cm lateral
sinusoid at least 0.080, so there the reference is the unweighted one, bit for bit."""


class ComConsistentPosture(PinocchioWorkspace):
    """q^d(t): the configuration nearest the nominal posture whose CoM is x_com^d(t).

    The feet stay at their placements in the nominal configuration q^d(0); among the
    configurations that meet the feet and put the CoM at the target, the reference is the
    one nearest the nominal posture: Gauss–Newton steps ``dq = α p + J⁺ (−e − α J p)``, p the
    difference to the nominal posture and α = :data:`POSTURE_GAIN` (J⁺ optionally weighted away
    from the joints near their limits, ``limit_margin``), on the configuration
    manifold with ``pin.integrate``
    (:class:`wbc.model.inverse_kinematics.GaussNewtonIK` over one
    :class:`~wbc.model.inverse_kinematics.FramePlacementTask` per foot and a
    :class:`~wbc.model.inverse_kinematics.ComPositionTask`, damped pseudo-inverse
    λ = 1e-12), warm-started from the previous tick, so one step per tick keeps it converged
    while the target moves smoothly.

    The compiled controller tick reimplements this step (momentum_balance_kernel.cpp) and is
    tested against it tick by tick.

    Args:
        robot: A floating-base robot.
        q_nominal: Nominal configuration q^d(0), shape (nq,).
        contacts: The feet held fixed.
        iterations: Gauss–Newton steps per :meth:`update`.
        posture_gain: α ∈ (0, 1] of the pull toward the nominal posture (1: plain
            Gauss–Newton, which oscillates past a 3.4 cm CoM offset on iCub's two feet).
        limit_margin: Weight the tasks' correction away from the joints within this
            distance of their URDF limits [rad] (:data:`LIMIT_MARGIN` is the one the
            controller's ``reference_limits`` uses); 0, the default: unweighted.
    """

    def __init__(
        self,
        robot: Robot,
        q_nominal: np.ndarray,
        contacts: Sequence[str],
        iterations: int = 1,
        posture_gain: float = POSTURE_GAIN,
        limit_margin: float = 0.0,
    ) -> None:
        if not isinstance(iterations, int) or iterations < 1:
            raise InvalidParameter("iterations", iterations, "must be an integer >= 1")
        self.robot = robot
        self.model = robot.model
        self.contacts = robot.contact_list(contacts)
        self.iterations = iterations
        self.q = np.array(q_nominal, dtype=float)
        self.q_nominal = self.q.copy()
        data = robot.model.createData()
        pin.framesForwardKinematics(self.model, data, self.q)
        self.feet = [data.oMf[c.frame_id].copy() for c in self.contacts]
        self.velocity = np.zeros(robot.nv)
        self.acceleration = np.zeros(robot.nv)
        # The tasks (feet + CoM) have full row rank away from singular postures:
        # J⁺ = Jᵀ (J Jᵀ)⁻¹, with a tiny damping for safety.
        self._com_task = ComPositionTask(pin.centerOfMass(self.model, data, self.q))
        pairs = zip(self.contacts, self.feet, strict=True)
        tasks = [FramePlacementTask(c.frame_id, foot) for c, foot in pairs]
        self.solver = GaussNewtonIK(
            self.model,
            [*tasks, self._com_task],
            self.q_nominal,
            robot.elastic_v,
            damping=GN_DAMPING,
            posture_gain=posture_gain,
            limit_margin=limit_margin,
            limit_zone=LIMIT_ZONE,
            limit_rate=LIMIT_RATE,
        )
        self._t: float | None = None
        self._target: np.ndarray | None = None
        self._residual = np.inf
        self._calls = 0
        self.tasks: list[KinematicTask] = []
        self._data = robot.model.createData()

    def configure(
        self, feet: Sequence[tuple[int, pin.SE3]], tasks: Sequence[KinematicTask] = ()
    ) -> None:
        """Change the stack: the feet held fixed (priority 0, with the CoM) and other tasks.

        The reference q^d is kept: the next :meth:`update` steps from it, so a stack whose
        tasks are met at q^d (a task started where q^d has its frame, a foot held where q^d
        has it) leaves q^d continuous.

        Args:
            feet: (frame id, world placement) of every foot held fixed.
            tasks: Further kinematic tasks (e.g. :class:`wbc.tasks.FrameTask`); those with an
                ``advance(dt)`` method have their reference filter stepped by :meth:`update`.
        """
        self.feet = [placement.copy() for _, placement in feet]
        self.tasks = list(tasks)
        rows: list[KinematicTask] = [FramePlacementTask(fid, p) for fid, p in feet]
        old = self.solver
        self.solver = solver = GaussNewtonIK(
            self.model,
            [*rows, self._com_task, *self.tasks],
            self.solver.q_posture,
            self.robot.elastic_v,
            damping=GN_DAMPING,
            posture_gain=self.solver.posture_gain,
            limit_margin=self.solver.limit_margin,
            limit_zone=self.solver.limit_zone,
            limit_rate=self.solver.limit_rate,
        )
        # the filtered limit weights carry over (the same coordinates are free)
        solver.scale_state = None if old.scale_state is None else old.scale_state.copy()
        self._residual = np.inf

    def set_nominal(self, q_nominal: np.ndarray) -> None:
        """Move the nominal posture pulled toward in the null space, shape (nq,)."""
        self.q_nominal = np.array(q_nominal, dtype=float)
        self.solver.q_posture = self.q_nominal
        self._residual = np.inf

    def placement(self, frame_id: int) -> pin.SE3:
        """World placement of a frame in the current reference q^d (a copy)."""
        pin.framesForwardKinematics(self.model, self._data, self.q)
        return self._data.oMf[frame_id].copy()

    def update(self, t: float, com: np.ndarray) -> np.ndarray:
        """Move the reference to CoM target ``com`` at time t and return q^d, shape (nq,).

        Args:
            t: Time [s]; the reference velocity and acceleration are finite differences over
                successive calls (unchanged when t does not advance).
            com: x_com^d, world frame, shape (3,) [m].

        After the call, :attr:`velocity` and :attr:`acceleration` hold ν^d and ν̇^d,
        shapes (nv,).
        """
        q_prev = self.q
        target = np.asarray(com, dtype=float)
        converged = (
            self._target is not None
            and target.shape == self._target.shape
            and bool((target == self._target).all())
        )
        self._com_task.set_target(target)
        if self.tasks:
            dt = 0.0 if self._t is None else max(t - self._t, 0.0)
            for task in self.tasks:
                advance = getattr(task, "advance", None)
                if advance is not None:
                    advance(dt)
            converged = False
        for _ in range(0 if converged and self._residual < GN_CONVERGED else self.iterations):
            # Pull toward the nominal posture in the null space of the tasks, so that q^d is a
            # function of the CoM target (no drift of the reference over repeated motions).
            dq = self.solver.step(self.q)
            self.q = pin.integrate(self.model, self.q, dq)
            self._residual = float(np.abs(dq).max())
        self._target = target.copy()
        if self._t is not None and t > self._t:
            dt = t - self._t
            velocity = pin.difference(self.model, q_prev, self.q) / dt
            self.acceleration[:] = (velocity - self.velocity) / dt if self._calls >= 1 else 0.0
            self.velocity[:] = velocity
            self._calls += 1
        self._t = t if self._t is None else max(self._t, t)
        return self.q
