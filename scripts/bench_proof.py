"""Benchmark: interval-arithmetic proofs of the analysis's squares on the presets.

For every preset, the analysis (closed-form backend, kmin 0.25) gives a regular square and an RDW square; each is
handed to :mod:`orthorobots.proof.prove` (``prove_regular`` and ``prove_rdw`` with posture "any"). The table gives the
status, the number of joint-space boxes evaluated, the smallest box (radians) and the seconds of the proof alone.

Usage::

    python scripts/bench_proof.py [--max-boxes N] [--kmin 0.25]
    python scripts/bench_proof.py --check      # fig4-C only; exit code 1 unless both squares are proved
"""

from __future__ import annotations

import argparse
import sys

from orthorobots.analysis.pipeline import analyze
from orthorobots.proof.prove import prove_rdw, prove_regular
from orthorobots.robot.chain_geometry import geometry_from_design
from orthorobots.robot.design import PRESETS


def rows(names: list[str], kmin: float, max_boxes: int) -> list[tuple[str, str, object]]:
    """``(preset, square name, SquareProof)`` for the regular and RDW squares of each preset."""
    out = []
    for name in names:
        design = PRESETS[name]
        result = analyze(design, kmin=kmin, backend="closed-form")
        geometry = geometry_from_design(design)
        out.append((name, f"regular, edge {result.regular.edge:.4f}",
                    prove_regular(geometry, result.regular, max_boxes=max_boxes)))
        out.append((name, f"RDW, edge {result.rdw.edge:.4f}",
                    prove_rdw(geometry, result.rdw, kmin, posture="any", max_boxes=max_boxes)))
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="prove fig4-C only; exit 1 if a proof fails")
    parser.add_argument("--kmin", type=float, default=0.25)
    parser.add_argument("--max-boxes", type=int, default=400_000)
    args = parser.parse_args(argv)
    names = ["fig4-C"] if args.check else list(PRESETS)
    table = rows(names, args.kmin, args.max_boxes)
    print("| preset | square | status | boxes | smallest box (rad) | seconds |")
    print("| --- | --- | --- | ---: | ---: | ---: |")
    for name, square, proof in table:
        print(f"| {name} | {square} | {proof.status} | {proof.boxes} | {proof.smallest_box:.2g} | "
              f"{proof.seconds:.2f} |")
    total = sum(proof.seconds for _, _, proof in table)
    print(f"\ntotal proof time: {total:.1f} s")
    failed = [f"{name} {square}" for name, square, proof in table if not proof.proved]
    if failed:
        print("not proved: " + "; ".join(failed), file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
