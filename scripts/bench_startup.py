"""Benchmark: the fixed cost of the command line (start-up and imports) beside the analysis it runs.

Measured in one run, each a fresh process, median of ``--repeat`` rounds (the commands take turns within a round, so
that a change of load on the machine touches them all alike), wall time and CPU time (user + system, all threads:
OpenBLAS's threads make it exceed the wall time of an import of numpy):

(a) ``python -c pass`` (the baseline every wall time is divided by), (b) ``python -c "import numpy"``,
(c) ``python -c "import orthorobots.analysis.pipeline"``, (d) the imports the numerics do when they first run on a DH
design
(scipy.optimize and scipy.ndimage) and (e) those of the Pinocchio backend (pinocchio, yourdfpy), (f) ``orthorobots
--help``, (g) ``orthorobots analyze ... --resolution 16`` (the default backend, the closed form), (h) the same with
``--backend pinocchio``, and, in a fresh process each, the time of that analysis itself (``analyze()`` of the same
design with the same options as the command): its first call, which includes the imports of (d), and of (e) for the
Pinocchio backend, and the median of three more calls (the computing alone).

The fixed cost of a command is its wall time minus the in-process time of its analysis, with either of those two
times: minus the first call, it is start-up, module-level imports and exit (what the layout of the imports decides);
minus the later calls, it is everything that is not computing (also the imports the numerics do on their first run).

Usage::

    python scripts/bench_startup.py [--repeat 7]
    python scripts/bench_startup.py --check     # one round, asserts only that every command succeeds (CI)
"""

from __future__ import annotations

import argparse
import json
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

DESIGN = ["--r2", "1", "--d4", "1.5"]
RESOLUTION = 16

#: Run in a fresh process: wall and CPU time of the first call to analyze() and the medians of three more, as JSON.
_IN_PROCESS = """
import json, statistics, sys, time
from orthorobots import Design, engine
from orthorobots.analysis.pipeline import AnalysisOptions, analyze
from orthorobots.cli import build_parser
from orthorobots.cli._args import analysis_options

backend, argv = sys.argv[1], sys.argv[2:]
options = AnalysisOptions(resolution={resolution}, both_postures=True, **({{"backend": backend}} if backend else {{}}))
if analysis_options(build_parser().parse_args(argv), both_postures=True) != options:  # the command's own options
    raise SystemExit(f"the options differ from those of orthorobots {{' '.join(argv)}}")
design = Design(r2=1.0, d4=1.5)
times = []
for k in range(4):  # the command's one analysis runs numpy ("auto"); so do the later calls here (a longer loop would
    with engine.use("auto" if k == 0 else "numpy"):  # switch to the compiled kernels: orthorobots.engine)
        wall, cpu = time.perf_counter(), time.process_time()
        eta = analyze(design, options=options).eta
    times.append((time.perf_counter() - wall, time.process_time() - cpu))
print(json.dumps({{"first": times[0][0], "first_cpu": times[0][1], "eta": eta,
                  "later": statistics.median(t[0] for t in times[1:]),
                  "later_cpu": statistics.median(t[1] for t in times[1:])}}))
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
        "python -c 'import orthorobots.analysis.pipeline'": [py, "-c", "import orthorobots.analysis.pipeline"],
        "python -c 'import scipy.optimize, scipy.ndimage'": [py, "-c", "import scipy.optimize, scipy.ndimage"],
        "python -c 'import pinocchio, yourdfpy'": [py, "-c", "import pinocchio, yourdfpy"],
        "orthorobots --help": [*orthorobots, "--help"],
        "orthorobots analyze (default backend: closed-form)": analyze,
        "orthorobots analyze --backend pinocchio": [*analyze, "--backend", "pinocchio"],
    }


def run(argv: list[str]) -> tuple[float, float, str]:
    """Wall and CPU time (user + system) of one run of ``argv`` and its standard output; a failure ends the
    benchmark with its output."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    start = time.perf_counter()
    result = subprocess.run(argv, capture_output=True, text=True, timeout=600)
    wall = time.perf_counter() - start
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if result.returncode != 0 or "Traceback" in result.stderr:
        raise SystemExit(f"failed (exit {result.returncode}): {' '.join(argv)}\n{result.stdout}{result.stderr}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, result.stdout


def in_process(backend: str | None) -> dict:
    """The first and later in-process times of the analysis of the ``analyze`` command (fresh process)."""
    argv = ["analyze", *DESIGN, "--resolution", str(RESOLUTION)] + (["--backend", backend] if backend else [])
    code = _IN_PROCESS.format(resolution=RESOLUTION)
    _, _, out = run([sys.executable, "-c", code, backend or "", *argv])
    return json.loads(out)


def interpreter() -> str:
    """The interpreter that ran, as the docs may quote it: its Python version and its path relative to the
    repository (a virtual environment in the clone), never a machine's absolute path."""
    import platform

    path = Path(sys.executable).absolute()
    root = Path(__file__).resolve().parent.parent
    where = f" ({path.relative_to(root)})" if path.is_relative_to(root) else ""
    return f"Python {platform.python_version()}{where}"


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
    backends = {"default": None, "pinocchio": "pinocchio"}
    if not args.check:  # a discarded round: files in the page cache, as for a user's second run
        for argv in cmds.values():
            run(argv)
    walls = {name: [] for name in cmds}
    cpus = {name: [] for name in cmds}
    inside = {name: [] for name in backends}
    outputs = {}
    for _ in range(repeat):
        for name, argv in cmds.items():
            wall, cpu, outputs[name] = run(argv)
            walls[name].append(wall)
            cpus[name].append(cpu)
        for name, backend in backends.items():
            inside[name].append(in_process(backend))
    commands_of = {"default": "orthorobots analyze (default backend: closed-form)",
                   "pinocchio": "orthorobots analyze --backend pinocchio"}
    for name in commands_of.values():
        assert "eta" in outputs[name], (name, outputs[name])
    assert "analyze" in outputs["orthorobots --help"], outputs["orthorobots --help"]

    wall = {name: statistics.median(times) for name, times in walls.items()}
    cpu = {name: statistics.median(times) for name, times in cpus.items()}
    keys = ("first", "first_cpu", "later", "later_cpu")
    inner = {name: {key: statistics.median(r[key] for r in runs) for key in keys} for name, runs in inside.items()}
    base = wall["python -c pass"]
    print(f"Median of {repeat} round(s), {interpreter()}; ratios against the wall time of `python -c pass`; "
          f"orthorobots' bytecode {bytecode()}.\n")
    print("| measurement | wall | x baseline | CPU (user + system) |")
    print("|---|---|---|---|")
    for name, t in wall.items():
        print(f"| `{name}` | {t * 1e3:.0f} ms | {t / base:.1f}x | {cpu[name] * 1e3:.0f} ms |")
    for name in backends:
        for key, label in (("first", "first call"), ("later", "later calls")):
            t, c = inner[name][key], inner[name][f"{key}_cpu"]
            print(f"| analysis in-process, {name}: {label} | {t * 1e3:.0f} ms | {t / base:.1f}x | {c * 1e3:.0f} ms |")
    print("\n| fixed cost of `orthorobots analyze` | default backend (closed-form) | `--backend pinocchio` |")
    print("|---|---|---|")
    rows = (("wall - first call (start-up, module-level imports, exit)", "first"),
            ("wall - later calls (all that is not computing)", "later"))
    for label, key in rows:
        cells = [f"{(wall[commands_of[name]] - inner[name][key]) * 1e3:.0f} ms" for name in backends]
        print(f"| {label} | {' | '.join(cells)} |")

if __name__ == "__main__":
    main()
