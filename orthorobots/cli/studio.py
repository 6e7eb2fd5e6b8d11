"""``orthorobots studio``: the design studio's page for a design, served on loopback until Ctrl-C or SIGTERM.

:data:`COMMANDS` declares the subcommand for the CLI's table (:mod:`orthorobots.cli._parser`); a bad flag is one line
on stderr and exit code 2, as for every command.
"""

from __future__ import annotations

import argparse

from orthorobots.cli._args import design_from
from orthorobots.cli._options import Command, add, add_design_options, int_range

__all__ = ["COMMANDS", "run_studio"]

_DESCRIPTION = """\
Open the design studio: one page where every free length of a 3R orthogonal design has a slider, and the
workspace half-section (regions by IK count, singular curves, the k^-1 = kmin curve, the regular square and the
RDW with what limits each), eta, the 3D robot and its revolved RDW follow each move. Hover the section for the IK
solutions of a point, click to pose the robot, Prove runs the interval proof. The URL holds the state. The server
binds 127.0.0.1 (another --host is reachable from other machines and gets a warning) and stops with Ctrl-C,
SIGTERM or the death of this process."""


def _studio_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.studio.state import MAX_RESOLUTION

    add_design_options(p)
    for name in ("--kmin", "--method", "--posture"):
        add(p, name)
    add(p, "--resolution", type=int_range(16, MAX_RESOLUTION))
    p.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                   help="address the server listens on (default 127.0.0.1)")
    p.add_argument("--port", type=int_range(0, 65535), default=None,
                   help="port (default: the first free one from 7300; 0: any free port)")
    p.add_argument("--max-boxes", type=int_range(1, 10**9), default=None,
                   help="box budget per square of the page's proofs (default: the certificate's)")
    add(p, "--no-browser")


def run_studio(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    """Serve the studio until Ctrl-C, SIGTERM or SIGHUP; the server child never outlives this process."""
    from orthorobots.cli._serve import check_host, serve_until_signal

    design = design_from(args, parser)
    host = check_host(args.host)
    from orthorobots.studio import Studio, StudioState

    state = StudioState.from_design(design, preset=args.preset, kmin=args.kmin, method=args.method,
                                    posture=args.posture, resolution=args.resolution)

    return serve_until_signal(lambda: Studio(state, host=host, port=args.port, max_boxes=args.max_boxes),
                              lambda studio: studio is not None and studio.close(), url=lambda studio: studio.url,
                              headline=lambda url: f"orthorobots studio: {url}", host=host,
                              browser=not args.no_browser, what="the studio",
                              died="orthorobots studio: error: the server stopped")


COMMANDS = (
    Command("studio", "the design studio: sliders, the live section, eta and the 3D robot", _DESCRIPTION,
            "orthorobots studio --preset fig12-C", _studio_options, run_studio),
)
