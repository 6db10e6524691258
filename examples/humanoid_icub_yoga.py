"""iCub's YOGA++: CoM over one sole, lift the other foot, yoga postures, land it, both sides."""

from __future__ import annotations

import argparse
import json
from collections.abc import Sequence

from wbc.behaviors import SIDES
from wbc.experiments import run_yoga


def main(argv: Sequence[str] | None = None) -> int:
    """Run YOGA++ on iCub in the frictional simulator and print its JSON summary."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--duration", type=float, default=None, help="cap on simulated time [s]")
    parser.add_argument("--seed", type=int, default=None, help="perturb the initial state")
    parser.add_argument("--side", choices=SIDES, default="both")
    parser.add_argument("--postures", type=int, default=None, help="only the first N postures")
    parser.add_argument("--viz", action="store_true", help="show the run in meshcat")
    args = parser.parse_args(argv)
    viewer = None
    robot: object = "icub"
    if args.viz:
        from wbc.model import load_robot
        from wbc.visualization import Viewer

        robot = load_robot("icub")
        viewer = Viewer(robot)
        print(f"meshcat viewer: {viewer.url}")
    result = run_yoga(
        robot,  # type: ignore[arg-type]
        side=args.side,
        duration=args.duration,
        seed=args.seed,
        postures=args.postures,
        viewer=viewer,
    )
    summary = result.to_json()
    print(json.dumps({k: v for k, v in summary.items() if k != "phases"}, indent=2))
    for phase in summary["phases"]:
        end = phase["end_s"]
        print(f"  {phase['start_s']:7.3f} .. {end:7.3f} s  {phase['name']}")
    if viewer is not None:
        viewer.close()
    return 0 if result.completed else 1


if __name__ == "__main__":
    raise SystemExit(main())
