"""``orthorobots COMMAND``: parse, check before any work, run, and turn every error into one line.

Exit codes: 0 done; 1 a negative answer (a refuted certificate, no design found) or a failed internal check;
2 a bad value or an environment that refuses the output (one line on stderr, never a traceback); 130 interrupted.
"""

from __future__ import annotations

import contextlib
import logging
import os
import sys

from orthorobots.cli._options import preflight
from orthorobots.cli._parser import make_parser
from orthorobots.exceptions import InvariantError, OrthorobotsError

__all__ = ["main"]


@contextlib.contextmanager
def _engine(name: str | None):
    """Run a command with ``--engine`` (also in its worker processes, through ``ORTHOROBOTS_ENGINE``)."""
    from orthorobots import engine

    if name is None:
        engine.requested()  # a bad ORTHOROBOTS_ENGINE is an error of its own
        yield
        return
    engine.resolve(name)
    previous = os.environ.get("ORTHOROBOTS_ENGINE")
    os.environ["ORTHOROBOTS_ENGINE"] = name
    try:
        with engine.use(name):
            yield
    finally:
        if previous is None:
            os.environ.pop("ORTHOROBOTS_ENGINE", None)
        else:
            os.environ["ORTHOROBOTS_ENGINE"] = previous


@contextlib.contextmanager
def _ended_by_signals():
    """SIGTERM and SIGHUP end a command as Ctrl-C does, by an exception (``SystemExit(128 + signal)``): the work
    stops where it is, its worker processes are ended (joblib aborts its pool, a sweep kills its workers), locks are
    released, and nothing is left running (the default action would leave a search's workers computing)."""
    import signal

    def stop(signum, frame):
        raise SystemExit(128 + signum)

    previous = {}
    try:
        for sig in (signal.SIGTERM, signal.SIGHUP):
            previous[sig] = signal.signal(sig, stop)
    except ValueError:  # not the main thread: signals are not ours to handle
        pass
    try:
        yield
    except SystemExit:
        _end_pool()
        raise
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)


def _end_pool() -> None:
    """Shut joblib's reusable worker pool down, its workers killed, when a signal ends a command: its semaphores are
    then released by this process, not reported as leaked by the resource tracker at exit."""
    module = sys.modules.get("joblib.externals.loky.reusable_executor")
    executor = getattr(module, "_executor", None)
    if executor is not None:
        with contextlib.suppress(Exception):
            executor.shutdown(wait=True, kill_workers=True)


def _flush_stdout() -> None:
    """Flush standard output; if that fails, point it at the null device (so that the flush at exit does not fail a
    second time) and raise the error as an :class:`OSError` naming standard output."""
    if sys.stdout is None:
        return
    try:
        sys.stdout.flush()
    except OSError as error:
        with contextlib.suppress(OSError, ValueError):
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        raise OSError(error.errno, error.strerror, "standard output") from None


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``orthorobots`` console script and of ``python -m orthorobots``; returns the exit code."""
    parser = make_parser(lazy=True)
    args = parser.parse_args(argv)
    name = f"orthorobots {args.command}"
    try:
        preflight(args)  # output paths and --jobs, before any work
        with _ended_by_signals(), _engine(getattr(args, "engine", None)):
            from orthorobots import _progress
            from orthorobots.cli._plans import plan

            _progress.interval()  # a bad ORTHOROBOTS_PROGRESS_INTERVAL is an error of its own
            estimate = plan(args)  # memory refused, a long run announced, before any work
            progress = contextlib.nullcontext() if getattr(args, "no_progress", False) else \
                _progress.working(name, estimate)  # plain lines at an interval when stderr is no terminal
            with progress:
                code = int(args.func(args, args.parser) or 0)
        _flush_stdout()
        return code
    except InvariantError as error:
        print(f"{name}: internal check failed (please report): {error}", file=sys.stderr)
        return 1
    except OrthorobotsError as error:
        print(f"{name}: error: {error}", file=sys.stderr)
        # The error is the one line: a read of a damaged zarr chunk stops zarr's other pending reads, which asyncio
        # would otherwise report at exit ("Task was destroyed but it is pending!").
        logging.getLogger("asyncio").setLevel(logging.CRITICAL)
        return 2
    except BrokenPipeError:  # e.g. piped into head
        sys.stderr.close()
        return 0
    except OSError as error:  # the system refused (a full disk, standard output on /dev/full, ...)
        if error.filename is None:
            try:  # a failed write to standard output?
                _flush_stdout()
            except OSError as stdout_error:
                error = stdout_error
        where = "" if error.filename is None else f" ({error.filename})"
        print(f"{name}: error: {error.strerror or error}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("orthorobots: interrupted", file=sys.stderr)
        return 130
