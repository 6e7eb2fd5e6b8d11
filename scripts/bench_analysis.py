"""Benchmark: time per design of the analysis, this implementation beside a previous one, in one run.

The designs are the six presets and 20 seeded random general designs (every length non-zero).  Each implementation
runs in its own fresh Python process with one BLAS thread (one core): the previous one from ``git archive`` of
``--previous`` (default: the commit before the speed work of issue 11) unpacked into a temporary folder, this one
from the working tree.  The two processes run one after the other twice, alternating, and every figure is the best
of the medians, so that a load change during the run does not favour one side.  Every figure is also printed as a
ratio: the previous implementation against this one, and the other configurations of this implementation (its
numpy engine, the Pinocchio backend, the paper's method, a 4x finer grid) against its global closed-form analysis.
"This" is the compiled engine (numba), the one sweeps and design searches use; "numpy engine" is the same analysis
with the numpy reference, the one a single ``orthorobots analyze`` uses.

Usage::

    python scripts/bench_analysis.py [--repeat 5] [--previous REV] [--random 20]
    python scripts/bench_analysis.py --check     # two designs, one repeat (CI: the script and both sides still run)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tarfile
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: The last commit before issue 11's speed work (the release that closed issues 9, 10, 12 and 13).
PREVIOUS = "044bbf7"

#: Run inside each implementation's process: times every (design, configuration) and prints JSON.
WORKER = r"""
import contextlib, json, statistics, sys, time
try:  # the package's layout since the subpackages, then the flat layout of earlier commits
    from orthorobots.analysis.pipeline import analyze
except ImportError:
    from orthorobots.analysis import analyze
from orthorobots import Design
try:
    from orthorobots import engine
except ImportError:  # an implementation before the engines: numpy only
    engine = None
job = json.load(sys.stdin)
out = []
for d in job["designs"]:
    design = Design(**d)
    row = []
    for options in job["configs"]:
        options = dict(options)
        name = options.pop("engine", None)
        with engine.use(name) if engine and name else contextlib.nullcontext():
            analyze(design, **options)  # warm-up (and, the first time, the kernels' compilation or cache load)
            times, eta = [], 0.0
            for _ in range(job["repeat"]):
                start = time.perf_counter()
                eta = analyze(design, **options).eta
                times.append(time.perf_counter() - start)
        row.append({"time": statistics.median(times), "eta": eta})
    out.append(row)
print(json.dumps(out))
"""


def random_designs(count: int, seed: int = 2026) -> dict[str, dict]:
    """``count`` general designs: d2, d3, r2, r3 uniform in [0.1, 2], d4 uniform in [0.5, 2] (seeded)."""
    import numpy as np

    rng = np.random.default_rng(seed)
    out = {}
    for i in range(count):
        d2, d3, r2, r3 = rng.uniform(0.1, 2.0, 4)
        out[f"random-{i:02d}"] = {"d2": float(d2), "d3": float(d3), "r2": float(r2), "r3": float(r3),
                                  "d4": float(rng.uniform(0.5, 2.0))}
    return out


def previous_tree(rev: str, folder: Path) -> Path | None:
    """Unpack ``orthorobots/`` of ``rev`` into ``folder``; None (with a note) when git or the commit is missing."""
    try:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", "--format=tar", rev, "orthorobots"],
                                 capture_output=True, check=True).stdout
    except (OSError, subprocess.CalledProcessError) as error:
        detail = getattr(error, "stderr", b"") or b""
        print(f"note: no previous implementation ({rev}): {detail.decode().strip() or error}", file=sys.stderr)
        return None
    path = folder / "archive.tar"
    path.write_bytes(archive)
    with tarfile.open(path) as tar:
        tar.extractall(folder, filter="data")
    return folder


def run_worker(source: Path, designs: list[dict], configs: list[dict], repeat: int) -> list[list[dict]]:
    """Time ``designs`` x ``configs`` in a fresh process that imports orthorobots from ``source``."""
    env = dict(os.environ, PYTHONPATH=str(source), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    job = json.dumps({"designs": designs, "configs": configs, "repeat": repeat})
    done = subprocess.run([sys.executable, "-c", WORKER], input=job, capture_output=True, text=True, env=env,
                          cwd=tempfile.gettempdir(), check=False)
    if done.returncode != 0:
        raise SystemExit(f"the benchmark worker failed ({source}):\n{done.stderr}")
    return json.loads(done.stdout)


def best_of(runs: list[list[list[dict]]]) -> list[list[dict]]:
    """Per (design, configuration): the smallest median time over the runs (the eta of every run is the same)."""
    return [[min((run[i][k] for run in runs), key=lambda cell: cell["time"]) for k in range(len(runs[0][i]))]
            for i in range(len(runs[0]))]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed analyses per design and configuration")
    parser.add_argument("--previous", default=PREVIOUS, help="git revision of the previous implementation")
    parser.add_argument("--random", type=int, default=20, help="number of seeded random general designs")
    parser.add_argument("--check", action="store_true", help="two designs, one repeat, both implementations")
    args = parser.parse_args()
    from orthorobots import PRESETS
    from orthorobots.analysis.pipeline import DEFAULT_RESOLUTION

    designs = {name: d.as_dict() for name, d in PRESETS.items()}
    designs.update(random_designs(args.random))
    if args.check:
        designs = dict(list(designs.items())[:1] + list(designs.items())[-1:])
    repeat = 1 if args.check else args.repeat
    res = DEFAULT_RESOLUTION
    base = {"method": "global", "backend": "closed-form", "resolution": res}
    compiled = {**base, "engine": "numba"}
    configs = [
        ("global, closed-form", compiled),
        ("numpy engine", {**base, "engine": "numpy"}),
        ("global, pinocchio", {**compiled, "backend": "pinocchio"}),
        ("paper, closed-form", {**compiled, "method": "paper"}),
        (f"global, closed-form, 4x finer ({4 * res})", {**compiled, "resolution": 4 * res}),
    ]
    if args.check:
        configs = configs[:3]
    names, values = list(designs), list(designs.values())
    with tempfile.TemporaryDirectory() as tmp:
        old_source = previous_tree(args.previous, Path(tmp))
        new_runs, old_runs = [], []
        for _ in range(1 if args.check else 2):
            new_runs.append(run_worker(ROOT, values, [c for _, c in configs], repeat))
            if old_source is not None:
                old_runs.append(run_worker(old_source, values, [base], repeat))
    new = best_of(new_runs)
    old = best_of(old_runs) if old_runs else None

    header = ["design"]
    if old is not None:
        header += [f"previous ({args.previous})", "this", "speed-up", "eta previous", "eta this"]
    else:
        header += ["this", "eta this"]
    header += [name for name, _ in configs[1:]]
    print(f"| {' | '.join(header)} |")
    print("|---|" + "---|" * (len(header) - 1))
    totals = {"old": [], "new": [], "other": [[] for _ in configs[1:]]}
    for i, name in enumerate(names):
        t = new[i][0]["time"]
        cells = [name]
        if old is not None:
            t_old = old[i][0]["time"]
            totals["old"].append(t_old)
            cells += [f"{t_old * 1e3:.1f} ms", f"{t * 1e3:.1f} ms", f"{t_old / t:.2f}x", f"{old[i][0]['eta']:.4f}",
                      f"{new[i][0]['eta']:.4f}"]
        else:
            cells += [f"{t * 1e3:.1f} ms", f"{new[i][0]['eta']:.4f}"]
        totals["new"].append(t)
        for k, cell in enumerate(new[i][1:]):
            totals["other"][k].append(cell["time"])
            cells.append(f"{cell['time'] * 1e3:.1f} ms ({cell['time'] / t:.2f}x)")
        print(f"| {' | '.join(cells)} |")
    groups = [("mean, presets", [i for i, n in enumerate(names) if n in PRESETS]),
              ("mean, random", [i for i, n in enumerate(names) if n not in PRESETS]),
              ("mean, all", list(range(len(names))))]
    for label, idx in groups:
        if not idx:
            continue
        t = statistics.fmean(totals["new"][i] for i in idx)
        cells = [label]
        if old is not None:
            t_old = statistics.fmean(totals["old"][i] for i in idx)
            cells += [f"{t_old * 1e3:.1f} ms", f"{t * 1e3:.1f} ms", f"{t_old / t:.2f}x", "", ""]
        else:
            cells += [f"{t * 1e3:.1f} ms", ""]
        for times in totals["other"]:
            mean = statistics.fmean(times[i] for i in idx)
            cells.append(f"{mean * 1e3:.1f} ms ({mean / t:.2f}x)")
        print(f"| {' | '.join(cells)} |")
    slowest = max((totals["new"][i], names[i]) for i in groups[0][1]) if groups[0][1] else None
    if slowest:
        print(f"\nslowest preset: {slowest[1]} {slowest[0] * 1e3:.1f} ms; load average {os.getloadavg()[0]:.2f}")
    if old is not None:
        worst = max(abs(old[i][0]["eta"] - new[i][0]["eta"]) for i in range(len(names)))
        print(f"largest |eta this - eta previous|: {worst:.2e}")


if __name__ == "__main__":
    main()
