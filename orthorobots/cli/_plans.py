"""What a command will cost, from its options alone, before any work: its memory checked, a long run announced.

:func:`plan` runs after the option checks (:func:`~orthorobots.cli._options.preflight`) and before the command:

- the peak memory of the command's largest unit of work (an analysis at its ``--resolution``, times the workers that
  hold one at once) above 75 % of the machine's RAM is refused, naming the option (exit code 2, nothing done);
- an expected time above a minute is said in one line on standard error, then the command proceeds.

(The first compilation of the kernels is said where it starts: :func:`orthorobots.engine.compiled`.)

The numbers are those of the package's one cost model, :mod:`orthorobots._estimates`.  A sweep's time depends on
what its store already holds: :func:`~orthorobots.sweep.run.run_sweep` says it once it knows (its memory here is
:func:`~orthorobots.sweep.options.check_resources`).
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable

from orthorobots._estimates import (
    ANALYSIS,
    BATCH,
    CERTIFY_SECONDS,
    CLASSIFY,
    COMPILE_SECONDS,
    FIGURE_SECONDS,
    SHAPE_SECONDS,
    VERIFY_SECONDS,
    check_memory,
    time_notice,
)
from orthorobots.exceptions import InvalidParameter

__all__ = ["plan"]


def _workers(args) -> int:
    from orthorobots.cluster import available_cores

    jobs = getattr(args, "jobs", 1)
    return available_cores() if jobs == -1 else max(1, jobs)


def _analysis(args, backend: str | None = None, option: str = "--resolution", resolution: int | None = None,
              count: int = 1) -> float:
    """Check the memory of ``count`` analyses held at once at ``resolution``; their CPU time each."""
    chain = getattr(args, "urdf", None) is not None or getattr(args, "robot", None) is not None
    kind = "chain" if chain else backend or args.backend
    resolution = args.resolution if resolution is None else resolution
    cost = ANALYSIS[kind]
    what = f"{'an analysis' if count == 1 else f'{count} analyses'} {'of a robot chain ' if chain else ''}at " \
           f"{resolution} x {resolution}"
    need = cost.fixed_bytes + count * (cost.bytes(resolution) - cost.fixed_bytes)
    check_memory(need, option, resolution, what, None if count == 1 else f"use a lower {option} or fewer --jobs")
    return cost.seconds(resolution)


def _analyze(args) -> tuple[float, str]:
    return _analysis(args), f"an analysis at {args.resolution} x {args.resolution}" + (
        ", then the proof" if getattr(args, "certify", False) or args.command == "certify" else "")


def _classify(args) -> tuple[float, str]:
    r = args.resolution
    check_memory(CLASSIFY.bytes(r), "--resolution", r, f"a classification at {r} x {r}")
    return CLASSIFY.seconds(r), f"a classification at {r} x {r}"


def _compare(args) -> tuple[float, str]:
    from orthorobots.robot.design import PRESETS
    from orthorobots.search.compare import DEFAULT_ITEMS

    items = args.items or DEFAULT_ITEMS
    costs = [ANALYSIS["closed-form" if item in PRESETS else "chain"] for item in items]
    r = args.resolution
    need = max(c.fixed_bytes for c in costs) + sum(c.bytes(r) - c.fixed_bytes for c in costs)  # results are kept
    check_memory(need, "--resolution", r, f"{len(items)} analyses at {r} x {r}")
    return sum(c.seconds(r) for c in costs), f"{len(items)} analyses at {r} x {r}"


def _optimize(args) -> tuple[float, str]:
    from orthorobots.cli.design import search_options
    from orthorobots.robot.families import select_families
    from orthorobots.robot.kinematics import DEFAULT_BACKEND
    from orthorobots.search.optimize import planned_evaluations

    options, workers = search_options(args), _workers(args)
    _analysis(args, "closed-form", count=workers)
    _analysis(args, DEFAULT_BACKEND, "--final-resolution", options.final_resolution)
    families = select_families(args.family)
    points = sum(planned_evaluations(f.dimension, options) for f in families)
    each = BATCH.seconds(options.resolution)
    if options.requires:
        each += CLASSIFY.seconds(options.classify_resolution) - CLASSIFY.fixed_seconds
    seconds = points * each / workers + len(families) * VERIFY_SECONDS
    return seconds, f"at most {points} points on {workers} worker{'s' * (workers > 1)}, then {len(families)} answers " \
                    "verified and proved"


def _design(args) -> tuple[float, str]:
    from orthorobots.cli.design import task_options
    from orthorobots.robot.families import select_families
    from orthorobots.search.task import planned_shapes

    options, workers = task_options(args), _workers(args)
    families = select_families(args.type or args.family or "types")
    shapes = planned_shapes(families, options)
    seconds = shapes * SHAPE_SECONDS / workers + len(families) * VERIFY_SECONDS
    return seconds, f"{shapes} task shapes on {workers} worker{'s' * (workers > 1)}, then {len(families)} answers " \
                    "verified and proved"


def _sweep(args) -> tuple[float | None, str]:
    from orthorobots.cli.sweep import sweep_plan

    sweep_plan(args, args.parser)  # --jobs and the memory of --grid and --resolution (the time: run_sweep says it)
    return None, "a sweep"


def _reproduce(args) -> tuple[float, str]:
    from orthorobots.robot.kinematics import DEFAULT_BACKEND
    from orthorobots.robot.space import SPACES
    from orthorobots.search.type_optimum import DEFAULT_POPSIZE
    from orthorobots.sweep.options import check_resources, sweep_options

    r, workers = args.resolution, _workers(args)
    try:
        check_resources(sweep_options("H", grid=args.grid, resolution=r), args.jobs)
    except InvalidParameter as error:  # name the options as the user spells them
        raise InvalidParameter(f"--{error.name}", error.value, error.allowed) from None
    each = _analysis(args, DEFAULT_BACKEND)
    designs = sum(args.ratios if sp.scale_invariant else args.grid**2 for sp in SPACES.values())
    searched = sum((args.optimizer_iterations + 1) * DEFAULT_POPSIZE * (1 if sp.scale_invariant else 2)
                   for sp in SPACES.values())
    figures = 4 + 2 * len(SPACES) + 1
    seconds = ((designs + searched) * BATCH.seconds(r) / workers + (figures - 1) * each + figures * FIGURE_SECONDS
               + len(SPACES) * CERTIFY_SECONDS)
    return seconds, f"{designs} designs swept and {searched} searched on {workers} worker" \
                    f"{'s' * (workers > 1)}, {figures} figures, {len(SPACES)} proofs"


_PLANS: dict[str, Callable[[argparse.Namespace], tuple[float | None, str]]] = {
    "analyze": _analyze, "certify": _analyze, "show": _analyze, "classify": _classify, "compare": _compare,
    "optimize": _optimize, "design": _design, "reproduce": _reproduce, "sweep": _sweep,
}


def _compiling(args) -> float:
    """Seconds of the kernels' first compilation that the command will run (the groups numba has not cached, of
    those the command uses: the proof's when it proves, the analysis's in batches or under ``--engine numba``)."""
    from orthorobots import engine

    if getattr(args, "engine", None) == "numpy":
        return 0.0
    groups = set()
    if args.command == "certify" or getattr(args, "certify", False) or getattr(args, "prove", False) or (
            args.command in ("optimize", "design", "reproduce") and not getattr(args, "no_certify", False)):
        groups.add("proof")
    if args.command in ("sweep", "optimize", "design", "reproduce") or getattr(args, "engine", None) == "numba":
        groups.add("analysis")
    return float(sum(COMPILE_SECONDS[group] for group in sorted(groups) if not engine.kernels_cached(group)))


def plan(args: argparse.Namespace) -> float | None:
    """Check the memory of the command ``args`` will run, announce a long one; return its expected CPU seconds.

    Raises
    ------
    InvalidParameter
        When the estimated peak memory exceeds 75 % of the RAM (naming the option to lower).
    """
    estimate = _PLANS.get(args.command)
    if estimate is None:
        return None
    seconds, what = estimate(args)
    compiling = _compiling(args)
    if seconds is not None and compiling:
        seconds, what = seconds + compiling, f"{what}, after the kernels' first compilation"
    notice = None if seconds is None else time_notice(seconds, what)
    if notice is not None:
        print(f"orthorobots {args.command}: {notice}", file=sys.stderr, flush=True)
    return seconds
