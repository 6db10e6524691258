"""Tip-tracking controllers for a hub-driven flexible arm, and the measures that compare them.

All three read only what a real arm measures, through :class:`~wbc.flexible.sensors.ArmSensors`
(hub encoder, root strain gauge, tip camera), evaluated from the (q, v) that
:func:`wbc.simulation.run` passes to ``compute(t, q, v)`` with the simulator's own sensor
formulas. Each drives the hub with a second-order position loop (PD, gains
:class:`HubGains`) around a hub reference θ_m,ref and a torque feedforward u_ff::

    u = u_ff + k_p (θ_m,ref − θ_m) + k_d (θ̇_m,ref − θ̇_m)

(a) :class:`RigidHubController` — the link is treated as rigid: θ_m,ref = y (the tip
    reference), u_ff = J_total ÿ. The link's first mode is excited and rings on after the move.
(b) :class:`FlatnessController` — flatness-based feedforward from the substitute model
    (:meth:`~wbc.flexible.substitute_model.SubstituteModel.feedforward`, flat output z = y):
    θ_m,ref = θ_m* = y + (D/K) ẏ + ÿ/ω₀², u_ff = u* = J_m θ̈_m* + J_t θ̈_t*. Needs a C⁴
    reference.
(c) :class:`DampedFlatnessController` — (b) plus Bernzen's virtual spring-damper: the measured
    coupling torque τ_c = τ_g / c_g is compared with its feedforward τ_c* = J_t θ̈_t*, and the
    hub reference yields to the deviation as if the hub were held to θ_m* by a virtual spring
    k_v in parallel with a virtual damper d_v::

        d_v Δ̇ + k_v Δ = −(τ_c − τ_c*),      θ_m,ref = θ_m* + Δ,   θ̇_m,ref = θ̇_m* + Δ̇.

    On the substitute model with an ideal hub, the link then sees its spring K in series with
    (k_v ∥ d_v): a standard linear solid, whose loss factor peaks at
    1 / (2√(κ(1 + κ))) for κ = k_v/K when d_v = √(k_v (K + k_v)) / ω*, ω* = ω₀ (κ/(1+κ))^¼.
    κ is the compromise parameter: small κ → strong damping but the hub gives way more (larger
    hub position error while the link is loaded); large κ → stiff, accurate hub, little damping.
    Δ decays to zero once the link is at rest, so the final position is unaffected.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..exceptions import ConvergenceError, InvalidGain, InvalidParameter, require_positive
from ..model.robot import Robot
from .sensors import ArmReading, ArmSensors
from .substitute_model import SubstituteModel, fit_damped_sinusoid
from .trajectories import Reference, require_smooth


@dataclass(frozen=True)
class HubGains:
    """PD gains of the hub position loop.

    Attributes:
        stiffness: k_p [N·m/rad], > 0.
        damping: k_d [N·m·s/rad], >= 0.

    Raises:
        InvalidGain: A negative or non-finite gain, or k_p = 0.
    """

    stiffness: float
    damping: float

    def __post_init__(self) -> None:
        for name, allow_zero in (("stiffness", False), ("damping", True)):
            value = getattr(self, name)
            try:
                require_positive(name, value, allow_zero=allow_zero)
            except InvalidParameter as err:
                raise InvalidGain(f"hub {name}", value, err.reason) from err
            object.__setattr__(self, name, float(value))

    @classmethod
    def from_bandwidth(cls, inertia: float, omega: float, zeta: float = 1.0) -> HubGains:
        """Gains placing the hub loop's poles at ω, ζ for a rigid inertia J.

        k_p = J ω², k_d = 2 ζ J ω.

        Args:
            inertia: J [kg·m²].
            omega: ω [rad/s].
            zeta: ζ [-].

        Raises:
            InvalidGain: A non-positive inertia or ω, or a negative ζ.
        """
        try:
            j = require_positive("inertia", inertia)
            w = require_positive("omega", omega)
            z = require_positive("zeta", zeta, allow_zero=True)
        except InvalidParameter as err:
            raise InvalidGain(err.name, err.value, err.reason) from err
        return cls(j * w**2, 2.0 * z * j * w)


@dataclass
class ControllerStatus:
    """What a controller computed at the last tick.

    Attributes:
        hub_reference: θ_m,ref [rad].
        tip_reference: θ_t* [rad].
        feedforward: u_ff [N·m].
        torque: u [N·m].
        correction: Δ of the virtual spring-damper [rad] (0 without damping).
        reading: The sensor sample used.
    """

    hub_reference: float = 0.0
    tip_reference: float = 0.0
    feedforward: float = 0.0
    torque: float = 0.0
    correction: float = 0.0
    reading: ArmReading | None = field(default=None, repr=False)


class _HubLoop:
    """Common part: sensors, gains, the PD law, the status record."""

    def __init__(self, sensors: ArmSensors, reference: Reference, gains: HubGains) -> None:
        if not isinstance(sensors, ArmSensors):
            raise InvalidParameter("sensors", sensors, "must be a wbc.flexible.ArmSensors")
        if not isinstance(gains, HubGains):
            raise InvalidGain("gains", gains, "must be a HubGains")
        if not callable(getattr(reference, "evaluate", None)):
            raise InvalidParameter("reference", reference, "needs evaluate(t)")
        self.sensors = sensors
        self.reference = reference
        self.gains = gains
        self.status = ControllerStatus()

    def _pd(self, reading: ArmReading, angle: float, rate: float, feedforward: float) -> float:
        g = self.gains
        return (
            feedforward
            + g.stiffness * (angle - reading.hub_angle)
            + g.damping * (rate - reading.hub_rate)
        )

    def tip_reference(self, t: float) -> float:
        """The tip angle θ_t*(t) this controller aims at [rad]."""
        return float(self.reference.evaluate(t)[0])

    def reset(self) -> None:
        """Forget internal state (before a new run)."""
        self.status = ControllerStatus()


class RigidHubController(_HubLoop):
    """(a) Hub PD on the tip reference with rigid-link torque feedforward J_total ÿ.

    Args:
        sensors: The arm's sensors.
        reference: Tip reference y(t) (any order >= 2).
        gains: Hub PD gains.
        inertia: Rigid-body inertia about the hub axis J_total [kg·m²].

    Raises:
        InvalidParameter: Bad sensors/reference, or non-positive inertia.
        InvalidGain: Bad gains.
    """

    def __init__(
        self, sensors: ArmSensors, reference: Reference, gains: HubGains, inertia: float
    ) -> None:
        super().__init__(sensors, reference, gains)
        self.inertia = require_positive("inertia", inertia)

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Hub torque u [N·m], shape (1,), for the state (q, v) at time t [s]."""
        reading = self.sensors.read(q, v)
        y = self.reference.evaluate(t)
        ff = self.inertia * float(y[2])
        u = self._pd(reading, float(y[0]), float(y[1]), ff)
        self.status = ControllerStatus(float(y[0]), float(y[0]), ff, u, 0.0, reading)
        return np.array([u])

    def __repr__(self) -> str:
        return f"RigidHubController(J={self.inertia:.4f} kg·m², {self.gains})"


class FlatnessController(_HubLoop):
    """(b) Flatness-based feedforward from the substitute model plus the hub PD.

    Args:
        sensors: The arm's sensors.
        reference: Flat-output reference z(t), C⁴ (``order >= 4``).
        gains: Hub PD gains.
        model: The substitute model.

    Raises:
        InvalidParameter: A reference of order < 4, or a model that is not a SubstituteModel.
        InvalidGain: Bad gains.
    """

    def __init__(
        self,
        sensors: ArmSensors,
        reference: Reference,
        gains: HubGains,
        model: SubstituteModel,
    ) -> None:
        require_smooth(reference, 4)
        super().__init__(sensors, reference, gains)
        if not isinstance(model, SubstituteModel):
            raise InvalidParameter("model", model, "must be a SubstituteModel")
        self.model = model

    def tip_reference(self, t: float) -> float:
        """θ_t* = z + (D/K) ż [rad]."""
        return self.model.feedforward(self.reference.evaluate(t)).tip_angle

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Hub torque u [N·m], shape (1,), for the state (q, v) at time t [s]."""
        reading = self.sensors.read(q, v)
        ff = self.model.feedforward(self.reference.evaluate(t))
        u = self._pd(reading, ff.hub_angle, ff.hub_rate, ff.torque)
        self.status = ControllerStatus(ff.hub_angle, ff.tip_angle, ff.torque, u, 0.0, reading)
        return np.array([u])

    def __repr__(self) -> str:
        return f"FlatnessController({self.model!r}, {self.gains})"


def virtual_damper(model: SubstituteModel, stiffness_ratio: float) -> tuple[float, float]:
    """Virtual spring k_v = κ K and the damper d_v of maximal loss at the first mode.

    Spring K in series with (k_v ∥ d_v) has loss factor ω d_v K / (k_v (K + k_v) + (ω d_v)²)
    (times a positive factor), largest at ω d_v = √(k_v (K + k_v)); ω* = √(ω_lo ω_hi) is the
    geometric mean of the frequencies with d_v → 0 (ω_lo = ω₀ √(κ/(1+κ))) and d_v → ∞ (ω₀).

    Args:
        model: The substitute model (K, ω₀).
        stiffness_ratio: κ = k_v / K > 0.

    Returns:
        (k_v [N·m/rad], d_v [N·m·s/rad]).

    Raises:
        InvalidGain: κ not positive.
    """
    try:
        kappa = require_positive("stiffness_ratio", stiffness_ratio)
    except InvalidParameter as err:
        raise InvalidGain(err.name, err.value, err.reason) from err
    k = model.stiffness
    k_v = kappa * k
    omega = model.omega0 * (kappa / (1.0 + kappa)) ** 0.25
    return k_v, math.sqrt(k_v * (k + k_v)) / omega


class DampedFlatnessController(FlatnessController):
    """(c) Flatness feedforward plus a virtual spring-damper driven by the coupling torque.

    See the module docstring. The first-order filter d_v Δ̇ + k_v Δ = −(τ_c − τ_c*) is
    discretized exactly for a torque held over each tick (zero-order hold); the tick length is
    taken from successive ``t`` values (a call with a smaller ``t`` restarts the filter).

    Args:
        sensors: The arm's sensors.
        reference: Flat-output reference z(t), C⁴.
        gains: Hub PD gains.
        model: The substitute model (its ``gauge_gain`` scales the gauge to τ_c).
        stiffness_ratio: κ = k_v / K, the accuracy/damping compromise (smaller: more damping,
            larger hub excursions).
        virtual_damping: d_v [N·m·s/rad]; default the optimum of :func:`virtual_damper`.

    Raises:
        InvalidGain: κ not positive or d_v not positive.
        InvalidParameter: As :class:`FlatnessController`.
    """

    def __init__(
        self,
        sensors: ArmSensors,
        reference: Reference,
        gains: HubGains,
        model: SubstituteModel,
        stiffness_ratio: float = 0.5,
        virtual_damping: float | None = None,
    ) -> None:
        super().__init__(sensors, reference, gains, model)
        k_v, d_opt = virtual_damper(model, stiffness_ratio)
        if virtual_damping is None:
            d_v = d_opt
        else:
            try:
                d_v = require_positive("virtual_damping", virtual_damping)
            except InvalidParameter as err:
                raise InvalidGain(err.name, err.value, err.reason) from err
        self.stiffness_ratio = float(stiffness_ratio)
        self.virtual_stiffness = k_v
        self.virtual_damping = d_v
        self.reset()

    def reset(self) -> None:
        """Zero the virtual spring-damper state."""
        super().reset()
        self._delta = 0.0
        self._t_prev: float | None = None
        self._force_prev = 0.0

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Hub torque u [N·m], shape (1,), for the state (q, v) at time t [s]."""
        t = float(t)
        if self._t_prev is not None and t < self._t_prev:
            self.reset()
        if self._t_prev is not None:
            h = t - self._t_prev
            decay = math.exp(-h * self.virtual_stiffness / self.virtual_damping)
            self._delta = decay * self._delta + (1.0 - decay) * self._force_prev / (
                self.virtual_stiffness
            )
        reading = self.sensors.read(q, v)
        ff = self.model.feedforward(self.reference.evaluate(t))
        deviation = reading.gauge_torque / self.model.gauge_gain - ff.coupling_torque
        force = -deviation
        rate = (force - self.virtual_stiffness * self._delta) / self.virtual_damping
        self._t_prev, self._force_prev = t, force
        u = self._pd(reading, ff.hub_angle + self._delta, ff.hub_rate + rate, ff.torque)
        self.status = ControllerStatus(
            ff.hub_angle + self._delta, ff.tip_angle, ff.torque, u, self._delta, reading
        )
        return np.array([u])

    def __repr__(self) -> str:
        return (
            f"DampedFlatnessController(κ={self.stiffness_ratio:g}, "
            f"k_v={self.virtual_stiffness:.4f} N·m/rad, d_v={self.virtual_damping:.4f} N·m·s/rad, "
            f"{self.model!r}, {self.gains})"
        )


# ---------------------------------------------------------------------- runs and measures
@dataclass(frozen=True)
class ArmRun:
    """A closed-loop run of the arm, with the tip measured by a noise-free camera.

    Attributes:
        time: t_k [s], shape (N,).
        hub_angle: θ_m [rad], shape (N,).
        tip_angle: θ_t (camera, atan2) [rad], shape (N,).
        tip_reference: θ_t* [rad], shape (N,).
        torque: Applied hub torque [N·m], shape (N,).
        move_end: End of the move [s] (residual vibration is measured after it).
        goal: Final tip angle of the reference [rad].
    """

    time: np.ndarray
    hub_angle: np.ndarray
    tip_angle: np.ndarray
    tip_reference: np.ndarray
    torque: np.ndarray
    move_end: float
    goal: float

    @property
    def tracking_error(self) -> np.ndarray:
        """θ_t − θ_t* [rad], shape (N,)."""
        return self.tip_angle - self.tip_reference

    def tracking_rms(self, until: float | None = None) -> float:
        """RMS tip tracking error over [0, until] (default the move end) [rad]."""
        end = self.move_end if until is None else until
        e = self.tracking_error[self.time <= end]
        return float(np.sqrt(np.mean(e**2))) if len(e) else 0.0

    def residual_vibration(self) -> float:
        """Max |θ_t − goal| after the move end [rad] (0 when nothing is recorded after it)."""
        after = self.time >= self.move_end
        if not np.any(after):
            return 0.0
        return float(np.max(np.abs(self.tip_angle[after] - self.goal)))

    def settling_time(
        self, tolerance: float = 1e-3, *, hold: float = 1.0, extrapolate: bool = False
    ) -> float:
        """Time after the move end until |θ_t − goal| stays below ``tolerance`` [s].

        Args:
            tolerance: Band half-width [rad].
            hold: The run must stay in the band for at least this long before its end for the
                tip to count as settled (a slowly decaying vibration hovering at the band edge
                re-enters it) [s].
            extrapolate: When the run ends before the tip has settled, estimate the time from
                a damped sinusoid fitted to the post-move error (:func:`fit_damped_sinusoid`):
                the envelope |c| + A e^{−σ t} reaches the band at t = ln(A/(tol − |c|))/σ.

        Returns:
            The settling time, ``inf`` when it has not settled by the end of the run (and
            cannot be extrapolated: too few samples, no decay, or an offset outside the band).
        """
        tol = require_positive("tolerance", tolerance)
        hold = require_positive("hold", hold, allow_zero=True)
        after = self.time >= self.move_end
        t, e = self.time[after], self.tip_angle[after] - self.goal
        if not len(t):
            return math.inf
        outside = np.flatnonzero(np.abs(e) > tol)
        if not len(outside):
            return 0.0
        last = int(outside[-1])
        if last < len(t) - 1 and t[-1] - t[last + 1] >= hold:
            return float(t[last + 1] - self.move_end)
        if not extrapolate:
            return math.inf
        try:
            fit = fit_damped_sinusoid(t, e)
        except (InvalidParameter, ConvergenceError):
            return math.inf
        margin = tol - abs(fit.offset)
        if fit.sigma <= 0 or margin <= 0 or fit.amplitude <= margin:
            return math.inf
        return float(t[0] - self.move_end) + math.log(fit.amplitude / margin) / fit.sigma


def simulate_arm(
    robot: Robot,
    controller: RigidHubController | FlatnessController,
    duration: float,
    *,
    move_end: float,
    dt: float = 1e-3,
    q0: ArrayLike | None = None,
    callback: Callable[[Any], object] | None = None,
) -> ArmRun:
    """Run ``controller`` on the arm in :class:`wbc.simulation.Simulator` (gravity off).

    The hub starts at the controller's hub reference at t = 0 (rest), the link undeformed.

    Args:
        robot: The arm.
        controller: One of the three controllers.
        duration: Simulated time [s].
        move_end: End of the move [s].
        dt: Control period [s].
        q0: Initial configuration (nq,); default the hub at θ_m,ref(0), link at rest.
        callback: Optional ``callback(tick)`` called after every period with its
            :class:`wbc.simulation.Tick` (e.g. a viewer); True stops the run.

    Raises:
        InvalidParameter: Non-positive duration or dt.
    """
    from ..simulation import Simulator, run

    duration = require_positive("duration", duration)
    controller.reset()
    sensors = controller.sensors
    if q0 is None:
        q_init = robot.q0.copy()
        q_init[robot.elastic_q] = robot.rest
        start = controller.tip_reference(0.0)
        if isinstance(controller, FlatnessController):
            start = controller.model.feedforward(controller.reference.evaluate(0.0)).hub_angle
        q_init[sensors.hub_q] = start
    else:
        q_init = np.asarray(q0, dtype=float)
    sim = Simulator(robot, dt=dt, contact_model="none", q0=q_init, gravity=np.zeros(3))
    callbacks = [] if callback is None else [callback]
    log = run(sim, controller, duration, callbacks=callbacks, progress=False)
    tip = np.array([sensors.tip_angle(q) for q in log.q])
    ref = np.array([controller.tip_reference(float(t)) for t in log.time])
    goal = controller.tip_reference(float(move_end))
    return ArmRun(
        time=log.time,
        hub_angle=log.q[:, sensors.hub_q],
        tip_angle=tip,
        tip_reference=ref,
        torque=log.tau_applied[:, 0],
        move_end=float(move_end),
        goal=goal,
    )
