"""Benchmark: sweep throughput (designs per second) with 1 and 2 joblib workers and with a Dask LocalCluster of 1
and 2 workers, the speed-ups against one worker, and whether all runs give identical results.

Every run is a fresh sweep into its own zarr store (the workers write their chunks), timed after a 2 x 2 warm-up
sweep with the same workers (its time, which includes starting the workers and their imports, is printed beside);
the Dask LocalCluster (127.0.0.1, no dashboard) is started before the warm-up.  Cores are shared: the load average
is printed; run it on an otherwise idle machine.  BLAS/OpenMP threads are limited to one per process (as loky and
Dask do in their workers), so that "1 worker" is one core: without the limit a ``--jobs 1`` sweep in the main
process lets numpy's BLAS use every core.

Usage::

    python scripts/bench_sweep.py [--type H] [--grid 12] [--resolution 64]
    python scripts/bench_sweep.py --check     # small and quick, asserts identical results
"""

from __future__ import annotations

import argparse
import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one thread per worker, as in the
    os.environ.setdefault(_name, "1")                                       # loky and Dask workers

import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from orthorobots.cluster import local_cluster  # noqa: E402
from orthorobots.sweep import available_cores, run_sweep, sweep_options  # noqa: E402


def _timed(options, folder: Path, name: str, repeat: int, **kwargs):
    """The result and the best of ``repeat`` wall times of a fresh sweep, after a 2 x 2 warm-up sweep (whose time,
    which includes starting and importing in the workers, is returned too)."""
    start = time.perf_counter()
    run_sweep(sweep_options(options["type"], grid=2, resolution=options["resolution"]), folder / f"{name}-warm.zarr",
              progress=False, chunk=1, **kwargs)  # 4 tasks of 1 design: every worker starts
    warm = time.perf_counter() - start
    times = []
    for i in range(repeat):
        start = time.perf_counter()
        result = run_sweep(options, folder / f"{name}-{i}.zarr", progress=False, **kwargs)
        times.append(time.perf_counter() - start)
    return result, min(times), warm


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--type", default="H")
    parser.add_argument("--grid", type=int, default=12)
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=2, help="timed runs per configuration (the best is kept)")
    parser.add_argument("--check", action="store_true", help="a 4 x 4 grid at resolution 24, with assertions")
    args = parser.parse_args()
    grid, resolution = (4, 24) if args.check else (args.grid, args.resolution)
    options = sweep_options(args.type, grid=grid, resolution=resolution)
    workers = [w for w in (1, 2) if w <= available_cores()]
    load = os.getloadavg()
    repeat = 1 if args.check else args.repeat
    runs = {}
    with tempfile.TemporaryDirectory() as tmp:
        folder = Path(tmp)
        for jobs in workers:
            runs[("joblib", jobs)] = _timed(options, folder, f"joblib-{jobs}", repeat, jobs=jobs)
        for n in workers:
            with local_cluster(n) as cluster:
                runs[("dask", n)] = _timed(options, folder, f"dask-{n}", repeat, scheduler=cluster.scheduler_address)
        data = {key: result.data for key, (result, _, _) in runs.items()}
    reference = data[("joblib", 1)]
    same = all(np.array_equal(d.status, reference.status) and np.array_equal(d.eta, reference.eta, equal_nan=True)
               and np.array_equal(d.rdw_center, reference.rdw_center, equal_nan=True) for d in data.values())
    n = len(reference.points)
    print(f"type {args.type}, {n} designs, resolution {resolution}, best of {repeat}, identical results: {same}")
    print(f"load average before the run: {load[0]:.2f} on {available_cores()} cores")
    print("| scheduler | workers | designs / s | speed-up | first 2 x 2 sweep, s (worker start-up) |")
    print("|---|---|---|---|---|")
    for (kind, w), (_, elapsed, warm) in runs.items():
        one = n / runs[(kind, 1)][1]
        print(f"| {kind} | {w} | {n / elapsed:.1f} | {(n / elapsed) / one:.2f}x | {warm:.2f} |")
    if args.check:
        assert same, "parallel runs differ"
        assert all(result.computed == n for result, _, _ in runs.values())
        assert all(result.writers for result, _, _ in runs.values())


if __name__ == "__main__":
    main()
