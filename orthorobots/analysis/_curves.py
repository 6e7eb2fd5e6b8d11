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

__all__ = ["chebyshev_to_segments", "classify_boundary", "drop_repeats", "grid_edges", "refine_level",
           "region_polygons", "simplify", "split_runs", "thin"]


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
    dx, dz = np.diff(line[:, 0]), np.diff(line[:, 1])
    dot = dx[:-1] * dx[1:] + dz[:-1] * dz[1:]
    norms = np.sqrt((dx[:-1] ** 2 + dz[:-1] ** 2) * (dx[1:] ** 2 + dz[1:] ** 2))
    keep[1:-1] |= dot < np.cos(SHARP) * norms  # the heading turns by more than SHARP
    return line[keep]


def simplify(line: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker: the vertices of ``line`` that keep every dropped vertex within ``tolerance`` of the
    simplified polyline (ends kept); all the pieces of one level of the recursion are split together."""
    line = np.asarray(line, dtype=float)
    n = len(line)
    if n <= 2:
        return line
    keep = np.zeros(n, dtype=bool)
    keep[[0, -1]] = True
    lo, hi = np.array([0]), np.array([n - 1])
    while len(lo):
        sizes = hi - lo - 1
        wide = sizes > 0
        lo, hi, sizes = lo[wide], hi[wide], sizes[wide]
        if not len(lo):
            break
        first = np.cumsum(sizes) - sizes
        owner = np.repeat(np.arange(len(lo)), sizes)
        idx = np.arange(sizes.sum()) - first[owner] + lo[owner] + 1
        a, ab = line[lo[owner]], line[hi[owner]] - line[lo[owner]]
        ap = line[idx] - a
        length = np.hypot(ab[:, 0], ab[:, 1])
        cross = np.abs(ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0])
        dist = np.where(length > 0, cross / np.where(length > 0, length, 1.0), np.hypot(ap[:, 0], ap[:, 1]))
        worst = np.maximum.reduceat(dist, first)  # the pieces are contiguous runs of ``owner``
        at = np.full(len(lo), -1)
        hit = dist == worst[owner]
        at[owner[hit][::-1]] = idx[hit][::-1]  # the first vertex of each piece at its largest distance
        split = worst > tolerance
        keep[at[split]] = True
        lo, hi = np.r_[lo[split], at[split]], np.r_[at[split], hi[split]]
    return line[keep]


def _distance_to_lines(points: np.ndarray, lines: list[np.ndarray]) -> np.ndarray:
    """Euclidean distance from each point to the nearest segment of the polylines (through the segments at the
    three nearest vertices: exact when those vertices are the nearest segments' ends, as on a finely sampled line)."""
    from scipy.spatial import cKDTree

    verts = np.concatenate(lines)
    owner = np.concatenate([np.full(len(line), k) for k, line in enumerate(lines)])
    _, near = cKDTree(verts).query(points, k=min(3, len(verts)))
    near = near.reshape(len(points), -1)
    best = np.full(len(points), np.inf)
    for shift in (-1, 0):  # the segments (v-1, v) and (v, v+1) at each near vertex v
        a, b = np.clip(near + shift, 0, len(verts) - 1), np.clip(near + shift + 1, 0, len(verts) - 1)
        same = owner[a] == owner[b]
        pa, ab = verts[a], verts[b] - verts[a]
        rel = points[:, None, :] - pa
        t = np.clip(np.einsum("ijk,ijk->ij", rel, ab) / np.maximum(np.einsum("ijk,ijk->ij", ab, ab), 1e-300), 0, 1)
        d = np.hypot(*(rel - t[..., None] * ab).transpose(2, 0, 1))
        best = np.minimum(best, np.where(same, d, np.hypot(rel[..., 0], rel[..., 1])).min(axis=1))
    return best


def drop_repeats(lines: list[np.ndarray], tolerance: float) -> list[np.ndarray]:
    """The polylines without those that retrace an earlier one: every vertex within ``tolerance`` of it (two IK
    branches often have the same image)."""
    kept: list[np.ndarray] = []
    boxes: list[np.ndarray] = []
    for line in lines:
        box = np.array([line[:, 0].min(), line[:, 0].max(), line[:, 1].min(), line[:, 1].max()])
        inside = [k for k, b in enumerate(boxes) if b[0] - tolerance <= box[0] and box[1] <= b[1] + tolerance
                  and b[2] - tolerance <= box[2] and box[3] <= b[3] + tolerance]
        sample = line[np.linspace(0, len(line) - 1, min(len(line), 16)).astype(int)]
        if inside and _distance_to_lines(sample, [kept[k] for k in inside]).max() <= tolerance \
                and _distance_to_lines(line, [kept[k] for k in inside]).max() <= tolerance:
            continue  # a cheap look at 16 of its vertices first, then all
        kept.append(line)
        boxes.append(box)
    return kept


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


def grid_edges(points: np.ndarray, rho: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, ...]:
    """The grid edge each marching-squares vertex lies on: node indices ``(r0, c0, r1, c1)`` (row along z, column
    along rho) of its two ends, clipped to the grid.  A vertex whose rho is a grid abscissa lies on a vertical edge
    (between two rows), any other on a horizontal one."""
    h = float(rho[1] - rho[0])
    col, row = (points[:, 0] - rho[0]) / h, (points[:, 1] - z[0]) / h
    on_column = np.abs(col - np.rint(col)) < 1e-6
    c0 = np.where(on_column, np.rint(col), np.floor(col)).astype(int)
    r0 = np.where(on_column, np.floor(row), np.rint(row)).astype(int)
    c1, r1 = np.where(on_column, c0, c0 + 1), np.where(on_column, r0 + 1, r0)
    nz, nr = len(z) - 1, len(rho) - 1
    return np.clip(r0, 0, nz), np.clip(c0, 0, nr), np.clip(r1, 0, nz), np.clip(c1, 0, nr)


def refine_level(lines: list[np.ndarray], rho: np.ndarray, z: np.ndarray, field: np.ndarray, score, level: float,
                 iterations: int = 5) -> list[np.ndarray]:
    """Move the vertices of marching-squares level curves of ``field`` (on the grid ``rho``, ``z``) onto the exact
    level ``score(rho, z) = level``.

    Each vertex lies on a grid edge whose two nodes' values (``field``, the exact score at the nodes) bracket the
    level; the marching-squares vertex is the first false-position step, and ``iterations`` more (Illinois) locate
    the level along the edge.
    """
    if not lines:
        return []
    pts = np.concatenate(lines)
    r0, c0, r1, c1 = grid_edges(pts, rho, z)
    start = np.column_stack([rho[c0], z[r0]])
    stop = np.column_stack([rho[c1], z[r1]])
    fa, fb = field[r0, c0] - level, field[r1, c1] - level
    a, b = np.zeros(len(pts)), np.ones(len(pts))
    ok = (np.sign(fa) != np.sign(fb)) & (fa != 0) & (fb != 0)
    side = np.zeros(len(pts), dtype=int)
    for _ in range(iterations):
        if not ok.any():
            break
        t = np.clip(a - fa * (b - a) / np.where(fb != fa, fb - fa, 1.0), a, b)
        probe = start[ok] + t[ok, None] * (stop[ok] - start[ok])
        ft = np.zeros(len(pts))
        ft[ok] = score(probe[:, 0], probe[:, 1]) - level
        left = ok & (np.sign(ft) == np.sign(fa))
        right = ok & ~left
        a[left], fa[left] = t[left], ft[left]
        fb[left & (side == 1)] /= 2  # Illinois: the same end kept twice in a row
        b[right], fb[right] = t[right], ft[right]
        fa[right & (side == -1)] /= 2
        side = np.where(left, 1, np.where(right, -1, side))
        ok &= ft != 0
        a[~ok & (ft == 0)] = b[~ok & (ft == 0)] = t[~ok & (ft == 0)]
    t = np.where(np.abs(fa) <= np.abs(fb), a, b)
    moved = np.where((np.sign(field[r0, c0] - level) != np.sign(field[r1, c1] - level))[:, None],
                     start + t[:, None] * (stop - start), pts)
    out, k = [], 0
    for line in lines:
        out.append(moved[k:k + len(line)])
        k += len(line)
    return out


def region_polygons(rho: np.ndarray, z: np.ndarray, count: np.ndarray, count_at, steps: int = 5) -> dict:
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
    r0, c0, r1, c1 = grid_edges(pts, rp, zp)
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
