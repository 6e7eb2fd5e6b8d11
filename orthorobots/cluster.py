"""Dask distributed: run a sweep's chunk tasks on a cluster.  The only module that imports dask.

Each task runs on a worker, computes its designs and writes them into the sweep store itself; only a small summary
comes back to the client.  The workers therefore need to reach the store's path (one machine, or a shared file
system mounted at the same path).
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager

__all__ = ["connect", "dask_backend", "local_cluster", "map_unordered"]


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
    from .exceptions import InvalidParameter, OrthorobotsError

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
    yields the ``distributed.Client`` (used by the design searches of :mod:`orthorobots.best`, :mod:`orthorobots.task`).
    """
    import joblib

    with connect(address) as client, joblib.parallel_config(backend="dask"):
        yield client


def map_unordered(address: str, func: Callable, argument_tuples: Iterable[tuple]) -> Iterator[object]:
    """``func(*args)`` for every tuple on the cluster at ``address``, yielding results as they finish.

    Tasks that have not finished when the caller stops iterating (or on an error) are cancelled.
    """
    from dask.distributed import as_completed

    with connect(address) as client:
        futures = [client.submit(func, *args, pure=False) for args in argument_tuples]
        try:
            for future in as_completed(futures):
                yield future.result()
        finally:
            client.cancel(futures)


@contextmanager
def local_cluster(n_workers: int) -> Iterator[object]:
    """A private ``distributed.LocalCluster`` of ``n_workers`` single-threaded processes on 127.0.0.1, with no
    dashboard; yields the cluster (its ``scheduler_address`` goes to ``run_sweep(scheduler=...)``)."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40) as cluster:
        yield cluster
