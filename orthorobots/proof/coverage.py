"""How the FK enclosures of a covering's boxes cover the witness grid of a square: the counts a refutation reads (a
point that no enclosure of a kind of box contains), recomputed (:meth:`orthorobots.proof.covering.Covering.coverage`)
or kept up to date as the covering splits (:class:`GridCoverage`).

The compiled forms of :func:`rectangles` and :func:`prefix` are :mod:`orthorobots.proof._covering_kernels`' (the same
integer counts), run when :func:`~orthorobots.proof.enclosures.compiled` says so.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from orthorobots.proof.enclosures import compiled

if TYPE_CHECKING:
    from orthorobots.proof.covering import Covering

__all__ = ["GRID", "GridCoverage", "cells", "grid", "prefix", "rectangles"]

#: Witness points per side of a square.
GRID = 257


def grid(square: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray]:
    """The witness grid of ``square``: ``GRID`` sorted coordinates per side, end points included exactly."""
    r0, r1, z0, z1 = square
    rg = np.clip(r0 + (r1 - r0) * np.arange(GRID) / (GRID - 1), r0, r1)
    zg = np.clip(z0 + (z1 - z0) * np.arange(GRID) / (GRID - 1), z0, z1)
    rg[-1], zg[-1] = r1, z1
    return np.maximum.accumulate(rg), np.maximum.accumulate(zg)  # sorted, for searchsorted


def cells(e: dict, rg: np.ndarray, zg: np.ndarray) -> tuple[np.ndarray, ...]:
    """The grid points each enclosure of ``e`` contains: ``[ilo, ihi) x [jlo, jhi)`` (exact float comparisons)."""
    return (np.searchsorted(rg, e["rho_lo"], side="left"),  # first point >= lo
            np.searchsorted(rg, e["rho_hi"], side="right"),  # one past the last point <= hi
            np.searchsorted(zg, e["z_lo"], side="left"), np.searchsorted(zg, e["z_hi"], side="right"))


def rectangles(e: dict, rg: np.ndarray, zg: np.ndarray, weight: np.ndarray | None = None,
               diff: np.ndarray | None = None, ranges: tuple | None = None) -> np.ndarray:
    """Add to the difference array ``diff`` (G + 1, G + 1; default new zeros) the grid points each enclosure of ``e``
    contains (their :func:`cells`, or ``ranges``), each counted ``weight`` times (default once); return it."""
    ilo, ihi, jlo, jhi = cells(e, rg, zg) if ranges is None else ranges
    ok = (ilo < ihi) & (jlo < jhi) if weight is None else (ilo < ihi) & (jlo < jhi) & (weight != 0)
    w = np.ones(int(ok.sum()), dtype=np.int64) if weight is None else weight[ok].astype(np.int64)
    diff = np.zeros((GRID + 1, GRID + 1), dtype=np.int64) if diff is None else diff
    if compiled():
        from orthorobots.proof import _covering_kernels

        _covering_kernels.accumulate(diff, ilo[ok], ihi[ok], jlo[ok], jhi[ok], w)
        return diff
    ilo, ihi, jlo, jhi = ilo[ok], ihi[ok], jlo[ok], jhi[ok]
    side = GRID + 1
    corners = np.concatenate([ilo * side + jlo, ihi * side + jhi, ihi * side + jlo, ilo * side + jhi])
    weights = np.concatenate([w, w, -w, -w]).astype(float)  # exact: integers far below 2^53
    diff += np.rint(np.bincount(corners, weights=weights, minlength=side * side)).astype(np.int64).reshape(side, side)
    return diff


def prefix(diff: np.ndarray) -> np.ndarray:
    """The counts (G, G) of a difference array: its two-dimensional prefix sums."""
    if compiled():
        from orthorobots.proof import _covering_kernels

        return _covering_kernels.prefix(diff, GRID)
    return np.cumsum(np.cumsum(diff, axis=0), axis=1)[:GRID, :GRID]


class GridCoverage:
    """:meth:`~orthorobots.proof.covering.Covering.coverage` of the boxes that pass each of ``tests`` (by name:
    functions of the enclosures ``rho_lo``, ``rho_hi``, ``z_lo``, ``z_hi``, ``kinv_lo``, ``kinv_hi`` and
    ``nonsingular``, elementwise), kept up to date as the covering splits: a split takes its boxes' rectangles out and
    puts their children's in, so a count costs a prefix sum instead of a pass over every box.

    Use as a context manager (it watches the covering inside the ``with`` block only).
    """

    def __init__(self, cov: Covering, square: tuple[float, float, float, float], tests: dict) -> None:
        self.cov, self.square, self.tests = cov, square, tests
        self.rg, self.zg = grid(square)
        e, ranges = self._selected(cov.enc)
        self.diff = {name: rectangles(e, self.rg, self.zg, test(e).astype(np.int64), ranges=ranges)
                     for name, test in tests.items()}

    def _selected(self, e: dict) -> tuple[dict, tuple]:
        """The enclosures of ``e`` that meet the square, and their grid cells."""
        r0, r1, z0, z1 = self.square
        sel = np.flatnonzero((e["rho_lo"] <= r1) & (e["rho_hi"] >= r0) & (e["z_lo"] <= z1) & (e["z_hi"] >= z0))
        e = {k: v[sel] for k, v in e.items()}
        return e, cells(e, self.rg, self.zg)

    def replaced(self, old: dict, new: dict) -> None:
        """The boxes of enclosures ``old`` were split into boxes of enclosures ``new``."""
        both = {k: np.concatenate([old[k], new[k]]) for k in ("rho_lo", "rho_hi", "z_lo", "z_hi", "kinv_lo",
                                                                 "kinv_hi", "nonsingular")}
        sign = np.concatenate([np.full(len(old["rho_lo"]), -1), np.ones(len(new["rho_lo"]), dtype=np.int64)])
        both["sign"] = sign
        e, ranges = self._selected(both)
        for name, test in self.tests.items():
            rectangles(e, self.rg, self.zg, e["sign"] * test(e), self.diff[name], ranges)

    def counts(self, name: str) -> np.ndarray:
        """Counts (G, G) on the grid ``(rg, zg)`` of the boxes that pass test ``name``."""
        return prefix(self.diff[name])

    def __enter__(self) -> GridCoverage:
        self.cov.watchers.append(self)
        return self

    def __exit__(self, *exc) -> None:
        self.cov.watchers.remove(self)
