"""The box covering of the joint domain: the leaves of a binary-split tree over (theta2, theta3), their enclosures,
and which boxes touch (across the circle's wrap); how the enclosures cover a grid of a square is
:mod:`orthorobots.proof.coverage`.

A box is split across both joint axes (four children) or, when one axis makes most of its enclosures' widths, across
that axis only (two children): near a curve of the joint domain that FK maps to a point (the line ``cos t3 = 0`` of
a type E design), boxes stay long along the curve.

The covering keeps the list of touching pairs of its leaves up to date as boxes split (a child touches its siblings
and only those of its parent's neighbours, or of their children, that touch it), so :meth:`Covering.edges` is a
filter. :func:`components` runs the compiled kernel of :mod:`orthorobots.proof._covering_kernels` when
:func:`~orthorobots.proof.enclosures.compiled` says so (the same labels).
"""

from __future__ import annotations

import math

import numpy as np

from orthorobots.proof.enclosures import Evaluator, compiled
from orthorobots.robot.chain_geometry import ChainGeometry

__all__ = ["BOTH", "MAX_LEVEL", "ONE_AXIS", "THETA2", "THETA3", "Covering", "components", "domain", "touching"]

_TWO_PI = 2.0 * math.pi
_INITIAL_LEVEL = 4  # 16 x 16 boxes to start
#: Deepest level of either axis: a box is ``width / 2^level`` along it (indices below 2^27).
MAX_LEVEL = 27
#: Split axes of :meth:`Covering.split`.
THETA2, THETA3, BOTH = 1, 2, 3
#: A box is split across one axis only when that axis's share of its widths exceeds this (:meth:`Covering.axes`).
ONE_AXIS = 0.75


def domain(geometry: ChainGeometry, joint: int) -> tuple[float, float]:
    """``(lo, width)`` of joint 2 or 3's domain: its limits, or ``(0, 2 pi)`` when it is unlimited."""
    limits = geometry.limits[joint - 1]
    return (0.0, _TWO_PI) if limits is None else (limits[0], limits[1] - limits[0])


#: The float enclosures and box data kept per box (:attr:`Covering.enc`), rows of one array; with them the booleans
#: ``nonsingular`` and the integers ``det_sign``.
_FIELDS = ("rho_lo", "rho_hi", "z_lo", "z_hi", "kinv_lo", "kinv_hi", "fk_share3", "eps_share3", "nonsingular_share3",
           "c2", "c3", "a2", "b2", "a3", "b3", "size")


def _view(floats: np.ndarray, nonsingular: np.ndarray, det_sign: np.ndarray) -> dict[str, np.ndarray]:
    """The enclosures by name (rows of ``floats``, no copies)."""
    out = {name: floats[k] for k, name in enumerate(_FIELDS)}
    out["nonsingular"], out["det_sign"] = nonsingular, det_sign
    return out


def _endpoints(level: np.ndarray, index: np.ndarray, lo: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    step = width / np.exp2(level)  # exact: a power-of-two division
    return lo + index * step, lo + (index + 1) * step


def _touch_axis(l1, a1, l2, a2, torus: bool) -> np.ndarray:
    """Whether the closed dyadic intervals ``[a, a + 1] / 2^l`` meet (on the circle when ``torus``)."""
    top = np.maximum(l1, l2)
    lo1, lo2 = a1 << (top - l1), a2 << (top - l2)
    hi1, hi2 = (a1 + 1) << (top - l1), (a2 + 1) << (top - l2)
    meet = (lo1 <= hi2) & (lo2 <= hi1)
    if torus:
        turn = np.left_shift(1, top)
        meet |= ((lo1 <= hi2 + turn) & (lo2 + turn <= hi1)) | ((lo1 <= hi2 - turn) & (lo2 - turn <= hi1))
    return meet


def touching(box1: tuple, box2: tuple, torus2: bool, torus3: bool) -> np.ndarray:
    """Whether the closed boxes ``(l2, i, l3, j)`` (``[i, i + 1] / 2^l2`` times ``[j, j + 1] / 2^l3`` of the domain)
    share an edge or a corner (across the wrap of an unlimited joint), elementwise; a box touches itself."""
    (l2a, ia, l3a, ja), (l2b, ib, l3b, jb) = box1, box2
    return _touch_axis(l2a, ia, l2b, ib, torus2) & _touch_axis(l3a, ja, l3b, jb, torus3)


def _expand(starts: np.ndarray, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(item, start + k)`` for every item and ``k < counts[item]``."""
    item = np.repeat(np.arange(len(counts)), counts)
    offset = np.arange(len(item)) - np.repeat(np.cumsum(counts) - counts, counts)
    return item, starts[item] + offset


class Covering:
    """The leaves of a tree of boxes over the (theta2, theta3) domain and their enclosures.

    A box ``(l2, i, l3, j)`` is the closed dyadic box ``[i, i+1] * w2 / 2^l2`` times ``[j, j+1] * w3 / 2^l3`` of the
    exact domain; its enclosures are computed on ``[c - r, c + r]`` with r padded to contain it despite the rounding
    of its float end points (and, on the circle, the gap between fl(2 pi) and 2 pi).
    """

    def __init__(self, geometry: ChainGeometry, max_boxes: int, progress: bool) -> None:
        from orthorobots._progress import bar  # tqdm, imported on use: the CLI's parsers import this package

        self.evaluate = Evaluator(geometry)
        (self.lo2, self.w2), (self.lo3, self.w3) = domain(geometry, 2), domain(geometry, 3)
        self.torus2, self.torus3 = geometry.limits[1] is None, geometry.limits[2] is None
        self.max_boxes = max_boxes
        #: Which new boxes are tried by the determinant when the Weyl bound leaves their nonsingularity open: all
        #: (True), none (False: the conditioning argument needs ``k^-1`` bounds), or those whose enclosures meet a
        #: square (the singularity argument's).
        self.determinant: bool | tuple = True
        self.evaluated = 0
        self.smallest = math.inf  # width in radians of the smallest box evaluated (the larger side)
        # The budget is a cap, not the work a proof expects (most take a few percent of it): no total, hence no
        # percentage or time left computed from it.
        self.bar = bar(None, f"proof (budget {max_boxes} boxes)", "box", enabled=progress)
        n = 2**_INITIAL_LEVEL
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        self.l2 = np.full(n * n, _INITIAL_LEVEL, dtype=np.int64)
        self.l3 = self.l2.copy()
        self.i, self.j = i.ravel().astype(np.int64), j.ravel().astype(np.int64)
        self._store(*self._evaluate(self.l2, self.i, self.l3, self.j))
        # Touching leaves (u < v): the grid neighbours (across the wrap too), kept where they touch.
        u = np.repeat(np.arange(n * n), 8)
        di, dj = np.array([-1, -1, -1, 0, 0, 1, 1, 1]), np.array([-1, 0, 1, -1, 1, -1, 0, 1])
        v = (np.mod(self.i[u] + np.tile(di, n * n), n) * n + np.mod(self.j[u] + np.tile(dj, n * n), n))
        pairs = np.unique(np.minimum(u, v) * n * n + np.maximum(u, v))
        u, v = pairs // (n * n), pairs % (n * n)
        meet = (u != v) & touching(self.box(u), self.box(v), self.torus2, self.torus3)
        self.eu, self.ev = u[meet].astype(np.int64), v[meet].astype(np.int64)
        self.watchers: list = []  # GridCoverage objects, told of every split

    def close(self) -> None:
        self.bar.close()

    def box(self, index) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(l2, i, l3, j)`` of the leaves ``index``."""
        return self.l2[index], self.i[index], self.l3[index], self.j[index]

    @property
    def level(self) -> np.ndarray:
        """The level of each leaf's longer side (``min(l2, l3)``): how coarse it is."""
        return np.minimum(self.l2, self.l3)

    def _evaluate(self, l2: np.ndarray, i: np.ndarray, l3: np.ndarray, j: np.ndarray) -> tuple[np.ndarray, ...]:
        """The enclosures of new boxes: ``(floats (len(_FIELDS), n), nonsingular, det_sign)``."""
        a2, b2 = _endpoints(l2, i, self.lo2, self.w2)
        a3, b3 = _endpoints(l3, j, self.lo3, self.w3)
        c2, c3 = 0.5 * a2 + 0.5 * b2, 0.5 * a3 + 0.5 * b3
        r2 = np.nextafter(np.maximum(b2 - c2, c2 - a2), np.inf) + 4e-16 * (np.abs(c2) + self.w2 + 1.0)
        r3 = np.nextafter(np.maximum(b3 - c3, c3 - a3), np.inf) + 4e-16 * (np.abs(c3) + self.w3 + 1.0)
        e = self.evaluate(c2, r2, c3, r3, self.determinant)
        self.evaluated += len(l2)
        self.smallest = min(self.smallest, float(np.maximum(b2 - a2, b3 - a3).min()))
        self.bar.update(min(len(l2), max(self.max_boxes - self.bar.n, 0)))
        floats = np.stack([e.rho.lo, e.rho.hi, e.z.lo, e.z.hi, e.kinv_lo, e.kinv_hi, e.fk_share3, e.eps_share3,
                           e.nonsingular_share3, c2, c3, a2, b2, a3, b3, np.maximum(b2 - a2, b3 - a3)])
        return floats, e.nonsingular, e.det_sign

    def _store(self, floats: np.ndarray, nonsingular: np.ndarray, det_sign: np.ndarray) -> None:
        self._floats, self._nonsingular, self._det_sign = floats, nonsingular, det_sign
        self.enc = _view(floats, nonsingular, det_sign)

    def __len__(self) -> int:
        return len(self.l2)

    def can_split(self, mask: np.ndarray) -> np.ndarray:
        return mask & ((self.l2 < MAX_LEVEL) | (self.l3 < MAX_LEVEL))

    def axes(self, mask: np.ndarray, decides: str = "conditioning") -> np.ndarray:
        """How to split the boxes of ``mask``: across the axis whose share of their widths exceeds :data:`ONE_AXIS`,
        else across both; never past :data:`MAX_LEVEL`.

        The share of theta3 is the mean of its shares of the FK terms and of the test that ``decides``:
        ``"conditioning"`` (the Weyl radius, which bounds ``k^-1``) or ``"singularity"`` (the test that proves a box
        nonsingular); see :class:`~orthorobots.proof.enclosures.Enclosures`.
        """
        e = self.enc
        other = e["eps_share3"] if decides == "conditioning" else e["nonsingular_share3"]
        share3 = 0.5 * e["fk_share3"][mask] + 0.5 * other[mask]
        axes = np.where(share3 > ONE_AXIS, THETA3, np.where(share3 < 1.0 - ONE_AXIS, THETA2, BOTH))
        axes = np.where(self.l2[mask] >= MAX_LEVEL, axes & THETA3, axes)
        return np.where(self.l3[mask] >= MAX_LEVEL, axes & THETA2, axes)

    def split(self, mask: np.ndarray, axes: np.ndarray | None = None) -> None:
        """Replace the boxes of ``mask`` by their children (appended in the order of ``mask``, two or four each).

        Parameters
        ----------
        mask : ndarray of bool
            Boxes that :meth:`can_split`.
        axes : ndarray of int, optional
            Per box of ``mask``: :data:`THETA2`, :data:`THETA3` or :data:`BOTH`; default ``axes(mask)``.
        """
        axes = self.axes(mask) if axes is None else np.asarray(axes, dtype=np.int64)
        halve2, halve3 = (axes & THETA2) > 0, (axes & THETA3) > 0
        count = np.where(halve2 & halve3, 4, 2)
        parent, _ = _expand(np.zeros(len(count), dtype=np.int64), count)
        k = np.arange(len(parent)) - np.repeat(np.cumsum(count) - count, count)  # child rank within its parent
        h2, h3 = halve2[parent], halve3[parent]
        step2 = np.where(h2, np.where(h3, k // 2, k), 0)  # (0,0) (0,1) (1,0) (1,1), or (0) (1) along one axis
        step3 = np.where(h3, np.where(h2, k % 2, k), 0)
        l2, i, l3, j = (x[mask][parent] for x in (self.l2, self.i, self.l3, self.j))
        l2, i = l2 + h2, np.where(h2, 2 * i + step2, i)
        l3, j = l3 + h3, np.where(h3, 2 * j + step3, j)
        floats, nonsingular, det_sign = self._evaluate(l2, i, l3, j)
        if self.watchers:
            gone = np.flatnonzero(mask)
            old, new = _view(self._floats.take(gone, axis=1), self._nonsingular[gone], self._det_sign[gone]), \
                _view(floats, nonsingular, det_sign)
            for watcher in self.watchers:
                watcher.replaced(old, new)
        self.eu, self.ev = self._split_edges(mask, count, (l2, i, l3, j))
        keep = np.flatnonzero(~mask)
        self.l2, self.i = np.concatenate([self.l2[keep], l2]), np.concatenate([self.i[keep], i])
        self.l3, self.j = np.concatenate([self.l3[keep], l3]), np.concatenate([self.j[keep], j])
        self._store(np.concatenate([self._floats.take(keep, axis=1), floats], axis=1),
                    np.concatenate([self._nonsingular[keep], nonsingular]),
                    np.concatenate([self._det_sign[keep], det_sign]))

    def discard(self, mask: np.ndarray) -> None:
        """Drop the leaves of ``mask`` and their touching pairs, for an argument that will never look at them again
        (the covering then covers part of the domain only). Watchers keep their counts of them."""
        keep = np.flatnonzero(~mask)
        index = np.cumsum(~mask) - 1
        both = ~mask[self.eu] & ~mask[self.ev]
        self.eu, self.ev = index[self.eu[both]], index[self.ev[both]]
        self.l2, self.i, self.l3, self.j = (x[keep] for x in (self.l2, self.i, self.l3, self.j))
        self._store(self._floats.take(keep, axis=1), self._nonsingular[keep], self._det_sign[keep])

    def _split_edges(self, mask: np.ndarray, count: np.ndarray, children: tuple) -> tuple[np.ndarray, np.ndarray]:
        """The touching pairs after :meth:`split` of ``mask`` (``count`` children each, ``children`` their
        ``(l2, i, l3, j)``), from those before (in no particular order)."""
        if compiled():
            from orthorobots.proof import _covering_kernels

            return _covering_kernels.split_edges(mask, count, *children, self.l2, self.i, self.l3, self.j, self.eu,
                                                 self.ev, self.torus2, self.torus3)
        kept = int(len(mask) - mask.sum())
        index = np.cumsum(~mask) - 1  # new index of a kept box
        first = np.zeros(len(mask), dtype=np.int64)  # first child (among the children) of a split box
        first[mask] = np.cumsum(count) - count
        number = np.zeros(len(mask), dtype=np.int64)
        number[mask] = count
        u, v = self.eu, self.ev
        su, sv = mask[u], mask[v]
        us, vs = [index[u[~su & ~sv]]], [index[v[~su & ~sv]]]
        for a in range(3):  # siblings all touch: pairs (a, b), a < b < count
            for b in range(a + 1, 4):
                has = count > b
                us.append(kept + (np.cumsum(count) - count)[has] + a)
                vs.append(kept + (np.cumsum(count) - count)[has] + b)
        one = su ^ sv  # a split box p and a kept neighbour w: which children of p touch w
        p, w = np.where(su[one], u[one], v[one]), np.where(su[one], v[one], u[one])
        item, child = _expand(first[p], number[p])
        w = w[item]
        meet = touching(tuple(x[child] for x in children), self.box(w), self.torus2, self.torus3)
        us.append(kept + child[meet])
        vs.append(index[w[meet]])
        both = su & sv  # two split neighbours: which of their children touch
        p, q = u[both], v[both]
        item, a = _expand(first[p], number[p])
        item, b = _expand(first[q][item], number[q][item])
        a = a[item]
        meet = touching(tuple(x[a] for x in children), tuple(x[b] for x in children), self.torus2, self.torus3)
        us.append(kept + a[meet])
        vs.append(kept + b[meet])
        u, v = np.concatenate(us), np.concatenate(vs)
        return np.minimum(u, v), np.maximum(u, v)

    # -- relations between boxes and squares ------------------------------------------------------------------------
    def meets(self, square: tuple[float, float, float, float]) -> np.ndarray:
        r0, r1, z0, z1 = square
        e = self.enc
        return (e["rho_lo"] <= r1) & (e["rho_hi"] >= r0) & (e["z_lo"] <= z1) & (e["z_hi"] >= z0)

    def inside(self, square: tuple[float, float, float, float]) -> np.ndarray:
        r0, r1, z0, z1 = square
        e = self.enc
        return (e["rho_lo"] >= r0) & (e["rho_hi"] <= r1) & (e["z_lo"] >= z0) & (e["z_hi"] <= z1)

    def diameter(self) -> np.ndarray:
        e = self.enc
        return np.maximum(e["rho_hi"] - e["rho_lo"], e["z_hi"] - e["z_lo"])

    def on_face(self) -> np.ndarray:
        """Boxes touching a joint-limit face of the domain."""
        face = np.zeros(len(self), dtype=bool)
        if not self.torus2:
            face |= (self.i == 0) | (self.i == 2**self.l2 - 1)
        if not self.torus3:
            face |= (self.j == 0) | (self.j == 2**self.l3 - 1)
        return face

    def edges(self, subset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of touching boxes (closed boxes sharing an edge or a corner, across the circle's wrap) in ``subset``:
        indices into the covering, each pair once (u < v), in no particular order."""
        both = subset[self.eu] & subset[self.ev]
        return self.eu[both], self.ev[both]

    def coverage(self, mask: np.ndarray, square: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray,
                                                                                               np.ndarray]:
        """How many boxes of ``mask`` have an enclosure containing each point of a grid of ``square``.

        Exact float comparisons (``searchsorted`` on the grid coordinates): a point counted 0 is contained in no
        enclosure of ``mask``. Returns (counts (G, G), grid rho (G,), grid z (G,)).
        """
        from orthorobots.proof.coverage import grid, prefix, rectangles

        rg, zg = grid(square)
        e = self.enc
        sel = mask & self.meets(square)
        return prefix(rectangles({k: e[k][sel] for k in ("rho_lo", "rho_hi", "z_lo", "z_hi")}, rg, zg)), rg, zg


def components(gs: np.ndarray, u: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """Connected-component labels (-1 outside ``gs``) of the boxes of ``gs`` joined by the edges (u, v), numbered by
    their smallest box."""
    if compiled():
        from orthorobots.proof import _covering_kernels

        return _covering_kernels.components(np.asarray(gs, dtype=bool), u, v)
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components

    labels = np.full(n, -1, dtype=np.int64)
    idx = np.flatnonzero(gs)
    if len(idx) == 0:
        return labels
    local = np.full(n, -1, dtype=np.int64)
    local[idx] = np.arange(len(idx))
    both = gs[u] & gs[v]
    graph = coo_matrix((np.ones(int(both.sum())), (local[u[both]], local[v[both]])), shape=(len(idx), len(idx)))
    _, lab = connected_components(graph, directed=False)
    labels[idx] = lab
    return labels
