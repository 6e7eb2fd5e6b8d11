"""Benchmark: time per design of the analysis, this implementation's engines beside previous ones, in one run.

The designs are the six presets and 20 seeded random general designs (every length non-zero), analysed with the
global method and the closed-form backend (``analyze(design, backend="closed-form")``, the default backend of a DH
design; the Pinocchio backend is the ``global, pinocchio`` column).  Each measurement runs in a fresh Python process
with one BLAS thread (one core):

- ``baseline`` (the first ``--previous``, default :data:`PREVIOUS`) and any further ``--previous``: ``git archive`` of
  that revision unpacked into a temporary folder, its default engine; a revision that has engines is also timed
  with its numba engine (the column ``REV, numba``: the compiled path before and after, side by side);
- ``default, in a loop``: this working tree as a user's script runs it, ``analyze(design)`` with no option and no
  engine named (the default backend and engine): one loop over the designs, ``--repeat`` + 1 times, in a fresh
  process.  ``"auto"`` starts with numpy and switches to the compiled kernels
  once it has loaded them in the background (:mod:`orthorobots.engine`); each design's figure is the median of its
  analyses in the loop, and the ``whole loop`` row is the loop's total time over its number of analyses (the numpy
  analyses before the switch and the load included);
- ``numpy engine`` and ``numba engine`` of this working tree (``engine.use``), and the other configurations (the
  Pinocchio backend, the paper's method, a 4x finer grid) with the numba engine.

The processes run one after the other twice, alternating, and every figure is the best of the two, so that a load
change during the run does not favour one side.  Every time is printed with its ratio to the baseline measured in
the same run (``baseline time / time``: how many times faster).

Usage::

    python scripts/bench_analysis.py [--repeat 5] [--previous REV ...] [--random 20] [--cpu]
    python scripts/bench_analysis.py --check     # two designs, one repeat (CI: the script and every side still run)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

from _previous import previous_tree  # scripts/_previous.py (this script's folder is on sys.path)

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
clock = getattr(time, job["clock"])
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
                start = clock()
                eta = analyze(design, **options).eta
                times.append(clock() - start)
        row.append({"time": statistics.median(times), "eta": eta})
    out.append(row)
print(json.dumps({"rows": out, "engines": engine is not None}))
"""

#: Run in a fresh process of this tree: the designs analysed in a loop with the default engine, as a user's script.
LOOP = r"""
import json, statistics, sys, time
from orthorobots import Design, engine
from orthorobots.analysis.pipeline import analyze
job = json.load(sys.stdin)
clock = getattr(time, job["clock"])
if job["load_after"] is not None:
    engine.LOAD_AFTER = job["load_after"]
designs = [Design(**d) for d in job["designs"]]
times = [[] for _ in designs]
compiled = 0
begin = clock()
for _ in range(job["repeat"] + 1):
    for i, design in enumerate(designs):
        compiled += engine.loaded()  # the engine of this analysis is decided when it starts
        start = clock()
        analyze(design, **job["options"])
        times[i].append(clock() - start)
total = clock() - begin
print(json.dumps({"time": [statistics.median(t) for t in times], "total": total, "count": sum(map(len, times)),
                  "compiled": compiled, "loaded": engine.wait()}))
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


def run_python(code: str, source: Path, job: dict):
    """Run ``code`` in a fresh process that imports orthorobots from ``source`` (one BLAS thread, the default
    engine: ``ORTHOROBOTS_ENGINE`` unset), ``job`` on its standard input; its JSON output."""
    env = {k: v for k, v in os.environ.items() if k != "ORTHOROBOTS_ENGINE"}
    env.update(PYTHONPATH=str(source), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", code], input=json.dumps(job), capture_output=True, text=True,
                          env=env, cwd=tempfile.gettempdir(), check=False)
    if done.returncode != 0:
        raise SystemExit(f"the benchmark worker failed ({source}):\n{done.stderr}")
    return json.loads(done.stdout)


def best_of(runs: list[dict]) -> list[list[dict]]:
    """Per (design, configuration): the smallest median time over the runs (the eta of every run is the same)."""
    runs = [run["rows"] for run in runs]
    return [[min((run[i][k] for run in runs), key=lambda cell: cell["time"]) for k in range(len(runs[0][i]))]
            for i in range(len(runs[0]))]


def cell(t: float, base: float | None) -> str:
    """A time in ms and its ratio to the baseline (``baseline / t``)."""
    return f"{t * 1e3:.1f} ms" + (f" ({base / t:.1f}x)" if base else "")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5, help="timed analyses per design and configuration")
    parser.add_argument("--previous", action="append", help=f"git revision of a previous implementation (repeat "
                        f"for several; the first is the baseline of the ratios; default {PREVIOUS})")
    parser.add_argument("--random", type=int, default=20, help="number of seeded random general designs")
    parser.add_argument("--cpu", action="store_true", help="CPU time of the process (time.process_time) instead of "
                        "wall time: steadier on a shared machine")
    parser.add_argument("--check", action="store_true", help="two designs, one repeat, every side")
    args = parser.parse_args()
    from orthorobots import PRESETS
    from orthorobots.analysis.pipeline import DEFAULT_RESOLUTION

    previous = args.previous or [PREVIOUS]
    designs = {name: d.as_dict() for name, d in PRESETS.items()}
    designs.update(random_designs(args.random))
    if args.check:
        designs = dict(list(designs.items())[:1] + list(designs.items())[-1:])
    repeat = 1 if args.check else args.repeat
    res = DEFAULT_RESOLUTION
    base = {"method": "global", "backend": "closed-form", "resolution": res}
    compiled = {**base, "engine": "numba"}
    configs = [
        ("numba engine", compiled),
        ("numpy engine", {**base, "engine": "numpy"}),
        ("global, pinocchio (numba)", {**compiled, "backend": "pinocchio"}),
        ("paper, closed-form (numba)", {**compiled, "method": "paper"}),
        (f"4x finer ({4 * res}, numba)", {**compiled, "resolution": 4 * res}),
    ]
    if args.check:
        configs = configs[:3]
    names, values = list(designs), list(designs.values())
    # In --check the loop switches as soon as it can, so that the switch itself runs.
    clock = "process_time" if args.cpu else "perf_counter"
    loop_job = {"designs": values, "options": {}, "repeat": repeat, "load_after": 0.0 if args.check else None,
                "clock": clock}
    # A previous revision with engines is also timed with its compiled engine (its column "REV, numba").
    old_configs = [base, compiled]
    with tempfile.TemporaryDirectory() as tmp:
        trees = {rev: previous_tree(rev, Path(tmp) / f"tree-{k}") for k, rev in enumerate(previous)}
        trees = {rev: path for rev, path in trees.items() if path is not None}
        new_runs, loops, old_runs = [], [], {rev: [] for rev in trees}
        for _ in range(1 if args.check else 2):
            for rev, path in trees.items():
                old_runs[rev].append(run_python(WORKER, path, {"designs": values, "configs": old_configs,
                                                               "repeat": repeat, "clock": clock}))
            loops.append(run_python(LOOP, ROOT, loop_job))
            new_runs.append(run_python(WORKER, ROOT, {"designs": values, "configs": [c for _, c in configs],
                                                      "repeat": repeat, "clock": clock}))
    new = best_of(new_runs)
    old = {rev: best_of(runs) for rev, runs in old_runs.items()}
    old_compiled = [rev for rev, runs in old_runs.items() if runs[0]["engines"]]
    loop = [min(run["time"][i] for run in loops) for i in range(len(names))]
    whole = min(loops, key=lambda run: run["total"])

    header = ["design", *(f"{'baseline' if k == 0 else 'previous'} ({rev})" for k, rev in enumerate(old)),
              *(f"{rev}, numba" for rev in old_compiled), "default, in a loop", *(name for name, _ in configs), "eta"]
    print(f"Ratios: the baseline's time / each time ({'the first previous revision' if old else 'no baseline'}); "
          f"global method, closed-form backend unless named; one core; "
          f"{'CPU' if args.cpu else 'wall'} time.\n")
    print(f"| {' | '.join(header)} |")
    print("|---|" + "---|" * (len(header) - 1))
    columns = [[old[rev][i][0]["time"] for i in range(len(names))] for rev in old]
    columns += [[old[rev][i][1]["time"] for i in range(len(names))] for rev in old_compiled]
    columns += [loop] + [[new[i][k]["time"] for i in range(len(names))] for k in range(len(configs))]
    ref = columns[0] if old else None
    for i, name in enumerate(names):
        cells = [name] + [cell(col[i], ref[i] if ref else None) for col in columns]
        print(f"| {' | '.join(cells)} | {new[i][0]['eta']:.4f} |")
    groups = [("mean, presets", [i for i, n in enumerate(names) if n in PRESETS]),
              ("mean, random", [i for i, n in enumerate(names) if n not in PRESETS]),
              ("mean, all", list(range(len(names))))]
    for label, idx in groups:
        if not idx:
            continue
        means = [statistics.fmean(col[i] for i in idx) for col in columns]
        cells = [label] + [cell(m, means[0] if ref else None) for m in means]
        print(f"| {' | '.join(cells)} | |")
    per = whole["total"] / whole["count"]
    all_base = statistics.fmean(ref) if ref else None
    print(f"\ndefault engine, whole loop: {whole['count']} analyses in {whole['total']:.2f} s, {cell(per, all_base)} "
          f"per analysis; {whole['compiled']} ran the compiled kernels (loaded: {whole['loaded']})")
    compiled_sides = [(f"{rev}, numba", [old[rev][i][1]["time"] for i in range(len(names))]) for rev in old_compiled]
    for label, times in [*compiled_sides, ("numba engine", [new[i][0]["time"] for i in range(len(names))])]:
        worst = max(range(len(names)), key=times.__getitem__)
        print(f"{label}: mean {statistics.fmean(times) * 1e3:.1f} ms, slowest {names[worst]} "
              f"{times[worst] * 1e3:.1f} ms")
    print(f"load average {os.getloadavg()[0]:.2f}")
    for rev in old:
        diff = max(abs(old[rev][i][0]["eta"] - new[i][0]["eta"]) for i in range(len(names)))
        print(f"largest |eta this - eta {rev}|: {diff:.2e}")
    same = all(new[i][0]["eta"] == new[i][1]["eta"] for i in range(len(names)))
    print(f"numpy and numba engines: {'the same eta for every design' if same else 'ETA DIFFERS'}")
    if not same:
        raise SystemExit(1)


if __name__ == "__main__":
    main()
