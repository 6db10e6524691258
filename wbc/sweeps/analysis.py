"""Reduce a sweep's table: the largest value of a parameter that stays bounded, per group."""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from typing import Any

from ..exceptions import ConfigError


def _records(table: Any) -> list[Mapping[str, Any]]:
    if hasattr(table, "to_dict"):  # a pandas DataFrame
        return list(table.to_dict("records"))
    return list(table)


def largest_bounded(
    table: Iterable[Mapping[str, Any]] | Any,
    param: str,
    by: Sequence[str] = (),
    bounded: str = "bounded",
) -> list[dict[str, Any]]:
    """The largest value of ``param`` up to which every run is bounded, per group.

    Within a group (equal values of the ``by`` columns) the values of ``param`` are sorted;
    a value is *bounded* when every run at that value is (several runs share a value in a
    Monte-Carlo sweep). ``largest_bounded`` is the last value of the bounded prefix, so an
    isolated bounded value above a failure does not count; rows with a non-empty ``error``
    are left out and counted.

    Args:
        table: Rows (dicts, e.g. from :func:`wbc.sweeps.read_table`) or a pandas DataFrame.
        param: The parameter to maximize, e.g. ``"amplitude"`` [m] or ``"push_impulse_y"``
            [N·s].
        by: Columns that define the groups, e.g. ``["law", "frequency"]``.
        bounded: Column holding the per-run verdict.

    Returns:
        One dict per group, sorted by group: the ``by`` values, ``largest_bounded`` (None if
        the smallest value already fails), ``smallest_unbounded`` (None if none fails),
        ``n_values`` tested, ``n_runs`` and ``n_errors``.

    Raises:
        ConfigError: ``param`` or a ``by`` column is not in the table.
    """
    rows = _records(table)
    if rows:
        for name in (param, *by):
            if name not in rows[0]:
                raise ConfigError(f"column {name!r} not in the table; columns: {list(rows[0])}")
    groups: dict[tuple[Any, ...], dict[Any, list[bool]]] = {}
    errors: dict[tuple[Any, ...], int] = {}
    for row in rows:
        key = tuple(row[b] for b in by)
        errors.setdefault(key, 0)
        values = groups.setdefault(key, {})
        if row.get("error"):
            errors[key] += 1
            continue
        values.setdefault(row[param], []).append(bool(row[bounded]))
    out = []
    for key in sorted(groups, key=lambda k: tuple(map(str, k))):
        verdicts = groups[key]
        best = worst = None
        for value in sorted(verdicts):
            if all(verdicts[value]):
                best = value
            else:
                worst = value
                break
        entry: dict[str, Any] = dict(zip(by, key, strict=True))
        entry.update(
            largest_bounded=best,
            smallest_unbounded=worst,
            n_values=len(verdicts),
            n_runs=sum(len(v) for v in verdicts.values()),
            n_errors=errors[key],
        )
        out.append(entry)
    return out
