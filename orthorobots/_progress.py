"""Progress on standard error: a tqdm bar on a terminal, plain lines at an interval anywhere else.

A log, a pipe or CI cannot show a bar (tqdm's carriage returns pile up in one line); there, long work prints one plain
line every :func:`interval` seconds instead (``ORTHOROBOTS_PROGRESS_INTERVAL``, default 15 s), never silence:

- :func:`bar` is the package's one progress bar (sweeps, searches, proofs): tqdm on a terminal; elsewhere a bar that
  draws nothing itself but counts like one (``n``, ``total``; tqdm's list of bars holds it too, which the studio reads)
  and whose state is printed at the interval (``sweep H: 120 of 576 designs (21 %), 30 s so far, about 1 min
  left``), with a last line when it closes if it printed any;
- :func:`working` marks a stretch of work without a count (one analysis of a robot chain, a reproduction): its line
  says how long it has run and, if known, the estimate (:mod:`orthorobots._estimates`);
- :func:`quiet` silences both, e.g. while a server waits for Ctrl-C.

Lines come from one daemon thread, for the innermost of the bars, stretches and silences open now, each at most once
per interval and never before it has run for one interval (short work prints nothing).  On a terminal, only the bars
show (as tqdm draws them).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import threading
import time
from collections.abc import Iterator

from orthorobots.exceptions import InvalidParameter

__all__ = ["DEFAULT_INTERVAL", "bar", "interval", "quiet", "working"]

#: Seconds between two plain progress lines (``ORTHOROBOTS_PROGRESS_INTERVAL`` overrides it).
DEFAULT_INTERVAL = 15.0
_lock = threading.Lock()
_open: list[_Subject] = []  # innermost last
_thread: threading.Thread | None = None


def interval() -> float:
    """Seconds between plain progress lines: ``ORTHOROBOTS_PROGRESS_INTERVAL``, else :data:`DEFAULT_INTERVAL`.

    Raises
    ------
    InvalidParameter
        When the variable is set to anything but a positive number of seconds.
    """
    text = os.environ.get("ORTHOROBOTS_PROGRESS_INTERVAL", "").strip()
    if not text:
        return DEFAULT_INTERVAL
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not (math.isfinite(value) and value > 0):
        raise InvalidParameter("ORTHOROBOTS_PROGRESS_INTERVAL", text, "a number of seconds > 0 (or unset)")
    return value


def _terminal() -> bool:
    stream = sys.stderr
    try:
        return stream is not None and stream.isatty()
    except (AttributeError, ValueError):  # closed or replaced by an object without isatty
        return False


def _say(text: str) -> None:
    stream = sys.stderr
    if stream is None:
        return
    with contextlib.suppress(OSError, ValueError):
        stream.write(text + "\n")
        stream.flush()


class _Subject:
    """Something open whose line is printed at the interval; ``line()`` None prints nothing."""

    def __init__(self) -> None:
        self.started = time.monotonic()
        self.last = self.started
        self.printed = 0

    def line(self, elapsed: float) -> str | None:  # pragma: no cover - overridden
        return None


class _Working(_Subject):
    def __init__(self, label: str, estimate: float | None) -> None:
        super().__init__()
        self.label, self.estimate = label, estimate

    def line(self, elapsed: float) -> str:
        from orthorobots._estimates import format_duration

        text = f"{self.label}: working, {format_duration(elapsed)} so far"
        if self.estimate is not None:
            text += f" (estimate: about {format_duration(self.estimate)} in all)"
        return text


class _Quiet(_Subject):
    def line(self, elapsed: float) -> None:
        return None


def _open_subject(subject: _Subject) -> None:
    global _thread
    with _lock:
        _open.append(subject)
        if _thread is None:
            _thread = threading.Thread(target=_report, args=(interval(),), name="orthorobots-progress", daemon=True)
            _thread.start()


def _close_subject(subject: _Subject) -> None:
    with _lock:
        if subject in _open:
            _open.remove(subject)


def _report(every: float) -> None:
    """The reporting thread: while anything is open, print the line of the innermost when it is due."""
    global _thread
    while True:
        with contextlib.suppress(InvalidParameter):  # read again: a thread outlives its first subject a little
            every = interval()
        time.sleep(min(every / 4, 1.0))
        with _lock:
            if not _open:
                _thread = None
                return
            subject = _open[-1]
        now = time.monotonic()
        if now - subject.last >= every:
            subject.last = now
            text = subject.line(now - subject.started)
            if text is not None:
                subject.printed += 1
                _say(text)


@contextlib.contextmanager
def working(label: str, estimate: float | None = None) -> Iterator[None]:
    """Plain lines ``LABEL: working, 45 s so far (estimate: about 2 min in all)`` at the interval while the block
    runs, when standard error is not a terminal (``estimate`` in seconds, optional)."""
    if _terminal():
        yield
        return
    subject = _Working(label, estimate)
    _open_subject(subject)
    try:
        yield
    finally:
        _close_subject(subject)


@contextlib.contextmanager
def quiet() -> Iterator[None]:
    """No progress lines while the block runs (bars and stretches opened inside it still count)."""
    subject = _Quiet()
    _open_subject(subject)
    try:
        yield
    finally:
        _close_subject(subject)


def _plain_bar_class():
    from tqdm import tqdm

    class PlainBar(tqdm):
        """A tqdm bar that draws nothing (its file is a sink) and whose state the reporting thread prints."""

        def __init__(self, *args, **kwargs):
            self._subject = _Subject()
            self._subject.line = self._line
            super().__init__(*args, file=_Sink(), **kwargs)
            _open_subject(self._subject)

        def _line(self, elapsed: float, final: bool = False) -> str:
            from orthorobots._estimates import format_duration

            n, total = self.n, self.total
            text = f"{self.desc or 'progress'}: {n}" + (f" of {total}" if total else "") + f" {_plural(self.unit)}"
            if final:
                return text + f" in {format_duration(elapsed)}"
            if total:
                text += f" ({100.0 * n / total:.0f} %)"
            text += f", {format_duration(elapsed)} so far"
            if total and 0 < n < total:
                text += f", about {format_duration(elapsed * (total - n) / n)} left"
            return text

        def close(self):
            subject = getattr(self, "_subject", None)
            if subject is not None:
                _close_subject(subject)
                if subject.printed and not getattr(self, "_said_last", False):
                    self._said_last = True
                    _say(self._line(time.monotonic() - subject.started, final=True))
            super().close()

    return PlainBar


def _plural(unit: str) -> str:
    return unit + ("es" if unit.endswith(("s", "x")) else "s")


class _Sink:
    def write(self, text: str) -> int:
        return len(text)

    def flush(self) -> None:
        pass


_PLAIN = None


def bar(total: int | None, desc: str, unit: str, enabled: bool = True, leave: bool = False):
    """The progress bar of ``total`` ``unit``s (a tqdm object: ``update(n)``, ``close()``, a context manager).

    On a terminal a tqdm bar on standard error; elsewhere a bar printed as plain lines at the :func:`interval`; a
    disabled tqdm bar (counting nothing) when not ``enabled``.
    """
    global _PLAIN
    from tqdm import tqdm

    if not enabled:
        return tqdm(total=total, desc=desc, unit=unit, disable=True)
    if _terminal():
        return tqdm(total=total, desc=desc, unit=unit, leave=leave, file=sys.stderr)
    if _PLAIN is None:
        _PLAIN = _plain_bar_class()
    return _PLAIN(total=total, desc=desc, unit=unit, leave=False, mininterval=3600.0)
