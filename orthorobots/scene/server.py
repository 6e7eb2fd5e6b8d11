"""The meshcat server we own: every socket on loopback (or the host asked for), and no process left behind.

meshcat 0.3.2's own server (``python -m meshcat.servers.zmqserver``, started by ``meshcat.Visualizer()``) listens on
every interface (``app.listen(port)`` without an address) and outlives its parent when that parent is killed. This
module replaces it:

- the child, ``python -m orthorobots.scene.server``, builds meshcat's websocket bridge (its ``ZMQWebSocketBridge``
  handlers and scene tree) but binds the web server with ``address=host`` and the ZMQ socket to ``127.0.0.1``
  always (the ZMQ socket only takes commands from this machine's parent process);
- it serves the scene's page (title and information panel, see :mod:`orthorobots.scene.page`) at ``/static/``, answers
  only requests whose ``Host`` header names the server (a guard against DNS rebinding, kept on every interface: see
  :func:`~orthorobots.scene._hosts.allowed_hosts`), and sends the animations after the objects they move;
- it dies with its parent: ``prctl(PR_SET_PDEATHSIG, SIGTERM)`` on Linux, and on every system a watchdog thread that
  exits when its standard input, a pipe whose other end only the parent holds, reaches end of file (which the kernel
  does when the parent dies, even by SIGKILL).

:class:`MeshcatServer` is the parent's side: it starts the child, reads the URLs it prints, sends it commands and
stops it. Once serving, the child writes nothing; set the environment variable ``ORTHOROBOTS_SERVER_LOG`` to a file
name to keep its log (tornado's requests and errors).
"""

from __future__ import annotations

import argparse
import atexit
import contextlib
import ctypes
import errno
import os
import signal
import subprocess
import sys
import threading
import warnings

import zmq

from orthorobots.exceptions import ServerError
from orthorobots.scene._hosts import allowed_hosts, check_allow_hosts, is_loopback, url_host

__all__ = ["MeshcatServer", "allowed_hosts", "check_allow_hosts", "die_with_parent", "is_loopback", "stop_child",
           "url_host"]

#: First port tried for the web server (meshcat's default); the next ones are tried when it is taken.
DEFAULT_PORT = 7000
_PORT_ATTEMPTS = 100
#: Seconds the parent waits for the child to print its URLs, and for it to exit when stopped.
START_TIMEOUT = 60.0
STOP_TIMEOUT = 5.0
_PR_SET_PDEATHSIG = 1




# ------------------------------------------------------------------------------------------------ the child process


def die_with_parent(parent_pid: int) -> None:
    """Exit when the parent dies: PR_SET_PDEATHSIG (Linux) and a watchdog on standard input (everywhere)."""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            libc = ctypes.CDLL(None, use_errno=True)
            libc.prctl(_PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(0)

    def watch() -> None:
        with contextlib.suppress(Exception):
            while sys.stdin.buffer.read(4096):
                pass
        os._exit(0)

    threading.Thread(target=watch, name="parent-watchdog", daemon=True).start()


def _bridge_class():
    """meshcat's ``ZMQWebSocketBridge``, bound to the addresses we choose and serving our page."""
    with warnings.catch_warnings():  # meshcat's server module imports the deprecated zmq.eventloop.ioloop
        warnings.filterwarnings("ignore", category=DeprecationWarning)
        import tornado.httpserver
        import tornado.ioloop
        import tornado.netutil
        import tornado.web
        from meshcat.servers import zmqserver
        from meshcat.servers.tree import SceneTree, walk
        from zmq.eventloop.zmqstream import ZMQStream

    class HostGuard:
        """Refuse requests whose Host header is not the server's own (DNS rebinding)."""

        def prepare(self):
            if self.request.host.lower() not in self.bridge_hosts:
                raise tornado.web.HTTPError(403, "unexpected Host header")
            return super().prepare()

    class PageHandler(HostGuard, tornado.web.RequestHandler):
        """The scene's page (meshcat's own index page until the parent sends one)."""

        def initialize(self, bridge):
            self.bridge = bridge
            self.bridge_hosts = bridge.allowed_hosts

        def get(self, *args):
            page = self.bridge.page
            if page is None:
                with open(os.path.join(zmqserver.VIEWER_ROOT, zmqserver.VIEWER_HTML), encoding="utf-8") as f:
                    page = f.read()
            self.set_header("Content-Type", "text/html; charset=utf-8")
            self.set_header("Cache-Control", "no-store, no-cache, must-revalidate, max-age=0")
            self.write(page)

    class FileHandler(HostGuard, zmqserver.StaticFileHandlerNoCache):
        """meshcat's viewer files (``main.min.js``)."""

        def initialize(self, bridge, **kwargs):
            self.bridge_hosts = bridge.allowed_hosts
            super().initialize(**kwargs)

    class SocketHandler(HostGuard, zmqserver.WebSocketHandler):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.bridge_hosts = self.bridge.allowed_hosts

        def open(self):
            self.bridge.websocket_pool.add(self)
            self.bridge.send_scene(self)

        def on_close(self):
            self.bridge.websocket_pool.discard(self)

    class Bridge(zmqserver.ZMQWebSocketBridge):
        """meshcat's bridge with its sockets bound by us (its ``__init__`` is not called)."""

        def __init__(self, host: str, port: int | None, allow_hosts=()):
            self.host = host
            self.page = None
            self.websocket_pool = set()
            self.tree = SceneTree()
            self.ioloop = tornado.ioloop.IOLoop.current()
            self.zmq_socket = self.context.socket(zmq.REP)
            zmq_port = self.zmq_socket.bind_to_random_port("tcp://127.0.0.1")
            self.zmq_url = f"tcp://127.0.0.1:{zmq_port}"
            self.zmq_stream = ZMQStream(self.zmq_socket)
            self.zmq_stream.on_recv(self.handle_zmq)
            sockets = None
            candidates = [port] if port is not None else [*range(DEFAULT_PORT, DEFAULT_PORT + _PORT_ATTEMPTS), 0]
            for candidate in candidates:
                try:
                    sockets = tornado.netutil.bind_sockets(candidate, address=host)
                    break
                except OSError as error:
                    if error.errno != errno.EADDRINUSE or candidate == candidates[-1]:
                        raise
            self.fileserver_port = sockets[0].getsockname()[1]
            self.allowed_hosts = allowed_hosts(host, self.fileserver_port, allow_hosts)
            self.app = self.make_app()
            self.server = tornado.httpserver.HTTPServer(self.app)
            self.server.add_sockets(sockets)
            self.web_url = f"http://{url_host(host)}:{self.fileserver_port}/static/"

        def make_app(self):
            return tornado.web.Application([
                (r"/static/(index\.html)?", PageHandler, {"bridge": self}),
                (r"/static/(.*)", FileHandler, {"bridge": self, "path": zmqserver.VIEWER_ROOT}),
                (r"/", SocketHandler, {"bridge": self}),
            ])

        def handle_zmq(self, frames):
            if frames[0] == b"set_page" and len(frames) == 3:
                self.page = frames[2].decode("utf-8")
                self.zmq_socket.send(b"ok")
                return
            super().handle_zmq(frames)

        def send_scene(self, websocket):
            animations = []
            for node in walk(self.tree):
                if node.object is not None:
                    websocket.write_message(node.object, binary=True)
                for p in node.properties:
                    websocket.write_message(p, binary=True)
                if node.transform is not None:
                    websocket.write_message(node.transform, binary=True)
                if node.animation is not None:
                    animations.append(node.animation)
            for data in animations:
                websocket.write_message(data, binary=True)

    return Bridge


def main(argv: list[str] | None = None) -> int:
    """Entry point of the child process: ``python -m orthorobots.scene.server --host H --parent-pid P``."""
    parser = argparse.ArgumentParser(prog="python -m orthorobots.scene.server", description=__doc__.splitlines()[0])
    parser.add_argument("--host", default="127.0.0.1")
    parser.add_argument("--port", type=int, default=None)
    parser.add_argument("--parent-pid", type=int, required=True)
    parser.add_argument("--allow-host", action="append", default=[])
    args = parser.parse_args(argv)
    die_with_parent(args.parent_pid)
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop (Ctrl-C reaches it, not us)
    try:
        bridge = _bridge_class()(args.host, args.port, args.allow_host)
    except Exception as error:  # one line for the parent, then leave at once (the watchdog thread holds stdin)
        print(f"{type(error).__name__}: {error}", file=sys.stderr, flush=True)
        os._exit(2)
    print(f"zmq_url={bridge.zmq_url}", flush=True)
    print(f"web_url={bridge.web_url}", flush=True)
    # Nobody reads our output any more: send it (tornado's logs included) to /dev/null rather than fill a pipe, or
    # to the file named by the environment variable ORTHOROBOTS_SERVER_LOG.
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    log = os.environ.get("ORTHOROBOTS_SERVER_LOG")
    os.dup2(os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND, 0o600) if log else devnull, 2)
    if log:
        import logging

        logging.basicConfig(level=logging.INFO)
    bridge.run()
    os._exit(0)


# ------------------------------------------------------------------------------------------------ the parent's side


def stop_child(proc: subprocess.Popen) -> None:
    """Stop a server child: end of its watchdog pipe (its stdin), then SIGTERM, then SIGKILL after
    :data:`STOP_TIMEOUT`; wait for it and close its pipes.  Idempotent."""
    if proc.stdin is not None and not proc.stdin.closed:
        with contextlib.suppress(OSError):
            proc.stdin.close()
    if proc.poll() is None:
        with contextlib.suppress(ProcessLookupError):
            proc.terminate()
        try:
            proc.wait(STOP_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    for stream in (proc.stdout, proc.stderr):
        if stream is not None and not stream.closed:
            stream.close()


class MeshcatServer:
    """A running :mod:`orthorobots.scene.server` child process, and a connection to it.

    Parameters
    ----------
    host : str
        Address the web server binds (default ``127.0.0.1``); the ZMQ socket is always on ``127.0.0.1``.
    port : int, optional
        Web server port; by default the first free one from 7000 (0: any free one).
    allow_hosts : sequence of str
        More names the page may be reached by (``Host`` headers), besides those of :func:`allowed_hosts`.

    Attributes
    ----------
    process : subprocess.Popen
    zmq_url, web_url : str

    Raises
    ------
    ServerError
        If the child exits before it is ready (its last line of error is in the message), or prints nothing for
        :data:`START_TIMEOUT` seconds.
    InvalidParameter
        For an ``allow_hosts`` entry that is not a host name (see :func:`check_allow_hosts`).
    """

    def __init__(self, host: str = "127.0.0.1", port: int | None = None, allow_hosts=()) -> None:
        self.host = host
        args = [sys.executable, "-u", "-m", "orthorobots.scene.server",
                "--host", host, "--parent-pid", str(os.getpid())]
        if port is not None:
            args += ["--port", str(port)]
        for name in check_allow_hosts(allow_hosts):
            args += [f"--allow-host={name}"]
        # stdin is the watchdog's pipe: only this process holds its write end (close_fds keeps it out of others).
        self.process = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        start_new_session=True, close_fds=True)
        atexit.register(self.close)
        self._socket = None
        try:
            urls = self._read_urls()
        except BaseException:
            self.close()
            raise
        self.zmq_url, self.web_url = urls["zmq_url"], urls["web_url"]
        self.process.stdout.close()
        self.process.stderr.close()
        self._socket = zmq.Context.instance().socket(zmq.REQ)
        self._socket.setsockopt(zmq.LINGER, 0)
        self._socket.connect(self.zmq_url)

    def _read_urls(self) -> dict:
        urls: dict = {}
        timer = threading.Timer(START_TIMEOUT, self.process.kill)
        timer.start()
        try:
            while len(urls) < 2:
                line = self.process.stdout.readline().decode("utf-8", "replace").strip()
                if not line:
                    self.process.wait()
                    error = self.process.stderr.read().decode("utf-8", "replace").strip().splitlines()
                    raise ServerError(f"the meshcat server for --host {self.host} exited before it was ready"
                                       + (f": {error[-1]}" if error else ""))
                key, _, value = line.partition("=")
                if key in ("zmq_url", "web_url"):
                    urls[key] = value
        finally:
            timer.cancel()
        return urls

    @property
    def pid(self) -> int:
        """Process id of the child."""
        return self.process.pid

    def alive(self) -> bool:
        """True while the child runs."""
        return self.process.poll() is None

    def request(self, *frames: bytes) -> bytes:
        """Send one multipart message to the child's ZMQ socket and return its answer."""
        self._socket.send_multipart(list(frames))
        return self._socket.recv()

    def send_commands(self, commands) -> None:
        """Send ``(type, path, msgpack data)`` meshcat commands (e.g.
        :meth:`orthorobots.scene.page.Recorder.commands`)."""
        for kind, path, data in commands:
            answer = self.request(kind.encode("utf-8"), path.encode("utf-8"), data)
            if answer != b"ok":
                raise ServerError(f"the meshcat server refused {kind} {path}: {answer!r}")

    def set_page(self, page: str) -> None:
        """Serve ``page`` (an :func:`orthorobots.scene.page.page_html` with ``live=True``) at ``/static/``."""
        self.request(b"set_page", b"", page.encode("utf-8"))

    def close(self) -> None:
        """Stop the child (end of its watchdog pipe, then SIGTERM, then SIGKILL) and wait for it. Idempotent."""
        if self._socket is not None:
            self._socket.close(linger=0)
            self._socket = None
        stop_child(self.process)
        with contextlib.suppress(Exception):
            atexit.unregister(self.close)


if __name__ == "__main__":  # pragma: no cover - run as the child process
    sys.exit(main())
