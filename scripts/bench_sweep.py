"""Benchmark: sweep throughput (designs per second) with 1 and 2 joblib workers and with a Dask LocalCluster of 1
and 2 workers, the speed-ups against one worker, and whether all runs give identical results.

Every run is a fresh sweep into its own zarr store (the workers write their chunks).  The joblib times include
starting the loky workers (this process is warmed up by a 2 x 2 sweep first); the Dask times do not include
starting the cluster (127.0.0.1, no dashboard), which is started before the clock.  Cores are shared: run it on an
otherwise idle machine.

Usage::

    python scripts/bench_sweep.py [--type H] [--grid 12] [--resolution 64]
    python scripts/bench_sweep.py --check     # small and quick, asserts identical results
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from orthorobots.cluster import local_cluster
from orthorobots.sweep import available_cores, run_sweep, sweep_options


def _timed(options, out: Path, **kwargs):
    start = time.perf_counter()
    result = run_sweep(options, out, progress=False, **kwargs)
    return result, time.perf_counter() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--type", default="H")
    parser.add_argument("--grid", type=int, default=12)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--check", action="store_true", help="a 4 x 4 grid at resolution 24, with assertions")
    args = parser.parse_args()
    grid, resolution = (4, 24) if args.check else (args.grid, args.resolution)
    options = sweep_options(args.type, grid=grid, resolution=resolution)
    workers = [w for w in (1, 2) if w <= available_cores()]
    run_sweep(sweep_options(args.type, grid=2, resolution=resolution), None, jobs=1, progress=False)  # warm-up
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for jobs in workers:
            runs[("joblib", jobs)] = _timed(options, folder / f"joblib-{jobs}.zarr", jobs=jobs)
        for n in workers:
            with local_cluster(n) as cluster:
                runs[("dask", n)] = _timed(options, folder / f"dask-{n}.zarr", scheduler=cluster.scheduler_address)
        data = {key: result.data for key, (result, _) in runs.items()}
    reference = data[("joblib", 1)]
    same = all(np.array_equal(d.status, reference.status) and np.array_equal(d.eta, reference.eta, equal_nan=True)
               and np.array_equal(d.rdw_center, reference.rdw_center, equal_nan=True) for d in data.values())
    n = len(reference.points)
    print(f"type {args.type}, {n} designs, resolution {resolution}, identical results: {same}")
    print("| scheduler | workers | designs / s | speed-up |")
    print("|---|---|---|---|")
    for (kind, w), (_, elapsed) in runs.items():
        one = n / runs[(kind, 1)][1]
        print(f"| {kind} | {w} | {n / elapsed:.1f} | {(n / elapsed) / one:.2f}x |")
    if args.check:
        assert same, "parallel runs differ"
        assert all(result.computed == n for result, _ in runs.values())
        assert all(result.writers for result, _ in runs.values())


if __name__ == "__main__":
    main()
