"""Flexible arm: rigid hub PD vs flatness feedforward vs flatness plus virtual damping."""

from __future__ import annotations

import argparse
import json
import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import wbc
from wbc.analysis import natural_frequencies
from wbc.flexible import (
    ArmRun,
    ArmSensors,
    DampedFlatnessController,
    FlatnessController,
    HubGains,
    Reference,
    RestToRest,
    RigidHubController,
    SensorNoise,
    Sinusoid,
    identify_substitute_model,
    simulate_arm,
    substitute_model_from_beam,
)
from wbc.model.elastic import Beam
from wbc.model.loading import build_robot

MOVE = 0.5  # [rad]
MOVE_TIME = 1.0  # [s]
HUB_BANDWIDTH = 30.0  # [rad/s]
STIFFNESS_RATIO = 0.5  # κ = k_v / K of the virtual spring-damper
MIN_DURATION = MOVE_TIME + 1.5  # [s]: the settling estimates need 1.5 s after the move


def load_arm() -> wbc.Robot:
    """The shipped 8-segment lumped steel strip on its hub."""
    urdf = wbc.resources.urdf_path("flexible_arm.urdf").read_text()
    return build_robot(urdf, name="flexible_arm", floating_base=False)


def plot(runs: dict[str, dict[str, ArmRun]], path: str) -> None:
    """Tip angle vs reference for the three controllers, move and sinusoid."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(13, 7), sharex="col")
    for col, (case, by_name) in enumerate(runs.items()):
        first = next(iter(by_name.values()))
        axes[0, col].plot(first.time, first.tip_reference, "k--", lw=1, label="reference")
        for name, r in by_name.items():
            axes[0, col].plot(r.time, r.tip_angle, label=name)
            axes[1, col].plot(r.time, 1e3 * r.tracking_error, label=name)
        axes[0, col].set(ylabel="tip angle [rad]", title=case)
        axes[1, col].set(xlabel="t [s]", ylabel="tip error [mrad]")
        axes[1, col].set_ylim(-20, 20)
        for ax in axes[:, col]:
            ax.grid(alpha=0.3)
            ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Run the example; returns what ``--json`` writes."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument(
        "--duration", type=float, default=7.0, help="total time per run: move + settling [s]"
    )
    parser.add_argument("--seed", type=int, default=0, help="seed of the sensor noise")
    parser.add_argument("--noise", action="store_true", help="add encoder/gauge/camera noise")
    parser.add_argument("--viz", action="store_true", help="show the damped run in meshcat")
    parser.add_argument("--plot", metavar="FILE.png", help="save tip vs reference plots")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    args = parser.parse_args(argv)
    duration = float(args.duration)
    if duration < MIN_DURATION:
        print(
            f"--duration {duration:g} s is too short to measure settling; using {MIN_DURATION} s"
        )
        duration = MIN_DURATION

    robot = load_arm()
    ident = identify_substitute_model(robot)
    model = ident.model
    beam = Beam.rectangular(1.0, 0.02, 0.002, 210e9, 7850.0, tip_mass=0.3, damping_ratio=0.01)
    formula = substitute_model_from_beam(beam, hub_inertia=0.05, gauge_position=1.0 / 16)
    omega_modal = 2 * math.pi * float(natural_frequencies(robot, 1)[0])
    print(f"first mode, hub clamped: modal analysis ω₀ = {omega_modal:.4f} rad/s")
    print(f"  formula  {formula}")
    print(f"  identified {model}")
    print(
        f"  ring-down fit: ω_d = {ident.tip_fit.omega_d:.4f} rad/s, ζ = {ident.tip_fit.zeta:.4f} "
        f"(log decrement {ident.tip_fit.log_decrement_zeta:.4f})"
    )

    noise = (
        SensorNoise(hub_angle=1e-4, hub_rate=1e-3, gauge_torque=2e-3, tip_position=5e-4)
        if args.noise
        else None
    )
    sensors = ArmSensors(robot, noise=noise, seed=args.seed)
    gains = HubGains.from_bandwidth(model.total_inertia, HUB_BANDWIDTH)
    references: dict[str, tuple[Reference, float]] = {
        "rest-to-rest 0.5 rad in 1 s": (RestToRest(0.0, MOVE, MOVE_TIME), MOVE_TIME),
        "sinusoid 0.2 rad, 0.5 Hz": (Sinusoid(0.2, 0.5, ramp=1.0), duration),
    }
    viewer = None
    if args.viz:
        from wbc.visualization import Viewer

        viewer = Viewer(robot)
        print(f"viewer: {viewer.url}")

    runs: dict[str, dict[str, ArmRun]] = {}
    for case, (ref, move_end) in references.items():
        controllers: dict[str, RigidHubController | FlatnessController] = {
            "rigid": RigidHubController(sensors, ref, gains, model.total_inertia),
            "flatness": FlatnessController(sensors, ref, gains, model),
            "damped": DampedFlatnessController(sensors, ref, gains, model, STIFFNESS_RATIO),
        }
        runs[case] = {}
        for name, controller in controllers.items():
            callback = None
            if viewer is not None and name == "damped" and case.startswith("rest"):

                def callback(tick: Any, v: Any = viewer) -> None:
                    v.display(tick.sim.q, tick.sim.time)

            runs[case][name] = simulate_arm(
                robot, controller, duration, move_end=move_end, callback=callback
            )
    if viewer is not None:
        viewer.close()

    move = runs["rest-to-rest 0.5 rad in 1 s"]
    sine = runs["sinusoid 0.2 rad, 0.5 Hz"]
    out: dict[str, Any] = {
        "omega0_modal_rad_s": omega_modal,
        "omega0_formula_rad_s": formula.omega0,
        "omega0_identified_rad_s": model.omega0,
        "residual_rigid_rad": move["rigid"].residual_vibration(),
        "residual_flatness_rad": move["flatness"].residual_vibration(),
        "residual_damped_rad": move["damped"].residual_vibration(),
        "settling_flatness_s": move["flatness"].settling_time(1e-3, extrapolate=True),
        "settling_damped_s": move["damped"].settling_time(1e-3, extrapolate=True),
        "tracking_rms_rigid_rad": move["rigid"].tracking_rms(),
        "tracking_rms_flatness_rad": move["flatness"].tracking_rms(),
        "tracking_rms_damped_rad": move["damped"].tracking_rms(),
        "sine_tracking_rms_rigid_rad": sine["rigid"].tracking_rms(),
        "sine_tracking_rms_flatness_rad": sine["flatness"].tracking_rms(),
        "sine_tracking_rms_damped_rad": sine["damped"].tracking_rms(),
    }
    settled_in_run = {
        name: math.isfinite(move[name].settling_time(1e-3)) for name in ("flatness", "damped")
    }
    print(f"\n{MOVE} rad rest-to-rest in {MOVE_TIME} s, runs of {duration:g} s:")
    print(f"{'controller':>10} {'tip rms [mrad]':>15} {'residual [mrad]':>16} {'settle [s]':>11}")
    for name, r in move.items():
        settle = r.settling_time(1e-3, extrapolate=True)
        mark = "" if name == "rigid" or settled_in_run[name] else " (extrapolated)"
        print(
            f"{name:>10} {1e3 * r.tracking_rms():15.3f} {1e3 * r.residual_vibration():16.3f} "
            f"{settle:11.3f}{mark}"
        )
    ratio = out["residual_rigid_rad"] / max(out["residual_flatness_rad"], 1e-12)
    print(f"residual rigid / flatness = {ratio:.1f}")
    print("sinusoid tip tracking rms [mrad]:", end="")
    for name, r in sine.items():
        print(f"  {name} {1e3 * r.tracking_rms():.3f}", end="")
    print()
    out = {k: float(v) for k, v in out.items()}
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    if args.plot:
        plot(runs, args.plot)
        print(f"plot written to {args.plot}")
    return out


if __name__ == "__main__":
    main()
