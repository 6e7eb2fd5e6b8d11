"""Compiled kernel (numba) of the box enclosures: the loop form of
:meth:`orthorobots.proof.enclosures.Evaluator.reference`, one box at a time.

The numpy interval code is the truth. This kernel performs the same floating-point operations in the same order
(``+ - * / sqrt``, comparisons, and the outward steps of :func:`orthorobots.proof.interval.round_down` /
:func:`~orthorobots.proof.interval.round_up`), so its bounds are the reference's bit for bit; the few library calls
whose last bit numpy and libm may round differently are made by numpy in :func:`evaluate` (``cos`` and ``sin`` of
the centres and radii, and :func:`~orthorobots.proof.interval.hypot`), and their results are passed in.
``tests/test_enclosure_kernels.py`` checks on random boxes that every compiled enclosure contains the reference's
(and equals it) and contains sampled true values.

numba has no directed rounding: each outward step is ``np.nextafter(x, +-inf)``, done here on the bit pattern of
``x`` (one integer step away from zero, or towards it for the other direction), which is what ``nextafter`` does
for every finite and infinite float. The reference's constants (:data:`~orthorobots.proof.interval.TRIG_PAD`, the
padding of :func:`~orthorobots.proof.interval.dot`, :data:`~orthorobots.proof.singular_values.SHIFTS`,
:data:`~orthorobots.proof.singular_values.NEWTON_STEPS`) are imported and passed to the kernel as arguments (see
:mod:`orthorobots.engine`). Imported only by :mod:`orthorobots.proof.enclosures`, when :func:`compiled` says so.
"""

from __future__ import annotations

import math

import numba
import numpy as np
from numba.core import types
from numba.extending import intrinsic

from orthorobots.engine import JIT_OPTIONS
from orthorobots.proof import interval as iv
from orthorobots.proof.singular_values import GROW, NEWTON_STEPS, SHIFTS, SHRINK

__all__ = ["evaluate", "next_down", "next_up", "split_rows"]

_jit = numba.njit(**JIT_OPTIONS)
_TINY = 5e-324
_PI = math.pi


@intrinsic
def _bits(typingctx, x):
    """The int64 bit pattern of a float64."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.int64))

    return types.int64(types.float64), codegen


@intrinsic
def _float(typingctx, b):
    """The float64 of an int64 bit pattern."""

    def codegen(context, builder, signature, args):
        return builder.bitcast(args[0], context.get_value_type(types.float64))

    return types.float64(types.int64), codegen


@_jit
def next_up(x):
    """``np.nextafter(x, inf)``."""
    if x != x or x == np.inf:
        return x
    if x == 0.0:
        return _TINY
    b = _bits(x)
    return _float(b + 1) if x > 0.0 else _float(b - 1)


@_jit
def next_down(x):
    """``np.nextafter(x, -inf)``."""
    return -next_up(-x)


# -- interval operations on (lo, hi) pairs, as in orthorobots.proof.interval ---------------------------------------
@_jit
def _min(a, b):
    return a if a < b else b


@_jit
def _max(a, b):
    return a if a > b else b


@_jit
def _add(alo, ahi, blo, bhi):
    return next_down(alo + blo), next_up(ahi + bhi)


@_jit
def _sub(alo, ahi, blo, bhi):
    return next_down(alo - bhi), next_up(ahi - blo)


@_jit
def _mul(alo, ahi, blo, bhi):
    a, b, c, d = alo * blo, alo * bhi, ahi * blo, ahi * bhi
    return next_down(_min(_min(a, b), _min(c, d))), next_up(_max(_max(a, b), _max(c, d)))


@_jit
def _mag(lo, hi):
    return _max(abs(lo), abs(hi))


@_jit
def _mig(lo, hi):
    if lo <= 0.0 and hi >= 0.0:
        return 0.0
    return _min(abs(lo), abs(hi))


@_jit
def _cos_sin(cos_c, sin_c, radius, cos_r_raw, sin_r_raw, pad, out, k):
    """:func:`orthorobots.proof.interval.cos_sin` of one angle, into ``out[k:k+4]`` (cos lo, hi, sin lo, hi)."""
    cclo, cchi = next_down(cos_c - pad), next_up(cos_c + pad)
    sclo, schi = next_down(sin_c - pad), next_up(sin_c + pad)
    cos_r = cos_r_raw - pad if radius < _PI else -1.0
    sin_r = sin_r_raw + pad if radius < _PI / 2 else 1.0
    cdlo, cdhi = _max(cos_r, -1.0), 1.0
    s = _min(sin_r, 1.0)
    sdlo, sdhi = -s, s
    alo, ahi = _mul(cclo, cchi, cdlo, cdhi)
    blo, bhi = _mul(sclo, schi, sdlo, sdhi)
    clo, chi = _sub(alo, ahi, blo, bhi)
    alo, ahi = _mul(sclo, schi, cdlo, cdhi)
    blo, bhi = _mul(cclo, cchi, sdlo, sdhi)
    slo, shi = _add(alo, ahi, blo, bhi)
    out[k], out[k + 1] = _max(clo, -1.0), _min(chi, 1.0)
    out[k + 2], out[k + 3] = _max(slo, -1.0), _min(shi, 1.0)


@_jit
def _products(t, plo, phi, mag):
    """The nine products ``f_i g_j`` of :func:`orthorobots.proof.enclosures._products` from ``t`` = (cos2, sin2,
    cos3, sin3) as (lo, hi) pairs in t[0:8]."""
    for i in range(3):
        for j in range(3):
            k = 3 * i + j
            if i == 0 and j == 0:
                plo[k], phi[k] = 1.0, 1.0
            elif i == 0:
                plo[k], phi[k] = t[4 + 2 * (j - 1)], t[5 + 2 * (j - 1)]
            elif j == 0:
                plo[k], phi[k] = t[2 * (i - 1)], t[2 * (i - 1) + 1]
            else:
                plo[k], phi[k] = _mul(t[2 * (i - 1)], t[2 * (i - 1) + 1], t[4 + 2 * (j - 1)], t[5 + 2 * (j - 1)])
            mag[k] = _mag(plo[k], phi[k])


@_jit
def _dot(positive, negative, size, plo, phi, mag, factor, tiny, lo, hi):
    """:func:`orthorobots.proof.interval.dot` of the rows (split as numpy splits them) with the products, ``mag``
    their magnitudes (same order, same padding)."""
    for i in range(positive.shape[0]):
        slo, shi, bound = 0.0, 0.0, 0.0
        for k in range(positive.shape[1]):
            pos, neg = positive[i, k], negative[i, k]
            slo = slo + pos * plo[k]
            slo = slo + neg * phi[k]
            shi = shi + pos * phi[k]
            shi = shi + neg * plo[k]
            bound = bound + size[i, k] * mag[k]
        pad = next_up(factor * bound + tiny)
        lo[i], hi[i] = next_down(slo - pad), next_up(shi + pad)


# -- singular value bounds, as in orthorobots.proof.singular_values -------------------------------------------------
@_jit
def _p_upper(x, a_lo, b_hi, c_lo):
    return next_up(next_up(next_up(next_up(next_up(x - a_lo) * x) + b_hi) * x) - c_lo)


@_jit
def _p_lower(x, a_hi, b_lo, c_hi):
    return next_down(next_down(next_down(next_down(next_down(x - a_hi) * x) + b_lo) * x) - c_hi)


@_jit
def _newton(x, a, b, c, limit, upward, steps):
    for _ in range(steps):
        px = ((x - a) * x + b) * x - c
        dp = (3.0 * x - 2.0 * a) * x + b
        if not dp > 0:
            break
        step = x - px / dp
        if upward:
            ok = px < 0 and step > x and step <= limit
        else:
            ok = px > 0 and step < x and step >= limit
        if not ok:
            break
        x = step
    return x


@_jit
def _singular_value_bounds(m, shifts, steps, grow, shrink, mlo, mhi):
    """:func:`orthorobots.proof.singular_values.singular_value_bounds` of one 3x3 matrix (``mlo``, ``mhi``: room
    for three minors)."""
    a = 0.0
    for i in range(3):
        for j in range(3):
            a = a + m[i, j] * m[i, j]
    sum_lo, sum_hi = 0.0, 0.0
    # mlo, mhi: the minors of rows (1, 2) (midpoint, radius), by the column left out.
    for r0, r1 in ((0, 1), (0, 2), (1, 2)):
        for k0, k1 in ((0, 1), (0, 2), (1, 2)):
            x, y = m[r0, k0] * m[r1, k1], m[r0, k1] * m[r1, k0]
            mid, rad = x - y, (abs(x) + abs(y)) * 2.0**-50
            if r0 == 1:
                mlo[3 - k0 - k1], mhi[3 - k0 - k1] = mid, rad
            low, high = _max((abs(mid) - rad) * shrink, 0.0), (abs(mid) + rad) * grow
            sum_lo, sum_hi = sum_lo + low * low, sum_hi + high * high
    det, rad, size = 0.0, 0.0, 0.0
    for k in range(3):
        x = (-1.0 if k == 1 else 1.0) * m[0, k]
        det, rad, size = det + x * mlo[k], rad + abs(x) * mhi[k], size + abs(x * mlo[k])
    pad = rad * grow + size * 2.0**-50
    low, high = _max((abs(det) - pad) * shrink, 0.0), (abs(det) + pad) * grow
    a_lo, a_hi = next_down(a * shrink), next_up(a * grow)
    b_lo, b_hi = next_down(sum_lo * shrink), next_up(sum_hi * grow)
    c_lo, c_hi = next_down(low * low * shrink), next_up(high * high * grow)
    r_lo = next_down(math.sqrt(_max(next_down(next_down(a_lo * a_lo) - next_up(3.0 * b_hi)), 0.0)))
    r_hi = next_up(math.sqrt(_max(next_up(next_up(a_hi * a_hi) - next_down(3.0 * b_lo)), 0.0)))
    mm_lo = next_down(b_lo / next_up(a_hi + r_hi)) if b_lo > 0 else 0.0
    mm_hi = next_up(b_hi / next_down(a_lo + r_lo)) if a_lo + r_lo > 0 else a_hi
    mm_hi = _min(mm_hi, a_hi)
    mp_lo = next_down(next_down(a_lo + r_lo) / 3.0)
    mp_hi = next_up(next_up(a_hi + r_hi) / 3.0)
    a, b, c = 0.5 * a_lo + 0.5 * a_hi, 0.5 * b_lo + 0.5 * b_hi, 0.5 * c_lo + 0.5 * c_hi
    x3 = _newton(0.0, a, b, c, mm_lo, True, steps)
    x1 = _newton(a, a, b, c, mp_hi, False, steps)
    l3_lo = _max(next_down(c_lo / b_hi), 0.0) if b_hi > 0 else 0.0
    l3_hi, l1_lo, l1_hi = mm_hi, mp_lo, a_hi
    f0, f1, f2, f3 = False, False, False, False
    for shift in shifts:
        if f0 and f1 and f2 and f3:
            break
        below3, above3 = next_down(x3 - x3 * shift), next_up(x3 + x3 * shift)
        below1, above1 = next_down(x1 - x1 * shift), next_up(x1 + x1 * shift)
        if not f0 and below3 >= 0 and below3 <= mm_lo and _p_upper(below3, a_lo, b_hi, c_lo) < 0:
            f0, l3_lo = True, _max(below3, l3_lo)
        if not f1 and above3 <= mm_lo and _p_lower(above3, a_hi, b_lo, c_hi) > 0:
            f1, l3_hi = True, _min(above3, l3_hi)
        if not f2 and below1 >= mp_hi and _p_upper(below1, a_lo, b_hi, c_lo) < 0:
            f2, l1_lo = True, _max(below1, l1_lo)
        if not f3 and above1 >= mp_hi and _p_lower(above1, a_hi, b_lo, c_hi) > 0:
            f3, l1_hi = True, _min(above1, l1_hi)
    l1_lo = _max(l1_lo, 0.0)
    return (_max(next_down(math.sqrt(l3_lo)), 0.0), next_up(math.sqrt(l3_hi)), _max(next_down(math.sqrt(l1_lo)), 0.0),
            next_up(math.sqrt(l1_hi)))


# -- the box kernel ---------------------------------------------------------------------------------------------------
@_jit
def _share(a, b):
    total = a + b
    return b / total if total > 0 else 0.5


@_jit
def _mid(lo, hi):
    return _min(_max(0.5 * lo + 0.5 * hi, lo), hi)


@_jit
def _boxes(center, box, r2, r3, trig, trig_pad, factor, tiny, shifts, steps, grow, shrink, pos, nonsingular, kinv_lo,
           kinv_hi, det_sign, fk_share3, eps_share3):
    """Every box's enclosures but rho (see :meth:`Evaluator.reference`); ``trig[n]`` holds numpy's cos and sin of
    c2, r2 (capped), c3, r3 (capped): ``cos c2, sin c2, cos r2, sin r2, cos c3, ...``; ``center`` and ``box`` the
    positive parts, negative parts and magnitudes of the two row matrices."""
    n = len(r2)
    t = np.empty(8)
    plo, phi, mag = np.empty(9), np.empty(9), np.empty(9)
    clo, chi = np.empty(9), np.empty(9)
    blo, bhi = np.empty(18), np.empty(18)
    jlo, jhi = np.empty((3, 3)), np.empty((3, 3))
    jm = np.empty((3, 3))
    d2, d3 = np.empty((3, 3)), np.empty((3, 3))
    mlo, mhi = np.empty(3), np.empty(3)
    for q in range(n):
        tr = trig[q]
        # Centre: cos_sin(c, 0) (numpy's cos 0 and sin 0 are exactly 1 and 0).
        _cos_sin(tr[0], tr[1], 0.0, 1.0, 0.0, trig_pad, t, 0)
        _cos_sin(tr[4], tr[5], 0.0, 1.0, 0.0, trig_pad, t, 4)
        _products(t, plo, phi, mag)
        _dot(center[0], center[1], center[2], plo, phi, mag, factor, tiny, clo, chi)
        _cos_sin(tr[0], tr[1], r2[q], tr[2], tr[3], trig_pad, t, 0)
        _cos_sin(tr[4], tr[5], r3[q], tr[6], tr[7], trig_pad, t, 4)
        _products(t, plo, phi, mag)
        _dot(box[0], box[1], box[2], plo, phi, mag, factor, tiny, blo, bhi)
        # FK: (p(c) + [p2] [-r2, r2] + [p3] [-r3, r3]) intersected with [p].
        for k in range(3):
            m2 = next_up(_mag(blo[3 + k], bhi[3 + k]) * r2[q])
            m3 = next_up(_mag(blo[6 + k], bhi[6 + k]) * r3[q])
            lo, hi = _add(clo[k], chi[k], -m2, m2)
            lo, hi = _add(lo, hi, -m3, m3)
            pos[q, k, 0], pos[q, k, 1] = _max(lo, blo[k]), _min(hi, bhi[k])
        # J(c) = [e_z x p, p2, p3] as intervals (row i, column j).
        jlo[0, 0], jhi[0, 0] = -chi[1], -clo[1]
        jlo[1, 0], jhi[1, 0] = clo[0], chi[0]
        jlo[2, 0], jhi[2, 0] = 0.0, 0.0
        for i in range(3):
            jlo[i, 1], jhi[i, 1] = clo[3 + i], chi[3 + i]
            jlo[i, 2], jhi[i, 2] = clo[6 + i], chi[6 + i]
        # |dJ/dt2|, |dJ/dt3| over the box, entrywise.
        d2[0, 0], d2[1, 0], d2[2, 0] = _mag(blo[4], bhi[4]), _mag(blo[3], bhi[3]), 0.0
        d3[0, 0], d3[1, 0], d3[2, 0] = _mag(blo[7], bhi[7]), _mag(blo[6], bhi[6]), 0.0
        for i in range(3):
            d2[i, 1], d2[i, 2] = _mag(blo[9 + i], bhi[9 + i]), _mag(blo[12 + i], bhi[12 + i])
            d3[i, 1], d3[i, 2] = _mag(blo[12 + i], bhi[12 + i]), _mag(blo[15 + i], bhi[15 + i])
        sumsq, e2, e3 = 0.0, 0.0, 0.0
        for i in range(3):
            for j in range(3):
                mid = _mid(jlo[i, j], jhi[i, j])
                jm[i, j] = mid
                rad = next_up(_max(jhi[i, j] - mid, mid - jlo[i, j]))
                t2, t3 = d2[i, j] * r2[q], d3[i, j] * r3[q]
                b = t2 + t3 + rad
                sumsq = sumsq + b * b
                e2, e3 = e2 + t2 * t2, e3 + t3 * t3
        eps = next_up(math.sqrt(sumsq) * grow)
        w2 = _max(_max(_mag(blo[3], bhi[3]) * r2[q], _mag(blo[4], bhi[4]) * r2[q]), _mag(blo[5], bhi[5]) * r2[q])
        w3 = _max(_max(_mag(blo[6], bhi[6]) * r3[q], _mag(blo[7], bhi[7]) * r3[q]), _mag(blo[8], bhi[8]) * r3[q])
        fk_share3[q], eps_share3[q] = _share(w2, w3), _share(math.sqrt(e2), math.sqrt(e3))
        smin_lo, smin_hi, smax_lo, smax_hi = _singular_value_bounds(jm, shifts, steps, grow, shrink, mlo, mhi)
        low = next_down(smin_lo - eps)
        nonsingular[q] = low > 0
        kinv_lo[q] = _max(next_down(low / next_up(smax_hi + eps)), 0.0)
        high = next_down(smax_lo - eps)
        kinv_hi[q] = _min(next_up(next_up(smin_hi + eps) / high), 1.0) if high > 0 else 1.0
        # det J(c) = J00 (J11 J22 - J12 J21) - J10 (J01 J22 - J02 J21), in intervals.
        alo, ahi = _mul(jlo[1, 1], jhi[1, 1], jlo[2, 2], jhi[2, 2])
        elo, ehi = _mul(jlo[2, 1], jhi[2, 1], jlo[1, 2], jhi[1, 2])
        alo, ahi = _sub(alo, ahi, elo, ehi)
        plo_, phi_ = _mul(jlo[0, 0], jhi[0, 0], alo, ahi)
        alo, ahi = _mul(jlo[0, 1], jhi[0, 1], jlo[2, 2], jhi[2, 2])
        elo, ehi = _mul(jlo[2, 1], jhi[2, 1], jlo[0, 2], jhi[0, 2])
        alo, ahi = _sub(alo, ahi, elo, ehi)
        qlo, qhi = _mul(jlo[1, 0], jhi[1, 0], alo, ahi)
        dlo, dhi = _sub(plo_, phi_, qlo, qhi)
        det_sign[q] = 1 if dlo > 0 else (-1 if dhi < 0 else 0)


def split_rows(rows: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The positive parts, negative parts and magnitudes of a row matrix, as :func:`orthorobots.proof.interval.dot`
    splits them."""
    return tuple(np.ascontiguousarray(part) for part in (np.maximum(rows, 0.0), np.minimum(rows, 0.0), np.abs(rows)))


def evaluate(center: tuple, box: tuple, c2: np.ndarray, r2: np.ndarray, c3: np.ndarray, r3: np.ndarray) -> tuple:
    """The fields of :class:`orthorobots.proof.enclosures.Enclosures` for the boxes ``[c - r, c + r]`` (``center``,
    ``box``: :func:`split_rows` of the evaluator's row matrices)."""
    n = len(c2)
    trig = np.empty((n, 8))
    for k, (c, r) in enumerate(((c2, r2), (c3, r3))):
        trig[:, 4 * k], trig[:, 4 * k + 1] = np.cos(c), np.sin(c)
        trig[:, 4 * k + 2], trig[:, 4 * k + 3] = np.cos(np.minimum(r, np.pi)), np.sin(np.minimum(r, np.pi / 2))
    pos = np.empty((n, 3, 2))
    nonsingular = np.empty(n, dtype=np.bool_)
    kinv_lo, kinv_hi = np.empty(n), np.empty(n)
    det_sign = np.empty(n, dtype=np.int64)
    fk_share3, eps_share3 = np.empty(n), np.empty(n)
    factor, tiny = iv.dot_pad(center[0].shape[1])
    _boxes(center, box, r2, r3, trig, iv.TRIG_PAD, factor, tiny, np.array(SHIFTS), NEWTON_STEPS, GROW, SHRINK, pos,
           nonsingular, kinv_lo, kinv_hi, det_sign, fk_share3, eps_share3)
    pos = np.ascontiguousarray(pos.transpose(1, 2, 0))  # (3, 2, n): contiguous bounds for the numpy tail
    rho = iv.hypot(iv.Interval(pos[0, 0], pos[0, 1]), iv.Interval(pos[1, 0], pos[1, 1]))
    return rho, iv.Interval(pos[2, 0], pos[2, 1]), nonsingular, kinv_lo, kinv_hi, det_sign, fk_share3, eps_share3
