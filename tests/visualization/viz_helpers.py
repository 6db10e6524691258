"""Helpers of the visualization tests: free ports and readers of meshcat scene commands."""

from __future__ import annotations

import base64
import re
import socket

import numpy as np


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


_FETCH = re.compile(r'fetch\("data:application/octet-binary;base64,([^"]+)"\)')
_WBC = re.compile(r'^"([A-Za-z0-9+/=]+)",?$', re.MULTILINE)


def decode_commands(html: str, pattern: re.Pattern = _FETCH) -> list[dict]:
    """The msgpack commands embedded in a meshcat page (server get_scene or our replay)."""
    import umsgpack

    return [umsgpack.unpackb(base64.b64decode(m)) for m in pattern.findall(html)]


def replay_commands(html: str) -> list[dict]:
    return decode_commands(html, _WBC)


def scene_state(commands: list[dict]) -> tuple[dict, dict, dict]:
    """(path -> 4x4 transform, path -> object dict, path -> [set_property]) after replay."""
    transforms, objects, props = {}, {}, {}
    for c in commands:
        path = "/" + "/".join(p for p in c.get("path", "").split("/") if p)
        if c["type"] == "set_transform":
            transforms[path] = np.array(c["matrix"], dtype=float).reshape(4, 4).T
        elif c["type"] == "set_object":
            objects[path] = c["object"]
            props[path] = []
        elif c["type"] == "set_property":
            props.setdefault(path, []).append((c["property"], c["value"]))
    return transforms, objects, props


def object_vertices(obj: dict) -> np.ndarray:
    """Vertex positions (n, 3) of a lowered meshcat BufferGeometry object."""
    attrs = obj["geometries"][0]["data"]["attributes"]["position"]
    raw = attrs["array"]
    data = raw.data if hasattr(raw, "data") else raw
    return np.frombuffer(data, dtype=np.float32).reshape(-1, 3).astype(float)


def object_faces(obj: dict) -> np.ndarray:
    index = obj["geometries"][0]["data"]["index"]["array"]
    data = index.data if hasattr(index, "data") else index
    return np.frombuffer(data, dtype=np.uint32).reshape(-1, 3)
