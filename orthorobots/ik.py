"""All inverse-kinematic solutions of a 3R orthogonal manipulator, in closed form and vectorised.

For a point of the half-section ``(rho, z)`` write ``u = d3 + d4 c3``, ``y = r2 + d4 s3`` and
``X = c2 u + r3 s2`` (so that ``x = d2 + X``).  Then ``X^2 + z^2 = u^2 + r3^2`` and
``2 d2 X = R(theta3) = rho^2 + z^2 - d2^2 - r2^2 - r3^2 - d3^2 - d4^2 - 2 d4 (d3 c3 + r2 s3)``.

- ``d2 != 0``: eliminating X gives ``R^2 = 4 d2^2 (u^2 + r3^2 - z^2)``, a degree-2 trigonometric polynomial in
  theta3 (the classical quartic); each real root gives one X and one theta2: up to four solutions.
- ``d2 = 0``: ``R(theta3) = 0`` is of degree 1 (two roots) and ``X = +-sqrt(u^2 + r3^2 - z^2)``: up to four.

theta2 follows from ``(X, z) = Rot(-theta2) (u, r3)``.  Every solution is checked by forward kinematics and dropped
if it misses the point by more than ``1e-9`` times the design's length scale.
"""

from __future__ import annotations

import numpy as np

from .design import Design
from .kinematics import planar_position
from .trigpoly import trig_roots

__all__ = ["inverse_kinematics", "section_ik", "theta3_polynomial"]

#: Tolerance of the forward-kinematics check, relative to the design's length scale.
FK_TOL = 1e-9


def theta3_polynomial(design: Design, rho, z) -> np.ndarray:
    """Coefficient rows ``(a0, a1, b1, a2, b2)`` of the trigonometric polynomial in theta3 whose real roots are the
    theta3 of the IK solutions of each ``(rho, z)`` (see the module notes): ``(n, 5)``.

    For ``d2 != 0`` it is the classical quartic; for ``d2 = 0`` it is of degree 1.
    """
    rho = np.atleast_1d(np.asarray(rho, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    d2, d3, r2, r3, d4 = design.as_tuple()
    k0 = rho * rho + z * z - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2
    one = np.ones_like(k0)
    if d2 == 0.0:
        coeffs = np.stack([k0, -2 * d4 * d3 * one, -2 * d4 * r2 * one, 0 * one, 0 * one], axis=1)
    else:
        coeffs = np.stack([
            k0 * k0 + 2 * d4 * d4 * (d3 * d3 + r2 * r2) - 4 * d2 * d2 * (d3 * d3 + d4 * d4 / 2 + r3 * r3 - z * z),
            -4 * k0 * d4 * d3 - 8 * d2 * d2 * d3 * d4,
            -4 * k0 * d4 * r2,
            (2 * d4 * d4 * (d3 * d3 - r2 * r2) - 2 * d2 * d2 * d4 * d4) * one,
            4 * d4 * d4 * d3 * r2 * one,
        ], axis=1)
    return coeffs


def _theta3_roots(design: Design, rho: np.ndarray, z: np.ndarray) -> np.ndarray:
    roots, _ = trig_roots(theta3_polynomial(design, rho, z))
    return roots


def section_ik(design: Design, rho, z):
    """All ``(theta2, theta3)`` that put the tip at distance ``rho`` from the first axis and height ``z``.

    Parameters
    ----------
    design : Design
    rho, z : array_like, shape (n,)
        Points of the half-section (rho >= 0).

    Returns
    -------
    theta2, theta3 : numpy.ndarray, shape (n, 4)
        Solutions, NaN-padded; valid ones first in each row.
    count : numpy.ndarray of int, shape (n,)
        Number of solutions of each point (0, 2 or 4 away from singular curves).

    Notes
    -----
    Lengths are divided by the design's length scale first (the angles do not depend on it), so that designs of any
    size give the same solutions: the quartic's coefficients grow with the fourth power of the lengths.
    """
    rho = np.atleast_1d(np.asarray(rho, dtype=float))
    z = np.atleast_1d(np.asarray(z, dtype=float))
    rho, z = np.broadcast_arrays(rho, z)
    scale = design.length_scale
    if scale != 1.0:
        design = Design(**{k: v / scale for k, v in design.as_dict().items()})
        rho, z = rho / scale, z / scale
    d2, d3, r2, r3, d4 = design.as_tuple()
    t3 = _theta3_roots(design, rho, z)
    zz = z[:, None]
    c3, s3 = np.cos(t3), np.sin(t3)
    u = d3 + d4 * c3
    if d2 == 0.0:
        radicand = u * u + r3 * r3 - zz * zz
        root = np.sqrt(np.maximum(radicand, 0.0))
        root = np.where(radicand >= -1e-12 * design.length_scale ** 2, root, np.nan)
        big_x = np.concatenate([root[:, :2], -root[:, :2]], axis=1)
        t3 = np.concatenate([t3[:, :2], t3[:, :2]], axis=1)
        u = np.concatenate([u[:, :2], u[:, :2]], axis=1)
    else:
        k0 = (rho * rho + z * z - d2 * d2 - r3 * r3 - d3 * d3 - d4 * d4 - r2 * r2)[:, None]
        big_x = (k0 - 2 * d4 * (d3 * c3 + r2 * s3)) / (2 * d2)
    norm = u * u + r3 * r3
    good_norm = norm > 1e-24 * design.length_scale ** 2
    safe = np.where(good_norm, norm, 1.0)
    c2 = (u * big_x + r3 * zz) / safe
    s2 = (r3 * big_x - u * zz) / safe
    t2 = np.where(good_norm, np.arctan2(s2, c2), np.nan)
    x, y, zc = planar_position(design, t2, t3)
    miss = np.hypot(np.hypot(x, y) - rho[:, None], zc - zz)
    valid = np.isfinite(t2) & np.isfinite(t3) & (miss <= FK_TOL * max(design.length_scale, 1.0))
    order = np.argsort(~valid, axis=1, kind="stable")
    t2 = np.take_along_axis(np.where(valid, t2, np.nan), order, axis=1)
    t3 = np.take_along_axis(np.where(valid, t3, np.nan), order, axis=1)
    return t2, t3, valid.sum(axis=1)


def inverse_kinematics(design: Design, points):
    """All joint configurations reaching each 3D point.

    Parameters
    ----------
    design : Design
    points : array_like, shape (n, 3)

    Returns
    -------
    q : numpy.ndarray, shape (n, 4, 3)
        ``(theta1, theta2, theta3)`` of each solution, angles in ``[-pi, pi]``, NaN-padded.
    count : numpy.ndarray of int, shape (n,)

    Examples
    --------
    >>> from orthorobots.design import Design
    >>> q, n = inverse_kinematics(Design(r2=1, d4=1.5), [[1.5, 0.0, 0.0]])
    >>> int(n[0])
    4
    """
    points = np.atleast_2d(np.asarray(points, dtype=float))
    rho = np.hypot(points[:, 0], points[:, 1])
    t2, t3, count = section_ik(design, rho, points[:, 2])
    x, y, _ = planar_position(design, t2, t3)
    t1 = np.arctan2(points[:, 1, None], points[:, 0, None]) - np.arctan2(y, x)
    t1 = np.mod(t1 + np.pi, 2 * np.pi) - np.pi
    return np.stack([t1, t2, t3], axis=-1), count
