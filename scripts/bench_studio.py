"""Latency of the design studio, measured in headless Chromium with the page's performance marks.

From a slider's ``input`` event to the repainted section and readout ("section"), and to the redrawn 3D view
("3D"), over sequential moves of one length at the default resolution, after a warm-up; then a continuous drag
(a move every 16 ms, not waiting) shows that requests coalesce (the latest wins: no queue builds up).  Prints
p50/p95/max and the goals (section <= 150 ms, 3D <= 300 ms at p95).

    python scripts/bench_studio.py                # 100 moves of fig12-C's r2
    python scripts/bench_studio.py --preset fig12-G --length d3
    python scripts/bench_studio.py --check        # a few moves: the machinery works (CI)
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import time

import numpy as np

GOALS = {"section": 150.0, "scene": 300.0}


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"n": len(v), "p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def _baseline(design, runs: int = 15) -> float:
    """Median milliseconds of the server's own work for one design (analysis and geometry) in this process, now: a
    yardstick of how busy the machine is (about 45 ms for fig12-C on this machine when idle)."""
    from orthorobots import engine
    from orthorobots.analysis.geometry import section_geometry
    from orthorobots.analysis.pipeline import analyze

    times = []
    with engine.batch():
        for k in range(runs + 2):
            start = time.perf_counter()
            section_geometry(analyze(design.scaled(1.0 + 1e-3 * k), backend="closed-form"))
            times.append(1e3 * (time.perf_counter() - start))
    return float(np.median(times[2:]))


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="fig12-C")
    parser.add_argument("--length", default=None, help="the slider moved (default: the preset's first free length)")
    parser.add_argument("--moves", type=int, default=100)
    parser.add_argument("--warmup", type=int, default=10)
    parser.add_argument("--check", action="store_true", help="8 moves and a short drag; fails only if broken")
    parser.add_argument("--json", action="store_true")
    args = parser.parse_args(argv)
    if args.check:
        args.moves, args.warmup = 8, 2

    from orthorobots.robot.design import PRESETS
    from orthorobots.studio import Studio
    from orthorobots.studio.headless import chromium, close, move_slider, open_page, wait_for

    design = PRESETS[args.preset]
    length = args.length or next(p for p in ("d2", "d3", "r2", "r3") if getattr(design, p))
    base = getattr(design, length)
    values = base * (0.8 + 0.4 * (np.arange(args.warmup + args.moves) % 41) / 40)
    load_avg = [round(v, 2) for v in os.getloadavg()]
    baseline = _baseline(design)
    with Studio(preset=args.preset, port=0) as studio:
        driver = chromium()
        try:
            started = time.perf_counter()
            open_page(driver, studio.url)
            load = time.perf_counter() - started
            first = None
            for k, value in enumerate(values):
                seq = move_slider(driver, length, round(float(value), 2))
                if k == args.warmup - 1:
                    first = seq + 1
            lat = driver.execute_script("return window.studio.latencies")
            n_measured = len(values) - args.warmup
            section, scene = lat["section"][-n_measured:], lat["scene"][-n_measured:]
            timings = driver.execute_script("return window.studio.timings")[-n_measured:]
            steps = {k: driver.execute_script(f"return window.studio.{k}")[-n_measured:]
                     for k in ("sectionSteps", "sceneSteps")}
            # A continuous drag: a move every 16 ms, not waiting for the page.
            sent0 = driver.execute_script("return Object.assign({}, window.studio.sent)")
            drag = 30 if args.check else 120
            before = len(driver.execute_script("return window.studio.latencies.section"))
            t0 = time.perf_counter()
            for k in range(drag):
                driver.execute_script(
                    "const r = document.getElementById(arguments[0] + '-range'); r.value = arguments[1];"
                    "r.dispatchEvent(new Event('input', {bubbles: true}));", length,
                    round(float(base * (0.9 + 0.2 * k / drag)), 2))
                time.sleep(max(0.0, t0 + 0.016 * (k + 1) - time.perf_counter()))
            last = driver.execute_script("return window.studio.seq")
            wait_for(driver, f"const s = window.studio; return s.drawn.section >= {last} && s.drawn.scene >= {last};",
                     120)
            sent = driver.execute_script("return window.studio.sent")
            drag_lat = driver.execute_script("return window.studio.latencies.section")[before:]
            errors = [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
        finally:
            close(driver)
    del first

    def median_gap(records, a, b):
        gaps = [r[b] - r[a] for r in records if r.get(a) is not None and r.get(b) is not None]
        return float(np.median(gaps)) if gaps else float("nan")

    breakdown = {"section": {"server": median_gap(steps["sectionSteps"], "input", "answered"),
                             "draw": median_gap(steps["sectionSteps"], "answered", "drawn"),
                             "paint": median_gap(steps["sectionSteps"], "drawn", "painted")},
                 "scene": {"server": median_gap(steps["sceneSteps"], "sent", "answered"),
                           "apply": median_gap(steps["sceneSteps"], "received", "applied"),
                           "render": median_gap(steps["sceneSteps"], "applied", "rendered"),
                           "paint": median_gap(steps["sceneSteps"], "rendered", "painted")}}
    out = {"preset": args.preset, "length": length, "page_load_s": load, "section_ms": _stats(section),
           "scene_ms": _stats(scene), "server_ms": {k: statistics.median(t[k] for t in timings) for k in timings[0]},
           "drag": {"moves": drag, "section_requests": sent["section"] - sent0.get("section", 0),
                    "scene_requests": sent["scene"] - sent0.get("scene", 0), "section_ms": _stats(drag_lat)},
           "breakdown_ms": breakdown, "console_errors": len(errors), "load_average": load_avg,
           "baseline_ms": baseline}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        print(f"studio latency, {args.preset}, slider {length}, {out['section_ms']['n']} moves (warm), page load "
              f"{load:.1f} s")
        for key, name in (("section_ms", "section + readout"), ("scene_ms", "3D view")):
            s = out[key]
            goal = GOALS["section" if key == "section_ms" else "scene"]
            print(f"  {name:18s} p50 {s['p50']:6.1f} ms  p95 {s['p95']:6.1f} ms  max {s['max']:6.1f} ms  "
                  f"(goal p95 <= {goal:g} ms: {'met' if s['p95'] <= goal else 'NOT met'})")
        print("  server, median: " + ", ".join(f"{k} {v:.1f} ms" for k, v in out["server_ms"].items()))
        for kind, parts in breakdown.items():
            print(f"  {kind} steps, median: " + ", ".join(f"{k} {v:.1f} ms" for k, v in parts.items()))
        d = out["drag"]
        print(f"  drag: {d['moves']} moves at 60 Hz -> {d['section_requests']} section and {d['scene_requests']} 3D "
              f"requests (coalesced); section p95 {d['section_ms']['p95']:.1f} ms")
        print(f"  console errors: {out['console_errors']}; load average before: {load_avg} "
              f"({os.cpu_count()} cores, shared); analysis + geometry alone in this process: {baseline:.1f} ms")
    ok = out["console_errors"] == 0 and out["section_ms"]["n"] == args.moves and out["scene_ms"]["n"] == args.moves
    ok = ok and out["drag"]["section_requests"] < out["drag"]["moves"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
