"""Dask distributed: run a sweep's joblib tasks on a cluster.  The only module that imports dask."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import joblib

__all__ = ["dask_backend"]


@contextmanager
def dask_backend(address: str) -> Iterator[object]:
    """Connect to the Dask scheduler at ``address`` and route joblib's work to it for the duration.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``tcp://127.0.0.1:8786``.

    Yields
    ------
    distributed.Client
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
        with joblib.parallel_config(backend="dask"):
            yield client
    finally:
        client.close()
