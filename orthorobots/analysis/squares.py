"""Largest axis-aligned squares among obstacles: pure geometry on arrays, no kinematics.

The half-edge of the largest square centred at ``c`` that avoids a set of obstacle points is the Chebyshev
(infinity-norm) distance from ``c`` to the nearest obstacle (the paper's eq. 2-3).  These helpers compute it with a
KD-tree in the infinity norm, find candidate centres on a grid with a chessboard distance transform, and refine them
with a pattern search (or the paper's Hooke-Jeeves scheme).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from orthorobots import engine
from orthorobots.robot._rows import linspace, unit_steps

__all__ = ["Obstacles", "Square", "chessboard_distance", "grid_candidates", "hooke_jeeves", "pattern_search",
           "pattern_search_many"]

#: Grid candidates are more than this many nodes apart (Chebyshev) from the better ones chosen before them.
CANDIDATE_APART = 2
#: The compass search's shells (see :func:`pattern_search` and :class:`_Window`), in steps ``s`` of the search around
#: a centre of free half-edge ``v``: a shell holds the obstacles from ``v - SHELL_MARGIN`` to ``v + SHELL_REACH s``
#: and serves probes within ``SHELL_VALID s`` of where it was cut; a window holds those within ``v + WINDOW_REACH s``
#: and serves centres within ``WINDOW_MOVED s`` of its anchor.
SHELL_MARGIN, SHELL_REACH, SHELL_VALID = 1e-12, 3.5, 1.5
WINDOW_REACH, WINDOW_MOVED = 12, 4
#: :func:`grid_candidates`' defaults: the slack (grid steps below the best) and the most candidates; and the most
#: iterations of a compass search (:func:`pattern_search`).
CANDIDATE_SLACK, CANDIDATE_MOST, SEARCH_ITERATIONS = 1.5, 8, 500


@dataclass(frozen=True)
class Square:
    """An axis-aligned square of the half-section.

    Attributes
    ----------
    center : tuple of float
        ``(rho, z)`` of the centre.
    edge : float
        Edge length (0 for an empty square).
    """

    center: tuple[float, float]
    edge: float

    @property
    def half(self) -> float:
        return self.edge / 2.0

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(rho_min, rho_max, z_min, z_max)``."""
        r, z = self.center
        return r - self.half, r + self.half, z - self.half, z + self.half

    def scaled(self, factor: float) -> Square:
        """The same square with lengths multiplied by ``factor``."""
        return Square(center=(self.center[0] * factor, self.center[1] * factor), edge=self.edge * factor)

    def summary(self, reach: float) -> dict:
        """JSON-ready ``{"edge", "center", "ratio"}``; ``center`` is None for an empty square, ``ratio`` is
        ``edge / reach``."""
        center = None if self.edge == 0 else [round(float(c), 12) for c in self.center]
        return {"edge": float(self.edge), "center": center, "ratio": float(self.edge / reach)}

    def contains(self, square: Square, tol: float = 0.0) -> bool:
        """True when ``square`` lies inside this one (within ``tol``)."""
        a, b = self.bounds, square.bounds
        return a[0] - tol <= b[0] and b[1] <= a[1] + tol and a[2] - tol <= b[2] and b[3] <= a[3] + tol

    def samples(self, n: int) -> np.ndarray:
        """``n x n`` points on a regular grid covering the closed square, edges included: ``(n*n, 2)`` (the points of
        ``np.meshgrid`` of the two ``np.linspace``, row by row)."""
        r0, r1, z0, z1 = self.bounds
        out = np.empty((n, n, 2))
        out[:, :, 0] = linspace(r0, r1, n)
        out[:, :, 1] = linspace(z0, z1, n)[:, None]
        return out.reshape(n * n, 2)

    def perimeter(self, n: int) -> np.ndarray:
        """``4 (n - 1)`` points evenly spread along the boundary: ``(m, 2)``."""
        r0, r1, z0, z1 = self.bounds
        t = unit_steps(n)
        k = len(t)
        out = np.empty((4, k, 2))
        out[0, :, 0], out[0, :, 1] = r0 + (r1 - r0) * t, z0
        out[1, :, 0], out[1, :, 1] = r1, z0 + (z1 - z0) * t
        out[2, :, 0], out[2, :, 1] = r1 - (r1 - r0) * t, z1
        out[3, :, 0], out[3, :, 1] = r0, z1 - (z1 - z0) * t
        return out.reshape(4 * k, 2)


class Obstacles:
    """Obstacle points in the half-section, plus the first axis ``rho = 0`` as a wall.

    Parameters
    ----------
    points : array_like, shape (n, 2), optional
        ``(rho, z)`` of the obstacles.
    wall : bool
        Treat the line ``rho = 0`` as an obstacle (squares stay in ``rho >= 0``).
    columns : tuple of numpy.ndarray, optional
        ``(rho, z)`` of the points as two arrays, instead of ``points`` or beside them (the compiled kernels read
        the columns, the numpy reference ``points``: each is built from the other on first use).
    """

    #: Queries of fewer centres times points than this are brute force; larger ones build a KD-tree once.
    BRUTE_FORCE = 1 << 18

    def __init__(self, points=None, wall: bool = True, columns: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        if points is None and columns is None:
            raise TypeError("Obstacles needs points or columns")
        if points is not None:  # seeds the cached properties below
            self.points = np.asarray(points, dtype=float).reshape(-1, 2)
        if columns is not None:
            self.xs, self.zs = (np.ascontiguousarray(c, dtype=float).ravel() for c in columns)
        self.wall = wall
        self._tree = None

    #: ``(n, 2)``: the points (built from the columns when only they were given).
    points = cached_property(lambda self: np.column_stack([self.xs, self.zs]))
    #: The obstacles' rho and z, contiguous (for the compiled kernels).
    xs = cached_property(lambda self: np.ascontiguousarray(self.points[:, 0]))
    zs = cached_property(lambda self: np.ascontiguousarray(self.points[:, 1]))

    def shell(self, center, inner: float, outer: float) -> Obstacles:
        """The obstacles at Chebyshev distance ``inner`` to ``outer`` from ``center`` (a cheaper set for a local
        search: when no obstacle is nearer than ``inner``, probes within ``(outer - inner) / 2`` of ``center`` have
        their nearest obstacle in this shell)."""
        center = np.asarray(center, dtype=float)
        d = np.maximum(np.abs(self.points[:, 0] - center[0]), np.abs(self.points[:, 1] - center[1]))
        return Obstacles(self.points[(d >= inner) & (d <= outer)], wall=self.wall)

    def distance(self, centers) -> np.ndarray:
        """Chebyshev distance from each centre to the nearest obstacle: the largest free half-edge."""
        centers = np.atleast_2d(np.asarray(centers, dtype=float))
        if engine.compiled():
            from orthorobots.analysis import _squares_kernels

            return _squares_kernels.distance(self, centers)
        out = np.full(len(centers), np.inf)
        if len(centers) * len(self.points) > self.BRUTE_FORCE:
            if self._tree is None:
                from scipy.spatial import cKDTree

                self._tree = cKDTree(self.points)
            out, _ = self._tree.query(centers, k=1, p=np.inf)
        elif len(self.points):
            dr = np.abs(centers[:, 0, None] - self.points[None, :, 0])
            dz = np.abs(centers[:, 1, None] - self.points[None, :, 1])
            out = np.maximum(dr, dz, out=dr).min(axis=1)
        if self.wall:
            out = np.minimum(out, np.maximum(centers[:, 0], 0.0))
        return out


def chessboard_distance(mask: np.ndarray) -> np.ndarray:
    """Chessboard distance from every ``True`` cell to the nearest ``False`` cell or to the outside of the grid (0 on
    ``False`` cells): ``scipy.ndimage.distance_transform_cdt(np.pad(mask, 1), metric="chessboard")[1:-1, 1:-1]``.

    A cell is at distance greater than ``k`` exactly when it survives ``k`` erosions by the 3 x 3 square, so the
    distance is one plus the number of erosions it survives (a few dozen array operations; no scipy import).
    """
    if engine.compiled():
        from orthorobots.analysis import _squares_kernels

        return _squares_kernels.chessboard_distance(mask)
    dist = np.zeros(mask.shape, dtype=np.int64)
    alive = np.asarray(mask, dtype=bool)
    while alive.any():
        dist += alive
        padded = np.pad(alive, 1)
        rows = padded[:-2] & padded[1:-1] & padded[2:]
        alive = rows[:, :-2] & rows[:, 1:-1] & rows[:, 2:]
    return dist


def _max3x3(values: np.ndarray) -> np.ndarray:
    """``scipy.ndimage.maximum_filter(values, size=3)`` for values >= 0 (its default border mode, reflect, takes the
    maximum over the neighbours inside the grid, as padding with zeros does here)."""
    padded = np.pad(values, 1)
    rows = np.maximum(np.maximum(padded[:-2], padded[1:-1]), padded[2:])
    return np.maximum(np.maximum(rows[:, :-2], rows[:, 1:-1]), rows[:, 2:])


def grid_candidates(mask: np.ndarray, slack: float = CANDIDATE_SLACK,
                    most: int = CANDIDATE_MOST) -> list[tuple[int, int, int]]:
    """Grid nodes that may be centres of the largest square of ``True`` cells.

    The chessboard distance transform gives every free node its distance to the nearest blocked node; nodes within
    ``slack`` steps of the best that are local maxima are returned, best first (at most ``most``).

    Returns
    -------
    list of (row, column, distance)
        ``distance`` in grid steps.
    """
    if not mask.any():
        return []
    if engine.compiled():
        from orthorobots.analysis import _squares_kernels

        return _squares_kernels.grid_candidates(mask, slack, most)
    dist = chessboard_distance(mask).astype(float)
    best = dist.max()
    peaks = (dist == _max3x3(dist)) & (dist >= best - slack) & mask
    rows, cols = np.nonzero(peaks)
    order = np.lexsort((cols, rows, -dist[rows, cols]))
    chosen: list[tuple[int, int, int]] = []
    for i in order:
        node = (int(rows[i]), int(cols[i]), int(dist[rows[i], cols[i]]))
        if all(max(abs(node[0] - a), abs(node[1] - b)) > CANDIDATE_APART for a, b, _ in chosen):
            chosen.append(node)
        if len(chosen) == most:
            break
    return chosen


#: Sixteen compass directions (every 22.5 degrees), scaled to unit Chebyshev length.
_ANGLES = np.arange(16) * np.pi / 8
_DIRECTIONS = np.column_stack([np.cos(_ANGLES), np.sin(_ANGLES)])
_DIRECTIONS /= np.abs(_DIRECTIONS).max(axis=1, keepdims=True)
_DIRECTIONS[np.abs(_DIRECTIONS) < 1e-15] = 0.0


class _Window:
    """The obstacles near a moving search, cut from the whole set once and again only when the search has moved.

    Cut around an anchor ``a`` (free half-edge ``v_a``, step ``s``) to Chebyshev distance ``v_a + 12 s``
    (:data:`WINDOW_REACH`), the window holds every obstacle of every shell :func:`pattern_search` builds while its
    centre stays within ``4 s`` of ``a`` (:data:`WINDOW_MOVED`; steps only shrink; a centre ``c`` there has
    ``v_c <= v_a + 4 s`` and a shell reaches ``v_c + 3.5 s`` from it, which is within ``v_a + 11.5 s`` of ``a``).
    So the searches give exactly the results of shells cut from the whole set, at the cost of the window's points."""

    def __init__(self, obstacles: Obstacles) -> None:
        self.obstacles = obstacles
        self.anchor, self.step, self.subset = None, 0.0, obstacles

    def near(self, center: np.ndarray, value: float, step: float) -> Obstacles:
        if self.anchor is None or np.abs(center - self.anchor).max() > WINDOW_MOVED * self.step:
            self.anchor, self.step = np.array(center, dtype=float), float(step)
            self.subset = self.obstacles.shell(center, -np.inf, value + WINDOW_REACH * step)
        return self.subset


def pattern_search(obstacles: Obstacles, start, step: float, tol: float,
                   max_iter: int = SEARCH_ITERATIONS) -> tuple[np.ndarray, float]:
    """Maximise the free half-edge ``obstacles.distance(c)`` over centres ``c`` by a compass search in sixteen
    directions, halving the step when no direction improves.

    A move is accepted only if it is shorter than the current half-edge, so the centre never leaves the free
    region it starts in (the square around it is free, and the new centre lies inside that square).  Probes are
    measured against the obstacles at distance ``d`` to ``d + 3 step`` from an anchor at distance ``d`` from all
    obstacles, which contain the nearest obstacle of every probe within ``step`` of the anchor (the distance is
    1-Lipschitz in the infinity norm); the shell is rebuilt when the centre or the step changes.

    Returns
    -------
    center : numpy.ndarray, shape (2,)
    half_edge : float
    """
    if engine.compiled():
        from orthorobots.analysis import _squares_kernels

        r, z, value = _squares_kernels.pattern_search(obstacles, *np.asarray(start, float), step, tol, max_iter)
        return np.array([r, z]), float(value)
    center = np.asarray(start, dtype=float)
    value = float(obstacles.distance(center[None])[0])
    local, anchor, built_step = None, center, 0.0
    window = _Window(obstacles)
    for _ in range(max_iter):
        if step < tol:
            break
        if local is None or np.abs(center - anchor).max() + step > built_step:
            anchor, built_step = center, SHELL_VALID * step  # valid for probes within 1.5 step of the anchor
            local = window.near(center, value, step).shell(center, value - SHELL_MARGIN, value + SHELL_REACH * step)
        probes = center + step * _DIRECTIONS
        values = local.distance(probes)
        k = int(np.argmax(values))
        if values[k] > value and step < value:
            center, value = probes[k], float(values[k])
        else:
            step /= 2.0
    return center, value


def pattern_search_many(obstacles: Obstacles, starts, step: float, tol: float,
                        max_iter: int = SEARCH_ITERATIONS) -> tuple[np.ndarray, np.ndarray]:
    """:func:`pattern_search` from several starts at once: the same moves, step halvings and shells for each start,
    with the probes of every start that is still searching measured in one array operation per iteration.

    Returns
    -------
    centers : numpy.ndarray, shape (k, 2)
    half_edges : numpy.ndarray, shape (k,)
    """
    centers = np.array(starts, dtype=float).reshape(-1, 2)
    k = len(centers)
    if engine.compiled():
        from orthorobots.analysis import _squares_kernels

        return _squares_kernels.pattern_search_many(obstacles, centers, step, tol, max_iter)
    values = obstacles.distance(centers) if k else np.empty(0)
    steps = np.full(k, float(step))
    anchors, built = centers.copy(), np.full(k, -np.inf)  # -inf: no shell yet
    windows = [_Window(obstacles) for _ in range(k)]
    local = np.full((k, 1, 2), np.inf)  # every start's shell, padded with points at infinity
    for _ in range(max_iter):
        active = np.flatnonzero(steps >= tol)
        if not len(active):
            break
        stale = active[np.maximum(np.abs(centers[active, 0] - anchors[active, 0]),
                                  np.abs(centers[active, 1] - anchors[active, 1])) + steps[active] > built[active]]
        for i in stale:
            anchors[i], built[i] = centers[i], SHELL_VALID * steps[i]
            near = windows[i].near(centers[i], values[i], steps[i])
            shell = near.shell(centers[i], values[i] - SHELL_MARGIN, values[i] + SHELL_REACH * steps[i]).points
            if len(shell) > local.shape[1]:
                local = np.concatenate([local, np.full((k, len(shell) - local.shape[1], 2), np.inf)], axis=1)
            local[i] = np.inf
            local[i, :len(shell)] = shell
        here = local[active]
        probes = centers[active, None, :] + steps[active, None, None] * _DIRECTIONS[None, :, :]  # (a, 16, 2)
        dr = np.abs(probes[:, :, None, 0] - here[:, None, :, 0])
        dz = np.abs(probes[:, :, None, 1] - here[:, None, :, 1])
        dist = np.maximum(dr, dz, out=dr).min(axis=2)  # (a, 16); inf where a shell is empty
        if obstacles.wall:
            dist = np.minimum(dist, np.maximum(probes[:, :, 0], 0.0))
        best = np.argmax(dist, axis=1)
        gain = dist[np.arange(len(active)), best]
        move = (gain > values[active]) & (steps[active] < values[active])
        moved = active[move]
        centers[moved] = probes[np.flatnonzero(move), best[move]]
        values[moved] = gain[move]
        steps[active[~move]] /= 2.0
    return centers, values


def hooke_jeeves(objective: Callable[[np.ndarray], float], start, step: float, tol: float,
                 max_iter: int = 2000) -> tuple[np.ndarray, float]:
    """Maximise ``objective`` by Hooke and Jeeves' pattern search (exploratory moves, then pattern moves).

    Parameters
    ----------
    objective : callable
        ``f(x) -> float`` for ``x`` of shape ``(2,)``.
    start : array_like
    step : float
        Initial exploratory step.
    tol : float
        Stop when the step is below ``tol``.

    Returns
    -------
    x : numpy.ndarray
    value : float

    References
    ----------
    R. Hooke and T. A. Jeeves, "Direct search solution of numerical and statistical problems", J. ACM 8 (1961).
    """

    def explore(base: np.ndarray, value: float, h: float) -> tuple[np.ndarray, float]:
        x = base.copy()
        for i in range(len(x)):
            for sign in (1.0, -1.0):
                trial = x.copy()
                trial[i] += sign * h
                f = objective(trial)
                if f > value:
                    x, value = trial, f
                    break
        return x, value

    base = np.asarray(start, dtype=float)
    best = objective(base)
    evaluations = 0
    while step >= tol and evaluations < max_iter:
        evaluations += 1
        x, value = explore(base, best, step)
        if value > best:
            while evaluations < max_iter:  # pattern moves along the improving direction
                evaluations += 1
                pattern = x + (x - base)
                base, best = x, value
                x, value = explore(pattern, objective(pattern), step)
                if value <= best:
                    break
        else:
            step /= 2.0
    return base, float(best)
