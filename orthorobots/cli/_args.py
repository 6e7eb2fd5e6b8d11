"""What the parsed options build: the design (``--d2..--d4``, ``--preset``), the robot chain (``--urdf``,
``--robot``), the analysis options; and the one writer of standard output that refuses a closed one."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from orthorobots._paths import replaced_note
from orthorobots.exceptions import InvalidParameter, OrthorobotsError
from orthorobots.robot.design import PARAMETERS, Design, preset

__all__ = ["analysis_options", "chain_from", "design_from", "json_detail", "target_from", "write_stdout",
           "wrote"]


def design_from(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Design:
    """The design of ``--preset`` or of the DH lengths (``--d4`` required)."""
    given = {name: getattr(args, name) for name in PARAMETERS if getattr(args, name) is not None}
    if args.preset is not None:
        if given:
            parser.error(f"--preset cannot be combined with --{', --'.join(given)}")
        return preset(args.preset)
    if "d4" not in given:
        parser.error("--d4 is required (d4 > 0), or give --preset NAME")
    return Design(**given)


def chain_from(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The chain of ``--urdf`` or ``--robot``, or None when neither is given (a DH design then)."""
    if args.urdf is None and args.robot is None:
        for name in ("joints", "tip"):
            if getattr(args, name) is not None:
                parser.error(f"--{name} needs --urdf PATH or --robot NAME")
        return None
    given = [f"--{name}" for name in PARAMETERS if getattr(args, name) is not None]
    if args.preset is not None:
        given.append("--preset")
    if given:
        parser.error(f"--urdf/--robot cannot be combined with {', '.join(given)}")
    if args.urdf is not None and args.robot is not None:
        parser.error("give either --urdf PATH or --robot NAME, not both")
    joints = None
    if args.joints is not None:
        joints = [j.strip() for j in args.joints.split(",") if j.strip()]
        if len(joints) != 3:
            raise InvalidParameter("--joints", args.joints, "three joint names separated by commas, base to tip")
        from orthorobots.robot.chain_geometry import check_joint_names

        check_joint_names(joints)  # a repeated joint, before the robot is loaded
    if args.urdf is not None and (joints is None or args.tip is None):
        parser.error("--urdf needs --joints J1,J2,J3 and --tip FRAME")
    from orthorobots.analysis.chain import chain_from_robot, chain_from_urdf

    if args.urdf is not None:
        return chain_from_urdf(args.urdf, joints, args.tip)
    return chain_from_robot(args.robot, joints, args.tip)


def target_from(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The robot chain of ``--urdf``/``--robot``, or the design of the DH options."""
    chain = chain_from(args, parser)
    return chain if chain is not None else design_from(args, parser)


def analysis_options(args: argparse.Namespace, both_postures: bool = False):
    """The :class:`~orthorobots.analysis.pipeline.AnalysisOptions` of the analysis options of a command."""
    from orthorobots.analysis.pipeline import AnalysisOptions

    return AnalysisOptions(kmin=args.kmin, method=args.method, resolution=args.resolution, backend=args.backend,
                           scan=args.scan, posture=args.posture,
                           both_postures=both_postures and args.method == "global")


def wrote(path, write: Callable[[], object], detail: str = "", stream=None) -> None:
    """Run ``write()``, which writes the output ``path`` and returns where, and say so on standard error (or
    ``stream``): ``wrote PATH``, with ``detail``, and a note when it replaced an existing file
    (:func:`orthorobots._paths.replaced_note`: the one rule for outputs that exist)."""
    note = replaced_note(path)
    out = write()
    print(f"wrote {out}{detail}{note}", file=sys.stderr if stream is None else stream)


def json_detail(args: argparse.Namespace, parser: argparse.ArgumentParser) -> bool:
    """``--detail``, which only ``--json`` prints (refused without it)."""
    if args.detail and not args.json:
        parser.error("--detail needs --json (it adds the proofs' per-sub-square entries to the JSON)")
    return args.detail


def write_stdout(text: str, instead: str) -> None:
    """Write ``text`` to standard output; a closed one is an error that says what to do ``instead``."""
    if sys.stdout is None:  # started with stdout closed (``>&-``)
        raise OrthorobotsError(f"standard output is closed; {instead}")
    try:
        sys.stdout.write(text)
    except BrokenPipeError:
        raise
    except OSError as error:  # e.g. /dev/full: named, for the one line of the error
        raise OSError(error.errno, error.strerror, "standard output") from None
