"""The ``wbc`` command: ``balance``, ``yoga``, ``stability``, ``sweep``, ``bench``, ``info``."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import InvalidParameter, WbcError

ROBOT_HELP = "registry name (see `wbc info`); a name, never a path: use --robot-file"
ROBOT_FILE_HELP = "a robot declaration file in the robots/*.toml format (instead of --robot)"


def _cmd_info(args: argparse.Namespace) -> int:
    from .model import list_robots, load_robot

    if args.robot_file:
        print(load_robot(path=args.robot_file, geometry=False).summary())
        return 0
    names = list_robots() if args.robot == "all" else [args.robot]
    for name in names:
        print(load_robot(name, geometry=False).summary())
    return 0


def _load(args: argparse.Namespace) -> Any:
    """The robot of ``--robot NAME`` (a registry key) or ``--robot-file FILE``."""
    from .model import load_robot

    if args.robot_file:
        return load_robot(path=args.robot_file, geometry=False)
    return load_robot(args.robot, geometry=False)


def _check_outputs(args: argparse.Namespace, *names: str) -> None:
    """Fail before any work when an output file cannot be written."""
    from .visualization.output import check_writable

    for name in names:
        path = getattr(args, name, None)
        if path:
            check_writable(path)


def _write_json(path: str, payload: Any) -> None:
    Path(path).write_text(json.dumps(payload, indent=2, default=_json_default) + "\n")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"not JSON serializable: {type(value).__name__}")


#: ``wbc balance`` options of the hardware imperfections (BalanceSpec fields) and their units.
HARDWARE_OPTIONS = {
    "mass_spread": "per-link mass factors of the controller's model in [1-s, 1+s]",
    "torque_lag": "torque-loop time constant [s]",
    "gain_spread": "per-joint torque gain factors in [1-s, 1+s]",
    "coulomb_friction": "joint Coulomb friction [N·m]",
    "viscous_friction": "joint viscous friction [N·m·s/rad]",
    "encoder_noise": "encoder noise std [rad]",
    "encoder_resolution": "encoder quantum [rad]",
    "velocity_noise": "joint velocity noise std [rad/s]",
    "base_position_noise": "base position estimate noise std [m]",
    "base_orientation_noise": "base orientation estimate noise std [rad]",
    "base_velocity_noise": "base twist estimate noise std [m/s, rad/s]",
    "ft_force_noise": "feet F/T force noise std [N]",
    "ft_torque_noise": "feet F/T torque noise std [N·m]",
    "ft_force_bias": "feet F/T force bias half-range [N]",
    "ft_torque_bias": "feet F/T torque bias half-range [N·m]",
    "delay_ticks": "control periods between measuring and actuating",
    "encoder_spike_size": "encoder fault: add this to one joint's reading [rad]",
    "encoder_spike_tick": "first control period of the encoder fault",
    "encoder_spike_ticks": "number of control periods of the encoder fault",
    "encoder_spike_joint": "joint of the encoder fault (default: the first)",
    "error_seed": "seed of the random model errors, gains and noise",
}


#: ``wbc balance`` options of the safety layer (BalanceSpec fields) and their units.
SAFETY_OPTIONS = {
    "torque_rate_limit": "torque-rate limit [N·m/s] (0: none)",
    "spike_threshold": "encoder-spike threshold [rad] (0: 2 × velocity limit × dt)",
    "max_spike_ticks": "consecutive encoder spikes tolerated before the stop",
}
_INTEGER_OPTIONS = (
    "delay_ticks",
    "error_seed",
    "encoder_spike_tick",
    "encoder_spike_ticks",
    "max_spike_ticks",
)


def _hardware_options(args: argparse.Namespace) -> dict[str, Any]:
    """The BalanceSpec fields given on the command line (the others keep their defaults)."""
    names = (*HARDWARE_OPTIONS, *SAFETY_OPTIONS)
    out = {n: getattr(args, n) for n in names if getattr(args, n) is not None}
    if args.safety is not None:
        out["safety"] = args.safety == "on"
    if getattr(args, "joint_acceleration_limit", None) is not None:
        out["joint_acceleration_limit"] = args.joint_acceleration_limit
    if args.body_com_offset:
        out["body_com_offsets"] = [_offset(*entry) for entry in args.body_com_offset]
    if args.com_error is not None:
        out["com_error"] = tuple(args.com_error)
    if args.com_error_bodies is not None:
        out["com_error_bodies"] = args.com_error_bodies
    return out


def _offset(link: str, *xyz: str) -> list[Any]:
    """``--body-com-offset LINK DX DY DZ`` as [link, dx, dy, dz] (InvalidParameter if not)."""
    try:
        return [link, *(float(x) for x in xyz)]
    except ValueError:
        raise InvalidParameter(
            "--body-com-offset", [link, *xyz], "DX DY DZ must be numbers [m]"
        ) from None


def _cmd_balance(args: argparse.Namespace) -> int:
    from .experiments.balance import BalanceSpec, build_robot_for, run_balance

    _check_outputs(args, "json", "plot", "record")
    spec = BalanceSpec(
        robot=args.robot,
        robot_file=args.robot_file,
        contacts=args.contacts,
        law=args.law,
        gains=args.gains,
        amplitude=args.amplitude,
        frequency=args.frequency,
        duration=args.duration,
        sim=args.sim,
        seed=args.seed,
        elastic_ankles=args.elastic_ankles,
        elastic_law=args.elastic_law,
        observer=args.observer == "on",
        disturbance_observer=args.disturbance_observer == "on",
        reference_limits=args.reference_limits == "on",
        posture_stiffness_floor=args.posture_stiffness_floor,
        joint_limits=args.joint_limits == "on",
        **_hardware_options(args),
    )
    robot = build_robot_for(spec, geometry=bool(args.viz or args.record))
    viewer = None
    if args.viz:
        from .visualization import Viewer

        viewer = Viewer(robot)
        print(f"meshcat viewer: {viewer.url}")
    result = run_balance(
        spec, robot=robot, keep_series=bool(args.plot or args.record), viewer=viewer
    )
    _print_summary(result)
    if args.json:
        _write_json(args.json, result.to_json())
    if args.record:
        from .visualization import record_html

        series = result.series
        record_html(robot, series["time"], series["q"], args.record)
        print(f"replay written to {args.record}")
    if args.plot:
        from .visualization import plot_balance

        series = result.series
        names = list(robot.contacts)
        wrenches = series["wrenches"]  # (T, n_declared, 6), every declared contact
        plot_balance(
            {
                "time": series["time"],
                "com": series["com"],
                "com_ref": series["com_ref"],
                "tau": series["tau"],
                "joint_error_norm": series["joint_error_norm"],
                "momentum_error_norm": series["momentum_error_norm"],
                "contact_forces": {n: wrenches[:, i] for i, n in enumerate(names)},
            },
            args.plot,
        )
        print(f"plot written to {args.plot}")
    if viewer is not None:
        viewer.close()
    return 0 if result.bounded else 1


def _print_summary(result: Any) -> None:
    spec = result.spec
    rows = [
        (
            "robot / contacts / law",
            f"{spec['robot_file'] or spec['robot']} / {spec['contacts']} / {spec['law']}",
        ),
        ("simulator", f"{spec['sim']}, {result.duration_s:.2f} s simulated"),
        (
            "CoM reference",
            f"{spec['amplitude']} m, {spec['frequency']} Hz along {spec['axis']}",
        ),
        ("CoM error RMS / max", f"{result.com_rms_m * 1e3:.3f} / {result.com_max_m * 1e3:.3f} mm"),
        ("max joint error", f"{result.joint_error_max_rad:.4f} rad"),
        (
            "max foot slip / lift",
            f"{result.foot_slip_max_m * 1e3:.3f} / {result.foot_lift_max_m * 1e3:.3f} mm",
        ),
        ("QP statuses", ", ".join(f"{k}={v}" for k, v in sorted(result.qp_status_counts.items()))),
        (
            "controller tick median / p99.9 / max",
            f"{result.tick_median_us:.0f} / {result.tick_p999_us:.0f} / "
            f"{result.tick_max_us:.0f} µs",
        ),
        ("real-time factor", f"{result.realtime_factor:.2f}"),
        (
            "fell",
            f"{result.fell}"
            + (f" at t={result.fell_at_s:.3f} s ({result.fall_cause})" if result.fell else ""),
        ),
        (
            "diverged",
            f"{result.diverged}"
            + (f" at t={result.diverged_at_s:.3f} s" if result.diverged else ""),
        ),
        (
            "joint error > 1 rad",
            f"{result.joint_error_stop}"
            + (f" at t={result.joint_error_stop_at_s:.3f} s" if result.joint_error_stop else ""),
        ),
    ]
    if spec["safety"] or spec["torque_rate_limit"] > 0 or spec["spike_threshold"] > 0:
        stop = result.safety_stop_reason
        rows.append(
            (
                "safety saturated / rate-limited / spikes",
                f"{result.safety_saturated_ticks} / {result.safety_rate_limited_ticks} / "
                f"{result.safety_spikes} ticks"
                + (f", stopped at t={result.safety_stopped_at_s:.3f} s ({stop})" if stop else ""),
            )
        )
    width = max(len(k) for k, _ in rows)
    for key, value in rows:
        print(f"{key:<{width}}  {value}")


def _offsets(text: str) -> list[float]:
    """``a:b:n`` → n offsets evenly spaced from a to b [m] (argparse type)."""
    try:
        a, b, n = text.split(":")
        count = int(n)
        values = np.linspace(float(a), float(b), count)
    except ValueError as err:
        raise argparse.ArgumentTypeError(
            f"expected a:b:n (e.g. -0.1:0.1:21), got {text!r}"
        ) from err
    if count < 1 or not np.isfinite(values).all():
        raise argparse.ArgumentTypeError(
            f"expected a:b:n with finite a, b and n >= 1, got {text!r}"
        )
    return [float(v) for v in values]


def _cmd_stability_offsets(args: argparse.Namespace, offsets: list[float]) -> int:
    from .analysis.com_offset import offset_stability, reference_iteration_radius
    from .exceptions import ConvergenceError, InvalidParameter
    from .tasks.posture_reference import POSTURE_GAIN, ComConsistentPosture

    if args.law != "default":
        raise InvalidParameter(
            "--law",
            args.law,
            "--com-offset needs the default law (the others have no equilibrium with the CoM "
            "held away from the nominal posture's)",
        )
    robot = _load(args)
    contacts = robot.contact_set(args.contacts)
    rows: list[dict[str, Any]] = []
    print(f"{args.robot} {args.contacts} law=default, CoM held at a lateral (y) offset:")
    print(f"{'offset [m]':>10}  {'max Re λ [1/s]':>14}  {'reference radius':>16}  (α = 1)")
    for y in offsets:
        try:
            r = offset_stability(
                robot, contacts, np.array([0.0, y, 0.0]), gains=args.gains, backend=args.backend
            )
        except ConvergenceError as err:
            print(f"{y:>+10.4f}  no equilibrium: {err}")
            continue
        plain = ComConsistentPosture(robot, r.nominal, contacts, posture_gain=1.0)
        plain_radius = reference_iteration_radius(plain, r.equilibrium, r.com_target)
        rows.append(
            {
                "offset_m": y,
                "max_real": r.max_real,
                "reference_radius": r.reference_radius,
                "plain_gauss_newton_radius": plain_radius,
                "eigenvalues": [
                    [float(e.real), float(e.imag)] for e in r.linearization.eigenvalues
                ],
            }
        )
        print(
            f"{y:>+10.4f}  {r.max_real:>+14.4f}  {r.reference_radius:>16.3f}"
            f"  ({rows[-1]['plain_gauss_newton_radius']:.3f})"
        )
    if args.json:
        _write_json(
            args.json,
            {"robot": args.robot, "contacts": args.contacts, "law": "default", "offsets": rows},
        )
    if args.plot:
        from .visualization import plot_com_offset_stability

        plot_com_offset_stability(
            [r["offset_m"] for r in rows],
            [r["max_real"] for r in rows],
            {
                f"posture reference, α = {POSTURE_GAIN:g}": [r["reference_radius"] for r in rows],
                "plain Gauss–Newton, α = 1": [r["plain_gauss_newton_radius"] for r in rows],
            },
            args.plot,
            title=f"{args.robot}, {args.contacts}, default law: CoM held at a lateral offset",
        )
        print(f"plot written to {args.plot}")
    return 0


def _cmd_yoga(args: argparse.Namespace) -> int:
    from .experiments.yoga import run_yoga
    from .model import load_robot

    _check_outputs(args, "json", "plot", "record")
    robot = load_robot(args.robot, geometry=bool(args.viz or args.record))
    viewer = None
    if args.viz:
        from .visualization import Viewer

        viewer = Viewer(robot)
        print(f"meshcat viewer: {viewer.url}")
    result = run_yoga(
        robot,
        sim=args.sim,
        side=args.side,
        duration=args.duration,
        seed=args.seed,
        postures=args.postures,
        contact_transition=args.contact_transition,
        reference_limits=args.reference_limits == "on",
        joint_limits=args.joint_limits == "on",
        keep_series=bool(args.plot or args.record),
        viewer=viewer,
    )
    summary = result.to_json()
    for key in (
        "completed",
        "fell",
        "fall_cause",
        "qp_status_counts",
        "max_stance_slip_mm",
        "max_torque_jump_nm",
        "max_torque_jump_at_switch_nm",
        "touchdown_peak_force_n",
        "swing_foot_tracking_rms_mm",
        "com_error_rms_mm",
        "joint_error_max_rad",
        "joint_position_margin_min_rad",
        "duration_s",
    ):
        value = summary[key]
        print(f"{key:<30}  {value:.3f}" if isinstance(value, float) else f"{key:<30}  {value}")
    last = summary["phases"][-1]["name"] if summary["phases"] else "-"
    print(f"{'phases':<30}  {len(summary['phases'])} (last: {last})")
    if args.json:
        _write_json(args.json, summary)
    series = result.series
    if args.record:
        from .visualization import record_html

        record_html(robot, series["time"], series["q"], args.record)
        print(f"replay written to {args.record}")
    if args.plot:
        from .visualization import plot_yoga

        names = list(robot.contacts)
        wrenches = series["wrenches"]
        plot_yoga(
            {
                "time": series["time"],
                "com": series["com"],
                "com_ref": series["com_ref"],
                "contact_forces": {n: wrenches[:, i] for i, n in enumerate(names)},
            },
            summary["phases"],
            args.plot,
        )
        print(f"plot written to {args.plot}")
    if viewer is not None:
        viewer.close()
    return 0 if result.completed else 1


def _on_off(parser: argparse.ArgumentParser, flag: str, help: str) -> None:
    """An ``on|off`` option, off by default."""
    parser.add_argument(flag, choices=("on", "off"), default="off", help=help)


def _read_posture(path: str) -> dict[str, float]:
    """A held posture file: a TOML table joint name = angle [deg]; returns [rad]."""
    from .validation import read_toml

    table = read_toml(path)
    return {joint: float(np.deg2rad(table.number(joint))) for joint, _ in table.items()}


def _cmd_stability(args: argparse.Namespace) -> int:
    from .analysis.linearization import linearize, linearize_analytic
    from .controllers import momentum_balance

    _check_outputs(args, "json", "plot")
    offsets = args.com_offsets or ([args.com_offset] if args.com_offset is not None else None)
    if offsets is not None:
        if args.posture:
            raise InvalidParameter(
                "--posture", args.posture, "give either --posture or --com-offset(s)"
            )
        return _cmd_stability_offsets(args, offsets)
    robot = _load(args)
    contacts = robot.contact_set(args.contacts)
    q_held = None
    if args.posture:
        from .model.standing import held_posture_configuration

        posture = _read_posture(args.posture)
        q_held = held_posture_configuration(robot, contacts, posture)
    controller = momentum_balance(
        robot, contacts, law=args.law, gains=args.gains, backend=args.backend, q_desired=q_held
    )
    lin = linearize_analytic(controller) if args.method == "analytic" else linearize(controller)
    ev = lin.eigenvalues
    print(
        f"{robot.name} {args.contacts} law={args.law} gains={controller.gains.name}: "
        f"{lin.n_states} states, max real part {lin.max_real:+.4g} 1/s "
        f"({'stable' if lin.max_real < -1e-6 else 'not asymptotically stable'}), "
        f"{lin.elapsed:.2f} s"
    )
    for value in ev[: args.show]:
        print(f"  {value.real:+.5f} {value.imag:+.5f}j")
    if args.json:
        _write_json(
            args.json,
            {
                "eigenvalues": [[float(e.real), float(e.imag)] for e in ev],
                "max_real": lin.max_real,
                "n_states": lin.n_states,
                "robot": robot.name,
                "contacts": args.contacts,
                "law": args.law,
                "gains": controller.gains.name,
                "method": args.method,
                "elapsed_s": lin.elapsed,
            },
        )
    return 0


def _cmd_bench(args: argparse.Namespace) -> int:
    from .experiments.benchmark import format_benchmark, run_benchmark

    _check_outputs(args, "json")
    result = run_benchmark(args.robot, args.contacts, quick=args.quick)
    print(format_benchmark(result))
    if args.json:
        _write_json(args.json, result)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``wbc`` command."""
    from .controllers import LAWS
    from .experiments.balance import COM_ERROR_BODIES, CONTACT_SETS, ELASTIC_LAWS, SIMULATORS

    parser = argparse.ArgumentParser(prog="wbc", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)

    info = sub.add_parser("info", help="print a robot's summary")
    info.add_argument("robot", nargs="?", default="all", help="robot name, or 'all'")
    info.add_argument("--robot-file", default=None, help=ROBOT_FILE_HELP)
    info.set_defaults(func=_cmd_info)

    bal = sub.add_parser("balance", help="momentum-based balancing in the embedded simulator")
    bal.add_argument("--robot", default="icub", help=ROBOT_HELP)
    bal.add_argument("--robot-file", default=None, help=ROBOT_FILE_HELP)
    bal.add_argument("--contacts", choices=CONTACT_SETS, default="two-feet")
    bal.add_argument("--law", choices=LAWS, default="default")
    bal.add_argument("--gains", default=None, help="preset name or TOML file")
    bal.add_argument("--amplitude", type=float, default=0.03, help="CoM sinusoid [m]")
    bal.add_argument("--frequency", type=float, default=0.3, help="CoM sinusoid [Hz]")
    bal.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    bal.add_argument("--sim", choices=SIMULATORS, default="frictional")
    bal.add_argument("--seed", type=int, default=None, help="perturb the initial state")
    bal.add_argument(
        "--elastic-ankles",
        type=float,
        default=None,
        help="series-elastic ankle pitch joints of this stiffness [N·m/rad]",
    )
    bal.add_argument(
        "--elastic-law",
        choices=ELASTIC_LAWS,
        default="rigid-equivalent",
        help="steer the springs (rigid-equivalent) or treat them as passive joints",
    )
    hw = bal.add_argument_group(
        "hardware imperfections", "all off by default (see wbc.experiments.hardware)"
    )
    for name, unit in HARDWARE_OPTIONS.items():
        kind: Any = int if name in _INTEGER_OPTIONS else str if name.endswith("joint") else float
        hw.add_argument(f"--{name.replace('_', '-')}", type=kind, default=None, help=unit)
    hw.add_argument(
        "--body-com-offset",
        nargs=4,
        action="append",
        metavar=("LINK", "DX", "DY", "DZ"),
        default=None,
        help="move a link's CoM in the controller's model, link frame [m] (repeatable)",
    )
    hw.add_argument(
        "--com-error",
        nargs=3,
        type=float,
        metavar=("DX", "DY", "DZ"),
        default=None,
        help="whole-body CoM error of the controller's model, world axes [m]",
    )
    hw.add_argument(
        "--com-error-bodies",
        choices=COM_ERROR_BODIES,
        default=None,
        help="--com-error on the heaviest body (one, the default) or on every body",
    )
    safety = bal.add_argument_group(
        "safety layer",
        "torque saturation, torque-rate limit, encoder-spike stop (wbc.controllers.safety); "
        "off by default, on with --safety on or a limit",
    )
    safety.add_argument(
        "--safety", choices=("on", "off"), default=None, help="the layer with its defaults"
    )
    for name, unit in SAFETY_OPTIONS.items():
        kind = int if name in _INTEGER_OPTIONS else float
        safety.add_argument(f"--{name.replace('_', '-')}", type=kind, default=None, help=unit)
    _on_off(
        bal, "--observer", "correct the controller by the feet's F/T wrenches (ComOffsetObserver)"
    )
    _on_off(
        bal,
        "--disturbance-observer",
        "estimate and cancel the joint-torque errors (DisturbanceObserver)",
    )
    _on_off(bal, "--reference-limits", "keep the postural reference off the URDF joint limits")
    bal.add_argument(
        "--posture-stiffness-floor",
        type=float,
        default=0.0,
        help="every joint's postural stiffness at least this [N·m/rad] (0: the preset's)",
    )
    _on_off(
        bal,
        "--joint-limits",
        "keep the URDF joint position and velocity limits in discrete time (Python tick)",
    )
    bal.add_argument(
        "--joint-acceleration-limit",
        type=float,
        default=None,
        help="the braking acceleration a_max of --joint-limits [rad/s²] (default 50)",
    )
    bal.add_argument("--json", default=None, help="write the summary as JSON")
    bal.add_argument("--viz", action="store_true", help="show the run live in meshcat")
    bal.add_argument("--record", default=None, help="write an offline HTML replay")
    bal.add_argument("--plot", default=None, help="write a PNG of the run")
    bal.set_defaults(func=_cmd_balance)

    from .behaviors.yoga import SIDES
    from .experiments.yoga import YOGA_SIMULATORS

    yoga = sub.add_parser("yoga", help="YOGA++: one foot, yoga postures, the other foot")
    yoga.add_argument("--robot", default="icub", help=ROBOT_HELP)
    yoga.add_argument("--sim", choices=YOGA_SIMULATORS, default="frictional")
    yoga.add_argument("--side", choices=SIDES, default="both", help="stance foot(s)")
    yoga.add_argument("--duration", type=float, default=None, help="cap on simulated time [s]")
    yoga.add_argument("--postures", type=int, default=None, help="only the first N postures")
    yoga.add_argument(
        "--contact-transition",
        type=float,
        default=None,
        help="contact force ramp [s] (default: the robot's [yoga]; 0: the abrupt switch)",
    )
    _on_off(yoga, "--reference-limits", "keep the postural reference off the URDF joint limits")
    _on_off(
        yoga, "--joint-limits", "joint position and velocity limit rows in the QP (Python tick)"
    )
    yoga.add_argument("--seed", type=int, default=None, help="perturb the initial state")
    yoga.add_argument("--json", default=None, help="write the summary as JSON")
    yoga.add_argument("--viz", action="store_true", help="show the run live in meshcat")
    yoga.add_argument("--record", default=None, help="write an offline HTML replay")
    yoga.add_argument("--plot", default=None, help="write a PNG: CoM, feet forces, phases")
    yoga.set_defaults(func=_cmd_yoga)

    stab = sub.add_parser("stability", help="eigenvalues of the linearized closed loop")
    stab.add_argument("--robot", default="icub", help=ROBOT_HELP)
    stab.add_argument("--robot-file", default=None, help=ROBOT_FILE_HELP)
    stab.add_argument("--contacts", choices=CONTACT_SETS, default="left-foot")
    stab.add_argument("--law", choices=LAWS, default="default")
    stab.add_argument("--gains", default=None, help="preset name or TOML file")
    stab.add_argument(
        "--method", choices=("finite-differences", "analytic"), default="finite-differences"
    )
    stab.add_argument(
        "--com-offset",
        type=float,
        default=None,
        help="linearize with the CoM held at this lateral (y) offset [m] (default law)",
    )
    stab.add_argument(
        "--com-offsets",
        type=_offsets,
        default=None,
        metavar="A:B:N",
        help="sweep N lateral CoM offsets from A to B [m]: max Re λ per offset",
    )
    stab.add_argument(
        "--backend", choices=("auto", "python", "kernel"), default="auto", help="controller tick"
    )
    stab.add_argument(
        "--posture",
        default=None,
        help="held posture to linearize at: TOML table joint = angle [deg] (the "
        "nearest configuration standing on the stance is used)",
    )
    stab.add_argument("--json", default=None)
    stab.add_argument("--plot", default=None, help="with --com-offsets: PNG of max Re λ")
    stab.add_argument("--show", type=int, default=8, help="eigenvalues to print")
    stab.set_defaults(func=_cmd_stability)

    bench = sub.add_parser("bench", help="time the controller tick, simulator steps, RTF")
    bench.add_argument("--robot", default="icub")
    bench.add_argument("--contacts", choices=CONTACT_SETS, default="two-feet")
    bench.add_argument("--quick", action="store_true", help="few repetitions (smoke test)")
    bench.add_argument("--json", default=None)
    bench.set_defaults(func=_cmd_bench)

    from .sweeps.cli import add_sweep_parser

    add_sweep_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``wbc`` command; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args))
    except WbcError as err:  # bad input: one line, no traceback
        print(f"wbc: error: {' '.join(str(err).split())}", file=sys.stderr)
        return 2


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
