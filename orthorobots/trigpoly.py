"""Real roots of trigonometric polynomials of degree 2, vectorised: the algebra under the IK and the singular curves.

``f(t) = a0 + a1 cos t + b1 sin t + a2 cos 2t + b2 sin 2t``.  Multiplying by ``w^2`` with ``w = exp(i t)`` gives a
quartic in ``w`` whose roots on the unit circle are the real roots ``t``; degree-1 and double-angle polynomials are
solved in closed form.
"""

from __future__ import annotations

import numpy as np

__all__ = ["trig_eval", "trig_roots"]

#: Relative size under which a coefficient group counts as zero.
ZERO = 1e-13
#: How far from the unit circle (relative) a root of the quartic may be and still count as real before polishing.
CIRCLE_TOL = 1e-6


def trig_eval(coeffs: np.ndarray, t: np.ndarray, derivative: bool = False):
    """Evaluate ``f`` (and optionally ``f'``) for coefficient rows ``coeffs[..., 5]`` at angles ``t[..., k]``."""
    a0, a1, b1, a2, b2 = (coeffs[..., i, None] for i in range(5))
    c, s, c2, s2 = np.cos(t), np.sin(t), np.cos(2 * t), np.sin(2 * t)
    value = a0 + a1 * c + b1 * s + a2 * c2 + b2 * s2
    if not derivative:
        return value
    return value, -a1 * s + b1 * c - 2 * a2 * s2 + 2 * b2 * c2


def _first_order(a0, a1, b1, period: float = 2 * np.pi):
    """Roots of ``a0 + a1 cos t + b1 sin t`` (two columns, NaN where none)."""
    amp = np.hypot(a1, b1)
    ratio = np.divide(-a0, amp, out=np.full_like(amp, np.inf), where=amp > 0)
    ok = np.abs(ratio) <= 1.0
    phase = np.arctan2(b1, a1)
    delta = np.arccos(np.clip(ratio, -1.0, 1.0))
    roots = np.stack([phase + delta, phase - delta], axis=-1)
    roots[~ok] = np.nan
    return np.mod(roots + np.pi, period) - np.pi


def trig_roots(coeffs, polish: int = 3):
    """All real roots in ``[-pi, pi)`` of degree-2 trigonometric polynomials.

    Parameters
    ----------
    coeffs : array_like, shape (n, 5)
        Rows ``(a0, a1, b1, a2, b2)``.
    polish : int
        Newton steps applied to roots found through the quartic.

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
    coeffs = np.atleast_2d(np.asarray(coeffs, dtype=float))
    n = len(coeffs)
    scale = np.abs(coeffs).max(axis=1)
    unit = coeffs / np.where(scale > 0, scale, 1.0)[:, None]
    a0, a1, b1, a2, b2 = unit.T
    roots = np.full((n, 4), np.nan)
    zero = scale == 0
    deg2 = np.hypot(a2, b2) > ZERO
    deg1 = np.hypot(a1, b1) > ZERO
    zero |= ~deg2 & ~deg1 & (np.abs(a0) <= ZERO)

    first = ~zero & ~deg2
    roots[first, :2] = _first_order(a0[first], a1[first], b1[first])

    double = deg2 & ~deg1  # a function of 2t: solve for 2t, then halve
    if double.any():
        half = _first_order(a0[double], a2[double], b2[double]) / 2.0
        roots[double] = np.concatenate([half, half + np.pi], axis=1)

    general = deg2 & deg1
    if general.any():
        g = unit[general]
        lead = (g[:, 3] - 1j * g[:, 4]) / 2.0
        poly = np.stack([(g[:, 1] - 1j * g[:, 2]) / 2.0, g[:, 0] + 0j, (g[:, 1] + 1j * g[:, 2]) / 2.0,
                         (g[:, 3] + 1j * g[:, 4]) / 2.0], axis=1) / lead[:, None]
        companion = np.zeros((len(g), 4, 4), dtype=complex)
        companion[:, 0, :] = -poly
        companion[:, 1, 0] = companion[:, 2, 1] = companion[:, 3, 2] = 1.0
        w = np.linalg.eigvals(companion)
        on_circle = np.abs(np.abs(w) - 1.0) <= CIRCLE_TOL
        t = np.where(on_circle, np.angle(w), np.nan)
        for _ in range(polish):
            value, slope = trig_eval(g, t, derivative=True)
            step = np.divide(value, slope, out=np.zeros_like(value), where=np.abs(slope) > 1e-300)
            t = t - np.clip(step, -1e-3, 1e-3)
        roots[general] = t
    roots = np.mod(roots + np.pi, 2 * np.pi) - np.pi
    roots.sort(axis=1)
    return roots, zero
