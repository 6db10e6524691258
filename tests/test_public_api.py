"""Every package's __all__ is sorted and every listed name imports.

Sorted as ruff's RUF022 sorts it ("isort-style"): CONSTANTS, then Classes, then functions.
"""

import importlib
import pkgutil

import pytest

import wbc

PACKAGES = sorted(
    {"wbc"} | {m.name for m in pkgutil.walk_packages(wbc.__path__, "wbc.") if m.ispkg}
)


def _isort_key(name):
    kind = 0 if name.isupper() else 1 if name[:1].isupper() else 2
    return kind, name


@pytest.mark.parametrize("name", PACKAGES)
def test_all_is_sorted_and_importable(name):
    module = importlib.import_module(name)
    names = module.__all__
    assert list(names) == sorted(names, key=_isort_key)
    for attr in names:
        assert hasattr(module, attr), f"{name}.{attr}"
