"""Curves of the half-section as polylines: thinning, the workspace boundary among the singular curves, level curves
moved onto the exact level, region outlines moved onto the exact count changes, and Chebyshev distances to segments.

Private helpers of :mod:`orthorobots.analysis.geometry`: arrays in, arrays out.  Every function that needs the
kinematics takes ``count(rho, z)`` or ``score(rho, z)`` callables (vectorised over points), so the same code serves a
DH design and a robot chain.
"""

from __future__ import annotations

import itertools

import contourpy
import numpy as np

from orthorobots.analysis.squares import densify

__all__ = ["chebyshev_to_segments", "classify_boundary", "refine_level", "region_polygons", "split_runs", "thin"]


#: Turning angle (radians) at a vertex above which :func:`thin` keeps it (the tips of cusps).
SHARP = 0.3


def thin(line: np.ndarray, spacing: float, step: float) -> np.ndarray:
    """Every k-th vertex of ``line``, ``k = floor(step / spacing)`` (vertices about ``step`` apart), with the ends and
    every vertex where the line turns by more than :data:`SHARP`."""
    k = max(int(step / max(spacing, 1e-300)), 1)
    if k == 1 or len(line) <= 2:
        return line
    keep = np.zeros(len(line), dtype=bool)
    keep[::k] = True
    keep[-1] = True
    seg = np.diff(line, axis=0)
    heading = np.arctan2(seg[:, 1], seg[:, 0])
    turn = np.abs(np.mod(np.diff(heading) + np.pi, 2 * np.pi) - np.pi)
    keep[1:-1] |= turn > SHARP
    return line[keep]


def normals(line: np.ndarray) -> np.ndarray:
    """Unit normals of a polyline at its vertices (central differences; one-sided at the ends)."""
    tangent = np.gradient(line, axis=0) if len(line) > 1 else np.array([[1.0, 0.0]])
    norm = np.hypot(tangent[:, 0], tangent[:, 1])
    norm = np.where(norm > 0, norm, 1.0)
    return np.column_stack([-tangent[:, 1], tangent[:, 0]]) / norm[:, None]


def split_runs(line: np.ndarray, flags: np.ndarray) -> list[tuple[bool, np.ndarray]]:
    """Cut ``line`` where the boolean ``flags`` of its vertices change; consecutive pieces share the vertex where
    they meet, so that together they draw the whole line."""
    cuts = np.flatnonzero(np.diff(flags.astype(int))) + 1
    starts = np.r_[0, cuts]
    ends = np.r_[cuts, len(line)]
    return [(bool(flags[a]), line[a:min(b + 1, len(line))]) for a, b in zip(starts, ends, strict=True)]


def classify_boundary(lines: list[np.ndarray], count, delta: float) -> list[np.ndarray]:
    """For each polyline of singular points, which vertices lie on the workspace boundary: one side has no IK
    solution at distance ``delta`` along the normal.  An isolated vertex whose two neighbours agree takes their
    class (a probe that crossed a nearby curve)."""
    if not lines:
        return []
    pts = np.concatenate(lines)
    nrm = np.concatenate([normals(line) for line in lines])

    def on_boundary(idx: np.ndarray) -> np.ndarray:
        probes = np.concatenate([pts[idx] + delta * nrm[idx], pts[idx] - delta * nrm[idx]])
        counts = count(probes[:, 0], probes[:, 1])
        return (counts[:len(idx)] == 0) | (counts[len(idx):] == 0)

    # Every 4th vertex of each line (and its ends) first; then the vertices between two that disagree.
    starts = np.cumsum([0] + [len(line) for line in lines])
    coarse = np.unique(np.concatenate([np.r_[np.arange(a, b, 4), b - 1] for a, b in itertools.pairwise(starts)]))
    flags = np.zeros(len(pts), dtype=bool)
    flags[coarse] = on_boundary(coarse)
    same_line = np.searchsorted(starts, coarse[:-1], side="right") == np.searchsorted(starts, coarse[1:],
                                                                                        side="right")
    differ = np.flatnonzero(same_line & (flags[coarse[:-1]] != flags[coarse[1:]]))
    between = np.concatenate([np.arange(coarse[i] + 1, coarse[i + 1]) for i in differ]) if len(differ) else []
    between = np.asarray(between, dtype=int)
    fill = np.searchsorted(coarse, np.arange(len(pts)), side="right") - 1  # the coarse vertex at or before each
    flags = flags[coarse][fill]
    if len(between):
        flags[between] = on_boundary(between)
    out, start = [], 0
    for line in lines:
        f = flags[start:start + len(line)].copy()
        start += len(line)
        if len(f) >= 3:
            lone = (f[1:-1] != f[:-2]) & (f[:-2] == f[2:])
            f[1:-1][lone] = f[:-2][lone]
        out.append(f)
    return out


def refine_level(lines: list[np.ndarray], score, level: float, step: float, iterations: int = 6) -> list[np.ndarray]:
    """Move the vertices of the polylines of an interpolated level curve onto the exact level ``score = level``.

    The lines are first densified to vertices at most ``step / 2`` apart; each vertex is bracketed along its normal
    within ``step / 2`` and located by false position (Illinois).  A vertex that cannot be bracketed stays where it
    is.
    """
    if not lines:
        return []
    dense = [densify(line, step / 2) for line in lines]
    pts = np.concatenate(dense)
    nrm = np.concatenate([normals(line) for line in dense])
    reach = step / 2
    f0 = score(pts[:, 0], pts[:, 1]) - level
    fp = score(*(pts + reach * nrm).T) - level
    fm = score(*(pts - reach * nrm).T) - level
    # Bracket [a, b] (signed offsets along the normal) with f(a) > 0 >= f(b) or the reverse.
    forward = np.sign(f0) != np.sign(fp)
    backward = ~forward & (np.sign(f0) != np.sign(fm))
    ok = forward | backward
    a, fa = np.zeros(len(pts)), f0.copy()
    b = np.where(forward, reach, -reach)
    fb = np.where(forward, fp, fm)
    exact = f0 == 0
    for _ in range(iterations):
        live = ok & ~exact
        if not live.any():
            break
        denom = np.where(fb - fa != 0, fb - fa, 1.0)
        t = np.clip(a - fa * (b - a) / denom, np.minimum(a, b), np.maximum(a, b))
        mid = (a + b) / 2
        t = np.where(np.isfinite(t), t, mid)
        ft = score(*(pts[live] + t[live, None] * nrm[live]).T) - level
        ftl = np.zeros(len(pts))
        ftl[live] = ft
        same = live & (np.sign(ftl) == np.sign(fa))
        other = live & ~same
        a[same], fa[same] = t[same], ftl[same]
        fb[same] /= 2  # Illinois: halve the stale end's value
        b[other], fb[other] = t[other], ftl[other]
        fa[other] /= 2
        exact |= live & (ftl == 0)
    offset = np.where(ok, np.where(np.abs(fa) <= np.abs(fb), a, b), 0.0)
    moved = pts + offset[:, None] * nrm
    out, start = [], 0
    for line in dense:
        out.append(moved[start:start + len(line)])
        start += len(line)
    return out


def region_polygons(rho: np.ndarray, z: np.ndarray, count: np.ndarray, count_at, steps: int = 6) -> dict:
    """Outlines of the regions of equal IK-solution count of a section grid, vertices moved onto the exact count
    change.

    Marching squares on each region's indicator (padded with one ring of unreachable nodes, so that every outline
    closes) puts a vertex in the middle of every grid edge whose two nodes differ; ``steps`` bisections of that edge
    with the exact count ``count_at(rho, z)`` move it to within ``2^-steps`` grid steps of the change.  Vertices on
    the padding beyond the first axis are put on ``rho = 0``.

    Returns
    -------
    dict of int to list of list of numpy.ndarray
        For each count > 0 present, its polygons; a polygon is its outer ring then its holes, closed rings.
    """
    h = float(rho[1] - rho[0])
    rp = np.r_[rho[0] - h, rho, rho[-1] + h]
    zp = np.r_[z[0] - h, z, z[-1] + h]
    padded = np.zeros((len(zp), len(rp)), dtype=int)
    padded[1:-1, 1:-1] = count
    found: dict = {}
    rings, owners = [], []
    for n in sorted(set(np.unique(count).tolist()) - {0}):
        gen = contourpy.contour_generator(rp, zp, (padded == n).astype(float), fill_type=contourpy.FillType.OuterOffset)
        points, offsets = gen.filled(0.5, 1.5)
        polygons = []
        for pts, off in zip(points, offsets, strict=True):
            polygon = [pts[off[i]:off[i + 1]] for i in range(len(off) - 1)]
            polygons.append(polygon)
            rings += polygon
            owners += [n] * len(polygon)
        found[n] = polygons
    if not rings:
        return found
    pts = np.concatenate(rings)
    target = np.repeat(owners, [len(r) for r in rings])
    col, row = (pts[:, 0] - rp[0]) / h, (pts[:, 1] - zp[0]) / h
    on_column = np.abs(col - np.rint(col)) < 1e-6  # a vertical grid edge: between two rows
    c0 = np.where(on_column, np.rint(col), np.floor(col)).astype(int)
    r0 = np.where(on_column, np.floor(row), np.rint(row)).astype(int)
    c1, r1 = np.where(on_column, c0, c0 + 1), np.where(on_column, r0 + 1, r0)
    c0, c1 = np.clip(c0, 0, len(rp) - 1), np.clip(c1, 0, len(rp) - 1)
    r0, r1 = np.clip(r0, 0, len(zp) - 1), np.clip(r1, 0, len(zp) - 1)
    inside0 = padded[r0, c0] == target
    start = np.where(inside0[:, None], np.column_stack([rp[c0], zp[r0]]), np.column_stack([rp[c1], zp[r1]]))
    stop = np.where(inside0[:, None], np.column_stack([rp[c1], zp[r1]]), np.column_stack([rp[c0], zp[r0]]))
    axis = (start[:, 0] < 0) | (stop[:, 0] < 0)  # the padding beyond the first axis: no IK there
    lo, hi = np.zeros(len(pts)), np.ones(len(pts))
    live = ~axis
    for _ in range(steps if live.any() else 0):
        t = (lo + hi) / 2
        probe = start[live] + t[live, None] * (stop[live] - start[live])
        inside = count_at(probe[:, 0], probe[:, 1]) == target[live]
        lo[live] = np.where(inside, t[live], lo[live])
        hi[live] = np.where(inside, hi[live], t[live])
    t = (lo + hi) / 2
    moved = start + t[:, None] * (stop - start)
    moved[axis, 0] = 0.0
    moved[axis, 1] = pts[axis, 1]
    k = 0
    for polygons in found.values():
        for polygon in polygons:
            for i, ring in enumerate(polygon):
                polygon[i] = moved[k:k + len(ring)]
                k += len(ring)
    return found


def chebyshev_to_segments(center, lines: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Chebyshev (infinity-norm) distance from ``center`` to every segment of the polylines, exactly.

    ``max(|x(t) - cx|, |z(t) - cz|)`` is convex and piecewise linear in the segment parameter t, so its minimum
    over ``[0, 1]`` is at an end, where one term vanishes, or where the two terms are equal.

    Returns
    -------
    distance : numpy.ndarray, shape (m,)
    closest : numpy.ndarray, shape (m, 2)
        The nearest point of each segment.
    line : numpy.ndarray of int, shape (m,)
        Which polyline each segment belongs to (segments in order along each line).
    """
    segs = [(line[:-1], line[1:], np.full(len(line) - 1, k)) for k, line in enumerate(lines) if len(line) > 1]
    single = [(line, line, np.full(len(line), k)) for k, line in enumerate(lines) if len(line) == 1]
    parts = segs + single
    if not parts:
        return np.empty(0), np.empty((0, 2)), np.empty(0, dtype=int)
    p = np.concatenate([s[0] for s in parts]) - np.asarray(center, dtype=float)
    q = np.concatenate([s[1] for s in parts]) - np.asarray(center, dtype=float)
    owner = np.concatenate([s[2] for s in parts])
    d = q - p
    cands = [np.zeros(len(p)), np.ones(len(p))]
    with np.errstate(divide="ignore", invalid="ignore"):
        for k in (0, 1):
            cands.append(-p[:, k] / d[:, k])
        for sign in (1.0, -1.0):
            cands.append((sign * p[:, 1] - p[:, 0]) / (d[:, 0] - sign * d[:, 1]))
    t = np.stack(cands, axis=1)
    t = np.clip(np.where(np.isfinite(t), t, 0.0), 0.0, 1.0)
    x = p[:, None, 0] + t * d[:, None, 0]
    y = p[:, None, 1] + t * d[:, None, 1]
    value = np.maximum(np.abs(x), np.abs(y))
    best = np.argmin(value, axis=1)
    rows = np.arange(len(p))
    closest = np.column_stack([x[rows, best], y[rows, best]]) + np.asarray(center, dtype=float)
    return value[rows, best], closest, owner
