"""``det J`` as a trigonometric polynomial, and a test that it does not vanish on a box of the joint domain.

With ``J = [e_z x p, dp/dt2, dp/dt3]`` and every coordinate of p a bilinear form ``f(t2)^T C g(t3)``
(:attr:`orthorobots.robot.chain_geometry.ChainGeometry.coefficients`),

    det J = p2_z (p_x p3_x + p_y p3_y) - p3_z (p_x p2_x + p_y p2_y)

is a sum of products of three such forms: a trigonometric polynomial of degree 3 in each angle,
``det J(t2, t3) = T(t2)^T D T(t3)`` on the basis ``T = (1, cos t, sin t, cos 2t, sin 2t, cos 3t, sin 3t)``. The 7x7
coefficients D are computed once per geometry with an a priori bound of their rounding errors (:func:`coefficients`).

Over a box ``[c - r, c + r]`` the mean-value form ``det(c) + [d det/dt2] [-r2, r2] + [d det/dt3] [-r3, r3]`` is
evaluated in the nested order ``sum_a T_a(t2) (sum_b D_ab T_b(t3))``: the inner sums are small wherever det J vanishes
for every t2 (a line ``t3 = const`` that FK maps to one point, as ``cos t3 = 0`` for a type E design), so the
enclosure of ``d det/dt2`` is small there too and a box long along such a line is still proven nonsingular. The
Weyl bound on the singular values (:mod:`orthorobots.proof.enclosures`) needs boxes as short as their distance to the
line in both directions. :func:`nonsingular` is run on the boxes that bound leaves undecided.

Each enclosure is a midpoint and a radius: float sums of at most 7 products, in any order (numpy's matrix
products), padded by Higham's a priori bound of their rounding errors (``gamma_7 <= 8 u`` times the sum of the
magnitudes, ``u = 2^-53``; :data:`PAD` is ``16 u``) and by the radii of their factors; a radius, a sum of non-negative
terms computed with a relative error below ``64 u``, is then scaled by ``1 + 2^-45``. Both engines run this numpy
code (on the few boxes the Weyl bound leaves undecided).
"""

from __future__ import annotations

import functools
from fractions import Fraction

import numpy as np

from orthorobots.proof import interval as iv
from orthorobots.robot.chain_geometry import TRIG_DERIVATIVE, ChainGeometry

__all__ = ["BASIS", "PAD", "basis", "coefficients", "nonsingular"]

#: The number of basis functions ``1, cos kt, sin kt`` (k = 1, 2, 3).
BASIS = 7
#: Relative pad of a float sum of at most 7 products of floats (each within 2u): 16 u, rounded up.
PAD = 2.0**-49
_U = 2.0**-53
_TINY = 5e-324


def _fourier(index: int) -> dict[int, complex]:
    """The basis function ``index`` of ``(1, cos t, sin t)`` as exponentials ``{k: coefficient of e^{ikt}}``."""
    return {0: {0: Fraction(1)}, 1: {1: Fraction(1, 2), -1: Fraction(1, 2)},
            2: {1: -1j * Fraction(1, 2), -1: 1j * Fraction(1, 2)}}[index]


@functools.cache
def _triple_products() -> np.ndarray:
    """``P[i, j, k, a]``: the coefficient of basis function a in ``f_i f_j f_k`` (exact dyadic rationals)."""
    out = np.zeros((3, 3, 3, BASIS))
    for i in range(3):
        for j in range(3):
            for k in range(3):
                prod: dict[int, complex] = {0: 1}
                for factor in (i, j, k):
                    new: dict[int, complex] = {}
                    for m, a in prod.items():
                        for n, b in _fourier(factor).items():
                            new[m + n] = new.get(m + n, 0) + a * b
                    prod = new
                for freq in range(4):  # c_k e^{ikt} + c_-k e^{-ikt} = Re part cos kt, Im part sin kt
                    plus, minus = complex(prod.get(freq, 0)), complex(prod.get(-freq, 0))
                    if freq == 0:
                        out[i, j, k, 0] = plus.real
                    else:
                        out[i, j, k, 2 * freq - 1] = (plus + minus).real
                        out[i, j, k, 2 * freq] = (1j * (plus - minus)).real
    return out


def coefficients(geometry: ChainGeometry) -> tuple[np.ndarray, np.ndarray]:
    """``(D, E)``: ``det J(t2, t3) = T(t2)^T D' T(t3)`` with ``|D' - D| <= E`` entrywise.

    Parameters
    ----------
    geometry : ChainGeometry

    Returns
    -------
    D, E : ndarray, shape (7, 7)
    """
    c = geometry.coefficients
    d = TRIG_DERIVATIVE
    x, y, _ = c
    x2, y2, z2 = (d.T @ m for m in c)  # f'(t2) = d f(t2): the rows of dp/dt2
    x3, y3, z3 = (m @ d for m in c)
    triple = _triple_products()
    terms = ((1.0, z2, x, x3), (1.0, z2, y, y3), (-1.0, z3, x, x2), (-1.0, z3, y, y2))
    path = ["einsum_path", (0, 1), (0, 1), (0, 2), (0, 1)]
    total = sum(sign * np.einsum("ij,kl,mn,ikma,jlnb->ab", a, b, e, triple, triple, optimize=path)
                for sign, a, b, e in terms)
    size = sum(np.einsum("ij,kl,mn,ikma,jlnb->ab", abs(a), abs(b), abs(e), abs(triple), abs(triple), optimize=path)
               for _, a, b, e in terms)
    # 4 x 3^6 terms per entry, each a product of five factors (two of them exact), summed in any order: Higham's
    # gamma_n with n < 3000 (the contraction order changes which partial sums are rounded, not this bound).
    error = iv.round_up(2.0**-40 * size + 3000 * _TINY)
    return total, error


def basis(center: np.ndarray, radius: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Enclosures of the basis functions and of their derivatives over ``[c - r, c + r]``, as midpoint and radius.

    Returns
    -------
    mid, rad, dmid, drad : ndarray, shape (7, N)
        ``T_a(t)`` in ``mid[a] +- rad[a]`` and ``T_a'(t)`` in ``dmid[a] +- drad[a]`` for every t of the interval.
    """
    n = len(center)
    ck = np.concatenate([center, 2 * center, 3 * center])  # exact for 1 and 2; for 3 the radius covers the rounding
    rk = np.concatenate([radius, 2 * radius,
                         iv.round_up(iv.round_up(3.0 * radius) + np.abs(ck[2 * n:]) * 2.0**-52 + _TINY)])
    cos, sin = iv.cos_sin(ck, rk)
    lo, hi = np.empty((BASIS, n)), np.empty((BASIS, n))
    lo[0], hi[0] = 1.0, 1.0
    lo[1::2], hi[1::2] = cos.lo.reshape(3, n), cos.hi.reshape(3, n)
    lo[2::2], hi[2::2] = sin.lo.reshape(3, n), sin.hi.reshape(3, n)
    mid = 0.5 * lo + 0.5 * hi
    rad = iv.round_up(np.maximum(hi - mid, mid - lo))
    # d/dt cos kt = -k sin kt, d/dt sin kt = k cos kt (times 3: one rounding, covered by the radius).
    k = np.array([1.0, 2.0, 3.0])[:, None]
    three = np.array([0.0, 0.0, 2.0**-52])[:, None]
    dmid, drad = np.zeros_like(mid), np.zeros_like(rad)
    dmid[1::2], dmid[2::2] = -k * mid[2::2], k * mid[1::2]
    drad[1::2] = iv.round_up(k * rad[2::2] + three * np.abs(dmid[1::2]))
    drad[2::2] = iv.round_up(k * rad[1::2] + three * np.abs(dmid[2::2]))
    return mid, rad, dmid, drad


#: Relative factor covering the rounding of a radius (a float sum of non-negative products, relative error < 64 u).
_GROW = 1.0 + 2.0**-45


def _combine(dmat: np.ndarray, emat: np.ndarray, mid: np.ndarray, rad: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``D' @ v`` for every ``v`` in ``mid +- rad`` (shape (7, N)) and ``|D' - D| <= E``: midpoint and radius."""
    size = np.abs(dmat) @ np.abs(mid)
    spread = (np.abs(dmat) + emat) @ rad + emat @ np.abs(mid)
    return dmat @ mid, (spread + PAD * size) * _GROW + _TINY


def _pair(amid, arad, bmid, brad) -> tuple[np.ndarray, np.ndarray]:
    """``sum_a x_a y_a`` for every ``x`` in ``amid +- arad`` and ``y`` in ``bmid +- brad``: midpoint and radius."""
    size = np.sum(np.abs(amid) * np.abs(bmid), axis=0)
    spread = np.sum(np.abs(amid) * brad + arad * (np.abs(bmid) + brad), axis=0)
    return np.sum(amid * bmid, axis=0), (spread + PAD * size) * _GROW + _TINY


def nonsingular(dmat: np.ndarray, emat: np.ndarray, c2: np.ndarray, r2: np.ndarray, c3: np.ndarray,
                r3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Whether ``det J`` is proven nonzero on each box ``[c - r, c + r]``, and the share of theta3 in the widths of
    the test (``w3 / (w2 + w3)`` of the terms ``|d det/dt| r``; a heuristic for the split direction).

    Parameters
    ----------
    dmat, emat : ndarray, shape (7, 7)
        :func:`coefficients`.
    c2, r2, c3, r3 : ndarray, shape (N,)

    Returns
    -------
    proven : ndarray of bool
    share3 : ndarray
    """
    zero = np.zeros_like(c2)
    mid, rad, dmid, drad = basis(np.concatenate([c2, c3, c2, c3]), np.concatenate([zero, zero, r2, r3]))
    (p2, p3, b2, b3), (q2, q3, s2, s3) = np.split(mid, 4, axis=1), np.split(rad, 4, axis=1)
    (_, _, db2, db3), (_, _, ds2, ds3) = np.split(dmid, 4, axis=1), np.split(drad, 4, axis=1)
    h_mid, h_rad = _combine(dmat, emat, p3, q3)  # h_a(c3) = sum_b D_ab T_b(c3)
    det_mid, det_rad = _pair(p2, q2, h_mid, h_rad)  # det J(c)
    hb_mid, hb_rad = _combine(dmat, emat, b3, s3)  # h_a over the t3 range
    hd_mid, hd_rad = _combine(dmat, emat, db3, ds3)  # h_a' over the t3 range
    g2_mid, g2_rad = _pair(db2, ds2, hb_mid, hb_rad)  # d det/dt2 over the box
    g3_mid, g3_rad = _pair(b2, s2, hd_mid, hd_rad)  # d det/dt3 over the box
    w2 = (np.abs(g2_mid) + g2_rad) * r2 * _GROW
    w3 = (np.abs(g3_mid) + g3_rad) * r3 * _GROW
    proven = np.abs(det_mid) * (1.0 - 2.0**-45) > (det_rad + w2 + w3) * _GROW
    total = w2 + w3
    with np.errstate(divide="ignore", invalid="ignore"):
        share3 = np.where(total > 0, w3 / total, 0.5)
    return proven, share3
