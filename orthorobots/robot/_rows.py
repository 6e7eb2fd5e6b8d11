"""Row-wise operations on arrays of short rows, shape ``(n, k)`` with ``k`` from 2 to 8 (the IK's four slots).

numpy's reductions, sorts and ``np.mod`` along a short last axis cost 20-140 ns per element on this project's
machines; a loop over the ``k`` columns of whole-column operations costs about 1 ns per element.  These helpers give
the same results as the numpy calls named in their docstrings (the tests compare them).  Below :data:`FEW` rows the
numpy call itself is used: one call costs less than a loop over the columns.
"""

from __future__ import annotations

import functools
from functools import reduce

import numpy as np

__all__ = [
    "clip",
    "linspace",
    "row_argmax",
    "row_count",
    "row_max",
    "row_nanmax",
    "row_nanmin",
    "safe_divide",
    "sort_rows",
    "unit_steps",
    "valid_first",
    "wrap_angle",
]

TWO_PI = 2.0 * np.pi
#: Below this many rows the helpers call numpy directly.
FEW = 64


def linspace(start: float, stop: float, n: int) -> np.ndarray:
    """``np.linspace(start, stop, n)`` for ``n >= 2`` and ``start != stop``, the same values (numpy's own formula:
    ``arange(n) * step + start``, the last set to ``stop``) without its overhead, which was most of the time of the
    polish's sample points."""
    out = _ARANGE[:n] * ((stop - start) / (n - 1)) if n <= len(_ARANGE) else np.arange(n) * ((stop - start) / (n - 1))
    out += start
    out[-1] = stop
    return out


_ARANGE = np.arange(256, dtype=float)


@functools.lru_cache(maxsize=16)
def unit_steps(n: int) -> np.ndarray:
    """``np.linspace(0, 1, n)[:-1]``: the steps of a square's walk along its boundary
    (:meth:`orthorobots.analysis.squares.Square.perimeter`; read-only, shared by every call)."""
    t = np.linspace(0.0, 1.0, n)[:-1]
    t.flags.writeable = False
    return t


def wrap_angle(t):
    """Angles in ``[-pi, pi)``: ``np.mod(t + pi, 2 pi) - pi`` up to rounding (NaN stays NaN)."""
    y = np.asarray(t, dtype=float) + np.pi
    return y - TWO_PI * np.floor(y / TWO_PI) - np.pi


def clip(a, low, high):
    """``np.clip(a, low, high)`` (NaN stays NaN), several times faster on this machine."""
    return np.minimum(np.maximum(a, low), high)


def safe_divide(a, b, ok, fill=0.0):
    """``np.divide(a, b, out=full(fill), where=ok)`` without the ``where=`` machinery (which is slow)."""
    return np.where(ok, a / np.where(ok, b, 1.0), fill)


def _columns(a: np.ndarray) -> list[np.ndarray]:
    return [a[:, k] for k in range(a.shape[1])]


def row_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=1)`` (NaN propagates)."""
    if len(a) < FEW:
        return a.max(axis=1)
    return reduce(np.maximum, _columns(a))


def row_nanmax(a: np.ndarray) -> np.ndarray:
    """``np.nanmax(a, axis=1)`` (NaN where a whole row is NaN, without the warning)."""
    if len(a) < FEW:
        return np.fmax.reduce(a, axis=1)
    return reduce(np.fmax, _columns(a))


def row_nanmin(a: np.ndarray) -> np.ndarray:
    """``np.nanmin(a, axis=1)`` (NaN where a whole row is NaN, without the warning)."""
    if len(a) < FEW:
        return np.fmin.reduce(a, axis=1)
    return reduce(np.fmin, _columns(a))


def row_count(mask: np.ndarray) -> np.ndarray:
    """``mask.sum(axis=1)`` for a boolean mask, as int."""
    if len(mask) < FEW:
        return mask.sum(axis=1, dtype=np.int64)
    columns = _columns(mask)
    out = columns[0].astype(np.int64)
    for column in columns[1:]:
        out += column
    return out


def row_argmax(a: np.ndarray) -> np.ndarray:
    """``np.argmax(a, axis=1)`` for rows without NaN (the first of equal maxima)."""
    if len(a) < FEW:
        return np.argmax(a, axis=1)
    best, index = a[:, 0], np.zeros(len(a), dtype=np.int64)
    for k in range(1, a.shape[1]):
        better = a[:, k] > best
        best = np.where(better, a[:, k], best)
        index[better] = k
    return index


def sort_rows(a: np.ndarray, *carried: np.ndarray) -> list[np.ndarray]:
    """``np.sort(a, axis=1)`` for rows of four finite or NaN values (NaN last), by a sorting network, and each of
    ``carried`` (same shape) with its entries moved as ``a``'s: ``[sorted a, *carried]``.  A pair is exchanged only
    when the second is smaller (the compiled IK kernel sorts its roots by the same network and rule)."""
    if a.shape[1] != 4:
        raise ValueError("sort_rows sorts rows of four")
    c = [np.where(np.isnan(col), np.inf, col) for col in _columns(a)]
    other = [_columns(b) for b in carried]
    for i, j in ((0, 1), (2, 3), (0, 2), (1, 3), (1, 2)):
        swap = c[j] < c[i]
        c[i], c[j] = np.where(swap, c[j], c[i]), np.where(swap, c[i], c[j])
        for cols in other:
            cols[i], cols[j] = np.where(swap, cols[j], cols[i]), np.where(swap, cols[i], cols[j])
    out = np.stack(c, axis=1)
    return [np.where(np.isinf(out), np.nan, out), *(np.stack(cols, axis=1) for cols in other)]


def valid_first(valid: np.ndarray, *arrays: np.ndarray) -> list[np.ndarray]:
    """Each of ``arrays`` with the valid slots of each row first, in their order, and NaN in the others: the same
    as ``np.take_along_axis(np.where(valid, a, nan), np.argsort(~valid, axis=1, kind="stable"), axis=1)``."""
    n, k = valid.shape
    if n < FEW:
        order = np.argsort(~valid, axis=1, kind="stable")
        return [np.take_along_axis(np.where(valid, a, np.nan), order, axis=1) for a in arrays]
    before = np.zeros(n, dtype=np.int64)  # valid slots seen so far in the row
    total = row_count(valid)
    dest = np.empty((n, k), dtype=np.int64)
    for j in range(k):
        dest[:, j] = np.where(valid[:, j], before, total + (j - before))
        before = before + valid[:, j]
    flat = (np.arange(n)[:, None] * k + dest).ravel()
    out = []
    for a in arrays:
        moved = np.empty(n * k, dtype=float)
        moved[flat] = np.where(valid, a, np.nan).ravel()
        out.append(moved.reshape(n, k))
    return out
