"""The compiled search's index of the obstacles (orthorobots/analysis/_squares_kernels.py: runs of points with their
boxes, shells sorted by side and distance) against brute force: the same minimum, the same points, bit for bit."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

K = pytest.importorskip("orthorobots.analysis._squares_kernels")

#: Coordinates on a lattice of eighths (points on the runs' and bins' borders, ties and duplicates), or anywhere.
_LATTICE = st.integers(-16, 16).map(lambda k: k / 8)
_COORD = st.one_of(_LATTICE, st.floats(-2.0, 2.0, allow_nan=False))
_POINTS = st.lists(st.tuples(_COORD, _COORD), min_size=0, max_size=150)


def _columns(points) -> tuple[np.ndarray, np.ndarray]:
    array = np.array(points, dtype=float).reshape(-1, 2)
    return np.ascontiguousarray(array[:, 0]), np.ascontiguousarray(array[:, 1])


def _brute(px, pz, qr, qz, wall) -> float:
    best = float(np.max([np.abs(px - qr), np.abs(pz - qz)], axis=0).min()) if len(px) else np.inf
    return min(best, max(qr, 0.0)) if wall else best


@settings(max_examples=200, deadline=None)
@given(points=_POINTS, query=st.tuples(_COORD, _COORD), wall=st.booleans(), repeat=st.integers(1, 3))
def test_indexed_distance_is_the_brute_force_minimum(points, query, wall, repeat):
    """The distance through the runs' boxes equals the minimum over every point (and the wall), for empty sets,
    duplicates (the set repeated) and points on the boxes' borders."""
    px, pz = (np.tile(c, repeat) for c in _columns(points))
    got = K._block_distance(K._blocks(px, pz), query[0], query[1], wall)
    assert got == _brute(px, pz, *query, wall)
    assert got == K._distance(px, pz, len(px), query[0], query[1], wall)


@settings(max_examples=200, deadline=None)
@given(points=_POINTS, query=st.tuples(_COORD, _COORD), inner=_COORD, width=st.floats(0.0, 3.0))
def test_indexed_cut_is_the_brute_force_shell(points, query, inner, width):
    """The shell cut through the runs' boxes holds exactly the points at distance ``inner`` to ``inner + width``."""
    px, pz = _columns(points)
    out_r, out_z = np.empty(len(px)), np.empty(len(px))
    m = K._block_cut(K._blocks(px, pz), query[0], query[1], inner, inner + width, out_r, out_z)
    d = np.maximum(np.abs(px - query[0]), np.abs(pz - query[1]))
    keep = (d >= inner) & (d <= inner + width)
    want = np.column_stack([px[keep], pz[keep]])
    got = np.column_stack([out_r[:m], out_z[:m]])
    assert np.array_equal(got[np.lexsort(got.T[::-1])], want[np.lexsort(want.T[::-1])])


@settings(max_examples=300, deadline=None)
@given(points=_POINTS, anchor=st.tuples(_LATTICE, _LATTICE), probe=st.tuples(_COORD, _COORD), lo=_LATTICE,
       width=st.floats(0.0, 2.0), bound=st.one_of(st.just(-np.inf), _COORD), wall=st.booleans())
def test_sorted_shell_probe_is_the_brute_force_minimum(points, anchor, probe, lo, width, bound, wall):
    """A probe of a shell sorted by side and distance bins: the exact minimum over the shell when it exceeds
    ``bound``, a value at most ``bound`` when the minimum is (the only two answers the search reads)."""
    px, pz = _columns(points)
    ar, az = anchor
    d = np.maximum(np.abs(px - ar), np.abs(pz - az))
    keep = (d >= lo) & (d <= lo + width)  # the shell as the search cuts it
    sr, sz = px[keep], pz[keep]
    loc_r, loc_z = np.empty(len(sr)), np.empty(len(sr))
    starts, floor = np.empty(4 * K.BINS + 1, np.int64), np.empty(4 * K.BINS)
    K._sort_shell(sr, sz, len(sr), ar, az, lo, width / K.BINS, loc_r, loc_z, starts, floor)
    assert sorted(zip(loc_r, loc_z, strict=True)) == sorted(zip(sr, sz, strict=True))
    start = min(np.inf, max(probe[0], 0.0)) if wall else np.inf
    slack = K.ROUNDING * (abs(ar) + abs(az) + abs(lo + width) + 1.0)
    got = K._probe(loc_r, loc_z, starts, floor, probe[0], probe[1], ar, az, start, bound, slack)
    want = _brute(sr, sz, *probe, wall)
    if want > bound:
        assert got == want
    else:
        assert got <= bound
