"""Design searches: ``optimize`` (the best eta of each family) and ``design`` (the smallest reach for a task)."""

from __future__ import annotations

import argparse
import json
import sys

from orthorobots.cli._args import json_detail, wrote
from orthorobots.cli._options import FAMILY_HELP, PLOT_HELP, Command, add, int_range, interval
from orthorobots.cli.show import serve_until_stopped

__all__ = ["COMMANDS", "search_options", "task_options"]

#: The budget of ``--quick`` (``optimize`` also shortens its polish).
_QUICK = {"generations": 2, "popsize": 4}


def _search_options(p: argparse.ArgumentParser, family_default: str, generations_default: int) -> None:
    """What both searches share: the families and the range of their ratios, the seed and budget, the workers."""
    from orthorobots.robot.families import DEFAULT_RATIO_RANGE

    lo, hi = DEFAULT_RATIO_RANGE
    add(p, "--family", default="all" if family_default == "all" else None,
        help=f"{FAMILY_HELP}; default {family_default}")
    add(p, "--range", default=DEFAULT_RATIO_RANGE,
        help=f"range of every free ratio length/d4 (default {lo:g}:{hi:g}; searched on a log scale)")
    add(p, "--seed")
    add(p, "--generations", help=f"DE generations (default {generations_default})")
    add(p, "--quick")
    add(p, "--jobs")
    add(p, "--scheduler")


def _budget(args, **quick) -> dict:
    budget = {**_QUICK, **quick} if args.quick else {}
    if args.generations is not None:
        budget["generations"] = args.generations
    return budget


# -- optimize ------------------------------------------------------------------------------------------------------
def _optimize_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.search.optimize import REQUIREMENTS

    _search_options(p, "all", 6)
    p.add_argument("--require", action="append", choices=list(REQUIREMENTS), help="a constraint (repeatable)")
    add(p, "--kmin")
    add(p, "--posture", help="RDW rule maximised (default any)")
    add(p, "--resolution", default=32, help="section resolution during the search (default %(default)s)")
    add(p, "--resolution", "--final-resolution", default=64,
        help="resolution of the re-analysis of each family's best (default %(default)s)")
    p.add_argument("--popsize", type=int_range(2, 1000), default=None, help="DE population per free ratio (default 5)")
    add(p, "--cache", help="evaluated points, reused on rerun (default runs/optimize-<hash of the options>.json)")
    p.add_argument("--no-cache", action="store_true", help="keep evaluated points in memory only")
    add(p, "--no-certify")
    add(p, "--json")
    add(p, "--detail")
    add(p, "--no-progress")


def search_options(args):
    """The :class:`~orthorobots.search.optimize.SearchOptions` of ``optimize``'s options."""
    from orthorobots.search.optimize import SearchOptions

    budget = _budget(args, polish=1, polish_steps=1)
    if args.popsize is not None:
        budget["popsize"] = args.popsize
    return SearchOptions(kmin=args.kmin, posture=args.posture, requires=tuple(args.require or ()),
                         ratio_range=args.range, resolution=args.resolution, final_resolution=args.final_resolution,
                         seed=args.seed, **budget)


def _optimize(args, parser) -> int:
    from orthorobots.search.optimize import optimize

    detail = json_detail(args, parser)
    options = search_options(args)
    cache = False if args.no_cache else args.cache
    result = optimize(args.family, options, cache_path=cache, jobs=args.jobs, scheduler=args.scheduler,
                      progress=not args.no_progress, certify=not args.no_certify)
    print(json.dumps(result.to_dict(detail), indent=2) if args.json else result.table())
    return 0 if result.best is not None else 1


# -- design --------------------------------------------------------------------------------------------------------
def _design_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--rho", type=interval, default=None, metavar="A:B", help="task range of rho (0 <= A < B)")
    p.add_argument("--z", type=interval, default=None, metavar="C:D",
                   help="task range of z (C < D; write --z=-0.3:0.3 when C < 0)")
    p.add_argument("--points", default=None, metavar="CSV",
                   help="task as 3D points x,y,z (header optional), revolved about z; their bounding rectangle is used")
    add(p, "--kmin", help="bound on k^-1 over the task (default %(default)s)")
    add(p, "--posture", help="any: some IK solution at every point; fixed: one IK branch over the whole task")
    p.add_argument("--type", choices=["B1", "C", "E", "G", "H"], default=None, help="search one type")
    _search_options(p, "types", 8)
    add(p, "-o", help="write the URDF of the best design")
    add(p, "--plot", metavar="FILE", help="draw the section with the task rectangle; " + PLOT_HELP)
    add(p, "--no-certify", help="skip the certificate of the design's squares")
    add(p, "--html", help="write the 3D scene of the best design with the task's ring (offline page)")
    p.add_argument("--show", action="store_true", help="serve that scene live on 127.0.0.1 (Ctrl-C to stop)")
    add(p, "--no-browser", help="with --show: print the URL, open no browser")
    add(p, "--json")
    add(p, "--detail")
    add(p, "--no-progress")


def _task_from(args, parser):
    """The task of ``--rho``/``--z`` or ``--points``, checked to be one the search can hold (before any work)."""
    from orthorobots.exceptions import InvalidParameter
    from orthorobots.search.task import Task, check_task_scale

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
    try:
        check_task_scale(task, args.range)
    except InvalidParameter as error:  # name the option as the user spells it
        if args.points is not None:
            raise InvalidParameter("--points", args.points, error.allowed) from None
        raise InvalidParameter(f"--{error.name}", error.value, error.allowed) from None
    return task


def task_options(args):
    """The :class:`~orthorobots.search.task.TaskOptions` of ``design``'s options."""
    from orthorobots.search.task import TaskOptions

    return TaskOptions(kmin=args.kmin, posture=args.posture, seed=args.seed, ratio_range=args.range, **_budget(args))


def _design(args, parser) -> int:
    from orthorobots.search.task import design_for_task

    detail = json_detail(args, parser)
    task = _task_from(args, parser)
    if args.type is not None and args.family is not None:
        parser.error("give --type or --family, not both")
    result = design_for_task(task, task_options(args), selector=args.type or args.family or "types", jobs=args.jobs,
                             scheduler=args.scheduler, progress=not args.no_progress, certify=not args.no_certify)
    best = result.best
    if args.output and best is not None:
        from orthorobots.robot.urdf import write_urdf

        wrote(args.output, lambda: write_urdf(best.design, args.output))
    if args.plot and best is not None:
        from orthorobots.figures.task import plot_task

        wrote(args.plot, lambda: plot_task(result, args.plot))
    print(json.dumps(result.to_dict(detail), indent=2) if args.json else result.table())
    if best is None:
        print(result.statement(), file=sys.stderr)
        return 1
    if args.html is not None or args.show:
        from orthorobots.analysis.pipeline import analyze

        scene_of = analyze(best.design, posture=args.posture)
        rectangle = (tuple(task.rho), tuple(task.z))
        if args.html is not None:
            from orthorobots.scene.scene import write_html

            wrote(args.html, lambda: write_html(scene_of, args.html, task=rectangle))
        if args.show:
            return serve_until_stopped(scene_of, None, args.no_browser, "127.0.0.1", task=rectangle)
    return 0


COMMANDS = (
    Command("optimize", "the best eta of each family under constraints, verified and certified",
            "Search every family of orthogonal 3R (the sets of non-zero lengths, and the general one) over its\n"
            "ratios to d4 for the largest eta, under constraints (--require), by seeded differential evolution\n"
            "and a compass polish; each family's answer is re-analysed, classified and certified. Points are\n"
            "cached (resumable). Lengths are ratios to d4 = 1.",
            "orthorobots optimize --family all --json", _optimize_options, _optimize),
    Command("design", "the design of smallest reach whose dextrous region holds a task rectangle",
            "Find the design of smallest reach whose dextrous region (singularity-free, k^-1 > kmin under the\n"
            "posture rule) contains the task rectangle [A, B] x [C, D] of the half-section (a revolved ring in\n"
            "3D), per type or family and overall; write its URDF, its figure and its 3D scene. Lengths in any\n"
            "unit (the task's).",
            "orthorobots design --rho 0.8:1.4 --z=-0.25:0.35 --kmin 0.25 -o robot.urdf --plot task.png",
            _design_options, _design),
)
