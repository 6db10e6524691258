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
    status: list[Any] = field(default_factory=list)
    wall_time: float = 0.0

    def __len__(self) -> int:
        return len(self.time)

    @property
    def real_time_factor(self) -> float:
        """Simulated time over wall-clock time."""
        simulated = len(self.time) * self._dt()
        return simulated / self.wall_time if self.wall_time > 0 else math.inf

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
    )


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
    callbacks: Sequence[Callable[[Simulator], Any]] = (),
    progress: bool | None = None,
) -> Log:
    """Run ``controller`` in closed loop with ``sim`` for ``duration`` seconds.

    Each period: read (t, q, v) (with a measurement model, :meth:`Simulator.measure`'s
    estimate, while the log keeps the true state), call ``controller.compute(t, q, v)``,
    apply the torques with ``sim.actuate``, then call every callback as ``callback(sim)``; a
    callback returning True stops the run early.

    Args:
        sim: The simulator (continues from its current state and time).
        controller: Object with ``compute(t, q, v) -> tau`` (na,) and optionally ``status``.
        duration: Simulated duration [s]; rounded to a whole number of periods.
        log: Record the run (otherwise the returned log is empty).
        callbacks: Functions called after each period.
        progress: Show a tqdm progress bar (simulated time and real-time factor). Default:
            only for runs of at least 3 s when stdout is a terminal and tqdm is installed.

    Returns:
        The :class:`Log` (rows up to where the run stopped).

    Raises:
        InvalidParameter: Non-positive duration.
        SimulationDiverged: From the simulator; the log so far is attached as ``err.log``.
    """
    duration = require_positive("duration", duration)
    if not callable(getattr(controller, "compute", None)):
        raise InvalidParameter("controller", controller, "needs a compute(t, q, v) method")
    n = max(1, round(duration / sim.dt))
    record = _empty_log(sim, n if log else 0)
    names = sim.contact_names
    model = sim.robot.model
    data = model.createData()
    bar = progress_bar(progress, duration)
    start = wallclock.perf_counter()
    k = 0
    try:
        for k in range(n):
            t, q, v = sim.time, sim.q, sim.v
            if sim.measurement is None:
                tau = np.asarray(controller.compute(t, q, v), dtype=float)
            else:  # the controller gets what the sensors report; the log keeps the truth
                measured = sim.measure()
                tau = np.asarray(controller.compute(t, measured.q, measured.v), dtype=float)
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
                record.status.append(status)
            if bar is not None and (k % 100 == 99 or k == n - 1):
                elapsed = wallclock.perf_counter() - start
                bar.n = round((k + 1) * sim.dt, 6)
                bar.set_postfix_str(f"t={sim.time:.2f}s RTF={(k + 1) * sim.dt / elapsed:.2f}")
            if any(cb(sim) is True for cb in callbacks):
                k += 1
                break
        else:
            k = n
    except Exception as err:
        if log:
            record._truncate(k)
            record.wall_time = wallclock.perf_counter() - start
            err.log = record  # type: ignore[attr-defined]
        raise
    finally:
        if bar is not None:
            bar.close()
    if log:
        record._truncate(k)
    record.wall_time = wallclock.perf_counter() - start
    return record
