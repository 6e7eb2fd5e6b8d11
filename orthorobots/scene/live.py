"""The scene served live: :func:`serve` sends a scene built by :func:`orthorobots.scene.scene.build_scene` to a
loopback :class:`orthorobots.scene.server.MeshcatServer` child process, :func:`show` also opens a browser tab, and
:func:`stop_servers` stops every server they started (the servers also stop when this process ends or dies).
"""

from __future__ import annotations

from orthorobots.analysis.pipeline import Analysis
from orthorobots.scene.motion import DEFAULT_FRAMES
from orthorobots.scene.page import page_html
from orthorobots.scene.scene import build_scene

__all__ = ["serve", "show", "stop_servers"]

#: Servers started by :func:`serve`, kept until :func:`stop_servers`.
_LIVE: list = []


def serve(analysis: Analysis, frames: int = DEFAULT_FRAMES, cutaway: bool = True, name: str | None = None,
          host: str = "127.0.0.1", port: int | None = None, task=None, allow_hosts=()):
    """Serve the scene of ``analysis`` live and return the server (:class:`orthorobots.scene.server.MeshcatServer`).

    The scene is built in memory, then sent to a new server child process with the live page (title and panel).
    The server runs until :func:`stop_servers`, the end of the Python process, or that process's death.

    Parameters
    ----------
    analysis : Analysis
    frames, cutaway, name
        See :func:`orthorobots.scene.scene.build_scene`.
    host : str
        Address the web server binds; the ZMQ socket is always on 127.0.0.1.
    port : int, optional
        Web server port (default: the first free one from 7000).
    allow_hosts : sequence of str
        Host names the page may be asked for beside the bound address's and this machine's own names (the Host
        guard is on for every interface; see :func:`orthorobots.scene.server.allowed_hosts`).
    """
    from orthorobots.scene.server import MeshcatServer

    scene = build_scene(analysis, frames=frames, cutaway=cutaway, name=name, task=task)
    server = MeshcatServer(host=host, port=port, allow_hosts=allow_hosts)
    try:
        server.send_commands(scene.vis.window.commands())
        server.set_page(page_html(scene.title, scene.panel, live=True))
    except BaseException:
        server.close()
        raise
    _LIVE.append(server)
    return server


def show(analysis: Analysis, open_browser: bool = True, frames: int = DEFAULT_FRAMES, cutaway: bool = True,
         name: str | None = None, host: str = "127.0.0.1", allow_hosts=()) -> str:
    """Serve the scene of ``analysis`` live (see :func:`serve`) and return the viewer's URL.

    With ``open_browser`` a browser tab is opened when a graphical browser is available
    (:func:`orthorobots.scene.browser.open_browser`); having none is not an error.

    Returns
    -------
    str
        The URL, e.g. ``http://127.0.0.1:7000/static/``.
    """
    from orthorobots.scene.browser import open_browser as _open

    url = serve(analysis, frames=frames, cutaway=cutaway, name=name, host=host, allow_hosts=allow_hosts).web_url
    if open_browser:
        _open(url)
    return url


def stop_servers() -> int:
    """Stop the servers started by :func:`serve` and :func:`show`; return how many were stopped."""
    n = 0
    while _LIVE:
        _LIVE.pop().close()
        n += 1
    return n
