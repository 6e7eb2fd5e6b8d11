"""Benchmark: sweep throughput (designs per second) with one and two joblib workers, and the speed-up.

Usage::

    python scripts/bench_sweep.py [--type H] [--grid 12]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from orthorobots.sweep import run_sweep, sweep_options


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--type", default="H")
    parser.add_argument("--grid", type=int, default=12)
    args = parser.parse_args()
    options = sweep_options(args.type, grid=args.grid)
    rates, results = {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for jobs in (1, 2):
            start = time.perf_counter()
            result = run_sweep(options, Path(tmp) / f"{jobs}.npz", jobs=jobs, progress=False)
            elapsed = time.perf_counter() - start
            rates[jobs] = len(result.data.points) / elapsed
            results[jobs] = result.data.eta
    same = np.array_equal(results[1], results[2])
    print(f"type {args.type}, {len(results[1])} designs, identical results: {same}")
    print("| workers | designs / s | speed-up |")
    print("|---|---|---|")
    for jobs, rate in rates.items():
        print(f"| {jobs} | {rate:.1f} | {rate / rates[1]:.2f}x |")


if __name__ == "__main__":
    main()
