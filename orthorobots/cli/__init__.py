"""The command line: ``orthorobots COMMAND`` (:func:`main`) and its parser (:func:`build_parser`, which the docs'
CLI reference is generated from).

One module per group of commands: :mod:`~orthorobots.cli.analyze` (urdf, analyze, certify, classify, compare),
:mod:`~orthorobots.cli.show`, :mod:`~orthorobots.cli.sweep` (sweep, reproduce) and :mod:`~orthorobots.cli.design`
(optimize, design); the options they share, with their validators and the checks run before any work, are declared
once in :mod:`orthorobots.cli._options`, the table of commands is :data:`orthorobots.cli._parser.COMMANDS`.
"""

from orthorobots.cli._main import main
from orthorobots.cli._parser import build_parser

__all__ = ["build_parser", "main"]
