"""Compiled kernel (numba) of the connected components of a subset of the box covering's leaves
(:func:`orthorobots.proof.covering.components`): a union-find over the touching pairs.

An integer computation giving exactly the reference's labels (numbered by their smallest box, as
``scipy.sparse.csgraph.connected_components`` numbers them); ``tests/test_enclosure_kernels.py`` compares them.
Imported only by :mod:`orthorobots.proof.covering`, when :func:`orthorobots.proof.enclosures.compiled` says so.
"""

from __future__ import annotations

import numba
import numpy as np

from orthorobots.engine import JIT_OPTIONS

__all__ = ["components"]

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
