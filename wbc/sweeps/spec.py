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

Only the names and the ranges are checked here, before anything is scheduled: an unknown
parameter or an empty range raises :class:`~wbc.exceptions.ConfigError` naming it. The values
of each run are checked when the run is built, inside the worker, so that one bad point
becomes an error in its row and not the end of the sweep.
"""

from __future__ import annotations

import itertools
import math
import sys
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ConfigError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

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
        ConfigError: Unreadable file, bad TOML, unknown table or parameter, empty range.
    """
    try:
        table = tomllib.loads(Path(path).read_text())
    except (OSError, tomllib.TOMLDecodeError) as err:
        raise ConfigError(str(err), where=str(path)) from err
    try:
        return parse_sweep(table)
    except ConfigError as err:
        raise ConfigError(str(err), where=str(path)) from err


def parse_sweep(table: Mapping[str, Any]) -> SweepSpec:
    """Check a sweep table (the TOML layout of the module docstring) and build the spec.

    Raises:
        ConfigError: Unknown table or parameter (the message lists the valid ones), a range
            that is empty, a malformed distribution, or a parameter both in grid and random.
    """
    unknown = sorted(set(table) - set(TABLES))
    if unknown:
        raise ConfigError(f"unknown table(s) {unknown}; valid tables: {list(TABLES)}")
    names = parameter_names()
    base = dict(_table(table, "base"))
    grid_in = _table(table, "grid")
    random_in = dict(_table(table, "random"))
    n = random_in.pop("n", 1 if not random_in else None)
    seed = random_in.pop("seed", 0)
    for section, keys in (("base", base), ("grid", grid_in), ("random", random_in)):
        for key in keys:
            if key not in names:
                raise ConfigError(
                    f"unknown parameter {key!r}; valid parameters: {sorted(names)}",
                    where=f"[{section}]",
                )
    if random_in and n is None:
        raise ConfigError("[random] needs n, the number of samples", where="[random].n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ConfigError(f"n={n!r} must be an integer >= 1 (empty range)", where="[random].n")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError(f"seed={seed!r} must be an integer >= 0", where="[random].seed")
    both = sorted(set(grid_in) & set(random_in))
    if both:
        raise ConfigError(f"parameter(s) {both} are both in [grid] and [random]")
    grid = {key: _grid_values(key, value) for key, value in grid_in.items()}
    random = {key: _check_distribution(key, value) for key, value in random_in.items()}
    meta = _table(table, "sweep")
    spec = SweepSpec(
        base=base,
        grid=grid,
        random=random,
        n=int(n),
        seed=int(seed),
        name=str(meta.get("name", "sweep")),
        description=str(meta.get("description", "")),
    )
    return _with_plot(spec, _table(table, "plot"))


def _table(table: Mapping[str, Any], key: str) -> Mapping[str, Any]:
    value = table.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"[{key}] must be a table, got {type(value).__name__}", where=key)
    return value


def _grid_values(key: str, value: Any) -> list[Any]:
    where = f"[grid].{key}"
    if isinstance(value, Mapping):
        if len(value) != 1 or next(iter(value)) not in GRID_FORMS:
            raise ConfigError(
                f"a grid table must be one of {list(GRID_FORMS)}, got {dict(value)}", where
            )
        form, args = next(iter(value.items()))
        if not (isinstance(args, Sequence) and len(args) == 3):
            raise ConfigError(f"{form} needs 3 numbers, got {args!r}", where)
        if form == "linspace":
            start, stop, count = args
            if isinstance(count, bool) or not isinstance(count, int) or count < 1:
                raise ConfigError(f"linspace count {count!r} gives an empty range", where)
            values = [float(x) for x in np.linspace(float(start), float(stop), count)]
        else:
            start, stop, step = (float(x) for x in args)
            if step == 0 or not math.isfinite(step):
                raise ConfigError(f"range step {step!r} must be finite and non-zero", where)
            count = math.ceil((stop - start) / step - 1e-9)
            values = [start + i * step for i in range(max(count, 0))]
    elif isinstance(value, list):
        values = list(value)
    else:
        raise ConfigError(
            f"grid values must be a list or a linspace/range table: {value!r}", where
        )
    if not values:
        raise ConfigError(f"empty range for parameter {key!r}", where)
    return values


def _check_distribution(key: str, value: Any) -> Mapping[str, Any]:
    where = f"[random].{key}"
    if not (isinstance(value, Mapping) and len(value) == 1):
        raise ConfigError(
            f"a distribution is a one-key table, one of {list(DISTRIBUTIONS)}: {value!r}", where
        )
    kind, args = next(iter(value.items()))
    if kind not in DISTRIBUTIONS:
        raise ConfigError(
            f"unknown distribution {kind!r}; choose one of {list(DISTRIBUTIONS)}", where
        )
    if not isinstance(args, list) or not args:
        raise ConfigError(f"empty range for parameter {key!r}: {kind} = {args!r}", where)
    if kind == "choice":
        return {kind: list(args)}
    if len(args) != 2 or not all(
        isinstance(a, int | float) and not isinstance(a, bool) for a in args
    ):
        raise ConfigError(f"{kind} needs 2 numbers, got {args!r}", where)
    low, high = float(args[0]), float(args[1])
    if kind == "normal":
        if high < 0:
            raise ConfigError(f"normal std {high} must be >= 0", where)
    elif kind == "integers" and not high > low:
        raise ConfigError(f"empty range for parameter {key!r}: integers [{low}, {high})", where)
    elif high < low or (kind == "loguniform" and low <= 0):
        raise ConfigError(f"empty range for parameter {key!r}: {kind} = {args!r}", where)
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


def _with_plot(spec: SweepSpec, table: Mapping[str, Any]) -> SweepSpec:
    from dataclasses import replace

    allowed = {"kind", "x", "y", "param", "by"}
    extra = sorted(set(table) - allowed)
    if extra:
        raise ConfigError(f"unknown key(s) {extra}; valid keys: {sorted(allowed)}", "[plot]")
    kind = table.get("kind", "metric")
    if kind not in PLOT_KINDS:
        raise ConfigError(f"kind={kind!r}; choose one of {list(PLOT_KINDS)}", "[plot].kind")
    swept = spec.swept
    by = table.get("by", [])
    by = (by,) if isinstance(by, str) else tuple(by)
    x = table.get("x", swept[0] if swept else None)
    param = table.get("param")
    if kind == "largest_bounded" and param is None:
        raise ConfigError("largest_bounded needs param", "[plot].param")
    for key, value in (("x", x), ("param", param), *(("by", b) for b in by)):
        if value is not None and value not in swept:
            raise ConfigError(
                f"{key}={value!r} is not a swept parameter; swept: {list(swept)}", f"[plot].{key}"
            )
    return replace(
        spec,
        plot=PlotSpec(kind=kind, x=x, y=str(table.get("y", "com_max_m")), param=param, by=by),
    )


def resolve_parameters(point: Mapping[str, Any]) -> dict[str, Any]:
    """BalanceSpec keyword arguments from a run's parameters (aliases folded in).

    ``push_impulse_*`` [N·s] becomes a force impulse / push_duration [N]; ``*_x|y|z``
    components override the matching entries of the vector field; ``seed_run`` sets ``seed``.
    The values are not checked here (BalanceSpec does it).

    Raises:
        ConfigError: An unknown parameter name.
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
        duration = kwargs.get("push_duration", BalanceSpec.push_duration)
        force = components.setdefault("push_force", {})
        for i, impulse in components.pop("push_impulse").items():
            force[i] = float(impulse) / float(duration)
    for vec, comps in components.items():
        current = list(kwargs.get(vec, getattr(BalanceSpec, vec)))
        for i, value in comps.items():
            current[i] = value
        kwargs[vec] = tuple(current)
    return kwargs
