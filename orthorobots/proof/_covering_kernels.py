"""Compiled kernels (numba) of the box covering: the connected components of a subset of its leaves
(:func:`orthorobots.proof.covering.components`, a union-find over the touching pairs), the touching pairs after a
split (:meth:`orthorobots.proof.covering.Covering._split_edges`, one pass over the pairs before it), and the grid
coverage counts (:func:`~orthorobots.proof.covering._rectangles`, :func:`~orthorobots.proof.covering._prefix`).

Integer computations giving exactly the reference's results: the same labels (numbered by their smallest box, as
``scipy.sparse.csgraph.connected_components`` numbers them) and the same set of pairs;
``tests/test_enclosure_kernels.py`` compares them. Imported only by :mod:`orthorobots.proof.covering`, when
:func:`orthorobots.proof.enclosures.compiled` says so.
"""

from __future__ import annotations

import numba
import numpy as np

from orthorobots.engine import JIT_OPTIONS

__all__ = ["accumulate", "components", "prefix", "split_edges"]

_jit = numba.njit(**JIT_OPTIONS)


@_jit
def _find(parent, x):
    root = x
    while parent[root] != root:
        root = parent[root]
    while parent[x] != root:
        parent[x], x = root, parent[x]
    return root


@_jit
def components(member, u, v):
    """Labels (-1 outside ``member``) of the connected components of the boxes of ``member`` joined by the edges
    ``(u, v)``, numbered by their smallest box (in order of first appearance)."""
    n = len(member)
    parent = np.arange(n)
    for e in range(len(u)):
        a, b = u[e], v[e]
        if member[a] and member[b]:
            ra, rb = _find(parent, a), _find(parent, b)
            if ra != rb:
                if ra < rb:
                    parent[rb] = ra
                else:
                    parent[ra] = rb
    labels = np.full(n, -1, dtype=np.int64)
    root_label = np.full(n, -1, dtype=np.int64)
    count = 0
    for x in range(n):
        if member[x]:
            r = _find(parent, x)
            if root_label[r] < 0:
                root_label[r] = count
                count += 1
            labels[x] = root_label[r]
    return labels


@_jit
def _touch_axis(l1, a1, l2, a2, torus):
    top = max(l1, l2)
    lo1, lo2 = a1 << (top - l1), a2 << (top - l2)
    hi1, hi2 = (a1 + 1) << (top - l1), (a2 + 1) << (top - l2)
    if lo1 <= hi2 and lo2 <= hi1:
        return True
    if torus:
        turn = np.int64(1) << top
        return (lo1 <= hi2 + turn and lo2 + turn <= hi1) or (lo1 <= hi2 - turn and lo2 - turn <= hi1)
    return False


@_jit
def _touching(l2a, ia, l3a, ja, l2b, ib, l3b, jb, torus2, torus3):
    return _touch_axis(l2a, ia, l2b, ib, torus2) and _touch_axis(l3a, ja, l3b, jb, torus3)


@_jit
def split_edges(mask, count, l2c, ic, l3c, jc, l2, i, l3, j, eu, ev, torus2, torus3):
    """:meth:`orthorobots.proof.covering.Covering._split_edges`: the touching pairs after a split (the same set)."""
    n = len(mask)
    index = np.empty(n, dtype=np.int64)
    first = np.zeros(n, dtype=np.int64)
    number = np.zeros(n, dtype=np.int64)
    kept, c0, r = 0, 0, 0
    for k in range(n):
        if mask[k]:
            first[k], number[k] = c0, count[r]
            c0 += count[r]
            r += 1
        else:
            index[k] = kept
            kept += 1
    cap = 0
    for e in range(len(eu)):
        cap += max(number[eu[e]], 1) * max(number[ev[e]], 1)
    cap += 6 * r
    us, vs = np.empty(cap, dtype=np.int64), np.empty(cap, dtype=np.int64)
    m = 0
    for e in range(len(eu)):
        a, b = eu[e], ev[e]
        if not mask[a] and not mask[b]:
            us[m], vs[m] = index[a], index[b]
            m += 1
        elif mask[a] and mask[b]:
            for x in range(first[a], first[a] + number[a]):
                for y in range(first[b], first[b] + number[b]):
                    if _touching(l2c[x], ic[x], l3c[x], jc[x], l2c[y], ic[y], l3c[y], jc[y], torus2, torus3):
                        us[m], vs[m] = kept + x, kept + y
                        m += 1
        else:
            p, w = (a, b) if mask[a] else (b, a)
            for x in range(first[p], first[p] + number[p]):
                if _touching(l2c[x], ic[x], l3c[x], jc[x], l2[w], i[w], l3[w], j[w], torus2, torus3):
                    us[m], vs[m] = kept + x, index[w]
                    m += 1
    for k in range(n):
        if mask[k]:
            for x in range(number[k]):
                for y in range(x + 1, number[k]):
                    us[m], vs[m] = kept + first[k] + x, kept + first[k] + y
                    m += 1
    us, vs = us[:m], vs[:m]
    return np.minimum(us, vs), np.maximum(us, vs)


@_jit
def accumulate(diff, ilo, ihi, jlo, jhi, weight):
    """Add each rectangle ``[ilo, ihi) x [jlo, jhi)`` of grid points, ``weight`` times, to the difference array."""
    for k in range(len(ilo)):
        w = weight[k]
        diff[ilo[k], jlo[k]] += w
        diff[ihi[k], jhi[k]] += w
        diff[ihi[k], jlo[k]] -= w
        diff[ilo[k], jhi[k]] -= w


@_jit
def prefix(diff, size):
    """The two-dimensional prefix sums of ``diff``, its first ``size`` x ``size`` entries."""
    out = np.empty((size, size), dtype=np.int64)
    column = np.zeros(size, dtype=np.int64)
    for a in range(size):
        row = 0
        for b in range(size):
            column[b] += diff[a, b]
            row += column[b]
            out[a, b] = row
    return out
