"""The singularity-free argument: no singular configuration (and no configuration on a joint-limit face) maps into a
square, and the square lies in the workspace.

Proved when every box not proven nonsingular (or touching a joint-limit face) has an FK enclosure disjoint from the
square, and some box's FK enclosure lies inside it: FK of the singular set (and of the limit faces), which contains the
workspace's boundary, then misses the connected square, one point of which is reachable.

Refuted by a proven sign change of ``det J`` on a box (or between two touching boxes) whose FK enclosure lies inside
the square, or by a point of the square that no box's FK enclosure contains (no configuration reaches it).

The functions here work on a :class:`~orthorobots.proof.covering.Covering` of a *normalized* geometry (lengths of
order 1) and squares in its units; witnesses are returned in model lengths.
"""

from __future__ import annotations

import math

import numpy as np

from orthorobots.proof.coverage import GridCoverage
from orthorobots.proof.covering import BOTH, Covering
from orthorobots.robot.chain_geometry import ChainGeometry

__all__ = ["Square", "singularity_claim", "singularity_free"]

Square = tuple[float, float, float, float]  # (rho0, rho1, z0, z1)


def _point(geometry: ChainGeometry, t2: float, t3: float) -> tuple[float, float]:
    """The section point of ``(t2, t3)`` in model lengths."""
    p = geometry.position(float(t2), float(t3))
    return float(math.hypot(p[0], p[1]) * geometry.unit), float(p[2] * geometry.unit)


def _singular_image(geometry: ChainGeometry, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """Image (rho, z) of a zero of det J found by floating-point bisection on the segment from a to b (where det J
    has opposite signs): an illustration of the witness; the proof of the refutation is the sign change itself."""
    a_, b_ = np.array(a, dtype=float), np.array(b, dtype=float)

    def det(t: np.ndarray) -> float:
        return float(geometry.det(t[0], t[1]))

    da = det(a_)
    for _ in range(60):
        mid = 0.5 * (a_ + b_)
        dm = det(mid)
        if (dm > 0) == (da > 0):
            a_, da = mid, dm
        else:
            b_ = mid
    return _point(geometry, *(0.5 * (a_ + b_)))


def _refute(cov: Covering, geometry: ChainGeometry, s_in: Square, reach: GridCoverage) -> tuple[tuple[float, float],
                                                                                               str] | None:
    """A witness against the claim, with what it shows, or None (``reach``: the coverage of s_in by all boxes)."""
    e = cov.enc
    idx = np.flatnonzero(~e["nonsingular"] & cov.inside(s_in))
    if len(idx):
        t2 = np.concatenate([e["a2"][idx], e["a2"][idx], e["b2"][idx], e["b2"][idx], e["c2"][idx]])
        t3 = np.concatenate([e["a3"][idx], e["b3"][idx], e["a3"][idx], e["b3"][idx], e["c3"][idx]])
        zero = np.zeros_like(t2)
        sign = cov.evaluate(t2, zero, t3, zero).det_sign.reshape(5, len(idx))
        change = np.flatnonzero((sign == 1).any(axis=0) & (sign == -1).any(axis=0))
        if len(change):
            c = change[0]
            k = idx[c]
            ends = [(t2[q * len(idx) + c], t3[q * len(idx) + c]) for q in range(5)]
            pos = next(x for q, x in enumerate(ends) if sign[q, c] == 1)
            neg = next(x for q, x in enumerate(ends) if sign[q, c] == -1)
            box = f"[{e['a2'][k]:.6g}, {e['b2'][k]:.6g}] x [{e['a3'][k]:.6g}, {e['b3'][k]:.6g}]"
            return (_singular_image(geometry, pos, neg),
                    f"det J takes both signs (proven) on the joint box {box}, whose whole FK enclosure lies in the "
                    f"square: a singular configuration maps into the square")
    # Two touching boxes with images inside the square and proven opposite signs of det J at their centres: det J
    # vanishes on their (path-connected) union, which maps into the square. Catches zeros on box edges.
    inside = cov.inside(s_in)
    u, v = cov.edges(inside)
    change = np.flatnonzero(e["det_sign"][u] * e["det_sign"][v] == -1)
    if len(change):
        c = change[np.lexsort((v[change], u[change]))[0]]  # the first pair (u, v) in index order
        k, m = u[c], v[c]
        return (_singular_image(geometry, (e["c2"][k], e["c3"][k]), (e["c2"][m], e["c3"][m])),
                f"det J has proven opposite signs at ({e['c2'][k]:.6g}, {e['c3'][k]:.6g}) and "
                f"({e['c2'][m]:.6g}, {e['c3'][m]:.6g}), centres of two touching joint boxes whose FK enclosures lie in "
                f"the square: a singular configuration maps into the square")
    counts, rg, zg = reach.counts("reach"), reach.rg, reach.zg
    if counts.min() == 0:
        a, b = np.argwhere(counts == 0)[0]
        return ((float(rg[a] * geometry.unit), float(zg[b] * geometry.unit)),
                "no box's FK enclosure contains this point: no configuration reaches it")
    return None


def singularity_claim(geometry: ChainGeometry) -> str:
    """What "proved" means for the singularity-free argument, in words."""
    limited = geometry.limits[1] is not None or geometry.limits[2] is not None
    limits = " and no configuration on a joint-limit face maps into it" if limited else ""
    return f"the square lies in the workspace and no singular configuration (det J = 0) maps into it{limits}"


def singularity_free(cov: Covering, geometry: ChainGeometry, s_out: Square, s_in: Square, start: int,
                     budget: int) -> tuple[str, tuple[float, float] | None, str]:
    """Refine ``cov`` until the claim of :func:`singularity_claim` is proved or refuted on the square.

    Parameters
    ----------
    cov : Covering
        Of ``geometry`` (normalized); refined in place.
    geometry : ChainGeometry
    s_out, s_in : Square
        The square in the units of ``geometry``, rounded outward (for the proof) and inward (for witnesses).
    start, budget : int
        Stop ("undecided") before ``cov.evaluated - start`` would exceed ``budget``.

    Returns
    -------
    status, witness, explanation
        ``"proved"``, ``"refuted"`` (with a witness point in model lengths) or ``"undecided"``.
    """
    determinant, cov.determinant = cov.determinant, tuple(s_out)  # only boxes meeting the square matter
    try:
        return _rounds(cov, geometry, s_out, s_in, start, budget)
    finally:
        cov.determinant = determinant


def _rounds(cov: Covering, geometry: ChainGeometry, s_out: Square, s_in: Square, start: int,
            budget: int) -> tuple[str, tuple[float, float] | None, str]:
    """The rounds of :func:`singularity_free`."""
    limited = geometry.limits[1] is not None or geometry.limits[2] is not None
    proved = "every box whose FK enclosure meets the square is proven nonsingular" + \
        (" and off the joint-limit faces" if limited else "")
    with GridCoverage(cov, s_in, {"reach": lambda e: np.ones(len(e["rho_lo"]), dtype=bool)}) as reach:
        while True:
            e = cov.enc
            meets = cov.meets(s_out)
            problem = meets & (~e["nonsingular"] | cov.on_face())
            witness = bool(cov.inside(s_out).any())
            if witness and not problem.any():
                return "proved", None, proved
            refuted = _refute(cov, geometry, s_in, reach)
            if refuted is not None:
                return ("refuted", *refuted)
            refine = problem.copy()
            if not witness and meets.any():
                refine |= meets & (cov.level == cov.level[meets].min())
            refine = cov.can_split(refine)
            axes = cov.axes(refine, "singularity")
            if not refine.any() or cov.evaluated - start + int(np.where(axes == BOTH, 4, 2).sum()) > budget:
                return ("undecided", None, f"box budget used up ({cov.evaluated - start} of {budget} boxes) with "
                        f"{int(problem.sum())} boxes not proven nonsingular whose enclosures meet the square")
            cov.split(refine, axes)
