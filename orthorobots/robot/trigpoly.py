"""Real roots of trigonometric polynomials of degree 2, vectorised: the algebra under the IK and the singular curves.

``f(t) = a0 + a1 cos t + b1 sin t + a2 cos 2t + b2 sin 2t``.  Degree-1 and double-angle polynomials are solved in
closed form.  The general case is a quartic: with the half-angle substitution ``t = phi + 2 atan(x)`` it is a real
quartic in x, solved by Ferrari's closed form in real arithmetic; each row's factorisation and roots are checked
(backward error at round-off level) and a row that fails is solved again from the companion matrix of the quartic
in ``w = exp(i t)`` (whose roots on the unit circle are the real roots).  The companion route is also available for
every row (``method="companion"``): it is the reference the tests compare with, about five times slower.
"""

from __future__ import annotations

import numpy as np

from orthorobots._tolerances import TINY
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot._rows import clip, row_argmax, row_max, row_nanmax, safe_divide, sort_rows, wrap_angle

__all__ = ["METHODS", "cos_third_arccos", "trig_eval", "trig_roots"]

#: Relative size under which a coefficient group counts as zero.
ZERO = 1e-13
#: How far from the unit circle (relative) a root of the quartic may be and still count as real before polishing.
CIRCLE_TOL = 1e-6
#: Largest relative backward error of a closed-form factorisation or root accepted without the companion fallback.
CHECK_TOL = 1e-10
#: Largest residual ``|f(t)|`` (of the unit-scaled polynomial) of a closed-form root accepted without the fallback.
RESIDUAL_TOL = CHECK_TOL * 16
#: Largest Newton step on a root (radians): a polish, never a jump to another root.
NEWTON_STEP = 1e-3
METHODS = ("closed-form", "companion")
#: Below this many general rows the companion route is the faster one (fewer array operations), and it is used.
SMALL = 16
#: The initial value of :func:`cos_third_arccos`'s Halley step: coefficients (constant first) of a degree-5
#: polynomial in ``t = sqrt(1 + y)`` within 1.44e-6 (relative) of ``f = (cos(arccos(y) / 3) - 1/2) / t`` on
#: ``[0, sqrt 2]`` (a minimax fit by Lawson's reweighted least squares at Chebyshev nodes).
TRISECT_GUESS = (0.4082477051293377, -0.055523181914784586, 0.01860469952050952, -0.007198771621406634,
                 0.002256155520622208, -0.0003616859604096412)
#: Eight equally spaced angles: the half-angle substitution is centred away from the largest of |f| at these.
_PROBES = np.arange(8) * np.pi / 4


def trig_eval(coeffs: np.ndarray, t: np.ndarray, derivative: bool = False):
    """Evaluate ``f`` (and optionally ``f'``) for coefficient rows ``coeffs[..., 5]`` at angles ``t[..., k]``."""
    return _eval_cos_sin(coeffs, np.cos(t), np.sin(t), derivative)


def _eval_cos_sin(coeffs: np.ndarray, c: np.ndarray, s: np.ndarray, derivative: bool = False):
    """:func:`trig_eval` at the angles whose cosines and sines are ``c, s``."""
    a0, a1, b1, a2, b2 = (coeffs[..., i, None] for i in range(5))
    c2, s2 = 2.0 * c * c - 1.0, 2.0 * s * c
    value = a0 + a1 * c + b1 * s + a2 * c2 + b2 * s2
    if not derivative:
        return value
    return value, -a1 * s + b1 * c - 2 * a2 * s2 + 2 * b2 * c2


def half_angle_cos_sin(x, cp, sp):
    """``cos t, sin t`` of ``t = phi + 2 atan(x)`` without a transcendental call: ``cos(2 atan x) = (1 - x^2) /
    (1 + x^2)`` and ``sin(2 atan x) = 2 x / (1 + x^2)`` (in ``v = 1 / x`` where ``|x| > 1``: no overflow, and
    ``x = +-inf`` gives ``t = phi + pi``), rotated by ``phi`` (``cp, sp = cos phi, sin phi``).  Each is within a few
    units of round-off of the exact value; NaN where ``x`` is NaN.  The compiled kernel's ``_half_angle`` evaluates
    the same operations."""
    big = np.abs(x) > 1.0
    v = safe_divide(1.0, x, big, x)
    v2 = v * v
    d = 1.0 / (1.0 + v2)
    c = np.where(big, v2 - 1.0, 1.0 - v2) * d
    s = 2.0 * v * d
    return cp * c - sp * s, sp * c + cp * s


def turned_cos_sin(c, s, delta):
    """``cos(t - delta), sin(t - delta)`` from ``c, s = cos t, sin t`` for a Newton step ``|delta| <=``
    :data:`NEWTON_STEP` by angle addition, with ``cos delta`` and ``sin delta`` by their Taylor series to
    ``delta^4`` and ``delta^5``: the remainders are below ``delta^6 / 720 < 1.4e-21`` and ``delta^7 / 5040 < 2e-25``
    for ``|delta| <= 1e-3``, far under the round-off of a number near 1 (1.1e-16).  The compiled kernel's
    ``_turned`` evaluates the same operations."""
    d2 = delta * delta
    cd = 1.0 - d2 * (0.5 - d2 * (1.0 / 24.0))
    sd = delta * (1.0 - d2 * (1.0 / 6.0 - d2 * (1.0 / 120.0)))
    return c * cd + s * sd, s * cd - c * sd


def cos_third_arccos(y):
    """``cos(arccos(y) / 3)`` (``y`` clipped to ``[-1, 1]``) without a transcendental call: the root ``c`` in
    ``[1/2, 1]`` of ``4 c^3 - 3 c = y``, the largest root of a cubic with three real roots in the trigonometric form.

    With ``c = 1/2 + t f`` and ``t = sqrt(1 + y)`` the cubic is ``h(f) = f^2 (6 + 4 t f) - 1 = 0``, whose root ``f``
    lies in ``[1 / sqrt 8, 1 / sqrt 6]`` and is a smooth function of ``t`` with ``h'(f) = 12 f (1 + t f) >= 4``
    (well conditioned even at ``y = -1``, where ``c = 1/2`` is a double root of the cubic in ``c``).
    :data:`TRISECT_GUESS` gives ``f`` to 1.5e-6 and one Halley step on ``h`` (cubic convergence) to round-off, so
    the result is within
    a few units of round-off of the exact value for the float ``y`` (``1 + y`` is exact for ``y <= -1/2``); NaN stays
    NaN.  The compiled kernel's ``_cos_third`` evaluates the same operations.

    Examples
    --------
    >>> float(cos_third_arccos(-1.0)), float(cos_third_arccos(1.0))
    (0.5, 1.0)
    """
    t = np.sqrt(clip(1.0 + y, 0.0, 2.0))
    g = TRISECT_GUESS
    f = g[0] + t * (g[1] + t * (g[2] + t * (g[3] + t * (g[4] + t * g[5]))))
    tf = t * f
    h = f * f * (6.0 + 4.0 * tf) - 1.0
    slope = 12.0 * f * (1.0 + tf)
    f = f - 2.0 * h * slope / (2.0 * slope * slope - h * (12.0 + 24.0 * tf))  # Halley: h'' = 12 + 24 t f
    return 0.5 + t * f


def _first_order(a0, a1, b1, period: float = 2 * np.pi):
    """Roots of ``a0 + a1 cos t + b1 sin t`` (two columns, NaN where none)."""
    amp = np.sqrt(a1 * a1 + b1 * b1)
    ratio = safe_divide(-a0, amp, amp > 0, np.inf)
    ok = np.abs(ratio) <= 1.0
    phase = np.arctan2(b1, a1)
    delta = np.arccos(clip(ratio, -1.0, 1.0))
    roots = np.stack([phase + delta, phase - delta], axis=-1)
    roots[~ok] = np.nan
    return wrap_angle(roots) if period == 2 * np.pi else np.mod(roots + np.pi, period) - np.pi


def _polish(g: np.ndarray, t: np.ndarray, steps: int) -> np.ndarray:
    """Newton steps on ``f(t) = 0`` (each at most :data:`NEWTON_STEP`), NaN roots left alone."""
    for _ in range(steps):
        value, slope = trig_eval(g, t, derivative=True)
        step = safe_divide(value, slope, np.abs(slope) > TINY)
        t = t - clip(step, -NEWTON_STEP, NEWTON_STEP)
    return t


def _guarded_newton(g: np.ndarray, t: np.ndarray, c: np.ndarray, s: np.ndarray):
    """One Newton step on ``f(t) = 0``, kept only where it lowers ``|f|`` (at a double root the step is
    meaningless: ``f'`` vanishes with ``f``); ``c, s``: cos and sin of ``t``.  Returns the roots and their cos and
    sin (of the moved angle by :func:`turned_cos_sin`)."""
    value, slope = _eval_cos_sin(g, c, s, derivative=True)
    step = clip(safe_divide(value, slope, np.abs(slope) > TINY), -NEWTON_STEP, NEWTON_STEP)
    moved_c, moved_s = turned_cos_sin(c, s, step)
    keep = np.abs(_eval_cos_sin(g, moved_c, moved_s)) < np.abs(value)
    return np.where(keep, t - step, t), np.where(keep, moved_c, c), np.where(keep, moved_s, s)


def _companion_roots(g: np.ndarray) -> np.ndarray:
    """Real roots (NaN for the others) from the eigenvalues of the companion matrix of the quartic in
    ``w = exp(i t)``: the reference route."""
    lead = (g[:, 3] - 1j * g[:, 4]) / 2.0
    poly = np.stack([(g[:, 1] - 1j * g[:, 2]) / 2.0, g[:, 0] + 0j, (g[:, 1] + 1j * g[:, 2]) / 2.0,
                     (g[:, 3] + 1j * g[:, 4]) / 2.0], axis=1) / lead[:, None]
    companion = np.zeros((len(g), 4, 4), dtype=complex)
    companion[:, 0, :] = -poly
    companion[:, 1, 0] = companion[:, 2, 1] = companion[:, 3, 2] = 1.0
    w = np.linalg.eigvals(companion)
    on_circle = np.abs(np.abs(w) - 1.0) <= CIRCLE_TOL
    return np.where(on_circle, np.angle(w), np.nan)


def _largest_cubic_root(a, b, c):
    """Largest real root of ``m^3 + a m^2 + b m + c`` (real coefficients; Cardano or the trigonometric form,
    by :func:`cos_third_arccos`)."""
    p = b - a * a / 3.0
    q = 2.0 * a * a * a / 27.0 - a * b / 3.0 + c  # no ** 3: numpy's pow is a hundred times slower here
    p3 = p / 3.0
    disc = (q / 2.0) ** 2 + p3 * p3 * p3
    one = disc > 0
    sq = np.sqrt(np.where(one, disc, 0.0))
    u = np.cbrt(-q / 2.0 - np.where(q >= 0, sq, -sq))
    single = u - safe_divide(p, 3.0 * u, u != 0)
    neg = np.minimum(p, 0.0)
    amp = 2.0 * np.sqrt(-neg / 3.0)
    arg = safe_divide(3.0 * q, 2.0 * neg, neg < 0) * np.sqrt(-3.0 / np.where(neg < 0, neg,
                                                                                                        -1.0))
    three = amp * cos_third_arccos(arg)
    m = np.where(one, single, three) - a / 3.0
    for _ in range(2):  # Newton steps against the rounding of the closed form
        value = ((m + a) * m + b) * m + c
        slope = (3.0 * m + 2.0 * a) * m + b
        m = m - safe_divide(value, slope, np.abs(slope) > TINY)
    return m


def _quadratic_roots(b, c, tol):
    """Real roots of ``y^2 + b y + c`` (stable form), a double root where the discriminant is negative by less than
    ``tol``; NaN for complex roots.  Shape ``(n, 2)``."""
    disc = b * b - 4.0 * c
    disc = np.where((disc < 0) & (disc >= -tol), 0.0, disc)
    sq = np.sqrt(np.where(disc >= 0, disc, np.nan))
    first = (-b - np.where(b >= 0, sq, -sq)) / 2.0
    second = safe_divide(c, first, first != 0, -b / 2.0)
    return np.stack([first, second], axis=1)


def _closed_form_roots(g: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Real roots through the half-angle substitution ``t = phi + 2 atan(x)`` and Ferrari's closed form of the real
    quartic in x; ``phi + pi`` is where |f| is largest among eight angles, so no root runs to ``x = inf``.

    Returns the roots ``(n, 4)`` (NaN-padded), the rows that fail the checks (backward error of the
    factorisation into two quadratics and of each root above :data:`CHECK_TOL`: those must be solved again) and the
    roots' cos and sin (:func:`half_angle_cos_sin`, from x: no call of cos or sin).
    """
    values = trig_eval(g, _PROBES[None, :])
    phi = _PROBES[row_argmax(np.abs(values))] - np.pi
    cp, sp, c2p, s2p = np.cos(phi), np.sin(phi), np.cos(2 * phi), np.sin(2 * phi)
    a0, a1, b1, a2, b2 = g.T
    ra1, rb1 = a1 * cp + b1 * sp, b1 * cp - a1 * sp
    ra2, rb2 = a2 * c2p + b2 * s2p, b2 * c2p - a2 * s2p
    lead = a0 - ra1 + ra2  # f(phi + pi)
    e3, e2, e1, e0 = ((2 * rb1 - 4 * rb2) / lead, (2 * a0 - 6 * ra2) / lead, (2 * rb1 + 4 * rb2) / lead,
                      (a0 + ra1 + ra2) / lead)
    shift = e3 / 4.0
    p = e2 - 6.0 * shift * shift
    shift2 = shift * shift
    q = e1 - 2.0 * e2 * shift + 8.0 * shift2 * shift
    r = e0 - e1 * shift + e2 * shift2 - 3.0 * shift2 * shift2
    m = np.maximum(_largest_cubic_root(p, p * p / 4.0 - r, -q * q / 8.0), 0.0)
    s = np.sqrt(2.0 * m)
    q_s = safe_divide(q, s, s > 0)
    alpha, beta = p / 2.0 + m + q_s / 2.0, p / 2.0 + m - q_s / 2.0
    size = 1.0 + np.abs(p) + np.abs(q) + np.abs(r)
    # A conjugate pair whose half-angles are within CIRCLE_TOL of real counts as a double real root, as in the
    # companion route (|w| within CIRCLE_TOL of 1): |Im y| <= CIRCLE_TOL (1 + x^2) / 2.
    spread = 1.0 + (np.abs(s) / 2.0 + np.abs(shift)) ** 2
    near = CIRCLE_TOL ** 2 * spread * spread
    y = np.concatenate([_quadratic_roots(-s, alpha, near), _quadratic_roots(s, beta, near)], axis=1)
    x = y - shift[:, None]
    t = phi[:, None] + 2.0 * np.arctan(x)
    c, s = half_angle_cos_sin(x, cp[:, None], sp[:, None])
    bad = np.abs(alpha * beta - r) > CHECK_TOL * size * (1.0 + m) ** 2
    bad |= ~np.isfinite(m) | (lead == 0)
    residual = np.abs(_eval_cos_sin(g, c, s))
    bad |= row_nanmax(residual) > RESIDUAL_TOL
    return t, bad, c, s


def _general_roots(g: np.ndarray, polish: int, method: str):
    """Real roots of rows with both a degree-1 and a degree-2 part (``g`` scaled to a largest coefficient of 1):
    ``(roots, cos, sin, exact)``, where the rows ``exact`` (solved by the closed form) have the roots' cos and sin
    and the others NaN there."""
    n = len(g)
    if method == "companion" or n < SMALL:
        nan = np.full((n, 4), np.nan)
        return _polish(g, _companion_roots(g), polish), nan, nan, np.zeros(n, dtype=bool)
    with np.errstate(all="ignore"):
        t, bad, c, s = _closed_form_roots(g)
    if polish:
        t, c, s = _guarded_newton(g, t, c, s)  # the closed form is at round-off level already: one step
    if bad.any():
        t[bad] = _polish(g[bad], _companion_roots(g[bad]), polish)
    return t, c, s, ~bad


def trig_roots(coeffs, polish: int = 3, method: str = "closed-form"):
    """All real roots in ``[-pi, pi)`` of degree-2 trigonometric polynomials.

    Parameters
    ----------
    coeffs : array_like, shape (n, 5)
        Rows ``(a0, a1, b1, a2, b2)``.
    polish : int
        Newton steps applied to roots found through the quartic.
    method : {"closed-form", "companion"}
        How the quartic is solved: Ferrari's closed form, checked, with the companion matrix as fallback (the
        default; calls with fewer than :data:`SMALL` general rows use the companion matrix, which is then faster),
        or the companion matrix's eigenvalues for every row (the reference the tests compare with).

    Returns
    -------
    roots : numpy.ndarray, shape (n, 4)
        Roots, NaN-padded, sorted ascending within a row (NaN last).
    identically_zero : numpy.ndarray of bool, shape (n,)
        Rows whose polynomial vanishes for every t (their roots are NaN).

    Examples
    --------
    >>> r, z = trig_roots([[0.0, 0.0, 0.0, 1.0, 0.0]])      # cos 2t = 0
    >>> np.round(r, 6).tolist()
    [[-2.356194, -0.785398, 0.785398, 2.356194]]
    """
    return _roots_cos_sin(coeffs, polish, method)[:2]


def _roots_cos_sin(coeffs, polish: int = 3, method: str = "closed-form"):
    """:func:`trig_roots` and the cos and sin of every root, ``(roots, identically_zero, cos, sin)``: those of the
    roots found by the closed form carried from it (:func:`half_angle_cos_sin`, :func:`turned_cos_sin`), the
    others' by ``np.cos``, ``np.sin`` of the returned roots (NaN where a root is)."""
    if method not in METHODS:
        raise InvalidParameter("method", method, f"one of {', '.join(METHODS)}")
    coeffs = np.atleast_2d(np.asarray(coeffs, dtype=float))
    n = len(coeffs)
    scale = row_max(np.abs(coeffs))
    unit = coeffs / np.where(scale > 0, scale, 1.0)[:, None]
    a0, a1, b1, a2, b2 = unit.T
    roots = np.full((n, 4), np.nan)
    zero = scale == 0
    deg2 = np.sqrt(a2 * a2 + b2 * b2) > ZERO  # unit coefficients: no overflow
    deg1 = np.sqrt(a1 * a1 + b1 * b1) > ZERO
    zero |= ~deg2 & ~deg1 & (np.abs(a0) <= ZERO)

    first = ~zero & ~deg2
    roots[first, :2] = _first_order(a0[first], a1[first], b1[first])

    double = deg2 & ~deg1  # a function of 2t: solve for 2t, then halve
    if double.any():
        half = _first_order(a0[double], a2[double], b2[double]) / 2.0
        roots[double] = np.concatenate([half, half + np.pi], axis=1)

    general = deg2 & deg1
    cos, sin, exact = np.full((n, 4), np.nan), np.full((n, 4), np.nan), np.zeros(n, dtype=bool)
    if general.any():
        roots[general], cos[general], sin[general], exact[general] = _general_roots(unit[general], polish, method)
    roots, cos, sin = sort_rows(wrap_angle(roots), cos, sin)
    other = ~exact
    if other.all():
        cos, sin = np.cos(roots), np.sin(roots)
    elif other.any():
        cos[other], sin[other] = np.cos(roots[other]), np.sin(roots[other])
    return roots, zero, cos, sin
