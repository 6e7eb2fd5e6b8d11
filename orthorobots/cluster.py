"""Where the work runs: the cores of this machine (:func:`available_cores`, :func:`check_jobs`), and Dask distributed
for a sweep's chunk tasks on a cluster.  The only module that imports dask.

Each task runs on a worker, computes its designs and writes them into the sweep store itself; only a small summary
comes back to the client.  The workers therefore need to reach the store's path (one machine, or a shared file
system mounted at the same path).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager

__all__ = ["available_cores", "check_jobs", "connect", "dask_backend", "local_cluster", "map_unordered",
           "total_threads"]

_TRIM = "MALLOC_TRIM_THRESHOLD_"


def available_cores() -> int:
    """Cores this process may run on (``os.sched_getaffinity``; ``os.cpu_count`` where that does not exist)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def check_jobs(jobs, name: str = "jobs") -> int:
    """The number of local workers ``jobs`` asks for: ``-1`` for all of :func:`available_cores`, else ``jobs``.

    More workers than cores is refused, not capped: on a shared machine it only adds processes and memory.

    Raises
    ------
    InvalidParameter
        Naming ``name`` (``"--jobs"`` on the command line), when ``jobs`` is not -1 or a count from 1 to the cores.

    Examples
    --------
    >>> check_jobs(1)
    1
    >>> check_jobs(-1) == available_cores()
    True
    """
    from orthorobots.exceptions import InvalidParameter

    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs == 0 or jobs < -1:
        raise InvalidParameter(name, jobs, "-1 (all cores) or a count >= 1")
    cores = available_cores()
    if jobs > cores:
        raise InvalidParameter(name, jobs, f"at most the {cores} cores this process may use (or -1 for all)")
    return cores if jobs == -1 else jobs


@contextmanager
def connect(address: str) -> Iterator[object]:
    """A ``distributed.Client`` connected to the scheduler at ``address``, closed on exit.

    Raises
    ------
    OrthorobotsError
        If Dask is not installed.
    InvalidParameter
        (``--scheduler``) if no scheduler answers at ``address`` within 10 s.
    """
    from orthorobots.exceptions import InvalidParameter, OrthorobotsError

    try:
        from dask.distributed import Client
    except ImportError:
        raise OrthorobotsError("--scheduler needs Dask: pip install 'orthorobots[dask]'") from None
    try:
        client = Client(address, timeout="10s")
    except (OSError, TimeoutError, ValueError) as error:
        raise InvalidParameter("--scheduler", address, f"the address of a running Dask scheduler, e.g. "
                               f"tcp://127.0.0.1:8786 (could not connect: {error})") from None
    try:
        yield client
    finally:
        client.close()


@contextmanager
def dask_backend(address: str) -> Iterator[object]:
    """Route joblib's work to the Dask scheduler at ``address`` for the duration (``joblib.parallel_config``);
    yields the ``distributed.Client`` (used by the design searches of :mod:`orthorobots.search.optimize`,
    :mod:`orthorobots.search.task`).
    """
    import joblib

    with connect(address) as client, joblib.parallel_config(backend="dask"):
        yield client


def total_threads(client) -> int:
    """Threads of all the workers of ``client``'s cluster now (at least 1): how many tasks run at once."""
    return max(1, sum(client.nthreads().values()))


def map_unordered(client, func: Callable, argument_tuples: Iterable[tuple]) -> Iterator[object]:
    """``func(*args)`` for every tuple on ``client``'s cluster, yielding results as they finish.

    Tasks are submitted in order and, the scheduler queuing them until a worker is free, start roughly in that
    order.  Tasks that have not finished when the caller stops iterating (or on an error) are cancelled.
    """
    from dask.distributed import as_completed

    futures = [client.submit(func, *args, pure=False) for args in argument_tuples]
    try:
        for future in as_completed(futures):
            yield future.result()
    finally:
        client.cancel(futures)


@contextmanager
def local_cluster(n_workers: int, profile: bool = False, trim_memory: bool = False) -> Iterator[object]:
    """A private ``distributed.LocalCluster`` of ``n_workers`` single-threaded processes on 127.0.0.1; yields the
    cluster (its ``scheduler_address`` goes to ``run_sweep(scheduler=...)``).  The scheduler's HTTP server (health and
    metrics routes; no dashboard without bokeh) binds a free port of 127.0.0.1: Dask's default, 8787, fails when
    another cluster holds it.

    Two Dask defaults that slow an analysis in a worker are off unless asked for (see the README's benchmarks):

    - ``trim_memory``: Dask's nannies start workers with ``MALLOC_TRIM_THRESHOLD_=65536``, so that glibc hands freed
      memory back to the system at once; an analysis allocates and frees large numpy temporaries, which then fault
      in again (about 9x the page faults and 6x the system time of an analysis).  Without it the workers start
      without the variable, even if this process's environment has it;
    - ``profile``: the workers' statistical profiler samples the running task's stack every 10 ms.
    """
    import dask
    from dask.distributed import LocalCluster

    settings = {"distributed.worker.profile.enabled": bool(profile)}
    inherited = None
    if not trim_memory:  # None unsets the variable (distributed.nanny._get_env_variables); a nanny also puts it
        settings["distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_"] = None  # in this process's
        inherited = os.environ.pop(_TRIM, None)  # environment, where an earlier cluster may have left it
    try:
        with dask.config.set(settings):  # read by the nannies when they start
            cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                                   dashboard_address="127.0.0.1:0", silence_logs=40)
    finally:
        if inherited is not None:
            os.environ[_TRIM] = inherited
    with cluster:
        yield cluster
