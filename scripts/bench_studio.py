"""Latency of the design studio, measured in headless Chromium with the page's performance marks.

From a slider's ``input`` event to the repainted section and readout ("section"), and to the redrawn 3D view
("3D"), over sequential moves of one length at the default resolution, after a warm-up; every move is a new design
(no answer comes from the server's cache).  Then a continuous drag (a move every 16 ms, not waiting) shows that
requests coalesce (the latest wins: no queue builds up).  Prints p50/p95/max against the goals (section <= 150 ms,
3D <= 300 ms at p95), the load average before and after, and where a move's time goes:

* the server's steps (median wall and CPU time of each, from the answers' ``Server-Timing`` headers): analysis,
  geometry, the page's drawing of it, the JSON encoding; the 3D scene and its framing; and the engine that ran;
* the CPU time per move of each process (the server; Chromium's renderer, GPU and browser processes), from the
  operating system, over the measured moves;
* the page's steps (medians): the section's request, building the SVG, painting it; the 3D view's request, its
  wait for the section's paint, applying the meshcat commands, rendering and painting; the answers' sizes.

    python scripts/bench_studio.py                # 100 moves of fig12-C's r2
    python scripts/bench_studio.py --preset fig12-G --length d3
    python scripts/bench_studio.py --check        # a few moves: the machinery works (CI)
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time

import numpy as np

GOALS = {"section": 150.0, "scene": 300.0}


def _stats(values) -> dict:
    v = np.asarray(values, dtype=float)
    return {"n": len(v), "p50": float(np.percentile(v, 50)), "p95": float(np.percentile(v, 95)), "max": float(v.max())}


def _baseline(design, runs: int = 15) -> float:
    """Median milliseconds of the server's own work for one design (analysis and geometry) in this process, now: a
    yardstick of how busy the machine is (about 25 ms for fig12-C on this machine when idle)."""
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


def _kind(process) -> str:
    """Which process: the studio's server, or Chromium's renderer, GPU, browser or other process."""
    import psutil

    try:
        line = process.cmdline()
    except psutil.Error:
        return "other"
    for arg in line:
        if arg.startswith("--type="):
            return {"renderer": "renderer", "gpu-process": "gpu"}.get(arg[7:], "other")
    return "browser" if "chrom" in process.name() else "other"


def _cpu(processes) -> dict:
    """Seconds of CPU time (user + system) used so far, by kind of process."""
    import psutil

    out: dict = {}
    for kind, process in processes:
        try:
            t = process.cpu_times()
        except psutil.Error:
            continue
        out[kind] = out.get(kind, 0.0) + t.user + t.system
    return out


def _median(records, key) -> float:
    values = [r[key] for r in records if r.get(key) is not None]
    return float(np.median(values)) if values else float("nan")


def _gap(records, a, b) -> float:
    gaps = [r[b] - r[a] for r in records if r.get(a) is not None and r.get(b) is not None]
    return float(np.median(gaps)) if gaps else float("nan")


def _print(out: dict, args) -> None:
    print(f"studio latency, {args.preset}, slider {out['length']}, {out['section_ms']['n']} moves (warm, each a new "
          f"design), page load {out['page_load_s']:.1f} s, engine {out['engine']}")
    for key, name, goal in (("section_ms", "section + readout", GOALS["section"]),
                            ("scene_ms", "3D view", GOALS["scene"])):
        s = out[key]
        print(f"  {name:18s} p50 {s['p50']:6.1f} ms  p95 {s['p95']:6.1f} ms  max {s['max']:6.1f} ms  "
              f"(goal p95 <= {goal:g} ms: {'met' if s['p95'] <= goal else 'NOT met'})")
    for lane, steps in out["server_ms"].items():
        print(f"  server, {lane} (median wall / CPU ms): " + ", ".join(
            f"{k} {v['wall']:.1f} / {v['cpu']:.1f}" for k, v in steps.items()))
    cpu = out["cpu_ms_per_move"]
    print("  CPU time per move (ms): " + ", ".join(f"{k} {v:.1f}" for k, v in cpu.items())
          + f" (total {sum(cpu.values()):.1f}, wall {out['wall_ms_per_move']:.1f} per move)")
    for kind, parts in out["page_ms"].items():
        print(f"  page, {kind} (median ms): " + ", ".join(f"{k} {v:.1f}" for k, v in parts.items()))
    print(f"  answers (median bytes): section {out['bytes']['section']:.0f}, 3D {out['bytes']['scene']:.0f}")
    d = out["drag"]
    print(f"  drag: {d['moves']} moves at 60 Hz -> {d['section_requests']} section and {d['scene_requests']} 3D "
          f"requests (coalesced); section p95 {d['section_ms']['p95']:.1f} ms")
    print(f"  console errors: {out['console_errors']}; load average before {out['load_average']['before']}, after "
          f"{out['load_average']['after']} ({os.cpu_count()} cores, shared); analysis + geometry alone in this "
          f"process: {out['baseline_ms']:.1f} ms")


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

    import psutil

    from orthorobots.robot.design import PRESETS
    from orthorobots.studio import Studio
    from orthorobots.studio.headless import chromium, close, move_slider, open_page, wait_for

    design = PRESETS[args.preset]
    length = args.length or next(p for p in ("d2", "d3", "r2", "r3") if getattr(design, p))
    base = getattr(design, length)
    n = args.warmup + args.moves
    # A sweep from 0.8 to 1.2 times the preset's length in steps of more than 0.01 (the slider's): each move a new
    # design, so that none is answered from the server's cache of recent analyses.
    values = [round(float(v), 2) for v in base * (0.8 + 0.4 * np.arange(n) / max(n - 1, 1))]
    if len(set(values)) < n:
        parser.error(f"--moves {args.moves}: more moves than slider steps in 0.8..1.2 times {length}")
    load_before = [round(v, 2) for v in os.getloadavg()]
    baseline = _baseline(design)
    with Studio(preset=args.preset, port=0) as studio:
        driver = chromium()
        try:
            started = time.perf_counter()
            open_page(driver, studio.url)
            load = time.perf_counter() - started
            wait_for(driver, "return window.studio.topology", 120)  # the page's idle-time work is done: warm
            processes = [("server", psutil.Process(studio.pid))] + [
                (_kind(p), p) for p in psutil.Process(driver.service.process.pid).children(recursive=True)]
            for value in values[:args.warmup]:
                move_slider(driver, length, value)
            cpu0, wall0 = _cpu(processes), time.perf_counter()
            for value in values[args.warmup:]:
                move_slider(driver, length, value)
            cpu1, wall1 = _cpu(processes), time.perf_counter()
            record = driver.execute_script("const s = window.studio; return {latencies: s.latencies, timings: "
                                           "s.timings, section: s.sectionSteps, scene: s.sceneSteps, "
                                           "engine: s.result.engine};")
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

    m = args.moves
    lat = record["latencies"]
    timings, section, scene = record["timings"][-m:], record["section"][-m:], record["scene"][-m:]
    server = {"section": {k: {"wall": _median(timings, k), "cpu": _median(timings, k + "-cpu")}
                          for k in ("queue", "analysis", "geometry", "drawing", "encode", "resume")},
              "3D": {k: {"wall": _median([r.get("server", {}) for r in scene], k),
                         "cpu": _median([r.get("server", {}) for r in scene], k + "-cpu")}
                     for k in ("queue", "scene", "encode", "resume")}}
    page = {"section": {"send": _gap(section, "input", "requested"), "answer": _gap(section, "requested", "first_byte"),
                        "receive": _gap(section, "first_byte", "answered"), "draw": _gap(section, "answered", "drawn"),
                        "paint": _gap(section, "drawn", "painted")},
            "3D": {"request": _gap(scene, "sent", "ready"), "wait for the section": _gap(scene, "ready", "received"),
                   "apply": _gap(scene, "received", "applied"), "render": _gap(scene, "applied", "rendered"),
                   "paint": _gap(scene, "rendered", "painted")}}
    kinds = ("server", "renderer", "gpu", "browser", "other")
    out = {"preset": args.preset, "length": length, "page_load_s": load, "engine": record["engine"],
           "section_ms": _stats(lat["section"][-m:]), "scene_ms": _stats(lat["scene"][-m:]), "server_ms": server,
           "cpu_ms_per_move": {k: 1e3 * (cpu1.get(k, 0.0) - cpu0.get(k, 0.0)) / m for k in kinds},
           "wall_ms_per_move": 1e3 * (wall1 - wall0) / m, "page_ms": page,
           "bytes": {"section": _median(section, "bytes"), "scene": _median(scene, "bytes")},
           "drag": {"moves": drag, "section_requests": sent["section"] - sent0.get("section", 0),
                    "scene_requests": sent["scene"] - sent0.get("scene", 0), "section_ms": _stats(drag_lat)},
           "console_errors": len(errors), "baseline_ms": baseline,
           "load_average": {"before": load_before, "after": [round(v, 2) for v in os.getloadavg()]}}
    if args.json:
        print(json.dumps(out, indent=2))
    else:
        _print(out, args)
    ok = out["console_errors"] == 0 and out["section_ms"]["n"] == m and out["scene_ms"]["n"] == m
    ok = ok and out["drag"]["section_requests"] < out["drag"]["moves"]
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
