"""The conditioning argument: every point of a square has an IK solution with ``k^-1 > kmin`` (posture ``any``), or
one connected IK branch with ``k^-1 > kmin`` covers it (posture ``fixed``).

A box is *good* when it is proven nonsingular with a ``k^-1`` lower bound above ``kmin``. For a (sub-)square s, let
``G_s`` be the good boxes whose FK enclosure meets s; a connected component C of ``G_s`` (boxes touching by an edge or
a corner, across the circle's wrap) is accepted when no box of C touches a non-good box whose enclosure meets s or a
joint-limit face, and some box of C has its enclosure inside s. Then FK(C) contains s: FK is a local diffeomorphism on
C, the boundary of FK(C) lies in FK(boundary of C), which misses s, and s is connected. With ``posture="any"`` the
square may be split into sub-squares, each with its own component; ``posture="fixed"`` needs one component for the
whole square (one connected IK branch with ``k^-1 > kmin``).

Refuted by a point of the square contained in no FK enclosure of a box that is not proven bad (``k^-1`` upper bound
< kmin): every IK solution of that point, if any, has ``k^-1 < kmin``.

This argument says nothing about the *other* preimages of the square: a singular configuration may still map into it.
:func:`orthorobots.proof.prove.prove_rdw` adds the singularity-free argument (:mod:`orthorobots.proof.singularity`).
"""

from __future__ import annotations

import numpy as np

from orthorobots.proof.coverage import GridCoverage
from orthorobots.proof.covering import BOTH, Covering, components
from orthorobots.proof.enclosures import compiled
from orthorobots.proof.singularity import Square
from orthorobots.robot.chain_geometry import ChainGeometry

__all__ = ["ACCEPT", "KEEP", "SPLIT", "assess", "conditioning", "conditioning_claim"]

_MIN_SUBSQUARE = 2.0**-10  # smallest sub-square edge, relative to the square
_SPLIT = 16  # split a sub-square when violations inside it are this many times smaller than it
#: Points per side of the grid of a sub-square on which the candidate component's coverage is checked (posture
#: "any"): the undecided boxes over a point it leaves uncovered are refined, when at least _COVER_LAG levels coarser
#: than the candidate's violations (another branch develops, behind the candidate).
_COVER_GRID = 4
_COVER_LAG = 2


def conditioning_claim(kmin: float, posture: str) -> str:
    """What "proved" means for the conditioning argument, in words."""
    if posture == "any":
        return f"every point of the square has an IK solution with k^-1 > {kmin:g}"
    return f"one connected set of configurations with k^-1 > {kmin:g} (one IK branch) covers the square"


def _as_pair(s: Square, unit: float) -> tuple[tuple[float, float], tuple[float, float]]:
    """``((rho0, rho1), (z0, z1))`` in model lengths."""
    return (float(s[0]) * unit, float(s[1]) * unit), (float(s[2]) * unit, float(s[3]) * unit)


def _suspects(box: _Boxes, nongood_counts: np.ndarray, good_counts: np.ndarray, rg: np.ndarray, zg: np.ndarray,
              limit: int = 16) -> np.ndarray:
    """Boxes to refine in search of a refutation (local indices of ``box``): the boxes not proven bad whose
    enclosures contain one of the grid points of the square (at most ``limit``, the least covered by boxes not proven
    bad, the first in grid order among equals) that no good box's enclosure contains."""
    flat = np.flatnonzero(good_counts.ravel() == 0)
    mask = np.zeros(len(box), dtype=bool)
    if len(flat) == 0:
        return mask
    values = nongood_counts.ravel()[flat]
    if len(flat) > limit:  # the first ``limit`` of a stable sort by value, without sorting them all
        kth = np.partition(values, limit - 1)[limit - 1]
        take = np.concatenate([np.flatnonzero(values < kth), np.flatnonzero(values == kth)])[:limit]
        flat, values = flat[take], values[take]
    flat = flat[np.lexsort((flat, values))]
    r, z = rg[flat // len(zg)], zg[flat % len(zg)]
    near = np.flatnonzero(~box.bad & (box.rho_lo <= r.max()) & (box.rho_hi >= r.min()) & (box.z_lo <= z.max())
                          & (box.z_hi >= z.min()))
    hit = ((box.rho_lo[near, None] <= r) & (box.rho_hi[near, None] >= r) & (box.z_lo[near, None] <= z)
           & (box.z_hi[near, None] >= z))
    mask[near[hit.any(axis=1)]] = True
    return mask


def _children(s: Square) -> list[Square]:
    r0, r1, z0, z1 = s
    rm, zm = 0.5 * r0 + 0.5 * r1, 0.5 * z0 + 0.5 * z1
    return [(r0, rm, z0, zm), (r0, rm, zm, z1), (rm, r1, z0, zm), (rm, r1, zm, z1)]


class _Boxes:
    """The boxes whose enclosures meet the square, with what the conditioning argument reads of them (local indices
    ``0 .. n-1``; :attr:`index` maps them to the covering)."""

    def __init__(self, cov: Covering, s_out: Square, kmin: float) -> None:
        e = cov.enc
        self.root = s_out
        self.index = np.flatnonzero(cov.meets(s_out))
        local = np.full(len(cov), -1, dtype=np.int64)
        local[self.index] = np.arange(len(self.index))
        u, v = cov.edges(local >= 0)
        self.u, self.v = local[u], local[v]
        for key in ("rho_lo", "rho_hi", "z_lo", "z_hi", "a2", "b2", "a3", "b3"):
            setattr(self, key, e[key][self.index])
        self.good = e["nonsingular"][self.index] & (e["kinv_lo"][self.index] > kmin)
        self.bad = e["kinv_hi"][self.index] < kmin
        self.face = cov.on_face()[self.index]
        self.level = cov.level[self.index]
        self.diameter = cov.diameter()[self.index]

    def __len__(self) -> int:
        return len(self.index)

    def meets(self, s: Square) -> np.ndarray:
        return (self.rho_lo <= s[1]) & (self.rho_hi >= s[0]) & (self.z_lo <= s[3]) & (self.z_hi >= s[2])

    def inside(self, s: Square) -> np.ndarray:
        return (self.rho_lo >= s[0]) & (self.rho_hi <= s[1]) & (self.z_lo >= s[2]) & (self.z_hi <= s[3])

    def containing(self, point: tuple[float, float]) -> np.ndarray:
        """Boxes whose joint box contains ``point = (theta2, theta3)``."""
        t2, t3 = point
        return (self.a2 <= t2) & (t2 <= self.b2) & (self.a3 <= t3) & (t3 <= self.b3)


#: What :func:`assess` decides for a sub-square.
KEEP, SPLIT, ACCEPT = 0, 1, 2


def assess(box: _Boxes, squares: np.ndarray, nodes: np.ndarray, focus: np.ndarray, focused: bool, divide: bool,
           min_edge: float) -> tuple[np.ndarray, ...]:
    """One round of the conditioning argument on every pending sub-square (the reference of
    :func:`orthorobots.proof._conditioning_kernels.assess`).

    For each sub-square s: accept it when a connected component of the good boxes meeting s has a box inside s and no
    taint (a box on a joint-limit face, or touching a non-good box that meets s); otherwise choose the boxes to refine
    and whether to split s.

    Parameters
    ----------
    box : _Boxes
    squares : ndarray, shape (P, 4)
        The pending sub-squares ``(rho0, rho1, z0, z1)``.
    nodes : ndarray, shape (P, 3)
        Their places ``(depth, X, Y)`` in the dyadic tree of the square (used by the compiled kernel to find the boxes
        meeting each one).
    focus : ndarray, shape (P, 2)
        A joint point ``(theta2, theta3)`` of the component refined the round before, NaN for none, inf when the
        sub-square is as small as allowed and its candidate did not cover it (every component is refined then).
    focused : bool
        Refine one candidate component per sub-square (posture "any").
    divide : bool
        Sub-squares may be split (posture "any").
    min_edge : float
        Smallest edge of a sub-square.

    Returns
    -------
    refine : ndarray of bool, shape (n,)
        Boxes to split.
    needed : ndarray of bool, shape (n,)
        Boxes that meet a sub-square not accepted (the only ones later rounds look at).
    kind : ndarray of int, shape (P,)
        :data:`KEEP`, :data:`SPLIT` or :data:`ACCEPT`.
    chosen : ndarray of int, shape (P,)
        For ACCEPT: a box inside the sub-square of the accepted component (local index), else -1.
    focus : ndarray, shape (P, 2)
        The new focus points.
    """
    n = len(box)
    refine = np.zeros(n, dtype=bool)
    needed = np.zeros(n, dtype=bool)
    kind = np.full(len(squares), KEEP, dtype=np.int64)
    chosen = np.full(len(squares), -1, dtype=np.int64)
    new_focus = np.full((len(squares), 2), np.nan)
    for q, s in enumerate(squares):
        ms = box.meets(s)
        inside = box.inside(s)
        keep = ms[box.u] & ms[box.v]
        u, v = box.u[keep], box.v[keep]
        gs, ngs = box.good & ms, ~box.good & ms
        a, b = gs[u] & ngs[v], gs[v] & ngs[u]
        tainted = gs & box.face
        tainted[u[a]] = True
        tainted[v[b]] = True
        labels = components(gs, u, v, n)
        ncomp = int(labels.max()) + 1 if n else 0
        has_inside = np.zeros(ncomp, dtype=bool)
        has_taint = np.zeros(ncomp, dtype=bool)
        has_inside[labels[gs & inside]] = True
        has_taint[labels[tainted]] = True
        accepted = np.flatnonzero(has_inside & ~has_taint)
        if len(accepted):
            kind[q], chosen[q] = ACCEPT, np.flatnonzero((labels == accepted[0]) & inside)[0]
            continue
        needed |= ms
        candidates = np.flatnonzero(has_inside)
        stuck = np.isinf(focus[q, 0])  # a candidate could not cover a smallest sub-square: refine them all
        focused_here = focused and len(candidates) > 0 and not stuck
        mine = np.zeros(n, dtype=bool)  # the non-good boxes touching the chosen component
        if focused_here:
            inside_taint = np.bincount(labels[tainted & inside], minlength=ncomp)
            inside_count = np.bincount(labels[gs & inside], minlength=ncomp)
            here = box.containing(focus[q]) & gs if not np.isnan(focus[q, 0]) else np.zeros(n, dtype=bool)
            sticky = int(labels[np.flatnonzero(here)[0]]) if here.any() else -1
            best = _focus(candidates, inside_taint, inside_count, sticky)
            member = labels == best
            k = np.flatnonzero(member & inside)[0]
            new_focus[q] = (0.5 * box.a2[k] + 0.5 * box.b2[k], 0.5 * box.a3[k] + 0.5 * box.b3[k])
            mine[v[a & member[u]]] = True
            mine[u[b & member[v]]] = True
            violation = (tainted & member) | mine
            cand = np.zeros(n, dtype=bool)
            tainted_comp = member
        else:
            partners = np.zeros(n, dtype=bool)
            partners[v[a]] = True
            partners[u[b]] = True
            violation = tainted | partners
            cand = ~box.good & ~box.bad & ms
            tainted_comp = gs.copy()
            tainted_comp[gs] = has_taint[labels[gs]]
        # A taint goes away when the non-good boxes it touches are refined (their children are good, or miss s):
        # refine those, and the good boxes tainted by a joint-limit face, not the good boxes they touch.
        cand |= violation & (~gs | box.face)
        edge = max(s[1] - s[0], s[3] - s[2])
        # No clean component reaches inside s: shrink the enclosures of the clean components, or of all the boxes
        # meeting s when no component reaches inside s either.
        clean = gs.copy()
        clean[gs] = ~has_taint[labels[gs]]
        pool = clean if clean.any() else (gs if gs.any() else ms) if not has_inside.any() else clean
        if pool.any():
            large = pool & (box.diameter > edge / 2)
            cand |= large if large.any() else pool & (box.level == box.level[pool].min())
        if violation.any():  # good boxes straddling s in tainted components, much coarser than the taint
            finest = int(box.level[violation].max())
            cand |= tainted_comp & ~inside & (box.level < finest - 3)
            if focused_here:  # what the candidate's good boxes leave uncovered, another branch must cover
                cand |= _uncovered(box, s, member, ~box.good & ~box.bad & ms) & (box.level < finest - _COVER_LAG)
        refine |= cand
        # A k^-1 = kmin curve seems to cross s (small violating boxes inside it): split s.
        small = box.diameter < edge / _SPLIT
        crossing = violation & inside & small
        if divide and crossing.any() and edge / 2 >= min_edge:
            kind[q] = SPLIT
        elif focused and (stuck or (focused_here and (mine & inside & small).any())):
            new_focus[q] = np.inf  # the candidate's boundary crosses a smallest sub-square: refine every component
    return refine, needed, kind, chosen, new_focus


def _grid_cells(box: _Boxes, s: Square, sel: np.ndarray) -> tuple[np.ndarray, ...]:
    """The index ranges ``[a0, a1] x [b0, b1]`` of the points of the :data:`_COVER_GRID` grid of ``s`` inside the
    enclosures of the boxes ``sel`` (empty when ``a0 > a1`` or ``b0 > b1``)."""
    last = _COVER_GRID - 1
    step_r, step_z = (s[1] - s[0]) / last, (s[3] - s[2]) / last
    a0 = np.maximum(np.ceil((box.rho_lo[sel] - s[0]) / step_r).astype(np.int64), 0)
    a1 = np.minimum(np.floor((box.rho_hi[sel] - s[0]) / step_r).astype(np.int64), last)
    b0 = np.maximum(np.ceil((box.z_lo[sel] - s[2]) / step_z).astype(np.int64), 0)
    b1 = np.minimum(np.floor((box.z_hi[sel] - s[2]) / step_z).astype(np.int64), last)
    return a0, a1, b0, b1


def _uncovered(box: _Boxes, s: Square, cover: np.ndarray, test: np.ndarray) -> np.ndarray:
    """The boxes of ``test`` whose enclosures contain a point of the :data:`_COVER_GRID` grid of ``s`` that no
    enclosure of the boxes of ``cover`` contains."""
    side = _COVER_GRID + 1
    a0, a1, b0, b1 = _grid_cells(box, s, cover)
    ok = (a0 <= a1) & (b0 <= b1)
    diff = np.zeros((side, side), dtype=np.int64)
    for rows, cols, sign in ((a0, b0, 1), (a1 + 1, b1 + 1, 1), (a1 + 1, b0, -1), (a0, b1 + 1, -1)):
        np.add.at(diff, (rows[ok], cols[ok]), sign)
    missing = np.cumsum(np.cumsum(diff, axis=0), axis=1)[:-1, :-1] == 0
    out = np.zeros(len(box), dtype=bool)
    if not missing.any():
        return out
    count = np.zeros((side, side), dtype=np.int64)
    count[1:, 1:] = np.cumsum(np.cumsum(missing, axis=0), axis=1)
    idx = np.flatnonzero(test)
    a0, a1, b0, b1 = _grid_cells(box, s, idx)
    ok = (a0 <= a1) & (b0 <= b1)
    a0, a1, b0, b1, idx = a0[ok], a1[ok], b0[ok], b1[ok], idx[ok]
    out[idx[count[a1 + 1, b1 + 1] - count[a0, b1 + 1] - count[a1 + 1, b0] + count[a0, b0] > 0]] = True
    return out


def _focus(candidates: np.ndarray, inside_taint: np.ndarray, inside_count: np.ndarray, sticky: int) -> int:
    """The component to refine for a sub-square (posture "any"): one without taint inside the sub-square first, then
    the one refined the round before (``sticky``), then the one with the most boxes inside, then the first."""
    return int(min(candidates, key=lambda c: (inside_taint[c] > 0, c != sticky, -inside_count[c], c)))


def conditioning(cov: Covering, geometry: ChainGeometry, s_out: Square, s_in: Square, start: int, budget: int,
                 kmin: float, posture: str) -> tuple[str, tuple[float, float] | None, str, tuple[dict, ...]]:
    """Refine ``cov`` until the claim of :func:`conditioning_claim` is proved or refuted on the square.

    Refinement goes where the decision is made (:func:`assess`). A taint goes away when the non-good boxes it touches
    are refined (their children are good, or miss the sub-square), so those are refined, not the good boxes. Under
    ``posture="any"`` one sub-square needs one clean component, so only one candidate is refined at a time
    (:func:`_focus`), with the undecided boxes over the points of the sub-square that it leaves uncovered (two levels
    behind it: another branch may be needed where a seam crosses the square); a sub-square is split when violating
    boxes inside it are small (each part may then be covered by another component, and the parts away from the hard
    places are accepted early). Under ``posture="fixed"`` every component is refined. Boxes that meet no pending
    sub-square are dropped from the covering.

    Parameters
    ----------
    cov : Covering
        Of ``geometry`` (normalized); refined in place.
    geometry : ChainGeometry
    s_out, s_in : Square
        The square in the units of ``geometry``, rounded outward (for the proof) and inward (for witnesses).
    start, budget : int
        Stop ("undecided") before ``cov.evaluated - start`` would exceed ``budget``.
    kmin : float
    posture : {"any", "fixed"}

    Returns
    -------
    status, witness, explanation, components
        ``components``: per proved sub-square, ``subsquare`` (model lengths), ``det_sign`` and ``configuration``.
    """
    determinant, cov.determinant = cov.determinant, False  # a good box is proven nonsingular by its k^-1 bound
    try:
        return _rounds(cov, geometry.unit, s_out, s_in, start, budget, kmin, posture)
    finally:
        cov.determinant = determinant


def _rounds(cov: Covering, unit: float, s_out: Square, s_in: Square, start: int, budget: int, kmin: float,
            posture: str) -> tuple[str, tuple[float, float] | None, str, tuple[dict, ...]]:
    """The rounds of :func:`conditioning`: assess every pending sub-square, look for a refutation, refine."""
    pending = np.array([s_out], dtype=float)
    nodes = np.zeros((1, 3), dtype=np.int64)
    focus = np.full((1, 2), np.nan)
    done: list[dict] = []
    min_edge = _MIN_SUBSQUARE * max(s_out[1] - s_out[0], s_out[3] - s_out[2])
    run = assess
    if compiled():
        from orthorobots.proof import _conditioning_kernels

        run = _conditioning_kernels.assess
    tests = {"nonbad": lambda e: ~(e["kinv_hi"] < kmin), "good": lambda e: e["nonsingular"] & (e["kinv_lo"] > kmin),
             "reach": lambda e: np.ones(len(e["rho_lo"]), dtype=bool)}
    with GridCoverage(cov, s_in, tests) as grid:
        while True:
            box = _Boxes(cov, s_out, kmin)
            refine, needed, kind, chosen, focus = run(box, pending, nodes, focus, posture == "any",
                                                      posture == "any", min_edge)
            pending, nodes, focus = _next(cov, box, pending, nodes, focus, kind, chosen, done, unit)
            if not len(pending):
                return ("proved", None, f"{len(done)} sub-square(s), each covered by one connected set of good "
                        "boxes", tuple(done))
            counts, rg, zg = grid.counts("nonbad"), grid.rg, grid.zg
            if counts.min() == 0:
                a_, b_ = np.argwhere(counts == 0)[0]
                point = (float(rg[a_] * unit), float(zg[b_] * unit))
                what = "no configuration reaches it" if grid.counts("reach")[a_, b_] == 0 else \
                    f"every box whose FK enclosure contains it has k^-1 < {kmin:g}: every IK solution is worse"
                return "refuted", point, what, tuple(done)
            refine |= _suspects(box, counts, grid.counts("good"), rg, zg)
            # Boxes that meet no pending sub-square are never looked at again: drop them (the coverage counts of
            # the refutation keep them).
            keep = np.zeros(len(cov), dtype=bool)
            keep[box.index[needed | refine]] = True
            cov.discard(~keep)
            split = cov.can_split(refine[needed | refine])
            axes = cov.axes(split, "conditioning")
            if not split.any() or cov.evaluated - start + int(np.where(axes == BOTH, 4, 2).sum()) > budget:
                return ("undecided", None, f"box budget used up ({cov.evaluated - start} of {budget} boxes), "
                        f"{len(pending)} sub-square(s) unproven, the first {_as_pair(tuple(pending[0]), unit)}",
                        tuple(done))
            cov.split(split, axes)


def _next(cov: Covering, box: _Boxes, pending: np.ndarray, nodes: np.ndarray, focus: np.ndarray, kind: np.ndarray,
          chosen: np.ndarray, done: list[dict], unit: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Record the accepted sub-squares in ``done``; the sub-squares still pending (split ones replaced by their four
    children), their places in the dyadic tree and their focus points."""
    e = cov.enc
    for q in np.flatnonzero(kind == ACCEPT):
        k = box.index[chosen[q]]
        done.append({"subsquare": _as_pair(tuple(pending[q]), unit), "det_sign": int(e["det_sign"][k]),
                     "configuration": (float(e["c2"][k]), float(e["c3"][k]))})
    rows, places, points = [], [], []
    for q in np.flatnonzero(kind != ACCEPT):
        if kind[q] == SPLIT:
            d, x, y = nodes[q]
            rows.extend(_children(tuple(pending[q])))
            places.extend([(d + 1, 2 * x + i, 2 * y + j) for i in (0, 1) for j in (0, 1)])
            points.extend([(np.nan, np.nan)] * 4)
        else:
            rows.append(tuple(pending[q]))
            places.append(tuple(nodes[q]))
            points.append(tuple(focus[q]))
    return (np.array(rows, dtype=float).reshape(-1, 4), np.array(places, dtype=np.int64).reshape(-1, 3),
            np.array(points, dtype=float).reshape(-1, 2))
