"""The parser: the program's options and one subcommand per entry of :data:`COMMANDS`.

:func:`build_parser` gives the whole parser (every command with every option: what ``--help`` shows and the docs'
CLI reference is generated from).  :func:`main` parses with the same table, but each command's options are added
only when that command is used (:class:`_CommandParser`): adding them imports the modules that own their choices
and defaults, so ``orthorobots --help`` imports no numpy, and each command only what it needs.
"""

from __future__ import annotations

import argparse

from orthorobots import __version__
from orthorobots.cli import analyze, design, show, studio, sweep
from orthorobots.cli._options import Command, add

__all__ = ["COMMANDS", "build_parser", "make_parser"]

#: The subcommands, in the order of ``orthorobots --help``.
COMMANDS: tuple[Command, ...] = (*analyze.COMMANDS, *show.COMMANDS, *studio.COMMANDS, *sweep.COMMANDS,
                                  *design.COMMANDS)

_DESCRIPTION = """\
orthorobots: regular dextrous workspace (RDW) and the index eta = a_RDW / rho_max of
3R orthogonal positioning manipulators (Zein, Wenger & Chablat), computed on Pinocchio.

Lengths (--d2 --d3 --r2 --r3 --d4) are in any unit you like: every result is in the
same unit, and eta and the ratios printed are unitless. Run `orthorobots COMMAND --help`
for a description and an example of each command."""

_EPILOG = """\
examples:
  orthorobots analyze --preset fig4-C --plot fig4-C.png
  orthorobots sweep --type C --grid 60 --plot C.svg
  orthorobots reproduce --out paper/"""


class _OneLineParser(argparse.ArgumentParser):
    """A bad command line is one line on stderr, ``orthorobots COMMAND: error: ...``, and exit code 2 (the usage is
    what ``--help`` is for)."""

    def error(self, message: str):
        self.exit(2, f"{self.prog}: error: {message}\n")


class _CommandParser(_OneLineParser):
    """The parser of one subcommand, whose options are added by ``add_options(parser)`` when it is first used (to
    parse, or to format its usage or help), or at once by :meth:`populate`."""

    def __init__(self, *args, add_options=None, **kwargs):
        super().__init__(*args, **kwargs)
        self._add_options = add_options

    def populate(self) -> _CommandParser:
        """Add the command's options (once), and ``--engine``, which every command takes."""
        add_options, self._add_options = self._add_options, None
        if add_options is not None:
            add_options(self)
            add(self, "--engine")
        return self

    def parse_known_args(self, args=None, namespace=None):
        self.populate()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self.populate()
        return super().format_usage()

    def format_help(self) -> str:
        self.populate()
        return super().format_help()



def make_parser(lazy: bool) -> argparse.ArgumentParser:
    """The parser of :data:`COMMANDS`; with ``lazy``, each command's options are added when it is first used."""
    parser = _OneLineParser(prog="orthorobots", description=_DESCRIPTION, epilog=_EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"orthorobots {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_CommandParser)
    for command in COMMANDS:
        p = sub.add_parser(command.name, help=command.help, description=command.description,
                           epilog="example:\n  " + command.example, add_options=command.options,
                           formatter_class=argparse.RawDescriptionHelpFormatter)
        p.set_defaults(func=command.run, parser=p)
        if not lazy:
            p.populate()
    return parser


def build_parser() -> argparse.ArgumentParser:
    """The whole parser of ``orthorobots``: every subcommand of :data:`COMMANDS` with all its options.

    Building it reads the defaults and choices of the options from the modules that own them (numpy, not the heavy
    libraries); nothing else happens.  ``parse_args(argv)`` gives the namespace :func:`main` runs (``args.func``).

    Examples
    --------
    >>> args = build_parser().parse_args(["analyze", "--preset", "fig4-C", "--json"])
    >>> args.command, args.json, args.resolution
    ('analyze', True, 64)
    """
    return make_parser(lazy=False)
