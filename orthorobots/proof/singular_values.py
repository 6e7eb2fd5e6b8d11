"""Verified bounds on the largest and the smallest singular value of float 3x3 matrices.

The squared singular values ``l1 >= l2 >= l3 >= 0`` of a matrix M are the roots of the characteristic polynomial of
``M^T M``, ``p(x) = x^3 - a x^2 + b x - c`` with ``a = ||M||_F^2``, ``b = ||adj M||_F^2`` (the squares of the nine
2x2 minors) and ``c = det(M)^2``. The three coefficients are enclosed by float sums padded with a priori bounds of
their rounding errors (:func:`_coefficients`); each bound is then *verified* by the sign of ``p`` (Horner's scheme
rounded outward with ``np.nextafter``), not taken from a floating-point eigen- or singular-value routine:

- ``p`` is increasing on ``(-inf, m-]`` and on ``[m+, inf)``, where ``m- <= m+`` are the roots of ``p'``, and
  ``l3 <= m- <= l2 <= m+ <= l1`` (the roots of ``p'`` interlace those of ``p``). So a point ``x <= m-`` with
  ``p(x) < 0`` is a lower bound of ``l3``, one with ``p(x) > 0`` an upper bound; a point ``x >= m+`` with
  ``p(x) < 0`` is a lower bound of ``l1``, one with ``p(x) > 0`` an upper bound.
- For ``x >= 0``, ``p(x)`` decreases with ``a`` and ``c`` and increases with ``b``; ``m-`` increases with ``b`` and
  decreases with ``a``, ``m+`` the reverse. The bounds of ``p(x)`` and of ``m-, m+`` over the coefficient intervals
  follow from their end points, rounded outward.
- The candidate points are Newton iterates on ``p`` (from 0 upward for ``l3``, from ``a`` downward for ``l1``),
  moved by a relative ``2^-46``, then ``2^-42``, ... ``2^-12`` (:data:`SHIFTS`); the first that verifies is kept.
  When none does (near a double root, or when the enclosure of ``det M`` contains 0) the bound falls back to
  ``l3 >= c / b``, ``l3 <= m-``, ``l1 >= m+``, ``l1 <= a``, true for every matrix.

Only ``+ - * / sqrt``, comparisons and ``np.nextafter`` are used, in a fixed order, so that the compiled kernels
(:mod:`orthorobots.proof._enclosure_kernels`) repeat these operations bit for bit.
"""

from __future__ import annotations

import numpy as np

from orthorobots.proof.interval import round_down as _down
from orthorobots.proof.interval import round_up as _up

__all__ = ["GROW", "NEWTON_STEPS", "SHIFTS", "SHRINK", "singular_value_bounds"]

#: Most Newton iterations towards the smallest and the largest root of the characteristic polynomial (they stop
#: earlier once no iterate moves; near a double root Newton converges linearly).
NEWTON_STEPS = 48
#: Relative shifts of a Newton iterate tried, in order, until one verifies.
SHIFTS = (2.0**-46, 2.0**-42, 2.0**-36, 2.0**-30, 2.0**-24, 2.0**-18, 2.0**-12)
#: Factors that move a float sum or product of at most a few dozen roundings past its exact value.
GROW, SHRINK = 1.0 + 2.0**-45, 1.0 - 2.0**-45


def _coefficients(m: np.ndarray) -> tuple[np.ndarray, ...]:
    """Enclosures ``a_lo, a_hi, b_lo, b_hi, c_lo, c_hi`` of the characteristic polynomial of ``M^T M``.

    Float sums and products with a priori bounds of their rounding errors (``u = 2^-53``): a sum of at most 9
    non-negative products is within a relative ``20 u`` of its value, so it is scaled by :data:`GROW` or
    :data:`SHRINK` (``1 +- 2^-45``); a 2x2 minor ``x - y`` (``x``, ``y`` products) is within ``3 u (|x| + |y|)``,
    padded by ``2^-50 (|x| + |y|)``; so is the first-row expansion of the determinant, by ``2^-50`` times the sum of
    the magnitudes of its terms.
    """
    a = np.zeros(m.shape[0])
    for i in range(3):
        for j in range(3):
            a = a + m[:, i, j] * m[:, i, j]
    sum_lo, sum_hi = np.zeros_like(a), np.zeros_like(a)
    minors = {}
    for r0, r1 in ((0, 1), (0, 2), (1, 2)):
        for k0, k1 in ((0, 1), (0, 2), (1, 2)):
            x, y = m[:, r0, k0] * m[:, r1, k1], m[:, r0, k1] * m[:, r1, k0]
            mid, rad = x - y, (np.abs(x) + np.abs(y)) * 2.0**-50
            minors[r0, r1, k0, k1] = (mid, rad)
            low, high = _interval_magnitudes(mid, rad)
            sum_lo, sum_hi = sum_lo + low * low, sum_hi + high * high
    # det M by the first row: m00 M(12,12) - m01 M(12,02) + m02 M(12,01).
    det, rad, size = np.zeros_like(a), np.zeros_like(a), np.zeros_like(a)
    for k, (k0, k1), sign in ((0, (1, 2), 1.0), (1, (0, 2), -1.0), (2, (0, 1), 1.0)):
        mid, pad = minors[1, 2, k0, k1]
        x = sign * m[:, 0, k]
        det, rad, size = det + x * mid, rad + np.abs(x) * pad, size + np.abs(x * mid)
    low, high = _interval_magnitudes(det, rad * GROW + size * 2.0**-50)
    return (_down(a * SHRINK), _up(a * GROW), _down(sum_lo * SHRINK), _up(sum_hi * GROW), _down(low * low * SHRINK),
            _up(high * high * GROW))


def _interval_magnitudes(mid: np.ndarray, rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper bounds of ``|x|`` for ``x`` in ``[mid - rad, mid + rad]`` (``rad >= 0``)."""
    return np.maximum((np.abs(mid) - rad) * SHRINK, 0.0), (np.abs(mid) + rad) * GROW


def _p_upper(x, a_lo, b_hi, c_lo):
    """An upper bound of ``p(x)`` over the coefficient box (``x >= 0``), Horner's scheme rounded up."""
    return _up(_up(_up(_up(_up(x - a_lo) * x) + b_hi) * x) - c_lo)


def _p_lower(x, a_hi, b_lo, c_hi):
    """A lower bound of ``p(x)`` over the coefficient box (``x >= 0``), Horner's scheme rounded down."""
    return _down(_down(_down(_down(_down(x - a_hi) * x) + b_lo) * x) - c_hi)


def _newton(x, a, b, c, limit, upward: bool):
    """At most ``NEWTON_STEPS`` guarded Newton steps on ``p`` (float coefficients) from ``x``, staying on one side of
    ``limit``: a step is taken only when it moves the iterate the expected way and not past ``limit``. An iterate
    that did not move stays where it is, so stopping once none moves changes nothing."""
    for _ in range(NEWTON_STEPS):
        px = ((x - a) * x + b) * x - c
        dp = (3.0 * x - 2.0 * a) * x + b
        with np.errstate(divide="ignore", invalid="ignore"):
            step = x - px / dp
        ok = (dp > 0) & ((px < 0) & (step > x) & (step <= limit) if upward else (px > 0) & (step < x) &
                         (step >= limit))
        if not ok.any():
            break
        x = np.where(ok, step, x)
    return x


def singular_value_bounds(m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Verified bounds of the smallest and the largest singular value of each float 3x3 matrix.

    Parameters
    ----------
    m : ndarray, shape (N, 3, 3)
        Exact float matrices.

    Returns
    -------
    smin_lo, smin_hi, smax_lo, smax_hi : ndarray, shape (N,)
        ``smin_lo <= sigma_3(m) <= smin_hi`` and ``smax_lo <= sigma_1(m) <= smax_hi``.

    Examples
    --------
    >>> m = np.diag([3.0, 2.0, 0.5])[None]
    >>> lo3, hi3, lo1, hi1 = (float(v[0]) for v in singular_value_bounds(m))
    >>> lo3 <= 0.5 <= hi3 and hi3 - lo3 < 1e-12 and lo1 <= 3.0 <= hi1 and hi1 - lo1 < 1e-12
    True
    """
    m = np.asarray(m, dtype=float)
    a_lo, a_hi, b_lo, b_hi, c_lo, c_hi = _coefficients(m)
    # The roots m- <= m+ of p' = 3x^2 - 2ax + b, as b / (a + r) and (a + r) / 3 with r = sqrt(a^2 - 3b) >= 0.
    r_lo = _down(np.sqrt(np.maximum(_down(_down(a_lo * a_lo) - _up(3.0 * b_hi)), 0.0)))
    r_hi = _up(np.sqrt(np.maximum(_up(_up(a_hi * a_hi) - _down(3.0 * b_lo)), 0.0)))
    with np.errstate(divide="ignore", invalid="ignore"):
        mm_lo = np.where(b_lo > 0, _down(b_lo / _up(a_hi + r_hi)), 0.0)
        mm_hi = np.where(a_lo + r_lo > 0, _up(b_hi / _down(a_lo + r_lo)), a_hi)
    mm_hi = np.minimum(mm_hi, a_hi)
    mp_lo = _down(_down(a_lo + r_lo) / 3.0)
    mp_hi = _up(_up(a_hi + r_hi) / 3.0)
    a, b, c = 0.5 * a_lo + 0.5 * a_hi, 0.5 * b_lo + 0.5 * b_hi, 0.5 * c_lo + 0.5 * c_hi
    x3 = _newton(np.zeros_like(a), a, b, c, mm_lo, upward=True)
    x1 = _newton(a.copy(), a, b, c, mp_hi, upward=False)
    with np.errstate(divide="ignore", invalid="ignore"):
        l3_lo = np.where(b_hi > 0, np.maximum(_down(c_lo / b_hi), 0.0), 0.0)
    l3_hi, l1_lo, l1_hi = mm_hi.copy(), mp_lo.copy(), a_hi.copy()
    found = np.zeros((4, len(a)), dtype=bool)
    for shift in SHIFTS:
        below3, above3 = _down(x3 - x3 * shift), _up(x3 + x3 * shift)
        below1, above1 = _down(x1 - x1 * shift), _up(x1 + x1 * shift)
        tests = ((below3 >= 0) & (below3 <= mm_lo) & (_p_upper(below3, a_lo, b_hi, c_lo) < 0),
                 (above3 <= mm_lo) & (_p_lower(above3, a_hi, b_lo, c_hi) > 0),
                 (below1 >= mp_hi) & (_p_upper(below1, a_lo, b_hi, c_lo) < 0),
                 (above1 >= mp_hi) & (_p_lower(above1, a_hi, b_lo, c_hi) > 0))
        for k, (test, value) in enumerate(zip(tests, (below3, above3, below1, above1), strict=True)):
            take = test & ~found[k]
            found[k] |= take
            if k == 0:
                l3_lo = np.where(take, np.maximum(value, l3_lo), l3_lo)
            elif k == 1:
                l3_hi = np.where(take, np.minimum(value, l3_hi), l3_hi)
            elif k == 2:
                l1_lo = np.where(take, np.maximum(value, l1_lo), l1_lo)
            else:
                l1_hi = np.where(take, np.minimum(value, l1_hi), l1_hi)
    l1_lo = np.maximum(l1_lo, 0.0)  # (a lower bound of a square)
    return (np.maximum(_down(np.sqrt(l3_lo)), 0.0), _up(np.sqrt(l3_hi)), np.maximum(_down(np.sqrt(l1_lo)), 0.0),
            _up(np.sqrt(l1_hi)))
