"""What ``show``, ``design --show`` and ``studio`` share: the check of ``--host``, and serving until a signal.

:func:`serve_until_signal` starts a server, opens the browser, says where it is and on which interface, and waits
until Ctrl-C, SIGTERM or SIGHUP (or the server's death, exit code 1); the server is stopped on every way out.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from typing import Any

from orthorobots.exceptions import InvalidParameter

__all__ = ["check_host", "serve_until_signal"]


def check_host(host: str, resolve: bool = True) -> str:
    """``host`` when it is a usable ``--host`` value (and, with ``resolve``, resolves); else ``InvalidParameter``."""
    if not host or any(c.isspace() or ord(c) < 32 for c in host):
        raise InvalidParameter("--host", host, "an IP address or host name of this machine (default 127.0.0.1)")
    if resolve:
        import socket

        try:
            socket.getaddrinfo(host, None)
        except OSError:
            raise InvalidParameter("--host", host, "an IP address or a host name that resolves") from None
    return host


def serve_until_signal(start: Callable[[], Any], stop: Callable[[Any], None], *, url: Callable[[Any], str],
                       headline: Callable[[str], str], host: str, browser: bool, what: str, died: str) -> int:
    """Serve until Ctrl-C (exit code 0), SIGTERM or SIGHUP (128 + the signal), or the server's death (1).

    Parameters
    ----------
    start : callable
        Starts the server and returns it; it has ``alive()``.
    stop : callable
        Stops it; called with the server, or with None when ``start`` failed.
    url : callable
        The page's address of the server.
    headline : callable
        The line printed on stdout once it serves, from the address.
    host : str
        The address bound (a warning is printed when it is not a loopback one).
    browser : bool
        Open the page in a browser.
    what : str
        What other machines could open ("the scene"), for the warning.
    died : str
        The error line when the server stops by itself.
    """
    import signal
    import time

    from orthorobots._progress import quiet
    from orthorobots.scene.server import is_loopback

    def on_signal(signum, frame):
        raise SystemExit(128 + signum)

    previous = {sig: signal.signal(sig, on_signal) for sig in (signal.SIGTERM, signal.SIGHUP)}
    # Ctrl-C stops the server even when this process was started with SIGINT ignored (a background job of a
    # non-interactive shell inherits SIG_IGN, and Python then installs no KeyboardInterrupt handler).
    previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
    server = None
    try:
        server = start()
        address = url(server)
        if browser:
            from orthorobots.scene.browser import open_browser

            open_browser(address)
        print(headline(address), flush=True)
        if is_loopback(host):
            print(f"serving on {host} only (loopback); press Ctrl-C to stop", file=sys.stderr, flush=True)
        else:
            print(f"warning: serving on {host}, which is not a loopback address: other machines that can reach "
                  f"it can open {what}; press Ctrl-C to stop", file=sys.stderr, flush=True)
        with quiet():  # serving is not work in progress
            while server.alive():
                time.sleep(0.5)
        print(died, file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        stop(server)
        for sig, handler in previous.items():
            signal.signal(sig, handler)
