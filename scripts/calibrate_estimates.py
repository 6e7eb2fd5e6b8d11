"""Calibration of the cost model of :mod:`orthorobots._estimates`: peak memory and CPU time measured beside the model.

Each measurement is a fresh process, timed and sized by the kernel (``os.wait4``: peak resident set, user + system
CPU time), so imports count as they do for a user:

- ``analyze`` (the command, ``--preset fig4-C``) with each backend, and ``analyze --robot ur5`` (a robot chain), at
  several ``--resolution``;
- ``classify --preset fig4-C`` at several ``--resolution``;
- the analysis of a sweep's or a search's batch (compiled kernels, closed form), per design: ``--designs`` analyses
  in one process minus one, divided by the difference;
- a search's evaluation of a task shape (``design``): a short search, CPU time per shape evaluated;
- the first compilation of the analysis's kernels, then of the proof's (numba, into an empty ``NUMBA_CACHE_DIR``; the
  proof's measured once the analysis's are cached).

The table prints what was measured, what the model says and their ratio.  Memory is deterministic enough to check:
the model is meant as an upper bound, so ``--check`` (small resolutions, CI) fails when a measured peak exceeds the
model by more than 25 %.  CPU time depends on the machine and its load (the load average is printed); it is shown,
not checked.

Usage::

    python scripts/calibrate_estimates.py                  # the full table (minutes; up to about 3 GB of memory)
    python scripts/calibrate_estimates.py --check          # small resolutions; memory within the model
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time

from orthorobots import _estimates as est

CLI = [sys.executable, "-m", "orthorobots"]
MIB = 2.0**20

_BATCH = """
import sys, time
from orthorobots import Design, engine
from orthorobots.analysis.pipeline import AnalysisOptions, analyze
resolution, designs = int(sys.argv[1]), int(sys.argv[2])
options = AnalysisOptions(resolution=resolution, backend="closed-form")
with engine.use("numba"), engine.batch():
    for k in range(designs):
        analyze(Design(d2=1.0, d3=2.0 + 0.01 * k, r2=1.0, r3=0.5, d4=1.5), options=options)
"""

_PROOF = """
from orthorobots import engine, preset
from orthorobots.analysis.pipeline import analyze
from orthorobots.proof.certificate import certify
with engine.use("numba"), engine.batch():
    certify(analyze(preset("fig12-C"), resolution=32, backend="closed-form"))
"""

_SHAPES = """
import sys
from orthorobots.search.task import Task, design_for_task
result = design_for_task(Task(rho=(0.8, 1.4), z=(-0.25, 0.35)), selector="C", generations=int(sys.argv[1]),
                         popsize=4, certify=False, engine="numba")
print(sum(f.evaluations for f in result.families))
"""


def measure(argv, env=None) -> tuple[float, float, str]:
    """``(peak resident bytes, CPU seconds, stdout)`` of one child process."""
    with tempfile.TemporaryFile("w+") as out:
        child = subprocess.Popen(argv, stdout=out, stderr=subprocess.DEVNULL, env=env)
        _, status, usage = os.wait4(child.pid, 0)
        child.returncode = os.waitstatus_to_exitcode(status)
        out.seek(0)
        text = out.read()
    if child.returncode != 0:
        raise SystemExit(f"failed ({child.returncode}): {' '.join(argv)}")
    return usage.ru_maxrss * 1024.0, usage.ru_utime + usage.ru_stime, text


def row(what: str, bytes_: float, model_bytes: float | None, seconds: float, model_seconds: float | None) -> str:
    def ratio(a, b):
        return f"{a / b:.2f}" if b else ""

    mem = f"{bytes_ / MIB:8.0f} | {model_bytes / MIB:8.0f} | {ratio(bytes_, model_bytes)}" if model_bytes else \
        f"{bytes_ / MIB:8.0f} | | "
    return f"| {what} | {mem} | {seconds:8.3g} | {model_seconds:8.3g} | {ratio(seconds, model_seconds)} |" \
        if model_seconds else f"| {what} | {mem} | {seconds:8.3g} | | |"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="small resolutions; fail when memory exceeds the model")
    parser.add_argument("--designs", type=int, default=40, help="analyses per batch measurement")
    args = parser.parse_args()
    check = args.check
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; CPU time is user + system")
    print("| what | peak MiB | model MiB | ratio | CPU s | model s | ratio |\n|---|---|---|---|---|---|---|")
    over = []

    def record(what, bytes_, model_bytes, seconds, model_seconds):
        print(row(what, bytes_, model_bytes, seconds, model_seconds), flush=True)
        if model_bytes and bytes_ > 1.25 * model_bytes:
            over.append(what)

    resolutions = (16, 64) if check else (64, 256, 512, 1024, 2048)
    for backend in ("closed-form", "pinocchio"):
        for r in resolutions:
            b, s, _ = measure([*CLI, "analyze", "--preset", "fig4-C", "--backend", backend, "--resolution", str(r)])
            cost = est.ANALYSIS[backend]
            record(f"analyze {backend} {r}", b, cost.bytes(r), s, cost.seconds(r))
    for r in (16,) if check else (16, 48, 96):
        b, s, _ = measure([*CLI, "analyze", "--robot", "ur5", "--resolution", str(r)])
        record(f"analyze --robot ur5 {r}", b, est.ANALYSIS["chain"].bytes(r), s, est.ANALYSIS["chain"].seconds(r))
    for r in (64,) if check else (128, 512, 1024, 2048):
        b, s, _ = measure([*CLI, "classify", "--preset", "fig4-C", "--resolution", str(r)])
        record(f"classify {r}", b, est.CLASSIFY.bytes(r), s, est.CLASSIFY.seconds(r))
    if check:
        print("(--check: the batch, search and compilation rows are skipped)")
    else:
        for r in (32, 64, 128, 256):
            _, one, _ = measure([sys.executable, "-c", _BATCH, str(r), "1"])
            b, many, _ = measure([sys.executable, "-c", _BATCH, str(r), str(args.designs)])
            per = (many - one) / (args.designs - 1)
            record(f"batch analysis {r}, per design", b, None, per, est.BATCH.seconds(r))
        _, few, n_few = measure([sys.executable, "-c", _SHAPES, "1"])
        _, more, n_more = measure([sys.executable, "-c", _SHAPES, "5"])
        per = (more - few) / (int(n_more) - int(n_few))
        record("design: one task shape", 0.0, None, per, est.SHAPE_SECONDS)
        with tempfile.TemporaryDirectory() as cache:
            env = {**os.environ, "NUMBA_CACHE_DIR": cache}
            for group, code in (("analysis", _BATCH), ("proof", _PROOF)):
                started = time.perf_counter()
                _, cold, _ = measure([sys.executable, "-c", code, "32", "1"], env=env)
                wall = time.perf_counter() - started
                _, warm, _ = measure([sys.executable, "-c", code, "32", "1"], env=env)
                print(f"compiling the {group} kernels: {cold - warm:.1f} s of CPU time ({wall:.1f} s wall, the load "
                      f"above); model {est.COMPILE_SECONDS[group]:g} s")
    if over:
        print(f"memory above the model by more than 25 %: {', '.join(over)}", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
