"""meshcat 0.3.2 commands packed as the server and the page expect them.

``set_transform`` is packed here with a fixed layout (byte-identical to ``umsgpack.packb`` of
``meshcat.commands.SetTransform(...).lower()``) because the live viewer sends one per object
per frame. :func:`camera_commands` places the camera (see :func:`camera_commands`).
"""

from __future__ import annotations

import struct
from collections.abc import Sequence

import numpy as np

from ..exceptions import InvalidParameter

CAMERA = "/Cameras/default"
CAMERA_OBJECT = "/Cameras/default/rotated/<object>"
#: meshcat's own helpers, shifted with the scene so the robot stays on the grid.
SHIFTED_HELPERS = ("/Grid", "/Axes")
# a WORLD offset o in the camera's rotated frame: R_x(+90°)ᵀ o
_WORLD_TO_ROTATED = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, -1.0, 0.0]])
_MATRIX_DTYPE = np.dtype([("tag", "u1"), ("value", ">f8")])

Command = tuple[str, str, dict | bytes]


def _msgpack_str(text: str) -> bytes:
    raw = text.encode("utf-8")
    n = len(raw)
    if n < 32:
        return bytes([0xA0 | n]) + raw
    if n < 256:
        return b"\xd9" + bytes([n]) + raw
    return b"\xda" + struct.pack(">H", n) + raw


def pack_set_transform(path: str, matrix: np.ndarray) -> bytes:
    """Msgpack of ``{"type": "set_transform", "path": path, "matrix": 16 float64}``.

    Args:
        path: Scene path, e.g. ``"/wbc/icub/visuals/l_foot_0"``.
        matrix: Homogeneous transform, shape (4, 4) (sent column-major, as three.js reads it).
    """
    prefix = _transform_prefix(path)
    body = np.empty(16, dtype=_MATRIX_DTYPE)
    body["tag"] = 0xCB
    body["value"] = np.asarray(matrix, dtype=float).T.reshape(16)
    return prefix + body.tobytes()


_PREFIXES: dict[str, bytes] = {}


def pack_transforms(paths: list[str], matrices: np.ndarray) -> list[bytes]:
    """:func:`pack_set_transform` for many objects at once (one numpy pass).

    Args:
        paths: Scene paths, length n.
        matrices: Homogeneous transforms, shape (n, 4, 4).
    """
    n = len(paths)
    body = np.empty((n, 16), dtype=_MATRIX_DTYPE)
    body["tag"] = 0xCB
    body["value"] = np.asarray(matrices, dtype=float).transpose(0, 2, 1).reshape(n, 16)
    raw = body.tobytes()
    size = 16 * _MATRIX_DTYPE.itemsize
    out = []
    for i, path in enumerate(paths):
        prefix = _PREFIXES.get(path)
        if prefix is None:
            prefix = _PREFIXES[path] = _transform_prefix(path)
        out.append(prefix + raw[i * size : (i + 1) * size])
    return out


def _transform_prefix(path: str) -> bytes:
    return (
        b"\x83"
        + _msgpack_str("type")
        + _msgpack_str("set_transform")
        + _msgpack_str("path")
        + _msgpack_str(path)
        + _msgpack_str("matrix")
        + b"\xdc\x00\x10"
    )


def set_property(path: str, key: str, value: object) -> dict:
    """The (unpacked) ``set_property`` command."""
    return {"type": "set_property", "path": path, "property": key, "value": value}


def camera_commands(
    position: Sequence[float] | np.ndarray,
    target: Sequence[float] | np.ndarray,
    scene_root: str,
    fov: float = 50.0,
) -> list[tuple[str, str, bytes | dict]]:
    """Commands that put the camera at ``position`` looking at ``target`` (WORLD) [m].

    meshcat 0.3.2 has no ``setCameraTarget``/``setCameraPosition`` and its orbit controls
    always look at (and orbit around) the page's origin. So the scene is drawn shifted by
    −target (the transform of ``scene_root`` and of meshcat's grid and axes), the frame
    ``/Cameras/default`` stays at the origin, and the camera object
    ``/Cameras/default/rotated/<object>`` (in a frame rotated +90° about x) gets the
    ``position`` property R_x(90°)ᵀ (position − target).

    Returns:
        (kind, path, payload) with payload bytes (set_transform) or a dict to msgpack.

    Raises:
        InvalidParameter: Not 3 finite numbers each, or position == target, or fov ∉ (0, 180).
    """
    p = np.asarray(position, dtype=float).reshape(-1)
    c = np.asarray(target, dtype=float).reshape(-1)
    for name, v in (("position", p), ("target", c)):
        if v.shape != (3,) or not np.all(np.isfinite(v)):
            raise InvalidParameter(name, v, "must be 3 finite numbers [m]")
    if np.linalg.norm(p - c) < 1e-6:
        raise InvalidParameter("position", position, "must differ from target")
    if not 0.0 < fov < 180.0:
        raise InvalidParameter("fov", fov, "must be in (0, 180) [deg]")
    shift = np.eye(4)
    shift[:3, 3] = -c
    offset = _WORLD_TO_ROTATED @ (p - c)
    out: list[tuple[str, str, bytes | dict]] = [
        ("set_transform", CAMERA, pack_set_transform(CAMERA, np.eye(4))),
        (
            "set_property",
            CAMERA_OBJECT,
            set_property(CAMERA_OBJECT, "position", [float(x) for x in offset]),
        ),
        ("set_property", CAMERA_OBJECT, set_property(CAMERA_OBJECT, "fov", float(fov))),
    ]
    for path in (scene_root, *SHIFTED_HELPERS):
        out.append(("set_transform", path, pack_set_transform(path, shift)))
    return out


def default_camera(height: float) -> tuple[np.ndarray, np.ndarray]:
    """(position, target) in front of (+x) and slightly left of a robot ``height`` [m] tall."""
    h = max(float(height), 0.3)
    return np.array([2.3 * h, 0.9 * h, 0.65 * h]), np.array([0.0, 0.0, 0.5 * h])
