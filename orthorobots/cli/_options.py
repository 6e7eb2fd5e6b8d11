"""The command line's typed argument validators and its options, each declared once.

An option that several commands take (``--jobs``, ``--json``, ``--resolution``, ``--plot``, ...) is one entry of
:data:`OPTIONS`; a command adds it with :func:`add`, overriding only what differs (its default, its help).  A value
that belongs to the numerics (``DEFAULT_KMIN``, the postures, the backends) is named in its entry by module and
attribute (:class:`Deferred`) and read when the option is added, so that ``orthorobots --help`` imports no numpy.

An entry may carry a ``check``, run on the parsed value before any work (:func:`preflight`): the output paths
(:mod:`orthorobots._paths`, the one place that says what an output may be) and ``--jobs`` (at most the cores).
Checks raise :class:`~orthorobots.exceptions.InvalidParameter` naming the option, printed as one line.
"""

from __future__ import annotations

import argparse
import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

from orthorobots._paths import FIGURE_SUFFIXES, HTML_SUFFIXES, URDF_SUFFIXES, check_output_folder, check_output_path
from orthorobots.robot.design import PARAMETERS, PRESETS

__all__ = ["FAMILY_HELP", "OPTIONS", "PLOT_HELP", "Command", "Deferred", "Option", "add", "add_analysis_options",
           "add_chain_options", "add_design_options", "family_selector", "int_range", "interval", "jobs", "kmin",
           "length", "output_file", "positive_length", "preflight", "preset_name", "robot_name", "value_range"]

#: Smallest section resolution (``AnalysisOptions`` allows 16 to its ``MAX_RESOLUTION``).
MIN_RESOLUTION = 16
_PIPELINE = "orthorobots.analysis.pipeline"


# -- typed argument validators -------------------------------------------------------------------------------------
def _plain(text: str) -> str:
    """``text`` when it is written the plain way, else a ValueError: ASCII digits only and no ``_`` (Python's
    ``float`` and ``int`` would also take ``1_5`` as 15 and Arabic or full-width digits as numbers)."""
    if not text.isascii() or "_" in text:
        raise ValueError(text)
    return text


def _number(text: str, allowed: str) -> float:
    try:
        return float(_plain(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number ({allowed})") from None


def length(text: str) -> float:
    """A finite length >= 0."""
    value = _number(text, "a length >= 0")
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a finite length >= 0")
    return value


def positive_length(text: str) -> float:
    """A finite length > 0 (``--d4``)."""
    value = length(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: d4 > 0 (with d4 = 0 the robot is always singular)")
    return value


def kmin(text: str) -> float:
    """A bound on k^-1, 0 < kmin < 1."""
    value = _number(text, "0 < kmin < 1")
    if not (math.isfinite(value) and 0 < value < 1):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: 0 < kmin < 1")
    return value


def int_range(low: int, high: int) -> Callable[[str], int]:
    """A validator of an integer from ``low`` to ``high``."""
    def parse(text: str) -> int:
        try:
            value = int(_plain(text))
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer ({low} to {high})") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is not allowed: an integer from {low} to {high}")
        return value

    return parse


def jobs(text: str) -> int:
    """-1 (all cores) or a count >= 1; the bound by the cores is checked before any work (:func:`preflight`)."""
    try:
        value = int(_plain(text))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (-1 for all cores, or >= 1)") from None
    if value == 0 or value < -1:
        raise argparse.ArgumentTypeError(f"{value} is not allowed: -1 (all cores) or a count >= 1")
    return value


def _pair(text: str, example: str, allowed: str, lowest: float) -> tuple[float, float]:
    try:
        lo, hi = (float(_plain(v)) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not {example}") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lowest < lo < hi):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: {allowed}")
    return lo, hi


def value_range(text: str) -> tuple[float, float]:
    """``LO:HI`` with 0 < LO < HI (a range of lengths or ratios)."""
    return _pair(text, "LO:HI (two numbers, e.g. 0.5:5)", "LO:HI with 0 < LO < HI", 0.0)


def interval(text: str) -> tuple[float, float]:
    """``A:B`` with A < B (a task range; may be negative)."""
    return _pair(text, "A:B (two numbers, e.g. 0.5:1.5)", "A:B with A < B", -math.inf)


def preset_name(text: str) -> str:
    """One of the paper's preset designs."""
    if text not in PRESETS:
        raise argparse.ArgumentTypeError(f"unknown preset {text!r}; available: {', '.join(PRESETS)}")
    return text


def robot_name(text: str) -> str:
    """An example-robot-data robot with a default positioning chain."""
    from orthorobots.analysis.chain import ROBOT_CHAINS

    if text not in ROBOT_CHAINS:
        raise argparse.ArgumentTypeError(f"no default chain for robot {text!r}; available: {', '.join(ROBOT_CHAINS)}")
    return text


def family_selector(text: str) -> str:
    """A family as ``Design.family`` spells it, ``general``, a type, ``types`` or ``all``."""
    from orthorobots.exceptions import InvalidParameter
    from orthorobots.robot.families import family

    if text in ("all", "types"):
        return text
    try:
        family(text)
    except InvalidParameter as error:
        raise argparse.ArgumentTypeError(error.allowed) from None
    return text


# -- checks run before any work ------------------------------------------------------------------------------------
def output_file(suffixes=None, stdout: str | None = None) -> Callable[[object, str], None]:
    """The check of an output file option: :func:`~orthorobots._paths.check_output_path` (``stdout``: the value
    that means standard output, e.g. ``"-"``)."""
    def check(value, flag: str) -> None:
        if stdout is None or value != stdout:
            check_output_path(value, flag, suffixes=suffixes)

    return check


def _check_jobs(value, flag: str) -> None:
    from orthorobots.cluster import check_jobs

    check_jobs(value, flag)


def _check_folder(value, flag: str) -> None:
    check_output_folder(value, flag)


def _check_store(value, flag: str) -> None:
    from orthorobots.sweep.run import check_out_path

    check_out_path(value, flag)


def preflight(args: argparse.Namespace) -> None:
    """Run the check of every option given a value (output paths, ``--jobs``), in the order they were added."""
    for action in args.parser._actions:
        check = getattr(action, "check", None)
        value = getattr(args, action.dest, None)
        if check is not None and value is not None:
            check(value, action.option_strings[0])


# -- the table -----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Deferred:
    """A value read when its option is added: ``attribute`` of ``module`` (imported then), through ``then``."""

    module: str
    attribute: str
    then: Callable | None = None

    def resolve(self):
        value = getattr(importlib.import_module(self.module), self.attribute)
        return value if self.then is None else self.then(value)


@dataclass(frozen=True)
class Option:
    """One option as every command that takes it declares it: its flags, its ``argparse`` keywords (any of which
    may be :class:`Deferred`) and the check of its value before any work (``check(value, flag)``), if any."""

    flags: tuple[str, ...]
    settings: Mapping = field(default_factory=dict)
    check: Callable | None = None


def _resolution(high: int) -> Callable[[str], int]:
    return int_range(MIN_RESOLUTION, high)


FAMILY_HELP = ("a family as Design.family spells it (e.g. d3,d4 or d2,d3,r2,d4), general (no zero length), a type "
               "B1/C/E/G/H, types (the five), or all (13 families with a zero length + general)")
PLOT_HELP = f"write the figure to FILE, in the format its suffix names ({', '.join(FIGURE_SUFFIXES)})"
_STORE_TRUE = {"action": "store_true"}

#: The options, by their first flag (or, for an option of another kind under the same flag, by a name of their own:
#: ``--store`` is ``sweep --out``, a sweep store).  :func:`add` adds one, under other flags if it is given some.
OPTIONS: Mapping[str, Option] = MappingProxyType({
    "--kmin": Option(("--kmin",), {"type": kmin, "default": Deferred(_PIPELINE, "DEFAULT_KMIN"),
                                   "help": "bound on k^-1 in the RDW (default %(default)s)"}),
    "--resolution": Option(("--resolution",), {
        "type": Deferred(_PIPELINE, "MAX_RESOLUTION", _resolution),
        "default": Deferred(_PIPELINE, "DEFAULT_RESOLUTION"),
        "help": "grid steps across the reach (default %(default)s)"}),
    "--method": Option(("--method",), {"choices": Deferred("orthorobots.analysis.rdw", "METHODS"),
                                       "default": "global", "help": "square search (default %(default)s)"}),
    "--scan": Option(("--scan",), {"type": int_range(4, 2000), "default": Deferred(_PIPELINE, "DEFAULT_SCAN"),
                                   "help": "scan steps across the regular square, paper method (default %(default)s)"}),
    "--backend": Option(("--backend",), {"choices": Deferred("orthorobots.robot.kinematics", "BACKENDS"),
                                         "default": Deferred("orthorobots.robot.kinematics", "DEFAULT_BACKEND"),
                                         "help": "source of the Jacobians of a DH design (default %(default)s; "
                                                 "pinocchio: the same numbers within round-off, slower)"}),
    "--posture": Option(("--posture",), {
        "choices": Deferred("orthorobots.analysis.posture", "POSTURES"), "default": "any",
        "help": "RDW rule: some IK solution with k^-1 > kmin at every point (any, the paper's) or one IK branch "
                "over the whole square (fixed); default any"}),
    "--json": Option(("--json",), {**_STORE_TRUE, "help": "print one JSON object"}),
    "--detail": Option(("--detail",), {**_STORE_TRUE, "help": "with --json: every proof's per-sub-square entries "
                                                              "too (components; long), not only the summary"}),
    "--no-progress": Option(("--no-progress",), {**_STORE_TRUE, "help": "no progress: no bar on a terminal, no "
                                                 "progress lines elsewhere (a log, a pipe)"}),
    "--jobs": Option(("--jobs",), {"type": jobs, "default": -1,
                                   "help": "workers on this machine, at most its cores (default -1: all cores)"},
                     check=_check_jobs),
    "--scheduler": Option(("--scheduler",), {"default": None, "metavar": "ADDRESS",
                                             "help": "run on a Dask cluster (tcp://host:port)"}),
    "--engine": Option(("--engine",), {
        "choices": Deferred("orthorobots.engine", "ENGINES"), "default": None,
        "help": "hot loops in numpy or compiled by numba (default auto: numba for sweeps and searches, numpy for "
                "one design; or $ORTHOROBOTS_ENGINE)"}),
    "--plot": Option(("--plot",), {"default": None, "metavar": "FILE", "help": PLOT_HELP},
                     check=output_file(FIGURE_SUFFIXES)),
    "-o": Option(("-o", "--output"), {"default": None, "metavar": "URDF", "help": "write the URDF"},
                 check=output_file(URDF_SUFFIXES)),
    "--html": Option(("--html",), {"default": None, "metavar": "PATH",
                                   "help": "write the 3D scene as a self-contained offline page (.html)"},
                     check=output_file(HTML_SUFFIXES)),
    "--out": Option(("--out",), {"default": None, "metavar": "DIR", "help": "output folder"},
                    check=_check_folder),
    "--store": Option(("--out",), {"default": None, "metavar": "STORE.zarr", "help": "results store"},
                      check=_check_store),
    "--cache": Option(("--cache",), {"default": None, "metavar": "JSON"}, check=output_file()),
    "--no-browser": Option(("--no-browser",), {**_STORE_TRUE, "help": "print the URL without opening a browser"}),
    "--range": Option(("--range",), {"type": value_range, "metavar": "LO:HI"}),
    "--seed": Option(("--seed",), {"type": int_range(0, 2**32 - 1), "default": 0,
                                   "help": "seed of differential evolution"}),
    "--generations": Option(("--generations",), {"type": int_range(1, 10000), "default": None,
                                                 "help": "DE generations"}),
    "--quick": Option(("--quick",), {**_STORE_TRUE,
                                     "help": "a small budget (2 generations, population 4 per ratio)"}),
    "--family": Option(("--family",), {"type": family_selector, "help": FAMILY_HELP}),
    "--no-certify": Option(("--no-certify",), {**_STORE_TRUE, "help": "skip the certificate of each answer"}),
    "--max-boxes": Option(("--max-boxes",), {
        "type": int_range(1, 10**9), "default": Deferred("orthorobots.proof.prove", "DEFAULT_MAX_BOXES"),
        "help": "box budget of the proof of each square (default %(default)s)"}),
})


def add(parser, name: str, *flags: str, check: Callable | None = None, **overrides) -> argparse.Action:
    """Add the option ``name`` of :data:`OPTIONS` to ``parser`` (or an argument group), under ``flags`` if given
    (``add(p, "--resolution", "--final-resolution")``), with ``overrides`` of its keywords and of its ``check``.

    Returns the ``argparse`` action, which carries the check for :func:`preflight`.
    """
    option = OPTIONS[name]
    settings = {key: value.resolve() if isinstance(value, Deferred) else value
                for key, value in {**option.settings, **overrides}.items()}
    action = parser.add_argument(*(flags or option.flags), **settings)
    action.check = check or option.check
    return action


# -- option groups -------------------------------------------------------------------------------------------------
def add_design_options(parser: argparse.ArgumentParser) -> None:
    """``--d2 --d3 --r2 --r3 --d4`` (the DH lengths) and ``--preset``."""
    group = parser.add_argument_group("design (DH lengths, modified DH; unset lengths are 0)")
    for name in PARAMETERS:
        group.add_argument(f"--{name}", type=positive_length if name == "d4" else length, default=None, metavar="L",
                           help=f"length {name}" + (" (> 0, required unless --preset)" if name == "d4" else ""))
    group.add_argument("--preset", type=preset_name, default=None, metavar="NAME",
                       help=f"one of the paper's designs: {', '.join(PRESETS)}")


def add_analysis_options(parser: argparse.ArgumentParser, backend: str | None = None, scan: bool = True) -> None:
    """The options of :class:`~orthorobots.analysis.pipeline.AnalysisOptions`."""
    for name in ("--kmin", "--method", "--resolution", *(("--scan",) if scan else ())):
        add(parser, name)
    add(parser, "--backend", **({} if backend is None else {"default": backend}))
    add(parser, "--posture")


def add_chain_options(parser: argparse.ArgumentParser) -> None:
    """``--urdf --robot --joints --tip``: a robot's 3R positioning chain instead of DH lengths."""
    from orthorobots.analysis.chain import ROBOT_CHAINS

    group = parser.add_argument_group("robot chain (instead of DH lengths): any 3R positioning chain of a URDF")
    group.add_argument("--urdf", default=None, metavar="PATH", help="URDF file of the robot (needs --joints, --tip)")
    group.add_argument("--robot", default=None, metavar="NAME",
                       help="an example-robot-data robot; --joints/--tip default for " + ", ".join(ROBOT_CHAINS))
    group.add_argument("--joints", default=None, metavar="J1,J2,J3",
                       help="the three revolute joints, base to tip (the section is about J1's axis)")
    group.add_argument("--tip", default=None, metavar="FRAME", help="the tip frame (the point positioned)")


@dataclass(frozen=True)
class Command:
    """One subcommand: its name, one-line ``help``, ``description`` and ``example`` (shown by its ``--help``), the
    function adding its options (``options(parser)``) and the one running it (``run(args, parser) -> exit code``)."""

    name: str
    help: str
    description: str
    example: str
    options: Callable[[argparse.ArgumentParser], None]
    run: Callable[[argparse.Namespace, argparse.ArgumentParser], int]
