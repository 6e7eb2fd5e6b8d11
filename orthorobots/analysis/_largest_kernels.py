"""Compiled kernels (numba) of :mod:`orthorobots.analysis.rdw`: :func:`orthorobots.analysis.rdw._largest` (the grid
candidates, their coarse compass searches and the polish of the promising ones on the fine obstacles, in one call),
the singular mask, the coarse singular set and the densified level curves.

The numpy function is the truth: this kernel runs the reference's steps in its order with the kernels of
:mod:`orthorobots.analysis._squares_kernels` (which equal the reference's searches), so it gives exactly the
reference's square (``tests/test_largest_kernels.py`` compares both).  What it saves is the Python between the steps:
one call per square instead of a dozen, and one index and shell buffer per obstacle set instead of one per search.
Imported only by :mod:`orthorobots.analysis.rdw`, when the numba engine runs.
"""

from __future__ import annotations

import numba
import numpy as np

from orthorobots.analysis._squares_kernels import (
    _DIRECTIONS,
    CANDIDATE_APART,
    SHELLS,
    _blocks,
    _grid_candidates,
    _search,
    _work,
)
from orthorobots.analysis.squares import CANDIDATE_MOST, CANDIDATE_SLACK, SEARCH_ITERATIONS, Obstacles, Square
from orthorobots.engine import JIT_OPTIONS

__all__ = ["coarse_points", "largest", "level_obstacles", "singular_mask"]

#: The kernel files compiled into this one, each with the start of its SHA-256: numba's on-disk cache watches
#: only this file, so an edit of one of them must change this line too, which recompiles this file's kernels
#: (``tests/test_imports.py`` checks the digests).
COMPILED_IN = {"_squares_kernels.py": "b75ae43f52b56ab6"}
_jit = numba.njit(**JIT_OPTIONS)


@_jit
def _largest(mask, rho, z, coarse_r, coarse_z, coarse_wall, fine_r, fine_z, fine_wall, h, coarse_gap, tol, edge_gain,
             slack, most, apart, max_iter, directions, shells):
    """``(rho, z, edge)`` of :func:`orthorobots.analysis.rdw._largest` (``edge`` 0 and a NaN centre when empty)."""
    rows, cols, _ = _grid_candidates(mask, slack, most, apart)
    k = len(rows)
    if k == 0:
        return np.nan, np.nan, 0.0
    centers = np.empty((k, 2))
    halves = np.empty(k)
    work, coarse = _work(len(coarse_r)), _blocks(coarse_r, coarse_z)
    coarse_tol = max(coarse_gap / 4, tol)
    for i in range(k):  # pattern_search_many: each start in turn, the same searches
        centers[i, 0], centers[i, 1], halves[i] = _search(coarse, coarse_wall, rho[cols[i]], z[rows[i]],
                                                          h, coarse_tol, max_iter, directions, shells, work)
    order = np.argsort(-halves, kind="mergesort")  # np.argsort(-halves, kind="stable")
    work, fine = _work(len(fine_r)), _blocks(fine_r, fine_z)
    polished = np.empty((k, 2))
    n_polished = 0
    best_r, best_z, best_edge = np.nan, np.nan, 0.0
    fine_step = max(coarse_gap, 2 * tol)
    for i in order:
        if halves[i] + coarse_gap < best_edge / 2.0:
            break
        near = False
        for j in range(n_polished):
            if max(abs(centers[i, 0] - polished[j, 0]), abs(centers[i, 1] - polished[j, 1])) <= tol / 4:
                near = True
                break
        if near:
            continue  # its coarse search ended where a polished candidate's did
        polished[n_polished, 0], polished[n_polished, 1] = centers[i, 0], centers[i, 1]
        n_polished += 1
        cr, cz, half = _search(fine, fine_wall, centers[i, 0], centers[i, 1], fine_step, tol, max_iter,
                               directions, shells, work)
        if 2 * half > best_edge + edge_gain:
            best_r, best_z, best_edge = cr, cz, 2 * half
    return best_r, best_z, best_edge


@_jit
def _densify(xs, zs, ends, step):
    """:func:`densify` of each polyline ``xs[a:b], zs[a:b]`` (``ends``: their ``b``), concatenated."""
    total, start = 0, 0
    for b in ends:  # the number of points: sum over the segments of ceil(size / step) (at least 1), plus the last
        for i in range(start, b - 1):
            total += max(int(np.ceil(max(abs(xs[i + 1] - xs[i]), abs(zs[i + 1] - zs[i])) / step)), 1)
        total += 1 if b > start else 0
        start = b
    out = np.empty((total, 2))
    m, start = 0, 0
    for b in ends:
        for i in range(start, b - 1):
            dr, dz = xs[i + 1] - xs[i], zs[i + 1] - zs[i]
            n = max(int(np.ceil(max(abs(dr), abs(dz)) / step)), 1)
            for k in range(n):
                t = k / n
                out[m, 0], out[m, 1] = xs[i] + dr * t, zs[i] + dz * t
                m += 1
        if b > start:
            out[m, 0], out[m, 1] = xs[b - 1], zs[b - 1]
            m += 1
        start = b
    return out


@_jit
def _singular_mask(rho, z, rho0, z0, h, nz, nr):
    """:func:`singular_mask` on the points ``(rho, z)`` and the grid ``(rho0, z0, h, nz, nr)``."""
    mask = np.zeros((nz, nr), dtype=np.bool_)
    for k in range(len(rho)):
        col = np.rint((rho[k] - rho0) / h)
        row = np.rint((z[k] - z0) / h)
        if col >= 0 and col < nr and row >= 0 and row < nz:
            mask[int(row), int(col)] = True
    return mask


@_jit
def _coarse_points(rho, z, branch, k):
    """:func:`coarse_points`: the mask, then the kept points."""
    n = len(branch)
    keep = np.zeros(n, dtype=np.bool_)
    start = 0
    for i in range(n):
        if i > 0 and branch[i] != branch[i - 1]:
            start = i
            keep[i - 1] = True
        if (i - start) % k == 0:
            keep[i] = True
    if n:
        keep[n - 1] = True
    out = np.empty((np.count_nonzero(keep), 2))
    m = 0
    for i in range(n):
        if keep[i]:
            out[m, 0], out[m, 1] = rho[i], z[i]
            m += 1
    return out


def largest(mask: np.ndarray, section, coarse, fine, coarse_gap: float, tol: float, edge_gain: float) -> Square | None:
    """:func:`orthorobots.analysis.rdw._largest` on the grid of ``section`` whose free nodes are ``mask``, with the
    :class:`~orthorobots.analysis.squares.Obstacles` ``coarse`` and ``fine``: the square, None when there is none.
    The candidates are :func:`~orthorobots.analysis.squares.grid_candidates`' with its defaults, and the searches
    :func:`~orthorobots.analysis.squares.pattern_search`'s."""
    r, z, edge = _largest(np.ascontiguousarray(mask, dtype=bool), np.ascontiguousarray(section.rho, dtype=float),
                          np.ascontiguousarray(section.z, dtype=float), coarse.xs, coarse.zs, coarse.wall, fine.xs,
                          fine.zs, fine.wall, float(section.spacing), float(coarse_gap), float(tol), float(edge_gain),
                          float(CANDIDATE_SLACK), int(CANDIDATE_MOST), int(CANDIDATE_APART), int(SEARCH_ITERATIONS),
                          _DIRECTIONS, SHELLS)
    return Square(center=(float(r), float(z)), edge=float(edge)) if edge > 0 else None


@_jit
def _level_obstacles(xs, zs, ends, coarse, rho, z, coarse_step, fine_step):
    """The columns of the coarse and fine obstacles of :func:`orthorobots.analysis.rdw.rdw_global`: ``coarse``
    then the level curves densified to ``coarse_step``; ``(rho, z)`` then the curves densified to ``fine_step``."""
    extra = _densify(xs, zs, ends, coarse_step)
    coarse_r, coarse_z = np.empty(len(coarse) + len(extra)), np.empty(len(coarse) + len(extra))
    coarse_r[:len(coarse)], coarse_z[:len(coarse)] = coarse[:, 0], coarse[:, 1]
    coarse_r[len(coarse):], coarse_z[len(coarse):] = extra[:, 0], extra[:, 1]
    extra = _densify(xs, zs, ends, fine_step)
    fine_r, fine_z = np.empty(len(rho) + len(extra)), np.empty(len(rho) + len(extra))
    fine_r[:len(rho)], fine_z[:len(rho)] = rho, z
    fine_r[len(rho):], fine_z[len(rho):] = extra[:, 0], extra[:, 1]
    return coarse_r, coarse_z, fine_r, fine_z


def level_obstacles(lines: list[np.ndarray], coarse: np.ndarray, singular,
                    spacing: float) -> tuple[Obstacles, Obstacles]:
    """The coarse and fine obstacles of :func:`orthorobots.analysis.rdw.rdw_global` in one call: the points
    ``coarse`` (``(n, 2)``) then those of :func:`orthorobots.analysis.rdw.densify` of every polyline of ``lines`` at
    ``spacing / 4``; the points of ``singular`` then the polylines' at ``spacing / 16``."""
    points = np.concatenate(lines) if lines else np.empty((0, 2))
    ends = np.cumsum(np.array([len(line) for line in lines], dtype=np.int64))
    coarse_r, coarse_z, fine_r, fine_z = _level_obstacles(
        np.ascontiguousarray(points[:, 0]), np.ascontiguousarray(points[:, 1]), ends,
        np.ascontiguousarray(coarse, dtype=float).reshape(-1, 2), np.ascontiguousarray(singular.rho, dtype=float),
        np.ascontiguousarray(singular.z, dtype=float), float(spacing / 4), float(spacing / 16))
    return Obstacles(columns=(coarse_r, coarse_z)), Obstacles(columns=(fine_r, fine_z))



def singular_mask(section, singular) -> np.ndarray:
    """:func:`orthorobots.analysis.rdw._singular_mask`: the grid nodes whose cell holds a singular point."""
    rho, z = np.ascontiguousarray(singular.rho, dtype=float), np.ascontiguousarray(singular.z, dtype=float)
    return _singular_mask(rho, z, float(section.rho[0]), float(section.z[0]), float(section.spacing), len(section.z),
                          len(section.rho))


def coarse_points(rho, z, branch, k: int) -> np.ndarray:
    """The points of :func:`orthorobots.analysis.rdw._coarse_singular` for sorted labels, ``(m, 2)``: every
    ``k``-th point of each branch's run and its last point."""
    return _coarse_points(np.ascontiguousarray(rho, dtype=float), np.ascontiguousarray(z, dtype=float),
                          np.ascontiguousarray(branch), int(k))
