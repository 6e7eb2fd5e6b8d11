"""Benchmark: the fixed cost of the command line (start-up and imports) beside the analysis it runs.

Measured in one run, each a fresh process, median of ``--repeat`` rounds (the commands take turns within a round, so
that a change of load on the machine touches them all alike):

(a) ``python -c pass`` (the baseline every figure is divided by), (b) ``python -c "import numpy"``,
(c) ``python -c "import orthorobots.analysis"``, (d) ``orthorobots --help``, (e) ``orthorobots analyze ... --backend
closed-form --resolution 16``, (f) the same with the default backend, and, in a fresh process each, the time of that
analysis itself (``analyze()`` of the same design with the same options as the command): its first call, which
includes the imports the numerics do when they first run (scipy.optimize, scipy.ndimage; Pinocchio and yourdfpy for
the default backend), and the median of three more calls (the computing alone).

The fixed cost of a command is its wall time minus the in-process time of its analysis, with either of those two
times: minus the first call, it is start-up and module-level imports only (what the layout of the imports decides);
minus the later calls, it is everything that is not computing (also the imports the numerics do on their first run).

Usage::

    python scripts/bench_startup.py [--repeat 7]
    python scripts/bench_startup.py --check     # one round, asserts only that every command succeeds (CI)
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys
import time
from pathlib import Path

DESIGN = ["--r2", "1", "--d4", "1.5"]
RESOLUTION = 16

#: Run in a fresh process: the first call to analyze() and the median of three more, as JSON on stdout.
_IN_PROCESS = """
import json, statistics, sys, time
from orthorobots import Design
from orthorobots.analysis import AnalysisOptions, analyze
from orthorobots.__main__ import _options_from, build_parser

backend, argv = sys.argv[1], sys.argv[2:]
options = AnalysisOptions(resolution={resolution}, both_postures=True, **({{"backend": backend}} if backend else {{}}))
if _options_from(build_parser().parse_args(argv), both_postures=True) != options:  # the command's own options
    raise SystemExit(f"the options differ from those of orthorobots {{' '.join(argv)}}")
design = Design(r2=1.0, d4=1.5)
start = time.perf_counter()
eta = analyze(design, options=options).eta
first = time.perf_counter() - start
later = []
for _ in range(3):
    start = time.perf_counter()
    analyze(design, options=options)
    later.append(time.perf_counter() - start)
print(json.dumps({{"first": first, "later": statistics.median(later), "eta": eta}}))
"""


def cli() -> list[str]:
    """The ``orthorobots`` console script beside this interpreter, else ``python -m orthorobots``."""
    script = Path(sys.executable).with_name("orthorobots")
    return [str(script)] if script.exists() else [sys.executable, "-m", "orthorobots"]


def commands() -> dict[str, list[str]]:
    py, orthorobots = sys.executable, cli()
    analyze = [*orthorobots, "analyze", *DESIGN, "--resolution", str(RESOLUTION)]
    return {
        "python -c pass": [py, "-c", "pass"],
        "python -c 'import numpy'": [py, "-c", "import numpy"],
        "python -c 'import orthorobots.analysis'": [py, "-c", "import orthorobots.analysis"],
        "orthorobots --help": [*orthorobots, "--help"],
        "orthorobots analyze, closed-form": [*analyze, "--backend", "closed-form"],
        "orthorobots analyze, default backend": analyze,
    }


def run(argv: list[str]) -> tuple[float, str]:
    """Wall time of one run of ``argv`` and its standard output; a failure ends the benchmark with its output."""
    start = time.perf_counter()
    result = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - start
    if result.returncode != 0 or "Traceback" in result.stderr:
        raise SystemExit(f"failed (exit {result.returncode}): {' '.join(argv)}\n{result.stdout}{result.stderr}")
    return wall, result.stdout


def in_process(backend: str | None) -> dict:
    """The first and later in-process times of the analysis of the ``analyze`` command (fresh process)."""
    argv = ["analyze", *DESIGN, "--resolution", str(RESOLUTION)] + (["--backend", backend] if backend else [])
    code = _IN_PROCESS.format(resolution=RESOLUTION)
    _, out = run([sys.executable, "-c", code, backend or "", *argv])
    return json.loads(out)


def bytecode() -> str:
    """Whether the runs found orthorobots' modules compiled (``__pycache__``) or compiled them each time."""
    import importlib.util

    import orthorobots

    cached = Path(importlib.util.cache_from_source(orthorobots.__file__)).exists()
    if cached:
        return "cached (.pyc)"
    why = " (PYTHONDONTWRITEBYTECODE is set)" if sys.flags.dont_write_bytecode else ""
    return f"not cached: each run compiles it{why}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=7, help="rounds (default 7); the median is reported")
    parser.add_argument("--check", action="store_true", help="one round; asserts only that the commands succeed")
    args = parser.parse_args()
    repeat = 1 if args.check else max(args.repeat, 1)
    cmds = commands()
    backends = {"closed-form": "closed-form", "default": None}
    if not args.check:  # a discarded round: files in the page cache, as for a user's second run
        for argv in cmds.values():
            run(argv)
    walls = {name: [] for name in cmds}
    inside = {name: [] for name in backends}
    outputs = {}
    for _ in range(repeat):
        for name, argv in cmds.items():
            wall, outputs[name] = run(argv)
            walls[name].append(wall)
        for name, backend in backends.items():
            inside[name].append(in_process(backend))
    for name in ("orthorobots analyze, closed-form", "orthorobots analyze, default backend"):
        assert "eta" in outputs[name], (name, outputs[name])
    assert "analyze" in outputs["orthorobots --help"], outputs["orthorobots --help"]

    wall = {name: statistics.median(times) for name, times in walls.items()}
    first = {name: statistics.median(r["first"] for r in runs) for name, runs in inside.items()}
    later = {name: statistics.median(r["later"] for r in runs) for name, runs in inside.items()}
    base = wall["python -c pass"]
    print(f"Median of {repeat} round(s), {Path(sys.executable)}; ratios against `python -c pass`; "
          f"orthorobots' bytecode {bytecode()}.\n")
    print("| measurement | time | x baseline |")
    print("|---|---|---|")
    for name, t in wall.items():
        print(f"| `{name}` (wall) | {t * 1e3:.0f} ms | {t / base:.1f}x |")
    for name in backends:
        print(f"| analysis in-process, {name}: first call | {first[name] * 1e3:.0f} ms | {first[name] / base:.1f}x |")
        print(f"| analysis in-process, {name}: later calls | {later[name] * 1e3:.0f} ms | {later[name] / base:.1f}x |")
    print("\n| fixed cost of `orthorobots analyze` | closed-form | default backend |")
    print("|---|---|---|")
    rows = (("wall - first call (start-up and module-level imports)", first),
            ("wall - later calls (all that is not computing)", later))
    for label, analysis in rows:
        cf = wall["orthorobots analyze, closed-form"] - analysis["closed-form"]
        default = wall["orthorobots analyze, default backend"] - analysis["default"]
        print(f"| {label} | {cf * 1e3:.0f} ms | {default * 1e3:.0f} ms |")


if __name__ == "__main__":
    main()
