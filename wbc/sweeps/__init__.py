"""Sweeps and robustness maps: many closed-loop balancing runs, serially or on Dask.

A sweep is a TOML file (format in :mod:`wbc.sweeps.spec`) that expands into runs of
:func:`wbc.experiments.balance.run_balance`; :func:`run_sweep` runs them (Dask distributed,
optional: ``pip install 'wbc[sweep]'``) into rows of metrics, :func:`write_table` saves them and
:func:`largest_bounded` reduces them to robustness limits. Importing this package does not
import Dask.
"""

from .analysis import largest_bounded
from .runner import (
    METRIC_FIELDS,
    TIMING_FIELDS,
    CsvRows,
    MissingDependency,
    read_completed,
    read_table,
    row_columns,
    run_dask,
    run_point,
    run_serial,
    run_sweep,
    write_table,
)
from .spec import (
    CONFIRM_RUNS,
    MAX_RUNS,
    PlotSpec,
    SweepSpec,
    load_sweep,
    parse_sweep,
    resolve_parameters,
)

__all__ = [
    "CONFIRM_RUNS",
    "MAX_RUNS",
    "METRIC_FIELDS",
    "TIMING_FIELDS",
    "CsvRows",
    "MissingDependency",
    "PlotSpec",
    "SweepSpec",
    "largest_bounded",
    "load_sweep",
    "parse_sweep",
    "read_completed",
    "read_table",
    "resolve_parameters",
    "row_columns",
    "run_dask",
    "run_point",
    "run_serial",
    "run_sweep",
    "write_table",
]
