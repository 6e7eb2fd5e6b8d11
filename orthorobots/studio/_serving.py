"""The studio server's process and network helpers: its worker process's start, the ``Host`` names it answers, the
socket it binds, and the ``Server-Timing`` header of its answers (:mod:`orthorobots.studio.server` uses them)."""

from __future__ import annotations

import contextlib
import ctypes
import errno
import os
import signal
import socket
import sys

from orthorobots.scene.server import is_loopback, url_host

__all__ = ["DEFAULT_PORT", "WORKER_NICE", "allowed_hosts", "bind", "server_timing", "worker_start"]

#: First port tried (the next ones are tried when it is taken).
DEFAULT_PORT = 7300
_PORT_ATTEMPTS = 100
#: Niceness added to the topology's worker process (its half second of work yields to the page's requests).
WORKER_NICE = 10


def worker_start(server_pid: int) -> None:
    """A worker process of the server: SIGTERM when the server dies (Linux), and exit if it died already; elsewhere
    the worker ends at the end of its task pipe, which the server's death closes.  (Not the server's own watchdog:
    a worker's standard input is not a pipe from its parent.)"""
    if sys.platform.startswith("linux"):
        with contextlib.suppress(Exception):
            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGTERM, 0, 0, 0)  # PR_SET_PDEATHSIG
    if os.getppid() != server_pid:
        os._exit(0)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    with contextlib.suppress(OSError):  # background work: the page's section and 3D view come first
        os.nice(WORKER_NICE)


def server_timing(seconds: dict) -> str:
    """The ``Server-Timing`` header of a request's steps (:class:`orthorobots.studio.compute.Clock`): each step's
    wall time as ``name;dur=ms`` and its CPU time (of the thread that ran it) as ``name-cpu;dur=ms``."""
    return ", ".join(f"{name};dur={1e3 * t['wall']:.3f}, {name}-cpu;dur={1e3 * t['cpu']:.3f}"
                     for name, t in seconds.items())


def allowed_hosts(host: str, port: int) -> set[str]:
    """The ``Host`` headers that name this server: ``host:port`` and, for a loopback address, the loopback names;
    for an unspecified address (``0.0.0.0``, ``::``) also this machine's name and the addresses it resolves to."""
    names = {url_host(host)}
    if host in ("0.0.0.0", "::", ""):
        names = {"localhost", "127.0.0.1", "[::1]", socket.gethostname(), socket.getfqdn()}
        try:
            names |= {url_host(info[4][0]) for info in socket.getaddrinfo(socket.gethostname(), None)}
        except OSError:
            pass
    elif is_loopback(host):
        names |= {"localhost", "127.0.0.1", "[::1]"}
    return {f"{name}:{port}" for name in names}


def bind(host: str, port: int | None):
    """Listening sockets on ``host``: on ``port``, or on the first free port from :data:`DEFAULT_PORT` (then any)."""
    import tornado.netutil

    candidates = [port] if port is not None else [*range(DEFAULT_PORT, DEFAULT_PORT + _PORT_ATTEMPTS), 0]
    for candidate in candidates:
        try:
            return tornado.netutil.bind_sockets(candidate, address=host)
        except OSError as error:
            if error.errno != errno.EADDRINUSE or candidate == candidates[-1]:
                raise
    raise AssertionError("unreachable")  # pragma: no cover
