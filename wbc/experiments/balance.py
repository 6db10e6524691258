"""One closed-loop balancing run, from a plain description to a row of metrics.

This is what ``wbc balance`` runs and what sweeps repeat: the model is built inside the call,
so a :class:`BalanceSpec` (plain, serializable data) is all a worker needs.

Optional disturbances (all off by default, so that the default run is unchanged): a push on a
frame, a controller model that differs from the simulated robot (link masses, scaled together
or per link, and bodies' centres of mass), Gaussian noise on the measured state, a scaling of
the gain preset, and the hardware's imperfections (torque-loop lag, gain errors, joint
friction, sensor noise, quantization, biases and delay: :mod:`wbc.experiments.hardware`).
How a run ends is in :mod:`wbc.experiments.outcomes`. When
the controller's model or measurements differ from the simulated robot, the CoM and joint
errors in the metrics are measured on the *true* (simulated) state with the true model, not on
what the controller believes; the CoM reference is then shifted by the controller's CoM error
at the desired posture (the part of the error that no controller could remove).
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..constraints.joint_limits import DEFAULT_ACCELERATION_LIMIT
from ..controllers.com_offset_observer import ComOffsetObserver
from ..controllers.disturbance_observer import DisturbanceObserver
from ..controllers.gains import BalanceGains, resolve_gains
from ..controllers.momentum_balance_controller import LAWS, momentum_balance
from ..controllers.safety import DEFAULT_MAX_SPIKE_TICKS, SafeController
from ..controllers.series_elastic import SeriesElasticController
from ..exceptions import (
    ChoiceError,
    InvalidParameter,
    SimulationDiverged,
    require_integer,
    require_number,
    require_positive,
    require_seed,
)
from ..model.loading import load_robot
from ..model.robot import CONTACT_SETS, Robot
from ..references.com_trajectories import FREQUENCY_RANGE, Constant, Sinusoid
from ..simulation.run import Tick, run
from ..simulation.simulator import Simulator
from .hardware import (
    HARDWARE_FIELDS,
    actuator_model_for,
    check_body_com_offsets,
    measurement_model_for,
    perturb_bodies,
)
from .outcomes import FALL_WATCH_S, JOINT_ERROR_STOP_RAD, FallDetector, LimitMonitor
from .safety import SafetyMetrics, check_safety_fields, safety_layer_for

#: Accepted control periods [s] of a balancing run.
DT_RANGE = (1e-7, 1.0)
#: Most control periods (duration / dt) of one run: its metrics are arrays of that length.
MAX_TICKS = 10**7
TRUE_COM_ERROR_FROM_S = 5.0
"""Start of the window of ``true_com_error_max_m`` [s] (after the transient)."""
SIMULATORS = ("rigid", "frictional", "mujoco")
ELASTIC_LAWS = ("rigid-equivalent", "passive")
COM_ERROR_BODIES = ("one", "every")
"""Where ``BalanceSpec.com_error`` is put: one body's CoM, or every body's."""


@dataclass(frozen=True)
class BalanceSpec:
    """A balancing experiment.

    Attributes:
        robot: Registry name (a registry key, never a path: see ``robot_file``).
        robot_file: A robot declaration file (``robots/*.toml`` format) to use instead of
            the registry robot ``robot``; None: the registry's.
        contacts: ``"two-feet"``, ``"left-foot"`` or ``"right-foot"``
            (:data:`wbc.model.robot.CONTACT_SETS`).
        law: ``"default"``, ``"classical"`` or ``"lemma2"``.
        gains: Gain preset name or TOML path; None for the robot's default.
        amplitude: CoM sinusoid amplitude [m] (0: hold the CoM).
        frequency: CoM sinusoid frequency [Hz].
        axis: Sinusoid axis, ``"x"``, ``"y"`` or ``"z"``.
        duration: Simulated time [s].
        sim: ``"rigid"`` (feet welded, torques not clipped: the paper's setting),
            ``"frictional"`` (unilateral Coulomb contacts, torques clipped to the URDF) or
            ``"mujoco"`` (MuJoCo's soft frictional contacts, torques clipped; extra
            ``wbc[mujoco]``).
        dt: Control and simulation period [s].
        seed: Seed of the initial perturbation (None: start exactly at the equilibrium).
        elastic_ankles: Stiffness of series-elastic joints after both ankle pitch joints
            [N·m/rad] (None: rigid ankles).
        elastic_law: How the controller treats them: ``"rigid-equivalent"`` (the rigid
            robot's controller on the link-side state, the springs steered by the motors:
            :class:`wbc.controllers.SeriesElasticController`) or ``"passive"`` (unactuated
            joints with a known spring torque, in the QP's consistency rows).
        push_force: Force of a push on ``push_frame`` [N], shape (3,), world axes
            (LOCAL_WORLD_ALIGNED, at the frame origin); all zeros: no push.
        push_frame: Frame pushed, e.g. ``"root_link"`` (pelvis) or ``"chest"`` on iCub.
        push_start: Start of the push [s].
        push_duration: Duration of the push [s] (impulse = force × duration [N·s]).
        mass_error: Relative error of the controller's link masses: the controller's model has
            every link mass and rotational inertia scaled by (1 + mass_error) [-] (> −1).
        com_error: Error of the controller's whole-body CoM [m], shape (3,), world axes, at
            the standing configuration: the CoM of ``com_error_link``'s body is moved (in the
            controller's model only) so that the whole-body CoM moves by this vector.
        com_error_link: Link whose CoM is moved for ``com_error`` (None: the heaviest body).
        com_error_bodies: ``"one"`` (the body of ``com_error_link``: on iCub the heaviest,
            the torso, moves 88 mm for a 20 mm whole-body error) or ``"every"`` (every body
            with mass moves its CoM by ``com_error``, as a bias of the whole CAD model would:
            the whole-body CoM moves by exactly ``com_error``, in any configuration whose
            body orientations are those of the standing one).
        noise_q: Std of Gaussian noise on the measured configuration, applied on the tangent
            space, q_meas = q ⊕ n with n ~ N(0, noise_q² I_nv) [rad] ([m] for the base
            translation, LOCAL frame).
        noise_v: Std of Gaussian noise on the measured velocity, v_meas = v + n [rad/s]
            ([m/s] for the base translation, LOCAL frame).
        momentum_gain_scale: s > 0 scaling the momentum gains, K_p → s K_p, K_i → s² K_i
            (the momentum loop's natural frequency times s, same damping ratio).
        posture_gain_scale: s > 0 scaling the postural gains, K_p^j → s K_p^j,
            K_d^j → √s K_d^j (same damping ratio).
        mass_spread: s in [0, 1): the controller's model has each link's mass and rotational
            inertia scaled by its own factor, uniform in [1 − s, 1 + s], drawn from
            ``error_seed`` (after ``mass_error``) [-].
        body_com_offsets: CoM offsets of any bodies in the controller's model, as
            ``((link, dx, dy, dz), ...)``, each in the link's own frame [m].
        torque_lag: Time constant of the joints' torque loops [s]
            (:mod:`wbc.simulation.actuation`).
        gain_spread: Per-joint torque gain factors uniform in [1 − s, 1 + s] [-].
        coulomb_friction: Coulomb friction of every actuated joint [N·m].
        viscous_friction: Viscous friction of every actuated joint [N·m·s/rad].
        encoder_noise: σ of the encoders [rad] (:mod:`wbc.simulation.measurement`).
        encoder_resolution: Quantum of the encoders [rad] (0: none).
        velocity_noise: σ of the joint velocity measurement [rad/s].
        base_position_noise: σ of the base position estimate, world axes [m].
        base_orientation_noise: σ of the base orientation estimate, LOCAL axes [rad].
        base_velocity_noise: σ of the base twist estimate, LOCAL frame [m/s, rad/s].
        ft_force_noise: σ of the feet F/T sensors' forces [N].
        ft_torque_noise: σ of their torques [N·m].
        ft_force_bias: Their constant force biases are uniform in [−β, β] per axis [N].
        ft_torque_bias: The same for torques [N·m].
        delay_ticks: Control periods between measuring and actuating.
        error_seed: Seed of the random model errors, gain factors, noise and biases.
        observer: Correct the controller by the feet's measured wrenches
            (:class:`wbc.controllers.ComOffsetObserver`; off by default: today's runs).
        disturbance_observer: Estimate the joint-torque errors from the generalized momentum
            and the feet's measured wrenches and cancel them
            (:class:`wbc.controllers.DisturbanceObserver`; off by default).
        reference_limits: Keep the postural reference off the URDF joint limits
            (``momentum_balance(reference_limits=True)``; off by default).
        posture_stiffness_floor: Every joint's postural stiffness at least this [N·m/rad]
            (``momentum_balance(posture_stiffness_floor=...)``; 0: the preset's).
        joint_limits: Keep the URDF joint position and velocity limits in discrete time
            (``momentum_balance(joint_limits=True)``, control period ``dt``; the Python tick).
        joint_acceleration_limit: Their a_max [rad/s²] (the braking acceleration).
        encoder_spike_size: An encoder fault: joint ``encoder_spike_joint``'s reading off by
            this for ``encoder_spike_ticks`` samples from sample ``encoder_spike_tick`` [rad]
            (0: none; :mod:`wbc.simulation.measurement`).
        encoder_spike_tick: Index of the first spiked sample (0: the first period).
        encoder_spike_ticks: Number of consecutive spiked samples.
        encoder_spike_joint: The spiked joint ("": the first 1-DoF joint in model order).
        safety: Put the controller behind a :class:`wbc.controllers.SafeController`
            (torque saturation at the URDF limits, encoder-spike rejection and stop;
            :mod:`wbc.experiments.safety`); also on when one of the next two is > 0.
        torque_rate_limit: The layer's torque-rate limit [N·m/s] (0: none).
        spike_threshold: The layer's encoder-spike threshold [rad] (0: its default,
            ``SPIKE_FACTOR`` × velocity limit × dt).
        max_spike_ticks: Consecutive spikes the layer tolerates before it stops.
    """

    robot: str = "icub"
    robot_file: str | None = None
    contacts: str = "two-feet"
    law: str = "default"
    gains: str | None = None
    amplitude: float = 0.03
    frequency: float = 0.3
    axis: str = "y"
    duration: float = 10.0
    sim: str = "frictional"
    dt: float = 1e-3
    seed: int | None = None
    elastic_ankles: float | None = None
    elastic_law: str = "rigid-equivalent"
    push_force: tuple[float, float, float] = (0.0, 0.0, 0.0)
    push_frame: str = "root_link"
    push_start: float = 0.1
    push_duration: float = 0.1
    mass_error: float = 0.0
    com_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    com_error_link: str | None = None
    com_error_bodies: str = "one"
    noise_q: float = 0.0
    noise_v: float = 0.0
    momentum_gain_scale: float = 1.0
    posture_gain_scale: float = 1.0
    mass_spread: float = 0.0
    body_com_offsets: tuple[tuple[str, float, float, float], ...] = ()
    torque_lag: float = 0.0
    gain_spread: float = 0.0
    coulomb_friction: float = 0.0
    viscous_friction: float = 0.0
    encoder_noise: float = 0.0
    encoder_resolution: float = 0.0
    velocity_noise: float = 0.0
    base_position_noise: float = 0.0
    base_orientation_noise: float = 0.0
    base_velocity_noise: float = 0.0
    ft_force_noise: float = 0.0
    ft_torque_noise: float = 0.0
    ft_force_bias: float = 0.0
    ft_torque_bias: float = 0.0
    delay_ticks: int = 0
    error_seed: int = 0
    observer: bool = False
    disturbance_observer: bool = False
    reference_limits: bool = False
    posture_stiffness_floor: float = 0.0
    joint_limits: bool = False
    joint_acceleration_limit: float = DEFAULT_ACCELERATION_LIMIT
    encoder_spike_size: float = 0.0
    encoder_spike_tick: int = 0
    encoder_spike_ticks: int = 1
    encoder_spike_joint: str = ""
    safety: bool = False
    torque_rate_limit: float = 0.0
    spike_threshold: float = 0.0
    max_spike_ticks: int = DEFAULT_MAX_SPIKE_TICKS

    def __post_init__(self) -> None:
        """Check every field (types, ranges); lists of numbers become tuples.

        Raises:
            InvalidParameter: A number that is not a finite number (a bool or a string is
                not one) or is out of range, a seed or tick count that is not an integer
                >= 0, a name that is not a string, a malformed ``body_com_offsets``, or more
                than :data:`MAX_TICKS` control periods.
            ChoiceError: An option that is not one of its choices.
        """
        for name in ("robot", "push_frame", "encoder_spike_joint"):
            if not isinstance(getattr(self, name), str):
                raise InvalidParameter(name, getattr(self, name), "must be a name (a string)")
        for name in ("gains", "com_error_link", "robot_file"):
            if getattr(self, name) is not None and not isinstance(getattr(self, name), str):
                raise InvalidParameter(name, getattr(self, name), "must be None or a string")
        for name, choices in (
            ("contacts", CONTACT_SETS),
            ("sim", SIMULATORS),
            ("law", LAWS),
            ("elastic_law", ELASTIC_LAWS),
            ("axis", ("x", "y", "z")),
            ("com_error_bodies", COM_ERROR_BODIES),
        ):
            value = getattr(self, name)
            if not isinstance(value, str) or value not in choices:
                raise ChoiceError(name, str(value), choices)
        object.__setattr__(self, "body_com_offsets", check_body_com_offsets(self.body_com_offsets))
        for name in ("delay_ticks", "error_seed", "encoder_spike_tick", "encoder_spike_ticks"):
            require_integer(name, getattr(self, name), low=0)
        check_safety_fields(self)
        for name in ("observer", "disturbance_observer", "reference_limits"):
            if not isinstance(getattr(self, name), bool):
                raise InvalidParameter(name, getattr(self, name), "must be true or false")
        if self.reference_limits and self.law != "default":
            raise InvalidParameter(
                "reference_limits", self.reference_limits, "only the default law has a reference"
            )
        if not isinstance(self.joint_limits, bool):
            raise InvalidParameter("joint_limits", self.joint_limits, "must be true or false")
        if not 0.0 <= require_number("mass_spread", self.mass_spread) < 1.0:
            raise InvalidParameter("mass_spread", self.mass_spread, "must be in [0, 1)")
        for name in ("push_force", "com_error"):
            value = getattr(self, name)
            if isinstance(value, str) or not isinstance(value, list | tuple | np.ndarray):
                raise InvalidParameter(name, value, "must be 3 numbers")
            vec = tuple(require_number(name, x) for x in value)
            if len(vec) != 3:
                raise InvalidParameter(name, value, "must be 3 finite numbers")
            object.__setattr__(self, name, vec)  # lists (TOML, JSON) become hashable tuples
        for name, low, strict in (
            ("amplitude", 0.0, False),
            ("duration", 0.0, True),
            ("push_start", 0.0, False),
            ("push_duration", 0.0, True),
            ("mass_error", -1.0, True),
            ("noise_q", 0.0, False),
            ("noise_v", 0.0, False),
            ("momentum_gain_scale", 0.0, True),
            ("posture_gain_scale", 0.0, True),
            ("posture_stiffness_floor", 0.0, False),
            ("joint_acceleration_limit", 0.0, True),
            *((name, 0.0, False) for name in HARDWARE_FIELDS),
        ):
            value = require_number(name, getattr(self, name))
            if not (value > low if strict else value >= low):
                raise InvalidParameter(
                    name, value, f"must be a finite number {'>' if strict else '>='} {low:g}"
                )
        low, high = FREQUENCY_RANGE
        if not low <= require_number("frequency", self.frequency) <= high:
            raise InvalidParameter(
                "frequency", self.frequency, f"must be in [{low:g}, {high:g}] Hz"
            )
        low, high = DT_RANGE
        if not low <= require_number("dt", self.dt) <= high:
            raise InvalidParameter("dt", self.dt, f"must be in [{low:g}, {high:g}] s")
        if self.frequency > 0.5 / self.dt:
            raise InvalidParameter(
                "frequency",
                self.frequency,
                f"must be at most the Nyquist frequency 1/(2 dt) = {0.5 / self.dt:g} Hz",
            )
        if self.duration / self.dt > MAX_TICKS:
            raise InvalidParameter(
                "duration", self.duration, f"at most {MAX_TICKS:g} control periods of dt"
            )
        require_seed("seed", self.seed)
        if self.elastic_ankles is not None:
            require_positive("elastic_ankles", self.elastic_ankles)


@dataclass
class BalanceResult:
    """Metrics of a run (the JSON of ``wbc balance``) and, optionally, its log.

    Attributes:
        com_rms_m: RMS of ‖x_com − x_com^d‖ after the first period [m].
        com_max_m: Max of the same [m].
        true_com_error_max_m: Max over t ≥ :data:`TRUE_COM_ERROR_FROM_S` of ‖c − x_com^d‖,
            c the CoM of the true model at the true state and x_com^d the commanded
            reference, world frame, *not* shifted by the controller's model error [m]
            (None when the run is shorter).
        true_com_error_xy_max_m: The same for the horizontal part of c − x_com^d [m]: what
            the feet's wrenches can tell (a model's CoM height error cannot be seen at
            rest, :class:`wbc.controllers.ComOffsetObserver`).
        joint_error_max_rad: Max ‖q_a − q_a^d‖ over the run [rad].
        momentum_error_max: Max ‖H̃‖ over the run.
        fell: The robot fell (:mod:`wbc.experiments.outcomes`: CoM or base dropped, a stance
            sole lost, a non-foot body on the ground); the run stops there.
        fell_at_s: Time of the fall [s], or None.
        fall_cause: ``"com_drop"``, ``"base_drop"``, ``"contact_lost"``,
            ``"body_on_ground"``, or ``""``.
        diverged: The simulation blew up (non-finite state or runaway velocity).
        diverged_at_s: Time of the blow-up [s], or None.
        joint_error_stop: The joint error passed 1 rad (the controller lost its posture); the
            run went on for ``outcomes.FALL_WATCH_S`` to see a fall, then stopped.
        joint_error_stop_at_s: When the joint error passed 1 rad [s], or None.
        qp_status_counts: Number of ticks per QP status.
        qp_iterations_max: Most QP solver iterations in one tick (hard plus soft solve).
        joint_position_margin_min_rad: Closest approach of an actuated joint to its URDF
            position limits over the run [rad] (negative: a limit was passed).
        joint_velocity_ratio_max: Largest |q̇_j| / q̇_max,j over the run [-] (URDF limits).
        foot_slip_max_m: Largest horizontal displacement of a stance sole [m].
        foot_lift_max_m: Largest height of a stance sole's origin above its start [m].
        contact_unconverged_steps: Periods whose frictional contact solve (ADMM) did not
            meet its tolerances (:attr:`wbc.Simulator.contact_converged`; 0 for ``rigid``).
        tick_median_us: Median controller tick [µs].
        tick_p999_us: 99.9th percentile of the controller tick [µs] (machine-dependent).
        tick_max_us: Worst controller tick [µs] (machine-dependent: includes descheduling).
        realtime_factor: Simulated time over wall-clock time of the closed loop.
        duration_s: Simulated time actually run [s].
        safety_saturated_ticks: Ticks at which the safety layer clipped a torque at its URDF
            limit (0 without a layer: :class:`wbc.experiments.safety.SafetyMetrics`).
        safety_rate_limited_ticks: Ticks at which it limited a torque's rate.
        safety_spikes: Encoder spikes it rejected.
        safety_stop_reason: Why it stopped the controller, or ``""``.
        safety_stopped_at_s: When [s], or None.
        spec: The experiment.
    """

    com_rms_m: float
    com_max_m: float
    true_com_error_max_m: float | None
    true_com_error_xy_max_m: float | None
    joint_error_max_rad: float
    momentum_error_max: float
    fell: bool
    fell_at_s: float | None
    fall_cause: str
    diverged: bool
    diverged_at_s: float | None
    joint_error_stop: bool
    joint_error_stop_at_s: float | None
    qp_status_counts: dict[str, int]
    qp_iterations_max: int
    joint_position_margin_min_rad: float
    joint_velocity_ratio_max: float
    foot_slip_max_m: float
    foot_lift_max_m: float
    contact_unconverged_steps: int
    tick_median_us: float
    tick_p999_us: float
    tick_max_us: float
    realtime_factor: float
    duration_s: float
    safety_saturated_ticks: int
    safety_rate_limited_ticks: int
    safety_spikes: int
    safety_stop_reason: str
    safety_stopped_at_s: float | None
    spec: dict[str, Any]
    series: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    @property
    def bounded(self) -> bool:
        """Neither fell, diverged nor stopped on the joint error."""
        return not (self.fell or self.diverged or self.joint_error_stop)

    def to_json(self) -> dict[str, Any]:
        """The metrics as JSON-ready values (no time series), with ``bounded``."""
        out = asdict(self)
        out.pop("series")
        out["bounded"] = self.bounded
        return out


def load_spec_robot(spec: BalanceSpec, **options: Any) -> Robot:
    """The spec's rigid robot: the registry's ``robot``, or the declaration ``robot_file``.

    Args:
        spec: The experiment.
        **options: For :func:`wbc.load_robot` (``geometry``, ``elastic``, ...).
    """
    if spec.robot_file is not None:
        return load_robot(path=spec.robot_file, **options)
    return load_robot(spec.robot, **options)


def build_robot_for(spec: BalanceSpec, geometry: bool = False) -> Robot:
    """Load the spec's robot, with series-elastic ankles when asked."""
    if spec.elastic_ankles is None:
        return load_spec_robot(spec, geometry=geometry)
    from ..model.elastic import SeriesElastic

    joints = [j for j in load_spec_robot(spec, geometry=False).actuated_joints if "ankle" in j]
    pitch = [j for j in joints if "pitch" in j] or joints[:2]
    k = float(spec.elastic_ankles)
    additions = [SeriesElastic(j, stiffness=k, damping=0.02 * math.sqrt(k)) for j in pitch]
    return load_spec_robot(spec, elastic=additions, geometry=geometry)


def _heaviest_body(model: pin.Model) -> int:
    return int(np.argmax([inertia.mass for inertia in model.inertias]))


def _move_every_com(model: pin.Model, q0: np.ndarray, delta: np.ndarray) -> None:
    """Move every massive body's CoM by ``delta`` [m] (world axes at q0), in place.

    Each lever gets R_j(q0)ᵀ δ, so the whole-body CoM at q0 moves by Σ m_j δ / M = δ; the
    rotational inertias about the bodies' CoMs are unchanged.
    """
    data = model.createData()
    pin.forwardKinematics(model, data, q0)
    for j in range(1, model.njoints):
        inertia = pin.Inertia(model.inertias[j])
        if inertia.mass > 0:
            inertia.lever = inertia.lever + data.oMi[j].rotation.T @ delta
            model.inertias[j] = inertia


def controller_robot_for(spec: BalanceSpec, robot: Robot) -> Robot:
    """The robot as the controller models it: ``robot`` itself, or a copy with model errors.

    The copy has every body's mass and rotational inertia scaled by (1 + ``mass_error``), then
    the CoM of one body moved by c_j ← c_j + R_j(q0)ᵀ δ M / m_j (δ = ``com_error`` in world
    axes, M and m_j the controller's total and body masses, R_j the body's orientation at the
    standing configuration ``robot.q0``), so that the controller's whole-body CoM at q0 is the
    true one (scaled masses do not move it) plus δ. Between the two, the random per-link mass
    factors (``mass_spread``) and the per-body CoM offsets (``body_com_offsets``) are applied
    (:func:`wbc.experiments.hardware.perturb_bodies`).

    Raises:
        FrameNotFound: ``com_error_link`` is not a frame of the model.
    """
    if (
        spec.mass_error == 0.0
        and not any(spec.com_error)
        and spec.mass_spread == 0.0
        and not spec.body_com_offsets
    ):
        return robot
    model = pin.Model(robot.model)
    scale = 1.0 + spec.mass_error
    for j in range(model.njoints):
        # Attribute setters, not pin.Inertia(m, c, I): some URDF bodies have a zero rotational
        # inertia, which the constructor rejects.
        inertia = pin.Inertia(model.inertias[j])
        inertia.mass = inertia.mass * scale
        inertia.inertia = inertia.inertia * scale
        model.inertias[j] = inertia
    perturb_bodies(robot, model, spec.mass_spread, spec.body_com_offsets, spec.error_seed)
    if any(spec.com_error) and spec.com_error_bodies == "every":
        _move_every_com(model, robot.q0, np.asarray(spec.com_error))
    elif any(spec.com_error):
        if spec.com_error_link is None:
            body = _heaviest_body(model)
        else:
            body = int(model.frames[robot.frame_id(spec.com_error_link)].parentJoint)
        data = model.createData()
        pin.forwardKinematics(model, data, robot.q0)
        total = float(sum(inertia.mass for inertia in model.inertias))
        inertia = pin.Inertia(model.inertias[body])
        if inertia.mass <= 0:
            raise InvalidParameter("com_error_link", spec.com_error_link, "its body has no mass")
        shift = data.oMi[body].rotation.T @ np.asarray(spec.com_error) * (total / inertia.mass)
        inertia.lever = inertia.lever + shift  # rotational inertia about the CoM unchanged
        model.inertias[body] = inertia
    fields = {name: getattr(robot, name) for name in robot.__dataclass_fields__}
    fields["model"] = model
    return Robot(**fields)


def gains_for(spec: BalanceSpec, robot: Robot, contacts: tuple[str, ...]) -> Any:
    """The spec's gains: the preset name (or None), or the preset scaled as the spec asks."""
    if spec.momentum_gain_scale == 1.0 and spec.posture_gain_scale == 1.0:
        return spec.gains
    base: BalanceGains = resolve_gains(robot, spec.gains, contacts)
    s_m, s_p = spec.momentum_gain_scale, spec.posture_gain_scale
    mom = base.momentum
    momentum = type(mom)(
        kp_linear=mom.kp_linear * s_m,
        ki_linear=mom.ki_linear * s_m**2,
        kp_angular=mom.kp_angular * s_m,
        ki_angular=mom.ki_angular * s_m**2,
    )
    return BalanceGains(
        momentum=momentum,
        posture_kp=base.posture_kp * s_p,
        posture_kd=base.posture_kd * math.sqrt(s_p),
        name=f"{base.name}×({s_m:g},{s_p:g})",
    )


def _norm(x: np.ndarray) -> float:
    """Euclidean norm of a vector, without np.linalg.norm's per-call overhead (≈ 8 µs).

    The run's metrics take four norms a tick.
    """
    return math.sqrt(float(x @ x))


def run_balance(
    spec: BalanceSpec,
    *,
    robot: Robot | None = None,
    keep_series: bool = False,
    viewer: Any = None,
    progress: bool | None = None,
) -> BalanceResult:
    """Run one balancing experiment and measure it.

    Args:
        spec: The experiment.
        robot: A robot already loaded for this spec (to save loading time).
        keep_series: Keep the time series (for plots and replays) in ``result.series``.
        viewer: Optional viewer with ``display(q, t, com_ref=..., contact_forces=...)``.
        progress: Progress bar (None: on a terminal for runs of 3 s or more).
    """
    robot = robot if robot is not None else build_robot_for(spec)
    contacts = robot.contact_set(spec.contacts)
    steered = spec.elastic_ankles is not None and spec.elastic_law == "rigid-equivalent"
    # the rigid-equivalent law controls the rigid robot (the link side, exactly: massless rotors)
    modelled = load_spec_robot(spec, geometry=False) if steered else robot
    believed = controller_robot_for(spec, modelled)
    noisy = spec.noise_q > 0 or spec.noise_v > 0
    sensed = not measurement_model_for(spec).ideal
    layer = safety_layer_for(spec)
    # behind a safety layer the controller's status may be a stale one (after a stop)
    measured_true = believed is modelled and not noisy and not sensed and layer is None
    rng = np.random.default_rng([0 if spec.seed is None else spec.seed, 1])
    reference = (
        Sinusoid(amplitude=spec.amplitude, frequency=spec.frequency, axis=spec.axis)
        if spec.amplitude > 0
        else Constant()
    )
    welded = spec.sim == "rigid"
    controller: Any = momentum_balance(
        believed,
        contacts,
        law=spec.law,
        gains=gains_for(spec, believed, contacts),
        com_reference=reference,
        welded=welded,
        posture_stiffness_floor=spec.posture_stiffness_floor,
        reference_limits=spec.reference_limits,
        joint_limits=spec.joint_limits,
        joint_acceleration_limit=spec.joint_acceleration_limit,
        control_period=spec.dt,
    )
    if steered:
        controller = SeriesElasticController(robot, controller)
    sim = Simulator(
        robot,
        dt=spec.dt,
        contact_model="frictional" if spec.sim == "mujoco" else spec.sim,
        engine="mujoco" if spec.sim == "mujoco" else "wbc",
        q0=controller.q_desired,
        contacts=contacts,
        clip_torques=not welded,
        actuator=actuator_model_for(spec),
        measurement=measurement_model_for(spec),
    )
    if spec.seed is not None:
        sim.reset(seed=spec.seed)
    if spec.observer or spec.disturbance_observer:  # the feet's F/T sensors (measurement model)
        rows = [sim.contact_names.index(c) for c in contacts]

        def measured_wrenches() -> np.ndarray:
            return sim.measure().wrenches[rows]

        inner = controller.controller if steered else controller
        if spec.observer:
            # with the disturbance observer the feet already carry the model error's wrench
            # (its correction goes through them): the CoM observer then only shifts the
            # reference
            inner = ComOffsetObserver(
                inner, measured_wrenches, feedforward=not spec.disturbance_observer
            )
        if spec.disturbance_observer:  # outside the CoM observer: it sees the torques sent
            inner = DisturbanceObserver(inner, measured_wrenches)
        controller = SeriesElasticController(robot, inner) if steered else inner
    if any(spec.push_force):
        sim.add_push(
            spec.push_frame, spec.push_force, start=spec.push_start, duration=spec.push_duration
        )
    actuated_q = robot.actuated_q
    # CoM offset of the controller's model at the desired posture: the true reference is the
    # controller's reference minus this offset (zero without model errors).
    q_model = controller.controller.q_desired if steered else controller.q_desired
    com_offset = pin.centerOfMass(
        believed.model, believed.model.createData(), q_model
    ) - pin.centerOfMass(modelled.model, modelled.model.createData(), q_model)
    n = max(1, round(spec.duration / spec.dt))
    period_ticks = round(1.0 / (spec.frequency * spec.dt)) if spec.amplitude > 0 else 0
    com_err = np.zeros(n)
    true_com_err = np.zeros(n)
    true_com_err_xy = np.zeros(n)
    joint_err = np.zeros(n)
    mom_err = np.zeros(n)
    ticks = np.zeros(n)
    com_z = np.zeros(n)
    iterations = np.zeros(n, dtype=int)
    statuses: Counter[str] = Counter()
    falls = FallDetector(robot, contacts, sim.q)
    limits = LimitMonitor(robot)
    fell_at: float | None = None
    fall_cause = ""
    joint_stop_at: float | None = None
    model, data = robot.model, robot.model.createData()
    feet_ids = [robot.contact(c).frame_id for c in contacts]
    pin.framesForwardKinematics(model, data, sim.q)
    feet0 = [data.oMf[f].translation.copy() for f in feet_ids]
    extremes = {"slip": 0.0, "lift": 0.0}
    series: dict[str, list[Any]] = {
        k: []
        for k in (
            "time",
            "q",
            "com",
            "com_ref",
            "tau",
            "joint_error_norm",
            "momentum_error_norm",
            "wrenches",
        )
    }
    diverged_at = None
    ran = 0  # periods measured
    unconverged = 0

    def measure(t: float, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        # the simulator's sensor model first (if any), then the spec's Gaussian noise on the
        # tangent space (q ⊕ n) and on the velocity
        if sensed:
            measured = sim.measure()
            q, v = measured.q, measured.v
        q_meas = pin.integrate(model, q, spec.noise_q * rng.standard_normal(model.nv))
        return q_meas, v + spec.noise_v * rng.standard_normal(model.nv)

    def metrics(tick: Tick) -> bool:
        nonlocal ran, unconverged, fell_at, fall_cause, joint_stop_at
        k, q, status = tick.k, tick.q, tick.status
        q_measured = tick.q_measured
        if layer is not None:  # the controller's own status, and the state it was given
            q_measured, status = status.q, status.controller
        statuses[status.qp_status] += 1
        if measured_true:
            com_err[k] = _norm(status.com_error)
            true_com_err[k] = com_err[k]
            true_com_err_xy[k] = math.hypot(status.com_error[0], status.com_error[1])
            joint_err[k] = _norm(status.joint_error)
            com_z[k] = status.com[2]
        else:  # the errors of the true state, with the true model
            com = pin.centerOfMass(model, data, q)
            com_ref = status.com - status.com_error - com_offset
            com_err[k] = _norm(com - com_ref)
            true_error = com - (status.com - status.com_error)
            true_com_err[k] = _norm(true_error)
            true_com_err_xy[k] = math.hypot(true_error[0], true_error[1])
            q_err = status.joint_error + (q[actuated_q] - q_measured[actuated_q])
            joint_err[k] = _norm(q_err)
            com_z[k] = com[2]
        mom_err[k] = _norm(status.momentum_error)
        ticks[k] = status.tick_time
        iterations[k] = status.iterations
        limits.update(q, tick.v)
        unconverged += not sim.contact_converged
        if k % 10 == 0:
            pin.framesForwardKinematics(model, data, sim.q)
            for f, p0 in zip(feet_ids, feet0, strict=True):
                d = data.oMf[f].translation - p0
                extremes["slip"] = max(extremes["slip"], float(np.hypot(d[0], d[1])))
                extremes["lift"] = max(extremes["lift"], float(d[2]))
        if keep_series:
            series["time"].append(tick.t)
            series["q"].append(q.copy())
            series["com"].append(status.com.copy())
            series["com_ref"].append(status.com - status.com_error)
            series["tau"].append(tick.tau.copy())
            series["joint_error_norm"].append(joint_err[k])
            series["wrenches"].append(sim.contact_wrenches_array.copy())
            series["momentum_error_norm"].append(mom_err[k])
        if viewer is not None:
            viewer.display(
                q,
                tick.t,
                com_ref=status.com - status.com_error,
                contact_forces=sim.contact_wrenches,
            )
        ran = k + 1
        if k % 10 == 0 or falls.com_dropped(com_z[k]):
            fall_cause = falls.check(q)
            if fall_cause:
                fell_at = tick.t
                return True
        if joint_stop_at is None and joint_err[k] > JOINT_ERROR_STOP_RAD:
            joint_stop_at = tick.t
        return joint_stop_at is not None and tick.t >= joint_stop_at + FALL_WATCH_S

    safe = SafeController(controller, robot, spec.dt, layer) if layer is not None else None
    start = time.perf_counter()
    try:
        run(
            sim,
            safe if safe is not None else controller,
            spec.duration,
            log=False,
            callbacks=[metrics],
            progress=progress,
            measure=measure if noisy else None,  # else sim.measure() when sensed
            label="balance",
        )
    except SimulationDiverged as err:
        diverged_at = err.time
    wall = time.perf_counter() - start
    ran = max(ran, 1)
    settled = com_err[period_ticks:ran] if ran > period_ticks else com_err[:ran]
    late = round(TRUE_COM_ERROR_FROM_S / spec.dt)
    return BalanceResult(
        com_rms_m=float(np.sqrt(np.mean(settled**2))),
        true_com_error_max_m=float(true_com_err[late:ran].max()) if ran > late else None,
        true_com_error_xy_max_m=float(true_com_err_xy[late:ran].max()) if ran > late else None,
        com_max_m=float(settled.max()),
        joint_error_max_rad=float(joint_err[:ran].max()),
        momentum_error_max=float(mom_err[:ran].max()),
        fell=fell_at is not None,
        fell_at_s=fell_at,
        fall_cause=fall_cause,
        diverged=diverged_at is not None,
        diverged_at_s=diverged_at,
        joint_error_stop=joint_stop_at is not None,
        joint_error_stop_at_s=joint_stop_at,
        qp_status_counts=dict(statuses),
        qp_iterations_max=int(iterations[:ran].max()),
        joint_position_margin_min_rad=limits.position_margin_min,
        joint_velocity_ratio_max=limits.velocity_ratio_max,
        foot_slip_max_m=extremes["slip"],
        foot_lift_max_m=extremes["lift"],
        contact_unconverged_steps=unconverged,
        tick_median_us=float(np.median(ticks[:ran]) * 1e6),
        tick_p999_us=float(np.percentile(ticks[:ran], 99.9) * 1e6),
        tick_max_us=float(ticks[:ran].max() * 1e6),
        realtime_factor=float(ran * spec.dt / wall) if wall > 0 else math.inf,
        duration_s=float(ran * spec.dt),
        **asdict(SafetyMetrics.of(safe.status if safe is not None else None)),
        spec=asdict(spec),
        series={key: np.array(val) for key, val in series.items()} if keep_series else {},
    )
