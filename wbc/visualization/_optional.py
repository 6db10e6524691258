"""Lazy imports of the optional dependencies, with an error that names the extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..exceptions import WbcError


class MissingDependency(WbcError, ImportError):
    """An optional dependency of ``wbc`` is not installed.

    Attributes:
        package: The Python package that failed to import (``"meshcat"``, ``"matplotlib"``).
        extra: The ``wbc`` extra that installs it (``"viz"``, ``"plot"``).
    """

    def __init__(self, package: str, extra: str, detail: str = "") -> None:
        self.package = package
        self.extra = extra
        message = f'{package} is required for this feature: pip install "wbc[{extra}]"'
        super().__init__(message + (f" ({detail})" if detail else ""))


def import_optional(module: str, *, package: str, extra: str) -> ModuleType:
    """Import ``module`` or raise :class:`MissingDependency` naming ``extra``.

    Args:
        module: Dotted module name, e.g. ``"meshcat.geometry"``.
        package: Distribution name shown in the message.
        extra: Name of the ``wbc`` extra that installs it.
    """
    try:
        return importlib.import_module(module)
    except ImportError as err:
        raise MissingDependency(package, extra, str(err)) from err


def import_meshcat() -> ModuleType:
    """Import :mod:`meshcat.geometry` (and so meshcat), or raise naming the ``viz`` extra."""
    return import_optional("meshcat.geometry", package="meshcat", extra="viz")


def import_trimesh() -> ModuleType:
    """Import :mod:`trimesh`, or raise naming the ``viz`` extra."""
    return import_optional("trimesh", package="trimesh", extra="viz")
