"""The ``wbc sweep SPEC.toml`` command (registered by :mod:`wbc.cli`)."""

from __future__ import annotations

import argparse
import sys
import time
from typing import Any


def add_sweep_parser(subparsers: Any) -> argparse.ArgumentParser:
    """Add the ``sweep`` command to ``wbc``'s subparsers and return its parser.

    Args:
        subparsers: The object returned by ``parser.add_subparsers()``.
    """
    sweep = subparsers.add_parser(
        "sweep",
        help="run a grid or Monte-Carlo sweep of balancing runs (on Dask distributed)",
        description=(
            "Run every point of a sweep TOML file (format: wbc.sweeps.spec) on a Dask "
            "LocalCluster, an existing scheduler, or serially, and write a table of metrics."
        ),
    )
    sweep.add_argument("spec", help="sweep TOML file")
    sweep.add_argument("--out", default=None, help="results table (.csv, or .parquet)")
    sweep.add_argument("--plot", default=None, help="PNG figure as the spec's [plot] says")
    sweep.add_argument(
        "--scheduler", default=None, help="address of an existing Dask scheduler, tcp://HOST:PORT"
    )
    sweep.add_argument(
        "--workers", type=int, default=None, help="LocalCluster workers (default: CPU count)"
    )
    sweep.add_argument("--threads-per-worker", type=int, default=1)
    sweep.add_argument("--serial", action="store_true", help="run in this process, no Dask")
    sweep.add_argument("--dry-run", action="store_true", help="print the runs and exit")
    sweep.add_argument("--no-progress", action="store_true", help="no progress bar")
    sweep.set_defaults(func=cmd_sweep)
    return sweep


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``wbc sweep``; 0 when every run finished (bounded or not), 1 if a run raised."""
    from ..exceptions import InvalidParameter
    from .analysis import largest_bounded
    from .runner import run_dask, run_serial, write_table
    from .spec import load_sweep

    spec = load_sweep(args.spec)  # names and ranges checked before anything runs
    for name in ("out", "plot"):
        path = getattr(args, name, None)
        if path:
            from ..visualization.output import check_writable

            check_writable(path)
    if args.workers is not None and args.workers < 1:
        raise InvalidParameter("--workers", args.workers, "must be >= 1")
    points = spec.points()
    print(f"sweep {spec.name!r}: {len(points)} runs over {list(spec.swept) or 'nothing'}")
    if args.dry_run:
        for point in points:
            print(point)
        return 0
    progress = not args.no_progress and sys.stderr.isatty()
    start = time.perf_counter()
    if args.serial:
        rows = run_serial(points, progress=progress)
    else:
        rows = run_dask(
            points,
            scheduler=args.scheduler,
            n_workers=args.workers,
            threads_per_worker=args.threads_per_worker,
            progress=progress,
        )
    elapsed = time.perf_counter() - start
    errors = [r for r in rows if r.get("error")]
    bounded = sum(1 for r in rows if r.get("bounded"))
    print(
        f"{len(rows)} runs in {elapsed:.1f} s: {bounded} bounded, "
        f"{len(rows) - bounded - len(errors)} unbounded, {len(errors)} raised"
    )
    for row in errors[:5]:
        print(f"  run {row['run']}: {row['error']}")
    if spec.plot.kind == "largest_bounded" and spec.plot.param and spec.plot.x:
        for entry in largest_bounded(rows, spec.plot.param, by=(*spec.plot.by, spec.plot.x)):
            print(f"  {entry}")
    if args.out:
        print(f"table written to {write_table(rows, args.out)}")
    if args.plot:
        from .plots import plot_sweep

        print(f"plot written to {plot_sweep(rows, spec.plot, args.plot, title=spec.name)}")
    return 1 if errors else 0
