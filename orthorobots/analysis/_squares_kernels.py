"""Compiled kernels (numba) of the square searches: the loop form of the compass search, the grid candidates and the
chessboard distance of :mod:`orthorobots.analysis.squares`.  The search reads the obstacles through an index
(:func:`_blocks`: runs of points with their boxes) and sorts each shell by side and distance (:func:`_sort_shell`),
so that a distance reads only the points that can be its minimum: the same minimum, the same float.

The numpy functions are the truth: these kernels only compare and subtract, and give exactly the reference's
numbers (``tests/test_engine.py`` compares both).  The search's shells and the candidates' spacing are the
reference's own (:data:`SHELLS`, :data:`~orthorobots.analysis.squares.CANDIDATE_APART`, imported, passed to the
kernels as arguments: see :mod:`orthorobots.engine`).  Imported only by :mod:`orthorobots.analysis.squares` and
:mod:`orthorobots.analysis._largest_kernels`, when the numba engine runs.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from orthorobots.analysis.squares import (
    _DIRECTIONS,
    CANDIDATE_APART,
    SHELL_MARGIN,
    SHELL_REACH,
    SHELL_VALID,
    WINDOW_MOVED,
    WINDOW_REACH,
)
from orthorobots.engine import JIT_OPTIONS

__all__ = ["SHELLS", "Shells", "chessboard_distance", "distance", "grid_candidates", "pattern_search",
           "pattern_search_many"]

_jit = numba.njit(**JIT_OPTIONS)
#: The rows of a search's buffer (:func:`_work`): the shell as cut, the shell sorted.
WORK_ROWS = 4
#: Bins per side of a sorted shell (:func:`_sort_shell`), and the relative round-off allowed to its bounds.
BINS, ROUNDING = 16, 1e-13
#: Points per run of :func:`_blocks`.
BLOCK = 32


class Shells(NamedTuple):
    """The shells and windows of :func:`orthorobots.analysis.squares.pattern_search` (its constants)."""

    margin: float
    reach: float
    valid: float
    window: float
    moved: float


#: The reference's parameters.
SHELLS = Shells(margin=SHELL_MARGIN, reach=SHELL_REACH, valid=SHELL_VALID, window=WINDOW_REACH, moved=WINDOW_MOVED)


@_jit
def _blocks(px, pz):
    """The obstacle points ``(px, pz)`` with the bounding boxes of their runs of :data:`BLOCK` (the last run may be
    shorter): ``(px, pz, boxes)``, ``boxes[i]`` the ``(r_min, r_max, z_min, z_max)`` of ``i * BLOCK`` onwards.
    Points along curves make small boxes, so a query reads only the runs near it."""
    n = len(px)
    boxes = np.empty(((n + BLOCK - 1) // BLOCK, 4))
    for i in range(len(boxes)):
        a, b = i * BLOCK, min((i + 1) * BLOCK, n)
        r0, r1, z0, z1 = px[a], px[a], pz[a], pz[a]
        for j in range(a + 1, b):
            r0, r1 = min(r0, px[j]), max(r1, px[j])
            z0, z1 = min(z0, pz[j]), max(z1, pz[j])
        boxes[i, 0], boxes[i, 1], boxes[i, 2], boxes[i, 3] = r0, r1, z0, z1
    return px, pz, boxes


@_jit
def _gap(boxes, i, cr, cz):
    """The Chebyshev distance from ``(cr, cz)`` to the box ``i``: no greater than the computed distance of any point
    inside it (a rounded difference grows with its first term, so the bound holds in floating point too)."""
    return max(max(boxes[i, 0] - cr, cr - boxes[i, 1]), max(boxes[i, 2] - cz, cz - boxes[i, 3]), 0.0)


@_jit
def _block_distance(blocks, cr, cz, wall):
    """:func:`_distance` of ``(cr, cz)`` to the points of ``blocks`` (:func:`_blocks`), reading only the runs whose
    box is nearer than the best found: the same minimum."""
    px, pz, boxes = blocks
    best = min(np.inf, max(cr, 0.0)) if wall else np.inf
    for i in range(len(boxes)):
        if _gap(boxes, i, cr, cz) < best:
            for j in range(i * BLOCK, min((i + 1) * BLOCK, len(px))):
                d = max(abs(cr - px[j]), abs(cz - pz[j]))
                best = d if d < best else best
    return best


@_jit
def _block_cut(blocks, cr, cz, inner, outer, out_r, out_z):
    """:func:`_cut` of the points of ``blocks`` (:func:`_blocks`) from ``(cr, cz)``, reading only the runs whose box
    is within ``outer``; their number."""
    px, pz, boxes = blocks
    m = 0
    for i in range(len(boxes)):
        if _gap(boxes, i, cr, cz) <= outer:
            for j in range(i * BLOCK, min((i + 1) * BLOCK, len(px))):
                d = max(abs(px[j] - cr), abs(pz[j] - cz))
                if d >= inner and d <= outer:
                    out_r[m] = px[j]
                    out_z[m] = pz[j]
                    m += 1
    return m


@_jit
def _distance(px, pz, n, cr, cz, wall):
    # Four running minima (independent chains the processor overlaps), then the least: the same minimum.
    b0, b1, b2, b3 = np.inf, np.inf, np.inf, np.inf
    j = 0
    while j + 4 <= n:
        d0 = max(abs(cr - px[j]), abs(cz - pz[j]))
        d1 = max(abs(cr - px[j + 1]), abs(cz - pz[j + 1]))
        d2 = max(abs(cr - px[j + 2]), abs(cz - pz[j + 2]))
        d3 = max(abs(cr - px[j + 3]), abs(cz - pz[j + 3]))
        b0 = d0 if d0 < b0 else b0
        b1 = d1 if d1 < b1 else b1
        b2 = d2 if d2 < b2 else b2
        b3 = d3 if d3 < b3 else b3
        j += 4
    while j < n:
        d0 = max(abs(cr - px[j]), abs(cz - pz[j]))
        b0 = d0 if d0 < b0 else b0
        j += 1
    best = min(min(b0, b1), min(b2, b3))
    if wall:
        best = min(best, max(cr, 0.0))
    return best


@_jit
def _distances(px, pz, wall, cr, cz):
    """:meth:`Obstacles.distance` of the centres ``(cr, cz)``."""
    out = np.empty(len(cr))
    for i in range(len(cr)):
        out[i] = _distance(px, pz, len(px), cr[i], cz[i], wall)
    return out


@_jit
def _pattern_search(px, pz, wall, start_r, start_z, step, tol, max_iter, directions, shells):
    """:func:`pattern_search` on the obstacle points ``(px, pz)``: ``(rho, z, half_edge)``."""
    return _search(_blocks(px, pz), wall, start_r, start_z, step, tol, max_iter, directions, shells, _work(len(px)))


@_jit
def _work(n):
    """The buffer of :func:`_search` for ``n`` obstacle points."""
    return np.empty((WORK_ROWS, n))


@_jit
def _bin(r, z, ar, az, lo, width):
    """The side and bin of the point ``(r, z)`` in a shell around ``(ar, az)`` whose bins start at ``lo`` and are
    ``width`` wide, and its Chebyshev distance ``key`` from ``(ar, az)``: ``(side * BINS + bin, key)``."""
    x, y = r - ar, z - az
    ax, ay = abs(x), abs(y)
    if ax >= ay:
        side, key = (0 if x >= 0 else 1), ax
    else:
        side, key = (2 if y >= 0 else 3), ay
    b = int((key - lo) / width) if width > 0 else 0
    return side * BINS + min(max(b, 0), BINS - 1), key


@_jit
def _sort_shell(src_r, src_z, m, ar, az, lo, width, dst_r, dst_z, starts, floor):
    """Sort the ``m`` shell points ``src`` into ``dst`` by side of the anchor ``(ar, az)`` (right, left, top,
    bottom: where their Chebyshev distance ``key`` is reached) then by bin of ``key``; ``starts`` gets the bins'
    offsets (``4 BINS + 1``), ``floor`` for each bin the least ``key`` of it and of the side's later bins."""
    starts[:] = 0
    floor[:] = np.inf
    for j in range(m):
        b, key = _bin(src_r[j], src_z[j], ar, az, lo, width)
        starts[b + 1] += 1
        floor[b] = min(floor[b], key)
    for b in range(4 * BINS):
        starts[b + 1] += starts[b]
    for side in range(4):
        for b in range(side * BINS + BINS - 2, side * BINS - 1, -1):
            floor[b] = min(floor[b], floor[b + 1])
    fill = starts[:-1].copy()
    for j in range(m):
        b, _ = _bin(src_r[j], src_z[j], ar, az, lo, width)
        dst_r[fill[b]], dst_z[fill[b]] = src_r[j], src_z[j]
        fill[b] += 1


@_jit
def _probe(loc_r, loc_z, starts, floor, qr, qz, ar, az, v, bound, slack):
    """The least of ``v`` and the Chebyshev distance from ``(qr, qz)`` to the sorted shell (:func:`_sort_shell`
    around ``(ar, az)``), or a value ``<= bound`` as soon as one is found.

    A point of the right side (``key = pr - ar``) is at least ``key - (qr - ar)`` from the probe, and likewise for
    the other sides; a side's bins are scanned while that bound (``floor``, less ``slack`` for the round-off) can
    still beat ``v``, nearest side first.  The points skipped cannot be the minimum, so the value is the minimum over
    the whole shell: the same float."""
    sr, sz = qr - ar, qz - az
    reach0, reach1, reach2, reach3 = sr, -sr, sz, -sz
    done = 0
    for _ in range(4):  # the sides in increasing order of their bound
        side, least = -1, np.inf
        for s in range(4):
            if done & (1 << s):
                continue
            reach = reach0 if s == 0 else (reach1 if s == 1 else (reach2 if s == 2 else reach3))
            lower = floor[s * BINS] - reach
            if side < 0 or lower < least:
                side, least = s, lower
        done |= 1 << side
        reach = reach0 if side == 0 else (reach1 if side == 1 else (reach2 if side == 2 else reach3))
        for b in range(side * BINS, side * BINS + BINS):
            if floor[b] - reach - slack > v:
                break
            for j in range(starts[b], starts[b + 1]):
                d = max(abs(qr - loc_r[j]), abs(qz - loc_z[j]))
                v = d if d < v else v
            if v <= bound:
                return v
    return v


@_jit
def _search(blocks, wall, start_r, start_z, step, tol, max_iter, directions, shells, work):
    """:func:`_pattern_search` on the points of ``blocks`` (:func:`_blocks`), with its shell in the rows of ``work``
    (:func:`_work`, overwritten: a search writes them before it reads them, so several searches can share one).

    The reference cuts its shells from a window (fewer points to read than the whole set); here the runs' boxes
    play that part, and the shells are the reference's all the same."""
    cut_r, cut_z, loc_r, loc_z = work[0], work[1], work[2], work[3]
    starts = np.empty(4 * BINS + 1, np.int64)
    floor = np.empty(4 * BINS)
    cr, cz = start_r, start_z
    value = _block_distance(blocks, cr, cz, wall)
    have_local, slack = False, 0.0
    anchor_r, anchor_z, built = cr, cz, 0.0
    k_dir = directions.shape[0]
    for _ in range(max_iter):
        if step < tol:
            break
        if not have_local or max(abs(cr - anchor_r), abs(cz - anchor_z)) + step > built:
            anchor_r, anchor_z, built = cr, cz, shells.valid * step
            lo, hi = value - shells.margin, value + shells.reach * step
            m_loc = _block_cut(blocks, cr, cz, lo, hi, cut_r, cut_z)
            _sort_shell(cut_r, cut_z, m_loc, cr, cz, lo, (hi - lo) / BINS, loc_r, loc_z, starts, floor)
            # Round-off of the bounds: a few units in the last place of the largest coordinate involved.
            slack = ROUNDING * (abs(cr) + abs(cz) + abs(hi) + 2 * step + 1.0)
            have_local = True
        # The reference takes the first probe of largest distance and moves there if that distance exceeds
        # value.  A probe with a point within max(value, best so far) can neither be that probe nor make the move,
        # so its scan stops there; the probe that is taken is scanned whole, so its distance is the reference's.
        best_v, best_r, best_z = -np.inf, 0.0, 0.0
        for k in range(k_dir):
            qr = cr + step * directions[k, 0]
            qz = cz + step * directions[k, 1]
            bound = max(value, best_v)
            v = min(np.inf, max(qr, 0.0)) if wall else np.inf
            if v <= bound:
                continue
            v = _probe(loc_r, loc_z, starts, floor, qr, qz, anchor_r, anchor_z, v, bound, slack)
            if v > bound:
                best_v, best_r, best_z = v, qr, qz
        if best_v > value and step < value:
            cr, cz, value = best_r, best_z, best_v
        else:
            step /= 2.0
    return cr, cz, value


@_jit
def _pattern_search_many(px, pz, wall, centers, step, tol, max_iter, directions, shells):
    """:func:`_pattern_search` from each row of ``centers`` (overwritten by the results): the half-edges."""
    values = np.empty(len(centers))
    work, blocks = _work(len(px)), _blocks(px, pz)
    for i in range(len(centers)):
        centers[i, 0], centers[i, 1], values[i] = _search(blocks, wall, centers[i, 0], centers[i, 1], step, tol,
                                                          max_iter, directions, shells, work)
    return values


@_jit
def _chessboard_distance(mask):
    """:func:`chessboard_distance`: two raster passes of the 8-neighbour distance transform (the grid's outside
    counts as blocked)."""
    rows, cols = mask.shape
    big = rows + cols + 2
    dist = np.zeros((rows, cols), dtype=np.int64)
    for i in range(rows):
        for j in range(cols):
            if not mask[i, j]:
                continue
            d = big
            if i == 0 or j == 0 or i == rows - 1 or j == cols - 1:
                d = 1
            if i > 0:
                d = min(d, dist[i - 1, j] + 1)
                if j > 0:
                    d = min(d, dist[i - 1, j - 1] + 1)
                if j < cols - 1:
                    d = min(d, dist[i - 1, j + 1] + 1)
            if j > 0:
                d = min(d, dist[i, j - 1] + 1)
            dist[i, j] = d
    for i in range(rows - 1, -1, -1):
        for j in range(cols - 1, -1, -1):
            d = dist[i, j]
            if d == 0:
                continue
            if i < rows - 1:
                d = min(d, dist[i + 1, j] + 1)
                if j > 0:
                    d = min(d, dist[i + 1, j - 1] + 1)
                if j < cols - 1:
                    d = min(d, dist[i + 1, j + 1] + 1)
            if j < cols - 1:
                d = min(d, dist[i, j + 1] + 1)
            dist[i, j] = d
    return dist


@_jit
def _grid_candidates(mask, slack, most, apart):
    """:func:`grid_candidates`: ``(rows, cols, dists)`` of the chosen local maxima of the chessboard distance, best
    first (ties by row, then column), each more than ``apart`` nodes from those chosen before, at most ``most``."""
    dist = _chessboard_distance(mask)
    rows, cols = mask.shape
    best = 0
    for i in range(rows):
        for j in range(cols):
            best = max(best, dist[i, j])
    out_r, out_c, out_d = np.empty(most, np.int64), np.empty(most, np.int64), np.empty(most, np.int64)
    m = 0
    level = best
    while level >= best - slack and level > 0 and m < most:
        for i in range(rows):
            for j in range(cols):
                if dist[i, j] != level or not mask[i, j]:
                    continue
                peak = True  # dist equals the largest over its 3 x 3 neighbourhood inside the grid
                for a in range(max(i - 1, 0), min(i + 2, rows)):
                    for b in range(max(j - 1, 0), min(j + 2, cols)):
                        if dist[a, b] > level:
                            peak = False
                if not peak:
                    continue
                far = True
                for k in range(m):
                    if max(abs(i - out_r[k]), abs(j - out_c[k])) <= apart:
                        far = False
                        break
                if far and m < most:
                    out_r[m], out_c[m], out_d[m] = i, j, level
                    m += 1
        level -= 1
    return out_r[:m].copy(), out_c[:m].copy(), out_d[:m].copy()


def pattern_search(obstacles, start_r: float, start_z: float, step: float, tol: float,
                   max_iter: int) -> tuple[float, float, float]:
    """:func:`orthorobots.analysis.squares.pattern_search` from ``(start_r, start_z)``: ``(rho, z, half_edge)``."""
    return _pattern_search(obstacles.xs, obstacles.zs, obstacles.wall, float(start_r), float(start_z), float(step),
                           float(tol), int(max_iter), _DIRECTIONS, SHELLS)


def pattern_search_many(obstacles, centers: np.ndarray, step: float, tol: float,
                        max_iter: int) -> tuple[np.ndarray, np.ndarray]:
    """:func:`orthorobots.analysis.squares.pattern_search_many`: :func:`pattern_search` from each row of ``centers``
    (``(k, 2)``, overwritten by the results), and the half-edges."""
    values = _pattern_search_many(obstacles.xs, obstacles.zs, obstacles.wall, centers, float(step), float(tol),
                                  int(max_iter), _DIRECTIONS, SHELLS)
    return centers, values


def distance(obstacles, centers: np.ndarray) -> np.ndarray:
    """:meth:`orthorobots.analysis.squares.Obstacles.distance` of the ``(k, 2)`` ``centers``."""
    return _distances(obstacles.xs, obstacles.zs, obstacles.wall, np.ascontiguousarray(centers[:, 0]),
                      np.ascontiguousarray(centers[:, 1]))


def chessboard_distance(mask) -> np.ndarray:
    """:func:`orthorobots.analysis.squares.chessboard_distance`: two raster passes of the 8-neighbour distance
    transform (the grid's outside counts as blocked)."""
    return _chessboard_distance(np.ascontiguousarray(mask, dtype=bool))


def grid_candidates(mask, slack: float, most: int) -> list[tuple[int, int, int]]:
    """:func:`orthorobots.analysis.squares.grid_candidates`: the chosen local maxima of the chessboard distance,
    best first (ties by row, then column), as ``(row, column, distance)``."""
    rows, cols, dists = _grid_candidates(np.ascontiguousarray(mask, dtype=bool), float(slack), int(most),
                                         int(CANDIDATE_APART))
    return [(int(r), int(c), int(d)) for r, c, d in zip(rows, cols, dists, strict=True)]
