"""Where ``wbc`` finds its data: ``robots/``, ``urdf/`` and example-robot-data.

``robots/`` and ``urdf/`` sit at the top of the checkout. A wheel carries them inside the
package as ``wbc/_data/robots`` and ``wbc/_data/urdf`` (see ``pyproject.toml``), so the lookup
tries the installed copy first and the checkout second.
"""

from __future__ import annotations

import functools
import importlib.metadata
from pathlib import Path

from .exceptions import ResourceNotFound

_PACKAGE_DIR = Path(__file__).resolve().parent


def data_dir(name: str) -> Path:
    """Return the folder ``robots`` or ``urdf`` shipped with wbc.

    Args:
        name: ``"robots"`` or ``"urdf"``.

    Raises:
        ResourceNotFound: Neither the installed copy nor the checkout's folder exists.
    """
    candidates = [_PACKAGE_DIR / "_data" / name, _PACKAGE_DIR.parent / name]
    for path in candidates:
        if path.is_dir():
            return path
    raise ResourceNotFound(candidates[0], "reinstall wbc: its data folders are missing")


def urdf_path(filename: str) -> Path:
    """Return the path of a URDF shipped in ``urdf/`` (e.g. ``"flexible_arm.urdf"``).

    Raises:
        ResourceNotFound: The file is not shipped; the message lists those that are.
    """
    folder = data_dir("urdf")
    path = folder / filename
    if not path.is_file():
        shipped = sorted(p.name for p in folder.glob("*.urdf"))
        raise ResourceNotFound(path, f"shipped URDF files: {shipped}")
    return path


@functools.cache
def example_robot_data_dir() -> Path:
    """Return the ``share/example-robot-data`` folder of the installed example-robot-data.

    example-robot-data 6 ships only data (no Python module). Its files are found through the
    distribution's own file list, so this works in any virtualenv or prefix.

    Raises:
        ResourceNotFound: The package is not installed or its data folder is missing.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError as err:
        raise ResourceNotFound(
            "example-robot-data", "install it: pip install example-robot-data==6.0.0"
        ) from err
    for entry in dist.files or ():
        parts = Path(str(entry)).parts
        if "example-robot-data" in parts and "robots" in parts:
            i = parts.index("example-robot-data")
            root = Path(str(dist.locate_file(Path(*parts[: i + 1]))))
            if (root / "robots").is_dir():
                return root
    raise ResourceNotFound("share/example-robot-data", "the example-robot-data install is broken")


def resolve_package_uri(uri: str) -> Path:
    """Turn ``package://example-robot-data/robots/...`` or a relative path into a file path.

    Raises:
        ResourceNotFound: The file does not exist.
    """
    prefix = "package://example-robot-data/"
    if uri.startswith(prefix):
        path = example_robot_data_dir() / uri[len(prefix) :]
    elif uri.startswith("package://"):
        raise ResourceNotFound(uri, "only package://example-robot-data/ URIs are resolved")
    else:
        path = Path(uri)
    if not path.exists():
        raise ResourceNotFound(path)
    return path
