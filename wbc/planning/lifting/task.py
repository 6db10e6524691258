"""The lift: its task (start, end, duration) and its trajectory (body and load profiles)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ...exceptions import (
    require_finite,
    require_positive,
)
from ...model.robot import Robot
from ..trajectories import (
    PiecewiseConstantAcceleration,
    bang_bang_profile,
)
from .dimensions import LIFTER_JOINTS
from .kinematics import LifterKinematics, UnreachableTarget


# --------------------------------------------------------------------------- the lift
@dataclass(frozen=True)
class LiftTask:
    """Where the body centroid and the load start and end, and how long the lift takes.

    Heights are WORLD z of the body centroid (``Y``) and of the load (``y``); the body stays at
    x = 0 (above the ankle), the load at x = ``load_offset_x``.

    Attributes:
        body_start: ``Y(0)`` [m].
        body_end: ``Y(T)`` [m].
        load_start: ``y(0)`` [m].
        load_end: ``y(T)`` [m].
        duration: ``T`` [s].
        load_offset_x: Horizontal position of the load [m].
    """

    body_start: float = 0.55
    body_end: float = 0.78
    load_start: float = 0.10
    load_end: float = 0.60
    duration: float = 1.5
    load_offset_x: float = 0.0

    def __post_init__(self) -> None:
        for name in ("body_start", "body_end", "load_start", "load_end", "load_offset_x"):
            require_finite(name, getattr(self, name))
        require_positive("duration", self.duration)

    def body_point(self, height: ArrayLike) -> np.ndarray:
        """Body centroid (x, z) for heights ``Y``, shape (N, 2) [m]."""
        h = np.atleast_1d(np.asarray(height, dtype=float))
        return np.stack([np.zeros_like(h), h], axis=1)

    def load_point(self, height: ArrayLike) -> np.ndarray:
        """Load (x, z) for heights ``y``, shape (N, 2) [m]."""
        h = np.atleast_1d(np.asarray(height, dtype=float))
        return np.stack([np.full_like(h, self.load_offset_x), h], axis=1)


@dataclass(frozen=True, eq=False)
class LiftTrajectory:
    """Body and load height profiles plus the inverse kinematics that turns them into joints.

    Attributes:
        task: The lift task (offsets, duration).
        body: ``Y(t)``.
        load: ``y(t)``.
        kinematics: The lifter's inverse kinematics.
    """

    task: LiftTask
    body: PiecewiseConstantAcceleration
    load: PiecewiseConstantAcceleration
    kinematics: LifterKinematics

    @property
    def duration(self) -> float:
        """``T`` [s]."""
        return self.task.duration

    def breakpoints(self) -> np.ndarray:
        """Union of the switching times of both profiles, shape (k,) [s]."""
        return np.unique(np.concatenate([self.body.breakpoints, self.load.breakpoints]))

    def heights(self, t: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """``(Y(t), y(t))`` [m]."""
        return self.body.evaluate(t)[0], self.load.evaluate(t)[0]

    def joint_motion(
        self, t: ArrayLike, *, clip: bool = False
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Joint positions, velocities, accelerations at times ``t``.

        Args:
            t: Scalar or shape (N,) [s].
            clip: See :meth:`LifterKinematics.inverse_kinematics`.

        Returns:
            ``(q, v, a)`` each shape (4,) for a scalar ``t`` or (N, 4) [rad], [rad/s], [rad/s²].
        """
        scalar = np.ndim(t) == 0
        tt = np.atleast_1d(np.asarray(t, dtype=float))
        yb, vb, ab = self.body.evaluate(tt)
        yl, vl, al = self.load.evaluate(tt)
        task, z = self.task, np.zeros_like(tt)
        q, v, a = self.kinematics.inverse_kinematics(
            task.body_point(yb),
            task.load_point(yl),
            np.stack([z, vb], axis=1),
            np.stack([z, vl], axis=1),
            np.stack([z, ab], axis=1),
            np.stack([z, al], axis=1),
            clip=clip,
        )
        if scalar:
            return q[0], v[0], a[0]
        return q, v, a


def comparison_trajectory(robot: Robot, task: LiftTask) -> LiftTrajectory:
    """The comparison lift: body and load each bang-bang over ``[0, T]``, simultaneously.

    ``Y`` accelerates at ``4 (Y_end − Y_start)/T²`` for ``T/2`` then decelerates at the
    opposite rate; the same for ``y``. This is the rest-to-rest motion with one constant
    acceleration magnitude each for the body and the load.

    Raises:
        UnreachableTarget: The start or end posture is out of reach or outside joint limits.
    """
    kin = LifterKinematics.from_robot(robot)
    check_task(kin, task)
    return LiftTrajectory(
        task,
        bang_bang_profile(task.body_start, task.body_end, task.duration),
        bang_bang_profile(task.load_start, task.load_end, task.duration),
        kin,
    )


def check_task(kinematics: LifterKinematics, task: LiftTask) -> None:
    """Check that the start and end postures are reachable and within the joint limits.

    Raises:
        UnreachableTarget: With the offending posture named.
    """
    for label, yb, yl in (
        ("start", task.body_start, task.load_start),
        ("end", task.body_end, task.load_end),
    ):
        pb, pl = task.body_point(yb), task.load_point(yl)
        try:
            q, _, _ = kinematics.inverse_kinematics(pb, pl)
        except UnreachableTarget as err:
            raise UnreachableTarget(f"{label} ({err.name})", (yb, yl), err.reason) from None
        bad = (q[0] < kinematics.lower) | (q[0] > kinematics.upper)
        if np.any(bad):
            names = [n for n, b in zip(LIFTER_JOINTS, bad, strict=True) if b]
            raise UnreachableTarget(
                f"{label} posture",
                (yb, yl),
                f"needs {names} outside the joint limits (q = {np.round(q[0], 3).tolist()} rad)",
            )
