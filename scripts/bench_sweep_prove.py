"""Benchmark: the time of a proved sweep (``orthorobots sweep --prove``) of each type's grid, estimated from a sample.

For each map, the work of a proved sweep point (:func:`~orthorobots.sweep.run.evaluate_design`, then
:func:`~orthorobots.sweep.proofs.prove_point`: the analysis again and the proofs of both squares) is timed in this one
process on a sample of the grid: ``--columns`` evenly spaced columns (every row of them) for G and H, every
``--stride``-th ratio for B1, C and E.  The estimate for the whole map on ``--cores`` cores is
``points x mean / cores`` (the task plan's last tasks, one chunk each, add a tail of about one chunk's time).

The machine may be shared: the load average is printed, and each point is timed both in wall time and in this
process's CPU time.  On a loaded machine the CPU time is the better estimate of the time on idle cores (a process
waiting for a core uses no CPU time); quote the CPU-based estimate as an estimate.

Usage::

    python scripts/bench_sweep_prove.py                    # H 31 x 31, then every type's default grid
    python scripts/bench_sweep_prove.py --maps H:31 G:50 --columns 2
    python scripts/bench_sweep_prove.py --check            # two points, quick
"""

from __future__ import annotations

import argparse
import collections
import os
import time

import numpy as np

from orthorobots import engine as engines
from orthorobots.proof.prove import DEFAULT_MAX_BOXES
from orthorobots.sweep.options import DEFAULT_GRID
from orthorobots.sweep.proofs import PROOF_STATUSES, point_status, prove_point
from orthorobots.sweep.run import evaluate_design, sweep_options

MAPS = ("H:31", *(f"{kind}:{DEFAULT_GRID}" for kind in ("B1", "C", "E", "G", "H")))


def sample(options, columns: int, stride: int) -> list[int]:
    """Indices of the sampled points of the sweep ``options``."""
    n = options.grid
    if options.space.scale_invariant:
        return list(range(0, n, stride))
    cols = np.unique(np.rint(np.linspace(0, n - 1, columns)).astype(int))
    return [row * n + col for row in range(n) for col in cols]


def time_map(kind: str, grid: int, columns: int, stride: int, resolution: int | None, max_boxes: int) -> dict:
    extra = {} if resolution is None else {"resolution": resolution}
    options = sweep_options(kind, grid=grid, prove=True, max_boxes=max_boxes, **extra)
    points = options.space.grid_points(options.grid, *options.range)
    wall, cpu, codes = [], [], []
    with engines.use("auto"), engines.batch():
        for i in sample(options, columns, stride):
            design = options.space.design(*points[i])
            w, c = time.perf_counter(), time.process_time()
            status, _ = prove_point(design, options, evaluate_design(design, options))
            wall.append(time.perf_counter() - w)
            cpu.append(time.process_time() - c)
            codes.append(int(point_status(status[None])[0]))
    return {"points": len(points), "sampled": len(wall), "wall": float(np.mean(wall)), "cpu": float(np.mean(cpu)),
            "max_cpu": float(np.max(cpu)), "statuses": collections.Counter(PROOF_STATUSES[c] for c in codes)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--maps", nargs="+", default=list(MAPS), metavar="TYPE:GRID")
    parser.add_argument("--columns", type=int, default=3, help="sampled columns of a G or H grid (default 3)")
    parser.add_argument("--stride", type=int, default=2, help="every STRIDE-th ratio of B1, C, E (default 2)")
    parser.add_argument("--cores", type=int, default=2, help="cores of the estimate (default 2)")
    parser.add_argument("--resolution", type=int, default=None, help="section resolution (default: the sweep's)")
    parser.add_argument("--max-boxes", type=int, default=DEFAULT_MAX_BOXES, help="box budget per square")
    parser.add_argument("--check", action="store_true", help="two points of B1 at resolution 24")
    args = parser.parse_args()
    if args.check:
        args.maps, args.stride, args.resolution = ["B1:4"], 2, 24
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; budget {args.max_boxes} boxes per "
          f"square; estimates on {args.cores} cores")
    print(f"{'map':>10} {'points':>7} {'sampled':>7} {'wall s/pt':>9} {'cpu s/pt':>8} {'max cpu':>7} "
          f"{'est. min (cpu)':>14} {'est. min (wall)':>15}  sampled statuses")
    for spec in args.maps:
        kind, grid = spec.split(":")
        r = time_map(kind, int(grid), args.columns, args.stride, args.resolution, args.max_boxes)
        size = grid if kind in ("B1", "C", "E") else f"{grid}x{grid}"
        print(f"{kind + ' ' + size:>10} {r['points']:7d} {r['sampled']:7d} {r['wall']:9.2f} {r['cpu']:8.2f} "
              f"{r['max_cpu']:7.1f} {r['points'] * r['cpu'] / args.cores / 60:14.1f} "
              f"{r['points'] * r['wall'] / args.cores / 60:15.1f}  {dict(r['statuses'])}", flush=True)
        if args.check:
            assert r["sampled"] == 2 and sum(r["statuses"].values()) == 2, r


if __name__ == "__main__":
    main()
