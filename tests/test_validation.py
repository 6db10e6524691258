"""The one validation layer: typed accessors that never coerce, and errors that locate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from wbc.exceptions import ConfigError
from wbc.validation import Table, read_toml

TEXT = """\
top = 1

[a]
x = 1.5
n = 3

[a.b]
x = "text"

[[c]]
x = 1

[[c]]
x = 2
"""


@pytest.fixture
def doc(tmp_path):
    path = tmp_path / "doc.toml"
    path.write_text(TEXT)
    return read_toml(path)


def test_errors_give_file_line_table_and_key(doc):
    with pytest.raises(ConfigError) as info:
        doc.table("a").table("b").number("x")
    err = info.value
    assert err.where == f"{doc.file}:8" and err.key == "x"
    assert str(err) == f"{doc.file}:8: [a.b] x: expected a number, got 'text'"
    with pytest.raises(ConfigError) as info:
        doc.tables("c")[1].string("x")
    assert info.value.where == f"{doc.file}:14"  # the second [[c]], not the first
    with pytest.raises(ConfigError) as info:
        doc.string("top")
    assert info.value.where == f"{doc.file}:1"


@pytest.mark.parametrize("value", [True, "1", None, [1.0], math.nan, math.inf, 10**400], ids=repr)
def test_number_accepts_finite_numbers_only(value):
    with pytest.raises(ConfigError) as info:
        Table({"k": value}).number("k")
    assert info.value.key == "k"


@pytest.mark.parametrize("value", [True, 1.0, 1.5, "2", 10**400, -1])
def test_integer_accepts_integers_in_range_only(value):
    with pytest.raises(ConfigError):
        Table({"k": value}).integer("k", low=0, high=10**6)


@pytest.mark.parametrize(
    "value", [[[1, 2], [3]], [[[1]]], [1, "a"], [1, True], "1", {"a": 1}, [1, math.nan]]
)
def test_array_is_a_number_a_list_or_a_rectangular_matrix(value):
    with pytest.raises(ConfigError):
        Table({"k": value}).array("k")


def test_valid_values_pass_unchanged(doc):
    a = doc.table("a")
    assert a.number("x", low=0) == 1.5 and a.integer("n", high=3) == 3
    assert a.number("missing", 2.0) == 2.0
    np.testing.assert_array_equal(Table({"k": [[1, 2], [3, 4]]}).array("k"), [[1, 2], [3, 4]])
    assert Table({"k": ["a", "b"]}).strings("k") == ("a", "b")
    assert Table({"k": False}).boolean("k") is False


@pytest.mark.parametrize(
    ("call", "value"),
    [("strings", "ab"), ("strings", 5), ("numbers", 5), ("boolean", 1), ("table", [1])],
)
def test_a_value_of_another_type_is_never_coerced(call, value):
    with pytest.raises(ConfigError):
        getattr(Table({"k": value}), call)("k")


def test_unknown_and_missing_keys(doc):
    with pytest.raises(ConfigError, match=r"unknown key 'x'; valid keys: \['b', 'n'\]"):
        doc.table("a").check_keys(["n", "b"])
    with pytest.raises(ConfigError, match="missing required key"):
        doc.table("a").check_keys(["x", "n", "b", "z"], required=["z"])


def test_unreadable_and_non_utf8_files(tmp_path):
    with pytest.raises(ConfigError, match="cannot read"):
        read_toml(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_bytes(b"a = 1\nb = '\xff'\n")
    with pytest.raises(ConfigError) as info:
        read_toml(bad)
    assert info.value.where == f"{bad}:2" and "UTF-8" in str(info.value)
    bad.write_text("a = = 1\n")
    with pytest.raises(ConfigError, match="invalid TOML"):
        read_toml(bad)
