"""``wbc yoga``: run the YOGA++ sequence in closed loop and measure it.

One run: the robot's two-feet standing configuration, the ``default`` law on both feet, the
simulator with unilateral frictional contacts (the embedded one or MuJoCo), and
:class:`wbc.behaviors.YogaBehavior` as a :func:`wbc.run` callback. What is measured (the
keys of :meth:`YogaResult.to_json`):

==================================  ===========================================================
key                                 meaning
==================================  ===========================================================
``completed``                       the state machine reached ``done``
``fell``                            CoM or base dropped, a body on the ground, or a stance sole
                                    lifted by more than 2 cm (:mod:`wbc.experiments.outcomes`)
``phases``                          ``[{name, start_s, end_s}]`` of the states visited
``qp_status_counts``                ticks per QP status (``OK``, ``SOFT``, ``FAILED``)
``max_stance_slip_mm``              largest horizontal motion of a stance sole since it became
                                    a stance sole (start, or the end of its loading ramp) [mm]
``max_torque_jump_nm``              max over ticks of max_j |τ_j(t) − τ_j(t − dt)| [N·m]
``max_torque_jump_at_switch_nm``    the same over the ticks within 50 ms of a contact change
                                    (the start or the end of a removal or addition ramp)
``touchdown_peak_force_n``          largest measured f_z of the landing foot from the start of
                                    its descent to the end of its loading ramp [N]
``swing_foot_tracking_rms_mm``      RMS of ‖p_W − p*_W‖ while the swing-foot task is on [mm]
``com_error_rms_mm``                RMS of the horizontal ‖x_com − x_com^d‖ (sensors) [mm]
``joint_error_max_rad``             max over ticks of max_j |q_j − q^d_j| (the controller's
                                    joint error against its postural reference) [rad]
``joint_position_margin_min_rad``   closest approach of an actuated joint to its URDF position
                                    limits over the run [rad] (negative: past a limit, which
                                    the simulators do not stop)
``reference_limits``                whether the postural reference was kept off the limits
                                    (``momentum_balance(reference_limits=...)``)
``joint_limits``                    whether the QP had the joint-limit rows
                                    (``momentum_balance(joint_limits=...)``)
``duration_s``                      simulated time [s]
==================================  ===========================================================
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from ..behaviors.yoga import SIDES, YogaBehavior
from ..controllers.momentum_balance_controller import momentum_balance
from ..exceptions import ChoiceError, InvalidParameter, SimulationDiverged, require_positive
from ..model.loading import load_robot
from ..model.registry import YogaSpec, robot_spec
from ..model.robot import Robot
from ..simulation.run import Tick, run
from ..simulation.simulator import Simulator
from .outcomes import SOLE_LIFT_M, FallDetector, LimitMonitor

YOGA_SIMULATORS = ("frictional", "mujoco", "rigid")
#: A tick is "at a switch" within this time of a contact change [s].
SWITCH_WINDOW_S = 0.05
#: Slack added to the nominal length of the sequence for the default duration cap [s].
DURATION_SLACK_S = 20.0


@dataclass
class YogaResult:
    """The measures of one ``wbc yoga`` run (see the module docstring for each key)."""

    robot: str
    sim: str
    side: str
    contact_transition_s: float
    completed: bool
    fell: bool
    fell_at_s: float | None
    fall_cause: str
    diverged_at_s: float | None
    phases: list[dict[str, Any]]
    qp_status_counts: dict[str, int]
    max_stance_slip_mm: float
    max_torque_jump_nm: float
    max_torque_jump_at_switch_nm: float
    touchdown_peak_force_n: float
    swing_foot_tracking_rms_mm: float
    com_error_rms_mm: float
    joint_error_max_rad: float
    joint_position_margin_min_rad: float
    reference_limits: bool
    joint_limits: bool
    duration_s: float
    wall_time_s: float
    series: dict[str, Any] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The JSON summary (no time series)."""
        return {k: v for k, v in self.__dict__.items() if k != "series"}


def nominal_duration(spec: YogaSpec, side: str, postures: int | None = None) -> float:
    """Length of the sequence when every condition holds on time [s] (touchdown excluded)."""
    chosen = spec.postures[:postures]
    one_side = (
        2 * spec.com_duration
        + 2 * spec.contact_transition
        + 3 * spec.lift_duration
        + spec.settle
        + sum(p.duration + p.hold for p in chosen)
    )
    return spec.settle + one_side * (2 if side == "both" else 1)


def run_yoga(
    robot: str | Robot = "icub",
    sim: str = "frictional",
    side: str = "both",
    *,
    duration: float | None = None,
    seed: int | None = None,
    postures: int | None = None,
    spec: YogaSpec | None = None,
    contact_transition: float | None = None,
    reference_limits: bool = False,
    joint_limits: bool = False,
    dt: float = 1e-3,
    keep_series: bool = False,
    viewer: Any = None,
    progress: bool | None = None,
) -> YogaResult:
    """Run YOGA++ and measure it.

    Args:
        robot: Registry name or a loaded robot.
        sim: ``"frictional"`` (embedded simulator) or ``"mujoco"``; ``"rigid"`` is refused
            (it welds both soles: no foot can lift).
        side: ``"left"`` (stand on the first contact), ``"right"`` or ``"both"``.
        duration: Cap on the simulated time [s] (None: the nominal length + 20 s).
        seed: Perturb the initial joint state (``Simulator.reset(seed=...)``).
        postures: Run only the first ``postures`` yoga postures.
        spec: Yoga table (default: the robot's ``[yoga]``).
        contact_transition: Override the table's contact ramp [s]; 0 is the abrupt switch
            (a contact leaves or joins the QP at once), for comparison.
        reference_limits: Keep the postural reference q^d off the URDF joint limits
            (``momentum_balance(reference_limits=...)``); False: the unweighted reference,
            which puts iCub's hip roll past its limit with the CoM over a sole.
        joint_limits: The QP's joint position and velocity limit rows
            (``momentum_balance(joint_limits=...)``): with ``reference_limits`` every joint
            of iCub stays inside its range through the sequence (README, YOGA++).
        dt: Control period [s].
        keep_series: Keep the time series in ``result.series`` (for plots and replays).
        viewer: Optional viewer with ``display(q, t, com_ref=..., contact_forces=...)``.
        progress: Progress bar (None: on a terminal for long runs).

    Raises:
        ChoiceError: Unknown simulator or side.
        InvalidParameter: ``sim="rigid"``; a non-positive duration.
        ConfigError: The robot declares no ``[yoga]``.
    """
    if sim not in YOGA_SIMULATORS:
        raise ChoiceError("sim", str(sim), YOGA_SIMULATORS)
    if sim == "rigid":
        raise InvalidParameter(
            "sim",
            sim,
            "the rigid simulator welds both soles to the ground, so no foot can lift or "
            "land: use 'frictional' or 'mujoco'",
        )
    if side not in SIDES:
        raise ChoiceError("side", str(side), SIDES)
    if duration is not None:
        duration = require_positive("duration", duration)
    if isinstance(robot, str):
        robot = load_robot(robot, geometry=viewer is not None)
    declared = robot_spec(robot.name)
    spec = declared.yoga if spec is None else spec
    if spec is not None and contact_transition is not None:
        ramp = require_positive("contact_transition", contact_transition, allow_zero=True)
        spec = replace(spec, contact_transition=ramp)
    contacts = robot.contact_set("two-feet")
    controller = momentum_balance(
        robot,
        contacts,
        law="default",
        reference_limits=reference_limits,
        joint_limits=joint_limits,
    )
    simulator = Simulator(
        robot,
        dt=dt,
        contact_model="frictional",
        engine="mujoco" if sim == "mujoco" else "wbc",
        q0=controller.q_desired,
        contacts=contacts,
    )
    if seed is not None:
        simulator.reset(seed=seed)
    behavior = YogaBehavior(
        robot,
        controller,
        simulator,
        side=side,
        spec=spec,
        mirror_prefixes=declared.mirror_prefixes,
        postures=postures,
    )
    if duration is None:
        duration = nominal_duration(behavior.spec, side, postures) + DURATION_SLACK_S
    duration = require_positive("duration", duration)
    meter = _YogaMeter(robot, contacts, simulator, behavior, keep_series, viewer)
    diverged_at = None
    try:
        log = run(
            simulator,
            controller,
            duration,
            log=False,
            callbacks=[behavior, meter],
            progress=progress,
            label="yoga",
        )
        wall = log.wall_time
    except SimulationDiverged as err:
        diverged_at = err.time
        wall = math.nan
    end = simulator.time
    behavior.machine.stop(end)
    result = meter.result(robot.name, sim, side, end, diverged_at, wall)
    result.contact_transition_s = behavior.spec.contact_transition
    result.reference_limits = reference_limits
    result.joint_limits = joint_limits
    return result


class _YogaMeter:
    """The :func:`wbc.run` callback that measures a yoga run (after the behaviour's)."""

    def __init__(
        self,
        robot: Robot,
        contacts: tuple[str, ...],
        sim: Simulator,
        behavior: YogaBehavior,
        keep_series: bool,
        viewer: Any,
    ) -> None:
        self.robot, self.sim, self.behavior = robot, sim, behavior
        self.falls = FallDetector(robot, (), sim.q)
        self.limits = LimitMonitor(robot)
        self.joint_error = 0.0
        self.statuses: Counter[str] = Counter()
        self.prev_tau: np.ndarray | None = None
        self.jumps: list[tuple[float, float]] = []
        self.com_errors: list[float] = []
        self.contacts = contacts
        self.anchor: dict[str, np.ndarray | None] = {c: self._sole(c) for c in contacts}
        self.swinging: set[str] = set()
        self.slip = 0.0
        self.peak = 0.0
        self.fell_at: float | None = None
        self.cause = ""
        self.keep_series, self.viewer = keep_series, viewer
        self.series: dict[str, list[Any]] = {
            k: [] for k in ("time", "q", "com", "com_ref", "tau", "wrenches")
        }

    def _sole(self, contact: str) -> np.ndarray:
        frame = self.robot.contact(contact).frame
        name = self.robot.name
        return np.array([self.sim.read(f"{name}.{frame}.position.{a}") for a in "xyz"])

    def __call__(self, tick: Tick) -> bool:
        status, t = tick.status, tick.t
        self.statuses[status.qp_status] += 1
        tau = np.asarray(tick.tau, dtype=float)
        if self.prev_tau is not None:
            self.jumps.append((t, float(np.max(np.abs(tau - self.prev_tau)))))
        self.prev_tau = tau.copy()
        self.limits.update(tick.q, tick.v)
        self.joint_error = max(self.joint_error, float(np.abs(status.joint_error).max()))
        signals = self.behavior.signals
        if signals:
            self.com_errors.append(signals["com_error"])
        self._track_stance(t, signals)
        if self.keep_series:
            s = self.series
            s["time"].append(t)
            s["q"].append(tick.q.copy())
            s["com"].append(np.array([signals.get(f"com.{a}", np.nan) for a in "xyz"]))
            s["com_ref"].append(self.behavior._com_reference.sample(t)[0])
            s["tau"].append(tau.copy())
            s["wrenches"].append(self.sim.contact_wrenches_array.copy())
        if self.viewer is not None:
            self.viewer.display(
                tick.q,
                t,
                com_ref=self.behavior._com_reference.sample(t)[0],
                contact_forces=self.sim.contact_wrenches,
            )
        if tick.k % 10 == 0 and self.fell_at is None:
            self.cause = self.cause or self.falls.check(tick.q)
            if self.cause:
                self.fell_at = t
                return True
        return False

    def _track_stance(self, t: float, signals: dict[str, float]) -> None:
        """Slip of the stance soles; the landing foot's peak force; a stance sole lifting.

        A sole is a swing sole from the entry of ``unload_<it>`` to the end of
        ``load_<it>``; it is a stance sole again (re-anchored where it stands) from there.
        """
        if not signals:
            return
        state = self.behavior.machine.state
        for c in self.contacts:
            if state == f"unload_{c}":
                self.swinging.add(c)
            elif state.startswith("com_to_middle"):
                self.swinging.discard(c)
            if state in (f"touchdown_{c}", f"load_{c}"):
                self.peak = max(self.peak, signals[f"fz.{c}"])
            if c in self.swinging:
                self.anchor[c] = None
                continue
            p = np.array([signals[f"p{a}.{c}"] for a in "xyz"])
            start = self.anchor[c]
            if start is None:
                self.anchor[c] = p
                continue
            self.slip = max(self.slip, float(np.hypot(*(p - start)[:2])))
            if p[2] - start[2] > SOLE_LIFT_M and not self.cause:
                self.cause = "contact_lost"

    def result(
        self,
        robot: str,
        sim: str,
        side: str,
        end: float,
        diverged_at: float | None,
        wall: float,
    ) -> YogaResult:
        switches = []
        for t0, _, _, ramp in self.behavior.events:
            switches += [t0, t0 + ramp]
        at_switch = [
            j for t, j in self.jumps if any(abs(t - s) <= SWITCH_WINDOW_S for s in switches)
        ]
        swing = [e for _, e in self.behavior.swing_error]
        fell = self.fell_at is not None or bool(self.cause)
        return YogaResult(
            robot=robot,
            sim=sim,
            side=side,
            contact_transition_s=math.nan,
            completed=self.behavior.machine.finished and not fell and diverged_at is None,
            fell=fell,
            fell_at_s=self.fell_at,
            fall_cause=self.cause,
            diverged_at_s=diverged_at,
            phases=self.behavior.machine.phase_log(),
            qp_status_counts=dict(self.statuses),
            max_stance_slip_mm=self.slip * 1e3,
            max_torque_jump_nm=max((j for _, j in self.jumps), default=0.0),
            max_torque_jump_at_switch_nm=max(at_switch, default=0.0),
            touchdown_peak_force_n=self.peak,
            swing_foot_tracking_rms_mm=_rms(swing) * 1e3,
            com_error_rms_mm=_rms(self.com_errors) * 1e3,
            joint_error_max_rad=self.joint_error,
            joint_position_margin_min_rad=self.limits.position_margin_min,
            reference_limits=False,
            joint_limits=False,
            duration_s=end,
            wall_time_s=wall,
            series={k: np.array(v) for k, v in self.series.items()} if self.keep_series else {},
        )


def _rms(values: list[float]) -> float:
    return float(np.sqrt(np.mean(np.square(values)))) if values else 0.0
