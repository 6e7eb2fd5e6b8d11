"""Vectorised interval arithmetic on numpy arrays, with outward rounding.

An :class:`Interval` holds two float64 arrays ``lo <= hi`` of the same shape and stands for every real array between
them. Each operation returns an interval that contains every exact result.

Rounding model
--------------
- ``+``, ``-``, ``*`` and ``sqrt`` are correctly rounded in IEEE 754 (round to nearest): the exact result lies within
  half an ulp of the computed one, so moving the computed bounds one ulp outward with ``np.nextafter`` encloses it.
  This holds in the subnormal range too.
- :func:`dot` (a constant float matrix times a vector of intervals, summed term by term in a fixed order, so that
  the compiled kernels of :mod:`orthorobots.proof._enclosure_kernels` repeat it bit for bit) is padded with
  Higham's a priori bound, which holds for any summation order: the computed ``fl(sum_k c_k v_k)`` differs from the
  exact sum by at most ``gamma_n sum_k |c_k| |v_k|`` with ``gamma_n = n u / (1 - n u)``, ``u = 2**-53`` (Higham,
  *Accuracy and Stability of Numerical Algorithms*, 2nd ed., eq. 3.5). We pad by ``(n + 2) * 2u`` times that sum
  plus ``n`` times the smallest subnormal (underflow).
- ``np.cos`` / ``np.sin`` / ``np.hypot`` are not correctly rounded; numpy's float64 kernels are accurate to a few
  ulps. :data:`TRIG_PAD` (an absolute 2e-15 for cos/sin, at least 8 ulps of 1) and :data:`HYPOT_ULPS` (4 ulps) cover
  that. This is the one place where the enclosures rest on a library's documented accuracy rather than on IEEE 754.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["HYPOT_ULPS", "TRIG_PAD", "Interval", "cos_sin", "dot", "dot_pad", "hypot", "round_down", "round_up"]

#: Absolute error bound used for numpy's float64 cos and sin of a float argument (values in [-1, 1]).
TRIG_PAD = 2e-15
#: Ulps added on each side of numpy's float64 hypot.
HYPOT_ULPS = 4
_U = 2.0**-53
_TINY = 5e-324
_INF = np.inf


def round_down(x: np.ndarray) -> np.ndarray:
    """The next float below ``x`` (elementwise): a computed lower bound moved one ulp outward."""
    return np.nextafter(x, -_INF)


def round_up(x: np.ndarray) -> np.ndarray:
    """The next float above ``x`` (elementwise): a computed upper bound moved one ulp outward."""
    return np.nextafter(x, _INF)


_down, _up = round_down, round_up


@dataclass(frozen=True)
class Interval:
    """An array of closed intervals ``[lo, hi]`` (float64, same shape).

    Examples
    --------
    >>> x = Interval.point(np.array([0.1]))
    >>> y = x * x - x
    >>> bool(y.lo[0] <= 0.1 * 0.1 - 0.1 <= y.hi[0])
    True
    """

    lo: np.ndarray
    hi: np.ndarray

    @classmethod
    def point(cls, x: np.ndarray) -> Interval:
        """The degenerate interval ``[x, x]`` (x is taken as an exact float)."""
        x = np.asarray(x, dtype=float)
        return cls(x, x.copy())

    # -- views ----------------------------------------------------------------------------------------------------
    @property
    def mag(self) -> np.ndarray:
        """``max |x|`` over the interval."""
        return np.maximum(np.abs(self.lo), np.abs(self.hi))

    @property
    def mig(self) -> np.ndarray:
        """``min |x|`` over the interval (0 when it contains 0)."""
        return np.where((self.lo <= 0) & (self.hi >= 0), 0.0, np.minimum(np.abs(self.lo), np.abs(self.hi)))

    @property
    def mid(self) -> np.ndarray:
        """A float inside the interval (its rounded midpoint)."""
        return np.clip(0.5 * self.lo + 0.5 * self.hi, self.lo, self.hi)

    @property
    def rad(self) -> np.ndarray:
        """An upper bound of ``max |x - mid|`` over the interval."""
        mid = self.mid
        return _up(np.maximum(self.hi - mid, mid - self.lo))

    def __getitem__(self, key) -> Interval:
        return Interval(self.lo[key], self.hi[key])

    def contains(self, x: np.ndarray) -> np.ndarray:
        """Elementwise ``lo <= x <= hi``."""
        return (self.lo <= x) & (x <= self.hi)

    # -- arithmetic -----------------------------------------------------------------------------------------------
    def __neg__(self) -> Interval:
        return Interval(-self.hi, -self.lo)

    def __add__(self, other: Interval) -> Interval:
        return Interval(_down(self.lo + other.lo), _up(self.hi + other.hi))

    def __sub__(self, other: Interval) -> Interval:
        return Interval(_down(self.lo - other.hi), _up(self.hi - other.lo))

    def __mul__(self, other: Interval) -> Interval:
        a, b, c, d = self.lo * other.lo, self.lo * other.hi, self.hi * other.lo, self.hi * other.hi
        lo = np.minimum(np.minimum(a, b), np.minimum(c, d))
        hi = np.maximum(np.maximum(a, b), np.maximum(c, d))
        return Interval(_down(lo), _up(hi))

    def times_symmetric(self, radius: np.ndarray) -> Interval:
        """The product with ``[-radius, radius]`` (radius >= 0): ``[-m, m]``, ``m = mag * radius`` rounded up."""
        m = _up(self.mag * radius)
        return Interval(-m, m)

    def square(self) -> Interval:
        """``{x^2}`` (tighter than ``self * self`` when the interval contains 0)."""
        return Interval(_down(self.mig * self.mig), _up(self.mag * self.mag))

    def intersect(self, other: Interval) -> Interval:
        """The intersection (both must enclose the same quantity, so it is not empty)."""
        return Interval(np.maximum(self.lo, other.lo), np.minimum(self.hi, other.hi))


def dot(matrix: np.ndarray, vector: Interval) -> Interval:
    """Enclose ``matrix @ v`` for every ``v`` in ``vector``.

    Parameters
    ----------
    matrix : ndarray, shape (m, n)
        Exact float coefficients.
    vector : Interval, shape (n, N)
        N interval vectors.

    Returns
    -------
    Interval, shape (m, N)
    """
    factor, tiny = dot_pad(matrix.shape[1])
    positive, negative, size = np.maximum(matrix, 0.0), np.minimum(matrix, 0.0), np.abs(matrix)
    m, n = matrix.shape
    lo, hi, bound = (np.zeros((m, vector.lo.shape[1])) for _ in range(3))
    mag = vector.mag
    for k in range(n):  # the order of the compiled kernels: k = 0, 1, ..., the positive part first
        lo = lo + positive[:, k, None] * vector.lo[k]
        lo = lo + negative[:, k, None] * vector.hi[k]
        hi = hi + positive[:, k, None] * vector.hi[k]
        hi = hi + negative[:, k, None] * vector.lo[k]
        bound = bound + size[:, k, None] * mag[k]
    pad = _up(factor * bound + tiny)
    return Interval(_down(lo - pad), _up(hi + pad))


def dot_pad(n: int) -> tuple[float, float]:
    """``(factor, tiny)``: :func:`dot` pads an n-term product by ``factor * sum_k |c_k| mag(v_k) + tiny``.

    Each side is a 2n-term sum with ``|c| |v| <= |c| mag(v)``, hence ``gamma_2n`` (bounded by ``(2n + 2) 2u``) and
    ``2n`` subnormals of underflow.
    """
    return (2 * n + 2) * 2 * _U, 2 * n * _TINY


def cos_sin(center: np.ndarray, radius: np.ndarray) -> tuple[Interval, Interval]:
    """Enclosures of ``cos`` and ``sin`` over ``[center - radius, center + radius]``.

    Uses ``cos(c + d) = cos c cos d - sin c sin d`` (and the same for sin) with ``cos d`` in ``[cos r, 1]`` and
    ``sin d`` in ``[-sin r, sin r]`` (``|d| <= r``), so the width is ``O(r)`` and exact at ``r = 0`` up to
    :data:`TRIG_PAD`.

    Parameters
    ----------
    center, radius : ndarray
        Floats, ``radius >= 0``.
    """
    center = np.asarray(center, dtype=float)
    radius = np.asarray(radius, dtype=float)
    cos_c, sin_c = np.cos(center), np.sin(center)
    cc = Interval(_down(cos_c - TRIG_PAD), _up(cos_c + TRIG_PAD))
    sc = Interval(_down(sin_c - TRIG_PAD), _up(sin_c + TRIG_PAD))
    cos_r = np.where(radius < np.pi, np.cos(np.minimum(radius, np.pi)) - TRIG_PAD, -1.0)
    sin_r = np.where(radius < np.pi / 2, np.sin(np.minimum(radius, np.pi / 2)) + TRIG_PAD, 1.0)
    cd = Interval(np.maximum(cos_r, -1.0), np.ones_like(radius))
    sd = Interval(-np.minimum(sin_r, 1.0), np.minimum(sin_r, 1.0))
    cos = cc * cd - sc * sd
    sin = sc * cd + cc * sd
    unit = Interval(-np.ones_like(radius), np.ones_like(radius))
    return cos.intersect(unit), sin.intersect(unit)


def hypot(x: Interval, y: Interval) -> Interval:
    """Enclosure of ``sqrt(x^2 + y^2)`` over the box ``x`` times ``y``."""
    lo = np.hypot(x.mig, y.mig)
    hi = np.hypot(x.mag, y.mag)
    for _ in range(HYPOT_ULPS):
        lo, hi = _down(lo), _up(hi)
    return Interval(np.maximum(lo, 0.0), hi)
