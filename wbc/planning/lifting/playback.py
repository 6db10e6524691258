"""Playing a lift back: computed-torque tracking on the simulator."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ...exceptions import (
    InvalidGain,
    require_positive,
)
from ...model.robot import Robot
from .dimensions import LOAD_FRAME
from .task import LiftTrajectory


# --------------------------------------------------------------------------- playback
class ComputedTorqueTracker:
    """Computed torque plus PD on a lift: τ = RNEA(q, q̇, q̈_d + K_d (q̇_d − q̇) + K_p (q_d − q)).

    Equivalent to ``M(q) (q̈_d + K_d ė + K_p e) + h(q, q̇)``; with an exact model the tracking
    error obeys ``ë + K_d ė + K_p e = 0``. After ``T`` the reference holds the final posture.

    Args:
        robot: The lifter.
        trajectory: The lift to play back.
        kp: Position gain, scalar or shape (na,) [1/s²].
        kd: Velocity gain, scalar or shape (na,) [1/s].

    Raises:
        InvalidGain: A gain is not finite and > 0.
    """

    def __init__(
        self, robot: Robot, trajectory: LiftTrajectory, kp: ArrayLike = 400.0, kd: ArrayLike = 40.0
    ) -> None:
        self.robot = robot
        self.trajectory = trajectory
        self.kp = _gain("kp", kp, robot.na)
        self.kd = _gain("kd", kd, robot.na)
        self._data = robot.model.createData()

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Desired ``(q, q̇, q̈)`` at time ``t``, each shape (4,) [rad], [rad/s], [rad/s²]."""
        q, v, a = self.trajectory.joint_motion(float(t))
        return q, v, a

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Motor torques at time ``t`` [s] for the measured state, shape (na,) [N·m]."""
        qd, vd, ad = self.reference(t)
        q = np.asarray(q, dtype=float)
        v = np.asarray(v, dtype=float)
        cmd = ad + self.kd * (vd - v) + self.kp * (qd - q)
        tau = pin.rnea(self.robot.model, self._data, q, v, cmd)
        return np.asarray(tau)[self.robot.actuated_v]

    def __repr__(self) -> str:
        return f"ComputedTorqueTracker(kp={self.kp.tolist()}, kd={self.kd.tolist()})"


def _gain(name: str, value: ArrayLike, size: int) -> np.ndarray:
    try:
        arr = np.broadcast_to(np.asarray(value, dtype=float), (size,)).copy()
    except ValueError as err:
        raise InvalidGain(name, value, f"must be a scalar or shape ({size},)") from err
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise InvalidGain(name, value, "must be finite and > 0")
    return arr


@dataclass(frozen=True, eq=False)
class Playback:
    """A simulated playback of a lift.

    Attributes:
        time: Sample times [s], shape (N,).
        q: Joint positions, shape (N, 4) [rad].
        tau: Commanded torques, shape (N, 4) [N·m].
        load: Load (x, z) in the WORLD frame, shape (N, 2) [m].
        final_load_error: |load − target| at the end [m].
    """

    time: np.ndarray
    q: np.ndarray
    tau: np.ndarray
    load: np.ndarray
    final_load_error: float


def simulate_playback(
    robot: Robot,
    trajectory: LiftTrajectory,
    *,
    kp: ArrayLike = 400.0,
    kd: ArrayLike = 40.0,
    dt: float = 1e-3,
    settle: float = 0.3,
) -> Playback:
    """Play a lift back on :class:`wbc.simulation.Simulator` with a :class:`ComputedTorqueTracker`.

    The simulator starts at the lift's initial posture, at rest, without contacts (the
    lifter is bolted to the ground), and runs for ``T + settle``.

    Args:
        robot: The lifter.
        trajectory: The lift.
        kp: Position gain [1/s²].
        kd: Velocity gain [1/s].
        dt: Control period [s].
        settle: Extra time after the lift [s].

    Raises:
        InvalidGain: Bad gains.
        SimulationDiverged: From the simulator.
    """
    from ...simulation import Simulator, run  # the simulator is not needed for planning

    tracker = ComputedTorqueTracker(robot, trajectory, kp, kd)
    q0, _, _ = tracker.reference(0.0)
    sim = Simulator(robot, dt=dt, substeps=1, contact_model="none", q0=q0)
    log = run(
        sim, tracker, trajectory.duration + require_positive("settle", settle, allow_zero=True)
    )
    data = robot.model.createData()
    lid = robot.frame_id(LOAD_FRAME)
    qs = np.vstack([log.q, sim.q[None, :]])
    load = np.empty((qs.shape[0], 2))
    for i, qi in enumerate(qs):
        pin.framesForwardKinematics(robot.model, data, qi)
        p = data.oMf[lid].translation
        load[i] = p[0], p[2]
    target = np.array([trajectory.task.load_offset_x, trajectory.task.load_end])
    return Playback(
        time=np.append(log.time, sim.time),
        q=qs,
        tau=np.vstack([log.tau, log.tau[-1:]]),
        load=load,
        final_load_error=float(np.linalg.norm(load[-1] - target)),
    )


def load_position(robot: Robot, q: ArrayLike) -> np.ndarray:
    """WORLD (x, z) of the load for configuration ``q`` (forward kinematics), shape (2,) [m]."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, np.asarray(q, dtype=float))
    p = data.oMf[robot.frame_id(LOAD_FRAME)].translation
    return np.array([p[0], p[2]])
