"""One closed-loop balancing run, from a plain description to a row of metrics.

This is what ``wbc balance`` runs and what sweeps repeat: the model is built inside the call,
so a :class:`BalanceSpec` (plain, serializable data) is all a worker needs.
"""

from __future__ import annotations

import math
import time
from collections import Counter
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from ..controllers.momentum_balance_controller import LAWS, momentum_balance
from ..exceptions import ChoiceError, InvalidParameter, SimulationDiverged
from ..model.loading import load_robot
from ..model.robot import Robot
from ..references.com_trajectories import Constant, Sinusoid
from ..simulation.simulator import Simulator

CONTACT_SETS = ("two-feet", "left-foot")
SIMULATORS = ("rigid", "frictional")


@dataclass(frozen=True)
class BalanceSpec:
    """A balancing experiment.

    Attributes:
        robot: Registry name.
        contacts: ``"two-feet"`` or ``"left-foot"``.
        law: ``"default"``, ``"classical"`` or ``"lemma2"``.
        gains: Gain preset name or TOML path; None for the robot's default.
        amplitude: CoM sinusoid amplitude [m] (0: hold the CoM).
        frequency: CoM sinusoid frequency [Hz].
        axis: Sinusoid axis, ``"x"``, ``"y"`` or ``"z"``.
        duration: Simulated time [s].
        sim: ``"rigid"`` (feet welded, torques not clipped: the paper's setting) or
            ``"frictional"`` (unilateral Coulomb contacts, torques clipped to the URDF).
        dt: Control and simulation period [s].
        seed: Seed of the initial perturbation (None: start exactly at the equilibrium).
        elastic_ankles: Stiffness of series-elastic joints after both ankle pitch joints
            [N·m/rad] (None: rigid ankles).
    """

    robot: str = "icub"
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

    def __post_init__(self) -> None:
        if self.contacts not in CONTACT_SETS:
            raise ChoiceError("contacts", self.contacts, CONTACT_SETS)
        if self.sim not in SIMULATORS:
            raise ChoiceError("sim", self.sim, SIMULATORS)
        if self.law not in LAWS:
            raise ChoiceError("law", self.law, LAWS)
        for name in ("amplitude", "frequency", "duration", "dt"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value)):
                raise InvalidParameter(name, value, "must be a finite number")
        if self.duration <= 0 or self.dt <= 0 or self.frequency <= 0 or self.amplitude < 0:
            raise InvalidParameter(
                "duration/dt/frequency/amplitude",
                (self.duration, self.dt, self.frequency, self.amplitude),
                "duration, dt and frequency must be > 0 and amplitude >= 0",
            )


@dataclass
class BalanceResult:
    """Metrics of a run (the JSON of ``wbc balance``) and, optionally, its log.

    Attributes:
        com_rms_m: RMS of ‖x_com − x_com^d‖ after the first period [m].
        com_max_m: Max of the same [m].
        joint_error_max_rad: Max ‖q_a − q_a^d‖ over the run [rad].
        momentum_error_max: Max ‖H̃‖ over the run.
        fell: The CoM dropped by more than 30 % of its initial height.
        diverged: The simulation blew up, or the joint error exceeded 1 rad.
        diverged_at_s: Time of divergence [s], or None.
        qp_status_counts: Number of ticks per QP status.
        foot_slip_max_m: Largest horizontal displacement of a stance sole [m].
        foot_lift_max_m: Largest height of a stance sole's origin above its start [m].
        tick_median_us: Median controller tick [µs].
        realtime_factor: Simulated time over wall-clock time of the closed loop.
        duration_s: Simulated time actually run [s].
        spec: The experiment.
    """

    com_rms_m: float
    com_max_m: float
    joint_error_max_rad: float
    momentum_error_max: float
    fell: bool
    diverged: bool
    diverged_at_s: float | None
    qp_status_counts: dict[str, int]
    foot_slip_max_m: float
    foot_lift_max_m: float
    tick_median_us: float
    realtime_factor: float
    duration_s: float
    spec: dict[str, Any]
    series: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def to_json(self) -> dict[str, Any]:
        """The metrics as JSON-ready values (no time series)."""
        out = asdict(self)
        out.pop("series")
        return out


def _contacts(robot: Robot, which: str) -> tuple[str, ...]:
    names = list(robot.contacts)
    return tuple(names) if which == "two-feet" else (names[0],)


def build_robot_for(spec: BalanceSpec, geometry: bool = False) -> Robot:
    """Load the spec's robot, with series-elastic ankles when asked."""
    if spec.elastic_ankles is None:
        return load_robot(spec.robot, geometry=geometry)
    from ..model.elastic import SeriesElastic

    joints = [j for j in load_robot(spec.robot, geometry=False).actuated_joints if "ankle" in j]
    pitch = [j for j in joints if "pitch" in j] or joints[:2]
    k = float(spec.elastic_ankles)
    additions = [SeriesElastic(j, stiffness=k, damping=0.02 * math.sqrt(k)) for j in pitch]
    return load_robot(spec.robot, elastic=additions, geometry=geometry)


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
    contacts = _contacts(robot, spec.contacts)
    reference = (
        Sinusoid(amplitude=spec.amplitude, frequency=spec.frequency, axis=spec.axis)
        if spec.amplitude > 0
        else Constant()
    )
    welded = spec.sim == "rigid"
    controller = momentum_balance(
        robot, contacts, law=spec.law, gains=spec.gains, com_reference=reference, welded=welded
    )
    sim = Simulator(
        robot,
        dt=spec.dt,
        contact_model=spec.sim,
        q0=controller.q_desired,
        contacts=contacts,
        clip_torques=not welded,
    )
    if spec.seed is not None:
        sim.reset(seed=spec.seed)
    n = max(1, round(spec.duration / spec.dt))
    period_ticks = round(1.0 / (spec.frequency * spec.dt)) if spec.amplitude > 0 else 0
    com_err = np.zeros(n)
    joint_err = np.zeros(n)
    mom_err = np.zeros(n)
    ticks = np.zeros(n)
    com_z = np.zeros(n)
    statuses: Counter[str] = Counter()
    model, data = robot.model, robot.model.createData()
    feet_ids = [robot.contact(c).frame_id for c in contacts]
    pin.framesForwardKinematics(model, data, sim.q)
    feet0 = [data.oMf[f].translation.copy() for f in feet_ids]
    slip = lift = 0.0
    series: dict[str, list[Any]] = {k: [] for k in ("time", "q", "com", "com_ref", "tau")}
    diverged_at = None
    k = 0
    bar = _progress(progress, spec.duration)
    start = time.perf_counter()
    try:
        for k in range(n):
            t, q, v = sim.time, sim.q, sim.v
            tau = controller.compute(t, q, v)
            status = controller.status
            sim.actuate(tau)
            statuses[status.qp_status] += 1
            com_err[k] = np.linalg.norm(status.com_error)
            joint_err[k] = np.linalg.norm(status.joint_error)
            mom_err[k] = np.linalg.norm(status.momentum_error)
            ticks[k] = status.tick_time
            com_z[k] = controller.state.com[2]
            if k % 10 == 0:
                pin.framesForwardKinematics(model, data, sim.q)
                for f, p0 in zip(feet_ids, feet0, strict=True):
                    d = data.oMf[f].translation - p0
                    slip = max(slip, float(np.hypot(d[0], d[1])))
                    lift = max(lift, float(d[2]))
            if keep_series:
                series["time"].append(t)
                series["q"].append(q.copy())
                series["com"].append(controller.state.com.copy())
                series["com_ref"].append(controller.state.com - status.com_error)
                series["tau"].append(tau.copy())
            if viewer is not None:
                viewer.display(
                    q,
                    t,
                    com_ref=controller.state.com - status.com_error,
                    contact_forces=sim.contact_wrenches,
                )
            if bar is not None and k % 100 == 99:
                bar.n = round(sim.time, 3)
                bar.set_postfix_str(f"RTF={sim.time / (time.perf_counter() - start):.2f}")
            if joint_err[k] > 1.0:
                diverged_at = t
                k += 1
                break
        else:
            k = n
    except SimulationDiverged as err:
        diverged_at = err.time
    finally:
        if bar is not None:
            bar.close()
    wall = time.perf_counter() - start
    ran = max(k, 1)
    settled = com_err[period_ticks:ran] if ran > period_ticks else com_err[:ran]
    return BalanceResult(
        com_rms_m=float(np.sqrt(np.mean(settled**2))),
        com_max_m=float(settled.max()),
        joint_error_max_rad=float(joint_err[:ran].max()),
        momentum_error_max=float(mom_err[:ran].max()),
        fell=bool(com_z[:ran].min() < 0.7 * com_z[0]),
        diverged=diverged_at is not None,
        diverged_at_s=diverged_at,
        qp_status_counts=dict(statuses),
        foot_slip_max_m=slip,
        foot_lift_max_m=lift,
        tick_median_us=float(np.median(ticks[:ran]) * 1e6),
        realtime_factor=float(ran * spec.dt / wall) if wall > 0 else math.inf,
        duration_s=float(ran * spec.dt),
        spec=asdict(spec),
        series={key: np.array(val) for key, val in series.items()} if keep_series else {},
    )


def _progress(enabled: bool | None, duration: float) -> Any:
    import sys

    if enabled is False or (enabled is None and (duration < 3 or not sys.stdout.isatty())):
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=duration, unit="s", desc="balance", leave=False)
