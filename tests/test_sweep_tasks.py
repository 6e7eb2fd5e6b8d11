"""The tasks of a sweep (orthorobots.sweep.tasks): the plan covers every pending chunk once, shrinks towards its end,
and
how the tasks run (in process, one or two worker processes, interrupted and resumed) changes no result."""

import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from orthorobots.sweep.run import run_sweep, sweep_options
from orthorobots.sweep.store import DONE, PENDING, SweepFile, SweepStore
from orthorobots.sweep.tasks import GUIDED_FACTOR, TASK_DESIGNS, plan_tasks

SMALL = {"resolution": 24}
CLI = [sys.executable, "-m", "orthorobots", "sweep"]


def smooth(design, options):
    """A fast deterministic stand-in for the analysis."""
    x, y = design.d2 + design.d3 + design.r2, design.d4
    eta = 0.5 + 0.1 * math.sin(x) * math.cos(y)
    return eta, 0.8 * eta, (1.0 + 0.1 * x, 0.05 * y)


@given(chunks=st.lists(st.integers(0, 10_000), unique=True, max_size=400), workers=st.integers(1, 64),
       chunk=st.sampled_from([1, 3, 8, 16, 64, 100, 256]))
def test_the_plan_covers_every_chunk_exactly_once_in_order_with_shrinking_tasks(chunks, workers, chunk):
    tasks = plan_tasks(chunks, workers, chunk)
    assert [k for task in tasks for k in task] == chunks  # each once, in the order given
    sizes = [len(task) for task in tasks]
    assert all(size >= 1 for size in sizes)
    assert sizes == sorted(sizes, reverse=True)
    assert all(size * chunk <= max(TASK_DESIGNS, chunk) for size in sizes)
    assert all(size == 1 for size in sizes[-(GUIDED_FACTOR * workers - 1):])  # the tail: single chunks


@pytest.mark.parametrize(("n_chunks", "workers", "chunk", "sizes"), [
    (18, 2, 8, [5, 4, 3, 2, 1, 1, 1, 1]),  # H 12 x 12
    (13, 2, 8, [4, 3, 2, 1, 1, 1, 1]),  # C --grid 100
    (79, 2, 128, [1] * 79),  # H 100 x 100: a chunk is already more than TASK_DESIGNS
    (3, 4, 8, [1, 1, 1]),
    (0, 2, 8, []),
])
def test_plans_of_the_sweeps_of_the_benchmarks(n_chunks, workers, chunk, sizes):
    assert [len(t) for t in plan_tasks(range(n_chunks), workers, chunk)] == sizes


@pytest.mark.parametrize(("workers", "chunk"), [(0, 8), (2, 0)])
def test_the_plan_refuses_no_workers_or_empty_chunks(workers, chunk):
    with pytest.raises(ValueError, match="must be >= 1"):
        plan_tasks([0, 1], workers, chunk)


def test_the_tasks_of_a_run_computed_every_pending_chunk_once(tmp_path):
    opts = sweep_options("G", grid=9, **SMALL)
    result = run_sweep(opts, tmp_path / "G.zarr", jobs=1, progress=False, chunk=4, evaluate=smooth)
    store = SweepStore.open(result.path)
    done = [k for t in result.tasks for k in t["chunks"]]
    assert sorted(done) == list(range(math.ceil(store.n / 4)))
    assert len(result.tasks) < len(done)  # small chunks are grouped
    assert result.computed == store.n == sum(t["done"] for t in result.tasks)
    for t in result.tasks:
        assert t["stop"] >= t["start"] and t["evaluate_seconds"] >= 0 and t["store_seconds"] >= 0
        assert t["pid"] == os.getpid()


@pytest.mark.slow
def test_one_worker_process_two_worker_processes_and_in_process_give_identical_stores(tmp_path):
    opts = sweep_options("H", grid=5, **SMALL)
    runs = {name: run_sweep(opts, tmp_path / f"{name}.zarr", progress=False, **kwargs)
            for name, kwargs in {"in process": {"jobs": 1}, "one process": {"jobs": 1, "processes": True},
                                 "two processes": {"jobs": 2}}.items()}
    assert runs["in process"].writers == {os.getpid()}
    assert len(runs["one process"].writers) == 1 and os.getpid() not in runs["one process"].writers
    assert len(runs["two processes"].writers) == 2 and os.getpid() not in runs["two processes"].writers
    reference = runs["in process"].data
    assert np.all(reference.status == DONE)
    for result in runs.values():
        for name in ("points", "status", "eta", "regular_ratio", "rdw_center"):
            np.testing.assert_array_equal(getattr(result.data, name), getattr(reference, name))


class Interrupt:
    """``evaluate`` that raises KeyboardInterrupt on its ``at``-th call (within a task of several chunks)."""

    def __init__(self, at: int) -> None:
        self.at, self.calls = at, 0

    def __call__(self, design, options):
        self.calls += 1
        if self.calls == self.at:
            raise KeyboardInterrupt
        return smooth(design, options)


def interrupted(design, options):  # a module-level name: the provenance records the evaluate function
    return INTERRUPT(design, options)


INTERRUPT = Interrupt(0)


def test_a_task_interrupted_between_its_chunks_keeps_them_and_the_resumed_sweep_loses_nothing(tmp_path):
    global INTERRUPT
    opts = sweep_options("G", grid=6, **SMALL)  # 36 designs in 9 chunks of 4; the first task holds 3 chunks
    out = tmp_path / "G.zarr"
    INTERRUPT = Interrupt(at=11)  # in the first task's third chunk
    with pytest.raises(KeyboardInterrupt):
        run_sweep(opts, out, jobs=1, progress=False, chunk=4, evaluate=interrupted)
    status = SweepStore.open(out).status()
    assert np.sum(status == DONE) == 8 and np.all(status[8:] == PENDING)  # chunks 0 and 1 were written
    INTERRUPT = Interrupt(at=0)
    resumed = run_sweep(opts, out, jobs=1, progress=False, evaluate=interrupted)
    assert resumed.computed == 28 and INTERRUPT.calls == 28
    whole = run_sweep(opts, tmp_path / "whole.zarr", jobs=1, progress=False, chunk=4, evaluate=interrupted)
    a, b = SweepFile.load(out), SweepFile.load(whole.path)
    for name in ("points", "status", "eta", "regular_ratio", "rdw_center"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))


@pytest.mark.slow
def test_ctrl_c_of_a_two_worker_sweep_stops_it_and_its_workers_and_the_rerun_completes(tmp_path):
    psutil = pytest.importorskip("psutil")
    out = tmp_path / "G.zarr"
    cmd = [*CLI, "--type", "G", "--grid", "12", "--resolution", "24", "--jobs", "2", "--no-optimize",
           "--no-progress", "--out", str(out)]
    # a new session, so that the signal reaches the whole group as Ctrl-C in a terminal does; SIGINT not ignored
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline and done < 12:
        time.sleep(0.05)
        try:
            done = int(np.sum(SweepStore.open(out).status() == DONE))
        except Exception:
            done = 0
    children = psutil.Process(proc.pid).children(recursive=True)
    assert len(children) >= 2
    os.killpg(proc.pid, signal.SIGINT)
    start = time.monotonic()
    _, stderr = proc.communicate(timeout=60)
    assert time.monotonic() - start < 20, "Ctrl-C must not wait for the running tasks"
    assert proc.returncode == 130 and "interrupted" in stderr and "Traceback" not in stderr, stderr
    _, alive = psutil.wait_procs(children, timeout=20)
    assert not alive, [p.cmdline() for p in alive]
    status = SweepStore.open(out).status()  # readable, part-way
    assert 12 <= np.sum(status == DONE) < len(status)
    rerun = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert rerun.returncode == 0 and f"{len(status)} of {len(status)} points computed" in rerun.stdout


@pytest.mark.slow
def test_bench_sweep_map_mode_times_a_sweep_with_a_fake_analysis():
    script = Path(__file__).resolve().parents[1] / "scripts" / "bench_sweep.py"
    result = subprocess.run([sys.executable, str(script), "--map", "G", "--grid", "12", "--fake", "1", "--jobs",
                             "2"], capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "map: type G, --grid 12: 144 designs" in result.stdout and "wall time" in result.stdout
    assert "within one minute: True" in result.stdout


def test_joblib_parallel_works_after_a_sweep_in_the_same_process(tmp_path):
    """The sweep's local pool is joblib's own reusable executor: a later joblib.Parallel (the optimiser's, the task
    designer's) reuses it instead of failing on a bare loky executor (AttributeError: _temp_folder_manager)."""
    from joblib import Parallel, delayed

    from orthorobots.sweep.run import run_sweep, sweep_options

    run_sweep(sweep_options("C", grid=2, resolution=16), tmp_path / "c.zarr", progress=False, jobs=2)
    assert Parallel(n_jobs=2)(delayed(abs)(-i) for i in range(4)) == [0, 1, 2, 3]
