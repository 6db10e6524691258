"""One validation layer for every TOML file and spec that ``wbc`` reads.

The robot registry (``robots/*.toml``), gain files, sweep specs and simulation files are all
read with :func:`read_toml` and checked through a :class:`Table`, a read-only view of one
table that knows where it comes from (file, line, key path). Every check raises
:class:`~wbc.exceptions.ConfigError` whose ``where`` names the file and line, whose ``key``
names the key, and whose message says what was expected and what was found::

    robots/icub.toml:49: [contacts.l_sole] friction: expected a number, got 'high'

Why one small module and not pydantic or msgspec (both well kept, both on the registry):
they validate the parsed dictionary, so neither knows the file's line numbers; neither
evaluates the arithmetic expressions the simulation files allow as numbers; a gain that is a
number, a diagonal or a matrix, and a posture table keyed by joint groups, are custom types in
either; and pydantic's default (lax) mode takes ``true`` or ``"1.5"`` for a number, which is
one of the bad inputs this layer exists to refuse (both have a strict mode, but then every
model must opt in). Their errors would have to be translated into the one exception tree
anyway, and each would add a compiled dependency to do what a few typed accessors do here.
The accessors are tested once (``tests/test_validation.py``) and used by every reader.

Conventions: a *missing* key takes the accessor's ``default`` (or is a ConfigError when there
is none); a present key of the wrong type is always an error, never coerced (``5`` is not a
list, ``"5"`` is not a number, ``true`` is not a number).
"""

from __future__ import annotations

import math
import re
import sys
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ConfigError, _short

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - exercised on 3.10 only
    import tomli as tomllib

__all__ = ["MISSING", "Table", "read_toml"]


class _Missing:
    def __repr__(self) -> str:
        return "MISSING"


#: Default of the accessors meaning "the key is required".
MISSING: Any = _Missing()

_HEADER = re.compile(r"^\s*(\[\[?)\s*([A-Za-z0-9_.\-\" ]+?)\s*\]\]?")
_KEY = re.compile(r"^\s*([A-Za-z0-9_\-]+|\"[^\"]*\")\s*=")


def _line_of(text: str, header: str, key: str, occurrence: int = 0) -> int | None:
    """1-based line of ``key = ...`` in the ``occurrence``-th ``[header]`` of TOML ``text``."""
    current, seen = "", (0 if header == "" else -1)  # the root table has no header line
    for number, line in enumerate(text.splitlines(), start=1):
        match = _HEADER.match(line)
        if match:
            current = match.group(2).replace('"', "").replace(" ", "")
            if current == header:
                seen += 1
            continue
        match = _KEY.match(line)
        if match and current == header and seen == occurrence and match.group(1).strip('"') == key:
            return number
    return None


def read_toml(path: str | Path) -> Table:
    """Read a TOML file as a :class:`Table` (the document's root table).

    Raises:
        ConfigError: The file cannot be read, is not UTF-8, or is not valid TOML (the message
            names the file; TOML errors also give the line).
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as err:
        raise ConfigError(f"cannot read the file: {err.strerror or err}", str(p)) from err
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as err:
        line = raw[: err.start].count(b"\n") + 1
        raise ConfigError(f"not UTF-8 text (byte {err.start})", f"{p}:{line}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ConfigError(f"invalid TOML: {err}", str(p)) from None
    return Table(data, file=str(p), text=text)


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


@dataclass(frozen=True)
class Table:
    """A read-only view of one TOML table, with its location for error messages.

    Attributes:
        data: The table's content.
        file: The file it was read from ("" for tables built in code).
        path: Keys from the document root to this table, e.g. ``("gains", "nava2016")``;
            an int is the index in an array of tables (``[[push]]``).
        text: The file's text (for line numbers).
    """

    data: Mapping[str, Any]
    file: str = ""
    path: tuple[str | int, ...] = ()
    text: str = field(default="", repr=False)

    # ----------------------------------------------------------- locations
    @property
    def name(self) -> str:
        """Dotted name of the table, e.g. ``gains.nava2016.momentum`` (``push[1]``)."""
        out = ""
        for part in self.path:
            out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else part)
        return out

    def where(self, key: str | None = None) -> str:
        """``FILE:LINE`` of ``key`` (``FILE`` when the line is unknown, "" without a file)."""
        if not self.file:
            return ""
        header = ".".join(p for p in self.path if isinstance(p, str))
        index = next((p for p in self.path if isinstance(p, int)), 0)
        line = _line_of(self.text, header, key, index) if (self.text and key) else None
        return f"{self.file}:{line}" if line else self.file

    def label(self, key: str | None = None) -> str:
        """``[table] key`` (the parts that are known)."""
        parts = [f"[{self.name}]"] if self.path else []
        if key is not None:
            parts.append(key)
        return " ".join(parts)

    def fail(self, key: str | None, message: str) -> ConfigError:
        """A ConfigError at ``key``: ``FILE:LINE: [table] key: message``."""
        label = self.label(key)
        return ConfigError(f"{label}: {message}" if label else message, self.where(key), key or "")

    def error(self, key: str | None, expected: str, value: Any = MISSING) -> ConfigError:
        """A ConfigError at ``key``: "expected ..., got ..." (value omitted when MISSING)."""
        got = "" if value is MISSING else f", got {_short(value)}"
        return self.fail(key, f"expected {expected}{got}")

    # ----------------------------------------------------------- structure
    def __contains__(self, key: object) -> bool:
        return key in self.data

    def __iter__(self) -> Any:
        return iter(self.data)

    def items(self) -> Iterable[tuple[str, Any]]:
        """The (key, value) pairs."""
        return self.data.items()

    def check_keys(self, allowed: Iterable[str], required: Iterable[str] = ()) -> None:
        """Refuse unknown keys (listing the valid ones) and missing required keys."""
        valid = list(allowed)
        for key in self.data:
            if key not in valid:
                raise self.fail(key, f"unknown key {key!r}; valid keys: {sorted(valid)}")
        for key in required:
            if key not in self.data:
                raise self.fail(key, "missing required key")

    def raw(self, key: str, default: Any = MISSING) -> Any:
        """The value as it is (no check); ``default`` if absent."""
        if key in self.data:
            return self.data[key]
        if default is MISSING:
            raise self.fail(key, "missing required key")
        return default

    def table(self, key: str, default: Mapping[str, Any] | None = None) -> Table:
        """The sub-table ``key`` (empty, or ``default``, if absent)."""
        value = self.raw(key, {} if default is None else default)
        if not isinstance(value, Mapping):
            raise self.error(key, "a table", value)
        return Table(value, self.file, (*self.path, key), self.text)

    def tables(self, key: str) -> list[Table]:
        """The array of tables ``key`` (``[[key]]``), empty if absent."""
        value = self.raw(key, [])
        if not isinstance(value, list) or not all(isinstance(v, Mapping) for v in value):
            raise self.error(key, f"an array of tables [[{key}]]", value)
        return [Table(v, self.file, (*self.path, key, i), self.text) for i, v in enumerate(value)]

    # ----------------------------------------------------------- scalars
    def string(
        self, key: str, default: Any = MISSING, *, choices: Sequence[str] | None = None
    ) -> str:
        """A string (one of ``choices`` when given)."""
        value = self.raw(key, default)
        if not isinstance(value, str):
            raise self.error(key, "a string", value)
        if choices is not None and value not in choices:
            raise self.error(key, f"one of {list(choices)}", value)
        return value

    def boolean(self, key: str, default: Any = MISSING) -> bool:
        """A boolean (``true`` / ``false``, not 0 / 1)."""
        value = self.raw(key, default)
        if not isinstance(value, bool):
            raise self.error(key, "true or false", value)
        return value

    def number(
        self,
        key: str,
        default: Any = MISSING,
        *,
        low: float | None = None,
        high: float | None = None,
        strict: bool = False,
        expression: Callable[[str, str], float] | None = None,
    ) -> float:
        """A finite number in [low, high] (open at ``low`` when ``strict``).

        Args:
            key: The key.
            default: Value when absent (MISSING: required).
            low: Lower bound.
            high: Upper bound.
            strict: ``low`` excluded.
            expression: Evaluates a string value (text, where) -> number; without it a string
                is an error.
        """
        value = self.raw(key, default)
        return check_number(
            value, self, key, low=low, high=high, strict=strict, expression=expression
        )

    def integer(
        self,
        key: str,
        default: Any = MISSING,
        *,
        low: int | None = None,
        high: int | None = None,
        expression: Callable[[str, str], float] | None = None,
    ) -> int:
        """An integer in [low, high] (an integral float from an expression is accepted)."""
        value = self.raw(key, default)
        return check_integer(value, self, key, low=low, high=high, expression=expression)

    # ----------------------------------------------------------- lists
    def strings(self, key: str, default: Any = MISSING) -> tuple[str, ...]:
        """A list of strings."""
        value = self.raw(key, default)
        if not isinstance(value, list | tuple) or not all(isinstance(v, str) for v in value):
            raise self.error(key, "a list of strings", value)
        return tuple(value)

    def numbers(
        self,
        key: str,
        default: Any = MISSING,
        *,
        length: int | None = None,
        expression: Callable[[str, str], float] | None = None,
    ) -> tuple[float, ...]:
        """A list of finite numbers (of ``length`` entries when given)."""
        value = self.raw(key, default)
        size = f"a list of {length} numbers" if length is not None else "a list of numbers"
        if not isinstance(value, list | tuple) or (length is not None and len(value) != length):
            raise self.error(key, size, value)
        return tuple(check_number(v, self, key, expression=expression) for v in value)

    def array(self, key: str, default: Any = MISSING) -> np.ndarray:
        """A number, a list of numbers or a rectangular list of lists, as a float array."""
        value = self.raw(key, default)
        return check_array(value, self, key)


def _evaluate(expression: Callable[[str, str], float], text: str, table: Table, key: str) -> float:
    """Evaluate an expression value, its errors located at the key."""
    try:
        return expression(text, table.where(key))
    except ConfigError as err:
        raise table.fail(key, err.message) from None


def check_number(
    value: Any,
    table: Table,
    key: str,
    *,
    low: float | None = None,
    high: float | None = None,
    strict: bool = False,
    expression: Callable[[str, str], float] | None = None,
) -> float:
    """``value`` as a finite float in [low, high], else a ConfigError at ``table``/``key``."""
    if isinstance(value, str) and expression is not None:
        value = _evaluate(expression, value, table, key)
    if not _is_number(value):
        raise table.error(key, "a number", value)
    try:
        x = float(value)
    except OverflowError:  # an int beyond the float range
        raise table.error(key, "a finite number", value) from None
    if not math.isfinite(x):
        raise table.error(key, "a finite number", value)
    if low is not None and (x <= low if strict else x < low):
        raise table.error(key, f"a number {'>' if strict else '>='} {low:g}", value)
    if high is not None and x > high:
        raise table.error(key, f"a number <= {high:g}", value)
    return x


def check_integer(
    value: Any,
    table: Table,
    key: str,
    *,
    low: int | None = None,
    high: int | None = None,
    expression: Callable[[str, str], float] | None = None,
) -> int:
    """``value`` as an int in [low, high], else a ConfigError at ``table``/``key``."""
    if isinstance(value, str) and expression is not None:
        value = _evaluate(expression, value, table, key)
        if not (math.isfinite(value) and value == int(value)):
            raise table.error(key, "an integer", value)
        value = int(value)
    if isinstance(value, bool) or not isinstance(value, int):
        raise table.error(key, "an integer", value)
    if low is not None and value < low:
        raise table.error(key, f"an integer >= {low}", value)
    if high is not None and value > high:
        raise table.error(key, f"an integer <= {high:g}", value)
    return value


def check_array(value: Any, table: Table, key: str) -> np.ndarray:
    """A number, list of numbers or rectangular list of lists of finite numbers, as floats."""
    expected = "a number, a list of numbers or a rectangular list of lists of numbers"

    def flat(v: Any, depth: int) -> None:
        if isinstance(v, list | tuple):
            if depth >= 2:
                raise table.error(key, expected, value)
            for item in v:
                flat(item, depth + 1)
        elif not _is_number(v):
            raise table.error(key, expected, value)

    flat(value, 0)
    try:
        arr = np.array(value, dtype=float)
    except (ValueError, OverflowError):  # ragged, or an int beyond the float range
        raise table.error(key, expected, value) from None
    if not np.isfinite(arr).all():
        raise table.error(key, "finite numbers (no nan or inf)", value)
    return arr
