"""Joint torque actuation as real hardware does it: a lagging, mis-scaled torque loop and friction.

Applied by :meth:`wbc.Simulator.actuate` above the physics engine, once per control period
dt, so that it is the same whatever steps the dynamics. With the command u_k held over
[t_k, t_k + dt):

* **Gain error**: the torque loop tracks g_j u_j instead of u_j, with per-joint factors g_j
  drawn uniformly in [1 − s, 1 + s] (``gain_spread`` s, seeded), or given (``gains``).
* **First-order lag** of time constant T (``time_constant`` [s]): T τ̇ + τ = g u. Its exact
  solution over a period, from the torque τ_k at t_k::

      τ(t_k + s) = g u_k + (τ_k − g u_k) e^{−s/T},
      τ_{k+1}    = g u_k + (τ_k − g u_k) e^{−dt/T},

  and the engine receives the period's mean torque (held constant, as the engine holds its
  input): τ̄_k = g u_k + (τ_k − g u_k) (T/dt) (1 − e^{−dt/T}). The mean is exact in the sense
  that the impulse ∫ τ dt over each period is the analytic one.
* **Saturation** at the URDF torque limits (the simulator's clipping) of the motor torque τ̄.
* **Coulomb + viscous friction** τ_f = −c sgn(v⁺) − b v⁺ at the joint (``coulomb`` c [N·m],
  ``viscous`` b [N·m·s/rad]), see :func:`joint_friction`.

Friction is an input torque of the step (the compiled step cannot be changed), chosen so that
it never reverses a joint's motion within a step and holds a joint at rest when the other
torques are below c (stiction). For that it needs the velocity the joint would reach at the
end of the step without friction, p_j; joint j is treated as decoupled, with the mobility
w_j = (M⁻¹)_jj of the free-floating robot at the current q (the acceleration a unit torque on
joint j alone produces), and p_j extrapolated from the last step, which holds every torque
the friction cannot know (gravity, coupling, contacts)::

    p_j = v_j + (v_j − v_j^prev) + h w_j (τ̄_j − τ̄_j^prev − τ_f,j^prev)

(h = dt; on the first step p_j = v_j + h w_j τ̄_j): the last step's velocity change, minus
what the motor and friction did in it, is the unknown torque, assumed constant over a step.

Then, implicitly in the viscous term: if |p_j| ≤ h w_j c the joint sticks, τ_f = −p_j / (h w_j)
(|τ_f| ≤ c); otherwise it slips, v⁺ = (p_j − h w_j c sgn p_j) / (1 + h w_j b) and
τ_f = −c sgn p_j − b v⁺. This is exact for an isolated joint under constant torques (the
stick–slip test), and an approximation on the robot: with contacts the true mobility is
smaller than w_j, so the friction can stop a joint a little later than the real one would, but
never push it backwards.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import InvalidParameter, require_positive


@dataclass(frozen=True)
class ActuatorModel:
    """How the joints' torque loops and friction differ from an ideal torque source.

    All zero (the default) is the ideal actuator (:attr:`ideal`).

    Attributes:
        time_constant: T of the first-order torque lag [s] (0: none).
        gain_spread: s: per-joint gain factors uniform in [1 − s, 1 + s] [-] (0: exact), drawn
            from ``seed``.
        gains: Explicit per-joint gain factors, shape (na,) (overrides ``gain_spread``).
        coulomb: Coulomb friction level c [N·m], every actuated joint.
        viscous: Viscous friction b [N·m·s/rad], every actuated joint.
        seed: Seed of the random gain factors.
    """

    time_constant: float = 0.0
    gain_spread: float = 0.0
    gains: tuple[float, ...] | None = None
    coulomb: float = 0.0
    viscous: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        for name in ("time_constant", "coulomb", "viscous"):
            require_positive(name, getattr(self, name), allow_zero=True)
        spread = require_positive("gain_spread", self.gain_spread, allow_zero=True)
        if spread >= 1:
            raise InvalidParameter("gain_spread", spread, "must be in [0, 1)")
        if self.gains is not None:
            gains = tuple(float(g) for g in np.asarray(self.gains, float).reshape(-1))
            if not all(math.isfinite(g) and g > 0 for g in gains):
                raise InvalidParameter("gains", self.gains, "must be finite and > 0")
            object.__setattr__(self, "gains", gains)

    @property
    def ideal(self) -> bool:
        """True when the model changes nothing."""
        return (
            self.time_constant == 0
            and self.gain_spread == 0
            and self.gains is None
            and self.coulomb == 0
            and self.viscous == 0
        )

    @property
    def has_friction(self) -> bool:
        """True when there is Coulomb or viscous friction."""
        return self.coulomb > 0 or self.viscous > 0

    def gain_factors(self, na: int) -> np.ndarray:
        """The per-joint gain factors g, shape (na,) (reproducible from ``seed``)."""
        if self.gains is not None:
            if len(self.gains) != na:
                raise InvalidParameter("gains", self.gains, f"must have {na} entries")
            return np.array(self.gains)
        if self.gain_spread == 0:
            return np.ones(na)
        rng = np.random.default_rng([self.seed, 2])
        return rng.uniform(1.0 - self.gain_spread, 1.0 + self.gain_spread, na)


def lag_step(
    tau: np.ndarray, target: np.ndarray, dt: float, time_constant: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact first-order response over one period of a held target.

    Args:
        tau: Torque at the start of the period, shape (na,) [N·m].
        target: Held target g u, shape (na,) [N·m].
        dt: Period [s].
        time_constant: T [s]; 0 means no lag.

    Returns:
        (mean torque over the period, torque at its end), shapes (na,) [N·m].
    """
    if time_constant == 0:
        return target.copy(), target.copy()
    decay = math.exp(-dt / time_constant)
    gap = tau - target
    mean_factor = (time_constant / dt) * (1.0 - decay)
    return target + gap * mean_factor, target + gap * decay


def joint_friction(
    predicted: np.ndarray, mobility: np.ndarray, h: float, coulomb: float, viscous: float
) -> np.ndarray:
    """Coulomb + viscous friction torque that cannot reverse a joint's motion in one step.

    Args:
        predicted: p, the joint velocities at the end of the step without friction, shape
            (n,) [rad/s].
        mobility: w = (M⁻¹)_jj, shape (n,) [rad/(s²·N·m)].
        h: Step [s].
        coulomb: c [N·m].
        viscous: b [N·m·s/rad].

    Returns:
        τ_f, shape (n,) [N·m]: the velocity after the step, p + h w τ_f, is 0 (stick, when
        |p| ≤ h w c) or has the sign of p (slip).
    """
    hw = h * mobility
    stick = np.abs(predicted) <= hw * coulomb
    sign = np.sign(predicted)
    v_next = (predicted - hw * coulomb * sign) / (1.0 + hw * viscous)
    tau = -coulomb * sign - viscous * v_next
    return np.where(stick, -predicted / hw, tau)


class Actuator:
    """The state of an :class:`ActuatorModel` on a robot's na actuated joints.

    Args:
        model: The actuator model.
        na: Number of actuated joints.
        dt: Control period [s].
    """

    def __init__(self, model: ActuatorModel, na: int, dt: float) -> None:
        self.model = model
        self.na = na
        self.dt = dt
        self.gains = model.gain_factors(na)
        self.reset()

    def reset(self) -> None:
        """Torques back to zero, no friction history."""
        self.torque = np.zeros(self.na)
        self._v_prev: np.ndarray | None = None
        self._tau_prev = np.zeros(self.na)
        #: Friction torque of the last period, shape (na,) [N·m].
        self.friction = np.zeros(self.na)

    def motor_torque(self, command: ArrayLike) -> np.ndarray:
        """The mean motor torque over this period for a held ``command``, shape (na,) [N·m].

        Advances the lag state by one period.
        """
        target = self.gains * np.asarray(command, float)
        mean, self.torque = lag_step(self.torque, target, self.dt, self.model.time_constant)
        return mean

    def friction_torque(
        self, v_joint: np.ndarray, motor: np.ndarray, mobility: np.ndarray
    ) -> np.ndarray:
        """Friction torque for this period (see the module docstring), shape (na,) [N·m].

        Args:
            v_joint: Joint velocities now, shape (na,) [rad/s].
            motor: Motor torques applied this period, shape (na,) [N·m].
            mobility: (M⁻¹)_jj of the actuated joints at the current q, shape (na,).
        """
        m = self.model
        h = self.dt
        if self._v_prev is None:
            predicted = v_joint + h * mobility * motor
        else:
            predicted = 2.0 * v_joint - self._v_prev + h * mobility * (motor - self._tau_prev)
        tau_f = joint_friction(predicted, mobility, h, m.coulomb, m.viscous)
        self._v_prev = v_joint.copy()
        self._tau_prev = motor + tau_f
        self.friction = tau_f
        return tau_f
