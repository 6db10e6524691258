"""Run the points of a sweep, serially or on a Dask cluster, into rows of metrics.

Each point is run by :func:`run_point`, a pure function of plain data: it builds the
:class:`~wbc.experiments.balance.BalanceSpec` (so per-run values are checked in the worker),
loads the robot, runs the closed loop and returns one flat row. An exception in a run becomes
the row's ``error`` text; the sweep goes on.

Dask (``pip install 'wbc[sweep]'``) is imported only when a Dask run is asked for.
"""

from __future__ import annotations

import csv
import json
import math
import os
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any

from ..exceptions import ChoiceError, ConfigError, MissingDependency
from .spec import SweepSpec, resolve_parameters

#: Columns that depend on the machine and its load, not on the physics.
TIMING_FIELDS = ("tick_median_us", "tick_p999_us", "tick_max_us", "realtime_factor", "wall_s")

#: Metric columns of a row, in order (after ``run``, the swept parameters and ``error``).
METRIC_FIELDS = (
    "bounded",
    "fell",
    "fall_cause",
    "diverged",
    "diverged_at_s",
    "joint_error_stop",
    "joint_error_stop_at_s",
    "com_rms_m",
    "com_max_m",
    "true_com_error_max_m",
    "true_com_error_xy_max_m",
    "joint_error_max_rad",
    "momentum_error_max",
    "foot_slip_max_m",
    "foot_lift_max_m",
    "push_impulse_Ns",
    "qp_not_ok",
    "qp_status_counts",
    "qp_iterations_max",
    "joint_position_margin_min_rad",
    "joint_velocity_ratio_max",
    "duration_s",
    "safety_saturated_ticks",
    "safety_rate_limited_ticks",
    "safety_spikes",
    "safety_stop_reason",
    "safety_stopped_at_s",
    *TIMING_FIELDS,
)


def require_distributed() -> Any:
    """Import and return ``dask.distributed``.

    Raises:
        MissingDependency: Dask distributed is not installed (names the ``sweep`` extra).
    """
    try:
        import dask.distributed as distributed
    except ImportError as err:
        raise MissingDependency("dask[distributed]", "sweep") from err
    return distributed


def run_point(point: Mapping[str, Any]) -> dict[str, Any]:
    """Run one sweep point and return its row; never raises for a bad run.

    Args:
        point: ``{"run": i, parameter: value, ...}`` (sweep parameter names, aliases allowed).

    Returns:
        The point's entries, then ``error`` ("" or ``"ExceptionType: message"``), then the
        :data:`METRIC_FIELDS` (None where the run raised). ``bounded`` is true when the run
        neither fell, diverged nor stopped on the joint error. ``qp_not_ok`` counts ticks
        whose QP status was not "OK";
        ``qp_status_counts`` is a JSON object; ``push_impulse_Ns`` = ‖F‖·duration [N·s].
    """
    from ..experiments.balance import BalanceSpec, run_balance

    row: dict[str, Any] = dict(point)
    row["error"] = ""
    row.update(dict.fromkeys(METRIC_FIELDS))
    start = time.perf_counter()
    try:
        spec = BalanceSpec(**resolve_parameters(point))
        result = run_balance(spec, progress=False)
    except Exception as err:
        row["error"] = f"{type(err).__name__}: {err}"
        row["wall_s"] = time.perf_counter() - start
        return row
    metrics = result.to_json()
    for key in METRIC_FIELDS:
        if key in metrics:
            row[key] = metrics[key]
    counts = dict(sorted(result.qp_status_counts.items()))
    row["qp_status_counts"] = json.dumps(counts)
    row["qp_not_ok"] = int(sum(v for k, v in counts.items() if k != "OK"))
    row["bounded"] = result.bounded
    row["push_impulse_Ns"] = math.hypot(*spec.push_force) * spec.push_duration
    row["wall_s"] = time.perf_counter() - start
    return row


def _error_row(point: Mapping[str, Any], err: BaseException) -> dict[str, Any]:
    row: dict[str, Any] = dict(point)
    row["error"] = f"{type(err).__name__}: {err}"
    row.update(dict.fromkeys(METRIC_FIELDS))
    return row


def run_serial(
    points: Sequence[Mapping[str, Any]],
    *,
    progress: bool = False,
    function: Callable[[Mapping[str, Any]], dict[str, Any]] = run_point,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the points one after the other in this process, in order.

    Args:
        points: From :meth:`SweepSpec.points`.
        progress: Show a tqdm bar (when tqdm is installed).
        function: The run function (default :func:`run_point`).
        on_row: Called with each row as soon as it is complete (e.g. :meth:`CsvRows.write`).
    """
    bar = _bar(progress, len(points))
    rows = []
    for point in points:
        rows.append(function(point))
        if on_row is not None:
            on_row(rows[-1])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return rows


def run_dask(
    points: Sequence[Mapping[str, Any]],
    *,
    client: Any = None,
    scheduler: str | None = None,
    n_workers: int | None = None,
    threads_per_worker: int = 1,
    processes: bool = True,
    progress: bool = False,
    function: Callable[[Mapping[str, Any]], dict[str, Any]] = run_point,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the points on Dask distributed and return the rows in the points' order.

    Uses ``client`` if given, else connects to ``scheduler`` (``"tcp://HOST:PORT"``), else
    starts a ``LocalCluster`` (closed at the end). Tasks are submitted with ``pure=False`` so
    that identical points (e.g. repeated seeds) are all run. A task that fails outside
    :func:`run_point` (a worker that dies) gives a row with its error instead of stopping the
    sweep. A script that calls this with local worker processes needs the usual
    ``if __name__ == "__main__":`` guard (the workers are spawned and re-import ``__main__``).

    Args:
        points: From :meth:`SweepSpec.points`.
        client: An existing ``distributed.Client``.
        scheduler: Address of an existing scheduler.
        n_workers: Workers of the local cluster (default: the CPU count).
        threads_per_worker: Threads per local worker (1: the closed loop is CPU-bound).
        processes: Local workers as processes (True) or threads of this process.
        progress: Show a tqdm bar over completed runs.
        function: The run function (default :func:`run_point`; must be importable by the
            workers).
        on_row: Called in this process with each row as it completes (completion order).

    Raises:
        MissingDependency: Dask distributed is not installed.
    """
    distributed = require_distributed()
    own_cluster = own_client = None
    try:
        if client is None:
            if scheduler is None:
                own_cluster = distributed.LocalCluster(
                    n_workers=n_workers or os.cpu_count() or 1,
                    threads_per_worker=threads_per_worker,
                    processes=processes,
                    dashboard_address=None,
                )
                own_client = distributed.Client(own_cluster)
            else:
                own_client = distributed.Client(scheduler)
            client = own_client
        plain = [dict(p) for p in points]
        futures = client.map(function, plain, pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        rows: list[dict[str, Any] | None] = [None] * len(plain)
        bar = _bar(progress, len(plain))
        for future in distributed.as_completed(futures):
            i = index[future.key]
            try:
                rows[i] = future.result()
            except Exception as err:
                rows[i] = _error_row(plain[i], err)
            if on_row is not None:
                on_row(rows[i])  # type: ignore[arg-type]
            if bar is not None:
                bar.update(1)
            future.release()
        if bar is not None:
            bar.close()
        return [
            r if r is not None else _error_row(p, RuntimeError("lost"))
            for r, p in zip(rows, plain, strict=True)
        ]
    finally:
        if own_client is not None:
            own_client.close()
        if own_cluster is not None:
            own_cluster.close()


def run_sweep(
    spec: SweepSpec,
    *,
    backend: str = "dask",
    progress: bool = False,
    **options: Any,
) -> list[dict[str, Any]]:
    """Run every point of ``spec``.

    Args:
        spec: From :func:`wbc.sweeps.load_sweep`.
        backend: ``"dask"`` (:func:`run_dask`, options passed on) or ``"serial"``.
        progress: Show a progress bar.
        **options: For :func:`run_dask`.

    Raises:
        ChoiceError: Unknown backend.
        MissingDependency: ``backend="dask"`` without Dask installed.
    """
    if backend not in ("dask", "serial"):
        raise ChoiceError("backend", backend, ("dask", "serial"))
    points = spec.points()
    if backend == "serial":
        return run_serial(points, progress=progress)
    return run_dask(points, progress=progress, **options)


def _bar(enabled: bool, total: int) -> Any:
    if not enabled:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, unit="run", desc="sweep")


# ---------------------------------------------------------------------- tables
def columns(rows: Iterable[Mapping[str, Any]]) -> list[str]:
    """Column names in first-seen order over all rows."""
    seen: dict[str, None] = {}
    for row in rows:
        seen.update(dict.fromkeys(row))
    return list(seen)


def row_columns(points: Sequence[Mapping[str, Any]]) -> list[str]:
    """The columns of the rows :func:`run_point` makes from ``points`` (all alike), in order."""
    names = list(dict.fromkeys(k for p in points[:1] for k in p))
    return [*names, "error", *METRIC_FIELDS]


class CsvRows:
    """A CSV that receives the rows of a sweep one by one, each flushed as it is written.

    A sweep stopped at any moment (Ctrl-C, a kill, a crash) keeps every completed row; a
    row cut short by the kill is dropped when the file is opened again with ``resume``.

    Args:
        path: The CSV file.
        names: Its columns (:func:`row_columns`).
        resume: Append to the rows already in ``path`` (see :func:`read_completed`);
            otherwise start a new file.
    """

    def __init__(self, path: str | Path, names: Sequence[str], *, resume: bool = False) -> None:
        self.path = Path(path)
        self.names = list(names)
        append = resume and self.path.is_file() and self.path.stat().st_size > 0
        if append:
            _drop_partial_line(self.path)
        self._handle = self.path.open("a" if append else "w", newline="")
        self._writer = csv.DictWriter(self._handle, fieldnames=self.names)
        if not append:
            self._writer.writeheader()
            self._handle.flush()

    def write(self, row: Mapping[str, Any]) -> None:
        """Append one row and flush it to the operating system."""
        self._writer.writerow({k: _text(row.get(k)) for k in self.names})
        self._handle.flush()

    def close(self) -> None:
        """Close the file."""
        self._handle.close()


def _drop_partial_line(path: Path) -> None:
    """Cut a last line without its line end (a row whose writing was killed)."""
    data = path.read_bytes()
    if data and not data.endswith(b"\n"):
        with path.open("r+b") as handle:
            handle.truncate(data.rfind(b"\n") + 1)


def read_completed(
    path: str | Path, points: Sequence[Mapping[str, Any]]
) -> dict[int, dict[str, Any]]:
    """The rows of an interrupted sweep's CSV, by run index, checked against ``points``.

    Raises:
        ConfigError: The CSV's columns are not this sweep's, or a row's parameters differ
            from its point's (the CSV belongs to another sweep).
    """
    path = Path(path)
    names = row_columns(points)
    if not path.is_file():
        return {}
    _drop_partial_line(path)
    by_run = {int(p["run"]): p for p in points}
    done: dict[int, dict[str, Any]] = {}
    with path.open(newline="") as handle:
        reader = csv.DictReader(handle)
        if reader.fieldnames is None:
            return {}
        if list(reader.fieldnames) != names:
            raise ConfigError(
                f"its columns {list(reader.fieldnames)} are not this sweep's {names}: "
                "it was written by another sweep",
                str(path),
            )
        for number, raw in enumerate(reader, start=2):
            point = by_run.get(_parse(raw["run"]))
            if point is None or any(raw[k] != _text(point[k]) for k in point):
                raise ConfigError(
                    f"row {raw['run']!r} does not match this sweep's point of that index",
                    f"{path}:{number}",
                )
            done.setdefault(int(point["run"]), {k: _parse(v) for k, v in raw.items()})
    return done


def _text(value: Any) -> str:
    """The CSV cell of a value, as :func:`write_table` writes it."""
    cell = _cell(value)
    return "" if cell is None else str(cell)


def write_table(rows: Sequence[Mapping[str, Any]], path: str | Path) -> Path:
    """Write the rows as CSV, or as Parquet when ``path`` ends in ``.parquet`` (pyarrow).

    Vector values (tuples, lists) are written as JSON text; None as an empty cell. The file
    is written next to ``path`` and then moved onto it, so that a stop while writing
    never leaves half a table.

    Raises:
        MissingDependency: A ``.parquet`` path without pyarrow.
    """
    path = Path(path)
    names = columns(rows)
    flat = [{k: _cell(row.get(k)) for k in names} for row in rows]
    if path.suffix == ".parquet":
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError as err:
            raise MissingDependency("pyarrow", "sweep") from err
        pq.write_table(pa.Table.from_pylist(flat), path)
        return path
    partial = path.with_name(path.name + ".writing")
    with partial.open("w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=names)
        writer.writeheader()
        for row in flat:
            writer.writerow({k: "" if v is None else v for k, v in row.items()})
    os.replace(partial, path)
    return path


def _cell(value: Any) -> Any:
    if isinstance(value, tuple | list | dict):
        return json.dumps(list(value) if isinstance(value, tuple) else value)
    return value


def read_table(path: str | Path) -> list[dict[str, Any]]:
    """Read a table written by :func:`write_table` (CSV cells parsed back to numbers/bools)."""
    path = Path(path)
    if path.suffix == ".parquet":
        try:
            import pyarrow.parquet as pq
        except ImportError as err:
            raise MissingDependency("pyarrow", "sweep") from err
        return list(pq.read_table(path).to_pylist())
    with path.open(newline="") as handle:
        return [{k: _parse(v) for k, v in row.items()} for row in csv.DictReader(handle)]


def _parse(text: str) -> Any:
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    if text[:1] in "[{":
        try:
            return json.loads(text)
        except json.JSONDecodeError:
            return text
    return text
