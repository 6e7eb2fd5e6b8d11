"""Enclosures over boxes of the joint domain: the tip's (rho, z), a lower and an upper bound of ``k^-1``, whether the
box is proven nonsingular, and the proven sign of ``det J`` at its centre.

Every coordinate of the tip and of its derivatives is a trigonometric polynomial ``f(t2)^T C g(t3)``
(:attr:`orthorobots.robot.chain_geometry.ChainGeometry.coefficients`), evaluated here on the nine products
``f_i g_j`` with the outward-rounded interval arithmetic of :mod:`orthorobots.proof.interval`.

Box enclosures (centre c, radii r): FK in the mean-value form ``p(c) + [dp/dt2] [-r2, r2] + [dp/dt3] [-r3, r3]``
(intersected with the direct interval evaluation), and ``||J(t) - J(c)||_2 <= eps`` with
``eps = || |dJ/dt2| r2 + |dJ/dt3| r3 ||_F`` from interval second derivatives. By Weyl's inequality the singular values
of J(t) are within ``eps`` of those of J(c); those are computed by LAPACK and padded by :data:`SVD_PAD` times
sigma_max (the one step that rests on a floating-point error bound, LAPACK's backward stability, not on interval
arithmetic).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orthorobots.proof import interval as iv
from orthorobots.robot.chain_geometry import TRIG_DERIVATIVE, ChainGeometry

__all__ = ["SVD_PAD", "Enclosures", "Evaluator"]

#: Relative padding of the floating-point singular values of J(c): ``|sigma_computed - sigma| <= SVD_PAD sigma_max``.
#: LAPACK's SVD is backward stable with an error of a small multiple of u ||J|| (u = 1.1e-16) for a 3x3 matrix.
SVD_PAD = 1e-12


@dataclass
class Enclosures:
    """Per-box enclosures (scaled lengths), arrays of length N."""

    rho: iv.Interval
    z: iv.Interval
    nonsingular: np.ndarray  # sigma_min > 0 proven on the box
    kinv_lo: np.ndarray
    kinv_hi: np.ndarray
    det_sign: np.ndarray  # sign of det J(c) when proven, else 0


def _products(cos2: iv.Interval, sin2: iv.Interval, cos3: iv.Interval, sin3: iv.Interval) -> iv.Interval:
    """The nine products ``f_i g_j`` (index 3 i + j) as an Interval of shape (9, N)."""
    one = iv.Interval.point(np.ones_like(cos2.lo))
    f, g = (one, cos2, sin2), (one, cos3, sin3)
    parts = []
    for i in range(3):
        for j in range(3):
            parts.append(g[j] if i == 0 else f[i] if j == 0 else f[i] * g[j])
    return iv.Interval(np.stack([p.lo for p in parts]), np.stack([p.hi for p in parts]))


def _rows(coefficients: np.ndarray, a: int, b: int) -> np.ndarray:
    """Rows (3, 9) of the derivative d^a/dt2^a d^b/dt3^b of p, on the products f_i g_j."""
    da, db = np.linalg.matrix_power(TRIG_DERIVATIVE, a), np.linalg.matrix_power(TRIG_DERIVATIVE, b)
    return np.stack([(da.T @ coefficients[k] @ db).reshape(9) for k in range(3)])


class Evaluator:
    """Enclosures over boxes of a geometry (coefficient rows precomputed)."""

    def __init__(self, geometry: ChainGeometry) -> None:
        c = geometry.coefficients
        self.center_rows = np.concatenate([_rows(c, 0, 0), _rows(c, 1, 0), _rows(c, 0, 1)])
        self.box_rows = np.concatenate([_rows(c, *ab) for ab in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))])

    def __call__(self, c2: np.ndarray, r2: np.ndarray, c3: np.ndarray, r3: np.ndarray) -> Enclosures:
        zero = np.zeros_like(c2)
        centre = iv.dot(self.center_rows, _products(*iv.cos_sin(c2, zero), *iv.cos_sin(c3, zero)))
        box = iv.dot(self.box_rows, _products(*iv.cos_sin(c2, r2), *iv.cos_sin(c3, r3)))
        p_c, p2_c, p3_c = centre[0:3], centre[3:6], centre[6:9]
        p_b, p2_b, p3_b, p22, p23, p33 = (box[3 * k:3 * k + 3] for k in range(6))
        # FK: mean-value form, intersected with the direct evaluation.
        pos = (p_c + p2_b.times_symmetric(r2) + p3_b.times_symmetric(r3)).intersect(p_b)
        rho = iv.hypot(pos[0], pos[1])
        z = pos[2]
        # J(c) as an interval matrix; its midpoint Jm and radius.
        zeros = iv.Interval.point(np.zeros_like(c2))
        col1 = (-p_c[1], p_c[0], zeros)
        cols = [col1, tuple(p2_c[k] for k in range(3)), tuple(p3_c[k] for k in range(3))]
        jm = np.stack([np.stack([cols[j][i].mid for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        jrad = np.stack([np.stack([cols[j][i].rad for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        # |dJ/dt2| and |dJ/dt3| over the box (entrywise magnitudes), (N, 3, 3).
        d2 = [(p2_b[1].mag, p2_b[0].mag, np.zeros_like(c2)), tuple(p22[k].mag for k in range(3)),
              tuple(p23[k].mag for k in range(3))]
        d3 = [(p3_b[1].mag, p3_b[0].mag, np.zeros_like(c2)), tuple(p23[k].mag for k in range(3)),
              tuple(p33[k].mag for k in range(3))]
        m2 = np.stack([np.stack([d2[j][i] for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        m3 = np.stack([np.stack([d3[j][i] for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        bound = m2 * r2[:, None, None] + m3 * r3[:, None, None] + jrad
        # Sums and products of non-negative floats, < 40 operations: relative error < 40 u; pad by 1e-12.
        eps = np.sqrt(np.sum(bound * bound, axis=(1, 2))) * (1 + 1e-12) + 1e-300
        sigma = np.linalg.svd(jm, compute_uv=False)
        smax, smin = sigma[:, 0], sigma[:, 2]
        e = (eps + SVD_PAD * smax) * (1 + 1e-12)
        nonsingular = smin - e > 0
        kinv_lo = np.maximum((smin - e) / (smax + e) * (1 - 1e-14), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            kinv_hi = np.where(smax - e > 0, np.minimum((smin + e) / (smax - e) * (1 + 1e-14), 1.0), 1.0)
        det = col1[0] * (cols[1][1] * cols[2][2] - cols[1][2] * cols[2][1]) \
            - col1[1] * (cols[1][0] * cols[2][2] - cols[1][2] * cols[2][0])
        det_sign = np.where(det.lo > 0, 1, np.where(det.hi < 0, -1, 0))
        return Enclosures(rho, z, nonsingular, kinv_lo, kinv_hi, det_sign)
