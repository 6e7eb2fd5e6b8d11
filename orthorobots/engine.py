"""Which implementation runs the hot loops: the numpy reference or the compiled kernels (numba).

This module only decides which engine runs (:func:`compiled`, :func:`use`, :func:`batch`, :func:`batched`,
:func:`analysis`); it imports no kernel.  Two engines compute the same numbers:

``"numpy"``
    Pure array functions (:mod:`orthorobots.analysis.squares`, :mod:`orthorobots.analysis.singular`,
    :mod:`orthorobots.robot.ik`): the reference, no compilation, the fastest start.
``"numba"``
    The same algorithms as loops compiled by numba, in kernel modules beside the reference they speed up:
    :mod:`orthorobots.robot._ik_kernels` (closed-form IK and ``k^-1`` per point) with
    :mod:`orthorobots.robot._square_kernels` (their least over a square's points),
    :mod:`orthorobots.analysis._singular_kernels` (refinement and branch labelling of the singular curves),
    :mod:`orthorobots.analysis._squares_kernels` (compass search, grid candidates, chessboard distance, distances)
    and :mod:`orthorobots.analysis._largest_kernels` (the global squares, singular mask, coarse set, level curves).
    They compare, subtract and call the same libm functions in the same order as the reference, and give its
    numbers bit for bit (``tests/test_engine.py``).  Loading them costs about 0.5 s per process (importing numba
    and reading its cache; compiling them the first time takes about 20 s of CPU, is said first on standard error
    (:func:`compiled`) and is cached on disk), so it pays for many designs, not for one.

``"auto"`` (the default) runs numpy for the first analyses of a process, which never wait for numba.  Once they
have taken :data:`LOAD_AFTER` (about what loading costs), the next starts loading the compiled kernels in a
background thread (:func:`analysis`); every analysis that starts once they are loaded runs them.  Inside batches
(:func:`batch`: sweeps, design searches, reproduction) ``"auto"`` is numba from the start.  Without numba,
``"auto"`` is numpy.  The environment variable ``ORTHOROBOTS_ENGINE`` overrides it for the whole process, and
:func:`use` for a block.  Both engines give the same numbers: when the switch happens changes the time of a loop,
never its results.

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
  reason a kernel module that calls compiled functions of another kernel file (imported at its top) names that
  file in ``COMPILED_IN`` with the start of its SHA-256 (``tests/test_imports.py`` checks them): an edit of the
  other file then changes this one too, and numba recompiles both instead of loading a stale copy.
- **Only kernel modules import numba** (``_*_kernels.py``, each beside its reference), and only lazily: the
  reference imports its kernel module inside the function, after :func:`compiled` said yes, so one design in
  ``"auto"`` never loads numba.  (:func:`available` tries ``import numba`` to answer, without compiling anything.)
- **The background load** runs the caller's warm-up (:func:`analysis`'s ``warm``: small analyses that call every
  kernel, so that numba reads each from its cache) in a thread of its own with ``"numba"``.  It is not a daemon
  thread (numba's compiler must not be cut off at exit), so it stops between warm-up steps once the main thread has
  ended, and a fork waits for it (a child must not inherit a half-done import).
"""

from __future__ import annotations

import contextlib
import contextvars
import functools
import itertools
import os
import sys
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path

from orthorobots.exceptions import InvalidParameter

__all__ = ["ENGINES", "JIT_OPTIONS", "KERNEL_GROUPS", "LOAD_AFTER", "analysis", "announce", "available", "batch",
           "batched", "compilation_notice", "compiled", "current", "kernels_cached", "loaded", "requested", "resolve",
           "use", "wait"]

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
#: ``"auto"`` starts loading the compiled kernels once the analyses of the process have taken this long (seconds of
#: wall time) with numpy: about what the load costs (0.5 s), so a short script never pays for it and a long loop
#: pays at most twice the best choice made in hindsight (the ski-rental rule).
LOAD_AFTER = 0.5
#: The background load: the wall time of numpy analyses under "auto", the loading thread, whether it finished.
_spent = 0.0
_loader: threading.Thread | None = None
_loaded = False
_lock = threading.Lock()
#: The groups of kernel modules, by the subpackages whose references call :func:`compiled` (a group compiles
#: together: the analysis's kernels in one analysis, the proof's in one proof).
KERNEL_GROUPS = {"analysis": "analysis", "robot": "analysis", "proof": "proof"}
_announced: set[str] = set()  # the groups whose first compilation was said (compiled)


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
        return "numba" if (_batch.get() or _loaded) and available() else "numpy"
    return name


def current() -> str:
    """The engine that runs now: ``"numpy"`` or ``"numba"``."""
    return resolve(requested())


def compiled() -> bool:
    """True when the current engine is numba: the caller then imports its kernel module and runs it.

    The first True of a process for a caller in a group of kernels that numba has not cached yet (the analysis's:
    ``analysis``, ``robot``; the proof's) prints ``orthorobots: compiling the analysis kernels (once, about N s)`` on
    standard error (:func:`compilation_notice`): that compilation is about to start.
    """
    if current() != "numba":
        return False
    package = sys._getframe(1).f_globals.get("__name__", "").split(".")[1:2]
    group = KERNEL_GROUPS.get(package[0] if package else "")
    if group is not None:
        announce(group)
    return True


def announce(group: str) -> None:
    """Say (once per process, on standard error) that the kernels of ``group`` are about to be compiled, when numba
    has not cached them (:func:`compilation_notice`); :func:`compiled` calls it for its caller's group."""
    if group in _announced:
        return
    _announced.add(group)
    notice = compilation_notice(group)
    if notice is not None and sys.stderr is not None:
        with contextlib.suppress(OSError, ValueError):
            print(f"orthorobots: {notice}", file=sys.stderr, flush=True)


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


def loaded() -> bool:
    """True once the background load (see :func:`analysis`) has loaded the compiled kernels in this process."""
    return _loaded


def wait(timeout: float | None = None) -> bool:
    """Wait for the background load of the kernels, if one runs (at most ``timeout`` seconds); :func:`loaded`."""
    loader = _loader
    if loader is not None and loader is not threading.current_thread():
        loader.join(timeout)
    return _loaded


@contextlib.contextmanager
def analysis(warm: Callable[[], Iterable[Callable[[], object]]] | None = None) -> Iterator[str]:
    """Run one analysis with one engine (yields it): the engine is decided when the block starts, so an analysis
    never mixes engines.

    Under ``"auto"`` outside a batch, once the analyses of the process have taken :data:`LOAD_AFTER` seconds with
    numpy, the next one starts loading the compiled kernels in a background thread (when numba may be installed):
    ``warm()`` gives the steps that call every kernel once (numba reads each from its cache, or compiles it), run
    there with ``"numba"``.  Analyses that start after the load has finished run the compiled kernels; those before
    run numpy (the same numbers).  The first analysis of a process starts nothing: a single analysis (the command
    line's) never loads numba.
    """
    global _spent
    name = requested()
    counted = name == "auto" and warm is not None and not _batch.get() and not _loaded
    if counted and _spent > LOAD_AFTER:
        _start(warm)
    token = _chosen.set(resolve(name))
    start = time.perf_counter()
    try:
        yield _chosen.get()
    finally:
        if counted and _chosen.get() == "numpy":
            _spent += time.perf_counter() - start
        _chosen.reset(token)


def kernels_cached(group: str | None = None) -> bool:
    """True when numba's on-disk cache holds every kernel module of ``group`` (:data:`KERNEL_GROUPS`; None: all),
    newer than its source.

    Cheap (file names and dates, no numba import): a module counts as cached when an index file of one of its
    kernels (``MODULE.KERNEL-LINE.pyXY.nbi``) is where numba looks first (``$NUMBA_CACHE_DIR``, else the
    ``__pycache__`` beside the module, else the user's cache folder) and is not older than the module's source.
    """
    package = Path(__file__).resolve().parent
    for source in sorted(package.glob("*/_*_kernels.py")):
        if group is not None and KERNEL_GROUPS.get(source.parent.name) != group:
            continue
        stamp = source.stat().st_mtime
        pattern = f"{source.stem}.*.nbi"
        custom = os.environ.get("NUMBA_CACHE_DIR")
        if custom:
            indexes = Path(custom).expanduser().rglob(pattern)
        else:
            user = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "numba"
            indexes = itertools.chain((source.parent / "__pycache__").glob(pattern), user.rglob(pattern))
        if not any(index.stat().st_mtime >= stamp for index in indexes):
            return False
    return True


def compilation_notice(group: str) -> str | None:
    """The line said before the kernels of ``group`` are first compiled (:func:`compiled`), or None when numba has
    them cached (:func:`kernels_cached`)."""
    from orthorobots._estimates import COMPILE_SECONDS, format_duration

    if kernels_cached(group):
        return None
    return f"compiling the {group} kernels (once, about {format_duration(COMPILE_SECONDS[group])})"


def _start(warm: Callable[[], Iterable[Callable[[], object]]]) -> None:
    """Start the background load (once per process)."""
    global _loader
    with _lock:
        if _loader is not None or _available is False:
            return
        _loader = threading.Thread(target=_load, args=(warm,), name="orthorobots-kernels")
        if hasattr(os, "register_at_fork"):
            os.register_at_fork(before=wait)
        _loader.start()


def _load(warm: Callable[[], Iterable[Callable[[], object]]]) -> None:
    """The background load: import numba, run the warm-up steps (stopping early once the main thread has ended)."""
    global _loaded
    main = threading.main_thread()
    try:
        if not available():
            return
        with use("numba"):
            for step in warm():
                if not main.is_alive():
                    return
                step()
    except Exception:  # a kernel that fails to load: "auto" stays numpy (the explicit "numba" engine will say why)
        return
    _loaded = True
