"""Offline replays: one self-contained HTML file that plays a run as a meshcat animation.

The page inlines meshcat's ``main.min.js`` and every scene command (meshes, overlays, the
animation tracks) as base64 msgpack decoded synchronously in the page: it plays from disk with
no network and no server. The recording needs no meshcat server either: the commands are the
ones the live viewer sends, packed here.

Each recorded frame is sampled at ``fps`` in simulated time; every object gets ``position``,
``quaternion`` and ``scale`` tracks (force arrows grow through ``scale``; hidden overlays have
scale 1e-9). Not recorded: the support-polygon hull and the elastic-deflection colours (live
only); the sole outlines are.
"""

from __future__ import annotations

import base64
import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import InvalidParameter, require_positive
from ._optional import import_meshcat, import_optional
from .output import check_writable
from .protocol import camera_commands, default_camera, pack_set_transform
from .scene import RobotScene

_DECODER_JS = """
function wbcDecode(text) {
  const bin = atob(text);
  const bytes = new Uint8Array(bin.length);
  for (let i = 0; i < bin.length; i++) bytes[i] = bin.charCodeAt(i);
  return bytes;
}
"""


def _meshcat_js() -> str:
    import_meshcat()
    zmqserver = import_optional("meshcat.servers.zmqserver", package="meshcat", extra="viz")
    return (Path(zmqserver.VIEWER_ROOT) / "main.min.js").read_text(encoding="utf-8")


class Recorder:
    """Collects frames during a run and writes them as one offline HTML replay.

    Args:
        robot: A :class:`wbc.Robot`.
        fps: Frames per second of simulated time kept in the replay [Hz].
        force_scale: Contact-force arrow length per newton [m/N] (default: weight ↦ 0.5 m).
        show_com: Draw the CoM (and its reference when given).
        show_contacts: Draw soles, CoPs and contact forces.

    Example::

        rec = Recorder(robot)
        for t, q in run:
            rec.add(t, q)
        rec.save("run.html")
    """

    def __init__(
        self,
        robot: Any,
        *,
        fps: float = 30.0,
        force_scale: float | None = None,
        show_com: bool = True,
        show_contacts: bool = True,
    ) -> None:
        self.fps = require_positive("fps", fps)
        self.scene = RobotScene(
            robot, force_scale=force_scale, show_com=show_com, show_contacts=show_contacts
        )
        self.robot = robot
        self.times: list[float] = []
        self._tracks: dict[str, list[tuple[list[float], list[float], list[float]]]] = {}
        self._first: dict[str, np.ndarray] = {}

    def __len__(self) -> int:
        return len(self.times)

    def add(
        self,
        t: float,
        q: Any,
        *,
        com_ref: Any = None,
        contact_forces: Mapping[str, Any] | None = None,
    ) -> bool:
        """Record the state at simulated time ``t`` if a frame is due (``1/fps`` since the last).

        Args:
            t: Simulated time [s], non-decreasing.
            q: Configuration, shape (nq,).
            com_ref: CoM reference, shape (3,) [m] (WORLD).
            contact_forces: Contact name → wrench [f; τ] at the contact frame origin,
                LOCAL_WORLD_ALIGNED, shape (6,) [N, N·m].

        Returns:
            Whether a frame was recorded.

        Raises:
            InvalidParameter: ``t`` is not finite or goes backwards.
            InvalidState: ``q`` has the wrong size or is not finite.
        """
        t = float(t)
        if not np.isfinite(t):
            raise InvalidParameter("t", t, "must be finite [s]")
        if self.times:
            if t < self.times[-1]:
                raise InvalidParameter("t", t, f"must not go backwards (last {self.times[-1]})")
            due = self.times[0] + len(self.times) / self.fps
            if t < due - 1e-9:
                return False
        poses = self.scene.poses(q, com_ref=com_ref, contact_forces=contact_forces)
        for path, pose in poses.items():
            if not self.times:
                self._first[path] = pose.matrix()
            self._tracks.setdefault(path, []).append(
                (
                    [float(x) for x in pose.position],
                    pose.quaternion_xyzw(),
                    [float(x) for x in pose.scale],
                )
            )
        self.times.append(t)
        return True

    def commands(self, camera: tuple[Any, Any] | None = None) -> list[bytes]:
        """The msgpack scene commands of the replay, in order.

        Raises:
            InvalidParameter: No frame was recorded.
        """
        if not self.times:
            raise InvalidParameter("frames", 0, "record at least one frame before saving")
        import_meshcat()
        commands = import_optional("meshcat.commands", package="meshcat", extra="viz")
        animation = import_optional("meshcat.animation", package="meshcat", extra="viz")
        mpath = import_optional("meshcat.path", package="meshcat", extra="viz")
        umsgpack = import_optional("umsgpack", package="meshcat", extra="viz")

        def as_path(text: str) -> Any:
            return mpath.Path(tuple(p for p in text.split("/") if p))

        out = []
        for path, obj in self.scene.objects():
            out.append(umsgpack.packb(commands.SetObject(obj, path=as_path(path)).lower()))
        for path, M in self._first.items():
            out.append(pack_set_transform(path, M))
        position, target = camera if camera is not None else self._default_camera()
        for _, _, payload in camera_commands(position, target, self.scene.root):
            out.append(payload if isinstance(payload, bytes) else umsgpack.packb(payload))
        if len(self.times) > 1:
            anim = animation.Animation(default_framerate=self.fps)
            for path, samples in self._tracks.items():
                clip = animation.AnimationClip(fps=self.fps)
                for k, (pos, quat, scale) in enumerate(samples):
                    clip.set_property(k, "position", "vector3", pos)
                    clip.set_property(k, "quaternion", "quaternion", quat)
                    clip.set_property(k, "scale", "vector3", scale)
                anim.clips[as_path(path)] = clip
            out.append(
                umsgpack.packb(commands.SetAnimation(anim, play=True, repetitions=1).lower())
            )
        return out

    def _default_camera(self) -> tuple[np.ndarray, np.ndarray]:
        top = 0.0
        for visual, path in zip(self.scene.visuals, self.scene.visual_paths, strict=False):
            M = self._first[path]
            top = max(top, float((visual.mesh.vertices @ M[2, :3] + M[2, 3]).max()))
        return default_camera(top)

    def html(
        self,
        *,
        title: str = "wbc replay",
        camera: tuple[Any, Any] | None = None,
    ) -> str:
        """The replay as one self-contained HTML page (no external URL).

        Args:
            title: Page title.
            camera: (position, target) in WORLD [m]; default: in front of the robot.
        """
        payload = ",\n".join(
            f'"{base64.b64encode(c).decode("ascii")}"' for c in self.commands(camera)
        )
        safe_title = title.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
        return (
            '<!DOCTYPE html>\n<html>\n<head>\n<meta charset="utf-8">\n'
            f"<title>{safe_title}</title>\n"
            "<style>body { margin: 0; } #meshcat-pane { width: 100vw; height: 100vh; "
            'overflow: hidden; }</style>\n</head>\n<body>\n<div id="meshcat-pane"></div>\n'
            f"<script>\n{_meshcat_js()}\n</script>\n<script>\n{_DECODER_JS}\n"
            'var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));\n'
            f"var wbcCommands = [\n{payload}\n];\n"
            "for (const c of wbcCommands) { viewer.handle_command_bytearray(wbcDecode(c)); }\n"
            "</script>\n</body>\n</html>\n"
        )

    def save(
        self,
        path: str | os.PathLike[str],
        *,
        title: str = "wbc replay",
        camera: tuple[Any, Any] | None = None,
    ) -> Path:
        """Write :meth:`html` to ``path`` and return it.

        Raises:
            OutputNotWritable: ``path`` cannot be written.
        """
        target = check_writable(path)
        target.write_text(self.html(title=title, camera=camera), encoding="utf-8")
        return target


def record_html(
    robot: Any,
    times: Sequence[float] | np.ndarray,
    qs: Sequence[Any] | np.ndarray,
    path: str | os.PathLike[str],
    *,
    fps: float = 30.0,
    overlays: Mapping[str, Any] | None = None,
    camera: tuple[Any, Any] | None = None,
    title: str = "wbc replay",
) -> Path:
    """Write a whole run as one offline HTML replay (see :class:`Recorder`).

    Args:
        robot: A :class:`wbc.Robot`.
        times: Simulated times, shape (T,) [s], non-decreasing.
        qs: Configurations, shape (T, nq).
        path: Output ``.html`` file; checked before any work.
        fps: Frames per second of simulated time kept [Hz].
        overlays: Optional per-sample data: ``"com_ref"`` (T, 3) [m] WORLD and
            ``"contact_forces"`` mapping contact name → (T, 6) wrenches [f; τ] at the contact
            frame origin, LOCAL_WORLD_ALIGNED [N, N·m].
        camera: (position, target) in WORLD [m].
        title: Page title.

    Raises:
        OutputNotWritable: ``path`` cannot be written (raised before anything is computed).
        InvalidParameter: Lengths differ, or an unknown overlay key.
    """
    target = check_writable(path)
    times = np.asarray(times, dtype=float).reshape(-1)
    qs = np.asarray(qs, dtype=float)
    if qs.ndim != 2 or len(qs) != len(times):
        raise InvalidParameter("qs", qs.shape, f"must have shape ({len(times)}, nq)")
    overlays = dict(overlays or {})
    unknown = set(overlays) - {"com_ref", "contact_forces"}
    if unknown:
        raise InvalidParameter("overlays", sorted(unknown), "keys: 'com_ref', 'contact_forces'")
    com_ref = overlays.get("com_ref")
    if com_ref is not None:
        com_ref = np.asarray(com_ref, dtype=float)
        if com_ref.shape != (len(times), 3):
            raise InvalidParameter(
                "overlays['com_ref']", com_ref.shape, f"must be ({len(times)}, 3)"
            )
    forces = {
        k: np.asarray(v, dtype=float) for k, v in (overlays.get("contact_forces") or {}).items()
    }
    for name, f in forces.items():
        if f.shape != (len(times), 6):
            raise InvalidParameter(
                f"overlays['contact_forces'][{name!r}]", f.shape, f"must be ({len(times)}, 6)"
            )
    recorder = Recorder(robot, fps=fps)
    for k, t in enumerate(times):
        recorder.add(
            t,
            qs[k],
            com_ref=None if com_ref is None else com_ref[k],
            contact_forces={n: f[k] for n, f in forces.items()} or None,
        )
    return recorder.save(target, title=title, camera=camera)
