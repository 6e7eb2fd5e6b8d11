"""The tasks of a sweep: which chunks of the store each task computes (the plan), and the task that a worker runs.

A task is a few pending chunks of the store.  The worker opens the store once, analyses the pending designs of each
chunk (and, for a proved sweep, proves those whose proofs are missing: :mod:`orthorobots.sweep.proofs`) and writes
that chunk as soon as it is done (values first, status last), so an interrupted task loses at most
the chunk it was computing, and two tasks never write the same chunk.  Only a small summary of numbers goes back
to the client.

The plan is guided self-scheduling: a task takes about ``1 / (2 x workers)`` of the chunks still unplanned, at most
:data:`TASK_DESIGNS` designs' worth, and at least one chunk.  Small chunks are thus grouped (fewer dispatches and
store openings per design), while the last ``2 x workers`` tasks or so hold one chunk each and the workers, taking
tasks in plan order as they become free, run out of work at nearly the same time.  The plan depends only on the
pending chunks and the number of workers; no result depends on it.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence

import numpy as np

from orthorobots.sweep._integrity import value_damage
from orthorobots.sweep.options import SweepOptions
from orthorobots.sweep.proofs import needs_proof, prove_point
from orthorobots.sweep.store import DONE, FAILED, MAX_ERROR, PENDING, SweepStore

__all__ = ["GUIDED_FACTOR", "TASK_DESIGNS", "map_local", "plan_tasks", "run_task"]

#: A task takes about ``1 / (GUIDED_FACTOR x workers)`` of the chunks left to plan (2: fewer tasks than with 4, and
#: with 7 ms analyses each task's dispatch and store opening count; ``scripts/bench_sweep.py``, type H 12 x 12, two
#: Dask workers: 196 designs/s with 4, 219 with 2).
GUIDED_FACTOR = 2
#: Designs a task may hold when it groups chunks (a single chunk may hold more).
TASK_DESIGNS = 64


def plan_tasks(chunks: Sequence[int], workers: int, chunk: int) -> list[tuple[int, ...]]:
    """Group the pending ``chunks`` (store chunk indices, each at most ``chunk`` designs) into tasks.

    Parameters
    ----------
    chunks : sequence of int
        Distinct chunk indices, in the order they should be computed.
    workers : int
        Workers that take the tasks (>= 1).
    chunk : int
        Designs per chunk of the store.

    Returns
    -------
    list of tuple of int
        Every index of ``chunks`` exactly once, in order; task sizes never grow along the list.

    Examples
    --------
    >>> [len(t) for t in plan_tasks(range(18), workers=2, chunk=8)]
    [5, 4, 3, 2, 1, 1, 1, 1]
    >>> plan_tasks(range(5), workers=2, chunk=128)
    [(0,), (1,), (2,), (3,), (4,)]
    """
    if workers < 1 or chunk < 1:
        raise ValueError(f"workers and chunk must be >= 1 (got {workers}, {chunk})")
    chunks = [int(k) for k in chunks]
    cap = max(1, TASK_DESIGNS // chunk)
    tasks, i = [], 0
    while i < len(chunks):
        size = min(cap, max(1, math.ceil((len(chunks) - i) / (GUIDED_FACTOR * workers))))
        tasks.append(tuple(chunks[i:i + size]))
        i += size
    return tasks


_WATCHDOG: list[threading.Thread] = []


def _watch_parent(client: int) -> None:
    """In a local worker process (a child of the sweep's process ``client``): end this process when the client is
    gone (killed, or ended by a signal that skipped the pool's clean-up), so that no worker outlives its sweep.

    Chunk files are written whole under a temporary name, so ending at any moment loses nothing written."""
    if _WATCHDOG or os.getpid() == client or os.getppid() != client:
        return

    def watch() -> None:
        while os.getppid() == client:
            time.sleep(0.5)
        os._exit(1)

    thread = threading.Thread(target=watch, name="orthorobots-parent-watchdog", daemon=True)
    thread.start()
    _WATCHDOG.append(thread)


def run_task(path: str, chunks: tuple[int, ...], options: SweepOptions, evaluate: Callable,
             client: int | None = None) -> dict:
    """Compute the pending designs of the store ``chunks`` and write each chunk when it is done; return a summary.

    Runs in a worker (a loky process or a Dask worker) or, for one local worker, in the sweep's own process.  The
    summary holds numbers only: ``chunks``, ``done`` and ``failed`` (designs computed here), ``proved`` (designs whose
    squares were proved here, with ``options.prove``: :mod:`orthorobots.sweep.proofs`), ``proof_failed`` (designs
    computed before that failed here because their proof did), ``points`` (designs computed or proved), ``pid``,
    ``start`` and ``stop`` (``time.monotonic()`` of this process, comparable between processes of one Linux
    machine), and ``evaluate_seconds`` and ``store_seconds`` (time in ``evaluate`` and the proofs, and in store reads
    and writes), and ``engine``
    (the engine that ran).  ``client``
    (the pid of the sweep's process) starts :func:`_watch_parent` in local worker processes.  The designs are
    analysed as a batch with the options' engine (:mod:`orthorobots.engine`; ``"auto"`` when it is None: the compiled
    one when numba is installed), whatever this process's environment says.
    """
    from orthorobots import engine as engines

    start = time.monotonic()
    if client is not None:
        _watch_parent(client)
    with engines.use(options.engine or "auto"), engines.batch() as ran:
        summary = _run_chunks(path, chunks, options, evaluate)
    stop = time.monotonic()
    return {"chunks": list(chunks), "pid": os.getpid(), "start": start, "stop": stop, **summary,
            "store_seconds": stop - start - summary["evaluate_seconds"], "engine": ran}


def _run_chunks(path: str, chunks: tuple[int, ...], options: SweepOptions, evaluate: Callable) -> dict:
    sp = options.space
    done = failed = proved = points = proof_failed = 0
    in_evaluate = 0.0
    store = SweepStore.open(path, writable=True, check=False)  # the client checked it
    budget = int(store.get_attr("proof", {}).get("max_boxes", options.max_boxes)) if options.prove else 0
    for k in chunks:
        values = store.read_chunk(k)
        values["error"] = np.asarray(values["error"], dtype=object)
        pending = np.flatnonzero(values["status"] == PENDING)
        before = time.monotonic()
        for j in pending:
            x, y = values["points"][j]
            try:
                eta, ratio, center = evaluate(sp.design(x, y), options)
                if value_damage([DONE], [eta], [ratio], [center]):  # what a verified store refuses (NaN)
                    raise ValueError(f"evaluate gave eta={eta}, regular_ratio={ratio}, rdw_center={center}")
                values["eta"][j], values["regular_ratio"][j] = float(eta), float(ratio)
                values["rdw_center"][j] = [float(c) for c in center]
                values["status"][j] = DONE
                done += 1
            except Exception as error:  # a failing point is recorded with its reason; the sweep goes on
                _fail(values, j, error)
                failed += 1
        to_prove = np.flatnonzero(needs_proof(values["status"], values["proof_status"], options, budget)
                                  if options.prove else np.zeros(len(pending), bool))
        computed, failed_before = set(pending.tolist()), proof_failed
        for j in to_prove:
            try:
                values["proof_status"][j], values["proof_witness"][j] = prove_point(
                    sp.design(*values["points"][j]), options,
                    (values["eta"][j], values["regular_ratio"][j], values["rdw_center"][j]))
                proved += 1
            except Exception as error:  # as above: the point fails, with the reason its proof gave
                _fail(values, j, error, "proof: ")
                if j in computed:
                    done, failed = done - 1, failed + 1
                else:
                    proof_failed += 1
        in_evaluate += time.monotonic() - before
        points += len(computed | set(to_prove.tolist()))
        if len(pending) or proof_failed > failed_before:
            store.write_chunk(k, values)
        elif len(to_prove):
            store.write_proofs(k, values)
    return {"done": done, "failed": failed, "proved": proved, "proof_failed": proof_failed, "points": points,
            "evaluate_seconds": in_evaluate}


def _fail(values: dict, j: int, error: Exception, prefix: str = "") -> None:
    values["status"][j] = FAILED
    values["error"][j] = " ".join(f"{prefix}{type(error).__name__}: {error}".split())[:MAX_ERROR]


#: Thread-pool variables of numerical libraries, limited in local worker processes (as joblib does) so that
#: ``workers`` processes use ``workers`` cores, not ``workers x cores`` threads.
_THREAD_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "BLIS_NUM_THREADS",
                     "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


def map_local(function: Callable, argument_tuples: Sequence[tuple], workers: int, cores: int) -> Iterator[dict]:
    """``function(*args, client=PID)`` for each tuple in a pool of ``workers`` local processes (loky's reusable
    executor, shared with joblib), yielding the results as they finish.

    Tasks start in the order given; ``workers + 1`` are submitted at a time (one more as each finishes), which keeps
    every worker busy and nothing queued beyond what the pool holds.  The processes stay for the next sweep of this
    process (they end after 300 s idle, or with it).  If the caller stops early or an error (``KeyboardInterrupt``
    included) stops it, the processes are killed and the other tasks dropped, as joblib does: a chunk being written
    is lost whole or kept whole.
    """
    from concurrent.futures import FIRST_COMPLETED, wait

    from joblib.executor import get_memmapping_executor

    threads = str(max(1, cores // workers))
    env = {name: os.environ.get(name, threads) for name in _THREAD_VARIABLES}
    # joblib's own factory of loky's reusable executor: a later joblib.Parallel in this process reuses or replaces
    # it (a bare loky executor lacks what joblib sets on its own, and Parallel then fails).
    executor = get_memmapping_executor(workers, timeout=300, env=env)
    waiting = iter(argument_tuples)
    running = set()

    def submit(count: int) -> None:
        for args in itertools.islice(waiting, count):
            running.add(executor.submit(function, *args, client=os.getpid()))

    finished = False
    try:
        submit(workers + 1)
        while running:
            done, running = wait(running, return_when=FIRST_COMPLETED)
            submit(len(done))
            for future in done:
                yield future.result()
        finished = True
    finally:
        if not finished:  # no future.cancel() first: loky's shutdown fails the pending ones (and trips on cancelled)
            executor.shutdown(wait=True, kill_workers=True)
