"""Benchmark: sweep throughput (designs per second) against the number of workers, joblib's loky pool and a Dask
LocalCluster, the speed-ups against one worker, the overhead per design, and whether all runs give identical results.

Scaling mode (the default).  Every run is a fresh sweep into its own zarr store (the workers write their chunks),
right after a 2 x 2 warm-up sweep with the same workers (so every worker has started and imported; its time is
printed as "warm-up"):

- ``loky`` 1 and 2 workers: worker processes in both cases (``run_sweep(processes=True)``), so one and two workers
  are measured the same way; ``in process`` is what ``--jobs 1`` does (no worker process), for reference;
- ``dask`` LocalCluster (127.0.0.1, no dashboard, profiler off) of 1, 2 and ``--dask-workers`` more
  (more workers than cores are marked oversubscribed).

The runs are repeated ``--repeat`` times, interleaved for the local pools, and the fastest is kept.  From the task
summaries each run also gives, per design: the analysis time measured inside the workers, the time the tasks spent
in the store (open, read, write), and the rest of ``workers x wall`` (starting tasks, the client, idle workers at
the end).  Their sum beside the analysis is the overhead per design.

The machine may be shared: the load average before the run is printed, and each row gives the CPU that processes
other than this benchmark's used during it (``other``, in cores, from ``/proc/stat``; needs psutil).  Quote only
rows where it is near 0; ``--quiet SECONDS`` waits for a quiet machine before each timed run and repeats a
disturbed one.  BLAS/OpenMP threads are limited to one per process (as loky and Dask do in their workers).

``--fake MS`` replaces the analysis by a busy loop of MS milliseconds per design (deterministic values): with a small
MS it shows the sweep's own overhead, with 10 it is a sweep once the analysis takes 10 ms.

Map mode (``--map TYPE``): one sweep of ``--grid`` into a temporary store with ``--jobs`` local workers, timed from
the call to the end, the start of the worker pool included (it is this process's first), no optimiser; prints its
wall time and where it went.  Type C is scale-invariant: ``--map C --grid 100`` computes 100 ratios, from which the
100 x 100 map is drawn (``orthorobots sweep --type C --grid 100``); G and H compute ``grid x grid`` designs.

Usage::

    python scripts/bench_sweep.py [--type H] [--grid 12] [--resolution 64] [--repeat 3] [--fake MS] [--quiet 120]
    python scripts/bench_sweep.py --map C --grid 100 [--jobs 2] [--fake 10]
    python scripts/bench_sweep.py --check     # small and quick, asserts identical results
"""

from __future__ import annotations

import argparse
import os

for _name in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):  # one thread per worker, as in the
    os.environ.setdefault(_name, "1")                                       # loky and Dask workers

import math  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from orthorobots.cluster import local_cluster  # noqa: E402
from orthorobots.robot.space import space  # noqa: E402
from orthorobots.sweep.run import available_cores, evaluate_design, run_sweep, sweep_options  # noqa: E402


def make_fake(ms: float):
    """An evaluate function that keeps a core busy ``ms`` milliseconds and returns smooth deterministic values."""

    def fake(design, options):
        end = time.perf_counter() + ms / 1000
        while time.perf_counter() < end:
            pass
        x, y = design.d2 + design.d3 + design.r2, design.d4
        eta = 0.5 + 0.1 * math.sin(x) * math.cos(y)
        return eta, 0.8 * eta, (1.0 + 0.1 * x, 0.05 * y)

    fake.__qualname__ = fake.__name__ = f"fake_{ms:g}ms"
    return fake


class OtherLoad:
    """CPU seconds used during the block by processes other than this one and its children (None without psutil)."""

    def __enter__(self):
        self.start = self._sample()
        return self

    def __exit__(self, *exc):
        stop = self._sample()
        self.cpu = None
        if self.start is not None and stop is not None:
            (busy0, own0, live0), (busy1, own1, live1) = self.start, stop
            ours = own1 - own0 + sum(v - live0.get(pid, 0.0) for pid, v in live1.items())
            ours -= sum(v for pid, v in live0.items() if pid not in live1)  # reaped: counted whole in own1
            self.cpu = max(0.0, busy1 - busy0 - ours)

    @staticmethod
    def _sample():
        """(busy CPU seconds of the machine, of this process and its reaped children, {pid: of a live child})."""
        try:
            import psutil

            with open("/proc/stat") as f:
                ticks = [int(v) for v in f.readline().split()[1:9]]
        except (ImportError, OSError):
            return None
        busy = (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")  # all but idle and iowait
        t = os.times()
        live = {}
        for child in psutil.Process().children(recursive=True):
            try:
                c = child.cpu_times()
                live[child.pid] = c.user + c.system
            except psutil.Error:
                pass
        return busy, t.user + t.system + t.children_user + t.children_system, live


class Run:
    """One timed sweep: its wall time, the CPU others used meanwhile, and the task summaries."""

    def __init__(self, result, wall: float, other: float | None, workers: int, started: float) -> None:
        self.result, self.wall, self.other, self.workers = result, wall, other, workers
        self.started = started  # time.monotonic() when run_sweep was called
        self.n = result.computed
        tasks = result.tasks
        self.analysis = sum(t["evaluate_seconds"] for t in tasks)
        self.store = sum(t["store_seconds"] for t in tasks)
        self.rest = workers * wall - sum(t["stop"] - t["start"] for t in tasks)

    @property
    def rate(self) -> float:
        return self.n / self.wall

    def per_design_ms(self, seconds: float) -> float:
        return 1e3 * seconds / self.n


#: ``--quiet`` seconds: how long to wait for a quiet machine before a timed run (0: do not wait).
QUIET = {"seconds": 0.0}
_QUIET_CORES = 0.1  # a run during which other processes used more is "disturbed"


def _busy_seconds() -> float:
    with open("/proc/stat") as f:
        ticks = [int(v) for v in f.readline().split()[1:9]]
    return (sum(ticks) - ticks[3] - ticks[4]) / os.sysconf("SC_CLK_TCK")


def _wait_quiet(seconds: float) -> None:
    """Wait (at most ``seconds``) until the whole machine used less than 0.1 core over 2 s."""
    deadline = time.monotonic() + seconds
    while time.monotonic() < deadline:
        start = _busy_seconds()
        time.sleep(2.0)
        if (_busy_seconds() - start) / 2.0 < _QUIET_CORES:
            return


def _sweep(options, out: Path, **kwargs) -> Run:
    """One timed sweep.  With ``--quiet``: after waiting for a quiet machine, and run again (twice at most) if
    other processes used more than 0.1 core during it; the least disturbed run is returned."""
    workers = kwargs.pop("workers")
    runs = []
    for attempt in range(3 if QUIET["seconds"] else 1):
        if QUIET["seconds"]:
            _wait_quiet(QUIET["seconds"])
        with OtherLoad() as load:
            started, start = time.monotonic(), time.perf_counter()
            result = run_sweep(options, out.with_name(f"{out.stem}-{attempt}.zarr"), progress=False, **kwargs)
            wall = time.perf_counter() - start
        runs.append(Run(result, wall, load.cpu, workers, started))
        if load.cpu is None or load.cpu / wall < _QUIET_CORES:
            break
    return min(runs, key=lambda r: (r.other or 0.0) / r.wall)


def _warm(options, folder: Path, name: str, evaluate, workers: int, **kwargs) -> float:
    """A 2 x 2 sweep in tasks of one design, repeated until every worker has computed one; its time."""
    start = time.perf_counter()
    small = sweep_options(options.kind, grid=2 if options.kind in ("G", "H") else 4, resolution=options.resolution)
    for i in range(5):
        result = run_sweep(small, folder / f"{name}-warm-{i}.zarr", progress=False, chunk=1, evaluate=evaluate,
                           **kwargs)
        if len(result.writers) >= min(workers, result.computed):
            break
    return time.perf_counter() - start


def bench_scaling(args, options, evaluate, folder: Path) -> dict:
    cores = available_cores()
    local = [("in process", 1, {"jobs": 1}), *[("loky", w, {"jobs": w, "processes": True})
                                                for w in (1, 2) if w <= cores]]
    runs, warm = {}, {}
    for rep in range(args.repeat):  # interleaved, so that a burst of other load hits every configuration alike
        for kind, w, kwargs in local:
            name = f"{kind.replace(' ', '-')}-{w}-{rep}"
            seconds = _warm(options, folder, name, evaluate, w, **kwargs)  # the pool may have been resized
            warm.setdefault((kind, w), seconds)
            run = _sweep(options, folder / f"{name}.zarr", evaluate=evaluate, workers=w, **kwargs)
            runs.setdefault((kind, w), []).append(run)
    for w in args.dask_workers:
        with local_cluster(w) as cluster:
            address = cluster.scheduler_address
            warm[("dask", w)] = _warm(options, folder, f"dask-{w}", evaluate, w, scheduler=address)
            for rep in range(args.repeat):
                run = _sweep(options, folder / f"dask-{w}-{rep}.zarr", evaluate=evaluate, workers=w,
                             scheduler=address)
                runs.setdefault(("dask", w), []).append(run)
    return {key: (min(rs, key=lambda r: r.wall), warm[key], rs) for key, rs in runs.items()}


def report_scaling(args, options, evaluate_name: str, runs: dict, load) -> bool:
    cores = available_cores()
    data = {key: best.result.data for key, (best, _, _) in runs.items()}
    reference = data[("in process", 1)]
    same = all(np.array_equal(d.status, reference.status) and np.array_equal(d.eta, reference.eta, equal_nan=True)
               and np.array_equal(d.regular_ratio, reference.regular_ratio, equal_nan=True)
               and np.array_equal(d.rdw_center, reference.rdw_center, equal_nan=True) for d in data.values())
    n = len(reference.points)
    print(f"type {args.type}, {n} designs, resolution {options.resolution}, evaluate {evaluate_name}, "
          f"best of {args.repeat}, identical results: {same}")
    print(f"load average before the run: {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {cores} cores")
    print("| scheduler | workers | designs / s, best (each run) | speed-up, best (median) | tasks "
          "| analysis, ms / design "
          "| overhead, ms / design (store + rest) | other load, cores | warm-up, s |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (kind, w), (best, warm, all_runs) in runs.items():
        one = runs.get(("loky" if kind == "in process" else kind, 1), runs[("in process", 1)])[0]
        store, rest = best.per_design_ms(best.store), best.per_design_ms(best.rest)
        other = "n/a" if best.other is None else f"{best.other / best.wall:.2f}"
        label = f"{w} (oversubscribed)" if w > cores else str(w)
        rates = "/".join(f"{r.rate:.1f}" for r in all_runs)
        median = float(np.median([r.rate for r in all_runs]))
        median_one = float(np.median([r.rate for r in runs.get(("loky" if kind == "in process" else kind, 1),
                                                                runs[("in process", 1)])[2]]))
        print(f"| {kind} | {label} | {best.rate:.1f} ({rates}) | {best.rate / one.rate:.2f}x "
              f"({median / median_one:.2f}x) "
              f"| {len(best.result.tasks)} | {best.per_design_ms(best.analysis):.1f} | {store + rest:.2f} "
              f"({store:.2f} + {rest:.2f}) | {other} | {warm:.2f} |")
    print("speed-up: loky and in process against 1 loky worker, dask against 1 dask worker.  Per design: analysis is "
          "the time in evaluate (in the workers), overhead the rest of workers x wall time: in the store (open, read, "
          "write) + elsewhere (dispatch, client, idle workers); designs/s = workers / (analysis + overhead)")
    return same


def bench_map(args, options, evaluate, folder: Path) -> None:
    jobs = available_cores() if args.jobs == -1 else args.jobs
    n = len(space(args.map).grid_points(args.grid, *options.range))
    print(f"map: type {args.map}, --grid {args.grid}: {n} designs, resolution {options.resolution}, "
          f"evaluate {evaluate.__qualname__}, {jobs} local worker{'s' if jobs > 1 else ''}")
    load = os.getloadavg()
    run = _sweep(options, folder / "map.zarr", evaluate=evaluate, workers=jobs, jobs=jobs, processes=jobs > 1)
    start = run.started
    tasks = run.result.tasks
    first, last = min(t["start"] for t in tasks), max(t["stop"] for t in tasks)
    ends = sorted({t["pid"]: t["stop"] for t in sorted(tasks, key=lambda t: t["stop"])}.values())
    other = "n/a" if run.other is None else f"{run.other / run.wall:.2f} cores"
    print(f"wall time {run.wall:.1f} s ({run.rate:.1f} designs/s); load average before {load[0]:.2f}, "
          f"other load during it {other}")
    print(f"  before the first task started (store, worker start-up and imports): {first - start:.2f} s")
    print(f"  tasks: {len(tasks)}, analysis {run.analysis:.1f} s in the workers "
          f"({run.per_design_ms(run.analysis):.1f} ms / design), store {run.store:.2f} s")
    print(f"  idle tail (first worker done to last worker done): {ends[-1] - ends[0]:.2f} s; "
          f"after the last task (result, clean-up): {start + run.wall - last:.2f} s")
    print(f"  within one minute: {run.wall <= 60}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--type", default="H")
    parser.add_argument("--grid", type=int, default=None, help="default 12 (scaling), 100 (map)")
    parser.add_argument("--resolution", type=int, default=64)
    parser.add_argument("--repeat", type=int, default=3, help="timed runs per configuration (the best is kept)")
    parser.add_argument("--fake", type=float, default=None, metavar="MS",
                        help="replace the analysis by MS milliseconds of busy loop per design")
    parser.add_argument("--dask-workers", type=lambda s: [int(v) for v in s.split(",") if v], default=None,
                        metavar="N,N,...", help="LocalCluster sizes (default 1,2,3,4; 1,2 with --check)")
    parser.add_argument("--map", choices=["B1", "C", "E", "G", "H"], default=None,
                        help="time one full sweep of this type instead (see the notes above)")
    parser.add_argument("--jobs", type=int, default=-1, help="local workers of --map (default all cores)")
    parser.add_argument("--quiet", type=float, default=0.0, metavar="SECONDS",
                        help="before each timed run wait up to SECONDS for a quiet machine, and run again if other "
                             "processes used more than 0.1 core during it (default 0: no waiting)")
    parser.add_argument("--check", action="store_true", help="a 4 x 4 grid at resolution 24, with assertions")
    args = parser.parse_args()
    QUIET["seconds"] = args.quiet
    evaluate = evaluate_design if args.fake is None else make_fake(args.fake)
    with tempfile.TemporaryDirectory() as tmp:
        if args.map:
            options = sweep_options(args.map, grid=args.grid or 100, resolution=args.resolution)
            args.grid = options.grid
            bench_map(args, options, evaluate, Path(tmp))
            return
        if args.check:
            args.grid, args.resolution, args.repeat = 4, 24, 1
            args.dask_workers = args.dask_workers or [1, 2]
        options = sweep_options(args.type, grid=args.grid or 12, resolution=args.resolution)
        args.dask_workers = args.dask_workers or [1, 2, 3, 4]
        load = os.getloadavg()
        runs = bench_scaling(args, options, evaluate, Path(tmp))
        same = report_scaling(args, options, evaluate.__qualname__, runs, load)
    if args.check:
        n = len(runs[("in process", 1)][0].result.data.points)
        assert same, "parallel runs differ"
        assert all(best.result.computed == n for best, _, _ in runs.values())
        # Each chunk is written by the worker that computed it: at most one writer per worker (a loaded machine may
        # hand every task to the worker that started first, so fewer writers than workers is allowed).
        assert all(1 <= len(best.result.writers) <= min(w, len(best.result.tasks)) for (_, w), (best, _, _)
                   in runs.items()), "the chunks are written by the workers"
        assert os.getpid() not in runs[("loky", 1)][0].result.writers  # one worker, in a worker process


if __name__ == "__main__":
    main()
