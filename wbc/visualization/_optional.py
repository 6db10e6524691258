"""Lazy imports of the optional dependencies, with an error that names the extra to install."""

from __future__ import annotations

import importlib
from types import ModuleType

from ..exceptions import MissingDependency

__all__ = ["MissingDependency", "import_optional"]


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
