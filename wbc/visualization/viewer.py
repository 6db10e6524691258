"""Live meshcat viewer: ``Viewer(robot).display(q, t)`` from inside a control loop.

The control loop must not wait for the browser. :meth:`Viewer.display` therefore

* returns at once (a clock read and two comparisons) unless ``1 / max_fps`` has passed in
  simulated time ``t`` and ``max(1 / max_fps, cost / budget)`` on the wall clock since the
  last drawn frame, where ``cost`` is the measured CPU time of a drawn frame (this thread's
  work plus the sender thread's): frames are skipped, the loop never sleeps, and the viewer
  takes at most ``budget`` (3 %) of the loop's time;
* for a drawn frame, computes the poses (one forward-kinematics pass) and packs them
  (a fixed msgpack layout, no per-call dictionaries), then hands them to a sender thread
  that talks to the meshcat server. A frame not yet sent is replaced by the newer one.

Camera: meshcat 0.3.2's ``setCameraTarget``/``setCameraPosition`` do not exist; the camera is
the object at ``/Cameras/default/rotated/<object>``, in a frame rotated +90° about x under
``/Cameras/default``. :meth:`Viewer.set_camera` sets that frame's translation to the target and
the camera's ``position`` property to the offset, expressed in the rotated frame.
"""

from __future__ import annotations

import collections
import contextlib
import threading
import time
import webbrowser
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import require_positive
from ._optional import import_meshcat, import_optional
from .protocol import camera_commands, default_camera, pack_transforms
from .scene import RobotScene
from .server import BATCH_COMMAND, ServerProcess, ViewerError, pack_batch, start_server


class _Connection:
    """A REQ socket to a meshcat server (one command, one reply)."""

    def __init__(self, zmq_url: str, timeout: float, batch: bool) -> None:
        self.batch = batch
        self.zmq = import_optional("zmq", package="meshcat", extra="viz")
        self.zmq_url = zmq_url
        self.timeout_ms = int(timeout * 1000)
        self.context = self.zmq.Context.instance()
        self.socket = self._connect()
        self.socket.send(b"url")
        self.web_url = self._recv().decode("utf-8")
        # meshcat's ViewerWindow reconnects after asking for the URL; do the same
        self.socket.close(linger=0)
        self.socket = self._connect()

    def _connect(self) -> Any:
        socket = self.context.socket(self.zmq.REQ)
        socket.setsockopt(self.zmq.RCVTIMEO, self.timeout_ms)
        socket.setsockopt(self.zmq.SNDTIMEO, self.timeout_ms)
        socket.setsockopt(self.zmq.LINGER, 0)
        socket.connect(self.zmq_url)
        return socket

    def _recv(self) -> bytes:
        try:
            return bytes(self.socket.recv())
        except self.zmq.Again as err:
            raise ViewerError(
                f"the meshcat server at {self.zmq_url} did not answer within "
                f"{self.timeout_ms / 1000:g} s"
            ) from err

    def send(self, kind: str, path: str, payload: bytes) -> None:
        self.socket.send_multipart([kind.encode(), path.encode(), payload])
        reply = self._recv()
        if reply != b"ok":
            raise ViewerError(f"meshcat server refused {kind} {path}: {reply!r}")

    def send_many(self, items: list[tuple[str, str, bytes]]) -> None:
        """Send commands: one round trip for all when the server is wbc's, else one each."""
        if not self.batch:
            for item in items:
                self.send(*item)
            return
        self.socket.send_multipart([BATCH_COMMAND, pack_batch(items)])
        reply = self._recv()
        if reply != b"ok":
            raise ViewerError(f"meshcat server refused a batch of {len(items)}: {reply!r}")

    def request(self, message: bytes) -> bytes:
        self.socket.send(message)
        return self._recv()

    def close(self) -> None:
        self.socket.close(linger=0)


class _Sender(threading.Thread):
    """Sends queued commands, then the latest frame, on the thread that owns the socket."""

    def __init__(self, connection: _Connection) -> None:
        super().__init__(name="wbc-meshcat-sender", daemon=True)
        self.connection = connection
        self.condition = threading.Condition()
        self.commands: collections.deque[tuple[str, str, bytes]] = collections.deque()
        self.frame: list[tuple[str, str, bytes]] | None = None
        self.busy = False
        self.stopping = False
        self.error: BaseException | None = None
        self.frames_sent = 0
        self.frames_replaced = 0
        self.frame_seconds = 0.0  # running mean of the CPU time to send one frame [s]

    def run(self) -> None:
        while True:
            with self.condition:
                while not (self.commands or self.frame or self.stopping):
                    self.condition.wait()
                if self.stopping and not (self.commands or self.frame):
                    return
                batch = list(self.commands)
                self.commands.clear()
                frame, self.frame = self.frame, None
                self.busy = True
            try:
                items = batch + (frame or [])
                started = time.thread_time()  # CPU of this thread: what it takes from the loop
                if items:
                    self.connection.send_many(items)
                if frame is not None:
                    self.frames_sent += 1
                if frame is not None and not batch:  # a frame alone: its cost per frame
                    spent = time.thread_time() - started
                    self.frame_seconds += (spent - self.frame_seconds) / min(self.frames_sent, 20)
            except BaseException as err:  # reported to the caller by check()
                with self.condition:
                    self.error = err
                    self.busy = False
                    self.commands.clear()
                    self.frame = None
                    self.condition.notify_all()
                return
            with self.condition:
                self.busy = False
                self.condition.notify_all()

    def check(self) -> None:
        if self.error is not None:
            raise ViewerError(f"the meshcat sender stopped: {self.error}") from self.error

    def put_command(self, kind: str, path: str, payload: bytes) -> None:
        self.check()
        with self.condition:
            self.commands.append((kind, path, payload))
            self.condition.notify_all()

    def put_frame(self, frame: list[tuple[str, str, bytes]]) -> None:
        self.check()
        with self.condition:
            if self.frame is not None:
                self.frames_replaced += 1
            self.frame = frame
            self.condition.notify_all()

    def flush(self, timeout: float) -> None:
        deadline = time.monotonic() + timeout
        with self.condition:
            while (self.commands or self.frame or self.busy) and self.error is None:
                remaining = deadline - time.monotonic()
                if remaining <= 0:
                    raise ViewerError(f"the meshcat server did not take the scene in {timeout} s")
                self.condition.wait(remaining)
        self.check()

    def stop(self) -> None:
        with self.condition:
            self.stopping = True
            self.condition.notify_all()
        self.join(timeout=5)


class Viewer:
    """Live 3D view of a robot in the browser through meshcat.

    Starts a meshcat server bound to 127.0.0.1 (first free web port from ``port``, default
    7000) or connects to ``zmq_url``; loads the robot's meshes (see
    :mod:`wbc.visualization.meshes`); :meth:`display` then shows configurations and overlays.
    Open :attr:`url` in a browser.

    Args:
        robot: A :class:`wbc.Robot` (``geometry=True`` for meshes; otherwise boxes).
        zmq_url: Connect to this running server instead of starting one.
        port: First web port tried when starting a server (the next ones if in use).
        zmq_port: First ZeroMQ port tried when starting a server (default 6000).
        open: Open :attr:`url` in the default web browser.
        max_fps: Largest frame rate drawn, in simulated and in wall-clock time [Hz].
        budget: Largest fraction of wall-clock time the viewer may take from the loop: the
            frame rate drops below ``max_fps`` when a drawn frame (poses, packing, and the
            round trip to the server, a running mean) costs more than ``budget / max_fps``.
        force_scale: Contact-force arrow length per newton [m/N] (default: weight ↦ 0.5 m).
        deflection_scale: Elastic deflection drawn fully red [rad].
        show_com: Draw the CoM (and its reference when given).
        show_contacts: Draw soles, support polygon, CoPs and contact forces.
        timeout: Seconds to wait for the server [s].
        clock: Wall clock in seconds (tests inject a fake one).

    Raises:
        MissingDependency: meshcat is not installed (extra ``viz``).
        ViewerError: The server cannot be started or does not answer.
        ResourceNotFound, MeshError: A mesh cannot be loaded.
    """

    def __init__(
        self,
        robot: Any,
        *,
        zmq_url: str | None = None,
        port: int | None = None,
        zmq_port: int | None = None,
        open: bool = False,
        max_fps: float = 60.0,
        budget: float = 0.03,
        force_scale: float | None = None,
        deflection_scale: float = 0.1,
        show_com: bool = True,
        show_contacts: bool = True,
        timeout: float = 10.0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        import_meshcat()
        self.robot = robot
        self.min_period = 1.0 / require_positive("max_fps", max_fps)
        self.period = self.min_period
        self.budget = require_positive("budget", budget)
        self.draw_seconds = 0.0  # running mean of the caller-side cost of a drawn frame [s]
        self._clock = clock
        self._timeout = require_positive("timeout", timeout)
        started = time.perf_counter()
        self.scene = RobotScene(
            robot,
            force_scale=force_scale,
            deflection_scale=deflection_scale,
            show_com=show_com,
            show_contacts=show_contacts,
        )
        self.server: ServerProcess | None = None
        if zmq_url is None:
            self.server = start_server(web_port=port, zmq_port=zmq_port, timeout=timeout)
            zmq_url = self.server.zmq_url
        try:
            self._connection = _Connection(zmq_url, self._timeout, batch=self.server is not None)
        except BaseException:
            if self.server is not None:
                self.server.stop()
            raise
        self.zmq_url = zmq_url
        self._sender = _Sender(self._connection)
        self._sender.start()
        self._last_wall: float | None = None
        self._last_t: float | None = None
        self._colors: dict[str, tuple[float, ...]] = {}
        self._support: np.ndarray | None = None
        self._support_active: tuple[str, ...] | None = None
        self.drawn = 0
        self.skipped = 0
        self._umsgpack = import_optional("umsgpack", package="meshcat", extra="viz")
        self._load(robot)
        self.load_seconds = time.perf_counter() - started
        if open:
            webbrowser.open(self.url, new=2)

    # ------------------------------------------------------------------ setup
    def _send_object(self, path: str, obj: Any) -> None:
        commands = import_optional("meshcat.commands", package="meshcat", extra="viz")
        path_mod = import_optional("meshcat.path", package="meshcat", extra="viz")
        command = commands.SetObject(
            obj, path=path_mod.Path(tuple(p for p in path.split("/") if p))
        )
        self._sender.put_command("set_object", path, self._umsgpack.packb(command.lower()))

    def _send_property(self, path: str, key: str, value: Any) -> None:
        data = {"type": "set_property", "path": path, "property": key, "value": value}
        self._sender.put_command("set_property", path, self._umsgpack.packb(data))

    def _load(self, robot: Any) -> None:
        self._sender.put_command(
            "delete",
            self.scene.root,
            self._umsgpack.packb({"type": "delete", "path": self.scene.root}),
        )
        for path, obj in self.scene.objects():
            self._send_object(path, obj)
        self.set_camera(*default_camera(self._robot_height(robot.q0)))
        self.display(robot.q0, force=True)
        self.flush()

    def _robot_height(self, q: np.ndarray) -> float:
        poses = self.scene.poses(q)
        top = 0.0
        for visual, path in zip(self.scene.visuals, self.scene.visual_paths, strict=False):
            pose = poses[path]
            z = visual.mesh.vertices @ pose.rotation[2] + pose.position[2]
            top = max(top, float(z.max()))
        return max(top, 0.3)

    # ------------------------------------------------------------------ API
    @property
    def url(self) -> str:
        """The address to open in a browser (``http://127.0.0.1:<port>/static/``)."""
        return self._connection.web_url

    def set_camera(
        self,
        position: Sequence[float] | np.ndarray,
        target: Sequence[float] | np.ndarray = (0.0, 0.0, 0.0),
        *,
        fov: float = 50.0,
    ) -> None:
        """Place the camera at ``position`` looking at ``target`` (WORLD) [m].

        The browser's orbit controls then turn around ``target``; see
        :func:`wbc.visualization.protocol.camera_commands` for how (the scene is drawn
        shifted by −target).

        Args:
            position: Camera position, shape (3,) [m].
            target: Point looked at, shape (3,) [m].
            fov: Vertical field of view [deg].

        Raises:
            InvalidParameter: Not 3 finite numbers each, position == target, bad fov.
        """
        for kind, path, payload in camera_commands(position, target, self.scene.root, fov):
            data = payload if isinstance(payload, bytes) else self._umsgpack.packb(payload)
            self._sender.put_command(kind, path, data)

    def display(
        self,
        q: Any,
        t: float | None = None,
        *,
        com_ref: Any = None,
        contact_forces: Mapping[str, Any] | None = None,
        force: bool = False,
    ) -> bool:
        """Show configuration ``q`` (and overlays) unless a frame was drawn too recently.

        Args:
            q: Configuration, shape (nq,).
            t: Simulated time [s]; frames closer than ``1/max_fps`` in ``t`` are skipped
                (a ``t`` going backwards starts over).
            com_ref: CoM reference, shape (3,) [m] (WORLD).
            contact_forces: Contact name → wrench [f; τ] at the contact frame origin,
                LOCAL_WORLD_ALIGNED, shape (6,) [N, N·m]; draws force arrows and CoPs, and
                the support polygon of the contacts with f_z > 0.
            force: Draw regardless of the rate limit.

        Returns:
            Whether the frame was drawn.

        Raises:
            ViewerError: The server stopped answering.
            InvalidState, InvalidParameter, ContactNotFound: Bad ``q`` or overlays.
        """
        now = self._clock()
        if not force and self._last_wall is not None:
            if now - self._last_wall < self.period:
                self.skipped += 1
                return False
            if (
                t is not None
                and self._last_t is not None
                and 0.0 <= t - self._last_t < self.min_period
            ):
                self.skipped += 1
                return False
        self._sender.check()
        started = time.perf_counter()
        scene = self.scene
        paths, matrices = scene.transforms(q, com_ref=com_ref, contact_forces=contact_forces)
        packed = pack_transforms(paths, matrices)
        frame = [("set_transform", path, data) for path, data in zip(paths, packed, strict=True)]
        self._sender.put_frame(frame)
        if scene.robot.elastic_joints:
            for path, rgba in scene.deflection_colors(np.asarray(q, dtype=float)).items():
                if self._colors.get(path) != rgba:
                    self._colors[path] = rgba
                    self._send_property(path, "color", list(rgba))
        if scene.show_contacts:
            active = tuple(
                name
                for name, w in (contact_forces or {}).items()
                if float(np.asarray(w, dtype=float)[2]) > 0.0
            )
            # the hull is redrawn when the active contacts change, else at ~1/10 of the rate
            if force or active != self._support_active or self.drawn % 10 == 0:
                self._support_active = active
                self._update_support(scene.support_polygon(contact_forces))
        self._last_wall = now
        self._last_t = t
        self.drawn += 1
        spent = time.perf_counter() - started
        self.draw_seconds += (spent - self.draw_seconds) / min(self.drawn, 20)
        cost = self.draw_seconds + self._sender.frame_seconds
        self.period = max(self.min_period, cost / self.budget)
        return True

    def _update_support(self, hull: np.ndarray | None) -> None:
        path = f"{self.scene.overlay_root}/support"
        previous = self._support
        if hull is None:
            if previous is not None:
                self._sender.put_command(
                    "delete", path, self._umsgpack.packb({"type": "delete", "path": path})
                )
            self._support = None
            return
        if (
            previous is not None
            and previous.shape == hull.shape
            and np.abs(previous - hull).max() < 1e-3
        ):
            return
        self._support = hull
        self._send_object(path, self.scene.support_polygon_object(hull))

    def flush(self, timeout: float | None = None) -> None:
        """Wait until everything queued has reached the server.

        Raises:
            ViewerError: The server did not take it within ``timeout`` [s].
        """
        self._sender.flush(self._timeout if timeout is None else timeout)

    def scene_html(self) -> str:
        """The server's current scene as a self-contained HTML page (meshcat ``get_scene``)."""
        self.flush()
        self._sender.stop()
        try:
            return self._connection.request(b"get_scene").decode("utf-8")
        finally:
            self._sender = _Sender(self._connection)
            self._sender.start()

    def close(self) -> None:
        """Stop the sender thread and the server this viewer started (idempotent)."""
        if self._sender.is_alive():
            with contextlib.suppress(ViewerError):
                self._sender.flush(2.0)
            self._sender.stop()
        self._connection.close()
        if self.server is not None:
            self.server.stop()

    def __enter__(self) -> Viewer:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __repr__(self) -> str:
        return (
            f"Viewer(robot={self.robot.name!r}, url={self.url!r}, drawn={self.drawn}, "
            f"skipped={self.skipped}, fps<={1 / self.period:.3g})"
        )
