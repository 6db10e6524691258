"""Sensor and actuator paths, after the MatODE ``odesim`` interface.

A path names one scalar. ``<robot>`` is ``robot.name`` (e.g. ``"icub"``):

==================================================  ==============================================
path                                                value
==================================================  ==============================================
``<robot>.<joint>.angle``                           joint position q [rad] (or [m])
``<robot>.<joint>.anglerate``                       joint velocity q̇ [rad/s]
``<robot>.<joint>.torque``                          torque applied on the joint [N·m]: the
                                                    (clipped) motor torque of the last step for
                                                    an actuated joint, the spring-damper torque
                                                    −k (q − q_rest) − d q̇ for an elastic joint
``<robot>.<frame>.position.x|y|z``                  frame origin in the world frame [m]
``<robot>.<frame>.velocity.x|y|z``                  linear velocity of the frame origin,
                                                    LOCAL_WORLD_ALIGNED [m/s]
``<robot>.<frame>.orientation.x|y|z|w``             unit quaternion of the frame's rotation in
                                                    the world frame (Pinocchio's coefficient
                                                    order x, y, z, w)
``<robot>.com.x|y|z``                               centre of mass in the world frame [m]
``<robot>.<contact>.wrench.fx|fy|fz|tx|ty|tz``      contact wrench of the last step at the
                                                    contact frame origin, LOCAL_WORLD_ALIGNED
                                                    [N, N·m] (zero when inactive)
``<robot>.<frame>.x|y|z@<robot>.<frame2>``          position of frame relative to frame2,
                                                    p_frame − p_frame2, in world axes [m]
==================================================  ==============================================

Actuator paths are ``<robot>.<joint>.torque`` for the actuated joints; their index is the
joint's position in ``robot.actuated_joints``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from ..exceptions import PathNotFound

if TYPE_CHECKING:  # pragma: no cover
    from .measurement import Measured
    from .simulator import Simulator

SENSOR_PATTERNS = (
    "<robot>.<joint>.angle",
    "<robot>.<joint>.anglerate",
    "<robot>.<joint>.torque",
    "<robot>.<frame>.position.x|y|z",
    "<robot>.<frame>.velocity.x|y|z",
    "<robot>.<frame>.orientation.x|y|z|w",
    "<robot>.com.x|y|z",
    "<robot>.<contact>.wrench.fx|fy|fz|tx|ty|tz",
    "<robot>.<frame>.x|y|z@<robot>.<frame2>",
)
_AXES = {"x": 0, "y": 1, "z": 2}
_QUAT = {"x": 0, "y": 1, "z": 2, "w": 3}
_WRENCH = {"fx": 0, "fy": 1, "fz": 2, "tx": 3, "ty": 4, "tz": 5}
_JOINT_QUANTITIES = ("angle", "anglerate", "torque")


@dataclass(frozen=True)
class Sensor:
    """One parsed sensor path.

    Attributes:
        path: The path as given.
        kind: "angle", "anglerate", "torque", "position", "velocity", "orientation", "com",
            "wrench" or "relative".
        index: Joint q/v index, frame id or contact row, depending on ``kind``.
        component: Component index (axis, quaternion coefficient or wrench entry).
        other: Second frame id of a relative sensor, else -1.
    """

    path: str
    kind: str
    index: int
    component: int
    other: int = -1


class SensorSet:
    """Parses paths against a simulator's robot and reads the registered sensors.

    Args:
        sim: The simulator whose robot and state are read.
    """

    def __init__(self, sim: Simulator) -> None:
        self.sim = sim
        robot = sim.robot
        model = robot.model
        self.prefix = robot.name + "."
        self.frames = {f.name: i for i, f in enumerate(model.frames)}
        self.joints: dict[str, tuple[int, int]] = {}
        for jid in range(1, model.njoints):
            j = model.joints[jid]
            if j.nq == 1 and j.nv == 1:
                self.joints[model.names[jid]] = (int(j.idx_q), int(j.idx_v))
        self.contacts = {name: i for i, name in enumerate(sim.contact_names)}
        self.sensors: list[Sensor] = []
        self._index: dict[str, int] = {}
        self.data = model.createData()

    # ------------------------------------------------------------------ parsing
    def _unknown(self, path: str, choices: list[str]) -> PathNotFound:
        return PathNotFound(path, choices)

    def _frame(self, path: str, name: str, suffix: str) -> int:
        if name not in self.frames:
            raise self._unknown(path, [f"{self.prefix}{f}.{suffix}" for f in self.frames])
        return self.frames[name]

    def _strip(self, path: str, part: str) -> str:
        if not part.startswith(self.prefix):
            raise self._unknown(
                path, [p.replace("<robot>", self.prefix[:-1]) for p in SENSOR_PATTERNS]
            )
        return part[len(self.prefix) :]

    def parse(self, path: str) -> Sensor:
        """Parse ``path`` into a :class:`Sensor`.

        Raises:
            PathNotFound: Unknown pattern, robot, joint, frame, contact or component; the
                message lists the valid choices for the part that is wrong.
        """
        if not isinstance(path, str):
            raise PathNotFound(repr(path), SENSOR_PATTERNS)
        patterns = [p.replace("<robot>", self.prefix[:-1]) for p in SENSOR_PATTERNS]
        if "@" in path:
            left, _, right = path.partition("@")
            body = self._strip(path, left)
            frame2 = self._strip(path, right)
            name, _, axis = body.rpartition(".")
            if axis not in _AXES:
                raise self._unknown(path, patterns)
            fid = self._frame(path, name, f"{axis}@{right}")
            if frame2 not in self.frames:
                raise self._unknown(path, [f"{left}@{self.prefix}{f}" for f in self.frames])
            return Sensor(path, "relative", fid, _AXES[axis], self.frames[frame2])
        body = self._strip(path, path)
        head, _, last = body.rpartition(".")
        if last in _JOINT_QUANTITIES and head:
            if head not in self.joints:
                raise self._unknown(path, [f"{self.prefix}{j}.{last}" for j in self.joints])
            iq, iv = self.joints[head]
            return Sensor(path, last, iq if last == "angle" else iv, 0)
        if head == "com":
            if last not in _AXES:
                raise self._unknown(path, [f"{self.prefix}com.{a}" for a in _AXES])
            return Sensor(path, "com", 0, _AXES[last])
        name, _, quantity = head.rpartition(".")
        if quantity in ("position", "velocity") and name:
            if last not in _AXES:
                raise self._unknown(path, [f"{self.prefix}{head}.{a}" for a in _AXES])
            return Sensor(
                path, quantity, self._frame(path, name, f"{quantity}.{last}"), _AXES[last]
            )
        if quantity == "orientation" and name:
            if last not in _QUAT:
                raise self._unknown(path, [f"{self.prefix}{head}.{a}" for a in _QUAT])
            return Sensor(
                path, quantity, self._frame(path, name, f"{quantity}.{last}"), _QUAT[last]
            )
        if quantity == "wrench" and name:
            if name not in self.contacts:
                raise self._unknown(
                    path, [f"{self.prefix}{c}.wrench.{last}" for c in self.contacts]
                )
            if last not in _WRENCH:
                raise self._unknown(path, [f"{self.prefix}{head}.{w}" for w in _WRENCH])
            return Sensor(path, "wrench", self.contacts[name], _WRENCH[last])
        raise self._unknown(path, patterns)

    def register(self, path: str) -> int:
        """Register ``path`` (idempotent) and return its index in the sensor vector."""
        if path in self._index:
            return self._index[path]
        sensor = self.parse(path)
        self._index[path] = len(self.sensors)
        self.sensors.append(sensor)
        return self._index[path]

    @property
    def paths(self) -> list[str]:
        """The registered paths, in sensor-vector order."""
        return [s.path for s in self.sensors]

    # ------------------------------------------------------------------ reading
    def read(
        self, sensors: list[Sensor] | None = None, measured: Measured | None = None
    ) -> np.ndarray:
        """Evaluate ``sensors`` (default: the registered ones) at the current state.

        With ``measured`` (a :class:`~wbc.simulation.measurement.Measured`), positions,
        velocities and wrenches are those of the measurement instead of the true ones.
        """
        sensors = self.sensors if sensors is None else sensors
        sim = self.sim
        model, data = sim.robot.model, self.data
        q, v = (sim.q, sim.v) if measured is None else (measured.q, measured.v)
        wrenches = sim.contact_wrenches_array if measured is None else measured.wrenches
        kinds = {s.kind for s in sensors}
        if kinds & {"position", "velocity", "orientation", "relative"}:
            pin.forwardKinematics(model, data, q, v)
            pin.updateFramePlacements(model, data)
        com = pin.centerOfMass(model, data, q) if "com" in kinds else np.zeros(3)
        torque = sim.joint_torques() if "torque" in kinds else np.zeros(0)
        out = np.empty(len(sensors))
        for k, s in enumerate(sensors):
            if s.kind == "angle":
                out[k] = q[s.index]
            elif s.kind == "anglerate":
                out[k] = v[s.index]
            elif s.kind == "torque":
                out[k] = torque[s.index]
            elif s.kind == "position":
                out[k] = data.oMf[s.index].translation[s.component]
            elif s.kind == "velocity":
                vel = pin.getFrameVelocity(model, data, s.index, pin.LOCAL_WORLD_ALIGNED)
                out[k] = vel.linear[s.component]
            elif s.kind == "orientation":
                quat = pin.Quaternion(data.oMf[s.index].rotation)
                out[k] = quat.coeffs()[s.component]
            elif s.kind == "com":
                out[k] = com[s.component]
            elif s.kind == "wrench":
                out[k] = wrenches[s.index, s.component]
            else:  # relative
                delta = data.oMf[s.index].translation - data.oMf[s.other].translation
                out[k] = delta[s.component]
        return out


def actuator_paths(robot_name: str, actuated_joints: tuple[str, ...]) -> list[str]:
    """Actuator paths ``<robot>.<joint>.torque`` in actuator-vector order."""
    return [f"{robot_name}.{j}.torque" for j in actuated_joints]
