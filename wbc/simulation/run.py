"""Closed-loop runs: drive a controller with a simulator and log what happens."""

from __future__ import annotations

import math
import sys
import time as wallclock
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from ..exceptions import InvalidParameter, require_positive
from .simulator import Simulator

#: Runs at least this long [s of simulated time] show a progress bar by default.
PROGRESS_MIN_DURATION = 3.0


class Controller(Protocol):
    """What :func:`run` drives: ``compute(t, q, v) -> tau`` (na,), optionally ``status``."""

    def compute(self, t: float, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Actuator torques [N·m], shape (na,), for the state at time t [s]."""
        ...


@dataclass
class Log:
    """Recorded run, one row per control period k (time t_k = k dt).

    Row k holds the state at t_k, the torque commanded at t_k and applied (after clipping)
    over [t_k, t_{k+1}), the contact wrenches over that period and the controller status
    read at t_k.

    Attributes:
        time: Times t_k [s], shape (N,).
        q: Configurations, shape (N, nq).
        v: Velocities, shape (N, nv).
        tau: Commanded actuator torques, shape (N, na) [N·m].
        tau_applied: Applied (clipped) torques, shape (N, na) [N·m].
        clipped: Number of clipped actuators per period, shape (N,).
        com: Centre of mass in the world frame, shape (N, 3) [m].
        wrenches: Contact wrench by contact name, each shape (N, 6), LOCAL_WORLD_ALIGNED at
            the contact frame origin, [force; torque] [N, N·m].
        contact_converged: Whether the contact solver converged over each period, shape
            (N,) bool (:attr:`Simulator.contact_converged`: the frictional model's ADMM met
            its tolerances; always True for "rigid" and "none").
        status: Controller ``status`` per period (None when it has none).
        wall_time: Wall-clock duration of the run [s].
    """

    time: np.ndarray
    q: np.ndarray
    v: np.ndarray
    tau: np.ndarray
    tau_applied: np.ndarray
    clipped: np.ndarray
    com: np.ndarray
    wrenches: dict[str, np.ndarray]
    contact_converged: np.ndarray = field(default_factory=lambda: np.ones(0, dtype=bool))
    status: list[Any] = field(default_factory=list)
    wall_time: float = 0.0

    def __len__(self) -> int:
        return len(self.time)

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall-clock time."""
        simulated = len(self.time) * self._dt()
        return simulated / self.wall_time if self.wall_time > 0 else math.inf

    @property
    def unconverged_steps(self) -> int:
        """Number of periods whose contact solve did not converge."""
        return int(np.count_nonzero(~self.contact_converged))

    def _dt(self) -> float:
        return float(self.time[1] - self.time[0]) if len(self.time) > 1 else 0.0

    def to_dict(self) -> dict[str, Any]:
        """Plain dict of arrays (wrenches flattened to ``wrench.<contact>``)."""
        out: dict[str, Any] = {
            "time": self.time,
            "q": self.q,
            "v": self.v,
            "tau": self.tau,
            "tau_applied": self.tau_applied,
            "clipped": self.clipped,
            "com": self.com,
            "contact_converged": self.contact_converged,
            "status": list(self.status),
            "wall_time": self.wall_time,
        }
        for name, w in self.wrenches.items():
            out[f"wrench.{name}"] = w
        return out

    def _truncate(self, n: int) -> None:
        self.time, self.q, self.v = self.time[:n], self.q[:n], self.v[:n]
        self.tau, self.tau_applied = self.tau[:n], self.tau_applied[:n]
        self.clipped, self.com = self.clipped[:n], self.com[:n]
        self.wrenches = {k: w[:n] for k, w in self.wrenches.items()}
        self.contact_converged = self.contact_converged[:n]
        self.status = self.status[:n]


def _empty_log(sim: Simulator, n: int) -> Log:
    robot = sim.robot
    return Log(
        time=np.zeros(n),
        q=np.zeros((n, robot.nq)),
        v=np.zeros((n, robot.nv)),
        tau=np.zeros((n, robot.na)),
        tau_applied=np.zeros((n, robot.na)),
        clipped=np.zeros(n, dtype=int),
        com=np.zeros((n, 3)),
        wrenches={name: np.zeros((n, 6)) for name in sim.contact_names},
        contact_converged=np.ones(n, dtype=bool),
    )


@dataclass(frozen=True, slots=True)
class Tick:
    """What a :func:`run` callback sees after control period k, [t_k, t_{k+1}).

    Attributes:
        k: Period index (0 for the first period of this run).
        t: Time t_k [s] at which the controller was called.
        q: True configuration at t_k, shape (nq,) (the simulator's, before the step).
        v: True velocity at t_k, shape (nv,) (base part in the LOCAL frame).
        q_measured: Configuration the controller was given, shape (nq,) (``q`` itself
            without a ``measure`` hook).
        v_measured: Velocity the controller was given, shape (nv,).
        tau: Torques the controller commanded at t_k, shape (na,) [N·m] (before clipping:
            ``sim.applied_torque`` holds the applied ones).
        status: The controller's ``status`` read right after ``compute`` (None when it has
            none).
        sim: The simulator, now at t_{k+1} (its state, wrenches of the period, flags).
    """

    k: int
    t: float
    q: np.ndarray
    v: np.ndarray
    q_measured: np.ndarray
    v_measured: np.ndarray
    tau: np.ndarray
    status: Any
    sim: Simulator


def progress_bar(enabled: bool | None, duration: float, desc: str | None = None) -> Any:
    """A tqdm bar over simulated seconds, or None (disabled, not a terminal, no tqdm).

    Args:
        enabled: True/False to force; None: only for runs of at least
            ``PROGRESS_MIN_DURATION`` seconds when stdout is a terminal.
        duration: Simulated duration [s] (the bar's total).
        desc: Label shown before the bar.
    """
    if enabled is None:
        enabled = duration >= PROGRESS_MIN_DURATION and sys.stdout.isatty()
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:  # optional dependency
        return None
    return tqdm(total=round(duration, 6), unit="s", unit_scale=False, leave=False, desc=desc)


def run(
    sim: Simulator,
    controller: Controller,
    duration: float,
    log: bool = True,
    callbacks: Sequence[Callable[[Tick], Any]] = (),
    progress: bool | None = None,
    *,
    measure: Callable[[float, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]
    | None = None,
    label: str | None = None,
) -> Log:
    """Run ``controller`` in closed loop with ``sim`` for ``duration`` seconds.

    Period k, in this order:

    1. read t_k, q, v from ``sim`` (copies);
    2. ``q_m, v_m = measure(t_k, q, v)`` when a ``measure`` hook is given; else, when the
       simulator has a measurement model, its estimate (:meth:`Simulator.measure`); else q, v;
    3. ``tau = controller.compute(t_k, q_m, v_m)``, then read ``controller.status``;
    4. ``sim.actuate(tau)``: the simulator steps to t_{k+1};
    5. record row k of the :class:`Log` (when ``log``);
    6. call every callback as ``callback(tick)`` with the period's :class:`Tick`; a
       callback returning True stops the run after this period (the others still run).

    The hooks, by role:

    * ``measure(t, q, v) -> (q_m, v_m)``, shapes (nq,) and (nv,): what the controller
      measures: sensor noise, bias, delay (a disturbance of the measurement; the log and
      the :class:`Tick` keep the true state too). It must not modify q or v in place.
    * ``callback(tick) -> bool | None``: metrics (read ``tick`` and ``tick.sim``), viewers,
      stops (return True), and disturbances of the plant for the next periods (e.g.
      ``tick.sim.add_push(...)``, or ``sim.add_push`` before the run for a push at a
      known time). ``tick.q``, ``tick.v`` (and the measured ones, unless ``measure``
      returns shared buffers) are this period's own copies; ``tick.tau`` and
      ``tick.status`` are what the controller returned, which it may reuse: copy them to
      keep them.

    If the simulator diverges during period k, no callback sees period k: the error
    propagates with the log of periods 0..k−1 attached.

    Args:
        sim: The simulator (continues from its current state and time).
        controller: Object with ``compute(t, q, v) -> tau`` (na,) and optionally ``status``.
        duration: Simulated duration [s]; rounded to a whole number of periods (at least 1).
        log: Record the run (otherwise the returned log is empty).
        callbacks: Functions called after each period with its :class:`Tick`.
        progress: Show a tqdm progress bar (simulated time and real-time factor). Default:
            only for runs of at least 3 s when stdout is a terminal and tqdm is installed.
        measure: Optional measurement hook (see above).
        label: Text before the progress bar.

    Returns:
        The :class:`Log` (rows up to where the run stopped; ``wall_time`` in every case).

    Raises:
        InvalidParameter: Non-positive duration, or a controller without ``compute``.
        SimulationDiverged: From the simulator; the log so far is attached as ``err.log``
            (when ``log``).
    """
    duration = require_positive("duration", duration)
    if not callable(getattr(controller, "compute", None)):
        raise InvalidParameter("controller", controller, "needs a compute(t, q, v) method")
    n = max(1, round(duration / sim.dt))
    record = _empty_log(sim, n if log else 0)
    names = sim.contact_names
    model = sim.robot.model
    data = model.createData()
    bar = progress_bar(progress, duration, desc=label)
    start = wallclock.perf_counter()
    k = 0
    try:
        for k in range(n):
            t, q, v = sim.time, sim.q, sim.v
            if measure is not None:
                q_m, v_m = measure(t, q, v)
            elif sim.measurement is not None:  # what the sensors report; the log keeps the truth
                measured = sim.measure()
                q_m, v_m = measured.q, measured.v
            else:
                q_m, v_m = q, v
            tau = np.asarray(controller.compute(t, q_m, v_m), dtype=float)
            status = getattr(controller, "status", None)
            sim.actuate(tau)
            if log:
                record.time[k] = t
                record.q[k] = q
                record.v[k] = v
                record.tau[k] = tau
                record.tau_applied[k] = sim.applied_torque
                record.clipped[k] = int(sim.clipped.sum())
                record.com[k] = pin.centerOfMass(model, data, q)
                wrenches = sim.contact_wrenches_array
                for i, name in enumerate(names):
                    record.wrenches[name][k] = wrenches[i]
                record.contact_converged[k] = sim.contact_converged
                record.status.append(status)
            if bar is not None and (k % 100 == 99 or k == n - 1):
                elapsed = wallclock.perf_counter() - start
                bar.n = round((k + 1) * sim.dt, 6)
                bar.set_postfix_str(f"t={sim.time:.2f}s RTF={(k + 1) * sim.dt / elapsed:.2f}")
            if callbacks:
                tick = Tick(k, t, q, v, q_m, v_m, tau, status, sim)
                # every callback runs (a list, not any(): no short-circuit on a stop)
                if True in [cb(tick) is True for cb in callbacks]:
                    k += 1
                    break
        else:
            k = n
    except Exception as err:
        if log:
            record._truncate(k)
            err.log = record  # type: ignore[attr-defined]
        record.wall_time = wallclock.perf_counter() - start
        raise
    finally:
        if bar is not None:
            bar.close()
    if log:
        record._truncate(k)
    record.wall_time = wallclock.perf_counter() - start
    return record
