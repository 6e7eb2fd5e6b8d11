"""Starting and stopping the studio: :class:`Studio` runs :mod:`orthorobots.studio.server` as a child process that
never outlives this one, and gives the page's URL for a design.

Examples
--------
In Jupyter, the page embeds as an IFrame of its loopback URL::

    from IPython.display import IFrame
    from orthorobots.studio import Studio

    studio = Studio(preset="fig12-C")
    IFrame(studio.url, width="100%", height=820)
    # ... later: studio.close()
"""

from __future__ import annotations

import atexit
import contextlib
import os
import subprocess
import sys
import threading

from orthorobots.scene.server import START_TIMEOUT, ServerError, stop_child
from orthorobots.studio.state import StudioState

__all__ = ["Studio"]


class Studio:
    """A running studio server (a child process) and the URL of its page.

    Parameters
    ----------
    state : StudioState, optional
        The design the page opens with (default: ``preset``'s, or the paper's fig12-C).
    preset : str, optional
        A preset's name, when no ``state`` is given.
    host : str
        Address the server binds (default ``127.0.0.1``).
    port : int, optional
        Its port (default: the first free one from :data:`orthorobots.studio.server.DEFAULT_PORT`).
    max_boxes : int, optional
        Box budget per square of the page's proofs (default: the certificate's).

    Attributes
    ----------
    url : str
        The page of ``state``; the page keeps its state in this URL's query.
    base_url : str
        The server's root, ``http://host:port/``.

    Raises
    ------
    ServerError
        When the child cannot listen (its one-line error is in the message) or prints nothing for a minute.
    """

    def __init__(self, state: StudioState | None = None, preset: str | None = None, host: str = "127.0.0.1",
                 port: int | None = None, max_boxes: int | None = None) -> None:
        self.state = state if state is not None else StudioState.from_query({"preset": preset} if preset else {})
        self.host = host
        args = [sys.executable, "-u", "-m", "orthorobots.studio.server", "--host", host, "--parent-pid",
                str(os.getpid()), "--warm", self.state.query()]
        if port is not None:
            args += ["--port", str(port)]
        if max_boxes is not None:
            args += ["--max-boxes", str(int(max_boxes))]
        # stdin is the watchdog's pipe: only this process holds its write end (close_fds keeps it out of others).
        self.process = subprocess.Popen(args, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                                        start_new_session=True, close_fds=True)
        atexit.register(self.close)
        try:
            self.base_url = self._read_url()
        except BaseException:
            self.close()
            raise
        self.process.stdout.close()
        self.process.stderr.close()
        self.url = f"{self.base_url}?{self.state.query()}"

    def _read_url(self) -> str:
        timer = threading.Timer(START_TIMEOUT, self.process.kill)
        timer.start()
        try:
            while True:
                line = self.process.stdout.readline().decode("utf-8", "replace").strip()
                if not line:
                    self.process.wait()
                    error = self.process.stderr.read().decode("utf-8", "replace").strip().splitlines()
                    raise ServerError(f"the studio server for --host {self.host} exited before it was ready"
                                      + (f": {error[-1]}" if error else ""))
                key, _, value = line.partition("=")
                if key == "url":
                    return value
        finally:
            timer.cancel()

    @property
    def pid(self) -> int:
        """Process id of the server."""
        return self.process.pid

    def alive(self) -> bool:
        """True while the server runs."""
        return self.process.poll() is None

    def close(self) -> None:
        """Stop the server (end of its watchdog pipe, then SIGTERM, then SIGKILL) and wait for it. Idempotent."""
        stop_child(self.process)
        with contextlib.suppress(Exception):
            atexit.unregister(self.close)

    def __enter__(self) -> Studio:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def _repr_html_(self) -> str:  # Jupyter: the page itself
        return f'<iframe src="{self.url}" width="100%" height="820" style="border: 0"></iframe>'
