"""The regular workspace (largest singularity-free square) and the RDW (largest square with ``k^-1 > kmin``).

Two methods:

``"paper"``
    Steps 1-5 of Zein, Wenger and Chablat, section III: the initial centre M0 is the middle of the longest
    singularity-free segment of the ``z = 0`` axis inside the workspace; the Chebyshev distance to the singular points
    is maximised by Hooke-Jeeves; the RDW is grown in scan steps inside the regular square, its centre re-optimised.

``"global"``
    The largest square over the whole half-section.  The free region is rasterised on the section grid, every local
    optimum of the chessboard distance transform within 1.5 grid steps of the best is a candidate, and each is refined
    by a compass search on the exact distance to the obstacles (singular curve points, the level curve
    ``k^-1 = kmin`` traced by marching squares on the grid, and the axis ``rho = 0``).  A basin whose optimum is at
    least one grid step better than the grid suggests cannot be missed, so the result is global up to the
    discretisation; its accuracy is measured by the convergence study (see the README).
"""

from __future__ import annotations

import contourpy
import contourpy.chunk
import numpy as np

from orthorobots import engine
from orthorobots._tolerances import TINY
from orthorobots.analysis.section import HalfSection, point_extremes
from orthorobots.analysis.singular import SingularCurves
from orthorobots.analysis.squares import (
    Obstacles,
    Square,
    grid_candidates,
    hooke_jeeves,
    pattern_search,
    pattern_search_many,
)

__all__ = ["EMPTY", "METHODS", "POLISH_MARGIN", "conservative_regular", "densify", "kinv_level_curve", "polish_rdw",
           "rdw_global", "rdw_paper", "regular_global", "regular_paper", "z_axis_segment"]

METHODS = ("global", "paper")
EMPTY = Square(center=(float("nan"), float("nan")), edge=0.0)
#: Margin in k^-1 kept by the conservative polish of the global RDW (every sampled point has k^-1 > kmin + margin).
POLISH_MARGIN = 1e-4
#: The polish samples a square at ``4 (POLISH_PERIMETER - 1)`` points of its boundary and ``POLISH_SAMPLES``
#: squared points of a grid over it.
POLISH_PERIMETER, POLISH_SAMPLES = 97, 9
#: A refined candidate replaces the best square only when its edge is longer by more than this (ties keep the first).
EDGE_GAIN = 1e-12
#: A point of a singular curve with ``|z|`` below this (relative to rho_max) lies on the axis ``z = 0``.
ON_AXIS = 1e-12


def _singular_mask(section: HalfSection, singular: SingularCurves) -> np.ndarray:
    """Grid nodes whose cell holds a singular point."""
    if engine.compiled():
        from orthorobots.analysis import _largest_kernels

        return _largest_kernels.singular_mask(section, singular)
    h = section.spacing
    col = np.rint((singular.rho - section.rho[0]) / h).astype(int)
    row = np.rint((singular.z - section.z[0]) / h).astype(int)
    ok = (col >= 0) & (col < len(section.rho)) & (row >= 0) & (row < len(section.z))
    mask = np.zeros(section.count.shape, dtype=bool)
    mask[row[ok], col[ok]] = True
    return mask


def kinv_level_curve(section: HalfSection, kmin: float, field: np.ndarray | None = None) -> list[np.ndarray]:
    """Polylines of the level curve ``k^-1 = kmin`` of the section (marching squares on the grid); ``field``
    replaces ``section.kinv`` (e.g. the ``k^-1`` of one IK branch)."""
    field = section.kinv if field is None else field
    if field.dtype == np.float64 and np.isfinite(field).all():
        # contourpy.contour_generator's own generator and arguments for a grid with nothing to mask, built without
        # its masked-array checks, which cost more than the contour (tests/test_analysis.py holds the two equal).
        ny, nx = field.shape
        x, y = np.meshgrid(section.rho, section.z)
        y_chunk, x_chunk = contourpy.chunk.calc_chunk_sizes(None, None, None, ny, nx)
        generator = contourpy.SerialContourGenerator(
            x, y, np.ascontiguousarray(field), None, x_chunk_size=x_chunk, y_chunk_size=y_chunk,
            line_type=contourpy.LineType.Separate, fill_type=contourpy.SerialContourGenerator.default_fill_type,
            corner_mask=True, quad_as_tri=False, z_interp=contourpy.ZInterp.Linear)
    else:
        generator = contourpy.contour_generator(x=section.rho, y=section.z, z=field,
                                                line_type=contourpy.LineType.Separate)
    return list(generator.lines(kmin))


def densify(polyline: np.ndarray, step: float) -> np.ndarray:
    """Points along ``polyline`` (``(m, 2)``) no more than ``step`` apart, the vertices included."""
    polyline = np.asarray(polyline, dtype=float)
    if len(polyline) < 2:
        return polyline
    seg = np.diff(polyline, axis=0)
    size = np.maximum(np.abs(seg[:, 0]), np.abs(seg[:, 1]))
    n = np.maximum(np.ceil(size / step).astype(int), 1)
    reps = np.repeat(n, n)
    t = (np.arange(reps.size) - np.repeat(np.cumsum(n) - n, n)) / reps  # 0, 1/k, ..., (k-1)/k per segment
    start = np.repeat(polyline[:-1], n, axis=0)
    return np.concatenate([start + np.repeat(seg, n, axis=0) * t[:, None], polyline[-1:]])


def _points(lines: list[np.ndarray], step: float) -> np.ndarray:
    """The polylines as points at most ``step`` apart (the compiled engine builds them in
    :func:`orthorobots.analysis._largest_kernels.level_obstacles`)."""
    return np.concatenate([densify(line, step) for line in lines]) if lines else np.empty((0, 2))


def _coarse_singular(section: HalfSection, singular: SingularCurves) -> tuple[np.ndarray, float]:
    """Every k-th singular point along each traced branch (ends kept), about a quarter grid step apart."""
    k = max(1, int(section.spacing / 4 / max(singular.spacing, TINY)))
    branch = singular.branch
    n = len(branch)
    if n == 0:
        return singular.points, k * singular.spacing
    steps = np.diff(branch)
    if (steps < 0).any():  # labels out of order: a branch may come in several runs
        keep = np.zeros(n, dtype=bool)
        for b in np.unique(branch):
            idx = np.flatnonzero(branch == b)
            keep[idx[::k]] = True
            keep[idx[-1]] = True
        return singular.points[keep], k * singular.spacing
    # Sorted labels (as the tracers make them): each branch is one contiguous run.
    if engine.compiled():
        from orthorobots.analysis import _largest_kernels

        return _largest_kernels.coarse_points(singular.rho, singular.z, branch, k), k * singular.spacing
    new = np.flatnonzero(steps != 0) + 1
    starts = np.r_[0, new]
    run_start = np.repeat(starts, np.diff(np.r_[starts, n]))
    keep = (np.arange(n) - run_start) % k == 0
    keep[np.r_[new - 1, n - 1]] = True
    return singular.points[keep], k * singular.spacing


#: The last section and curves :func:`_blocked` saw, and what it computed from them (the regular workspace and the
#: RDW of one analysis share them).  One tuple, replaced whole: safe to read from several threads.
_last_blocked: tuple = (None, None, None)


def _blocked(section: HalfSection, singular: SingularCurves) -> tuple[np.ndarray, np.ndarray, float]:
    """``(singular mask, coarse singular points, their gap)`` of a section and its curves, computed once."""
    global _last_blocked
    seen_section, seen_singular, value = _last_blocked
    if seen_section is section and seen_singular is singular:
        return value
    value = (_singular_mask(section, singular), *_coarse_singular(section, singular))
    _last_blocked = (section, singular, value)
    return value


def _largest(mask: np.ndarray, section: HalfSection, coarse: Obstacles, fine: Obstacles, coarse_gap: float,
             tol: float) -> Square:
    """Refine every grid candidate on the coarse obstacle set, then polish the promising ones on the fine set.

    The coarse searches run together (:func:`~orthorobots.analysis.squares.pattern_search_many`) and stop at a quarter
    of the coarse set's gap (finer steps are the fine search's job).  A candidate is polished unless its coarse value is
    more than the gap below the best polished half-edge (the two distances differ by less than the gap), or its
    coarse search ended within a quarter of the tolerance of one already polished."""
    h = section.spacing
    if engine.compiled():  # the same steps in one compiled call
        from orthorobots.analysis import _largest_kernels

        return _largest_kernels.largest(mask, section, coarse, fine, coarse_gap, tol, EDGE_GAIN) or EMPTY
    candidates = grid_candidates(mask)
    if not candidates:
        return EMPTY
    starts = [(section.rho[col], section.z[row]) for row, col, _ in candidates]
    centers, halves = pattern_search_many(coarse, starts, h, max(coarse_gap / 4, tol))
    best, polished = EMPTY, []
    for i in np.argsort(-halves, kind="stable"):
        if halves[i] + coarse_gap < best.half:
            break
        if any(np.abs(centers[i] - c).max() <= tol / 4 for c in polished):
            continue  # its coarse search ended where a polished candidate's did
        polished.append(centers[i])
        center, half = pattern_search(fine, centers[i], max(coarse_gap, 2 * tol), tol)
        if 2 * half > best.edge + EDGE_GAIN:
            best = Square(center=(float(center[0]), float(center[1])), edge=float(2 * half))
    return best


def regular_global(section: HalfSection, singular: SingularCurves, tol: float) -> Square:
    """Largest singularity-free square inside the workspace, over the whole half-section."""
    singular_mask, coarse, gap = _blocked(section, singular)
    mask = (section.count > 0) & ~singular_mask & (section.rho[None, :] > 0)
    return _largest(mask, section, Obstacles(coarse), singular.obstacles, gap, tol)


def rdw_global(section: HalfSection, singular: SingularCurves, kmin: float, tol: float,
               field: np.ndarray | None = None) -> Square:
    """Largest singularity-free square whose points all have ``k^-1 > kmin``, over the whole half-section.

    ``field`` replaces the section's ``k^-1`` (largest over the IK solutions) by another field on the section grid,
    e.g. the ``k^-1`` of one IK branch (:mod:`orthorobots.analysis.posture`).
    """
    field = section.kinv if field is None else field
    singular_mask, coarse, gap = _blocked(section, singular)
    mask = (field > kmin) & ~singular_mask & (section.rho[None, :] > 0)
    if not mask.any():
        return EMPTY
    level = kinv_level_curve(section, kmin, field)
    if engine.compiled():  # the same obstacles in one compiled call
        from orthorobots.analysis import _largest_kernels

        coarse, fine = _largest_kernels.level_obstacles(level, coarse, singular, section.spacing)
    else:
        coarse = Obstacles(np.concatenate([coarse, _points(level, section.spacing / 4)]))
        level = _points(level, section.spacing / 16)  # the fine set as columns (no copy of the curves' points)
        fine = Obstacles(columns=(np.concatenate([singular.rho, level[:, 0]]),
                                  np.concatenate([singular.z, level[:, 1]])))
    return _largest(mask, section, coarse, fine, max(gap, section.spacing / 4), tol)


# -- the paper's Steps 1-5 -----------------------------------------------------------------------------------------
def _workspace_of(section: HalfSection, workspace):
    if workspace is not None:
        return workspace
    from orthorobots.analysis.workspace import DHWorkspace

    return DHWorkspace(section.design, "closed-form")


def _count_changes(workspace, rho_max: float, samples: int = 2049, rounds: int = 8) -> list[float]:
    """Values of rho where the number of IK solutions of ``(rho, 0)`` changes, located to ~1e-13 rho_max.

    Each round splits every bracket into 16 and keeps the first piece where the count changes (a 16-ary bisection:
    one vectorised IK call per round).
    """
    rho = np.linspace(0.0, rho_max, samples)
    _, _, count = workspace.section_ik(rho, np.zeros_like(rho))
    i = np.flatnonzero(np.diff(count))
    lo, hi, left = rho[i], rho[i + 1], count[i]
    if not len(i):
        return []
    t = np.arange(1, 16) / 16
    for _ in range(rounds):
        probes = lo[:, None] + (hi - lo)[:, None] * t[None, :]
        _, _, c = workspace.section_ik(probes.ravel(), np.zeros(probes.size))
        changed = c.reshape(probes.shape) != left[:, None]
        first = np.where(changed.any(axis=1), np.argmax(changed, axis=1), 15)  # index of the first changed probe
        new_hi = np.where(first < 15, probes[np.arange(len(lo)), np.minimum(first, 14)], hi)
        new_lo = np.where(first > 0, probes[np.arange(len(lo)), np.maximum(first - 1, 0)], lo)
        lo, hi = new_lo, new_hi
    return ((lo + hi) / 2).tolist()


def z_axis_segment(section: HalfSection, singular: SingularCurves, workspace=None) -> tuple[float, float]:
    """Step 1: the ends ``(A, B)`` (values of rho) of the longest singularity-free piece of ``z = 0`` in the workspace.

    The cuts of ``z = 0`` are ``rho = 0``, ``rho_max``, every change of the number of IK solutions along the axis
    (bisected on the exact IK count: the folds of the workspace), every crossing of a traced singular curve with the
    axis (interpolated; this adds the singular curves that do not change the count), and every end of a traced
    curve that lies on the axis within the curves' point spacing (two branches that meet on ``z = 0``).
    ``workspace`` (default: the section's DH design) solves the IK that tells which pieces are reachable.
    """
    workspace = _workspace_of(section, workspace)
    crossings = [0.0, section.rho_max, *_count_changes(workspace, section.rho_max)]
    near = max(singular.spacing, ON_AXIS * section.rho_max)
    for line in singular.polylines():
        z = line[:, 1]
        on = np.flatnonzero(np.abs(z) <= ON_AXIS * section.rho_max)
        crossings += line[on, 0].tolist()
        ends = [k for k in (0, len(z) - 1) if abs(z[k]) <= near]
        crossings += line[ends, 0].tolist()
        i = np.flatnonzero(np.sign(z[:-1]) * np.sign(z[1:]) < 0)
        t = z[i] / (z[i] - z[i + 1])
        crossings += (line[i, 0] + t * (line[i + 1, 0] - line[i, 0])).tolist()
    cuts = np.unique(np.clip(crossings, 0.0, section.rho_max))
    mids = (cuts[:-1] + cuts[1:]) / 2
    _, _, count = workspace.section_ik(mids, np.zeros_like(mids))
    lengths = np.where(count > 0, np.diff(cuts), -1.0)
    if not len(lengths) or lengths.max() <= 0:
        return float("nan"), float("nan")
    k = int(np.argmax(lengths))
    return float(cuts[k]), float(cuts[k + 1])


def regular_paper(section: HalfSection, singular: SingularCurves, tol: float,
                  workspace=None) -> tuple[Square, tuple[float, float]]:
    """Steps 1-3: M0 on ``z = 0``, then Hooke-Jeeves on the centre of the largest singularity-free square.

    Returns the square and M0.
    """
    workspace = _workspace_of(section, workspace)
    a, b = z_axis_segment(section, singular, workspace)
    if not np.isfinite(a):
        return EMPTY, (float("nan"), 0.0)
    m0 = np.array([(a + b) / 2, 0.0])
    obstacles = singular.obstacles

    def objective(c: np.ndarray) -> float:
        _, _, n = workspace.section_ik(c[:1], c[1:])
        return float(obstacles.distance(c[None])[0]) if n[0] > 0 else -1.0

    start_step = max(float(obstacles.distance(m0[None])[0]) / 2, tol)
    center, half = hooke_jeeves(objective, m0, start_step, tol)
    return Square(center=(float(center[0]), float(center[1])), edge=2 * max(half, 0.0)), (float(m0[0]), 0.0)


def rdw_paper(workspace, regular: Square, kmin: float, scan: int) -> Square:
    """Steps 4-5: scan the regular square with step ``eps = edge / scan``, grow the RDW square in steps of ``eps``
    around its centre, and optimise the centre by Hooke-Jeeves.  The RDW stays inside the regular square."""
    if regular.edge <= 0:
        return EMPTY
    eps = regular.edge / scan
    points = regular.samples(scan + 1)
    good = point_extremes(workspace, points[:, 0], points[:, 1])[0] > kmin
    bad = Obstacles(points[~good], wall=False)
    middle = np.asarray(regular.center)

    def edge_at(c: np.ndarray) -> float:
        room = regular.half - np.abs(c - middle).max()
        if room < 0:
            return -1.0
        steps_free = np.ceil(2 * bad.distance(c[None])[0] / eps) - 1  # a = m eps with a / 2 < distance
        steps_room = np.floor(2 * room / eps + 1e-9)
        return float(max(min(steps_free, steps_room), 0.0) * eps)

    center, edge = hooke_jeeves(edge_at, middle, 4 * eps, eps / 8)
    if edge <= 0:
        return EMPTY
    return Square(center=(float(center[0]), float(center[1])), edge=edge)


# -- making the global squares conservative ------------------------------------------------------------------------
def conservative_regular(square: Square, singular: SingularCurves) -> Square:
    """Shrink a singularity-free square by the spacing of the singular points: the distance to a point cloud may
    exceed the distance to the curve through it by half the spacing on each side."""
    if square.edge <= 0:
        return square
    return Square(center=square.center, edge=max(square.edge - singular.spacing, 0.0))


def polish_rdw(workspace, square: Square, kmin: float, singular: SingularCurves, score=None) -> Square:
    """Shrink the global RDW until exact IK evaluations on its boundary and inside all exceed ``kmin + margin``.

    The half-edge is bracketed between a size whose samples all pass and one where some fail, and the bracket is
    narrowed to 1e-5 of the size by false position (Illinois) on the worst sampled margin, about five evaluations.

    The search works on interpolated level curves; this makes the reported square conservative with respect to
    the true conditioning field (:data:`POLISH_MARGIN`).  The square is also kept at least half the singular-point
    spacing away from the singular points.  ``score(rho, z)`` gives the ``k^-1`` that must exceed the bound
    (default: the largest over each point's IK solutions, the paper's rule).
    """
    least = None
    if score is None:
        least = getattr(workspace, "square_least_best", None)  # the compiled pass over a square's points, if any

        def score(rho, z):
            return point_extremes(workspace, rho, z)[0]

    if square.edge <= 0:
        return square
    center = np.asarray(square.center)
    free = float(singular.obstacles.distance(center[None])[0]) - singular.spacing / 2

    hi = min(square.half, free)
    if hi <= 0:
        return EMPTY
    floor = 1e-9 * max(abs(center).max(), 1.0)

    def margin(half: float) -> float:
        value = None if least is None else least(square.center, half, POLISH_PERIMETER, POLISH_SAMPLES)
        if value is None:
            probe = Square(center=square.center, edge=2 * half)
            pts = np.concatenate([probe.perimeter(POLISH_PERIMETER), probe.samples(POLISH_SAMPLES)])
            value = float(np.min(score(pts[:, 0], pts[:, 1])))
        return value - (kmin + POLISH_MARGIN)

    g_hi = margin(hi)
    if g_hi > 0:
        return Square(center=square.center, edge=2 * hi)
    lo = 0.998 * hi  # the interpolated level curve is close to the true one: start the bracket close
    g_lo = margin(lo)
    while not g_lo > 0:
        hi, g_hi, lo = lo, g_lo, lo / 2
        if lo < floor:
            return EMPTY
        g_lo = margin(lo)
    # Illinois false position on the worst sampled margin, which changes sign between lo (all pass) and hi.
    side = 0
    while hi - lo > 1e-5 * hi:
        mid = (lo * g_hi - hi * g_lo) / (g_hi - g_lo) if np.isfinite(g_hi) else (lo + hi) / 2
        mid = min(max(mid, lo + 0.01 * (hi - lo)), hi - 0.01 * (hi - lo))
        g_mid = margin(mid)
        if g_mid > 0:
            lo, g_lo = mid, g_mid
            g_hi = g_hi / 2 if side == 1 else g_hi
            side = 1
        else:
            hi, g_hi = mid, g_mid
            g_lo = g_lo / 2 if side == -1 else g_lo
            side = -1
    return Square(center=square.center, edge=2 * lo)
