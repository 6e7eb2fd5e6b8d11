"""Benchmark: bytes written per computed point, the old ``.npz`` store against the zarr store.

A type-G ``N x N`` grid (type C is scale-invariant: its sweep is a ratio curve, not a grid) is driven through the
real :func:`orthorobots.sweep.run.run_sweep` with a fast fake evaluate function (eta and the RDW centre are smooth
functions of the design, so the compressed chunks look like real data), one process (``jobs=1``), so that every
byte is written by this process.  Bytes are ``psutil.Process().io_counters().write_chars`` (bytes passed to
``write``), and also the sizes of the files in the store at the end.

The old store (:class:`OldSweepFile` below, the previous sweep writer, kept here as the baseline; the package only
reads and converts its files) rewrote the whole ``.npz`` after every task of 4 designs.  Its file has a fixed size
for a given n (``np.savez`` does not compress), so its bytes per point are measured on ``--old-saves`` saves and
scaled, instead of the ~22,500 saves (~1.7 TB) of a 300 x 300 sweep.

Usage::

    python scripts/bench_store.py            # 300 x 300
    python scripts/bench_store.py --check    # 30 x 30, quick, asserts the new store writes less
"""

from __future__ import annotations

import argparse
import json
import math
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import psutil

from orthorobots.sweep.run import _provenance, run_sweep, sweep_options
from orthorobots.sweep.store import DONE, FAILED, SweepStore

OLD_CHUNK = 4  # designs per task (and per rewrite) of the old sweep


@dataclass
class OldSweepFile:
    """The previous results file of a sweep: a ``.npz`` rewritten whole, atomically, after every task.

    Arrays ``points (n, 2)``, ``eta``, ``regular_ratio``, ``rdw_center (n, 2)``, ``status`` (0 pending, 1 done,
    2 failed), ``error`` and ``provenance`` (a JSON string): the format that
    :meth:`orthorobots.sweep.store.SweepFile.load` still reads and :func:`orthorobots.sweep.store.convert_npz`
    converts.
    """

    points: np.ndarray
    eta: np.ndarray
    regular_ratio: np.ndarray
    rdw_center: np.ndarray
    status: np.ndarray
    error: np.ndarray
    provenance: dict

    @classmethod
    def new(cls, points: np.ndarray, provenance: dict) -> OldSweepFile:
        n = len(points)
        return cls(points=np.asarray(points, float), eta=np.full(n, np.nan), regular_ratio=np.full(n, np.nan),
                   rdw_center=np.full((n, 2), np.nan), status=np.zeros(n, np.int8),
                   error=np.array([""] * n, dtype="<U200"), provenance=dict(provenance))

    def record(self, index: int, eta: float, regular_ratio: float, center, error: str | None) -> None:
        if error is None:
            self.eta[index], self.regular_ratio[index] = eta, regular_ratio
            self.rdw_center[index] = center
            self.status[index] = DONE
        else:
            self.status[index] = FAILED
            self.error[index] = error[:200]

    def save(self, path: Path) -> None:
        """Write atomically (a temporary file in the same folder, then ``os.replace``), as the old sweep did."""
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, points=self.points, eta=self.eta, regular_ratio=self.regular_ratio,
                         rdw_center=self.rdw_center, status=self.status, error=self.error,
                         provenance=np.array(json.dumps(self.provenance, sort_keys=True)))
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise


def fake_evaluate(design, options):
    """A fast stand-in for the analysis: smooth, deterministic values of the design's lengths."""
    x, y = design.d3, design.d4
    eta = 0.5 + 0.1 * math.sin(x) * math.cos(y)
    return eta, 0.8 * eta, (1.0 + 0.1 * x, 0.05 * y)


def _written() -> int:
    return psutil.Process().io_counters().write_chars


def _files_size(path: Path) -> int:
    return sum(p.stat().st_size for p in path.rglob("*") if p.is_file())


def bench_new(grid: int, folder: Path) -> tuple[int, int, int, int, int]:
    """``(points, bytes written, bytes on disk, tasks, designs per chunk)`` of a whole sweep into the zarr store
    (a task writes one or more chunks)."""
    options = sweep_options("G", grid=grid)
    out = folder / "G.zarr"
    start = _written()
    result = run_sweep(options, out, jobs=1, progress=False, evaluate=fake_evaluate)
    written = _written() - start
    store = SweepStore.open(out)
    return result.computed, written, _files_size(out), len(result.tasks), store.chunk


def bench_old(grid: int, folder: Path, saves: int) -> tuple[int, int, int]:
    """``(points, bytes written per save, file size)`` of the old store: ``saves`` rewrites after 4 designs each."""
    options = sweep_options("G", grid=grid)
    sp = options.space
    points = sp.grid_points(grid, *options.range)
    data = OldSweepFile.new(points, _provenance(options, fake_evaluate))
    path = folder / "G.npz"
    written = 0
    for task in range(saves):
        for i in range(task * OLD_CHUNK, (task + 1) * OLD_CHUNK):
            eta, ratio, center = fake_evaluate(sp.design(*points[i]), options)
            data.record(i, eta, ratio, center, None)
        start = _written()
        data.save(path)
        written += _written() - start
    return len(points), written // saves, path.stat().st_size


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--grid", type=int, default=300)
    parser.add_argument("--old-saves", type=int, default=20, help="rewrites of the old file to measure")
    parser.add_argument("--check", action="store_true", help="small quick run (30 x 30) with assertions")
    args = parser.parse_args()
    grid = 30 if args.check else args.grid
    with tempfile.TemporaryDirectory() as tmp:
        n, new_written, new_size, tasks, chunk = bench_new(grid, Path(tmp))
        n_old, per_save, old_size = bench_old(grid, Path(tmp), min(args.old_saves, 3) if args.check else args.old_saves)
    old_per_point = per_save / OLD_CHUNK
    new_per_point = new_written / n
    print(f"type G {grid} x {grid}: {n} points (fake fast evaluate, one process)")
    print("| store | bytes written per point | per task | on disk |")
    print("|---|---|---|---|")
    print(f"| old .npz (rewritten whole every {OLD_CHUNK} designs) | {old_per_point:,.0f} | {per_save:,.0f} "
          f"| {old_size:,} |")
    print(f"| zarr, {chunk}-design chunks ({tasks} tasks) | {new_per_point:,.1f} "
          f"| {new_written / tasks:,.0f} | {new_size:,} |")
    print(f"ratio old / new: {old_per_point / new_per_point:,.0f}x")
    if args.check:
        assert n == n_old == grid * grid
        assert per_save >= old_size > 0 and new_written >= new_size > 0
        assert old_per_point > 10 * new_per_point, (old_per_point, new_per_point)


if __name__ == "__main__":
    main()
