"""Lift a load with the planar dynamic lifter: heating-optimal lift vs the comparison lift."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from wbc.planning import (
    LiftOptimization,
    LiftTask,
    compute_joint_torques,
    load_lifter,
    optimize_lift,
    simulate_playback,
)


def plot(result: LiftOptimization, robot: Any, path: str) -> None:
    """Save the height profiles, the torques and the ∫τ² bars (like the paper's figs. 9–10)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    t = np.linspace(0.0, result.optimized.duration, 601)
    fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
    styles = {"comparison": "--", "optimized": "-"}
    for label, traj in (("comparison", result.comparison), ("optimized", result.optimized)):
        yb, yl = traj.heights(t)
        axes[0].plot(t, yb, "C0" + styles[label], label=f"body Y ({label})")
        axes[0].plot(t, yl, "C1" + styles[label], label=f"load y ({label})")
        q, v, a = traj.joint_motion(t)
        tau = compute_joint_torques(robot, q, v, a)
        for j, name in enumerate(robot.actuated_joints):
            axes[1].plot(t, tau[:, j], f"C{j}" + styles[label], label=f"{name} ({label})")
    axes[0].set(xlabel="t [s]", ylabel="height [m]", title="vertical motions")
    axes[1].set(xlabel="t [s]", ylabel="τ [N·m]", title="motor torques")
    joints = list(robot.actuated_joints)
    x = np.arange(len(joints))
    axes[2].bar(x - 0.2, result.comparison_evaluation.integrals, 0.4, label="comparison")
    axes[2].bar(x + 0.2, result.optimized_evaluation.integrals, 0.4, label="optimized")
    axes[2].set_xticks(x, joints)
    axes[2].set(ylabel="∫τ² dt [N²·m²·s]", title="motor heating")
    for ax in axes:
        ax.legend(fontsize=7)
        ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(argv: Sequence[str] | None = None) -> dict[str, Any]:
    """Run the example; returns what ``--json`` writes."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=1.5, help="lifting time T [s]")
    parser.add_argument("--seed", type=int, default=None, help="unused (the run is deterministic)")
    parser.add_argument("--viz", action="store_true", help="replay the lift in meshcat")
    parser.add_argument("--plot", metavar="FILE.png", help="save trajectories and ∫τ² bars")
    parser.add_argument("--json", metavar="FILE", help="write the figures as JSON")
    parser.add_argument("--load-mass", type=float, default=20.0, help="load [kg]")
    parser.add_argument("--segments", type=int, default=4, help="acceleration segments")
    args = parser.parse_args(argv)

    robot = load_lifter(load_mass=args.load_mass)
    task = LiftTask(duration=args.duration)
    result = optimize_lift(robot, task, segments=args.segments)
    comp, opt = result.comparison_evaluation, result.optimized_evaluation
    print(
        f"lift: body {task.body_start:g}→{task.body_end:g} m, load {task.load_start:g}→"
        f"{task.load_end:g} m in {task.duration:g} s, load {args.load_mass:g} kg"
    )
    print(f"{'joint':>9} {'w':>5} {'∫τ² comparison':>16} {'∫τ² optimized':>15}  [N²·m²·s]")
    for j, name in enumerate(robot.actuated_joints):
        print(
            f"{name:>9} {comp.weights[j]:5.2f} {comp.integrals[j]:16.1f} {opt.integrals[j]:15.1f}"
        )
    print(
        f"PI = max_j w_j ∫τ_j²: comparison {comp.pi:.1f} ({comp.weakest}), optimized "
        f"{opt.pi:.1f} ({opt.weakest}): {100 * result.reduction:.1f} % lower"
    )
    print(
        f"SLSQP: {result.message} after {result.iterations} iterations, "
        f"{result.evaluations} evaluations, {result.runtime:.2f} s"
    )
    playback = simulate_playback(robot, result.optimized)
    print(f"simulated playback: final load error {playback.final_load_error * 1e3:.3f} mm")
    if args.viz:
        from wbc.visualization import Viewer

        viewer = Viewer(load_lifter(load_mass=args.load_mass, geometry=True))
        print(f"meshcat viewer: {viewer.url}")
        for t, q in zip(playback.time, playback.q, strict=True):
            viewer.display(q, t)
        viewer.close()

    out: dict[str, Any] = {
        "pi_comparison": comp.pi,
        "pi_optimized": opt.pi,
        "integral_tau2_comparison": comp.as_dict(),
        "integral_tau2_optimized": opt.as_dict(),
        "final_load_error_m": playback.final_load_error,
        "optimization_runtime_s": result.runtime,
    }
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=2))
    if args.plot:
        plot(result, robot, args.plot)
        print(f"plot written to {args.plot}")
    return out


if __name__ == "__main__":
    main()
