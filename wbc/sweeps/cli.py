"""The ``wbc sweep SPEC.toml`` command (registered by :mod:`wbc.cli`)."""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path
from typing import Any

from .spec import CONFIRM_RUNS

#: Real-time factor assumed per worker for the time estimate: conservative (one run of the
#: default two-feet frictional case measured 2.1-2.7 with the compiled kernels on a loaded
#: 2-core machine, ``run_point({"run": 0, "duration": d})`` for d = 0.05 and 1 s).
ESTIMATED_RTF = 1.0
#: Seconds assumed per run for loading the robot and building the controller (0.06-0.18 s
#: measured as above).
SETUP_S = 0.2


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
    sweep.add_argument(
        "--resume",
        action="store_true",
        help="skip the runs already in --out (a CSV; rows are written as they complete)",
    )
    sweep.add_argument(
        "--yes",
        action="store_true",
        help=f"run a sweep of more than {CONFIRM_RUNS} runs (the estimate is printed first)",
    )
    sweep.set_defaults(func=cmd_sweep)
    return sweep


def estimated_seconds(points: list[dict[str, Any]], workers: int) -> float:
    """Wall-clock estimate of running ``points`` on ``workers`` workers [s].

    Simulated time at :data:`ESTIMATED_RTF` per worker, plus :data:`SETUP_S` per run (model
    and controller construction).
    """
    from ..experiments.balance import BalanceSpec

    simulated = sum(float(p.get("duration", BalanceSpec.duration)) for p in points)
    return (simulated / ESTIMATED_RTF + SETUP_S * len(points)) / max(workers, 1)


def _duration_text(seconds: float) -> str:
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def cmd_sweep(args: argparse.Namespace) -> int:
    """Run ``wbc sweep``; 0 when every run finished (bounded or not), 1 if a run raised.

    With ``--out FILE.csv`` each row is appended (and flushed) as its run completes, so a
    stopped sweep keeps its rows and ``--resume`` runs only the missing ones; at the end the
    table is rewritten in run order. A Parquet ``--out`` streams into ``FILE.parquet.csv``.

    Raises:
        ConfigError: A bad spec, a CSV to resume that belongs to another sweep, or more than
            :data:`~wbc.sweeps.spec.CONFIRM_RUNS` runs without ``--yes``.
        InvalidParameter: ``--workers`` < 1, ``--resume`` without ``--out``.
    """
    from ..exceptions import ConfigError, InvalidParameter
    from .analysis import largest_bounded
    from .runner import CsvRows, read_completed, row_columns, run_dask, run_serial, write_table
    from .spec import load_sweep

    spec = load_sweep(args.spec)  # names and ranges checked before anything runs
    for name in ("out", "plot"):
        path = getattr(args, name, None)
        if path:
            from ..visualization.output import check_writable

            check_writable(path)
    if args.workers is not None and args.workers < 1:
        raise InvalidParameter("--workers", args.workers, "must be >= 1")
    if args.threads_per_worker < 1:
        raise InvalidParameter("--threads-per-worker", args.threads_per_worker, "must be >= 1")
    if args.resume and not args.out:
        raise InvalidParameter("--resume", True, "needs --out, the table to resume")
    points = spec.points()
    stream = None
    if args.out:
        out = Path(args.out)
        stream = out if out.suffix == ".csv" else out.with_name(out.name + ".csv")
    done = read_completed(stream, points) if (args.resume and stream is not None) else {}
    todo = [p for p in points if int(p["run"]) not in done]
    workers = 1 if args.serial else (args.workers or os.cpu_count() or 1)
    estimate = _duration_text(estimated_seconds(todo, workers))
    print(
        f"sweep {spec.name!r}: {len(points)} runs over {list(spec.swept) or 'nothing'}"
        + (f", {len(done)} already in {stream}" if args.resume else "")
        + f"; estimated time ≈ {estimate} on {workers} worker(s)"
    )
    if args.dry_run:
        for point in todo:
            print(point)
        return 0
    if len(todo) > CONFIRM_RUNS and not args.yes:
        raise ConfigError(
            f"{len(todo)} runs (≈ {estimate}) are more than {CONFIRM_RUNS}: pass --yes to run "
            "them, or make the sweep smaller",
            str(args.spec),
        )
    progress = not args.no_progress and sys.stderr.isatty()
    writer = CsvRows(stream, row_columns(points), resume=args.resume) if stream else None
    start = time.perf_counter()
    try:
        if args.serial:
            new = run_serial(
                todo, progress=progress, on_row=writer.write if writer is not None else None
            )
        else:
            new = run_dask(
                todo,
                scheduler=args.scheduler,
                n_workers=args.workers,
                threads_per_worker=args.threads_per_worker,
                progress=progress,
                on_row=writer.write if writer is not None else None,
            )
    finally:
        if writer is not None:
            writer.close()
    elapsed = time.perf_counter() - start
    rows = sorted([*done.values(), *new], key=lambda r: int(r["run"]))
    errors = [r for r in rows if r.get("error")]
    bounded = sum(1 for r in rows if r.get("bounded"))
    print(
        f"{len(new)} runs in {elapsed:.1f} s; {len(rows)} in all: {bounded} bounded, "
        f"{len(rows) - bounded - len(errors)} unbounded, {len(errors)} raised"
    )
    for row in errors[:5]:
        print(f"  run {row['run']}: {row['error']}")
    if spec.plot.kind == "largest_bounded" and spec.plot.param and spec.plot.x:
        for entry in largest_bounded(rows, spec.plot.param, by=(*spec.plot.by, spec.plot.x)):
            print(f"  {entry}")
    if args.out:
        print(f"table written to {write_table(rows, args.out)}")
        if stream is not None and stream != Path(args.out):
            stream.unlink()
    if args.plot:
        from .plots import plot_sweep

        print(f"plot written to {plot_sweep(rows, spec.plot, args.plot, title=spec.name)}")
    return 1 if errors else 0
