"""Inverse kinematics of a robot chain (:class:`~orthorobots.analysis.chain.Chain`): no closed form applies, so each
``(rho, z)`` is solved by damped Newton steps on the smooth residual ``(x^2 + y^2 - rho^2, z_tip - z)`` over
``(theta2, theta3)`` from an ``m x m`` grid of seeds, all points and seeds at once; converged solutions inside the joint
limits are deduplicated on the joint torus.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from orthorobots.analysis.chain import Chain

__all__ = ["DEFAULT_SEEDS", "chain_section_ik"]

#: Newton seeds per joint (``seeds**2`` starts per point).
DEFAULT_SEEDS = 6


def chain_section_ik(chain: Chain, rho, z, seeds: int = DEFAULT_SEEDS, iterations: int = 40, max_solutions: int = 4):
    """All ``(theta2, theta3)`` inside the joint box that put the tip at ``(rho, z)``, by Newton from seeds.

    Parameters
    ----------
    chain : Chain
    rho, z : array_like, shape (n,)
    seeds : int
        Seeds per joint (``seeds**2`` starts per point on a regular grid of the box).
    iterations : int
        Newton steps.
    max_solutions : int
        Columns of the result (a 3R positioning chain has at most 4 solutions of a section point).

    Returns
    -------
    theta2, theta3 : numpy.ndarray, shape (n, max_solutions)
        NaN-padded, valid first.
    count : numpy.ndarray of int, shape (n,)
    """
    rho = np.ravel(np.asarray(rho, dtype=float))
    z = np.ravel(np.asarray(z, dtype=float))
    n = len(rho)
    scale = max(chain.length_scale, 1e-9)
    (lo2, hi2), (lo3, hi3) = chain.box
    g2 = lo2 + (np.arange(seeds) + 0.5) * (hi2 - lo2) / seeds
    g3 = lo3 + (np.arange(seeds) + 0.5) * (hi3 - lo3) / seeds
    s2, s3 = (a.ravel() for a in np.meshgrid(g2, g3))
    m = len(s2)
    t2 = np.tile(s2, n)
    t3 = np.tile(s3, n)
    tr = np.repeat(rho, m)
    tz = np.repeat(z, m)
    active = np.arange(n * m)
    tol = 1e-12 * scale
    converged = np.zeros(n * m, dtype=bool)
    for _ in range(iterations):
        a2, a3 = t2[active], t3[active]
        p, c2, c3 = chain.geometry.derivatives(a2, a3)
        f1 = (p[:, 0] ** 2 + p[:, 1] ** 2 - tr[active] ** 2) / (2 * scale)
        f2 = p[:, 2] - tz[active]
        j11 = (p[:, 0] * c2[:, 0] + p[:, 1] * c2[:, 1]) / scale
        j12 = (p[:, 0] * c3[:, 0] + p[:, 1] * c3[:, 1]) / scale
        j21, j22 = c2[:, 2], c3[:, 2]
        done = np.hypot(f1, f2) < tol
        converged[active[done]] = True
        keep = ~done
        if not keep.any():
            active = active[keep]
            break
        # Levenberg-Marquardt step with a small damping, clipped to 0.5 rad.
        lam = 1e-10 + 1e-3 * (f1 * f1 + f2 * f2)
        a11, a12, a22 = j11 * j11 + j21 * j21 + lam, j11 * j12 + j21 * j22, j12 * j12 + j22 * j22 + lam
        b1, b2 = j11 * f1 + j21 * f2, j12 * f1 + j22 * f2
        det = a11 * a22 - a12 * a12
        d2 = -(a22 * b1 - a12 * b2) / det
        d3 = -(a11 * b2 - a12 * b1) / det
        size = np.maximum(np.hypot(d2, d3) / 0.5, 1.0)
        t2[active[keep]] = a2[keep] + d2[keep] / size[keep]
        t3[active[keep]] = a3[keep] + d3[keep] / size[keep]
        active = active[keep]
    w2_, w3_ = chain.wrap(t2, t3)
    ok = converged & chain.allowed(w2_, w3_)
    w2_ = np.where(ok, w2_, np.nan).reshape(n, m)
    w3_ = np.where(ok, w3_, np.nan).reshape(n, m)
    return _dedupe_solutions(chain, w2_, w3_, max_solutions)


def _dedupe_solutions(chain: Chain, t2: np.ndarray, t3: np.ndarray, columns: int, tol: float = 1e-6):
    """Keep one of every group of solutions within ``tol`` (radians, on the torus) in each row."""
    m = t2.shape[1]
    order = np.argsort(np.isnan(t2), axis=1, kind="stable")
    t2 = np.take_along_axis(t2, order, axis=1)
    t3 = np.take_along_axis(t3, order, axis=1)
    valid = np.isfinite(t2)
    d2 = np.abs(np.angle(np.exp(1j * (t2[:, :, None] - t2[:, None, :]))))
    d3 = np.abs(np.angle(np.exp(1j * (t3[:, :, None] - t3[:, None, :]))))
    same = (np.maximum(d2, d3) < tol) & valid[:, :, None] & valid[:, None, :]
    earlier = np.tril(same, k=-1).any(axis=2)  # a copy of an earlier solution
    unique = valid & ~earlier
    order = np.argsort(~unique, axis=1, kind="stable")
    t2 = np.take_along_axis(np.where(unique, t2, np.nan), order, axis=1)
    t3 = np.take_along_axis(np.where(unique, t3, np.nan), order, axis=1)
    count = unique.sum(axis=1)
    pad = max(columns - m, 0)
    if pad:
        t2 = np.pad(t2, ((0, 0), (0, pad)), constant_values=np.nan)
        t3 = np.pad(t3, ((0, 0), (0, pad)), constant_values=np.nan)
    return t2[:, :columns], t3[:, :columns], count
