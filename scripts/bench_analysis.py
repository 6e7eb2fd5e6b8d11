"""Benchmark: median time per design of the global and paper methods on the six presets.

Every figure is also printed as a ratio against the baseline measured in this same run (global method, closed-form
backend, default resolution), so that results from different machines compare.

Usage::

    python scripts/bench_analysis.py [--repeat 5]
    python scripts/bench_analysis.py --check     # one preset, one repeat (CI: the script still runs)
"""

from __future__ import annotations

import argparse
import statistics
import time

from orthorobots import PRESETS
from orthorobots.analysis import DEFAULT_RESOLUTION, analyze


def median_time(design, repeat: int, **options) -> tuple[float, float]:
    analyze(design, **options)  # warm-up
    times, eta = [], 0.0
    for _ in range(repeat):
        start = time.perf_counter()
        eta = analyze(design, **options).eta
        times.append(time.perf_counter() - start)
    return statistics.median(times), eta


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--check", action="store_true", help="one preset, one repeat, two configurations")
    args = parser.parse_args()
    presets = dict(list(PRESETS.items())[:1]) if args.check else PRESETS
    repeat = 1 if args.check else args.repeat
    res = DEFAULT_RESOLUTION
    configs = [
        ("global, closed-form", {"method": "global", "backend": "closed-form", "resolution": res}),
        ("global, pinocchio", {"method": "global", "backend": "pinocchio", "resolution": res}),
        ("paper, closed-form", {"method": "paper", "backend": "closed-form", "resolution": res}),
        (f"global, closed-form, 4x finer ({4 * res})", {"method": "global", "backend": "closed-form",
                                                        "resolution": 4 * res}),
    ]
    if args.check:
        configs = configs[:2]
    print(f"| design | {' | '.join(name for name, _ in configs)} | eta default | eta 4x finer |")
    print("|---|" + "---|" * (len(configs) + 2))
    totals = [0.0] * len(configs)
    for name, design in presets.items():
        cells, etas = [], []
        base = None
        for k, (_, options) in enumerate(configs):
            t, eta = median_time(design, repeat, **options)
            totals[k] += t
            base = t if base is None else base
            etas.append(eta)
            cells.append(f"{t * 1e3:.0f} ms" + ("" if k == 0 else f" ({t / base:.2f}x)"))
        print(f"| {name} | {' | '.join(cells)} | {etas[0]:.4f} | {etas[-1]:.4f} |")
    mean = [t / len(presets) for t in totals]
    print(f"| mean | {' | '.join(f'{t * 1e3:.0f} ms ({t / mean[0]:.2f}x)' for t in mean)} | | |")


if __name__ == "__main__":
    main()
