"""Parameter-space sweeps: ``sweep`` (eta over a type's plane, resumable) and ``reproduce`` (the paper's figures)."""

from __future__ import annotations

import argparse
from pathlib import Path

from orthorobots.cli._args import wrote
from orthorobots.cli._options import PLOT_HELP, Command, add, add_analysis_options, int_range
from orthorobots.exceptions import InvalidParameter, OrthorobotsError

__all__ = ["COMMANDS", "sweep_plan"]

#: Most failed points a sweep lists by name (the rest are counted; their reasons stay in the store).
_FAILED_SHOWN = 20


def _sweep_options(p: argparse.ArgumentParser) -> None:
    from orthorobots.proof.prove import DEFAULT_MAX_BOXES
    from orthorobots.robot.space import SPACES
    from orthorobots.sweep.options import DEFAULT_GRID

    p.add_argument("--type", choices=list(SPACES), help="the type whose plane is swept (required unless --convert)")
    p.add_argument("--grid", type=int_range(2, 2000), default=DEFAULT_GRID,
                   help="G, H: points per axis; B1, C, E: ratios along the ratio curve (default %(default)s)")
    ranges = ", ".join(f"{k} {sp.default_range[0]:g}:{sp.default_range[1]:g}" for k, sp in SPACES.items())
    add(p, "--range", default=None,
        help=f"range of both axes, in length units (G, H: multiples of r3 = 1); default the type's own: {ranges}")
    add_analysis_options(p, backend="closed-form", scan=False)
    add(p, "--store", help="results store (default runs/TYPE.zarr); resumed, locked while a sweep runs")
    add(p, "--plot", help="draw the iso-eta map; " + PLOT_HELP)
    p.add_argument("--prove", action="store_true",
                   help="also prove each design's regular square and RDW by interval arithmetic (a store made "
                        "without proofs gets only the proofs it lacks)")
    add(p, "--max-boxes", default=None,
        help=f"box budget of the proof of each square, with --prove (default: the proof's, {DEFAULT_MAX_BOXES}); a "
             "larger one than the store's tries its undecided proofs again")
    add(p, "--jobs")
    add(p, "--scheduler")
    p.add_argument("--no-optimize", action="store_true",
                   help="skip the differential-evolution search (its answer is otherwise kept in the store)")
    p.add_argument("--repair", action="store_true",
                   help="compute again exactly the damaged points of a store (without it, a damaged store is refused)")
    p.add_argument("--convert", nargs=2, default=None, metavar=("OLD.npz", "NEW.zarr"),
                   help="convert an old .npz results file into a zarr store and exit")
    add(p, "--no-progress")


def _convert(source: Path, target: Path) -> int:
    from orthorobots.sweep.run import check_out_path
    from orthorobots.sweep.store import convert_npz

    if target.suffix != ".zarr":
        raise InvalidParameter("--convert", str(target), "a NEW.zarr path for the converted store")
    if target.exists():
        raise InvalidParameter("--convert", str(target), "a path where nothing is yet (it is never overwritten)")
    check_out_path(target, "--convert")
    target.parent.mkdir(parents=True, exist_ok=True)
    store = convert_npz(source, target)
    print(f"converted {source} ({store.n} points) into {target}")
    return 0


def sweep_plan(args, parser):
    """The :class:`~orthorobots.sweep.options.SweepOptions` of ``sweep``'s options, checked against this machine
    (:func:`~orthorobots.sweep.options.check_resources`: ``--jobs``, and the memory of ``--grid`` and
    ``--resolution``); None for ``--convert``."""
    from orthorobots.sweep.run import check_resources, sweep_options

    if args.convert:
        return None
    if args.type is None:
        parser.error("the following arguments are required: --type")
    if args.max_boxes is not None and not args.prove:
        raise InvalidParameter("--max-boxes", args.max_boxes, "the budget of --prove (give --prove too)")
    proof = {"prove": True} if args.prove else {}
    if args.max_boxes is not None:
        proof["max_boxes"] = args.max_boxes
    options = sweep_options(args.type, grid=args.grid, value_range=args.range, kmin=args.kmin, method=args.method,
                            resolution=args.resolution, backend=args.backend, posture=args.posture, **proof)
    try:
        check_resources(options, args.jobs, args.scheduler)
    except InvalidParameter as error:  # name the option as the user spells it
        raise InvalidParameter(f"--{error.name}", error.value, error.allowed) from None
    return options


def _sweep(args, parser) -> int:
    from orthorobots.sweep.run import check_out_path, failed_points, run_sweep

    if args.convert:
        return _convert(*(Path(p) for p in args.convert))
    options = sweep_plan(args, parser)
    out = check_out_path(Path("runs") / f"{args.type}.zarr") if args.out is None else Path(args.out)
    result = run_sweep(options, out, jobs=args.jobs, scheduler=args.scheduler, progress=not args.no_progress,
                       optimize=not args.no_optimize, repair=args.repair)
    sp, status = result.space, result.status
    total, done = len(status), int((status == 1).sum())
    if result.computed == 0 and result.proved == 0:
        print(f"nothing to compute: all {total} points of {out} are recorded"
              + (" and proved" if options.prove else ""))
    print(f"type {sp.kind}: {done} of {total} points computed, results in {out}")
    counts = result.proof_counts()
    if counts is not None:
        print(_proof_line(counts, result.proof_budget, result.proved))
    point, eta = result.best()
    if done:
        print(f"best grid design: {sp.axes[0]} = {point[0]:.4g}, {sp.axes[1]} = {point[1]:.4g}"
              + "".join(f", {k} = {v:g}" for k, v in sp.fixed.items()) + f"  eta = {eta:.3f}")
    failed = failed_points(result)
    for where, why in failed[:_FAILED_SHOWN]:
        print(f"failed at {where}: {why}")
    if len(failed) > _FAILED_SHOWN:
        print(f"... and {len(failed) - _FAILED_SHOWN} more failed points (their reasons are in the store's error "
              "array)")
    if total and not done:
        raise OrthorobotsError(f"every point of the sweep failed ({total} of {total}); the reasons are above")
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

        wrote(args.plot, lambda: save_figure(plot_map(result, best), args.plot))
    return 0


def _proof_line(counts: dict, budget: int, proved_now: int) -> str:
    """The sweep's proof counts in one line (points whose squares are proved, refuted, undecided, ...)."""
    parts = [f"{counts[name]} {name}" for name in ("proved", "refuted", "undecided")]
    if counts["empty"]:
        parts.append(f"{counts['empty']} with no square (nothing claimed)")
    if counts["pending"]:
        parts.append(f"{counts['pending']} not proved yet")
    return (f"proofs (interval arithmetic, at most {budget} boxes per square; {proved_now} "
            f"attempted in this run): " + ", ".join(parts) + f" of {sum(counts.values())} computed points")


def _reproduce_options(p: argparse.ArgumentParser) -> None:
    add(p, "--out", required=True)
    p.add_argument("--grid", type=int_range(4, 400), default=31, help="grid per axis for G and H (default 31)")
    p.add_argument("--ratios", type=int_range(4, 2000), default=61, help="ratios for B1, C, E (default 61)")
    add(p, "--resolution", help="section resolution (default %(default)s)")
    add(p, "--jobs")
    p.add_argument("--no-scenes", action="store_true", help="skip the meshcat pages of Fig. 12")
    p.add_argument("--optimizer-iterations", type=int_range(1, 1000), default=30,
                   help="differential-evolution generations per type (default 30)")
    add(p, "--no-progress")


def _reproduce(args, parser) -> int:
    from orthorobots.reproduce import reproduce

    report = reproduce(args.out, grid=args.grid, ratios=args.ratios, resolution=args.resolution, jobs=args.jobs,
                       progress=not args.no_progress, scenes=not args.no_scenes,
                       optimizer_iterations=args.optimizer_iterations)
    print(f"wrote {report}")
    return 0


COMMANDS = (
    Command("sweep", "eta over a type's parameter space, in parallel, resumable",
            "Compute eta over the plane of a type's two free lengths, in parallel (joblib, or a Dask\n"
            "cluster), written chunk by chunk into a zarr store and resumed by the same command.\n"
            "B1, C and E have two non-zero lengths: eta depends on their ratio only, so --grid counts ratios\n"
            "and the map is implied by that ratio curve. G and H are normalised by r3: r3 = 1 is fixed and\n"
            "--grid counts points per axis. Lengths in any unit (ratios are unitless).",
            "orthorobots sweep --type H --grid 31 --range 0.5:5 --out runs/H.zarr --plot runs/H.png",
            _sweep_options, _sweep),
    Command("reproduce", "the paper's figures and a report beside its claims",
            "Regenerate the paper's Figures 4-12 (sections, iso-eta maps of the five types, the Fig. 12\n"
            "panel) and write DIR/report.md with our numbers beside the paper's. Sweeps are kept in DIR/sweeps\n"
            "and resumed.",
            "orthorobots reproduce --out paper/ --grid 31 --ratios 61", _reproduce_options, _reproduce),
)
