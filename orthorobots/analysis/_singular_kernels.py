"""Compiled kernels (numba) of the singular curves: the loop form of the refinement of the theta3 samples, of the
branch labelling, the sampling of whole singular lines and the spacing in :mod:`orthorobots.analysis.singular`.

The numpy functions are the truth: these kernels give the same samples and the same labels, bit for bit (they
compare, subtract and call the same libm functions; ``tests/test_engine.py`` compares both).  The refinement's
parameters are the reference's own (:data:`SPLIT`, imported, passed to the kernel as an argument: see
:mod:`orthorobots.engine`).  Imported only by :mod:`orthorobots.analysis.singular`, when the numba engine runs.
"""

from __future__ import annotations

from typing import NamedTuple

import numba
import numpy as np

from orthorobots.analysis.singular import DEGENERATE, MIN_INTERVAL, SPLIT_DENSITY, SPLIT_RANGE, TURNING_SPLIT
from orthorobots.engine import JIT_OPTIONS
from orthorobots.robot._rows import TWO_PI

__all__ = ["SPLIT", "Split", "curves", "refine"]

_jit = numba.njit(**JIT_OPTIONS)
#: The same, inlined into its callers (a call per sample costs the reference counting of its array arguments).
_inline = numba.njit(**JIT_OPTIONS, inline="always")


class Split(NamedTuple):
    """How :func:`orthorobots.analysis.singular._refine` splits an interval of theta3 (its constants)."""

    min_interval: float
    turning: int
    density: float
    fewest: float
    most: float


#: The reference's parameters.
SPLIT = Split(min_interval=MIN_INTERVAL, turning=TURNING_SPLIT, density=SPLIT_DENSITY, fewest=float(SPLIT_RANGE[0]),
              most=float(SPLIT_RANGE[1]))


@_inline
def _singular_sample(d2, d3, r2, r3, d4, small, t3, c2_out, s2_out, rho_out, z_out, k):
    """:func:`orthorobots.analysis.singular._sample` at one theta3, into row ``k`` of the outputs."""
    c3, s3 = np.cos(t3), np.sin(t3)
    u = d3 + d4 * c3
    lead = c3 * r2 - d3 * s3
    a, b, c = lead * u, lead * r3, -d2 * s3 * u
    amp = np.sqrt(a * a + b * b)
    good = amp > small
    ratio = -c / amp if good else np.inf
    if not abs(ratio) <= 1.0:
        for j in range(2):
            c2_out[k, j], s2_out[k, j] = np.nan, np.nan
        rho_out[k], z_out[k] = np.nan, np.nan
        return
    cd = min(max(ratio, -1.0), 1.0)
    sd = np.sqrt(max(1.0 - cd * cd, 0.0))
    safe = amp if good else 1.0
    cp, sp = a / safe, b / safe
    c2 = cp * cd - sp * sd
    s2 = sp * cd + cp * sd
    c2_out[k, 0], c2_out[k, 1] = c2, cp * cd + sp * sd  # theta2 = phase + delta, phase - delta
    s2_out[k, 0], s2_out[k, 1] = s2, sp * cd - cp * sd
    x = d2 + c2 * u + r3 * s2
    y = r2 + d4 * s3
    rho = np.sqrt(x * x + y * y)
    z = r3 * c2 - s2 * u
    rho_out[k], z_out[k] = rho, z  # of column 0; column 1's image is its mirror (rho, -z)


@_inline
def _nan_min(a, b):
    """np.minimum (NaN propagates)."""
    if np.isnan(a) or np.isnan(b):
        return np.nan
    return min(a, b)


@_jit
def _grow2(a, size):
    out = np.empty((size, a.shape[1]))
    out[:a.shape[0]] = a
    return out


@_jit
def _grow1(a, size):
    out = np.empty(size, dtype=a.dtype)
    out[:a.shape[0]] = a
    return out


@_jit
def _refine_run(d2, d3, r2, r3, d4, small, spacing, max_levels, split, t3, c2, s2, rho, z, order, s_lo, s_hi, s_depth,
                top, n, emitted):
    """The loop of :func:`_refine` until the stack is empty or the arrays may be too small for the next split:
    ``(top, n, emitted)``.  (A loop that rebinds its arrays pays their reference counting at every iteration, so the
    arrays grow outside it.)"""
    half = spacing / 2
    room = int(max(split.most, split.turning)) + 1  # the most samples, and stack rows per two, that one split adds
    while top > 0:
        if n + room > len(t3) or top + 2 * room > len(s_lo):
            return top, n, emitted  # the caller grows the arrays and calls again
        top -= 1
        lo, hi, depth = s_lo[top], s_hi[top], s_depth[top]
        if depth < 0:
            order[emitted] = lo
            emitted += 1
            continue
        if depth >= max_levels:
            continue
        # singular._pair_checks (on column 0: the columns are mirror images; a sample has both roots or neither)
        has_lo, has_hi = np.isfinite(rho[lo]), np.isfinite(rho[hi])
        size, size_nan = 0.0, False
        if has_lo and has_hi:
            dr, z_lo, z_hi = rho[hi] - rho[lo], z[lo], z[hi]
            dz = z_hi - z_lo
            gap = np.sqrt(dr * dr + dz * dz)
            dz = z_hi + z_lo
            cross = np.sqrt(dr * dr + dz * dz)
            size = _nan_min(gap, cross)
            size_nan = np.isnan(size)
        turning = False
        if has_lo != has_hi:
            across = 0.0
            for e in (lo, hi):
                if np.isfinite(rho[e]):
                    across = max(across, 2 * abs(z[e]))
            turning = across > half
        big = (not size_nan) and size > spacing
        if not ((big or turning) and t3[hi] - t3[lo] > split.min_interval):
            continue
        counts = split.turning if turning else int(min(max(np.ceil(split.density * size / spacing), split.fewest),
                                                            split.most))
        a, b = t3[lo], t3[hi]
        first = n
        for j in range(1, counts):
            t3[n] = a + (b - a) * (j / counts)
            _singular_sample(d2, d3, r2, r3, d4, small, t3[n], c2, s2, rho, z, n)
            n += 1
        # [lo .. p1], p1, [p1 .. p2], ..., p_{c-1}, [p_{c-1} .. hi], pushed last first
        right = hi
        for j in range(counts - 1, 0, -1):
            node = first + j - 1
            s_lo[top], s_hi[top], s_depth[top] = node, right, depth + 1
            s_lo[top + 1], s_hi[top + 1], s_depth[top + 1] = node, 0, -1
            top += 2
            right = node
        s_lo[top], s_hi[top], s_depth[top] = lo, right, depth + 1
        top += 1
    return top, n, emitted


@_jit
def _refine(d2, d3, r2, r3, d4, small, t3_initial, spacing, max_levels, split):
    """:func:`refine` of the unit design ``(d2, d3, r2, r3, d4)``, depth first (``small``: the degenerate
    ``|(A, B)|``)."""
    n0 = len(t3_initial)
    cap = max(4 * n0, 1024)
    t3 = np.empty(cap)
    c2, s2, rho, z = np.empty((cap, 2)), np.empty((cap, 2)), np.empty(cap), np.empty(cap)
    for k in range(n0):
        t3[k] = t3_initial[k]
        _singular_sample(d2, d3, r2, r3, d4, small, t3[k], c2, s2, rho, z, k)
    n = n0
    order = np.empty(cap, np.int64)
    emitted = 0
    # The stack holds intervals to refine (lo, hi, depth >= 0) and nodes to emit (node, -, -1), popped in order.
    stack_cap = max(4 * n0, 1024)
    s_lo, s_hi, s_depth = np.empty(stack_cap, np.int64), np.empty(stack_cap, np.int64), np.empty(stack_cap, np.int64)
    top = 0
    s_lo[top], s_hi[top], s_depth[top] = n0 - 1, 0, -1
    top += 1
    for k in range(n0 - 1, 0, -1):
        s_lo[top], s_hi[top], s_depth[top] = k - 1, k, 0
        s_lo[top + 1], s_hi[top + 1], s_depth[top + 1] = k - 1, 0, -1
        top += 2
    while True:
        top, n, emitted = _refine_run(d2, d3, r2, r3, d4, small, spacing, max_levels, split, t3, c2, s2, rho, z,
                                      order, s_lo, s_hi, s_depth, top, n, emitted)
        if top == 0:
            break
        room = int(max(split.most, split.turning)) + 1
        if n + room > len(t3):
            cap = 2 * len(t3)
            t3, order = _grow1(t3, cap), _grow1(order, cap)
            c2, s2, rho, z = _grow2(c2, cap), _grow2(s2, cap), _grow1(rho, cap), _grow1(z, cap)
        if top + 2 * room > len(s_lo):
            stack_cap = 2 * len(s_lo)
            s_lo, s_hi, s_depth = _grow1(s_lo, stack_cap), _grow1(s_hi, stack_cap), _grow1(s_depth, stack_cap)
    order = order[:emitted]
    return t3[order], c2[order], s2[order], rho[order], z[order]


@_jit
def _branches(t3, c2, s2, rho, z, extra, limit):
    """The branch labelling of :func:`curves`: the cosines and sines of theta2 of the labelled points, theta3, rho,
    z and branch into arrays with ``extra`` rows left at the end, and the largest step at most ``limit`` between
    consecutive points of a branch.

    The columns are mirror images (``rho, z``: column 0's, column 1's being ``rho, -z``): the direct and the crossed
    distance of both columns are those of column 0, and the step of a branch between two samples is the one its
    pairing took."""
    n = len(t3)
    parity = np.empty(n, dtype=np.bool_)
    parity[0] = False
    best, size = 0.0, 0
    for i in range(n):
        here = np.isfinite(rho[i])
        if here:
            size += 2
        if i == 0:
            continue
        dr, dz = rho[i] - rho[i - 1], z[i] - z[i - 1]
        direct = np.sqrt(dr * dr + dz * dz)
        dz = z[i] + z[i - 1]
        crossed = np.sqrt(dr * dr + dz * dz)
        if np.isnan(direct) or np.isnan(crossed):  # a missing root: the sums of the reference are 0 on both sides
            parity[i] = parity[i - 1]
            continue
        swap = crossed < direct
        parity[i] = parity[i - 1] ^ swap
        step = crossed if swap else direct
        if step <= limit and step > best:
            best = step
    out_c2, out_s2 = np.empty(size), np.empty(size)
    out_t3, out_rho, out_z = np.empty(size + extra), np.empty(size + extra), np.empty(size + extra)
    branch = np.empty(size + extra, dtype=np.int64)
    label, m = -1, 0
    for c in range(2):
        previous = False
        for i in range(n):
            if not np.isfinite(rho[i]):
                previous = False
                continue
            if not previous:
                label += 1
            previous = True
            k = c ^ 1 if parity[i] else c
            out_c2[m], out_s2[m] = c2[i, k], s2[i, k]
            out_t3[m], out_rho[m], out_z[m], branch[m] = t3[i], rho[i], (-z[i] if k else z[i]), label
            m += 1
    return out_c2, out_s2, out_t3, out_rho, out_z, branch, label + 1, best


def refine(design, t3, spacing: float, max_levels: int):
    """:func:`orthorobots.analysis.singular._refine` of a unit design: every sample ``(theta3, cos and sin of theta2
    (n, 2) each, rho, z)``, sorted by theta3 (``t3`` is); ``rho, z`` (n,) are column 0's, column 1's image being
    their mirror ``(rho, -z)`` (the reference's second column, exactly).

    The reference refines level by level and sorts at the end; every interval is split on its two end samples
    alone, so refining each one depth first (to depth ``max_levels``) yields the same samples, and visiting them in
    order (left part, new node, right part) yields them sorted."""
    return _refine(*design.as_tuple(), DEGENERATE * design.length_scale ** 2, np.ascontiguousarray(t3, dtype=float),
                   float(spacing), int(max_levels), SPLIT)


@_inline
def _line_point(d2, r3, u, y, t3, label, two_pi, theta, c2, s2, theta2, theta3, rho, z, branch, k, base):
    """Point ``k``: theta2 = ``theta`` (cos and sin ``c2, s2``; into row ``k - base`` of ``theta2``) on the whole
    singular line theta3 = ``t3``."""
    x = d2 + c2 * u + r3 * s2
    rho[k], z[k] = np.sqrt(x * x + y * y), -s2 * u + r3 * c2
    w = theta + np.pi  # wrap_angle, the same operations
    theta2[k - base], theta3[k], branch[k] = w - two_pi * np.floor(w / two_pi) - np.pi, t3, label


@_jit
def _curves(t3, c2s, s2s, rho, z, two_pi, d2, d3, r2, r3, d4, line_t3, sizes, limit):
    cos, sin, theta3, out_rho, out_z, branch, label, best = _branches(t3, c2s, s2s, rho, z, sizes.sum(), limit)
    m = base = len(cos)
    theta2 = np.empty(sizes.sum())  # the lines' exact theta2
    for line in range(len(line_t3)):  # singular._line of n samples at theta3 = t, and its wrap
        t, n = line_t3[line], sizes[line]
        c3, s3 = np.cos(t), np.sin(t)
        u = d3 + c3 * d4
        y = r2 + s3 * d4
        step = (np.pi - -np.pi) / (n - 1)
        half = n // 2
        for i in range(n - half):  # theta2 and its mirror -theta2 (at n - 1 - i): one cos and sin for both
            theta = float(i) * step + -np.pi if i < half else 0.0
            c2, s2 = np.cos(theta), np.sin(theta)
            _line_point(d2, r3, u, y, t, label, two_pi, theta, c2, s2, theta2, theta3, out_rho, out_z, branch, m + i,
                        base)
            if i < half:
                _line_point(d2, r3, u, y, t, label, two_pi, -theta, c2, -s2, theta2, theta3, out_rho, out_z, branch,
                            m + n - 1 - i, base)
        for k in range(m + 1, m + n):
            dr, dz = out_rho[k] - out_rho[k - 1], out_z[k] - out_z[k - 1]
            gap = np.sqrt(dr * dr + dz * dz)
            if gap <= limit and gap > best:
                best = gap
        m += n
        label += 1
    return cos, sin, theta2, theta3, out_rho, out_z, branch, label, best


def curves(t3, c2, s2, rho, z, design, line_t3, sizes, limit: float):
    """The end of :func:`orthorobots.analysis.singular.singular_curves` on the refined samples of a unit design:
    the branch labelling of :func:`orthorobots.analysis.singular._branches` (the columns swapped after every sample
    where crossing over is closer, then each continuous run of a column, column 0 first, one branch), then the
    whole singular lines (theta3 in ``line_t3``, ``sizes`` samples each), then the spacing (the largest step
    between consecutive points of a branch that is at most ``limit``).

    Returns the ``theta2_parts`` of :class:`~orthorobots.analysis.singular.SingularCurves` (the cosines and sines of
    theta2 of the labelled points, the lines' exact theta2, wrapped), ``theta3``, ``rho``, ``z``, ``branch``, the
    number of branches and the spacing."""
    cos, sin, exact, theta3, rho, z, branch, count, spacing = _curves(
        t3, c2, s2, rho, z, TWO_PI, *design.as_tuple(), np.asarray(line_t3, dtype=float),
        np.asarray(sizes, dtype=np.int64), float(limit))
    return (cos, sin, exact), theta3, rho, z, branch, int(count), float(spacing)
