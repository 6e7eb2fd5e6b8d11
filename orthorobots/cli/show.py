"""``show``: the 3D scene of a design or of a robot's positioning chain (``--robot``/``--urdf``, as ``analyze`` takes
them) in meshcat, served live on 127.0.0.1 or written as an offline page; and the serving loop that ``design --show``
shares."""

from __future__ import annotations

import argparse
import sys

from orthorobots.cli._args import analysis_options, target_from, wrote
from orthorobots.cli._options import Command, add, add_analysis_options, add_chain_options, add_design_options
from orthorobots.cli._serve import check_host, serve_until_signal
from orthorobots.exceptions import InvalidParameter

__all__ = ["COMMANDS", "serve_until_stopped"]


def _show_options(p: argparse.ArgumentParser) -> None:
    add_design_options(p)
    add_analysis_options(p)
    add_chain_options(p)
    add(p, "--html", help="write a self-contained offline page (.html) and exit; no server is started")
    add(p, "--no-browser")
    p.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                   help="address the live viewer listens on (default 127.0.0.1; another one is reachable from "
                        "other machines and gets a warning)")
    p.add_argument("--allow-host", action="append", default=[], metavar="NAME", dest="allow_host",
                   help="a host name the page may also be opened by (repeatable); the address bound and this "
                        "machine's own names are always allowed, any other Host header is refused")


def _show(args, parser) -> int:
    target = target_from(args, parser)  # --html was checked before (an empty one is an error, not "no page")
    from orthorobots.scene.server import check_allow_hosts

    host = check_host(args.host, resolve=args.html is None)
    try:
        allow = check_allow_hosts(args.allow_host)
    except InvalidParameter as error:  # name the option as the user spells it
        raise InvalidParameter("--allow-host", error.value, error.allowed) from None
    from orthorobots.analysis.pipeline import analyze

    result = analyze(target, options=analysis_options(args))
    if args.html is not None:
        from orthorobots.scene.scene import write_html

        wrote(args.html, lambda: write_html(result, args.html, name=args.preset),
              " (self-contained page, works offline)", stream=sys.stdout)
        return 0
    return serve_until_stopped(result, args.preset, args.no_browser, host, allow_hosts=allow)


def serve_until_stopped(result, name: str | None, no_browser: bool, host: str, task=None, allow_hosts=()) -> int:
    """Serve the scene of ``result`` until Ctrl-C, SIGTERM or SIGHUP; the server child never outlives this process.

    ``name`` labels the scene (a preset's name, or None), ``task`` is the task rectangle of ``design --show``.
    """
    from orthorobots.analysis.report import analysis_label
    from orthorobots.scene.live import serve, stop_servers

    label = f"{name} ({analysis_label(result)})" if name else analysis_label(result)
    return serve_until_signal(lambda: serve(result, name=name, host=host, task=task, allow_hosts=allow_hosts),
                              lambda server: stop_servers(), url=lambda server: server.web_url,
                              headline=lambda url: f"meshcat scene of {label}, eta = {result.eta:.3f}: {url}",
                              host=host, browser=not no_browser, what="the scene",
                              died="orthorobots show: error: the meshcat server stopped")


COMMANDS = (
    Command("show", "3D scene in meshcat: the robot, its workspace, the revolved RDW",
            "Open the 3D scene of a design or of a robot's positioning chain (--robot/--urdf) in meshcat\n"
            "(server on 127.0.0.1 only), or write it as a self-contained offline page with --html.",
            "orthorobots show --preset fig12-C --html scene.html", _show_options, _show),
)
