"""What an iso-eta map draws, as data: the computed values, the exact eta = 0 boundary and the crests of eta.

A design has an RDW (eta > 0) exactly when some configuration has ``k^-1 > kmin``: the singular curves have ``k^-1 =
0``, so any point above the bound carries a small square. The boundary of the region without RDW is therefore the
level ``peak k^-1 = kmin`` of the largest ``k^-1`` over the joint space (:func:`peak_kinv`, a smooth function of the
lengths), located by bisection along the lines of the sweep grid (G, H) or along the angle of the ratio (B1, C, E),
and drawn through those points instead of half-way between grid nodes. eta vanishes continuously there.

eta is the largest square under the smaller of two limits, so it has sharp crests where the limits balance; a grid
samples a crest at varying offsets, which breaks the top band into islands. Along each grid row the crest between
the nodes around a local maximum is located by golden-section search with the sweep's own evaluation, and added to
the data, with points linear between the crest points of consecutive rows. Both refinements run only for sweeps made
with the default evaluation and the global method (the exact criterion is the global search's); any other sweep is
drawn from its computed values alone, the boundary half-way between nodes.

The values are then interpolated linearly (on a Delaunay triangulation of the data for G and H, in the angle for the
scale-invariant types): the contours are those of the computed values, with no resampling along the axes.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.robot.conditioning import inverse_condition
from orthorobots.sweep.store import DONE

__all__ = ["GridField", "RatioField", "grid_field", "peak_kinv", "ratio_field", "refined"]

#: Bisection steps of the eta = 0 boundary (a millionth of a grid step) and golden-section steps of a crest.
BISECTIONS = 20
GOLDEN = 10


def peak_kinv(design, n: int = 48, rounds: int = 6, keep: int = 4) -> float:
    """The largest ``k^-1`` of ``design`` over the joint space (theta2, theta3): an ``n x n`` grid, then ``rounds``
    zooms (7 x 7, a third of the step each time) around its ``keep`` best nodes; to about 1e-9 (the maximum is
    quadratic)."""
    ws = DHWorkspace(design, "closed-form")
    t = (np.arange(n) + 0.5) * 2 * np.pi / n - np.pi
    g2, g3 = np.meshgrid(t, t)
    k = inverse_condition(ws.jacobians(g2.ravel(), g3.ravel()))
    order = np.argsort(-k)[:keep]
    c2, c3, best = g2.ravel()[order], g3.ravel()[order], k[order]
    step = 2 * np.pi / n
    o2, o3 = (v.ravel() for v in np.meshgrid(np.linspace(-1, 1, 7), np.linspace(-1, 1, 7)))
    rows = np.arange(len(c2))
    for _ in range(rounds):
        p2 = c2[:, None] + step * o2[None]
        p3 = c3[:, None] + step * o3[None]
        v = inverse_condition(ws.jacobians(p2.ravel(), p3.ravel())).reshape(p2.shape)
        i = np.argmax(v, axis=1)
        c2, c3, best = p2[rows, i], p3[rows, i], v[rows, i]
        step /= 3
    return float(best.max())


def refined(result) -> bool:
    """Whether the map of ``result`` refines the boundary and the crests (see the module notes)."""
    from orthorobots.sweep.run import evaluate_design

    default = f"{evaluate_design.__module__}.{evaluate_design.__qualname__}"
    return result.provenance.get("evaluate") == default and result.options.method == "global"


def _evaluate(result):
    """eta of a point of the plane, as the sweep computed its nodes."""
    from orthorobots.sweep.run import evaluate_design

    sp, options = result.space, result.options

    def eta(x: float, y: float) -> float:
        return float(evaluate_design(sp.design(x, y), options)[0])

    return eta


def _bisect(f, a: float, b: float, fa_positive: bool, steps: int = BISECTIONS) -> float:
    """The root of ``f`` between ``a`` (where ``f > 0`` iff ``fa_positive``) and ``b``, by bisection."""
    for _ in range(steps):
        m = (a + b) / 2
        if (f(m) > 0) == fa_positive:
            a = m
        else:
            b = m
    return (a + b) / 2


def _golden(f, a: float, b: float, steps: int = GOLDEN) -> tuple[float, float]:
    """``(x, f(x))`` of the largest value of a unimodal ``f`` on ``[a, b]``, by golden-section search."""
    r = (math.sqrt(5) - 1) / 2
    c, d = b - r * (b - a), a + r * (b - a)
    fc, fd = f(c), f(d)
    for _ in range(steps):
        if fc >= fd:
            b, d, fd = d, c, fc
            c = b - r * (b - a)
            fc = f(c)
        else:
            a, c, fc = c, d, fd
            d = a + r * (b - a)
            fd = f(d)
    return (c, fc) if fc >= fd else (d, fd)


@dataclass(frozen=True)
class GridField:
    """The data of a G or H map: points ``(x, y)`` with their eta, and how they were found.

    Attributes
    ----------
    x, y, eta : numpy.ndarray
        Computed nodes with an RDW, points of the eta = 0 boundary (eta 0), crest and ridge points, in that order.
    kind : numpy.ndarray of str
        ``"node"``, ``"boundary"``, ``"crest"`` (searched) or ``"ridge"`` (linear between the crest points of
        consecutive rows) for each point.
    zero : numpy.ndarray, shape (k, 2)
        Computed nodes without RDW.
    missing : numpy.ndarray, shape (m, 2)
        Nodes not computed or failed.
    step : float
        Grid step.
    exact : bool
        True when the boundary was bisected and the crests searched (:func:`refined`).
    """

    x: np.ndarray
    y: np.ndarray
    eta: np.ndarray
    kind: np.ndarray
    zero: np.ndarray
    missing: np.ndarray
    step: float
    exact: bool

    def triangulation(self):
        """A Delaunay triangulation of the points and the zero nodes, with the triangles outside the region with an
        RDW masked: those with a zero node, and those made of boundary points only whose centre is nearer a zero
        node than a node with an RDW. Returns ``(triangulation, values)``."""
        from matplotlib.tri import Triangulation

        xs = np.r_[self.x, self.zero[:, 0]]
        ys = np.r_[self.y, self.zero[:, 1]]
        values = np.r_[self.eta, np.zeros(len(self.zero))]
        tri = Triangulation(xs, ys)
        n = len(self.x)
        corners = tri.triangles
        mask = (corners >= n).any(axis=1)
        on_edge = (self.kind[np.minimum(corners, n - 1)] == "boundary").all(axis=1) & ~mask
        if on_edge.any() and len(self.zero):
            centre = np.column_stack([xs[corners[on_edge]].mean(axis=1), ys[corners[on_edge]].mean(axis=1)])
            nodes = np.column_stack([self.x, self.y])[self.kind == "node"]
            near_zero = np.abs(centre[:, None, :] - self.zero[None]).max(axis=2).min(axis=1)
            near_node = np.abs(centre[:, None, :] - nodes[None]).max(axis=2).min(axis=1) if len(nodes) else np.inf
            mask[np.flatnonzero(on_edge)[near_zero < near_node]] = True
        tri.set_mask(mask)
        return tri, values


def grid_field(result, best=None) -> GridField:
    """The :class:`GridField` of a G or H sweep (``best``, the optimiser's answer, is added as a crest point)."""
    sp, options = result.space, result.options
    lo, hi = options.range
    n = options.grid
    step = (hi - lo) / (n - 1)
    data = result.data
    done = data.status == DONE
    eta = np.full((n, n), np.nan)
    cols = np.rint((data.points[:, 0] - lo) / step).astype(int)
    rows = np.rint((data.points[:, 1] - lo) / step).astype(int)
    eta[rows[done], cols[done]] = data.eta[done]
    axis = lo + step * np.arange(n)
    xx, yy = np.meshgrid(axis, axis)
    allowed = sp.allowed(xx, yy)
    exact = refined(result) and done.any()
    kmin = options.kmin
    if exact:
        def g(x, y):
            return peak_kinv(sp.design(x, y)) - kmin

        inside = np.zeros((n, n), dtype=bool)
        computed = np.isfinite(eta)
        for i, j in zip(*np.nonzero(computed), strict=True):
            inside[i, j] = eta[i, j] > 0 or g(axis[j], axis[i]) > 0
    else:
        def g(x, y):  # unused without refinement
            return 0.0

        inside = np.isfinite(eta) & (eta > 0)
    zero = np.isfinite(eta) & ~inside
    points, values, kinds = [], [], []
    for i, j in zip(*np.nonzero(inside), strict=True):
        points.append((axis[j], axis[i]))
        values.append(max(float(eta[i, j]), 0.0))
        kinds.append("node")
    for (di, dj) in ((0, 1), (1, 0)):  # every grid edge between a node with an RDW and one without
        a_in, b_zero = inside[: n - di, : n - dj], zero[di:, dj:]
        a_zero, b_in = zero[: n - di, : n - dj], inside[di:, dj:]
        for i, j in zip(*np.nonzero((a_in & b_zero) | (a_zero & b_in)), strict=True):
            p, q = np.array([axis[j], axis[i]]), np.array([axis[j + dj], axis[i + di]])
            if exact:
                t = _bisect(lambda s, p=p, q=q: g(*(p + s * (q - p))), 0.0, 1.0, bool(inside[i, j]))
            else:
                t = 0.5
            points.append(tuple(p + t * (q - p)))
            values.append(0.0)
            kinds.append("boundary")
    if exact:
        f = _evaluate(result)
        for i in range(1, n - 1):  # rows whose 3 x 3 neighbourhood of the maximum has an RDW (off the boundary)
            row = eta[i]
            for j in range(1, n - 1):
                if inside[i - 1:i + 2, j - 1:j + 2].all() and row[j] >= row[j - 1] and row[j] >= row[j + 1]:
                    x, v = _golden(lambda x, y=axis[i]: f(x, y), axis[j - 1], axis[j + 1])
                    if v > row[j] and abs(x - axis[j]) > 1e-3 * step:
                        points.append((x, axis[i]))
                        values.append(v)
                        kinds.append("crest")
        points, values, kinds = _crest_lines(points, values, kinds, step)
    if best is not None and lo <= best.point[0] <= hi and lo <= best.point[1] <= hi and best.eta > 0:
        points.append(tuple(float(v) for v in best.point))
        values.append(float(best.eta))
        kinds.append("crest")
    pts = np.array(points, dtype=float).reshape(-1, 2)
    keep = sp.allowed(pts[:, 0], pts[:, 1]) if len(pts) else np.zeros(0, dtype=bool)
    missing = np.column_stack([xx[allowed & ~np.isfinite(eta)], yy[allowed & ~np.isfinite(eta)]])
    return GridField(x=pts[keep, 0], y=pts[keep, 1], eta=np.asarray(values)[keep], kind=np.asarray(kinds)[keep],
                     zero=np.column_stack([xx[zero], yy[zero]]), missing=missing, step=step, exact=bool(exact))


def _crest_lines(points: list, values: list, kinds: list, step: float) -> tuple[list, list, list]:
    """Join the crest points of consecutive rows (less than three grid steps apart) and add points along each join,
    linear in position and eta, a third of a grid step apart (kind ``"ridge"``): a triangulation of scattered
    points would otherwise cut the crest between rows into islands."""
    crest = sorted((p[1], p[0], v) for p, v, k in zip(points, values, kinds, strict=True) if k == "crest")
    for (y0, x0, v0), (y1, x1, v1) in itertools.pairwise(crest):
        gap = max(abs(x1 - x0), abs(y1 - y0))
        if not (0 < y1 - y0 < 1.5 * step and gap < 3 * step):
            continue
        for t in np.linspace(0, 1, int(np.ceil(3 * gap / step)) + 1)[1:-1]:
            points.append((x0 + t * (x1 - x0), y0 + t * (y1 - y0)))
            values.append(v0 + t * (v1 - v0))
            kinds.append("ridge")
    return points, values, kinds


@dataclass(frozen=True)
class RatioField:
    """The data of a B1, C or E map: eta along the angle ``phi = atan2(y, x)``.

    Attributes
    ----------
    phi, eta : numpy.ndarray
        Sorted angles of the computed ratios, the eta = 0 boundary and the optimum, with their eta.
    boundary : numpy.ndarray
        Angles of the eta = 0 boundary.
    span : tuple of float
        The type's angles in the frame (:meth:`~orthorobots.robot.space.ParameterSpace.angle_range`).
    exact : bool
        True when the boundary was bisected (:func:`refined`).
    """

    phi: np.ndarray
    eta: np.ndarray
    boundary: np.ndarray
    span: tuple[float, float]
    exact: bool

    def at(self, phi) -> np.ndarray:
        """eta at the angles ``phi``: linear between the data, held at the end values out to the span."""
        return np.interp(phi, self.phi, self.eta)

    def pieces(self) -> list[tuple[float, float, float, float]]:
        """The linear pieces ``(phi0, phi1, eta0, eta1)`` covering the span (constant beyond the data)."""
        a, b = self.span
        phi = np.r_[min(a, self.phi[0]), self.phi, max(b, self.phi[-1])]
        eta = np.r_[self.eta[0], self.eta, self.eta[-1]]
        return [(phi[k], phi[k + 1], eta[k], eta[k + 1]) for k in range(len(phi) - 1) if phi[k + 1] > phi[k]]

    def zero_spans(self) -> list[tuple[float, float]]:
        """The angles without RDW: pieces whose two ends have eta 0."""
        return _merge([(p0, p1) for p0, p1, e0, e1 in self.pieces() if e0 <= 0 and e1 <= 0])

    def band(self, low: float, high: float) -> list[tuple[float, float]]:
        """The angles where ``low <= eta < high`` (pieces without RDW excluded), from the linear pieces."""
        out = []
        for p0, p1, e0, e1 in self.pieces():
            if e0 <= 0 and e1 <= 0:
                continue
            if e0 == e1:
                if low <= e0 < high:
                    out.append((p0, p1))
                continue
            t = np.clip(sorted(((low - e0) / (e1 - e0), (high - e0) / (e1 - e0))), 0.0, 1.0)
            if t[1] > t[0]:
                out.append((p0 + t[0] * (p1 - p0), p0 + t[1] * (p1 - p0)))
        return _merge(out)

    def crossings(self, level: float) -> list[float]:
        """The angles where eta crosses ``level``."""
        out = []
        for p0, p1, e0, e1 in self.pieces():
            if (e0 - level) * (e1 - level) < 0:
                out.append(p0 + (level - e0) / (e1 - e0) * (p1 - p0))
        return out


def _merge(spans: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """Sorted intervals with the touching ones joined (one polygon each, no seams between them)."""
    out: list[list[float]] = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1] + 1e-12:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return [(a, b) for a, b in out]


def ratio_field(result, best=None) -> RatioField:
    """The :class:`RatioField` of a B1, C or E sweep."""
    sp, options = result.space, result.options
    lo, hi = options.range
    data = result.data
    done = data.status == DONE
    phi = np.arctan2(data.points[done, 1], data.points[done, 0])
    order = np.argsort(phi)
    phi, eta = phi[order], data.eta[done][order]
    exact = refined(result) and len(phi) > 0
    kmin = options.kmin
    boundary = []
    if exact:
        def g(a):
            return peak_kinv(sp.design(hi * math.cos(a), hi * math.sin(a))) - kmin

        positive = np.array([e > 0 or g(a) > 0 for a, e in zip(phi, eta, strict=True)])
        for k in np.flatnonzero(positive[:-1] != positive[1:]):
            boundary.append(_bisect(g, phi[k], phi[k + 1], bool(positive[k])))
    else:
        positive = eta > 0
        boundary = [(phi[k] + phi[k + 1]) / 2 for k in np.flatnonzero(positive[:-1] != positive[1:])]
    extra_phi, extra_eta = list(boundary), [0.0] * len(boundary)
    if best is not None and best.eta > 0:
        extra_phi.append(math.atan2(best.point[1], best.point[0]))
        extra_eta.append(float(best.eta))
    all_phi = np.r_[phi, extra_phi]
    all_eta = np.r_[np.where(positive, np.maximum(eta, 0.0), 0.0), extra_eta]
    order = np.argsort(all_phi, kind="stable")
    return RatioField(phi=all_phi[order], eta=all_eta[order], boundary=np.asarray(boundary),
                      span=sp.angle_range(lo, hi), exact=bool(exact))
