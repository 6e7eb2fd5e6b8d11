"""Proofs by interval arithmetic that a square of the half-section is regular, or lies in the RDW.

The proofs take the chain's geometry (:class:`~orthorobots.robot.chain_geometry.ChainGeometry`, read from the Pinocchio
model and held to Pinocchio's FK and Jacobians by the tests); their independence from the analysis lies in their
arithmetic. They cover the (theta2, theta3) joint domain with boxes (a quadtree, :mod:`orthorobots.proof.covering`,
refined only where the decision is made) and enclose on each box the tip's (rho, z) and the 3x3 positional Jacobian
with outward rounding (:mod:`orthorobots.proof.enclosures`, :mod:`orthorobots.proof.interval`).

- :func:`prove_regular`: the square lies in the workspace and no singular configuration (nor, with joint limits, any
  configuration on a limit face) maps into it (:mod:`orthorobots.proof.singularity`).
- :func:`prove_rdw`: the whole definition of the RDW: the same singularity-free claim, *and* every point has an IK
  solution with ``k^-1 > kmin`` (posture ``any``) or one IK branch covers the square with ``k^-1 > kmin`` (posture
  ``fixed``) (:mod:`orthorobots.proof.conditioning`). Both parts run on one covering within one box budget; the
  result reports each part and is "proved" only when both are.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import partial

import numpy as np

from orthorobots.analysis.posture import POSTURES
from orthorobots.exceptions import InvalidParameter
from orthorobots.proof.conditioning import conditioning, conditioning_claim
from orthorobots.proof.covering import Covering
from orthorobots.proof.singularity import Square, singularity_claim, singularity_free
from orthorobots.robot.chain_geometry import ChainGeometry

__all__ = ["DEFAULT_MAX_BOXES", "STATUSES", "SquareProof", "prove_rdw", "prove_regular"]

#: Default budget of evaluated boxes per square.
DEFAULT_MAX_BOXES = 400_000
#: The outcomes of a proof attempt.
STATUSES = ("proved", "refuted", "undecided")


@dataclass(frozen=True)
class SquareProof:
    """The outcome of a proof attempt on one square.

    Attributes
    ----------
    status : {"proved", "refuted", "undecided"}
    claim : str
        What "proved" means for this square, in words.
    square : tuple of tuple of float
        ``((rho0, rho1), (z0, z1))`` in model lengths.
    witness : tuple of float or None
        For "refuted": a point ``(rho, z)`` of the square (model lengths) that contradicts the claim.
    explanation : str
        What the witness shows, or why the proof is undecided, or how it was proved.
    boxes : int
        Joint-space boxes evaluated.
    smallest_box : float
        Width in radians of the smallest box (the largest of its two sides).
    seconds : float
    components : tuple of dict
        For the conditioning argument, per proved sub-square: ``subsquare`` (model lengths), ``det_sign`` (the sign of
        det J on the connected set of good boxes that covers it) and ``configuration`` ``(theta2, theta3)`` inside it.
    parts : dict of str to SquareProof
        For :func:`prove_rdw`: ``"singularity_free"`` and ``"conditioning"``, the two parts of the claim; the status
        is "proved" when both are, "refuted" when one is, "undecided" otherwise.
    """

    status: str
    claim: str
    square: tuple[tuple[float, float], tuple[float, float]]
    witness: tuple[float, float] | None
    explanation: str
    boxes: int
    smallest_box: float
    seconds: float
    components: tuple[dict, ...] = ()
    parts: dict = field(default_factory=dict)

    @property
    def proved(self) -> bool:
        return self.status == "proved"

    def to_dict(self) -> dict:
        """JSON-ready fields; each part of :attr:`parts` under its own key."""
        out = {"status": self.status, "claim": self.claim,
               "witness": None if self.witness is None else [float(v) for v in self.witness],
               "explanation": self.explanation, "boxes": int(self.boxes), "smallest_box": float(self.smallest_box),
               "seconds": float(self.seconds), "components": [dict(c) for c in self.components]}
        for name, part in self.parts.items():
            out[name] = part.to_dict()
        return out


def _check_square(square) -> Square:
    if hasattr(square, "center") and hasattr(square, "edge"):
        try:
            (cr, cz), edge = (float(v) for v in square.center), float(square.edge)
        except (TypeError, ValueError):
            raise InvalidParameter("square", square, "an object with .center = (rho, z) and .edge") from None
        if not (math.isfinite(edge) and edge > 0):
            raise InvalidParameter("square", square, "a square with edge > 0")
        bounds = (cr - edge / 2, cr + edge / 2, cz - edge / 2, cz + edge / 2)
    else:
        try:
            (r0, r1), (z0, z1) = square
            bounds = tuple(float(v) for v in (r0, r1, z0, z1))
        except (TypeError, ValueError):
            raise InvalidParameter("square", square, "((rho0, rho1), (z0, z1)) or an object with .center and .edge") \
                from None
    r0, r1, z0, z1 = bounds
    if not all(math.isfinite(v) for v in bounds):
        raise InvalidParameter("square", square, "finite bounds")
    if not (r1 > r0 and z1 > z0):
        raise InvalidParameter("square", square, "a square with edge > 0 (rho0 < rho1 and z0 < z1)")
    if r0 < 0:
        raise InvalidParameter("square", square, "rho0 >= 0 (a square of the half-section)")
    return bounds


def _check_budget(max_boxes) -> int:
    if isinstance(max_boxes, bool) or not isinstance(max_boxes, (int, np.integer)) or max_boxes < 1:
        raise InvalidParameter("max_boxes", max_boxes, "an integer >= 1")
    return int(max_boxes)


def _check_kmin(kmin) -> float:
    try:
        ok = 0 < float(kmin) < 1
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise InvalidParameter("kmin", kmin, "a number with 0 < kmin < 1")
    return float(kmin)


def _scaled(bounds: Square, unit: float) -> tuple[Square, Square]:
    """The square in units of ``unit``, rounded outward (for proofs) and inward (for witnesses)."""
    s = np.array(bounds) / unit
    out = (np.nextafter(s[0], -np.inf), np.nextafter(s[1], np.inf), np.nextafter(s[2], -np.inf),
           np.nextafter(s[3], np.inf))
    inn = (np.nextafter(s[0], np.inf), np.nextafter(s[1], -np.inf), np.nextafter(s[2], np.inf),
           np.nextafter(s[3], -np.inf))
    return tuple(float(v) for v in out), tuple(float(v) for v in inn)


def _as_pair(bounds: Square) -> tuple[tuple[float, float], tuple[float, float]]:
    return (bounds[0], bounds[1]), (bounds[2], bounds[3])


def _combined(statuses: list[str]) -> str:
    if "refuted" in statuses:
        return "refuted"
    return "proved" if all(s == "proved" for s in statuses) else "undecided"


class _Attempt:
    """One covering of a normalized geometry and the bookkeeping of the parts proved on it."""

    def __init__(self, geometry: ChainGeometry, bounds: Square, max_boxes: int, progress: bool) -> None:
        self.geometry = geometry.normalized()
        self.bounds = bounds
        self.max_boxes = max_boxes
        self.s_out, self.s_in = _scaled(bounds, self.geometry.unit)
        self.started = time.perf_counter()
        self.cov = Covering(self.geometry, max_boxes, progress)
        self.used, self.mark = 0, self.started

    def part(self, claim: str, run) -> SquareProof:
        """Run one argument, ``run(cov, geometry, s_out, s_in, start, budget)``, within the budget left; its boxes are
        those evaluated since the previous part ended (the first part counts the covering's initial boxes)."""
        start, started = self.used, self.mark
        status, witness, explanation, *rest = run(self.cov, self.geometry, self.s_out, self.s_in, start,
                                                  self.max_boxes - start)
        self.used, self.mark = self.cov.evaluated, time.perf_counter()
        return SquareProof(status, claim, _as_pair(self.bounds), witness, explanation, self.cov.evaluated - start,
                           self.cov.smallest, self.mark - started, tuple(rest[0]) if rest else ())

    def close(self) -> None:
        self.cov.close()


def prove_regular(geometry: ChainGeometry, square, max_boxes: int = DEFAULT_MAX_BOXES,
                  progress: bool = False) -> SquareProof:
    """Prove that ``square`` is singularity-free and inside the workspace, or refute it with a witness.

    See :mod:`orthorobots.proof.singularity` for the argument.

    Parameters
    ----------
    geometry : ChainGeometry
        In any length unit (the proof works on :meth:`~ChainGeometry.normalized`).
    square : ((rho0, rho1), (z0, z1)) or object with ``.center`` and ``.edge``
        In model lengths.
    max_boxes : int
        Budget of evaluated boxes; "undecided" when it is used up.
    progress : bool
        Show a tqdm bar of boxes evaluated.

    Returns
    -------
    SquareProof

    Examples
    --------
    >>> from orthorobots.robot.chain_geometry import geometry_from_design
    >>> from orthorobots.robot.design import preset
    >>> geometry = geometry_from_design(preset("fig12-C"))
    >>> prove_regular(geometry, ((3.0, 5.0), (-1.0, 1.0))).status
    'proved'
    >>> proof = prove_regular(geometry, ((7.0, 9.0), (-1.0, 1.0)))
    >>> proof.status, proof.explanation
    ('refuted', "no box's FK enclosure contains this point: no configuration reaches it")
    """
    bounds = _check_square(square)
    attempt = _Attempt(geometry, bounds, _check_budget(max_boxes), progress)
    try:
        result = attempt.part(singularity_claim(geometry), singularity_free)
    finally:
        attempt.close()
    return result


def prove_rdw(geometry: ChainGeometry, square, kmin: float, posture: str = "any",
              max_boxes: int = DEFAULT_MAX_BOXES, progress: bool = False) -> SquareProof:
    """Prove that ``square`` lies in the RDW, or refute it with a witness.

    The claim has two parts, proved on one covering within one budget: *singularity-free* (the square lies in the
    workspace and no singular configuration, nor one on a joint-limit face, maps into it: the claim of
    :func:`prove_regular`) and *conditioning* (every point has an IK solution with ``k^-1 > kmin``; with
    ``posture="fixed"``, one IK branch covers the square with ``k^-1 > kmin``). See
    :mod:`orthorobots.proof.singularity` and :mod:`orthorobots.proof.conditioning` for the arguments.

    Parameters
    ----------
    geometry : ChainGeometry
    square : ((rho0, rho1), (z0, z1)) or object with ``.center`` and ``.edge``
        In model lengths.
    kmin : float
        Bound on ``k^-1``, 0 < kmin < 1.
    posture : {"any", "fixed"}
    max_boxes : int
        Budget of evaluated boxes for both parts together.
    progress : bool

    Returns
    -------
    SquareProof
        "proved" only when both parts are (:attr:`SquareProof.parts`); "refuted" with the witness of a refuted part;
        :attr:`SquareProof.components` are those of the conditioning part.

    Examples
    --------
    >>> from orthorobots.robot.chain_geometry import geometry_from_design
    >>> from orthorobots.robot.design import preset
    >>> geometry = geometry_from_design(preset("fig12-C"))
    >>> proof = prove_rdw(geometry, ((3.0, 4.0), (-0.5, 0.5)), kmin=0.25)
    >>> proof.status, [part.status for part in proof.parts.values()]
    ('proved', ['proved', 'proved'])
    >>> proof.components[0]["det_sign"] in (-1, 1)
    True
    """
    bounds = _check_square(square)
    kmin = _check_kmin(kmin)
    if posture not in POSTURES:
        raise InvalidParameter("posture", posture, "'any' (the paper's rule) or 'fixed' (one IK branch)")
    attempt = _Attempt(geometry, bounds, _check_budget(max_boxes), progress)
    try:
        sf = attempt.part(singularity_claim(geometry), singularity_free)
        cond = attempt.part(conditioning_claim(kmin, posture), partial(conditioning, kmin=kmin, posture=posture))
    finally:
        attempt.close()
    parts = {"singularity_free": sf, "conditioning": cond}
    status = _combined([sf.status, cond.status])
    witness = next((p.witness for p in parts.values() if p.status == "refuted"), None)
    explanation = "; ".join(f"{name.replace('_', '-')} {p.status}: {p.explanation}" for name, p in parts.items())
    return SquareProof(status, f"{sf.claim}; and {cond.claim}", _as_pair(bounds), witness, explanation,
                       sf.boxes + cond.boxes, min(sf.smallest_box, cond.smallest_box),
                       time.perf_counter() - attempt.started, cond.components, parts)
