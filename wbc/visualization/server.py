"""A meshcat server bound to 127.0.0.1 only, started as a child process.

meshcat 0.3.2's ``ZMQWebSocketBridge(host=...)`` binds its ZeroMQ socket to ``host`` but its
web server with ``app.listen(port)``, i.e. on every interface: anyone on the network could
watch (and, through the websocket, talk to) the viewer. :class:`LocalBridge` binds both to
127.0.0.1, taking the first free port from the requested ones (``port in use → next``).

:func:`start_server` runs :func:`main` in a child Python (``--zmq-port N --web-port M``): it prints
``zmq_url=...`` and ``web_url=...`` (the lines :func:`start_server` reads), then serves.
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import os
import selectors
import struct
import subprocess
import sys
import time
from dataclasses import dataclass, field
from typing import Any

from ..exceptions import InvalidParameter, WbcError
from ._optional import import_optional

LOCALHOST = "127.0.0.1"
DEFAULT_ZMQ_PORT = 6000
DEFAULT_WEB_PORT = 7000
PORT_ATTEMPTS = 100
#: First frame of a multipart message holding several commands (wbc's server only).
BATCH_COMMAND = b"wbc_batch"


def pack_batch(items: list[tuple[str, str, bytes]]) -> bytes:
    """Several meshcat commands in one ZeroMQ frame: per command ``>BHI`` lengths + bytes."""
    parts = []
    for kind, path, data in items:
        k, p = kind.encode("utf-8"), path.encode("utf-8")
        parts += [struct.pack(">BHI", len(k), len(p), len(data)), k, p, data]
    return b"".join(parts)


def unpack_batch(blob: bytes) -> list[tuple[str, str, bytes]]:
    """Inverse of :func:`pack_batch`.

    Raises:
        ValueError: The blob is truncated.
    """
    out, offset, view = [], 0, memoryview(blob)
    header = struct.Struct(">BHI")
    while offset < len(blob):
        nk, np_, nd = header.unpack_from(blob, offset)
        offset += header.size
        end = offset + nk + np_ + nd
        if end > len(blob):
            raise ValueError("truncated batch")
        kind = bytes(view[offset : offset + nk]).decode("utf-8")
        path = bytes(view[offset + nk : offset + nk + np_]).decode("utf-8")
        out.append((kind, path, bytes(view[offset + nk + np_ : end])))
        offset = end
    return out


class ViewerError(WbcError, RuntimeError):
    """The meshcat server could not be started or stopped answering."""


def _make_bridge_class() -> Any:
    zmqserver = import_optional("meshcat.servers.zmqserver", package="meshcat", extra="viz")
    tornado_web = import_optional("tornado.web", package="meshcat", extra="viz")
    tornado_ioloop = import_optional("tornado.ioloop", package="meshcat", extra="viz")

    class LocalBridge(zmqserver.ZMQWebSocketBridge):  # type: ignore[name-defined]
        """meshcat's bridge with its web and ZeroMQ sockets bound to 127.0.0.1 only."""

        def __init__(self, zmq_port: int = DEFAULT_ZMQ_PORT, web_port: int = DEFAULT_WEB_PORT):
            # Same state as ZMQWebSocketBridge.__init__, without its all-interfaces listen().
            self.host = LOCALHOST
            self.websocket_pool: set[Any] = set()
            self.app = self.make_app()
            self.ioloop = tornado_ioloop.IOLoop.current()

            def bind_zmq(port: int) -> Any:
                return self.setup_zmq(f"tcp://{LOCALHOST}:{port}")

            (self.zmq_socket, self.zmq_stream, self.zmq_url), self.zmq_port = (
                zmqserver.find_available_port(bind_zmq, zmq_port, PORT_ATTEMPTS)
            )

            def listen(port: int) -> Any:
                return self.app.listen(port, address=LOCALHOST)

            _, self.fileserver_port = zmqserver.find_available_port(
                listen, web_port, PORT_ATTEMPTS
            )
            self.web_url = f"http://{LOCALHOST}:{self.fileserver_port}/static/"
            self.tree = zmqserver.SceneTree()

        def handle_zmq(self, frames: list[Any]) -> None:
            """Handle meshcat's commands and ``wbc_batch`` (see :func:`pack_batch`).

            A batch applies several commands with one reply, so that a frame of N transforms
            costs one round trip instead of N.
            """
            if bytes(frames[0]) != BATCH_COMMAND:
                super().handle_zmq(frames)
                return
            try:
                items = unpack_batch(bytes(frames[1]))
            except (IndexError, ValueError, struct.error) as err:
                self.zmq_socket.send(f"error: bad batch ({err})".encode())
                return
            for kind, path, data in items:
                if kind not in zmqserver.MESHCAT_COMMANDS:
                    self.zmq_socket.send(b"error: unrecognized command in batch")
                    return
                self._apply(kind, path.encode("utf-8"), data)
            self.zmq_socket.send(b"ok")

        def _apply(self, kind: str, path_frame: Any, data: Any) -> None:
            # the scene-tree bookkeeping of ZMQWebSocketBridge.handle_zmq, without the reply
            data = bytes(data)
            path = [p for p in bytes(path_frame).decode("utf-8").split("/") if p]
            node = zmqserver.find_node(self.tree, path)
            if not (kind == "set_object" and node.object and node.object == data):
                self.forward_to_websockets((kind, path_frame, data))
            if kind == "set_transform":
                node.transform = data
            elif kind == "set_object":
                node.object = data
                node.properties = []
            elif kind == "set_property":
                node.properties.append(data)
            elif kind == "set_animation":
                node.animation = data
            elif kind == "delete":
                if path:
                    parent = zmqserver.find_node(self.tree, path[:-1])
                    if path[-1] in parent:
                        del parent[path[-1]]
                else:
                    self.tree = zmqserver.SceneTree()

        def make_app(self) -> Any:
            return tornado_web.Application(
                [
                    (
                        r"/static/(.*)",
                        zmqserver.StaticFileHandlerNoCache,
                        {"path": zmqserver.VIEWER_ROOT, "default_filename": zmqserver.VIEWER_HTML},
                    ),
                    (r"/", zmqserver.WebSocketHandler, {"bridge": self}),
                ]
            )

    return LocalBridge


@dataclass
class ServerProcess:
    """A running meshcat server started by :func:`start_server`.

    Attributes:
        zmq_url: ``tcp://127.0.0.1:<port>`` to send commands to.
        web_url: ``http://127.0.0.1:<port>/static/`` to open in a browser.
        process: The child process.
    """

    zmq_url: str
    web_url: str
    process: subprocess.Popen[bytes] = field(repr=False)

    @property
    def web_port(self) -> int:
        """The port of the web server."""
        return int(self.web_url.rsplit(":", 1)[1].split("/", 1)[0])

    @property
    def zmq_port(self) -> int:
        """The port of the ZeroMQ socket."""
        return int(self.zmq_url.rsplit(":", 1)[1])

    def stop(self) -> None:
        """Terminate the server (idempotent)."""
        if self.process.poll() is None:
            self.process.terminate()
            try:
                self.process.wait(timeout=5)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()
        for stream in (self.process.stdout, self.process.stderr):
            if stream is not None:
                stream.close()


def _check_port(name: str, port: int | None, default: int) -> int:
    if port is None:
        return default
    if not isinstance(port, int) or not 1 <= port <= 65535 - PORT_ATTEMPTS:
        raise InvalidParameter(
            name, port, f"must be an integer port in [1, {65535 - PORT_ATTEMPTS}]"
        )
    return port


def start_server(
    web_port: int | None = None, zmq_port: int | None = None, timeout: float = 20.0
) -> ServerProcess:
    """Start a localhost-only meshcat server in a child process.

    Args:
        web_port: First port tried for the web server (then the next ones); default 7000.
        zmq_port: First port tried for the ZeroMQ socket; default 6000.
        timeout: Seconds to wait for the server to report its URLs.

    Raises:
        InvalidParameter: A port is out of range.
        MissingDependency: meshcat is not installed (extra ``viz``).
        ViewerError: The server did not start.
    """
    web = _check_port("port", web_port, DEFAULT_WEB_PORT)
    zmq = _check_port("zmq_port", zmq_port, DEFAULT_ZMQ_PORT)
    import_optional("meshcat.servers.zmqserver", package="meshcat", extra="viz")
    entry = f"import sys; from {__name__} import main; main(sys.argv[1:])"
    args = [sys.executable, "-u", "-c", entry, "--web-port", str(web), "--zmq-port", str(zmq)]
    process = subprocess.Popen(
        args,
        stdout=subprocess.PIPE,
        stderr=subprocess.DEVNULL,
        env=dict(os.environ),
        start_new_session=True,
    )
    urls: dict[str, str] = {}
    deadline = time.monotonic() + timeout
    if process.stdout is None:  # pragma: no cover - Popen with PIPE always has it
        raise ViewerError("no pipe to the meshcat server")
    fd = process.stdout.fileno()
    pending = b""
    with selectors.DefaultSelector() as selector:
        selector.register(fd, selectors.EVENT_READ)
        while len(urls) < 2:
            remaining = deadline - time.monotonic()
            if remaining <= 0 or not selector.select(remaining):
                process.kill()
                process.wait()
                raise ViewerError(f"the meshcat server did not start within {timeout} s")
            chunk = os.read(fd, 4096)
            if not chunk:
                process.wait()
                raise ViewerError(f"the meshcat server exited with code {process.returncode}")
            pending += chunk
            *lines, pending = pending.split(b"\n")
            for line in lines:
                key, _, value = line.decode("utf-8", "replace").strip().partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
    server = ServerProcess(urls["zmq_url"], urls["web_url"], process)
    atexit.register(server.stop)
    return server


def main(argv: list[str] | None = None) -> None:
    """Serve until terminated (entry point of ``python -m wbc.visualization.server``)."""
    parser = argparse.ArgumentParser(description="localhost-only meshcat server")
    parser.add_argument("--zmq-port", type=int, default=DEFAULT_ZMQ_PORT)
    parser.add_argument("--web-port", type=int, default=DEFAULT_WEB_PORT)
    options = parser.parse_args(argv)
    bridge = _make_bridge_class()(zmq_port=options.zmq_port, web_port=options.web_port)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    with contextlib.suppress(KeyboardInterrupt):
        bridge.run()


if __name__ == "__main__":
    main()
