"""``orthorobots studio``: the design studio's page for a design, served on loopback until Ctrl-C or SIGTERM.

:func:`add_studio_command` adds the subcommand to the CLI's subparsers; a bad flag is one line on stderr and exit
code 2.
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_studio_command", "run_studio"]

_DESCRIPTION = """\
Open the design studio: one page where every free length of a 3R orthogonal design has a slider, and the
workspace half-section (regions by IK count, singular curves, the k^-1 = kmin curve, the regular square and the
RDW with what limits each), eta, the 3D robot and its revolved RDW follow each move. Hover the section for the IK
solutions of a point, click to pose the robot, Prove runs the interval proof. The URL holds the state. The server
binds 127.0.0.1 (another --host is reachable from other machines and gets a warning) and stops with Ctrl-C,
SIGTERM or the death of this process."""


def _one_line_error(parser: argparse.ArgumentParser):
    def error(message: str):
        print(f"{parser.prog}: error: {message}", file=sys.stderr)
        sys.exit(2)

    return error


def _studio_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.analysis.pipeline import DEFAULT_RESOLUTION
    from orthorobots.analysis.posture import POSTURES
    from orthorobots.analysis.rdw import METHODS
    from orthorobots.cli.main import _add_design_options, _int_range, _kmin
    from orthorobots.studio.state import MAX_RESOLUTION

    _add_design_options(p)
    p.add_argument("--kmin", type=_kmin, default=0.25, help="bound on k^-1 in the RDW (default 0.25)")
    p.add_argument("--method", choices=METHODS, default="global", help="square search (default global)")
    p.add_argument("--posture", choices=POSTURES, default="any", help="RDW rule (default any)")
    p.add_argument("--resolution", type=_int_range(16, MAX_RESOLUTION), default=DEFAULT_RESOLUTION,
                   help=f"grid steps across the reach (default {DEFAULT_RESOLUTION})")
    p.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                   help="address the server listens on (default 127.0.0.1)")
    p.add_argument("--port", type=_int_range(0, 65535), default=None,
                   help="port (default: the first free one from 7300; 0: any free port)")
    p.add_argument("--max-boxes", type=_int_range(1, 10**9), default=None,
                   help="box budget per square of the page's proofs (default: the certificate's)")
    p.add_argument("--no-browser", action="store_true", help="print the URL without opening a browser")


def add_studio_command(sub) -> argparse.ArgumentParser:
    """Add ``studio`` to the CLI's subparsers ``sub`` (its options are added when it is first used, as every
    command's) and return its parser."""
    p = sub.add_parser("studio", help="the design studio: sliders, the live section, eta and the 3D robot",
                       description=_DESCRIPTION, epilog="example:\n  orthorobots studio --preset fig12-C",
                       formatter_class=argparse.RawDescriptionHelpFormatter, add_options=_studio_options)
    p.error = _one_line_error(p)
    p.set_defaults(func=run_studio, parser=p)
    return p


def run_studio(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Serve the studio until Ctrl-C, SIGTERM or SIGHUP; the server child never outlives this process."""
    import signal
    import socket
    import time

    from orthorobots.cli.main import _design_from
    from orthorobots.exceptions import InvalidParameter
    from orthorobots.scene.server import is_loopback

    design = _design_from(args, parser)
    host = args.host
    if not host or any(c.isspace() or ord(c) < 32 for c in host):
        raise InvalidParameter("--host", host, "an IP address or host name of this machine (default 127.0.0.1)")
    try:
        socket.getaddrinfo(host, None)
    except OSError:
        raise InvalidParameter("--host", host, "an IP address or a host name that resolves") from None
    from orthorobots.studio import Studio, StudioState

    state = StudioState.from_design(design, preset=args.preset, kmin=args.kmin, method=args.method,
                                    posture=args.posture, resolution=args.resolution)

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGTERM, signal.SIGHUP)}
    previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
    studio = None
    try:
        studio = Studio(state, host=host, port=args.port, max_boxes=args.max_boxes)
        if not args.no_browser:
            from orthorobots.scene.browser import open_browser

            open_browser(studio.url)
        print(f"orthorobots studio: {studio.url}", flush=True)
        if is_loopback(host):
            print(f"serving on {host} only (loopback); press Ctrl-C to stop", file=sys.stderr, flush=True)
        else:
            print(f"warning: serving on {host}, which is not a loopback address: other machines that can reach "
                  "it can open the studio; press Ctrl-C to stop", file=sys.stderr, flush=True)
        while studio.alive():
            time.sleep(0.5)
        print("orthorobots studio: error: the server stopped", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        if studio is not None:
            studio.close()
        for sig, handler in previous.items():
            signal.signal(sig, handler)
