"""Which implementation runs the hot loops: the numpy reference or the compiled kernels (numba).

This module only decides which engine runs (:func:`compiled`, :func:`use`, :func:`batch`, :func:`batched`); it
imports no kernel.  Two engines compute the same numbers:

``"numpy"``
    Pure array functions (:mod:`orthorobots.analysis.squares`, :mod:`orthorobots.analysis.singular`,
    :mod:`orthorobots.robot.ik`): the reference, no compilation, the fastest start.
``"numba"``
    The same algorithms as loops compiled by numba, in kernel modules beside the reference they speed up:
    :mod:`orthorobots.robot._ik_kernels` (closed-form IK and ``k^-1`` per point),
    :mod:`orthorobots.analysis._singular_kernels` (refinement and branch labelling of the singular curves) and
    :mod:`orthorobots.analysis._squares_kernels` (compass search, grid candidates, chessboard distance, singular
    mask, coarse set).  The square searches and the curve refinement give bit-identical results (they compare,
    subtract and call the same libm functions); the closed-form IK and ``k^-1`` agree with the reference to
    round-off.  Loading the compiled kernels costs about 0.5 s per process (importing numba and reading its cache;
    compiling them the first time takes about 12 s and is cached on disk), so it pays for many designs, not for one.

``"auto"`` (the default) is ``"numba"`` inside batches (:func:`batch`: sweeps, design searches, reproduction) when
numba is importable, ``"numpy"`` otherwise.  The environment variable ``ORTHOROBOTS_ENGINE`` overrides it for the
whole process, and :func:`use` for a block.

Notes
-----
The rule of the kernels:

- **The numpy code is the truth.**  A kernel is the loop form of one reference function and matches it: exactly
  where the reference only compares and subtracts, to round-off where it evaluates closed forms; rows a kernel
  cannot certify are flagged and solved by the reference.  ``tests/test_engine.py`` ties every kernel to its
  reference (on random inputs and on the presets); a change to either side that breaks the match fails there.
- **A kernel imports its reference's constants**, never retypes them, and receives them as arguments: numba's
  on-disk cache (``cache=True``, see :data:`JIT_OPTIONS`) freezes global values and watches only the kernel's own
  file, so a tolerance read as a global would keep its old value after an edit of the reference.  For the same
  reason a kernel calls no compiled function of another file.
- **Only kernel modules import numba** (``_*_kernels.py``, each beside its reference), and only lazily: the
  reference imports its kernel module inside the function, after :func:`compiled` said yes, so one design in
  ``"auto"`` never loads numba.  (:func:`available` tries ``import numba`` to answer, without compiling anything.)
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import os
from collections.abc import Callable, Iterator

from orthorobots.exceptions import InvalidParameter

__all__ = ["ENGINES", "JIT_OPTIONS", "available", "batch", "batched", "compiled", "current", "requested", "resolve",
           "use"]

ENGINES = ("auto", "numpy", "numba")
#: The options of every kernel's ``numba.njit``: cached on disk next to its module, callable without the GIL, and
#: numpy's floating-point error model (a division by zero gives inf or NaN, as in the reference), no fast-math.
JIT_OPTIONS = {"cache": True, "nogil": True, "error_model": "numpy"}
#: The engine chosen by :func:`use` (None: the environment's or "auto"), and whether this is inside :func:`batch`.
#: Context variables: each thread (e.g. of a Dask worker) has its own.
_chosen: contextvars.ContextVar[str | None] = contextvars.ContextVar("orthorobots_engine", default=None)
_batch: contextvars.ContextVar[bool] = contextvars.ContextVar("orthorobots_batch", default=False)
_available: bool | None = None
_unavailable_reason = "numba is not installed (pip install numba)"


def _check(name: str) -> str:
    if name not in ENGINES:
        raise InvalidParameter("engine", name, f"one of {', '.join(ENGINES)}")
    return name


def requested() -> str:
    """The engine asked for: :func:`use`'s, else ``ORTHOROBOTS_ENGINE``, else ``"auto"``."""
    chosen = _chosen.get()
    if chosen is not None:
        return chosen
    name = os.environ.get("ORTHOROBOTS_ENGINE", "auto").strip() or "auto"
    if name not in ENGINES:
        raise InvalidParameter("ORTHOROBOTS_ENGINE", name, f"one of {', '.join(ENGINES)} (or unset)")
    return name


def available() -> bool:
    """True when numba can be imported (tried once per process, and only when a batch or ``"numba"`` asks: one design
    in ``"auto"`` never imports it).  A numba that fails to import (e.g. built for another numpy) counts as missing:
    ``"auto"`` then runs numpy, and ``"numba"`` is refused with the reason."""
    global _available, _unavailable_reason
    if _available is None:
        try:
            import numba  # noqa: F401
        except Exception as error:  # ImportError, or numba's own check of the numpy version
            _available, _unavailable_reason = False, f"{type(error).__name__}: {error}"
        else:
            _available = True
    return _available


def resolve(name: str) -> str:
    """The engine that ``name`` runs: ``"numpy"`` or ``"numba"``.

    Raises
    ------
    InvalidParameter
        For an unknown name, or ``"numba"`` when numba is not installed.
    """
    _check(name)
    if name == "numba" and not available():
        raise InvalidParameter("engine", name, f"numpy or auto: numba cannot be imported ({_unavailable_reason})")
    if name == "auto":
        return "numba" if _batch.get() and available() else "numpy"
    return name


def current() -> str:
    """The engine that runs now: ``"numpy"`` or ``"numba"``."""
    return resolve(requested())


def compiled() -> bool:
    """True when the current engine is numba: the caller then imports its kernel module and runs it."""
    return current() == "numba"


@contextlib.contextmanager
def use(name: str) -> Iterator[str]:
    """Run a block with engine ``name`` (``"auto"``, ``"numpy"`` or ``"numba"``); yields the engine that runs.
    The choice holds in this thread (or asyncio task) only."""
    resolved = resolve(name)
    token = _chosen.set(name)
    try:
        yield resolved
    finally:
        _chosen.reset(token)


@contextlib.contextmanager
def batch() -> Iterator[str]:
    """Mark a block as a batch of many analyses: ``"auto"`` then means numba when it is installed (in this thread)."""
    token = _batch.set(True)
    try:
        yield current()
    finally:
        _batch.reset(token)


def batched(function: Callable) -> Callable:
    """Decorator: run ``function`` inside :func:`batch` (for the per-design functions that workers of a search call;
    in a worker process the engine asked for is ``ORTHOROBOTS_ENGINE``, which the CLI's ``--engine`` sets)."""

    @functools.wraps(function)
    def wrapper(*args, **kwargs):
        with batch():
            return function(*args, **kwargs)

    return wrapper
