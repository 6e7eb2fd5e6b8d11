"""The lock beside a sweep store (``OUT.lock``): one sweep writes a store at a time, and no lock file stays behind.

On POSIX the lock is ``flock`` on the lock file, which the holder removes before it lets go.  A process that opened
the file just before it was removed may then lock a file that no longer has the name, so after locking it checks that
the name still leads to the file it locked, and starts again if not: at every moment at most one process holds the
lock that the name leads to.  Elsewhere (Windows) filelock, which removes its file on release there, does the work.
"""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator
from pathlib import Path

from orthorobots.exceptions import OrthorobotsError, StoreError

__all__ = ["locked"]


def _busy(path: Path, lock_path: Path) -> OrthorobotsError:
    try:
        owner = lock_path.read_text().strip()
    except OSError:
        owner = ""
    who = f" (pid {owner})" if owner.isdigit() else ""
    return OrthorobotsError(f"{path} is being written by another sweep{who}; wait for it to finish or choose "
                            "another --out")


def _acquire(path: Path, lock_path: Path) -> int:
    """A descriptor of ``lock_path``, locked, whose name still leads to it."""
    import fcntl

    while True:
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o666)
        except OSError as error:
            raise StoreError(path, f"cannot be locked: {lock_path} cannot be created ({error.strerror})") from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            os.close(fd)
            raise _busy(path, lock_path) from None
        try:
            now = os.stat(lock_path)
        except FileNotFoundError:
            now = None
        held = os.fstat(fd)
        if now is not None and (now.st_dev, now.st_ino) == (held.st_dev, held.st_ino):
            return fd
        os.close(fd)  # the previous holder removed it as we locked it: lock the new one


@contextlib.contextmanager
def locked(path: str | Path) -> Iterator[None]:
    """Hold ``PATH.lock`` for the duration, with this process's id in it; remove it at the end.

    Raises
    ------
    OrthorobotsError
        If another process holds it (naming that process when it can).
    StoreError
        If the lock file cannot be created.
    """
    path = Path(path)
    lock_path = Path(f"{path}.lock")
    try:
        import fcntl  # noqa: F401
    except ImportError:  # pragma: no cover - not POSIX
        from filelock import FileLock, Timeout

        lock = FileLock(str(lock_path), timeout=0)
        try:
            lock.acquire()
        except Timeout:
            raise _busy(path, lock_path) from None
        try:
            yield
        finally:
            lock.release()
        return
    fd = _acquire(path, lock_path)
    try:
        with contextlib.suppress(OSError):
            os.ftruncate(fd, 0)
            os.write(fd, str(os.getpid()).encode())
        yield
    finally:
        with contextlib.suppress(OSError):
            os.unlink(lock_path)  # while still held (see the module notes)
        os.close(fd)
