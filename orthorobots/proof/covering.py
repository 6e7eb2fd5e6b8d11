"""The box covering of the joint domain: the leaves of a quadtree over (theta2, theta3), their enclosures, which boxes
touch (across the circle's wrap), and how the enclosures cover a grid of a square.
"""

from __future__ import annotations

import math

import numpy as np

from orthorobots.proof.enclosures import Evaluator
from orthorobots.robot.chain_geometry import ChainGeometry

__all__ = ["MAX_LEVEL", "Covering", "components", "domain"]

_TWO_PI = 2.0 * math.pi
_INITIAL_LEVEL = 4  # 16 x 16 boxes to start
#: Deepest level of the quadtree: box keys pack (level, i, j) in 5 + 28 + 28 bits.
MAX_LEVEL = 27
_GRID = 257  # witness points per side of a square


def domain(geometry: ChainGeometry, joint: int) -> tuple[float, float]:
    """``(lo, width)`` of joint 2 or 3's domain: its limits, or ``(0, 2 pi)`` when it is unlimited."""
    limits = geometry.limits[joint - 1]
    return (0.0, _TWO_PI) if limits is None else (limits[0], limits[1] - limits[0])


_DIRECTIONS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]


def _endpoints(level: np.ndarray, index: np.ndarray, lo: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    step = width / np.exp2(level)  # exact: a power-of-two division
    return lo + index * step, lo + (index + 1) * step


class Covering:
    """The leaves of a quadtree over the (theta2, theta3) domain and their enclosures.

    A box at ``level`` l with indices (i, j) is the closed dyadic box ``[i, i+1] x [j, j+1] * width / 2^l`` of the
    exact domain; its enclosures are computed on ``[c - r, c + r]`` with r padded to contain it despite the rounding
    of its float end points (and, on the circle, the gap between fl(2 pi) and 2 pi).
    """

    def __init__(self, geometry: ChainGeometry, max_boxes: int, progress: bool) -> None:
        from orthorobots._progress import bar  # tqdm, imported on use: the CLI's parsers import this package

        self.evaluate = Evaluator(geometry)
        (self.lo2, self.w2), (self.lo3, self.w3) = domain(geometry, 2), domain(geometry, 3)
        self.torus2, self.torus3 = geometry.limits[1] is None, geometry.limits[2] is None
        self.max_boxes = max_boxes
        self.evaluated = 0
        self.bar = bar(max_boxes, "proof", "box", enabled=progress)
        n = 2**_INITIAL_LEVEL
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        self.level = np.full(n * n, _INITIAL_LEVEL, dtype=np.int64)
        self.i, self.j = i.ravel().astype(np.int64), j.ravel().astype(np.int64)
        self.enc = self._evaluate(self.level, self.i, self.j)

    def close(self) -> None:
        self.bar.close()

    def _evaluate(self, level: np.ndarray, i: np.ndarray, j: np.ndarray) -> dict[str, np.ndarray]:
        a2, b2 = _endpoints(level, i, self.lo2, self.w2)
        a3, b3 = _endpoints(level, j, self.lo3, self.w3)
        c2, c3 = 0.5 * a2 + 0.5 * b2, 0.5 * a3 + 0.5 * b3
        r2 = np.nextafter(np.maximum(b2 - c2, c2 - a2), np.inf) + 4e-16 * (np.abs(c2) + self.w2 + 1.0)
        r3 = np.nextafter(np.maximum(b3 - c3, c3 - a3), np.inf) + 4e-16 * (np.abs(c3) + self.w3 + 1.0)
        e = self.evaluate(c2, r2, c3, r3)
        self.evaluated += len(level)
        self.bar.update(min(len(level), max(self.bar.total - self.bar.n, 0)))
        return {"rho_lo": e.rho.lo, "rho_hi": e.rho.hi, "z_lo": e.z.lo, "z_hi": e.z.hi,
                "nonsingular": e.nonsingular, "kinv_lo": e.kinv_lo, "kinv_hi": e.kinv_hi, "det_sign": e.det_sign,
                "c2": c2, "c3": c3, "a2": a2, "b2": b2, "a3": a3, "b3": b3, "size": np.maximum(b2 - a2, b3 - a3)}

    def __len__(self) -> int:
        return len(self.level)

    def can_split(self, mask: np.ndarray) -> np.ndarray:
        return mask & (self.level < MAX_LEVEL)

    def split(self, mask: np.ndarray) -> None:
        """Replace the boxes of ``mask`` by their four children."""
        keep = ~mask
        lv, i, j = self.level[mask] + 1, 2 * self.i[mask], 2 * self.j[mask]
        lv = np.repeat(lv, 4)
        i = (i[:, None] + np.array([0, 0, 1, 1])).ravel()
        j = (j[:, None] + np.array([0, 1, 0, 1])).ravel()
        new = self._evaluate(lv, i, j)
        self.level = np.concatenate([self.level[keep], lv])
        self.i, self.j = np.concatenate([self.i[keep], i]), np.concatenate([self.j[keep], j])
        self.enc = {k: np.concatenate([v[keep], new[k]]) for k, v in self.enc.items()}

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
        last = 2**self.level - 1
        face = np.zeros(len(self), dtype=bool)
        if not self.torus2:
            face |= (self.i == 0) | (self.i == last)
        if not self.torus3:
            face |= (self.j == 0) | (self.j == last)
        return face

    def edges(self, subset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of touching boxes (closed boxes sharing an edge or a corner, across the circle's wrap) in ``subset``.

        Every leaf looks up, for each of its 8 same-level neighbour cells, that cell and its ancestors among the
        leaves of ``subset``: an equal or larger touching leaf contains one of those cells, and a smaller touching
        leaf finds this one from its side. Returns indices into the covering, each pair once (u < v).
        """
        idx = np.flatnonzero(subset)
        if len(idx) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        level, i, j = self.level[idx], self.i[idx], self.j[idx]
        keys = (level << 56) | (i << 28) | j
        order = np.argsort(keys)
        sorted_keys = keys[order]
        lmin, lmax = int(level.min()), int(level.max())
        us, vs = [], []
        n = np.left_shift(1, level)
        for di, dj in _DIRECTIONS:
            ni, nj = i + di, j + dj
            valid = np.ones(len(idx), dtype=bool)
            if self.torus2:
                ni = np.mod(ni, n)
            else:
                valid &= (ni >= 0) & (ni < n)
            if self.torus3:
                nj = np.mod(nj, n)
            else:
                valid &= (nj >= 0) & (nj < n)
            for k in range(lmax - lmin + 1):
                ok = valid & (level - k >= lmin)
                if not ok.any():
                    break
                key = ((level - k) << 56) | ((ni >> k) << 28) | (nj >> k)
                pos = np.minimum(np.searchsorted(sorted_keys, key), len(idx) - 1)
                hit = ok & (sorted_keys[pos] == key)
                us.append(np.flatnonzero(hit))
                vs.append(order[pos[hit]])
        empty = np.zeros(0, dtype=np.int64)
        u, v = idx[np.concatenate([empty, *us])], idx[np.concatenate([empty, *vs])]
        keep = u != v
        lo, hi = np.minimum(u[keep], v[keep]), np.maximum(u[keep], v[keep])
        pairs = np.sort(lo * len(self) + hi)  # sort-based de-duplication (faster here than np.unique's hashing)
        first = np.ones(len(pairs), dtype=bool)  # no pair at all when no two boxes of the subset touch
        first[1:] = pairs[1:] != pairs[:-1]
        pairs = pairs[first]
        return pairs // len(self), pairs % len(self)

    def coverage(self, mask: np.ndarray, square: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray,
                                                                                               np.ndarray]:
        """How many boxes of ``mask`` have an enclosure containing each point of a grid of ``square``.

        Exact float comparisons (``searchsorted`` on the grid coordinates): a point counted 0 is contained in no
        enclosure of ``mask``. Returns (counts (G, G), grid rho (G,), grid z (G,)).
        """
        r0, r1, z0, z1 = square
        rg = np.clip(r0 + (r1 - r0) * np.arange(_GRID) / (_GRID - 1), r0, r1)
        zg = np.clip(z0 + (z1 - z0) * np.arange(_GRID) / (_GRID - 1), z0, z1)
        rg[-1], zg[-1] = r1, z1
        e = self.enc
        rg, zg = np.maximum.accumulate(rg), np.maximum.accumulate(zg)  # sorted, for searchsorted
        sel = mask & self.meets(square)
        ilo = np.searchsorted(rg, e["rho_lo"][sel], side="left")  # first point >= lo
        ihi = np.searchsorted(rg, e["rho_hi"][sel], side="right") - 1  # last point <= hi
        jlo = np.searchsorted(zg, e["z_lo"][sel], side="left")
        jhi = np.searchsorted(zg, e["z_hi"][sel], side="right") - 1
        ok = (ilo <= ihi) & (jlo <= jhi)
        ilo, ihi, jlo, jhi = ilo[ok], ihi[ok], jlo[ok], jhi[ok]
        diff = np.zeros((_GRID + 1, _GRID + 1), dtype=np.int64)
        np.add.at(diff, (ilo, jlo), 1)
        np.add.at(diff, (ihi + 1, jlo), -1)
        np.add.at(diff, (ilo, jhi + 1), -1)
        np.add.at(diff, (ihi + 1, jhi + 1), 1)
        counts = np.cumsum(np.cumsum(diff, axis=0), axis=1)[:_GRID, :_GRID]
        return counts, rg, zg


def components(gs: np.ndarray, u: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """Connected-component labels (-1 outside ``gs``) of the boxes of ``gs`` joined by the edges (u, v)."""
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
