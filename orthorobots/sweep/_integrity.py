"""What makes the contents of a sweep store trustworthy: the point statuses, the checks of recorded values, and
zarr failures turned into one clear :class:`~orthorobots.exceptions.StoreError`.

:meth:`orthorobots.sweep.store.SweepStore.inspect` reads a store and applies :func:`value_damage` to every block;
:meth:`~orthorobots.sweep.store.SweepStore.repair` marks what it finds pending, for the sweep to compute again.
"""

from __future__ import annotations

import contextlib
import errno
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orthorobots.exceptions import StoreError

__all__ = ["DONE", "FAILED", "PENDING", "StoreDamage", "inspect_blocks", "read_block", "settle", "value_damage",
           "write_failure"]

#: Status of a point in the store's ``status`` array.
PENDING, DONE, FAILED = 0, 1, 2


def settle() -> None:
    """Let the other reads or writes of a zarr call that failed finish (zarr runs a call's chunks concurrently;
    left pending, asyncio reports each at exit: "Event loop is closed")."""
    import asyncio

    from zarr.core.sync import sync

    async def rest() -> None:
        others = [t for t in asyncio.all_tasks() if t is not asyncio.current_task()]
        if others:
            await asyncio.wait(others, timeout=10)

    with contextlib.suppress(Exception):
        sync(rest())


def read_block(array, start: int, stop: int, chunk: int, blank: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``array[start:stop]`` of a zarr array, and a mask of the rows whose chunk (``chunk`` rows) cannot be read;
    those rows keep the values of ``blank`` (an array of the block's shape)."""
    lost = np.zeros(stop - start, dtype=bool)
    try:
        return np.asarray(array[start:stop]), lost
    except Exception:  # zarr raises many types for a damaged chunk
        settle()
    for lo in range(start, stop, chunk):  # chunk by chunk, to find the damaged ones
        hi = min(stop, lo + chunk)
        try:
            blank[lo - start:hi - start] = array[lo:hi]
        except Exception:
            settle()
            lost[lo - start:hi - start] = True
    return blank, lost


def inspect_blocks(read, n: int, step: int, points_step: int, names: tuple[str, ...]) -> StoreDamage:
    """The damage of a store of ``n`` points: ``read(name, start, stop)`` gives ``(values, lost)`` (see
    :func:`read_block`); the ``points`` are read ``points_step`` at a time, the arrays ``names`` ``step`` at a time
    (every chunk once) and checked by :func:`value_damage`."""
    for start in range(0, n, points_step):
        points, lost = read("points", start, min(n, start + points_step))
        if lost.any() or not np.isfinite(points).all():
            return StoreDamage(np.empty(0, dtype=int), {}, fatal="is damaged: its grid points cannot be read or "
                               "are not finite; delete it and run the sweep again")
    bad, reasons = np.zeros(n, dtype=bool), {}
    for start in range(0, n, step):
        stop = min(n, start + step)
        block, unreadable = {}, np.zeros(stop - start, dtype=bool)
        for name in names:
            block[name], lost = read(name, start, stop)
            if lost.any():
                why = f"unreadable chunks of array {name!r}"
                reasons[why] = reasons.get(why, 0) + int((lost & ~unreadable).sum())
                unreadable |= lost
        for why, mask in value_damage(**block).items():
            reasons[why] = reasons.get(why, 0) + int((mask & ~unreadable).sum())
            bad[start:stop] |= mask
        bad[start:stop] |= unreadable
    return StoreDamage(np.flatnonzero(bad), {why: count for why, count in reasons.items() if count})


def write_failure(path: Path, error: OSError, created: bool = True) -> StoreError:
    """The one-line :class:`StoreError` for a write to the store at ``path`` that failed (``created``: a store that
    exists, whose finished chunks are kept; else the store being created)."""
    full = error.errno in (errno.ENOSPC, errno.EDQUOT)
    why = "no space left on the device" if full else (error.strerror or str(error))
    if not created:
        return StoreError(path, f"cannot be created: {why}" + ("; free some space and run again" if full else ""))
    return StoreError(path, f"cannot be written: {why}; every chunk finished before is kept, so the same sweep "
                      "resumes once this is fixed" + (" (free some space)" if full else ""))


def value_damage(status, eta, regular_ratio, rdw_center, error=None) -> dict[str, np.ndarray]:
    """Points whose recorded values cannot be right, by reason: ``{reason: boolean mask}`` over the points.

    A status other than pending, done or failed; a done point without a finite eta or ``a_regular / rho_max``, or
    with an RDW (eta > 0) but no finite centre (the value chunk files missing: zarr reads them as NaN); a failed
    point without its reason (``error`` given).
    """
    status, eta = np.asarray(status), np.asarray(eta, dtype=float)
    done = status == DONE
    found = {"status values other than 0, 1, 2": ~np.isin(status, (PENDING, DONE, FAILED)),
             "done points without a finite eta": done & ~np.isfinite(eta),
             "done points without a finite a_regular / rho_max": done & ~np.isfinite(np.asarray(regular_ratio,
                                                                                                 dtype=float)),
             "done points with an RDW but no centre": done & (eta > 0) & ~np.isfinite(rdw_center).all(axis=-1)}
    if error is not None:
        found["failed points without their reason"] = (status == FAILED) & (np.asarray(error, dtype=object) == "")
    return {why: mask for why, mask in found.items() if mask.any()}


@dataclass(frozen=True)
class StoreDamage:
    """What :meth:`SweepStore.inspect` found: the damaged points and why (empty when the store is sound).

    Attributes
    ----------
    points : numpy.ndarray of int
        Indices of the points to compute again (sorted).
    reasons : dict
        ``{reason: number of points}``.
    fatal : str or None
        Damage that recomputing points cannot repair (the grid points themselves).
    """

    points: np.ndarray
    reasons: dict
    fatal: str | None = None

    def __bool__(self) -> bool:
        return bool(len(self.points)) or self.fatal is not None

    @classmethod
    def from_masks(cls, found: dict[str, np.ndarray]) -> StoreDamage:
        """From the ``{reason: mask}`` of :func:`value_damage` over every point."""
        bad = np.logical_or.reduce(list(found.values())) if found else np.zeros(0, dtype=bool)
        return cls(np.flatnonzero(bad), {why: int(mask.sum()) for why, mask in found.items()})

    def describe(self) -> str:
        return self.fatal or (f"{len(self.points)} points damaged ("
                              + "; ".join(f"{why}: {n}" for why, n in self.reasons.items()) + ")")

    def error(self, path) -> StoreError:
        """The one-line :class:`StoreError` for this damage, saying how to repair it."""
        if self.fatal:
            return StoreError(path, self.fatal)
        return StoreError(path, f"is damaged: {self.describe()}; repair it to compute exactly those points again "
                          "(sweep --repair, or run_sweep(..., repair=True))")
