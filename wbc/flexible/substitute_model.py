"""First-mode substitute model of a hub-driven flexible link, by formula and by identification.

The substitute model (Feliu's single-link single-mass model; Polzer & Nissing's
mass–spring–damper substitute of the first mode) is two inertias about the hub axis joined by a
torsional spring-damper::

    J_m θ̈_m = u − τ_c,      J_t θ̈_t = τ_c,      τ_c = K (θ_m − θ_t) + D (θ̇_m − θ̇_t)

θ_m is the hub (motor) angle, θ_t the *tip angle* θ_t = θ_m + w(L)/L (w the tip deflection,
≈ atan2 of the tip position seen from the hub axis), u the motor torque [N·m] and τ_c the
coupling torque the hub passes to the link [N·m]. With the hub clamped the tip oscillates at
ω₀ = √(K/J_t), damping ratio ζ = D / (2√(K J_t)).

By formula (:func:`substitute_model_from_beam`)
----------------------------------------------
For a uniform cantilever (E·I, ρA, length L) with a tip mass M_tip, clamped at the hub:

* **Spring.** A tip force F deflects the tip by w = F L³/(3EI); the tip angle moves by
  w/L = F L²/(3EI) while the root carries the torque F L, so K = F L/(w/L) = 3EI/L
  [N·m/rad].
* **Tip inertia.** Rayleigh's method with the static deflection shape gives the equivalent tip
  mass m_eq = M_tip + (33/140) ρA L; at radius L it is the inertia J_t = m_eq L² [kg·m²] seen by
  the tip angle (θ_t = w/L ⇒ ½ m_eq ẇ² = ½ m_eq L² θ̇_t²).
* **Hub inertia.** The rigid-body inertia about the hub axis must be kept exact:
  J_m + J_t = J_total = J_hub + ρA L³/3 + M_tip L², so J_m = J_total − J_t (the part of the
  link that does not take part in the first mode rides with the hub).
* **Damping.** D = 2ζ√(K J_t) for a given first-mode ratio ζ.
* **Strain gauge.** A gauge at distance s from the hub reads the bending moment there; under a
  tip load that is F (L − s) = (1 − s/L) K (θ_m − θ_t): gauge gain c_g = 1 − s/L.

Then ω₀ = √(3EI / (m_eq L³)) is the Rayleigh estimate of the first clamped–free frequency.

By identification (:func:`identify_substitute_model`)
----------------------------------------------------
As on hardware, with the simulator as the arm:

1. *Rigid inertia* J_total: the hub-axis entry of the joint-space inertia matrix at rest
   (Pinocchio CRBA) — on hardware, a slow acceleration test.
2. *Static stiffness* K: a virtual static load test — a tip force F perpendicular to the link
   deflects the elastic joints by q_e = K_e⁻¹ J_eᵀ F (stiffness matrix K_e, tip Jacobian J_e
   over the elastic joints, linear statics at rest); K = F L / Δθ_t.
3. *Clamped-hub ring-down*: the hub is held by a stiff PD, the link released from its static
   deflection shape (mostly the first mode); the camera tip angle relative to the hub and the
   strain-gauge torque are simulated and a damped sinusoid
   ``x(t) = c + e^{−σt} (a cos ω_d t + b sin ω_d t)`` is fitted to each by least squares
   (:func:`fit_damped_sinusoid`): ω₀ = √(ω_d² + σ²), ζ = σ/ω₀ (the logarithmic decrement of
   successive peaks is reported as a cross-check).
4. J_t = K/ω₀², J_m = J_total − J_t, D = 2ζ√(K J_t); the gauge gain c_g is the ratio of the
   gauge-torque oscillation to K times the tip-deflection oscillation (signed).

Flatness (:meth:`SubstituteModel.feedforward`)
----------------------------------------------
With the spring-damper between the inertias, the flat output is z with
θ_t = z + (D/K) ż: substituting, J_t s² (1 + s D/K) z = (K + D s)(θ_m − θ_t), hence
θ_m − θ_t = (J_t/K) z̈ and::

    θ_m* = z + (D/K) ż + z̈/ω₀²,     τ_c* = J_t θ̈_t* = J_t (z̈ + (D/K) z⃛),
    u*   = J_m θ̈_m* + τ_c* = J_m (z̈ + (D/K) z⃛ + z⁽⁴⁾/ω₀²) + τ_c*.

For D = 0 the flat output is the tip angle itself (θ_m* = θ_t* + θ̈_t*/ω₀²). For the lightly
damped arm D/K = 2ζ/ω₀ ≈ 4 ms: the tip then leads the reference z by that time constant; the
tip reference used for tracking errors is θ_t* = z + (D/K) ż.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ..exceptions import (
    ConvergenceError,
    InvalidParameter,
    require_finite,
    require_positive,
)
from ..model.elastic import Beam
from ..model.robot import Robot


@dataclass(frozen=True)
class FlatFeedforward:
    """Feedforward of the substitute model for one sample of the flat output.

    Attributes:
        hub_angle: θ_m* [rad].
        hub_rate: θ̇_m* [rad/s].
        hub_acceleration: θ̈_m* [rad/s²].
        tip_angle: θ_t* [rad].
        tip_rate: θ̇_t* [rad/s].
        tip_acceleration: θ̈_t* [rad/s²].
        coupling_torque: τ_c* = J_t θ̈_t* [N·m].
        torque: Motor torque u* [N·m].
    """

    hub_angle: float
    hub_rate: float
    hub_acceleration: float
    tip_angle: float
    tip_rate: float
    tip_acceleration: float
    coupling_torque: float
    torque: float


@dataclass(frozen=True)
class SubstituteModel:
    """Hub inertia — spring-damper — tip inertia (see the module docstring).

    Attributes:
        hub_inertia: J_m [kg·m²].
        tip_inertia: Equivalent tip inertia J_t = m_eq L² [kg·m²].
        stiffness: K [N·m/rad].
        damping: D [N·m·s/rad].
        length: L [m] (tip angle = tip deflection / L).
        gauge_gain: c_g [-]: the strain gauge reads c_g τ_c.
        source: "formula" or "identified".

    Raises:
        InvalidParameter: Non-positive inertias, stiffness or length, negative damping, or a
            zero/non-finite gauge gain.
    """

    hub_inertia: float
    tip_inertia: float
    stiffness: float
    damping: float = 0.0
    length: float = 1.0
    gauge_gain: float = 1.0
    source: str = "formula"

    def __post_init__(self) -> None:
        for name in ("hub_inertia", "tip_inertia", "stiffness", "length"):
            object.__setattr__(self, name, require_positive(name, getattr(self, name)))
        object.__setattr__(
            self, "damping", require_positive("damping", self.damping, allow_zero=True)
        )
        require_finite("gauge_gain", self.gauge_gain)
        if self.gauge_gain == 0:
            raise InvalidParameter("gauge_gain", self.gauge_gain, "must be non-zero")

    @property
    def omega0(self) -> float:
        """Clamped-hub natural frequency ω₀ = √(K/J_t) [rad/s]."""
        return math.sqrt(self.stiffness / self.tip_inertia)

    @property
    def frequency(self) -> float:
        """ω₀ / 2π [Hz]."""
        return self.omega0 / (2.0 * math.pi)

    @property
    def damping_ratio(self) -> float:
        """ζ = D / (2√(K J_t)) [-]."""
        return self.damping / (2.0 * math.sqrt(self.stiffness * self.tip_inertia))

    @property
    def total_inertia(self) -> float:
        """Rigid-body inertia about the hub axis J_m + J_t [kg·m²]."""
        return self.hub_inertia + self.tip_inertia

    @property
    def free_hub_omega(self) -> float:
        """Natural frequency with the hub free (zero torque) √(K (1/J_m + 1/J_t)) [rad/s]."""
        return math.sqrt(self.stiffness * (1.0 / self.hub_inertia + 1.0 / self.tip_inertia))

    def with_damping_ratio(self, zeta: float) -> SubstituteModel:
        """A copy whose damping gives first-mode ratio ζ (D = 2ζ√(K J_t))."""
        z = require_positive("zeta", zeta, allow_zero=True)
        return replace(self, damping=2.0 * z * math.sqrt(self.stiffness * self.tip_inertia))

    def feedforward(self, flat: ArrayLike) -> FlatFeedforward:
        """Flatness-based feedforward from the flat output and its derivatives.

        Args:
            flat: ``[z, ż, z̈, z⁽³⁾, z⁽⁴⁾]``, shape (5,) [rad, rad/s, …].

        Returns:
            θ_m*, θ_t* and derivatives, τ_c* and u* (see the module docstring).
        """
        z = np.asarray(flat, dtype=float).reshape(-1)
        if z.shape != (5,):
            raise InvalidParameter("flat", flat, "must be [z, ż, z̈, z⁽³⁾, z⁽⁴⁾], shape (5,)")
        tau = self.damping / self.stiffness
        w2 = self.omega0**2
        tip = z[:3] + tau * z[1:4]
        hub = tip + z[2:5] / w2
        coupling = self.tip_inertia * float(tip[2])
        torque = self.hub_inertia * float(hub[2]) + coupling
        return FlatFeedforward(
            float(hub[0]), float(hub[1]), float(hub[2]),
            float(tip[0]), float(tip[1]), float(tip[2]),
            coupling, torque,
        )  # fmt: skip

    def derivative(self, state: ArrayLike, torque: float) -> np.ndarray:
        """State derivative of the substitute model, for simulating it.

        Args:
            state: ``[θ_m, θ_t, θ̇_m, θ̇_t]``, shape (4,).
            torque: Motor torque u [N·m].

        Returns:
            ``[θ̇_m, θ̇_t, θ̈_m, θ̈_t]``, shape (4,).
        """
        th_m, th_t, w_m, w_t = np.asarray(state, dtype=float)
        tau_c = self.stiffness * (th_m - th_t) + self.damping * (w_m - w_t)
        return np.array([w_m, w_t, (torque - tau_c) / self.hub_inertia, tau_c / self.tip_inertia])

    def __repr__(self) -> str:
        return (
            f"SubstituteModel({self.source}: ω₀={self.omega0:.4f} rad/s, "
            f"ζ={self.damping_ratio:.4f}, "
            f"J_m={self.hub_inertia:.4f}, J_t={self.tip_inertia:.4f} kg·m², "
            f"K={self.stiffness:.4f} N·m/rad, c_g={self.gauge_gain:.4f})"
        )


def substitute_model_from_beam(
    beam: Beam,
    hub_inertia: float,
    *,
    gauge_position: float = 0.0,
    damping_ratio: float | None = None,
) -> SubstituteModel:
    """Substitute model by formula: K = 3EI/L, m_eq = M_tip + (33/140) ρA L (Rayleigh).

    Args:
        beam: The link (its first bending stiffness, ρA, L, tip mass; tip inertia added to J_t
            and J_total).
        hub_inertia: Inertia of the hub body about its axis [kg·m²] (without the link).
        gauge_position: Distance s of the strain gauge from the hub axis [m]: c_g = 1 − s/L.
        damping_ratio: ζ of the first mode; default ``beam.damping_ratio`` or 0.

    Raises:
        InvalidParameter: Negative hub inertia or a gauge outside [0, L).
    """
    j_hub = require_positive("hub_inertia", hub_inertia, allow_zero=True)
    length = beam.length
    s = require_positive("gauge_position", gauge_position, allow_zero=True)
    if s >= length:
        raise InvalidParameter("gauge_position", gauge_position, f"must be < L = {length} m")
    ei = beam.bending_stiffness[0]
    rho_a = beam.mass_per_length
    stiffness = 3.0 * ei / length
    m_eq = beam.tip_mass + 33.0 / 140.0 * rho_a * length
    j_t = m_eq * length**2 + beam.tip_inertia
    j_total = j_hub + rho_a * length**3 / 3.0 + beam.tip_mass * length**2 + beam.tip_inertia
    zeta = damping_ratio if damping_ratio is not None else (beam.damping_ratio or 0.0)
    zeta = require_positive("damping_ratio", zeta, allow_zero=True)
    return SubstituteModel(
        hub_inertia=j_total - j_t,
        tip_inertia=j_t,
        stiffness=stiffness,
        damping=2.0 * zeta * math.sqrt(stiffness * j_t),
        length=length,
        gauge_gain=1.0 - s / length,
        source="formula",
    )


# ------------------------------------------------------------------------------ fitting
@dataclass(frozen=True)
class DampedSinusoidFit:
    """Least-squares fit x(t) ≈ c + e^{−σ t} (a cos ω_d t + b sin ω_d t).

    Attributes:
        omega_d: Damped angular frequency ω_d [rad/s].
        sigma: Decay rate σ [1/s].
        offset: c (signal units).
        cos_amplitude: a (signal units).
        sin_amplitude: b (signal units).
        residual_rms: RMS of the fit residual (signal units).
        log_decrement_zeta: ζ from the logarithmic decrement of successive peaks [-]
            (NaN when fewer than two peaks).
        iterations: Gauss–Newton iterations.
    """

    omega_d: float
    sigma: float
    offset: float
    cos_amplitude: float
    sin_amplitude: float
    residual_rms: float
    log_decrement_zeta: float
    iterations: int

    @property
    def omega_n(self) -> float:
        """Undamped natural frequency √(ω_d² + σ²) [rad/s]."""
        return math.hypot(self.omega_d, self.sigma)

    @property
    def zeta(self) -> float:
        """Damping ratio σ/ω_n [-]."""
        return self.sigma / self.omega_n

    @property
    def amplitude(self) -> float:
        """Initial oscillation amplitude √(a² + b²) (signal units)."""
        return math.hypot(self.cos_amplitude, self.sin_amplitude)

    def __call__(self, t: ArrayLike) -> np.ndarray:
        """Evaluate the fitted signal at times t [s]."""
        ta = np.asarray(t, dtype=float)
        env = np.exp(-self.sigma * ta)
        return self.offset + env * (
            self.cos_amplitude * np.cos(self.omega_d * ta)
            + self.sin_amplitude * np.sin(self.omega_d * ta)
        )


def _basis(t: np.ndarray, sigma: float, omega: float) -> np.ndarray:
    env = np.exp(-sigma * t)
    return np.column_stack([np.ones_like(t), env * np.cos(omega * t), env * np.sin(omega * t)])


def _projected(t: np.ndarray, x: np.ndarray, sigma: float, omega: float) -> tuple:
    basis = _basis(t, sigma, omega)
    coef, *_ = np.linalg.lstsq(basis, x, rcond=None)
    return x - basis @ coef, coef


def _log_decrement(t: np.ndarray, x: np.ndarray) -> float:
    y = x - np.mean(x[len(x) // 2 :]) if len(x) > 4 else x
    inner = (y[1:-1] > y[:-2]) & (y[1:-1] >= y[2:]) & (y[1:-1] > 0)
    peaks = y[1:-1][inner]
    if len(peaks) < 2:
        return math.nan
    delta = float(np.mean(np.log(peaks[:-1] / peaks[1:])))
    return delta / math.sqrt(4.0 * math.pi**2 + delta**2)


def _initial_frequency(t: np.ndarray, x: np.ndarray) -> float:
    y = x - np.mean(x)
    crossings = np.flatnonzero(np.signbit(y[:-1]) != np.signbit(y[1:]))
    if len(crossings) >= 3:
        tc = t[crossings] - y[crossings] * (t[crossings + 1] - t[crossings]) / (
            y[crossings + 1] - y[crossings]
        )
        half_period = float(np.mean(np.diff(tc)))
        return math.pi / half_period
    spectrum = np.abs(np.fft.rfft(y, n=8 * len(y)))
    freqs = np.fft.rfftfreq(8 * len(y), d=float(t[1] - t[0]))
    return 2.0 * math.pi * float(freqs[1 + int(np.argmax(spectrum[1:]))])


def fit_damped_sinusoid(
    t: ArrayLike,
    x: ArrayLike,
    *,
    omega_guess: float | None = None,
    max_iterations: int = 100,
    tolerance: float = 1e-12,
) -> DampedSinusoidFit:
    """Fit x(t) ≈ c + e^{−σ t}(a cos ω_d t + b sin ω_d t) by separable least squares.

    For fixed (σ, ω_d) the model is linear in (c, a, b), which are eliminated by linear least
    squares (variable projection); the two nonlinear parameters are refined by damped
    Gauss–Newton (Levenberg–Marquardt) from a start given by zero crossings (ω_d) and the
    logarithmic decrement (σ). Times are taken relative to ``t[0]``: a and b refer to t − t[0].

    Args:
        t: Sample times, increasing, shape (N,) [s], N >= 8.
        x: Samples, shape (N,).
        omega_guess: Start value of ω_d [rad/s]; default from the zero crossings.
        max_iterations: Gauss–Newton iteration limit.
        tolerance: Relative step size at which to stop.

    Raises:
        InvalidParameter: Shapes differ, fewer than 8 samples, non-finite values, times not
            increasing.
        ConvergenceError: The iteration did not converge.
    """
    ta = np.asarray(t, dtype=float).reshape(-1)
    xa = np.asarray(x, dtype=float).reshape(-1)
    if ta.shape != xa.shape or len(ta) < 8:
        raise InvalidParameter("x", xa.shape, f"must match t {ta.shape} with >= 8 samples")
    require_finite("t", ta)
    require_finite("x", xa)
    if not np.all(np.diff(ta) > 0):
        raise InvalidParameter("t", "...", "must be strictly increasing")
    ta = ta - ta[0]
    zeta0 = _log_decrement(ta, xa)
    omega = float(omega_guess) if omega_guess is not None else _initial_frequency(ta, xa)
    sigma = (zeta0 * omega) if math.isfinite(zeta0) and zeta0 > 0 else 0.0
    p = np.array([sigma, omega])
    r, coef = _projected(ta, xa, *p)
    cost = float(r @ r)
    lam = 1e-3
    converged = False
    iterations = 0
    for _ in range(max_iterations):
        iterations += 1
        jac = np.empty((len(ta), 2))
        for j in range(2):
            step = 1e-7 * max(1.0, abs(p[j]))
            dp = p.copy()
            dp[j] += step
            jac[:, j] = (_projected(ta, xa, *dp)[0] - r) / step
        jtj, jtr = jac.T @ jac, jac.T @ r
        while True:
            delta = np.linalg.solve(jtj + lam * np.diag(np.diag(jtj) + 1e-30), -jtr)
            trial = p + delta
            r_new, coef_new = _projected(ta, xa, *trial)
            cost_new = float(r_new @ r_new)
            if cost_new <= cost or lam > 1e12:
                break
            lam *= 10.0
        if cost_new <= cost:
            p, r, coef, cost = trial, r_new, coef_new, cost_new
            lam = max(lam / 10.0, 1e-12)
        if float(np.linalg.norm(delta)) <= tolerance * float(np.linalg.norm(p)) or lam > 1e12:
            converged = True
            break
    if not converged:
        raise ConvergenceError(
            "damped-sinusoid fit", float(math.sqrt(cost / len(ta))), max_iterations
        )
    return DampedSinusoidFit(
        omega_d=abs(float(p[1])),
        sigma=float(p[0]),
        offset=float(coef[0]),
        cos_amplitude=float(coef[1]),
        sin_amplitude=float(coef[2]) * (1.0 if p[1] >= 0 else -1.0),
        residual_rms=float(math.sqrt(cost / len(ta))),
        log_decrement_zeta=zeta0,
        iterations=iterations,
    )


# ------------------------------------------------------------------------ identification
@dataclass(frozen=True)
class Identification:
    """Result of :func:`identify_substitute_model`.

    Attributes:
        model: The identified substitute model.
        tip_fit: Fit of the camera tip deflection angle θ_t − θ_m [rad].
        gauge_fit: Fit of the strain-gauge torque [N·m] (same ω_d, σ as a free fit).
        static_stiffness: K from the virtual static load test [N·m/rad].
        total_inertia: J_total from CRBA [kg·m²].
        time: Sample times of the ring-down, shape (N,) [s].
        tip_deflection: θ_t − θ_m samples, shape (N,) [rad].
        gauge_torque: Gauge samples, shape (N,) [N·m].
    """

    model: SubstituteModel
    tip_fit: DampedSinusoidFit
    gauge_fit: DampedSinusoidFit
    static_stiffness: float
    total_inertia: float
    time: np.ndarray = field(repr=False)
    tip_deflection: np.ndarray = field(repr=False)
    gauge_torque: np.ndarray = field(repr=False)


def static_tip_stiffness(
    robot: Robot, hub_joint: str = "hub", tip_frame: str = "arm_tip"
) -> tuple[float, np.ndarray, float]:
    """Virtual static load test: K = F L / Δθ_t for a tip force F ⊥ the link, hub clamped.

    Linear statics at rest: the elastic joints deflect by q_e = K_e⁻¹ J_eᵀ F, with J_e the
    tip's translation Jacobian (LOCAL_WORLD_ALIGNED) over the elastic joints; Δθ_t is the
    tip-position change perpendicular to the link divided by L.

    Args:
        robot: The arm at ``robot.q0`` (elastic joints at rest).
        hub_joint: The actuated hub joint (its axis must be world z).
        tip_frame: The tip frame.

    Returns:
        (K [N·m/rad], deflection shape q_e per unit tip-angle deflection, shape (n_e,) [rad],
        link length L from the hub axis to the tip [m]).

    Raises:
        JointNotFound: ``hub_joint`` is not actuated.
        FrameNotFound: ``tip_frame`` is not in the model.
    """
    from .sensors import ArmSensors

    ArmSensors(robot, hub_joint=hub_joint, tip_frame=tip_frame)  # validates the names
    model, data = robot.model, robot.model.createData()
    q = robot.q0.copy()
    q[robot.elastic_q] = robot.rest
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    fid = model.getFrameId(tip_frame)
    p_tip = data.oMf[fid].translation.copy()
    hub_id = model.getFrameId(model.names[robot.joint_id(hub_joint)])
    radial = p_tip - data.oMf[hub_id].translation
    radial[2] = 0.0
    length = float(np.linalg.norm(radial))
    normal = np.cross([0.0, 0.0, 1.0], radial / length)
    jac = pin.getFrameJacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED)[:3]
    force = 1.0  # [N], along ``normal``
    q_e = (jac[:, robot.elastic_v].T @ (force * normal)) / robot.stiffness
    deflection = float(normal @ (jac[:, robot.elastic_v] @ q_e)) / length
    return force * length / deflection, q_e / deflection, length


def identify_substitute_model(
    robot: Robot,
    *,
    hub_joint: str = "hub",
    tip_frame: str = "arm_tip",
    gauge_joint: str | None = None,
    duration: float = 6.0,
    settle: float = 0.5,
    deflection: float = 0.01,
    dt: float = 1e-3,
    hub_stiffness: float = 1e4,
) -> Identification:
    """Identify the substitute model from a simulated clamped-hub ring-down (module docstring).

    Args:
        robot: The arm (fixed base, hub about world z, elastic link).
        hub_joint: Actuated hub joint, held at its ``q0`` angle by a stiff PD.
        tip_frame: Frame tracked by the camera.
        gauge_joint: Elastic joint with the strain gauge (default the first one).
        duration: Simulated ring-down [s].
        settle: Initial part left out of the fit (higher modes die out) [s].
        deflection: Initial tip-angle deflection θ_t − θ_m [rad].
        dt: Simulator period [s].
        hub_stiffness: PD stiffness holding the hub [N·m/rad] (damping critical for the hub
            body alone).

    Raises:
        InvalidParameter: Non-positive duration, dt, deflection or stiffness, or settle not
            in [0, duration).
        ConvergenceError: A fit did not converge.
    """
    from ..simulation import Simulator
    from .sensors import ArmSensors

    duration = require_positive("duration", duration)
    dt = require_positive("dt", dt)
    deflection = require_positive("deflection", deflection)
    kp = require_positive("hub_stiffness", hub_stiffness)
    settle = require_positive("settle", settle, allow_zero=True)
    if settle >= duration:
        raise InvalidParameter("settle", settle, f"must be < duration = {duration} s")
    sensors = ArmSensors(robot, hub_joint=hub_joint, tip_frame=tip_frame, gauge_joint=gauge_joint)
    stiffness, shape, length = static_tip_stiffness(robot, hub_joint, tip_frame)
    data = robot.model.createData()
    q_rest = robot.q0.copy()
    q_rest[robot.elastic_q] = robot.rest
    mass = pin.crba(robot.model, data, q_rest)
    hub_v = sensors.hub_v
    j_total = float(mass[hub_v, hub_v])
    j_hub_body = float(robot.model.inertias[robot.joint_id(hub_joint)].inertia[2, 2])
    kd = 2.0 * math.sqrt(kp * max(j_hub_body, 1e-6))

    q0 = q_rest.copy()
    q0[robot.elastic_q] += deflection * shape
    sim = Simulator(robot, dt=dt, contact_model="none", q0=q0, gravity=np.zeros(3))
    paths = sensors.paths
    ids = [sim.sensor(paths[k]) for k in ("hub_angle", "hub_rate", "gauge_torque")]
    hub_target = float(q_rest[sensors.hub_q])
    n = max(8, round(duration / dt))
    time = np.arange(n) * dt
    tip = np.empty(n)
    gauge = np.empty(n)
    for k in range(n):
        values = sim.sense()
        angle, rate, torque = values[ids[0]], values[ids[1]], values[ids[2]]
        tip[k] = sensors.tip_angle(sim.q) - angle
        gauge[k] = torque
        sim.actuate(np.array([kp * (hub_target - angle) - kd * rate]))
    keep = time >= settle
    tip_fit = fit_damped_sinusoid(time[keep], tip[keep])
    gauge_fit = fit_damped_sinusoid(time[keep], gauge[keep], omega_guess=tip_fit.omega_d)
    omega0, zeta = tip_fit.omega_n, tip_fit.zeta
    j_t = stiffness / omega0**2
    # gauge ≈ c_g K (θ_m − θ_t): compare the oscillation phasors of the two fits
    tip_phasor = complex(tip_fit.cos_amplitude, tip_fit.sin_amplitude)
    gauge_phasor = complex(gauge_fit.cos_amplitude, gauge_fit.sin_amplitude)
    ratio = gauge_phasor / (-stiffness * tip_phasor)
    gauge_gain = math.copysign(abs(ratio), ratio.real)
    model = SubstituteModel(
        hub_inertia=j_total - j_t,
        tip_inertia=j_t,
        stiffness=stiffness,
        damping=2.0 * zeta * math.sqrt(stiffness * j_t),
        length=length,
        gauge_gain=gauge_gain,
        source="identified",
    )
    return Identification(
        model=model,
        tip_fit=tip_fit,
        gauge_fit=gauge_fit,
        static_stiffness=stiffness,
        total_inertia=j_total,
        time=time,
        tip_deflection=tip,
        gauge_torque=gauge,
    )
