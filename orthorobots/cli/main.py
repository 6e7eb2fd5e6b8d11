"""Command line: orthorobots urdf|analyze|certify|classify|compare|sweep|reproduce|show|optimize|design ...

Bad values give a one-line message on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import math
import os
import sys
from pathlib import Path

from orthorobots import __version__
from orthorobots.exceptions import InvalidParameter, InvariantError, OrthorobotsError
from orthorobots.robot.design import PARAMETERS, PRESETS, Design, preset

__all__ = ["main"]


# -- typed argument validators -------------------------------------------------------------------------------------
def _length(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (a length >= 0)") from None
    if not math.isfinite(value) or value < 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: a finite length >= 0")
    return value


def _positive_length(text: str) -> float:
    value = _length(text)
    if value <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: d4 > 0 (with d4 = 0 the robot is always singular)")
    return value


def _kmin(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number (0 < kmin < 1)") from None
    if not (math.isfinite(value) and 0 < value < 1):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: 0 < kmin < 1")
    return value


def _int_range(low: int, high: int):
    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer ({low} to {high})") from None
        if not low <= value <= high:
            raise argparse.ArgumentTypeError(f"{value} is not allowed: an integer from {low} to {high}")
        return value

    return parse


def _preset_name(text: str) -> str:
    if text not in PRESETS:
        raise argparse.ArgumentTypeError(f"unknown preset {text!r}; available: {', '.join(PRESETS)}")
    return text


# -- shared options ------------------------------------------------------------------------------------------------
def _add_design_options(parser: argparse.ArgumentParser) -> None:
    group = parser.add_argument_group("design (DH lengths, modified DH; unset lengths are 0)")
    for name in PARAMETERS:
        group.add_argument(f"--{name}", type=_positive_length if name == "d4" else _length, default=None, metavar="L",
                           help=f"length {name}" + (" (> 0, required unless --preset)" if name == "d4" else ""))
    group.add_argument("--preset", type=_preset_name, default=None, metavar="NAME",
                       help=f"one of the paper's designs: {', '.join(PRESETS)}")


def _design_from(args: argparse.Namespace, parser: argparse.ArgumentParser) -> Design:
    given = {name: getattr(args, name) for name in PARAMETERS if getattr(args, name) is not None}
    if args.preset is not None:
        if given:
            parser.error(f"--preset cannot be combined with --{', --'.join(given)}")
        return preset(args.preset)
    if "d4" not in given:
        parser.error("--d4 is required (d4 > 0), or give --preset NAME")
    return Design(**given)


def _add_analysis_options(parser: argparse.ArgumentParser, backend: str = "pinocchio", scan: bool = True) -> None:
    from orthorobots.analysis.pipeline import DEFAULT_KMIN, DEFAULT_RESOLUTION, DEFAULT_SCAN
    from orthorobots.analysis.posture import POSTURES
    from orthorobots.analysis.rdw import METHODS
    from orthorobots.robot.kinematics import BACKENDS

    parser.add_argument("--kmin", type=_kmin, default=DEFAULT_KMIN, help="bound on k^-1 in the RDW (default 0.25)")
    parser.add_argument("--method", choices=METHODS, default="global", help="square search (default global)")
    parser.add_argument("--resolution", type=_int_range(16, 4096), default=DEFAULT_RESOLUTION,
                        help=f"grid steps across the reach (default {DEFAULT_RESOLUTION})")
    if scan:
        parser.add_argument("--scan", type=_int_range(4, 2000), default=DEFAULT_SCAN,
                            help=f"scan steps across the regular square, paper method (default {DEFAULT_SCAN})")
    parser.add_argument("--backend", choices=BACKENDS, default=backend,
                        help=f"source of the Jacobians (default {backend})")
    parser.add_argument("--posture", choices=POSTURES, default="any",
                        help="RDW rule: some IK solution with k^-1 > kmin at every point (any, the paper's) or one "
                             "IK branch over the whole square (fixed); default any")


# -- commands ------------------------------------------------------------------------------------------------------
def _cmd_urdf(args, parser) -> int:
    if args.list_presets:
        for name, design in PRESETS.items():
            lengths = ", ".join(f"{k}={v:g}" for k, v in design.as_dict().items() if v)
            print(f"{name:10s} {lengths:30s} {design.describe_type()}")
        return 0
    design = _design_from(args, parser)
    out = None
    if args.output not in (None, "-"):
        from orthorobots._paths import check_output_path

        out = check_output_path(args.output, "-o", suffixes=(".urdf", ".xml"))
    from orthorobots.robot.urdf import urdf_string

    text = urdf_string(design, name=args.name)
    if out is None:
        sys.stdout.write(text)
    else:
        out.write_text(text, encoding="utf-8")
        print(f"wrote {out} ({design.describe_type()})", file=sys.stderr)
    return 0


def _target_from(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The robot chain of ``--urdf``/``--robot``, or the design of the DH options."""
    chain = _chain_from(args, parser)
    return chain if chain is not None else _design_from(args, parser)


def _options_from(args: argparse.Namespace, both_postures: bool = False):
    from orthorobots.analysis.pipeline import AnalysisOptions

    return AnalysisOptions(kmin=args.kmin, method=args.method, resolution=args.resolution, backend=args.backend,
                           scan=args.scan, posture=args.posture,
                           both_postures=both_postures and args.method == "global")


def _check_plot(args) -> None:
    """Refuse a bad ``--plot`` path (suffix, folder, missing folder) before any work."""
    if getattr(args, "plot", None) is not None:
        from orthorobots._paths import check_output_path
        from orthorobots.figures.common import FIGURE_SUFFIXES

        check_output_path(args.plot, "--plot", suffixes=FIGURE_SUFFIXES)


def _cmd_analyze(args, parser) -> int:
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.analysis.report import format_analysis

    _check_plot(args)
    target = _target_from(args, parser)
    result = analyze(target, options=_options_from(args, both_postures=True))
    payload = result.to_dict()
    certificate = None
    if args.certify:
        from orthorobots.proof.certificate import certify

        certificate = certify(result, progress=not args.json and sys.stderr.isatty())
        payload["certificate"] = certificate.to_dict()
    if args.json:
        print(json.dumps(payload, indent=2))
    else:
        print(format_analysis(result))
        if certificate is not None:
            print(f"certificate (interval arithmetic): {certificate.status.upper()}")
            print(certificate.summary())
    if args.plot:
        from orthorobots.figures.common import save_figure
        from orthorobots.figures.section import (
            plot_section,  # not .plotting: the iso-eta maps' scipy is not needed here
        )

        path = save_figure(plot_section(result, field=args.field), args.plot)
        print(f"wrote {path}", file=sys.stderr)
    return 0 if certificate is None or certificate.status in ("proved", "empty") else 1


def _cmd_certify(args, parser) -> int:
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.analysis.report import format_analysis

    result = analyze(_target_from(args, parser), options=_options_from(args))
    if args.quick:
        from orthorobots.proof.certificate import quick_check

        check = quick_check(result)
        payload, ok = check.to_dict(), check.passed
        text = f"sampled check (not a proof): {'PASSED' if ok else 'FAILED'}\n{check.summary()}"
    else:
        from orthorobots.proof.certificate import certify

        cert = certify(result, max_boxes=args.max_boxes, progress=not args.no_progress and sys.stderr.isatty())
        payload, ok = cert.to_dict(), cert.status in ("proved", "empty")
        text = f"certificate (interval arithmetic): {cert.status.upper()} in {cert.seconds:.2f} s\n{cert.summary()}"
    if args.json:
        print(json.dumps({"analysis": result.to_dict(), "certificate": payload}, indent=2))
    else:
        print(format_analysis(result))
        print(text)
    return 0 if ok else 1


def _add_chain_options(parser: argparse.ArgumentParser) -> None:
    from orthorobots.analysis.chain import ROBOT_CHAINS

    group = parser.add_argument_group("robot chain (instead of DH lengths): any 3R positioning chain of a URDF")
    group.add_argument("--urdf", default=None, metavar="PATH", help="URDF file of the robot (needs --joints, --tip)")
    group.add_argument("--robot", default=None, metavar="NAME",
                       help="an example-robot-data robot; --joints/--tip default for " + ", ".join(ROBOT_CHAINS))
    group.add_argument("--joints", default=None, metavar="J1,J2,J3",
                       help="the three revolute joints, base to tip (the section is about J1's axis)")
    group.add_argument("--tip", default=None, metavar="FRAME", help="the tip frame (the point positioned)")


def _chain_from(args: argparse.Namespace, parser: argparse.ArgumentParser):
    """The chain of ``--urdf`` or ``--robot``, or None when neither is given (a DH design then)."""
    if args.urdf is None and args.robot is None:
        for name in ("joints", "tip"):
            if getattr(args, name) is not None:
                parser.error(f"--{name} needs --urdf PATH or --robot NAME")
        return None
    from orthorobots.analysis.chain import chain_from_robot, chain_from_urdf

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
    if args.urdf is not None:
        if joints is None or args.tip is None:
            parser.error("--urdf needs --joints J1,J2,J3 and --tip FRAME")
        return chain_from_urdf(args.urdf, joints, args.tip)
    return chain_from_robot(args.robot, joints, args.tip)


def _cmd_classify(args, parser) -> int:
    from orthorobots.analysis.topology import classify, format_topology

    result = classify(_design_from(args, parser), resolution=args.resolution)
    print(json.dumps(result.to_dict(), indent=2) if args.json else format_topology(result))
    return 0


def _robot_name(text: str) -> str:
    from orthorobots.analysis.chain import ROBOT_CHAINS

    if text not in ROBOT_CHAINS:
        raise argparse.ArgumentTypeError(f"no default chain for robot {text!r}; available: {', '.join(ROBOT_CHAINS)}")
    return text


def _cmd_compare(args, parser) -> int:
    from orthorobots.search.compare import DEFAULT_ITEMS, compare

    _check_plot(args)
    result = compare(args.items or DEFAULT_ITEMS, kmin=args.kmin, resolution=args.resolution)
    print(json.dumps(result.to_dict(), indent=2) if args.json else result.table_markdown())
    if args.plot:
        from orthorobots.figures.common import save_figure
        from orthorobots.figures.compare import plot_comparison

        print(f"wrote {save_figure(plot_comparison(result), args.plot)}", file=sys.stderr)
    return 0


def _range(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not LO:HI (two numbers, e.g. 0.5:5)") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: LO:HI with 0 < LO < HI")
    return lo, hi


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not an integer (-1 for all cores, or >= 1)") from None
    if value == 0 or value < -1:
        raise argparse.ArgumentTypeError(f"{value} is not allowed: -1 (all cores) or a count >= 1")
    return value


def _cmd_sweep(args, parser) -> int:
    from orthorobots.sweep.run import (
        check_out_path,
        check_plot_path,
        check_resources,
        failed_points,
        run_sweep,
        sweep_options,
    )

    if args.convert:
        from orthorobots.sweep.store import convert_npz

        source, target = (Path(p) for p in args.convert)
        if target.suffix != ".zarr":
            raise InvalidParameter("--convert", str(target), "a NEW.zarr path for the converted store")
        if target.exists():
            raise InvalidParameter("--convert", str(target), "a path where nothing is yet (it is never overwritten)")
        check_out_path(target)
        store = convert_npz(source, target)
        print(f"converted {source} ({store.n} points) into {target}")
        return 0
    if args.type is None:
        parser.error("the following arguments are required: --type")
    options = sweep_options(args.type, grid=args.grid, value_range=args.range, kmin=args.kmin, method=args.method,
                            resolution=args.resolution, backend=args.backend, posture=args.posture)
    try:
        check_resources(options, args.jobs, args.scheduler)
    except InvalidParameter as error:  # name the option as the user spells it
        raise InvalidParameter(f"--{error.name}", error.value, error.allowed) from None
    if args.out is None:
        out = Path("runs") / f"{args.type}.zarr"
        out.parent.mkdir(exist_ok=True)
    else:
        out = Path(args.out)
    check_out_path(out)
    if args.plot is not None:
        check_plot_path(args.plot)
    result = run_sweep(options, out, jobs=args.jobs, scheduler=args.scheduler, progress=not args.no_progress,
                       optimize=not args.no_optimize)
    sp = result.space
    status = result.status
    total, done = len(status), int((status == 1).sum())
    if result.computed == 0:
        print(f"nothing to compute: all {total} points of {out} are recorded")
    print(f"type {sp.kind}: {done} of {total} points computed, results in {out}")
    point, eta = result.best()
    if done:
        print(f"best grid design: {sp.axes[0]} = {point[0]:.4g}, {sp.axes[1]} = {point[1]:.4g}"
              + "".join(f", {k} = {v:g}" for k, v in sp.fixed.items()) + f"  eta = {eta:.3f}")
    failed = failed_points(result)
    for where, why in failed[:20]:
        print(f"failed at {where}: {why}")
    if len(failed) > 20:
        print(f"... and {len(failed) - 20} more failed points (their reasons are in the store's error array)")
    best = result.best_design
    if best is not None:
        how = "stored in the sweep, options unchanged" if result.optimizer_reused else f"{best.evaluations} analyses"
        print(f"optimiser (differential evolution, {how}): "
              f"{sp.axes[0]} = {best.point[0]:.4g}, {sp.axes[1]} = {best.point[1]:.4g}  eta = {best.eta:.3f}")
        print("certificate:", "PASSED" if best.certificate.passed else "FAILED")
    if args.plot:
        if not done:
            raise OrthorobotsError(f"--plot: no point of the sweep was computed ({total} failed), no map to draw")
        if not eta > 0:
            raise OrthorobotsError(f"--plot: eta = 0 at every computed point ({done}), no iso-eta map to draw")
        from orthorobots.figures.common import save_figure
        from orthorobots.figures.map import plot_map

        print(f"wrote {save_figure(plot_map(result, best), args.plot)}", file=sys.stderr)
    return 0


def _cmd_reproduce(args, parser) -> int:
    from orthorobots._paths import check_output_folder
    from orthorobots.reproduce import reproduce

    check_output_folder(args.out, "--out")
    report = reproduce(args.out, grid=args.grid, ratios=args.ratios, resolution=args.resolution, jobs=args.jobs,
                       progress=not args.no_progress, scenes=not args.no_scenes,
                       optimizer_iterations=args.optimizer_iterations)
    print(f"wrote {report}")
    return 0


def _cmd_show(args, parser) -> int:
    from orthorobots._paths import check_output_path

    design = _design_from(args, parser)
    html = None
    if args.html is not None:  # checked before any work: '' is an error, not "no page"
        html = check_output_path(args.html, "--html", suffixes=(".html", ".htm"))
    from orthorobots.scene.server import is_loopback

    host = args.host
    if not host or any(c.isspace() or ord(c) < 32 for c in host):
        raise InvalidParameter("--host", host, "an IP address or host name of this machine (default 127.0.0.1)")
    if html is None:
        import socket

        try:
            socket.getaddrinfo(host, None)
        except OSError:
            raise InvalidParameter("--host", host, "an IP address or a host name that resolves") from None
    from orthorobots.analysis.pipeline import analyze

    result = analyze(design, options=_options_from(args))
    if html is not None:
        from orthorobots.scene.scene import write_html

        path = write_html(result, html, name=args.preset)
        print(f"wrote {path} (self-contained page, works offline)")
        return 0
    return _serve_until_stopped(result, args, host, is_loopback(host))


def _serve_until_stopped(result, args, host: str, loopback: bool, task=None) -> int:
    """Serve the scene until Ctrl-C, SIGTERM or SIGHUP; the server child never outlives this process."""
    import signal
    import time

    from orthorobots.scene.scene import serve, stop_servers

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    previous = {sig: signal.signal(sig, stop) for sig in (signal.SIGTERM, signal.SIGHUP)}
    # Ctrl-C stops the server even when this process was started with SIGINT ignored (a background job of a
    # non-interactive shell inherits SIG_IGN, and Python then installs no KeyboardInterrupt handler).
    previous[signal.SIGINT] = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        server = serve(result, name=args.preset, host=host, task=task)
        if not args.no_browser:
            from orthorobots.scene.browser import open_browser

            open_browser(server.web_url)
        label = args.preset or result.design.describe_type()
        print(f"meshcat scene of {label}, eta = {result.eta:.3f}: {server.web_url}", flush=True)
        if loopback:
            print(f"serving on {host} only (loopback); press Ctrl-C to stop", file=sys.stderr, flush=True)
        else:
            print(f"warning: serving on {host}, which is not a loopback address: other machines that can reach "
                  "it can open the scene; press Ctrl-C to stop", file=sys.stderr, flush=True)
        while server.alive():
            time.sleep(0.5)
        print("orthorobots show: error: the meshcat server stopped", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        return 0
    finally:
        stop_servers()
        for sig, handler in previous.items():
            signal.signal(sig, handler)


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

_PLOT_HELP = "write the figure to FILE: .png (200 dpi), .svg or .pdf, chosen by the suffix"


class _CommandParser(argparse.ArgumentParser):
    """The parser of one subcommand, whose options are added when it is first used (to parse or to format help).

    Adding them imports the modules that own their choices and defaults (the analysis, the robot chains, the
    certificate, the sweeps and searches): ``orthorobots --help`` then imports none of them, and each command only
    its own.
    """

    def __init__(self, *args, add_options=None, **kwargs):
        super().__init__(*args, **kwargs)
        self._add_options = add_options

    def _populate(self) -> None:
        add_options, self._add_options = self._add_options, None
        if add_options is not None:
            add_options(self)
            self.add_argument("--engine", choices=("auto", "numpy", "numba"), default=None,
                              help="hot loops in numpy or compiled by numba (default auto: numba for sweeps and "
                                   "searches, numpy for one design; or $ORTHOROBOTS_ENGINE)")

    def parse_known_args(self, args=None, namespace=None):
        self._populate()
        return super().parse_known_args(args, namespace)

    def format_usage(self) -> str:
        self._populate()
        return super().format_usage()

    def format_help(self) -> str:
        self._populate()
        return super().format_help()


def _command(sub, name: str, help: str, description: str, example: str, add_options) -> argparse.ArgumentParser:
    """A subcommand with a one-line ``help``, a ``description`` and an ``example`` shown by its ``--help``; its
    options are added by ``add_options(parser)`` on first use."""
    return sub.add_parser(name, help=help, description=description, epilog="example:\n  " + example,
                          formatter_class=argparse.RawDescriptionHelpFormatter, add_options=add_options)


# -- design searches: optimize (best eta per family) and design (smallest reach for a task) -----------------------
def _family_selector(text: str) -> str:
    from orthorobots.robot.families import family

    if text in ("all", "types"):
        return text
    try:
        family(text)
    except InvalidParameter as error:
        raise argparse.ArgumentTypeError(error.allowed) from None
    return text


def _interval(text: str) -> tuple[float, float]:
    try:
        lo, hi = (float(v) for v in text.split(":"))
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not A:B (two numbers, e.g. 0.5:1.5)") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
        raise argparse.ArgumentTypeError(f"{text!r} is not allowed: A:B with A < B")
    return lo, hi


def _cmd_optimize(args, parser) -> int:
    from orthorobots.search.optimize import SearchOptions, optimize

    budget = {"generations": 2, "popsize": 4, "polish": 1, "polish_steps": 1} if args.quick else {}
    if args.generations is not None:
        budget["generations"] = args.generations
    if args.popsize is not None:
        budget["popsize"] = args.popsize
    options = SearchOptions(kmin=args.kmin, posture=args.posture, requires=tuple(args.require or ()),
                            ratio_range=args.range, resolution=args.resolution, final_resolution=args.final_resolution,
                            seed=args.seed, **budget)
    cache = False if args.no_cache else args.cache
    result = optimize(args.family, options, cache_path=cache, jobs=args.jobs, scheduler=args.scheduler,
                      progress=not args.no_progress and sys.stderr.isatty(), certify=not args.no_certify)
    print(json.dumps(result.to_dict(), indent=2) if args.json else result.table())
    return 0 if result.best is not None else 1


def _cmd_design(args, parser) -> int:
    from orthorobots.search.task import Task, design_for_task

    if args.points is not None:
        if args.rho is not None or args.z is not None:
            parser.error("--points cannot be combined with --rho/--z")
        task = Task.from_csv(args.points)
    else:
        if args.rho is None or args.z is None:
            parser.error("give --rho A:B and --z C:D, or --points FILE.csv")
        if args.rho[0] < 0:
            parser.error(f"--rho {args.rho[0]:g}:{args.rho[1]:g} is not allowed: 0 <= A < B (a distance)")
        task = Task(rho=args.rho, z=args.z)
    if args.type is not None and args.family is not None:
        parser.error("give --type or --family, not both")
    from orthorobots._paths import check_output_path
    from orthorobots.figures.common import FIGURE_SUFFIXES

    for option, path, suffixes in (("-o", args.output, (".urdf", ".xml")), ("--plot", args.plot, FIGURE_SUFFIXES),
                                   ("--html", args.html, (".html", ".htm"))):
        if path is not None:
            check_output_path(path, option, suffixes=suffixes)
    selector = args.type or args.family or "types"
    budget = {"generations": 2, "popsize": 4} if args.quick else {}
    if args.generations is not None:
        budget["generations"] = args.generations
    result = design_for_task(task, kmin=args.kmin, selector=selector, posture=args.posture, seed=args.seed,
                             jobs=args.jobs, scheduler=args.scheduler, ratio_range=args.range,
                             progress=not args.no_progress and sys.stderr.isatty(), certify=not args.no_certify,
                             **budget)
    best = result.best
    if args.output and best is not None:
        from orthorobots.robot.urdf import write_urdf

        print(f"wrote {write_urdf(best.design, args.output)}", file=sys.stderr)
    if args.plot and best is not None:
        from orthorobots.figures.task import plot_task

        print(f"wrote {plot_task(result, args.plot)}", file=sys.stderr)
    if args.json:
        print(json.dumps(result.to_dict(), indent=2))
    else:
        print(result.table())
    if best is None:
        print(result.statement(), file=sys.stderr)
        return 1
    if args.html is not None or args.show:
        from types import SimpleNamespace

        from orthorobots.analysis.pipeline import analyze

        scene_of = analyze(best.design, posture=args.posture)
        rectangle = (tuple(task.rho), tuple(task.z))
        if args.html is not None:
            from orthorobots.scene.scene import write_html

            print(f"wrote {write_html(scene_of, args.html, task=rectangle)}", file=sys.stderr)
        if args.show:
            view = SimpleNamespace(preset=None, no_browser=args.no_browser)
            return _serve_until_stopped(scene_of, view, "127.0.0.1", True, task=rectangle)
    return 0


# -- the parser: each command's options, added when that command is used (see _CommandParser) --------------------
def _urdf_options(p: argparse.ArgumentParser) -> None:
    _add_design_options(p)
    p.add_argument("-o", "--output", default=None, metavar="PATH", help="output file (default: standard output)")
    p.add_argument("--name", default="orthogonal_3r", help="robot name in the URDF")
    p.add_argument("--list-presets", action="store_true", help="list the preset designs and exit")


def _analyze_options(p: argparse.ArgumentParser) -> None:
    _add_design_options(p)
    _add_analysis_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="draw the half-section (paper Figs. 4-6); " + _PLOT_HELP)
    p.add_argument("--field", choices=("regions", "kinv"), default="regions",
                   help="what --plot shades under the curves: the regions by number of IK solutions (default) or a "
                        "k^-1 heat map with a colour bar")
    p.add_argument("--certify", action="store_true",
                   help="prove both squares by interval arithmetic (see 'orthorobots certify')")
    _add_chain_options(p)


def _certify_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.proof.certificate import DEFAULT_MAX_BOXES

    _add_design_options(p)
    _add_analysis_options(p)
    _add_chain_options(p)
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--quick", action="store_true", help="the sampled check instead (fast, not a proof)")
    p.add_argument("--max-boxes", type=_int_range(1, 10**9), default=DEFAULT_MAX_BOXES,
                   help=f"box budget per square (default {DEFAULT_MAX_BOXES})")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _classify_options(p: argparse.ArgumentParser) -> None:
    _add_design_options(p)
    p.add_argument("--resolution", type=_int_range(16, 4096), default=128,
                   help="grid steps across the reach for regions and voids (default 128)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def _compare_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--preset", dest="items", action="append", type=_preset_name, metavar="NAME",
                   help="a preset design (repeatable; order kept)")
    p.add_argument("--robot", dest="items", action="append", type=_robot_name, metavar="NAME",
                   help="an example-robot-data robot with a default chain (repeatable)")
    p.add_argument("--kmin", type=_kmin, default=0.25, help="bound on k^-1 in the RDW (default 0.25)")
    p.add_argument("--resolution", type=_int_range(16, 4096), default=64, help="grid steps across the reach")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--plot", default=None, metavar="FILE",
                   help="bar chart of eta and a_regular/rho_max, and the sections; " + _PLOT_HELP)


def _show_options(p: argparse.ArgumentParser) -> None:
    _add_design_options(p)
    _add_analysis_options(p)
    p.add_argument("--html", default=None, metavar="PATH",
                   help="write a self-contained offline page (.html) and exit; no server is started")
    p.add_argument("--no-browser", action="store_true", help="print the URL without opening a browser")
    p.add_argument("--host", default="127.0.0.1", metavar="ADDRESS",
                   help="address the live viewer listens on (default 127.0.0.1; another one is reachable from "
                        "other machines and gets a warning)")


def _sweep_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.robot.space import SPACES

    p.add_argument("--type", choices=list(SPACES), help="the type whose plane is swept (required unless --convert)")
    p.add_argument("--grid", type=_int_range(2, 2000), default=50,
                   help="G, H: points per axis; B1, C, E: ratios along the ratio curve (default 50)")
    p.add_argument("--range", type=_range, default=None, metavar="LO:HI",
                   help="range of both axes, in length units (G, H: multiples of r3 = 1); default 0.25:5, "
                        "G 0.25:10, H 0.25:8 (their optima lie beyond 5)")
    _add_analysis_options(p, backend="closed-form", scan=False)
    p.add_argument("--out", default=None, metavar="STORE.zarr",
                   help="results store (default runs/TYPE.zarr); resumed, locked while a sweep runs")
    p.add_argument("--plot", default=None, metavar="FILE", help="draw the iso-eta map; " + _PLOT_HELP)
    p.add_argument("--jobs", type=_jobs, default=-1,
                   help="workers on this machine, at most its cores (default -1: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster (tcp://host:port)")
    p.add_argument("--no-optimize", action="store_true",
                   help="skip the differential-evolution search (its answer is otherwise kept in the store)")
    p.add_argument("--convert", nargs=2, default=None, metavar=("OLD.npz", "NEW.zarr"),
                   help="convert an old .npz results file into a zarr store and exit")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _reproduce_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--grid", type=_int_range(4, 400), default=31, help="grid per axis for G and H (default 31)")
    p.add_argument("--ratios", type=_int_range(4, 2000), default=61, help="ratios for B1, C, E (default 61)")
    p.add_argument("--resolution", type=_int_range(16, 4096), default=64, help="section resolution (default 64)")
    p.add_argument("--jobs", type=_jobs, default=-1, help="workers (default -1: all cores)")
    p.add_argument("--no-scenes", action="store_true", help="skip the meshcat pages of Fig. 12")
    p.add_argument("--optimizer-iterations", type=_int_range(1, 1000), default=30,
                   help="differential-evolution generations per type (default 30)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


_FAMILY_HELP = ("a family as Design.family spells it (e.g. d3,d4 or d2,d3,r2,d4), general (no zero length), a "
                "type B1/C/E/G/H, types (the five), or all (13 families with a zero length + general)")


def _ratio_help(ratio_range: tuple[float, float]) -> str:
    lo, hi = ratio_range
    return f"range of every free ratio length/d4 (default {lo:g}:{hi:g}; searched on a log scale)"


def _optimize_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.analysis.posture import POSTURES
    from orthorobots.robot.families import DEFAULT_RATIO_RANGE
    from orthorobots.search.optimize import REQUIREMENTS

    ratio_help, family_help = _ratio_help(DEFAULT_RATIO_RANGE), _FAMILY_HELP
    p.add_argument("--family", type=_family_selector, default="all", help=family_help + "; default all")
    p.add_argument("--require", action="append", choices=list(REQUIREMENTS), help="a constraint (repeatable)")
    p.add_argument("--kmin", type=_kmin, default=0.25, help="bound on k^-1 in the RDW (default 0.25)")
    p.add_argument("--posture", choices=POSTURES, default="any", help="RDW rule maximised (default any)")
    p.add_argument("--range", type=_range, default=DEFAULT_RATIO_RANGE, metavar="LO:HI", help=ratio_help)
    p.add_argument("--resolution", type=_int_range(16, 4096), default=32,
                   help="section resolution during the search (default 32)")
    p.add_argument("--final-resolution", type=_int_range(16, 4096), default=64,
                   help="resolution of the re-analysis of each family's best (default 64)")
    p.add_argument("--seed", type=_int_range(0, 2**32 - 1), default=0, help="seed of differential evolution")
    p.add_argument("--generations", type=_int_range(1, 10000), default=None, help="DE generations (default 6)")
    p.add_argument("--popsize", type=_int_range(2, 1000), default=None, help="DE population per free ratio (default 5)")
    p.add_argument("--quick", action="store_true", help="a small budget (2 generations, population 4 per ratio)")
    p.add_argument("--cache", default=None, metavar="JSON",
                   help="evaluated points, reused on rerun (default runs/optimize-<hash of the options>.json)")
    p.add_argument("--no-cache", action="store_true", help="keep evaluated points in memory only")
    p.add_argument("--jobs", type=_jobs, default=-1, help="workers on this machine (default -1: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster (tcp://host:port)")
    p.add_argument("--no-certify", action="store_true", help="skip the certificate of each answer")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _design_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.analysis.posture import POSTURES
    from orthorobots.robot.families import DEFAULT_RATIO_RANGE

    ratio_help, family_help = _ratio_help(DEFAULT_RATIO_RANGE), _FAMILY_HELP
    p.add_argument("--rho", type=_interval, default=None, metavar="A:B", help="task range of rho (0 <= A < B)")
    p.add_argument("--z", type=_interval, default=None, metavar="C:D",
                   help="task range of z (C < D; write --z=-0.3:0.3 when C < 0)")
    p.add_argument("--points", default=None, metavar="CSV",
                   help="task as 3D points x,y,z (header optional), revolved about z; their bounding rectangle is used")
    p.add_argument("--kmin", type=_kmin, default=0.25, help="bound on k^-1 over the task (default 0.25)")
    p.add_argument("--posture", choices=POSTURES, default="any",
                   help="any: some IK solution at every point; fixed: one IK branch over the whole task")
    p.add_argument("--type", choices=["B1", "C", "E", "G", "H"], default=None, help="search one type")
    p.add_argument("--family", type=_family_selector, default=None, help=family_help + "; default types")
    p.add_argument("--range", type=_range, default=DEFAULT_RATIO_RANGE, metavar="LO:HI", help=ratio_help)
    p.add_argument("--seed", type=_int_range(0, 2**32 - 1), default=0, help="seed of differential evolution")
    p.add_argument("--generations", type=_int_range(1, 10000), default=None, help="DE generations (default 8)")
    p.add_argument("--quick", action="store_true", help="a small budget (2 generations, population 4 per ratio)")
    p.add_argument("--jobs", type=_jobs, default=-1, help="workers on this machine (default -1: all cores)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS", help="run on a Dask cluster (tcp://host:port)")
    p.add_argument("-o", "--output", default=None, metavar="URDF", help="write the URDF of the best design")
    p.add_argument("--plot", default=None, metavar="PNG", help="draw the section with the task rectangle")
    p.add_argument("--no-certify", action="store_true", help="skip the certificate of the design's squares")
    p.add_argument("--html", default=None, metavar="PATH",
                   help="write the 3D scene of the best design with the task's ring (offline page)")
    p.add_argument("--show", action="store_true", help="serve that scene live on 127.0.0.1 (Ctrl-C to stop)")
    p.add_argument("--no-browser", action="store_true", help="with --show: print the URL, open no browser")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="orthorobots", description=_DESCRIPTION, epilog=_EPILOG,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--version", action="version", version=f"orthorobots {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", parser_class=_CommandParser)

    p = _command(sub, "urdf", "write the URDF of a design",
                 "Write the URDF of a 3R orthogonal design (modified DH, Khalil-Kleinfinger), lengths in any unit;\n"
                 "the file loads in Pinocchio, yourdfpy and check_urdf.",
                 "orthorobots urdf --r2 1 --d4 1.5 -o c.urdf",
                 _urdf_options)
    p.set_defaults(func=_cmd_urdf, parser=p)

    p = _command(sub, "analyze", "half-section, regular workspace, RDW and eta of a design",
                 "Compute the workspace half-section, the singular curves, the largest singularity-free square\n"
                 "(regular workspace), the largest square with k^-1 > kmin (RDW) and eta = a_RDW / rho_max of one\n"
                 "design (lengths in any unit; eta is unitless), or of a robot's positioning chain (--urdf/--robot).",
                 "orthorobots analyze --preset fig4-C --certify --plot fig4-C.png",
                 _analyze_options)
    p.set_defaults(func=_cmd_analyze, parser=p)

    p = _command(sub, "certify", "prove (or refute) the squares of an analysis by interval arithmetic",
                 "Analyse a design or a robot chain, then prove each square by interval arithmetic over a box\n"
                 "covering of the joint torus (orthorobots.proof): the regular square holds no image of a singular\n"
                 "configuration and lies in the workspace; every point of the RDW square has an IK solution with\n"
                 "k^-1 > kmin (--posture fixed: one IK branch over the whole square). Each square is proved,\n"
                 "refuted (with a witness point) or undecided (box budget used). --quick: the sampled check.",
                 "orthorobots certify --preset fig12-C --json",
                 _certify_options)
    p.set_defaults(func=_cmd_certify, parser=p)

    p = _command(sub, "classify", "workspace topology of a design: cusps, nodes, IK-solution regions, voids",
                 "Classify the workspace of a design: cusps and nodes of the singular curves, regions of 0, 2\n"
                 "and 4 IK solutions, voids, the family and type of the paper's tree (lengths in any unit).",
                 "orthorobots classify --d2 1 --d3 2 --r2 1 --d4 1.5",
                 _classify_options)
    p.set_defaults(func=_cmd_classify, parser=p)

    p = _command(sub, "compare", "robots' positioning chains beside the paper's Fig. 12 designs",
                 "Set designs and real robots' positioning chains side by side, every length divided by the\n"
                 "reach rho_max: a_regular / rho_max and eta. Default items: the paper's Fig. 12 designs, the UR5\n"
                 "and the Panda.",
                 "orthorobots compare --preset fig12-C --preset fig12-H --robot ur5 --plot compare.png",
                 _compare_options)
    p.set_defaults(func=_cmd_compare, parser=p)

    p = _command(sub, "show", "3D scene in meshcat: the robot, its workspace, the revolved RDW",
                 "Open the 3D scene of a design in meshcat (server on 127.0.0.1 only), or write it as a\n"
                 "self-contained offline page with --html.",
                 "orthorobots show --preset fig12-C --html scene.html",
                 _show_options)
    p.set_defaults(func=_cmd_show, parser=p)

    p = _command(sub, "sweep", "eta over a type's parameter space, in parallel, resumable",
                 "Compute eta over the plane of a type's two free lengths, in parallel (joblib, or a Dask\n"
                 "cluster), written chunk by chunk into a zarr store and resumed by the same command.\n"
                 "B1, C and E have two non-zero lengths: eta depends on their ratio only, so --grid counts ratios\n"
                 "and the map is implied by that ratio curve. G and H are normalised by r3: r3 = 1 is fixed and\n"
                 "--grid counts points per axis. Lengths in any unit (ratios are unitless).",
                 "orthorobots sweep --type H --grid 31 --range 0.5:5 --out runs/H.zarr --plot runs/H.png",
                 _sweep_options)
    p.set_defaults(func=_cmd_sweep, parser=p)

    p = _command(sub, "reproduce", "the paper's figures and a report beside its claims",
                 "Regenerate the paper's Figures 4-12 (sections, iso-eta maps of the five types, the Fig. 12\n"
                 "panel) and write DIR/report.md with our numbers beside the paper's. Sweeps are kept in DIR/sweeps\n"
                 "and resumed.",
                 "orthorobots reproduce --out paper/ --grid 31 --ratios 61",
                 _reproduce_options)
    p.set_defaults(func=_cmd_reproduce, parser=p)

    p = _command(sub, "optimize", "the best eta of each family under constraints, verified and certified",
                 "Search every family of orthogonal 3R (the sets of non-zero lengths, and the general one) over its\n"
                 "ratios to d4 for the largest eta, under constraints (--require), by seeded differential evolution\n"
                 "and a compass polish; each family's answer is re-analysed, classified and certified. Points are\n"
                 "cached (resumable). Lengths are ratios to d4 = 1.",
                 "orthorobots optimize --family all --json",
                 _optimize_options)
    p.set_defaults(func=_cmd_optimize, parser=p)

    p = _command(sub, "design", "the design of smallest reach whose dextrous region holds a task rectangle",
                 "Find the design of smallest reach whose dextrous region (singularity-free, k^-1 > kmin under the\n"
                 "posture rule) contains the task rectangle [A, B] x [C, D] of the half-section (a revolved ring in\n"
                 "3D), per type or family and overall; write its URDF, its figure and its 3D scene. Lengths in any\n"
                 "unit (the task's).",
                 "orthorobots design --rho 0.8:1.4 --z=-0.25:0.35 --kmin 0.25 -o robot.urdf --plot task.png",
                 _design_options)
    p.set_defaults(func=_cmd_design, parser=p)
    return parser


@contextlib.contextmanager
def _engine(name: str | None):
    """Run a command with ``--engine`` (also in its worker processes, through ``ORTHOROBOTS_ENGINE``)."""
    from orthorobots import engine

    if name is None:
        engine.requested()  # a bad ORTHOROBOTS_ENGINE is an error of its own
        yield
        return
    engine.resolve(name)
    previous = os.environ.get("ORTHOROBOTS_ENGINE")
    os.environ["ORTHOROBOTS_ENGINE"] = name
    try:
        with engine.use(name):
            yield
    finally:
        if previous is None:
            os.environ.pop("ORTHOROBOTS_ENGINE", None)
        else:
            os.environ["ORTHOROBOTS_ENGINE"] = previous


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``orthorobots`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        with _engine(getattr(args, "engine", None)):
            return int(args.func(args, args.parser) or 0)
    except InvariantError as error:
        print(f"orthorobots {args.command}: internal check failed (please report): {error}", file=sys.stderr)
        return 1
    except OrthorobotsError as error:
        print(f"orthorobots {args.command}: error: {error}", file=sys.stderr)
        # The error is the one line: a read of a damaged zarr chunk stops zarr's other pending reads, which asyncio
        # would otherwise report at exit ("Task was destroyed but it is pending!").
        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        sys.stderr.close()
        return 0
    except KeyboardInterrupt:
        print("orthorobots: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
