"""Compiled kernel (numba) of one round of the conditioning argument: the loop form of
:func:`orthorobots.proof.conditioning.assess` over all pending sub-squares.

The numpy function is the truth: this kernel makes the same decisions (the same comparisons of the same floats, the
same integer bookkeeping; components numbered by their smallest box, ties broken the same way), so a proof takes
the same boxes under both engines (``tests/test_enclosure_kernels.py`` runs proofs under both and compares them).
What it adds is speed: the boxes meeting each sub-square are found by descending the dyadic tree of the square (a
child's boxes are among its parent's), and the edges among them through an adjacency list, so a sub-square costs
in proportion to its own boxes. Imported only by :mod:`orthorobots.proof.conditioning`, when
:func:`orthorobots.proof.enclosures.compiled` says so.
"""

from __future__ import annotations

import numba
import numpy as np

from orthorobots.engine import JIT_OPTIONS
from orthorobots.proof._covering_kernels import components
from orthorobots.proof.conditioning import _COVER_GRID, _COVER_LAG, _SPLIT, ACCEPT, SPLIT

__all__ = ["assess"]

#: The kernel files compiled into this one, each with the start of its SHA-256: numba's on-disk cache watches
#: only this file, so an edit of one of them must change this line too, which recompiles this file's kernels
#: (``tests/test_imports.py`` checks the digests).
COMPILED_IN = {"_covering_kernels.py": "26cc53c93cf0c6af"}
_jit = numba.njit(**JIT_OPTIONS)


@_jit
def _adjacency(n, u, v):
    """Both directions of the edges as an adjacency list (``indptr``, ``nbr``)."""
    degree = np.zeros(n + 1, dtype=np.int64)
    for e in range(len(u)):
        degree[u[e] + 1] += 1
        degree[v[e] + 1] += 1
    indptr = np.cumsum(degree)
    fill = indptr[:-1].copy()
    nbr = np.empty(2 * len(u), dtype=np.int64)
    for e in range(len(u)):
        nbr[fill[u[e]]] = v[e]
        fill[u[e]] += 1
        nbr[fill[v[e]]] = u[e]
        fill[v[e]] += 1
    return indptr, nbr


@_jit
def _gather(rlo, rhi, zlo, zhi, root, nodes):
    """The boxes meeting each pending sub-square, in increasing order, as ``(start, count)`` per sub-square into one
    buffer. Each ancestor of a pending sub-square in the dyadic tree of ``root`` (bounds halved as
    :func:`orthorobots.proof.conditioning._children` halves them) is filtered from its parent's boxes."""
    n = len(rlo)
    index = numba.typed.Dict.empty(key_type=numba.types.int64, value_type=numba.types.int64)
    node_d, node_x, node_y = [0], [0], [0]
    index[0] = 0
    for p in range(len(nodes)):
        d, x, y = nodes[p, 0], nodes[p, 1], nodes[p, 2]
        for level in range(d, 0, -1):
            key = (level << 44) | ((x >> (d - level)) << 22) | (y >> (d - level))
            if key in index:
                break
            index[key] = len(node_d)
            node_d.append(level)
            node_x.append(x >> (d - level))
            node_y.append(y >> (d - level))
    m = len(node_d)
    depth = np.array(node_d)
    order = np.argsort(depth, kind="mergesort")  # parents before children
    bounds = np.empty((m, 4))
    start = np.zeros(m, dtype=np.int64)
    count = np.zeros(m, dtype=np.int64)
    buffer = np.empty(max(4 * n, 16), dtype=np.int64)
    for k in range(n):
        buffer[k] = k
    count[0] = n
    used = n
    bounds[0, :] = root
    for t in range(1, m):
        q = order[t]
        d, x, y = node_d[q], node_x[q], node_y[q]
        parent = index[((d - 1) << 44) | ((x >> 1) << 22) | (y >> 1)]
        r0, r1, z0, z1 = bounds[parent, 0], bounds[parent, 1], bounds[parent, 2], bounds[parent, 3]
        rm, zm = 0.5 * r0 + 0.5 * r1, 0.5 * z0 + 0.5 * z1
        if x & 1:
            r0 = rm
        else:
            r1 = rm
        if y & 1:
            z0 = zm
        else:
            z1 = zm
        bounds[q, 0], bounds[q, 1], bounds[q, 2], bounds[q, 3] = r0, r1, z0, z1
        if used + count[parent] > len(buffer):
            grown = np.empty(2 * (used + count[parent]), dtype=np.int64)
            grown[:used] = buffer[:used]
            buffer = grown
        start[q] = used
        for j in range(start[parent], start[parent] + count[parent]):
            k = buffer[j]
            if rlo[k] <= r1 and rhi[k] >= r0 and zlo[k] <= z1 and zhi[k] >= z0:
                buffer[used] = k
                used += 1
        count[q] = used - start[q]
    where = np.empty(len(nodes), dtype=np.int64)
    for p in range(len(nodes)):
        d, x, y = nodes[p, 0], nodes[p, 1], nodes[p, 2]
        where[p] = index[(d << 44) | (x << 22) | y]
    return buffer, start[where], count[where], bounds[where]


@_jit
def _cells(rlo, rhi, zlo, zhi, k, s, last):
    """:func:`orthorobots.proof.conditioning._grid_cells` of one box."""
    step_r, step_z = (s[1] - s[0]) / last, (s[3] - s[2]) / last
    a0 = max(np.int64(np.ceil((rlo[k] - s[0]) / step_r)), 0)
    a1 = min(np.int64(np.floor((rhi[k] - s[0]) / step_r)), last)
    b0 = max(np.int64(np.ceil((zlo[k] - s[2]) / step_z)), 0)
    b1 = min(np.int64(np.floor((zhi[k] - s[2]) / step_z)), last)
    return a0, a1, b0, b1


@_jit
def _uncovered(rlo, rhi, zlo, zhi, good, bad, level, idx, s, cover, below, grid, cand):
    """:func:`orthorobots.proof.conditioning._uncovered` of the boxes ``idx`` of a sub-square: mark in ``cand`` the
    undecided ones coarser than level ``below`` over a grid point no enclosure of ``cover`` contains."""
    last = grid - 1
    covered = np.zeros((grid, grid), dtype=np.bool_)
    for x in range(len(idx)):
        if cover[x]:
            a0, a1, b0, b1 = _cells(rlo, rhi, zlo, zhi, idx[x], s, last)
            for ia in range(a0, a1 + 1):
                for ib in range(b0, b1 + 1):
                    covered[ia, ib] = True
    missing = False
    for ia in range(grid):
        for ib in range(grid):
            missing = missing or not covered[ia, ib]
    if not missing:
        return
    for x in range(len(idx)):
        k = idx[x]
        if good[k] or bad[k] or level[k] >= below:
            continue
        a0, a1, b0, b1 = _cells(rlo, rhi, zlo, zhi, k, s, last)
        for ia in range(a0, a1 + 1):
            for ib in range(b0, b1 + 1):
                if not covered[ia, ib]:
                    cand[x] = True


@_jit
def _before(tainted_a, other_a, count_a, tainted_b, other_b, count_b):
    """Whether candidate a comes before b in :func:`orthorobots.proof.conditioning._focus`'s order (no taint inside
    first, then the sticky one, then more boxes inside)."""
    if tainted_a != tainted_b:
        return not tainted_a
    if other_a != other_b:
        return not other_a
    return count_a > count_b


@_jit
def _round(rlo, rhi, zlo, zhi, a2, b2, a3, b3, good, bad, face, level, diameter, u, v, root, squares, nodes, focus,
           focused, divide, min_edge, split_ratio, cover_grid, cover_lag, refine, needed, kind, chosen, new_focus):
    n = len(rlo)
    indptr, nbr = _adjacency(n, u, v)
    buffer, first, count, bounds = _gather(rlo, rhi, zlo, zhi, root, nodes)
    for p in range(len(squares)):
        for c in range(4):
            if bounds[p, c] != squares[p, c]:
                raise ValueError("a pending sub-square is not the dyadic cell its node names")
    stamp = np.full(n, -1, dtype=np.int64)
    loc = np.empty(n, dtype=np.int64)
    for p in range(len(squares)):
        s = squares[p]
        m = count[p]
        idx = buffer[first[p]:first[p] + m]
        for x in range(m):
            stamp[idx[x]] = p
            loc[idx[x]] = x
        inside = np.empty(m, dtype=np.bool_)
        gs = np.empty(m, dtype=np.bool_)
        tainted = np.empty(m, dtype=np.bool_)
        for x in range(m):
            k = idx[x]
            inside[x] = rlo[k] >= s[0] and rhi[k] <= s[1] and zlo[k] >= s[2] and zhi[k] <= s[3]
            gs[x] = good[k]
            tainted[x] = good[k] and face[k]
        # Edges among the boxes of s, and the good-to-non-good ones (the good end first).
        cap = 0
        for x in range(m):
            cap += indptr[idx[x] + 1] - indptr[idx[x]]
        eu, ev = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
        ne = 0
        for x in range(m):
            k = idx[x]
            for t in range(indptr[k], indptr[k + 1]):
                w = nbr[t]
                if stamp[w] == p and k < w:
                    eu[ne], ev[ne] = x, loc[w]
                    ne += 1
        eu, ev = eu[:ne], ev[:ne]
        cross_g, cross_n = np.empty(ne, dtype=np.int64), np.empty(ne, dtype=np.int64)
        nc = 0
        for e in range(ne):
            x, y = eu[e], ev[e]
            if gs[x] and not gs[y]:
                cross_g[nc], cross_n[nc] = x, y
                nc += 1
            elif gs[y] and not gs[x]:
                cross_g[nc], cross_n[nc] = y, x
                nc += 1
        cross_g, cross_n = cross_g[:nc], cross_n[:nc]
        for e in range(len(cross_g)):
            tainted[cross_g[e]] = True
        # Components of the good boxes, numbered by their first box.
        labels = components(gs, eu, ev)
        ncomp = labels.max() + 1 if m > 0 else 0
        has_inside = np.zeros(ncomp, dtype=np.bool_)
        has_taint = np.zeros(ncomp, dtype=np.bool_)
        inside_taint = np.zeros(ncomp, dtype=np.int64)
        inside_count = np.zeros(ncomp, dtype=np.int64)
        for x in range(m):
            if gs[x]:
                c = labels[x]
                if inside[x]:
                    has_inside[c] = True
                    inside_count[c] += 1
                if tainted[x]:
                    has_taint[c] = True
                    if inside[x]:
                        inside_taint[c] += 1
        accepted = -1
        for c in range(ncomp):
            if has_inside[c] and not has_taint[c]:
                accepted = c
                break
        if accepted >= 0:
            kind[p] = ACCEPT
            for x in range(m):
                if labels[x] == accepted and inside[x]:
                    chosen[p] = idx[x]
                    break
            continue
        for x in range(m):
            needed[idx[x]] = True
        any_candidate = False
        for c in range(ncomp):
            any_candidate = any_candidate or has_inside[c]
        violation = np.zeros(m, dtype=np.bool_)
        cand = np.zeros(m, dtype=np.bool_)
        tainted_comp = np.zeros(m, dtype=np.bool_)
        stuck = np.isinf(focus[p, 0])
        focused_here = focused and any_candidate and not stuck
        mine = np.zeros(m, dtype=np.bool_)  # the non-good boxes touching the chosen component
        if focused_here:
            sticky = -1
            if not np.isnan(focus[p, 0]):
                t2, t3 = focus[p, 0], focus[p, 1]
                for x in range(m):
                    k = idx[x]
                    if gs[x] and a2[k] <= t2 and t2 <= b2[k] and a3[k] <= t3 and t3 <= b3[k]:
                        sticky = labels[x]
                        break
            best = -1
            for c in range(ncomp):
                if not has_inside[c]:
                    continue
                if best < 0:
                    best = c
                    continue
                if _before(inside_taint[c] > 0, c != sticky, inside_count[c], inside_taint[best] > 0, best != sticky,
                           inside_count[best]):
                    best = c
            for x in range(m):
                if labels[x] == best and inside[x]:
                    k = idx[x]
                    new_focus[p, 0] = 0.5 * a2[k] + 0.5 * b2[k]
                    new_focus[p, 1] = 0.5 * a3[k] + 0.5 * b3[k]
                    break
            for x in range(m):
                tainted_comp[x] = labels[x] == best
                violation[x] = tainted[x] and tainted_comp[x]
            for e in range(len(cross_g)):
                if labels[cross_g[e]] == best:
                    violation[cross_n[e]] = True
                    mine[cross_n[e]] = True
            for x in range(m):
                cand[x] = violation[x] and (not gs[x] or face[idx[x]])
        else:
            for x in range(m):
                violation[x] = tainted[x]
            for e in range(len(cross_n)):
                violation[cross_n[e]] = True
            for x in range(m):
                k = idx[x]
                cand[x] = (violation[x] and (not gs[x] or face[k])) or (not good[k] and not bad[k])
                tainted_comp[x] = gs[x] and has_taint[labels[x]]
        edge = max(s[1] - s[0], s[3] - s[2])
        # The pool: clean components (no taint); else, when no component reaches inside s, every good box (or every
        # box) meeting s.
        pool = np.zeros(m, dtype=np.bool_)
        any_clean = False
        for x in range(m):
            pool[x] = gs[x] and not has_taint[labels[x]]
            any_clean = any_clean or pool[x]
        if not any_clean and not any_candidate:
            any_good = False
            for x in range(m):
                any_good = any_good or gs[x]
            for x in range(m):
                pool[x] = gs[x] if any_good else True
        any_pool, any_large, coarse = False, False, 1 << 62
        for x in range(m):
            if pool[x]:
                any_pool = True
                any_large = any_large or diameter[idx[x]] > edge / 2
                coarse = min(coarse, level[idx[x]])
        if any_pool:
            for x in range(m):
                if pool[x] and (diameter[idx[x]] > edge / 2 if any_large else level[idx[x]] == coarse):
                    cand[x] = True
        finest = -1
        for x in range(m):
            if violation[x]:
                finest = max(finest, level[idx[x]])
        if finest >= 0:
            for x in range(m):
                if tainted_comp[x] and not inside[x] and level[idx[x]] < finest - 3:
                    cand[x] = True
            if focused_here:
                _uncovered(rlo, rhi, zlo, zhi, good, bad, level, idx, s, tainted_comp, finest - cover_lag, cover_grid,
                           cand)
        crossing, through = False, False
        for x in range(m):
            if cand[x]:
                refine[idx[x]] = True
            small = diameter[idx[x]] < edge / split_ratio
            crossing = crossing or (violation[x] and inside[x] and small)
            through = through or (mine[x] and inside[x] and small)
        if divide and crossing and edge / 2 >= min_edge:
            kind[p] = SPLIT
        elif focused and (stuck or (focused_here and through)):
            new_focus[p, 0], new_focus[p, 1] = np.inf, np.inf


def assess(box, squares: np.ndarray, nodes: np.ndarray, focus: np.ndarray, focused: bool, divide: bool,
           min_edge: float) -> tuple[np.ndarray, ...]:
    """:func:`orthorobots.proof.conditioning.assess`, compiled (the same arguments and results)."""
    n = len(box)
    refine = np.zeros(n, dtype=bool)
    needed = np.zeros(n, dtype=bool)
    kind = np.zeros(len(squares), dtype=np.int64)
    chosen = np.full(len(squares), -1, dtype=np.int64)
    new_focus = np.full((len(squares), 2), np.nan)
    root = np.array(box.root, dtype=float)
    _round(box.rho_lo, box.rho_hi, box.z_lo, box.z_hi, box.a2, box.b2, box.a3, box.b3, box.good, box.bad, box.face,
           box.level, box.diameter, box.u, box.v, root, np.ascontiguousarray(squares, dtype=float),
           np.ascontiguousarray(nodes, dtype=np.int64), np.ascontiguousarray(focus, dtype=float), bool(focused),
           bool(divide), float(min_edge), float(_SPLIT), _COVER_GRID, _COVER_LAG, refine, needed, kind, chosen,
           new_focus)
    return refine, needed, kind, chosen, new_focus
