"""Sweep specifications: a TOML file that expands into a list of balancing runs.

Format (every table but ``[base]`` is optional)::

    [sweep]                  # metadata
    name = "stability-region"
    description = "largest bounded CoM amplitude vs frequency"

    [base]                   # BalanceSpec fields shared by every run
    robot = "icub"
    contacts = "two-feet"
    duration = 2.0
    sim = "frictional"

    [grid]                   # cartesian product, last key varying fastest
    law = ["default", "classical"]
    amplitude = { linspace = [0.01, 0.05, 5] }   # start, stop, count (count >= 1)
    frequency = { range = [0.2, 1.0, 0.2] }      # start, stop (exclusive), step
    push_impulse_y = [5.0, 10.0]

    [random]                 # Monte-Carlo: n samples, drawn once and crossed with the grid
    n = 8
    seed = 1
    mass_error = { uniform = [-0.1, 0.1] }       # also normal = [mean, std],
    seed_run = { integers = [0, 1000] }          # loguniform = [low, high], integers = [low,
                                                 # high) and choice = [a, b, ...]

    [plot]                   # what ``--plot`` draws (see wbc.sweeps.plots)
    kind = "largest_bounded" # or "metric"
    param = "amplitude"      # largest_bounded: the value maximized
    x = "frequency"
    by = ["law"]

Parameters are :class:`~wbc.experiments.balance.BalanceSpec` field names, plus the scalar
aliases of its vector fields: ``push_force_x|y|z`` [N], ``push_impulse_x|y|z`` [N·s]
(force = impulse / push_duration), ``com_error_x|y|z`` [m], and ``seed_run`` (an alias of
``seed``, handy as a random integer). The number of runs is
len(grid product) × n (n = 1 without ``[random]``).

The names, the ``[base]`` values, the ranges, the distributions and the plot are checked here,
before anything is scheduled (also for ``--dry-run``), through :mod:`wbc.validation`: an
unknown parameter, a non-number or non-finite bound, an empty range or a count above
:data:`MAX_RUNS` raises :class:`~wbc.exceptions.ConfigError` naming the file, the table and
the key. The values in ``[grid]`` lists and the random draws are checked when each run is
built, inside the worker, so that one bad point becomes an error in its row and not the end of
the sweep.

Size: a sweep has at most :data:`MAX_RUNS` runs (10⁶: the points are held in memory). The
command line asks for ``--yes`` above :data:`CONFIRM_RUNS` runs, after printing the estimated
time.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import (
    ChoiceError,
    ConfigError,
    WbcError,
    require_number,
    require_positive,
)
from ..validation import Table, check_integer, check_number, read_toml

#: Scalar aliases of vector BalanceSpec fields: alias -> (field, component).
VECTOR_ALIASES: dict[str, tuple[str, int]] = {
    f"{field}_{axis}": (field, i)
    for field in ("push_force", "push_impulse", "com_error")
    for i, axis in enumerate("xyz")
}
DISTRIBUTIONS = ("choice", "integers", "loguniform", "normal", "uniform")
GRID_FORMS = ("linspace", "range")
PLOT_KINDS = ("largest_bounded", "metric")
TABLES = ("base", "grid", "plot", "random", "sweep")
#: Largest number of runs a sweep may have (its points are held in memory).
MAX_RUNS = 1_000_000
#: Above this many runs, ``wbc sweep`` needs ``--yes`` (after showing the estimated time).
CONFIRM_RUNS = 1_000
_INT64 = 2**63 - 1


def balance_fields() -> tuple[str, ...]:
    """The BalanceSpec field names (imported lazily: this module stays light)."""
    from ..experiments.balance import BalanceSpec

    return tuple(f.name for f in fields(BalanceSpec))


def parameter_names() -> tuple[str, ...]:
    """Every name a sweep may set: BalanceSpec fields, vector aliases and ``seed_run``."""
    return (*balance_fields(), *VECTOR_ALIASES, "seed_run")


@dataclass(frozen=True)
class PlotSpec:
    """What ``wbc sweep --plot`` draws.

    Attributes:
        kind: ``"metric"`` (``y`` against ``x``, a line per ``by`` group) or
            ``"largest_bounded"`` (largest bounded ``param`` against ``x``, a line per group).
        x: Parameter on the horizontal axis.
        y: Metric column for ``kind="metric"``.
        param: Parameter maximized for ``kind="largest_bounded"``.
        by: Parameters that split the lines.
    """

    kind: str = "metric"
    x: str | None = None
    y: str = "com_max_m"
    param: str | None = None
    by: tuple[str, ...] = ()


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, name-checked sweep.

    Attributes:
        base: Parameters shared by every run.
        grid: Parameter -> non-empty list of values (cartesian product).
        random: Parameter -> distribution table, e.g. ``{"uniform": [0, 1]}``.
        n: Number of Monte-Carlo samples (1 without ``random``).
        seed: Seed of the Monte-Carlo draws.
        name: Sweep name.
        description: One line.
        plot: Plot description.
    """

    base: Mapping[str, Any] = field(default_factory=dict)
    grid: Mapping[str, list[Any]] = field(default_factory=dict)
    random: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    n: int = 1
    seed: int = 0
    name: str = "sweep"
    description: str = ""
    plot: PlotSpec = field(default_factory=PlotSpec)

    @property
    def swept(self) -> tuple[str, ...]:
        """The parameters that vary: grid keys then random keys."""
        return (*self.grid, *self.random)

    def __len__(self) -> int:
        return math.prod(len(v) for v in self.grid.values()) * self.n

    def points(self) -> list[dict[str, Any]]:
        """Every run, as ``{"run": i, **base, **grid point, **random sample}``.

        The random samples are drawn once (seeded by :attr:`seed`) and crossed with every
        grid point, so that grid points are compared on the same samples.
        """
        samples = self.samples()
        keys = list(self.grid)
        out = []
        for values in itertools.product(*(self.grid[k] for k in keys)):
            for sample in samples:
                out.append({**self.base, **dict(zip(keys, values, strict=True)), **sample})
        return [{"run": i, **p} for i, p in enumerate(out)]

    def samples(self) -> list[dict[str, Any]]:
        """The n Monte-Carlo samples (n empty dicts without ``random``)."""
        rng = np.random.default_rng(self.seed)
        columns = {k: _draw(rng, k, dist, self.n) for k, dist in self.random.items()}
        return [{k: col[i] for k, col in columns.items()} for i in range(self.n)]


def load_sweep(path: str | Path) -> SweepSpec:
    """Read and check a sweep TOML file.

    Raises:
        ConfigError: Unreadable or non-UTF-8 file, bad TOML, unknown table or parameter, a
            value of the wrong type, an empty or too large range (naming file, line and key).
    """
    return parse_sweep(read_toml(path))


def parse_sweep(table: Mapping[str, Any] | Table) -> SweepSpec:
    """Check a sweep table (the TOML layout of the module docstring) and build the spec.

    Raises:
        ConfigError: Unknown table or parameter (the message lists the valid ones), a bound
            that is not a finite number, a range that is empty or has more than
            :data:`MAX_RUNS` values, a malformed distribution, a bad ``[base]`` value, or a
            parameter both in grid and random.
    """
    doc = table if isinstance(table, Table) else Table(table)
    for name in doc:
        if name not in TABLES:
            raise doc.fail(name, f"unknown table [{name}]; valid tables: {list(TABLES)}")
    names = parameter_names()
    base_in, grid_in, random_in, meta = (doc.table(t) for t in ("base", "grid", "random", "sweep"))
    for section in (base_in, grid_in, random_in):
        for key in section:
            if key not in names and not (section is random_in and key in ("n", "seed")):
                raise section.fail(
                    key, f"unknown parameter {key!r}; valid parameters: {sorted(names)}"
                )
    distributions = [k for k in random_in if k not in ("n", "seed")]
    if distributions and "n" not in random_in:
        raise random_in.fail("n", "[random] needs n, the number of samples")
    n = random_in.integer("n", 1, low=1, high=MAX_RUNS)
    seed = random_in.integer("seed", 0, low=0, high=_INT64)
    both = sorted(set(grid_in) & set(distributions))
    if both:
        raise grid_in.fail(both[0], f"parameter(s) {both} are both in [grid] and [random]")
    base = dict(base_in.data)
    grid = {key: _grid_values(grid_in, key) for key in grid_in}
    random = {key: _check_distribution(random_in, key) for key in distributions}
    runs = math.prod(len(v) for v in grid.values()) * n
    if runs > MAX_RUNS:
        raise doc.fail(None, f"{runs} runs: a sweep has at most {MAX_RUNS}")
    first_sample = SweepSpec(random=random, n=1, seed=seed).samples()[0]
    _check_base(base_in, {**base, **{k: v[0] for k, v in grid.items()}, **first_sample})
    meta.check_keys(("name", "description"))
    spec = SweepSpec(
        base=base,
        grid=grid,
        random=random,
        n=n,
        seed=seed,
        name=meta.string("name", "sweep"),
        description=meta.string("description", ""),
    )
    return _with_plot(spec, doc.table("plot"))


def _check_base(base: Table, first: Mapping[str, Any]) -> None:
    """The ``[base]`` values make a valid BalanceSpec (checked once, not in every run).

    A value refused with the defaults of the other fields may be valid with the swept ones
    (a frequency with a smaller swept ``dt``): it is refused only if the sweep's first point
    ``first`` (base, first grid values, first sample) fails as well.
    """
    from ..experiments.balance import BalanceSpec

    try:
        BalanceSpec(**resolve_parameters(base.data))
        return
    except WbcError as err:
        error: Exception = err
    except TypeError as err:  # a value of a type BalanceSpec cannot even compare
        error = err
    try:
        BalanceSpec(**resolve_parameters(first))
    except (WbcError, TypeError):
        key = error.option if isinstance(error, ChoiceError) else getattr(error, "name", None)
        key = key if isinstance(key, str) and key in base else None
        raise base.fail(key, str(error)) from error


def _grid_values(grid: Table, key: str) -> list[Any]:
    value = grid.raw(key)
    if isinstance(value, Mapping):
        if len(value) != 1 or next(iter(value)) not in GRID_FORMS:
            raise grid.error(key, f"a list or a one-key table, one of {list(GRID_FORMS)}", value)
        form, args = next(iter(value.items()))
        if not (isinstance(args, list) and len(args) == 3):
            raise grid.error(key, f"{form} = [3 numbers]", args)
        if form == "linspace":
            start, stop = (check_number(a, grid, key) for a in args[:2])
            count = check_integer(args[2], grid, key, low=1, high=MAX_RUNS)
            values = [float(x) for x in np.linspace(start, stop, count)]
        else:
            start, stop, step = (check_number(a, grid, key) for a in args)
            if step == 0:
                raise grid.error(key, "a range step other than 0", args)
            steps = (stop - start) / step
            if not math.isfinite(steps) or steps > MAX_RUNS:
                raise grid.error(key, f"a range of at most {MAX_RUNS} values", args)
            count = math.ceil(steps - 1e-9)
            values = [start + i * step for i in range(max(count, 0))]
    elif isinstance(value, list):
        values = list(value)
    else:
        raise grid.error(key, "a list of values or a linspace/range table", value)
    if not values:
        raise grid.fail(key, f"empty range for parameter {key!r}")
    return values


def _check_distribution(random: Table, key: str) -> Mapping[str, Any]:
    value = random.raw(key)
    if not (isinstance(value, Mapping) and len(value) == 1):
        raise random.error(key, f"a one-key table, one of {list(DISTRIBUTIONS)}", value)
    kind, args = next(iter(value.items()))
    if kind not in DISTRIBUTIONS:
        raise random.fail(
            key, f"unknown distribution {kind!r}; choose one of {list(DISTRIBUTIONS)}"
        )
    if not isinstance(args, list) or not args:
        raise random.fail(key, f"empty range for parameter {key!r}: {kind} = {args!r}")
    if kind == "choice":
        return {kind: list(args)}
    if len(args) != 2:
        raise random.error(key, f"{kind} = [2 numbers]", args)
    if kind == "integers":
        first, last = (check_integer(a, random, key, low=-_INT64, high=_INT64) for a in args)
        if not last > first:
            raise random.fail(
                key, f"empty range for parameter {key!r}: integers [{first}, {last})"
            )
        return {kind: [first, last]}
    low, high = (check_number(a, random, key) for a in args)
    if kind == "normal":
        if high < 0:
            raise random.fail(key, f"normal std {high} must be >= 0")
    elif high < low or (kind == "loguniform" and low <= 0):
        raise random.fail(key, f"empty range for parameter {key!r}: {kind} = {args!r}")
    elif kind == "uniform" and not math.isfinite(high - low):
        raise random.error(key, "uniform bounds less than 1.8e308 apart", args)
    return {kind: [args[0], args[1]]}


def _draw(rng: np.random.Generator, key: str, dist: Mapping[str, Any], n: int) -> list[Any]:
    kind, args = next(iter(dist.items()))
    if kind == "choice":
        return [args[i] for i in rng.integers(0, len(args), n)]
    if kind == "integers":
        return [int(x) for x in rng.integers(int(args[0]), int(args[1]), n)]
    low, high = float(args[0]), float(args[1])
    if kind == "uniform":
        values = rng.uniform(low, high, n)
    elif kind == "loguniform":
        values = np.exp(rng.uniform(math.log(low), math.log(high), n))
    else:
        values = rng.normal(low, high, n)
    return [float(x) for x in values]


def _with_plot(spec: SweepSpec, table: Table) -> SweepSpec:
    from dataclasses import replace

    table.check_keys(("kind", "x", "y", "param", "by"))
    kind = table.string("kind", "metric", choices=PLOT_KINDS)
    swept = spec.swept
    by_value = table.raw("by", [])
    by = (table.string("by"),) if isinstance(by_value, str) else table.strings("by", ())
    x = table.string("x", swept[0] if swept else "") or None
    param = table.string("param", "") or None
    if kind == "largest_bounded" and param is None:
        raise table.fail("param", "largest_bounded needs param")
    for key, value in (("x", x), ("param", param), *(("by", b) for b in by)):
        if value is not None and value not in swept:
            raise table.fail(
                key, f"{key}={value!r} is not a swept parameter; swept: {list(swept)}"
            )
    return replace(
        spec,
        plot=PlotSpec(kind=kind, x=x, y=table.string("y", "com_max_m"), param=param, by=by),
    )


def resolve_parameters(point: Mapping[str, Any]) -> dict[str, Any]:
    """BalanceSpec keyword arguments from a run's parameters (aliases folded in).

    ``push_impulse_*`` [N·s] becomes a force impulse / push_duration [N]; ``*_x|y|z``
    components override the matching entries of the vector field; ``seed_run`` sets ``seed``.
    The values are not checked here (BalanceSpec does it), except the push impulse and
    duration that are divided here.

    Raises:
        ConfigError: An unknown parameter name.
        InvalidParameter: A push impulse or duration that is not a number.
    """
    from ..experiments.balance import BalanceSpec

    names = set(parameter_names())
    kwargs: dict[str, Any] = {}
    components: dict[str, dict[int, Any]] = {}
    for key, value in point.items():
        if key == "run":
            continue
        if key not in names:
            raise ConfigError(f"unknown parameter {key!r}; valid parameters: {sorted(names)}")
        if key in VECTOR_ALIASES:
            vec, i = VECTOR_ALIASES[key]
            components.setdefault(vec, {})[i] = value
        elif key == "seed_run":
            kwargs["seed"] = value
        else:
            kwargs[key] = value
    if "push_impulse" in components:
        duration = require_positive(
            "push_duration", kwargs.get("push_duration", BalanceSpec.push_duration)
        )
        force = components.setdefault("push_force", {})
        for i, impulse in components.pop("push_impulse").items():
            force[i] = require_number(f"push_impulse_{'xyz'[i]}", impulse) / duration
    for vec, comps in components.items():
        current = list(kwargs.get(vec, getattr(BalanceSpec, vec)))
        for i, value in comps.items():
            current[i] = value
        kwargs[vec] = tuple(current)
    return kwargs
