"""Enclosures over boxes of the joint domain: the tip's (rho, z), a lower and an upper bound of ``k^-1``, whether the
box is proven nonsingular, and the proven sign of ``det J`` at its centre.

Every coordinate of the tip and of its derivatives is a trigonometric polynomial ``f(t2)^T C g(t3)``
(:attr:`orthorobots.robot.chain_geometry.ChainGeometry.coefficients`), evaluated here on the nine products
``f_i g_j`` with the outward-rounded interval arithmetic of :mod:`orthorobots.proof.interval`.

Box enclosures (centre c, radii r): FK in the mean-value form ``p(c) + [dp/dt2] [-r2, r2] + [dp/dt3] [-r3, r3]``
(intersected with the direct interval evaluation), and ``||J(t) - Jm||_2 <= eps`` with
``eps = || |dJ/dt2| r2 + |dJ/dt3| r3 + rad J(c) ||_F`` (rounded up) from interval second derivatives, where ``Jm`` is
the float midpoint of the interval matrix J(c). By Weyl's inequality the singular values of J(t) are within ``eps``
of those of ``Jm``, whose extreme singular values are bounded by
:func:`orthorobots.proof.singular_values.singular_value_bounds` (verified by the sign of the characteristic
polynomial, not taken from LAPACK).

:meth:`Evaluator.__call__` runs the compiled kernel of :mod:`orthorobots.proof._enclosure_kernels` when
:func:`compiled` says so: the same operations in the same order, so the same bounds bit for bit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from orthorobots import engine
from orthorobots.proof import determinant
from orthorobots.proof import interval as iv
from orthorobots.proof.singular_values import GROW, singular_value_bounds
from orthorobots.robot.chain_geometry import TRIG_DERIVATIVE, ChainGeometry

__all__ = ["Enclosures", "Evaluator", "compiled"]


def compiled() -> bool:
    """True when the proofs run the compiled kernels: under the numba engine, and under ``"auto"`` whenever numba is
    importable (a proof evaluates thousands of boxes, so loading the kernels, about 0.5 s, always pays)."""
    if engine.requested() == "auto":
        if not engine.available():
            return False
        engine.announce(engine.KERNEL_GROUPS["proof"])
        return True
    return engine.compiled()


@dataclass
class Enclosures:
    """Per-box enclosures (scaled lengths), arrays of length N."""

    rho: iv.Interval
    z: iv.Interval
    nonsingular: np.ndarray  # sigma_min > 0 proven on the box
    kinv_lo: np.ndarray
    kinv_hi: np.ndarray
    det_sign: np.ndarray  # sign of det J(c) when proven, else 0
    #: Not bounds: the shares of theta3 in the widths, in [0, 1] (theta2 has the rest): ``w3 / (w2 + w3)`` of the FK
    #: terms ``w = max |dp/dt| r`` and ``e3 / (e2 + e3)`` of the Weyl radius terms ``e = || |dJ/dt| r ||_F``. The
    #: covering splits a box across the axis that dominates (:meth:`~orthorobots.proof.covering.Covering.axes`).
    fk_share3: np.ndarray
    eps_share3: np.ndarray
    #: Like ``eps_share3``, of the test that proves the box nonsingular: the determinant's terms where the Weyl bound
    #: leaves it open (:func:`orthorobots.proof.determinant.nonsingular`), else the Weyl radius's.
    nonsingular_share3: np.ndarray | None = None

    def __post_init__(self) -> None:
        if self.nonsingular_share3 is None:
            self.nonsingular_share3 = self.eps_share3.copy()


def _products(cos2: iv.Interval, sin2: iv.Interval, cos3: iv.Interval, sin3: iv.Interval) -> iv.Interval:
    """The nine products ``f_i g_j`` (index 3 i + j) as an Interval of shape (9, N)."""
    one = iv.Interval.point(np.ones_like(cos2.lo))
    f, g = (one, cos2, sin2), (one, cos3, sin3)
    parts = []
    for i in range(3):
        for j in range(3):
            parts.append(g[j] if i == 0 else f[i] if j == 0 else f[i] * g[j])
    return iv.Interval(np.stack([p.lo for p in parts]), np.stack([p.hi for p in parts]))


def _share(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``b / (a + b)``, 0.5 when both are 0."""
    total = a + b
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(total > 0, b / total, 0.5)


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
        self.det_coefficients = determinant.coefficients(geometry)
        self._split: tuple | None = None  # the row matrices as the compiled kernel takes them, made on first use

    def __call__(self, c2: np.ndarray, r2: np.ndarray, c3: np.ndarray, r3: np.ndarray,
                 try_determinant: bool | tuple = True) -> Enclosures:
        """The enclosures over the boxes ``[c - r, c + r]``; with ``try_determinant``, boxes the Weyl bound leaves open
        are tried by the determinant (:func:`orthorobots.proof.determinant.nonsingular`): all of them, or, for a
        square ``(rho0, rho1, z0, z1)``, those whose FK enclosure meets it."""
        c2, r2, c3, r3 = (np.ascontiguousarray(x, dtype=float) for x in (c2, r2, c3, r3))
        if compiled():
            from orthorobots.proof import _enclosure_kernels

            if self._split is None:
                self._split = tuple(_enclosure_kernels.split_rows(rows) for rows in (self.center_rows, self.box_rows))
            enc = Enclosures(*_enclosure_kernels.evaluate(*self._split, c2, r2, c3, r3))
        else:
            enc = self.reference(c2, r2, c3, r3)
        # Where the Weyl bound leaves nonsingularity open, the determinant may still prove it.
        open_ = ~enc.nonsingular
        if isinstance(try_determinant, tuple):
            r0, r1, z0, z1 = try_determinant
            open_ &= (enc.rho.lo <= r1) & (enc.rho.hi >= r0) & (enc.z.lo <= z1) & (enc.z.hi >= z0)
        open_ = np.flatnonzero(open_) if try_determinant is not False else ()
        if len(open_):
            proven, share3 = determinant.nonsingular(*self.det_coefficients, c2[open_], r2[open_], c3[open_],
                                                     r3[open_])
            enc.nonsingular[open_] = proven
            enc.nonsingular_share3[open_] = share3
        return enc

    def reference(self, c2: np.ndarray, r2: np.ndarray, c3: np.ndarray, r3: np.ndarray) -> Enclosures:
        """The enclosures by the numpy interval arithmetic (the truth the compiled kernel is held to)."""
        up = iv.round_up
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
        jrad = [[cols[j][i].rad for j in range(3)] for i in range(3)]
        # |dJ/dt2| and |dJ/dt3| over the box (entrywise magnitudes), by column.
        d2 = [(p2_b[1].mag, p2_b[0].mag, zero), *(tuple(d[k].mag for k in range(3)) for d in (p22, p23))]
        d3 = [(p3_b[1].mag, p3_b[0].mag, zero), *(tuple(d[k].mag for k in range(3)) for d in (p23, p33))]
        # eps >= || |dJ/dt2| r2 + |dJ/dt3| r3 + rad J(c) ||_F, row by row: a float sum of non-negative terms (relative
        # error below 20 u), scaled by 1 + 2^-45 and rounded up.
        sumsq, e2, e3 = zero, zero, zero
        for i in range(3):
            for j in range(3):
                t2, t3 = d2[j][i] * r2, d3[j][i] * r3
                b = t2 + t3 + jrad[i][j]
                sumsq = sumsq + b * b
                e2, e3 = e2 + t2 * t2, e3 + t3 * t3
        eps = up(np.sqrt(sumsq) * GROW)
        w2 = np.maximum(np.maximum(p2_b[0].mag * r2, p2_b[1].mag * r2), p2_b[2].mag * r2)
        w3 = np.maximum(np.maximum(p3_b[0].mag * r3, p3_b[1].mag * r3), p3_b[2].mag * r3)
        fk_share3, eps_share3 = _share(w2, w3), _share(np.sqrt(e2), np.sqrt(e3))
        smin_lo, smin_hi, smax_lo, smax_hi = singular_value_bounds(jm)
        low = iv.round_down(smin_lo - eps)
        nonsingular = low > 0
        kinv_lo = np.maximum(iv.round_down(low / up(smax_hi + eps)), 0.0)
        high = iv.round_down(smax_lo - eps)
        with np.errstate(divide="ignore", invalid="ignore"):
            kinv_hi = np.where(high > 0, np.minimum(up(up(smin_hi + eps) / high), 1.0), 1.0)
        det = col1[0] * (cols[1][1] * cols[2][2] - cols[1][2] * cols[2][1]) \
            - col1[1] * (cols[1][0] * cols[2][2] - cols[1][2] * cols[2][0])
        det_sign = np.where(det.lo > 0, 1, np.where(det.hi < 0, -1, 0))
        return Enclosures(rho, z, nonsingular, kinv_lo, kinv_hi, det_sign, fk_share3, eps_share3)
