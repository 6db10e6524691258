"""Reproduce the figures of Nava et al. 2016: classical vs default law, one and two feet."""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from pathlib import Path

from wbc.experiments.balance import BalanceSpec, run_balance

FIGURES = {
    # name: (contacts, amplitude [m], frequency [Hz], simulator, laws, perturbed start)
    # fig1 starts exactly at the equilibrium: the classical law's unstable zero dynamics grow
    # from round-off (‖q̃‖ ≈ 1e-11 rad) at Re λ ≈ 3.8 1/s and lose the robot after ≈ 6.5 s.
    "fig1_one_foot_rest": ("left-foot", 0.0, 0.3, "rigid", ("classical", "default"), False),
    "fig2_one_foot_sinusoid": ("left-foot", 0.05, 0.3, "rigid", ("classical", "default"), False),
    # fig3: the classical law is marginal on two feet; a seeded start shows ‖q̃‖ not converging.
    "fig3_two_feet_rest": ("two-feet", 0.0, 0.35, "rigid", ("classical", "default"), True),
    "fig4_two_feet_sinusoid": (
        "two-feet",
        0.035,
        0.35,
        "frictional",
        ("classical", "default"),
        False,
    ),
    "fig5_lemma2_literal": ("left-foot", 0.005, 0.3, "rigid", ("lemma2", "default"), False),
}


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    parser.add_argument("--seed", type=int, default=1, help="initial perturbation seed")
    parser.add_argument("--viz", action="store_true", help="show each run live in meshcat")
    parser.add_argument("--out", default="figures", help="folder for the PNG files")
    parser.add_argument("--only", default=None, help="comma-separated figure names")
    args = parser.parse_args(argv)
    from wbc.visualization import plot_comparison

    viewer = None
    if args.viz:
        import wbc
        from wbc.visualization import Viewer

        viewer = Viewer(wbc.load_robot("icub"))
        print(f"meshcat viewer: {viewer.url}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    names = args.only.split(",") if args.only else list(FIGURES)
    for name in names:
        contacts, amplitude, frequency, sim, laws, perturbed = FIGURES[name]
        logs = {}
        for law in laws:
            seed = args.seed if perturbed else None
            spec = BalanceSpec(
                contacts=contacts,
                law=law,
                amplitude=amplitude,
                frequency=frequency,
                duration=args.duration,
                sim=sim,
                seed=seed,
            )
            result = run_balance(spec, keep_series=True, viewer=viewer)
            logs[law] = result.series
            status = "bounded" if result.bounded else "not bounded"
            print(f"{name} {law}: {status}, max joint error {result.joint_error_max_rad:.4f} rad")
        path = out / f"{name}.png"
        plot_comparison(logs, path, log_scale=True)
        print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
