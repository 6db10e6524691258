"""What a real robot's sensors report: noisy, quantized, biased, and late.

Applied by :meth:`wbc.Simulator.measure` above the physics engine, once per control period,
to the true state (q, ν) and the true contact wrenches:

* **Encoders** (the 1-DoF joints): q̂_j = Δ round((q_j + n_j) / Δ), n_j ~ N(0, σ_q²)
  (``encoder_noise`` σ_q [rad], ``encoder_resolution`` Δ [rad]; Δ = 0: no quantization).
* **Joint velocities**: ν̂_j = ν_j + n_j, n_j ~ N(0, σ_v²) (``velocity_noise`` [rad/s]).
* **Base-state estimate** (the free flyer, instead of the true base pose): position
  p̂ = p + n_p (world frame) [m], orientation R̂ = R exp(n_θ) (n_θ in the base's LOCAL frame)
  [rad], twist ν̂_b = ν_b + n (LOCAL frame) [m/s, rad/s].
* **Feet force/torque sensors**: ŵ = w + b + n per contact (LOCAL_WORLD_ALIGNED, as
  :attr:`wbc.Simulator.contact_wrenches_array`), with a constant bias b drawn once at reset,
  b ~ U[−β, β] per axis, and white noise n ~ N(0, σ²) per axis; forces [N], torques [N·m].
* **Encoder spike** (a fault, not noise): from the ``spike_tick``-th sample on (0: the first
  after a reset), for ``spike_ticks`` samples, joint ``spike_joint``'s reading is off by
  ``spike_size`` [rad] (added after the noise and quantization, as a corrupted word would be).
* **Delay**: the controller receives the measurement taken ``delay_ticks`` control periods
  earlier (the first one is repeated until the delay has filled).

All draws come from one generator seeded by ``seed``, so a run is reproducible.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameter, JointNotFound, require_positive
from ..model.robot import Robot


@dataclass(frozen=True)
class MeasurementModel:
    """Sensor imperfections (all zero, the default, is a perfect measurement).

    Attributes:
        encoder_noise: σ of the joint position noise [rad].
        encoder_resolution: Quantum Δ of the joint encoders [rad] (0: none).
        velocity_noise: σ of the joint velocity noise [rad/s].
        base_position_noise: σ of the base position estimate, world axes [m].
        base_orientation_noise: σ of the base orientation estimate, LOCAL axes [rad].
        base_velocity_noise: σ of the base twist estimate, LOCAL frame [m/s and rad/s].
        force_noise: σ of the feet F/T sensors' forces [N].
        torque_noise: σ of the feet F/T sensors' torques [N·m].
        force_bias: β: each force axis has a constant bias uniform in [−β, β] [N].
        torque_bias: β for the torque axes [N·m].
        delay_ticks: Whole control periods between measuring and actuating.
        spike_size: Encoder spike added to ``spike_joint``'s reading [rad] (0: none).
        spike_tick: Index of the first spiked sample (0: the first after a reset).
        spike_ticks: Number of consecutive spiked samples.
        spike_joint: Name of the spiked 1-DoF joint ("": the first one in model order).
        seed: Seed of every draw.
    """

    encoder_noise: float = 0.0
    encoder_resolution: float = 0.0
    velocity_noise: float = 0.0
    base_position_noise: float = 0.0
    base_orientation_noise: float = 0.0
    base_velocity_noise: float = 0.0
    force_noise: float = 0.0
    torque_noise: float = 0.0
    force_bias: float = 0.0
    torque_bias: float = 0.0
    delay_ticks: int = 0
    spike_size: float = 0.0
    spike_tick: int = 0
    spike_ticks: int = 1
    spike_joint: str = ""
    seed: int = 0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            if name in _NOT_REAL:
                continue
            require_positive(name, getattr(self, name), allow_zero=True)
        for name in ("delay_ticks", "spike_tick", "spike_ticks"):
            d = getattr(self, name)
            if isinstance(d, bool) or not isinstance(d, int | np.integer) or d < 0:
                raise InvalidParameter(name, d, "must be an integer >= 0")
        if not isinstance(self.spike_joint, str):
            raise InvalidParameter("spike_joint", self.spike_joint, "must be a joint name")

    @property
    def ideal(self) -> bool:
        """True when the measurement is the true state, without delay."""
        return all(
            getattr(self, name) == 0 for name in self.__dataclass_fields__ if name not in _FAULT
        ) and (self.spike_size == 0 or self.spike_ticks == 0)


#: MeasurementModel fields that are not non-negative reals.
_NOT_REAL = ("delay_ticks", "spike_tick", "spike_ticks", "spike_joint", "seed")
#: Fields that change nothing by themselves (the spike's timing and joint, the seed).
_FAULT = ("spike_size", "spike_tick", "spike_ticks", "spike_joint", "seed")


@dataclass
class Measured:
    """One measurement.

    Attributes:
        q: Configuration estimate, shape (nq,).
        v: Velocity estimate, shape (nv,) (base twist in the LOCAL frame).
        wrenches: Contact wrench estimates, shape (n_declared, 6), LOCAL_WORLD_ALIGNED
            [N, N·m].
        time: When the sample was taken [s].
    """

    q: np.ndarray
    v: np.ndarray
    wrenches: np.ndarray
    time: float = 0.0


class Sensors:
    """The state of a :class:`MeasurementModel` (generator, biases, delay line).

    Args:
        model: The measurement model.
        robot: The robot measured.
        n_contacts: Number of declared contacts (rows of the wrench array).
    """

    def __init__(self, model: MeasurementModel, robot: Robot, n_contacts: int) -> None:
        self.model = model
        self.robot = robot
        self.n_contacts = n_contacts
        pin_model = robot.model
        first = 2 if robot.floating_base else 1
        joints = [pin_model.joints[j] for j in range(first, pin_model.njoints)]
        self._joint_q = np.array([j.idx_q for j in joints if j.nq == 1], dtype=int)
        self._joint_v = np.array([j.idx_v for j in joints if j.nv == 1], dtype=int)
        self._spike_q = -1  # q index of the spiked joint (-1: no spike)
        if model.spike_size > 0 and model.spike_ticks > 0:
            names = [pin_model.names[j] for j in range(first, pin_model.njoints)]
            encoders = [n for n, j in zip(names, joints, strict=True) if j.nq == 1]
            name = model.spike_joint or (encoders[0] if encoders else "")
            if name not in encoders:
                raise JointNotFound(name, encoders)
            self._spike_q = pin_model.joints[pin_model.getJointId(name)].idx_q
        self.reset()

    def reset(self) -> None:
        """New generator from the seed, new biases, empty delay line."""
        m = self.model
        self.rng = np.random.default_rng([m.seed, 3])
        bias = np.zeros((self.n_contacts, 6))
        if m.force_bias > 0:
            bias[:, :3] = self.rng.uniform(-m.force_bias, m.force_bias, (self.n_contacts, 3))
        if m.torque_bias > 0:
            bias[:, 3:] = self.rng.uniform(-m.torque_bias, m.torque_bias, (self.n_contacts, 3))
        #: The F/T sensors' constant biases, shape (n_contacts, 6) [N, N·m].
        self.bias = bias
        self._line: deque[Measured] = deque()
        self._samples = 0  # samples taken since the reset (the spike's clock)

    def sample(self, q: np.ndarray, v: np.ndarray, wrenches: np.ndarray, t: float) -> Measured:
        """The imperfect measurement of the true (q, v, wrenches) at time t, not delayed."""
        m, rng = self.model, self.rng
        q_hat, v_hat = q.copy(), v.copy()
        iq, iv = self._joint_q, self._joint_v
        if m.encoder_noise > 0:
            q_hat[iq] += m.encoder_noise * rng.standard_normal(iq.size)
        if m.encoder_resolution > 0:
            q_hat[iq] = m.encoder_resolution * np.round(q_hat[iq] / m.encoder_resolution)
        if m.velocity_noise > 0:
            v_hat[iv] += m.velocity_noise * rng.standard_normal(iv.size)
        if self.robot.floating_base:
            if m.base_position_noise > 0:
                q_hat[:3] += m.base_position_noise * rng.standard_normal(3)
            if m.base_orientation_noise > 0:
                rotation = pin.Quaternion(q[3:7]).toRotationMatrix()
                turned = rotation @ pin.exp3(m.base_orientation_noise * rng.standard_normal(3))
                q_hat[3:7] = pin.Quaternion(turned).coeffs()
            if m.base_velocity_noise > 0:
                v_hat[:6] += m.base_velocity_noise * rng.standard_normal(6)
        start = m.spike_tick
        if self._spike_q >= 0 and start <= self._samples < start + m.spike_ticks:
            q_hat[self._spike_q] += m.spike_size
        self._samples += 1
        w_hat = wrenches + self.bias
        if m.force_noise > 0:
            w_hat[:, :3] += m.force_noise * rng.standard_normal((wrenches.shape[0], 3))
        if m.torque_noise > 0:
            w_hat[:, 3:] += m.torque_noise * rng.standard_normal((wrenches.shape[0], 3))
        return Measured(q_hat, v_hat, w_hat, t)

    def push(self, sample: Measured) -> Measured:
        """Enter this period's sample into the delay line; return the one the controller gets.

        The delay line holds ``delay_ticks + 1`` samples: the returned one was taken
        ``delay_ticks`` pushes ago (the first sample while the line fills).
        """
        line = self._line
        if not line:
            line.extend([sample] * self.model.delay_ticks)
        line.append(sample)
        while len(line) > self.model.delay_ticks + 1:
            line.popleft()
        return line[0]
