"""The command line: ``orthorobots SUBCOMMAND`` (:func:`main`), and its parser (:func:`build_parser`, which the docs'
CLI reference is generated from)."""

from orthorobots.cli.main import build_parser, main

__all__ = ["build_parser", "main"]
