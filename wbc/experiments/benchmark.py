"""``wbc bench``: what a control tick, a simulator step and a linearization cost.

Everything is measured in this process, on this machine, in one run, so the ratios (the tick
over the in-process *floor*: the C++ work no implementation of this formulation can avoid)
are meaningful even on a noisy machine. Medians, p90 and max over repeated calls.

With ``mujoco`` installed (extra ``wbc[mujoco]``), one control period of the embedded
frictional simulator and of ``Simulator(engine="mujoco")`` are timed side by side, interleaved
in blocks of :data:`BLOCK` periods, each engine on the states of its own closed loop (same
robot, controller and CoM reference, same period index: MuJoCo's soft soles sit ≈ 0.1 mm
into the ground, so the embedded simulator's states would give it partial contacts), and the
closed loop is run in both.

With ``tsid`` importable, TSID's tick is timed beside wbc's on the same recorded states,
interleaved the same way (:mod:`wbc.experiments.tsid_comparison`); otherwise the comparison
is skipped and says why.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from ..analysis.linearization import linearize
from ..controllers.momentum_balance_controller import momentum_balance
from ..model.loading import load_robot
from ..qp.proxqp_solver import ProxQPSolver
from ..references.com_trajectories import Sinusoid
from ..simulation.simulator import Simulator
from .tsid_comparison import compare_with_tsid

_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
STAGES = ("dynamics", "assembly", "qp", "torque_map")
"""The tick's stages (ControllerStatus.stage_times), in order."""
BLOCK = 25
"""States per block of the interleaved timing (see run_benchmark)."""


def _stats(samples: list[float] | np.ndarray) -> dict[str, float]:
    arr = np.asarray(samples) * 1e6
    return {
        "median_us": float(np.median(arr)),
        "p90_us": float(np.percentile(arr, 90)),
        "max_us": float(arr.max()),
    }


def run_benchmark(
    robot_name: str = "icub", contacts: str = "two-feet", quick: bool = False
) -> dict[str, Any]:
    """Measure the controller tick and its stages, the floor, simulator steps, RTF, linearize.

    Args:
        robot_name: Registry name.
        contacts: ``"two-feet"``, ``"left-foot"`` or ``"right-foot"``.
        quick: Fewer repetitions (for the smoke test).

    Returns:
        A flat dict; the keys of ``wbc bench --json`` (``tick_median_us``,
        ``floor_median_us``, ``floor_compiled_median_us`` (the floor's work in one C++ call,
        its QP solved as the tick solves it) and ``floor_compiled_proxsuite_median_us`` (by
        proxsuite's warm re-solve alone), ``tick_frame_task_median_us`` with its backend and
        ``tick_frame_task_over_tick``: the same states with one frame task added (the
        chest upright, in the kinematic reference), ``sim_rigid_step_us``,
        ``sim_frictional_step_us``,
        ``realtime_factor``, ``linearize_s``, ...), and TSID's side by side: ``tsid`` (its
        version, or ``"skipped: ..."`` with the reason), ``tsid_tick_median_us``,
        ``tsid_wbc_tick_median_us`` (wbc's tick in the same interleaving),
        ``tsid_over_wbc``, ``tsid_torque_relative_difference``,
        ``tsid_com_acceleration_difference``, ``tsid_cone_violation``
        and ``tsid_wbc_cone_violation`` (NaN when skipped; see
        :func:`wbc.experiments.tsid_comparison.compare_with_tsid`).
    """
    n = 100 if quick else 2000
    robot = load_robot(robot_name, geometry=False)
    feet = robot.contact_set(contacts)
    controller = momentum_balance(robot, feet, com_reference=Sinusoid(), welded=False)
    sim = Simulator(robot, contact_model="frictional", q0=controller.q_desired, contacts=feet)
    # Recorded states along a closed-loop run: the tick is timed on realistic inputs.
    states = []
    for _ in range(n):
        states.append((sim.time, sim.q.copy(), sim.v.copy()))
        sim.actuate(controller.compute(sim.time, sim.q, sim.v))

    def warm(backend: str) -> Any:
        ctrl = momentum_balance(
            robot, feet, com_reference=Sinusoid(), welded=False, backend=backend
        )
        for t, q, v in states[:20]:  # warm the QP
            ctrl.compute(t, q, v)
        return ctrl

    controller = warm("auto")
    reference = warm("python") if controller.backend == "kernel" else None
    with_task = _with_frame_task(robot, warm("auto"))

    # Floor: computeAllTerms + feet Jacobians and drifts + the warm QP solve, same states
    # (computeAllTerms leaves a(q, ν, 0) in data.a: the drifts need no second pass; the solve
    # is the controller's, the last active set first).
    model, data = robot.model, robot.model.createData()
    frame_ids = [robot.contact(c).frame_id for c in feet]
    problem = controller.last_problem
    solver = ProxQPSolver(problem.n, problem.A.shape[0], problem.C.shape[0])
    solver.solve(problem)  # warm start, as the controller's

    def floor(q: np.ndarray, v: np.ndarray) -> None:
        pin.computeAllTerms(model, data, q, v)
        pin.updateFramePlacements(model, data)
        for fid in frame_ids:
            pin.getFrameJacobian(model, data, fid, _LWA)
            pin.getFrameClassicalAcceleration(model, data, fid, _LWA)
        solver.solve(problem, check=False)

    # The same work in C++ (one call, no Python in between): what the compiled tick adds to
    # it is the rest of the formulation (tasks, Λ⁺, the torque map, the QP data and checks).
    # Its QP as the tick solves it (the last active set first), and by proxsuite's warm
    # re-solve alone (the floor as issues #7 and #15 defined it), each on a kernel of its own.
    works: dict[bool, Any] = {}
    if controller.backend == "kernel":
        works = {flag: warm("kernel")._kernel.floor_work for flag in (True, False)}

    # Interleaved in blocks of BLOCK states: each block is timed for every implementation
    # (caches warm within a block, as in a tight loop), and the blocks alternate fast
    # enough that the ratios compare work done at the same moment (this VM's speed drifts by
    # up to 2× over minutes).
    ticks, stages, python_ticks, floor_times = [], [], [], []
    floor_compiled: dict[bool, list[float]] = {True: [], False: []}
    task_ticks = []
    for first in range(0, n, BLOCK):
        block = states[first : first + BLOCK]
        for t, q, v in block:
            controller.compute(t, q, v)
            ticks.append(controller.status.tick_time)
            stages.append(controller.status.stage_times)
        for t, q, v in block:
            with_task.compute(t, q, v)
            task_ticks.append(with_task.status.tick_time)
        for _, q, v in block:
            begin = time.perf_counter()
            floor(q, v)
            floor_times.append(time.perf_counter() - begin)
        for flag, work in works.items():
            for _, q, v in block:
                begin = time.perf_counter()
                work(q, v, flag)
                floor_compiled[flag].append(time.perf_counter() - begin)
        if reference is not None:
            for t, q, v in block:
                reference.compute(t, q, v)
                python_ticks.append(reference.status.tick_time)
    stage_arr = np.array(stages)
    if reference is None:
        python_ticks = ticks
    versus_tsid = compare_with_tsid(robot, feet, states, Sinusoid(), block=BLOCK)

    def sim_steps(kind: str, backend: str = "auto") -> list[float]:
        """Time ``actuate`` alone, in closed loop (the controller's time is excluded)."""
        s = Simulator(
            robot, contact_model=kind, q0=controller.q_desired, contacts=feet, backend=backend
        )
        ctrl = momentum_balance(robot, feet, welded=kind == "rigid")
        out = []
        for _ in range(n):
            tau = ctrl.compute(s.time, s.q, s.v)
            start = time.perf_counter()
            s.actuate(tau)
            out.append(time.perf_counter() - start)
        return out

    rigid = sim_steps("rigid")
    frictional = sim_steps("frictional")
    sim_backend = Simulator(robot, contact_model="rigid", contacts=feet).backend
    if sim_backend == "python":
        rigid_python, frictional_python = rigid, frictional
    else:
        rigid_python, frictional_python = (
            sim_steps("rigid", "python"),
            sim_steps("frictional", "python"),
        )

    loop_sim = Simulator(robot, contact_model="frictional", q0=controller.q_desired, contacts=feet)
    loop_ctrl = momentum_balance(robot, feet, com_reference=Sinusoid())
    steps = n
    start = time.perf_counter()
    for _ in range(steps):
        loop_sim.actuate(loop_ctrl.compute(loop_sim.time, loop_sim.q, loop_sim.v))
    rtf = steps * loop_sim.dt / (time.perf_counter() - start)
    side_by_side = _engines_side_by_side(robot, feet, controller.q_desired, n)

    lin = linearize(momentum_balance(robot, feet))
    tick = _stats(ticks)
    floor_s = _stats(floor_times)
    out: dict[str, Any] = {
        "robot": robot_name,
        "contacts": contacts,
        "samples": n,
        "backend": controller.backend,
        "tick_median_us": tick["median_us"],
        "tick_p90_us": tick["p90_us"],
        "tick_max_us": tick["max_us"],
        "tick_python_median_us": _stats(python_ticks)["median_us"],
        "floor_median_us": floor_s["median_us"],
        "tick_over_floor": tick["median_us"] / floor_s["median_us"],
        "floor_compiled_median_us": (
            _stats(floor_compiled[True])["median_us"] if works else float("nan")
        ),
        "floor_compiled_proxsuite_median_us": (
            _stats(floor_compiled[False])["median_us"] if works else float("nan")
        ),
        "tick_frame_task_median_us": _stats(task_ticks)["median_us"],
        "tick_frame_task_backend": with_task.backend,
        "tick_frame_task_over_tick": _stats(task_ticks)["median_us"] / tick["median_us"],
        **{
            f"stage_{name}_{stat}": value
            for k, name in enumerate(STAGES)
            for stat, value in _stats(stage_arr[:, k]).items()
        },
        "sim_rigid_step_us": _stats(rigid)["median_us"],
        "sim_frictional_step_us": _stats(frictional)["median_us"],
        "sim_backend": sim_backend,
        "sim_rigid_step_python_us": _stats(rigid_python)["median_us"],
        "sim_frictional_step_python_us": _stats(frictional_python)["median_us"],
        "realtime_factor": rtf,
        **side_by_side,
        "linearize_s": lin.elapsed,
        **versus_tsid,
    }
    return out


def _over(result: dict[str, Any], floor: str) -> str:
    """A floor (F µs), and the tick and the frame-task tick over it: "F µs / a, b"."""
    value = result[floor]
    tick, task = result["tick_median_us"], result["tick_frame_task_median_us"]
    return f"{value:.0f} µs / {tick / value:.2f}, {task / value:.2f}"


def _with_frame_task(robot: Any, ctrl: Any) -> Any:
    """``ctrl`` with one more task: its highest body frame's orientation held where q^d has it.

    The issue's case for the stack's cost: two contacts, the CoM and one frame task
    (:class:`wbc.tasks.FrameTask`, priority 1, in the kinematic reference). The orientation
    only ("keep the chest upright"): on iCub that frame is the head's, on ``torso_yaw``, and
    its whole placement held while the CoM sways leaves only the light arms to move the CoM
    (σ_min of the task's projected Jacobian 0.005), which runs q^d away within 0.3 s.
    """
    from ..tasks.frame_task import FrameTask

    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, ctrl.q_desired)
    bodies = [i for i, f in enumerate(model.frames) if f.type == pin.FrameType.BODY]
    top = max(bodies, key=lambda i: data.oMf[i].translation[2])
    task = FrameTask(robot, model.frames[top].name, "rpy", name="bench")
    task.set_target(data.oMf[top].copy())
    ctrl.add_task(task)
    return ctrl


def _engines_side_by_side(
    robot: Any, feet: tuple[str, ...], q0: np.ndarray, n: int
) -> dict[str, Any]:
    """One control period of the embedded frictional simulator and of MuJoCo, interleaved.

    Returns:
        ``mujoco`` (the version, or why it is not available), ``sim_mujoco_step_us`` and
        ``sim_frictional_interleaved_step_us`` (medians), ``sim_frictional_over_mujoco``
        (their ratio), ``realtime_factor_mujoco`` (controller + MuJoCo closed loop); NaN
        when MuJoCo is not importable.
    """
    nan = float("nan")
    try:
        import mujoco
    except ImportError as err:
        return {
            "mujoco": f'not available ({type(err).__name__}): pip install "wbc[mujoco]"',
            "sim_mujoco_step_us": nan,
            "sim_frictional_interleaved_step_us": nan,
            "sim_frictional_over_mujoco": nan,
            "realtime_factor_mujoco": nan,
        }

    def simulator(engine: str) -> Simulator:
        return Simulator(robot, contact_model="frictional", q0=q0, contacts=feet, engine=engine)

    def closed_loop(engine: str) -> tuple[list[tuple[np.ndarray, np.ndarray, np.ndarray]], float]:
        """The states and torques of n periods of the closed loop, and its real-time factor."""
        sim = simulator(engine)
        ctrl = momentum_balance(robot, feet, com_reference=Sinusoid())
        periods = []
        start = time.perf_counter()
        for _ in range(n):
            tau = ctrl.compute(sim.time, sim.q, sim.v)
            periods.append((sim.q, sim.v, tau))
            sim.actuate(tau)
        return periods, n * sim.dt / (time.perf_counter() - start)

    recorded = {engine: closed_loop(engine) for engine in ("wbc", "mujoco")}
    sims = {engine: simulator(engine) for engine in recorded}
    samples: dict[str, list[float]] = {engine: [] for engine in recorded}
    for first in range(0, n, BLOCK):
        for engine, sim in sims.items():
            for q, v, tau in recorded[engine][0][first : first + BLOCK]:
                sim.set_state(q, v)
                begin = time.perf_counter()
                sim.actuate(tau)
                samples[engine].append(time.perf_counter() - begin)
    step = {engine: _stats(values)["median_us"] for engine, values in samples.items()}
    return {
        "mujoco": f"mujoco {mujoco.__version__}",
        "sim_mujoco_step_us": step["mujoco"],
        "sim_frictional_interleaved_step_us": step["wbc"],
        "sim_frictional_over_mujoco": step["wbc"] / step["mujoco"],
        "realtime_factor_mujoco": recorded["mujoco"][1],
    }


def _mujoco_rows(result: dict[str, Any]) -> list[tuple[str, str]]:
    if not result["mujoco"].startswith("mujoco "):
        return [("MuJoCo side by side", f"skipped: mujoco {result['mujoco']}")]
    return [
        (
            f"simulator period frictional / MuJoCo (interleaved, {result['mujoco']})",
            f"{result['sim_frictional_interleaved_step_us']:.0f} / "
            f"{result['sim_mujoco_step_us']:.0f} µs "
            f"(ratio {result['sim_frictional_over_mujoco']:.2f})",
        ),
        ("closed loop real-time factor (MuJoCo)", f"{result['realtime_factor_mujoco']:.2f}"),
    ]


def _tsid_rows(result: dict[str, Any]) -> list[tuple[str, str]]:
    if result["tsid"].startswith("skipped"):
        return [("TSID side by side", result["tsid"])]
    return [
        ("TSID side by side", result["tsid"]),
        (
            "  TSID / wbc tick (interleaved, same states)",
            f"{result['tsid_tick_median_us']:.0f} / {result['tsid_wbc_tick_median_us']:.0f} µs "
            f"(ratio {result['tsid_over_wbc']:.2f})",
        ),
        (
            "  torques' relative difference (median)",
            f"{result['tsid_torque_relative_difference']:.2f}",
        ),
        (
            "  CoM accelerations' difference (median)",
            f"{result['tsid_com_acceleration_difference']:.1e} g",
        ),
        (
            "  worst contact-wrench row TSID / wbc (≤ 0: admissible)",
            f"{result['tsid_cone_violation']:.2g} / {result['tsid_wbc_cone_violation']:.2g}",
        ),
    ]


def format_benchmark(result: dict[str, Any]) -> str:
    """A table of the benchmark's numbers."""
    rows = [
        (
            f"controller tick median / p90 / max ({result['backend']})",
            f"{result['tick_median_us']:.0f} / {result['tick_p90_us']:.0f} / "
            f"{result['tick_max_us']:.0f} µs",
        ),
        *[
            (
                f"  {name.replace('_', ' ')}",
                f"{result[f'stage_{name}_median_us']:.0f} / "
                f"{result[f'stage_{name}_p90_us']:.0f} / {result[f'stage_{name}_max_us']:.0f} µs",
            )
            for name in STAGES
        ],
        (
            "  Python tick (reference implementation)",
            f"{result['tick_python_median_us']:.0f} µs "
            f"({result['tick_python_median_us'] / result['tick_median_us']:.1f}× the "
            f"{result['backend']} tick)",
        ),
        ("floor (computeAllTerms + feet + warm QP)", f"{result['floor_median_us']:.0f} µs"),
        ("tick / floor", f"{result['tick_over_floor']:.2f}"),
        (
            "  the floor's work in one C++ call / tick, frame-task tick over it",
            _over(result, "floor_compiled_median_us"),
        ),
        (
            "    its QP by proxsuite's warm re-solve (#7, #15) / the same",
            _over(result, "floor_compiled_proxsuite_median_us"),
        ),
        (
            f"  with a frame task ({result['tick_frame_task_backend']} tick) / over the tick",
            f"{result['tick_frame_task_median_us']:.0f} µs / "
            f"{result['tick_frame_task_over_tick']:.2f}",
        ),
        (
            f"simulator step rigid / frictional ({result['sim_backend']})",
            f"{result['sim_rigid_step_us']:.0f} / {result['sim_frictional_step_us']:.0f} µs",
        ),
        (
            "  Python simulator (reference) rigid / frictional",
            f"{result['sim_rigid_step_python_us']:.0f} / "
            f"{result['sim_frictional_step_python_us']:.0f} µs",
        ),
        ("closed loop real-time factor (frictional)", f"{result['realtime_factor']:.2f}"),
        *_mujoco_rows(result),
        ("linearization", f"{result['linearize_s']:.2f} s"),
        *_tsid_rows(result),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
