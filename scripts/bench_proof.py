"""Benchmark: interval-arithmetic proofs of the analysis's squares, this prover beside a previous one, in one run.

For every preset, the analysis (closed-form backend, kmin 0.25) gives a regular square and an RDW square, computed
once here and handed to both provers: ``prove_regular`` and ``prove_rdw`` (posture "any") of
:mod:`orthorobots.proof.prove`. Each prover runs in its own fresh Python process with one BLAS thread (one core):
the previous one from ``git archive`` of ``--previous`` (default: the commit before the speed work of issue 19)
unpacked into a temporary folder, this one from the working tree. Each process first proves a small square (the
imports and, for this prover, loading the compiled kernels: reported as "start-up", not counted), then every square
in turn. The two processes run one after the other ``--runs`` times, alternating, and every time is the best of the
runs, so that a load change during the run does not favour one side. The table gives per square the status, the
boxes evaluated and the seconds of each prover (CPU seconds of its process, which the load of a shared machine changes
less than wall seconds; the wall seconds are summed below) and the ratio previous / this. The exit code is 1 when a
status differs (or, without a previous prover, when a square is not proved).

Usage::

    python scripts/bench_proof.py [--runs 2] [--max-boxes N] [--kmin 0.25] [--previous REV] [--presets fig4-C,fig12-E]
    python scripts/bench_proof.py --check      # fig12-B1 and a square refuted by both, one run; exit 1 if a status
                                               # differs
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

from _previous import previous_tree  # scripts/_previous.py (this script's folder is on sys.path)

ROOT = Path(__file__).resolve().parent.parent
#: The last commit before issue 19's speed work on the proofs.
PREVIOUS = "124ea13"
#: The default box budget of both provers (``orthorobots.proof.prove.DEFAULT_MAX_BOXES`` at both commits).
MAX_BOXES = 400_000

#: Run inside each prover's process: proves every square of the job and prints JSON.
WORKER = r"""
import json, sys, time
from orthorobots.proof.prove import prove_rdw, prove_regular
from orthorobots.robot.chain_geometry import geometry_from_design
from orthorobots.robot.design import Design
job = json.load(sys.stdin)
start = time.process_time()
warm = geometry_from_design(Design(r2=1.0, d4=1.5))
prove_rdw(warm, ((1.0, 1.2), (-0.1, 0.1)), 0.25, max_boxes=20_000)
out = {"startup": time.process_time() - start, "rows": []}
for row in job["squares"]:
    geometry = geometry_from_design(Design(**row["design"]))
    cpu, wall = time.process_time(), time.perf_counter()
    if row["kind"] == "regular":
        proof = prove_regular(geometry, row["square"], max_boxes=job["max_boxes"])
    else:
        proof = prove_rdw(geometry, row["square"], job["kmin"], posture="any", max_boxes=job["max_boxes"])
    out["rows"].append({"status": proof.status, "boxes": int(proof.boxes), "cpu": time.process_time() - cpu,
                        "wall": time.perf_counter() - wall})
print(json.dumps(out))
"""


def squares(names: list[str], kmin: float, check: bool) -> list[dict]:
    """The regular and RDW squares of each preset (and, for ``check``, one RDW square enlarged by 1 %)."""
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.robot.design import PRESETS

    out = []
    for name in names:
        design = PRESETS[name]
        result = analyze(design, kmin=kmin, backend="closed-form")
        for kind, square, factor in (("regular", result.regular, 1.0), ("rdw", result.rdw, 1.0)) + \
                ((("rdw", result.rdw, 1.01),) if check else ()):
            (cr, cz), half = square.center, square.edge * factor / 2
            label = f"{'regular' if kind == 'regular' else 'RDW'}, edge {square.edge * factor:.4f}"
            out.append({"preset": name, "label": label, "kind": kind, "design": design.as_dict(),
                        "square": [[cr - half, cr + half], [cz - half, cz + half]]})
    return out


def run_worker(source: Path, job: dict) -> dict:
    """Prove the squares of ``job`` in a fresh process that imports orthorobots from ``source``."""
    env = dict(os.environ, PYTHONPATH=str(source), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1",
               MKL_NUM_THREADS="1")
    done = subprocess.run([sys.executable, "-c", WORKER], input=json.dumps(job), capture_output=True, text=True,
                          env=env, cwd=tempfile.gettempdir(), check=False)
    if done.returncode != 0:
        raise SystemExit(f"the benchmark worker failed ({source}):\n{done.stderr}")
    return json.loads(done.stdout)


def best_of(runs: list[dict]) -> dict:
    """Per square: the fastest run (the statuses and boxes of every run are the same); the smallest start-up."""
    rows = [min((run["rows"][k] for run in runs), key=lambda row: row["cpu"]) for k in range(len(runs[0]["rows"]))]
    for k, row in enumerate(rows):
        if any((run["rows"][k]["status"], run["rows"][k]["boxes"]) != (row["status"], row["boxes"]) for run in runs):
            raise SystemExit(f"square {k}: the runs of one prover disagree")
    return {"startup": min(run["startup"] for run in runs), "rows": rows}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="fig12-B1 and one refuted square; exit 1 on a difference")
    parser.add_argument("--kmin", type=float, default=0.25)
    parser.add_argument("--max-boxes", type=int, default=MAX_BOXES)
    parser.add_argument("--previous", default=PREVIOUS, help="git revision of the previous prover")
    parser.add_argument("--runs", type=int, default=2, help="alternating runs of each prover; the best counts")
    parser.add_argument("--presets", default=None, help="comma-separated presets (default all; --check: fig12-B1)")
    args = parser.parse_args(argv)
    from orthorobots.robot.design import PRESETS

    names = args.presets.split(",") if args.presets else (["fig12-B1"] if args.check else list(PRESETS))
    rows = squares(names, args.kmin, args.check)
    job = {"squares": rows, "kmin": args.kmin, "max_boxes": args.max_boxes}
    runs = 1 if args.check else args.runs
    with tempfile.TemporaryDirectory() as tmp:
        old_source = previous_tree(args.previous, Path(tmp), "prover")
        old_runs, new_runs = [], []
        for _ in range(runs):
            if old_source is not None:
                old_runs.append(run_worker(old_source, job))
            new_runs.append(run_worker(ROOT, job))
    old, new = (best_of(result) if result else None for result in (old_runs, new_runs))
    print("| preset | square | status previous | status this | boxes previous | boxes this | s previous | s this "
          "| ratio |")
    print("| --- | --- | --- | --- | ---: | ---: | ---: | ---: | ---: |")
    differ = []
    for k, row in enumerate(rows):
        b = new["rows"][k]
        a = old["rows"][k] if old else {"status": "-", "boxes": 0, "cpu": float("nan"), "wall": float("nan")}
        if old and a["status"] != b["status"]:
            differ.append(f"{row['preset']} {row['label']}")
        print(f"| {row['preset']} | {row['label']} | {a['status']} | {b['status']} | {a['boxes']} | {b['boxes']} | "
              f"{a['cpu']:.2f} | {b['cpu']:.2f} | {a['cpu'] / b['cpu']:.1f}x |")
    sums = [{key: sum(r[key] for r in result["rows"]) for key in ("cpu", "wall", "boxes")} if result else
            {"cpu": float("nan"), "wall": float("nan"), "boxes": 0} for result in (old, new)]
    print(f"\ntotal proof time, CPU: previous {sums[0]['cpu']:.2f} s, this {sums[1]['cpu']:.2f} s, ratio "
          f"{sums[0]['cpu'] / sums[1]['cpu']:.1f}x; wall: previous {sums[0]['wall']:.2f} s, this "
          f"{sums[1]['wall']:.2f} s, ratio {sums[0]['wall'] / sums[1]['wall']:.1f}x; boxes: previous "
          f"{sums[0]['boxes']}, this {sums[1]['boxes']}")
    print(f"start-up (imports, compiled kernels; not counted): previous {old['startup'] if old else float('nan'):.2f} "
          f"s, this {new['startup']:.2f} s; load average {os.getloadavg()[0]:.2f}")
    if old:
        print(f"statuses equal: {'no' if differ else 'yes'}")
        if differ:
            print("statuses differ: " + "; ".join(differ), file=sys.stderr)
            return 1
        return 0
    unproved = [f"{row['preset']} {row['label']}" for row, b in zip(rows, new["rows"], strict=True)
                if b["status"] != "proved"]
    if unproved and not args.check:
        print("not proved: " + "; ".join(unproved), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
