"""The sensors a real flexible arm has, read from (q, v) exactly as the simulator reads them.

A hub-driven flexible arm on hardware measures:

* the hub angle θ_m [rad] and rate θ̇_m [rad/s] (motor encoder) — simulator paths
  ``<robot>.<hub>.angle`` and ``<robot>.<hub>.anglerate``;
* the coupling torque at the link root (a strain gauge bridge near the clamp): the spring-damper
  torque of the first elastic joint, τ_g = −k (q_1 − q_rest) − d q̇_1 [N·m] — path
  ``<robot>.<gauge joint>.torque``. It is the bending moment transmitted across that joint,
  positive when the hub drags the link forward (the link lags, q_1 < 0);
* the tip position (a camera above the arm): the tip frame origin x, y in the world frame [m]
  — paths ``<robot>.<tip frame>.position.x|y``.

:class:`ArmSensors` evaluates these from a state (q, v) with the same formulas as
:class:`wbc.simulation.Simulator`'s sensor paths (a test checks they agree), so a controller
given only ``compute(t, q, v)`` uses nothing a real arm would not measure. Optional zero-mean
Gaussian noise (seeded) is added to each channel.

The tip angle is the camera's: θ_t = atan2(y_tip − y_hub, x_tip − x_hub) in the world frame
(the hub axis is world z), unwrapped to lie within ±π of the hub angle.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import FrameNotFound, InvalidParameter, JointNotFound, require_positive
from ..model.robot import Robot


@dataclass(frozen=True)
class SensorNoise:
    """Standard deviations of zero-mean Gaussian sensor noise (0 = noise-free).

    Attributes:
        hub_angle: Encoder angle noise [rad].
        hub_rate: Encoder rate noise [rad/s].
        gauge_torque: Strain-gauge torque noise [N·m].
        tip_position: Camera noise on each of x, y [m].
    """

    hub_angle: float = 0.0
    hub_rate: float = 0.0
    gauge_torque: float = 0.0
    tip_position: float = 0.0

    def __post_init__(self) -> None:
        for name in ("hub_angle", "hub_rate", "gauge_torque", "tip_position"):
            require_positive(f"noise.{name}", getattr(self, name), allow_zero=True)

    @property
    def is_zero(self) -> bool:
        """True when every channel is noise-free."""
        return not (self.hub_angle or self.hub_rate or self.gauge_torque or self.tip_position)


@dataclass(frozen=True)
class ArmReading:
    """One sample of the arm's sensors.

    Attributes:
        hub_angle: θ_m [rad].
        hub_rate: θ̇_m [rad/s].
        gauge_torque: Root coupling torque τ_g [N·m].
        tip_position: Tip frame origin (x, y) in the WORLD frame, shape (2,) [m].
        tip_angle: θ_t = atan2 of the tip position relative to the hub axis [rad].
    """

    hub_angle: float
    hub_rate: float
    gauge_torque: float
    tip_position: np.ndarray
    tip_angle: float


class ArmSensors:
    """Hub encoder, root strain gauge and tip camera of a hub-driven flexible arm.

    Args:
        robot: The arm (fixed base, one actuated hub joint about world z).
        hub_joint: Name of the actuated hub joint.
        tip_frame: Frame whose origin the camera tracks.
        gauge_joint: Elastic joint carrying the strain gauge; default the first elastic joint
            (the one nearest the hub).
        noise: Noise levels; default noise-free.
        seed: Seed of the noise generator.

    Raises:
        JointNotFound: ``hub_joint`` is not actuated or ``gauge_joint`` is not elastic.
        FrameNotFound: ``tip_frame`` is not in the model.
        InvalidParameter: The robot has no elastic joint.
    """

    def __init__(
        self,
        robot: Robot,
        hub_joint: str = "hub",
        tip_frame: str = "arm_tip",
        gauge_joint: str | None = None,
        noise: SensorNoise | None = None,
        seed: int | None = 0,
    ) -> None:
        model = robot.model
        if hub_joint not in robot.actuated_joints:
            raise JointNotFound(hub_joint, robot.actuated_joints)
        if not model.existFrame(tip_frame):
            raise FrameNotFound(tip_frame, [f.name for f in model.frames])
        elastic = {e.name: e for e in robot.elastic_joints}
        if not elastic:
            raise InvalidParameter("robot", robot.name, "has no elastic joint for the gauge")
        gauge_name = robot.elastic_joints[0].name if gauge_joint is None else gauge_joint
        if gauge_name not in elastic:
            raise JointNotFound(gauge_name, elastic)
        self.robot = robot
        self.hub_joint = hub_joint
        self.tip_frame = tip_frame
        self.gauge = elastic[gauge_name]
        hub = model.joints[robot.joint_id(hub_joint)]
        self._hub_q, self._hub_v = int(hub.idx_q), int(hub.idx_v)
        self._tip = int(model.getFrameId(tip_frame))
        self._hub_frame = int(model.getFrameId(model.names[robot.joint_id(hub_joint)]))
        self._data = model.createData()
        self.noise = SensorNoise() if noise is None else noise
        self._rng = np.random.default_rng(seed)

    @property
    def hub_q(self) -> int:
        """Configuration index of the hub joint."""
        return self._hub_q

    @property
    def hub_v(self) -> int:
        """Velocity index of the hub joint."""
        return self._hub_v

    @property
    def paths(self) -> dict[str, str]:
        """Simulator sensor paths of the channels, by channel name.

        Keys ``hub_angle``, ``hub_rate``, ``gauge_torque``, ``tip_x``, ``tip_y``.
        """
        name = self.robot.name
        return {
            "hub_angle": f"{name}.{self.hub_joint}.angle",
            "hub_rate": f"{name}.{self.hub_joint}.anglerate",
            "gauge_torque": f"{name}.{self.gauge.name}.torque",
            "tip_x": f"{name}.{self.tip_frame}.position.x",
            "tip_y": f"{name}.{self.tip_frame}.position.y",
        }

    def read(self, q: ArrayLike, v: ArrayLike) -> ArmReading:
        """Sensor values at state (q, v), with noise if configured.

        Args:
            q: Configuration, shape (nq,).
            v: Velocity, shape (nv,).
        """
        qa, va = np.asarray(q, dtype=float), np.asarray(v, dtype=float)
        g = self.gauge
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, qa)
        tip = pin.updateFramePlacement(model, data, self._tip).translation
        hub = pin.updateFramePlacement(model, data, self._hub_frame).translation
        hub_angle = float(qa[self._hub_q])
        hub_rate = float(va[self._hub_v])
        torque = -g.stiffness * (float(qa[g.idx_q]) - g.rest) - g.damping * float(va[g.idx_v])
        position = np.array(tip[:2], dtype=float)
        n = self.noise
        if not n.is_zero:
            rng = self._rng
            hub_angle += n.hub_angle * float(rng.standard_normal())
            hub_rate += n.hub_rate * float(rng.standard_normal())
            torque += n.gauge_torque * float(rng.standard_normal())
            position = position + n.tip_position * rng.standard_normal(2)
        rel = position - np.asarray(hub[:2])
        raw = math.atan2(float(rel[1]), float(rel[0]))
        tip_angle = hub_angle + math.remainder(raw - hub_angle, 2.0 * math.pi)
        return ArmReading(hub_angle, hub_rate, torque, position, tip_angle)

    def tip_angle(self, q: ArrayLike) -> float:
        """Noise-free camera tip angle θ_t [rad] at configuration q (ground truth)."""
        qa = np.asarray(q, dtype=float)
        model, data = self.robot.model, self._data
        pin.forwardKinematics(model, data, qa)
        tip = pin.updateFramePlacement(model, data, self._tip).translation
        hub = pin.updateFramePlacement(model, data, self._hub_frame).translation
        raw = math.atan2(float(tip[1] - hub[1]), float(tip[0] - hub[0]))
        hub_angle = float(qa[self._hub_q])
        return hub_angle + math.remainder(raw - hub_angle, 2.0 * math.pi)

    def __repr__(self) -> str:
        return (
            f"ArmSensors(hub={self.hub_joint!r}, gauge={self.gauge.name!r}, "
            f"tip={self.tip_frame!r}, noise={self.noise})"
        )
