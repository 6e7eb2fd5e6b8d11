"""Proved sweeps: the interval-arithmetic proof of each point's two squares, and what the store keeps of it.

With ``SweepOptions(prove=True)`` every design of a sweep is analysed and its regular square and RDW square are proved
by :func:`orthorobots.proof.certificate.certify` (the RDW both ways: singularity-free, and ``k^-1 > kmin``), within
``max_boxes`` boxes per square.  The store keeps, per design and square, the outcome (:data:`PROOF_STATUSES`:
proved, refuted, undecided, or empty when there is no square and nothing is claimed) and, for a refuted square, its
witness point ``(rho, z)`` in model lengths.

What "proved" means for a map: the square the analysis found is, exactly as stored, free of singular configurations
(and, for the RDW, inside the RDW); so the stored eta is a proved *lower bound* of the design's eta.  No proof says
that a larger square does not exist, and eta = 0 (no RDW found) claims nothing.

A point is proved when every non-empty square of it is (:func:`point_status`, the rule of
:class:`~orthorobots.proof.certificate.Certificate`).  The proof repeats the point's analysis and refuses (the point
fails) if it does not give the values the store holds, so what is proved is what is stored.
"""

from __future__ import annotations

import numpy as np

from orthorobots.analysis.pipeline import analyze
from orthorobots.exceptions import OrthorobotsError
from orthorobots.robot.design import Design
from orthorobots.sweep.options import SweepOptions
from orthorobots.sweep.store import DONE, PROOF_STATUSES

__all__ = ["EMPTY", "PROOF_PENDING", "PROOF_STATUSES", "PROVED", "REFUTED", "SQUARES", "UNDECIDED", "needs_proof",
           "point_status", "proof_counts", "proof_record", "prove_point"]

PROOF_PENDING, PROVED, REFUTED, UNDECIDED, EMPTY = range(len(PROOF_STATUSES))
#: The squares of a point, in the order of the store's ``proof_status`` columns.
SQUARES = ("regular", "rdw")
_METHOD = "interval arithmetic (orthorobots.proof.certificate.certify)"


def proof_record(options: SweepOptions) -> dict:
    """The store's ``proof`` attribute for proofs made with ``options``."""
    return {"method": _METHOD, "max_boxes": options.max_boxes}


def prove_point(design: Design, options: SweepOptions, values) -> tuple[np.ndarray, np.ndarray]:
    """Prove the two squares of one sweep point whose stored values are ``values``.

    Parameters
    ----------
    design : Design
    options : SweepOptions
        The analysis options and ``max_boxes`` (per square).
    values : (eta, regular_ratio, rdw_center)
        The point's values in the store.

    Returns
    -------
    status : numpy.ndarray
        Shape (2,), int8: the codes of the regular and the RDW square.
    witness : numpy.ndarray
        Shape (2, 2): the witness ``(rho, z)`` of each refuted square, NaN otherwise.

    Raises
    ------
    OrthorobotsError
        When the analysis repeated here does not give ``values`` (the squares proved would not be those stored).
    """
    from orthorobots.proof.certificate import certify

    analysis = analyze(design, options=options.analysis)
    eta, ratio, center = values
    again = (analysis.eta, analysis.regular_ratio, *analysis.rdw.center)
    if not np.array_equal(np.array(again, dtype=float), np.array([eta, ratio, *center], dtype=float), equal_nan=True):
        raise OrthorobotsError(f"the analysis repeated for the proof gives (eta, regular_ratio, rdw_center) = "
                               f"{again}, the store holds {(eta, ratio, *center)}: nothing proved")
    certificate = certify(analysis, max_boxes=options.max_boxes, posture=options.posture)
    status = np.zeros(len(SQUARES), np.int8)
    witness = np.full((len(SQUARES), 2), np.nan)
    for i, name in enumerate(SQUARES):
        square = certificate.squares[name]
        status[i] = PROOF_STATUSES.index(square["status"])
        if square["status"] == "refuted":
            witness[i] = square["witness"]
    return status, witness


def needs_proof(status: np.ndarray, proof_status: np.ndarray, options: SweepOptions, stored_budget: int) -> np.ndarray:
    """Which designs a sweep with ``options`` proves: the computed ones (``status`` DONE) with a square not proved yet,
    and, when ``options.max_boxes`` is above ``stored_budget`` (the store's), those with an undecided square."""
    pending = np.any(proof_status == PROOF_PENDING, axis=1)
    if options.max_boxes > stored_budget:
        pending |= np.any(proof_status == UNDECIDED, axis=1)
    return (status == DONE) & pending


def point_status(proof_status: np.ndarray) -> np.ndarray:
    """The code of each point from those of its two squares (shape ``(n, 2)``): pending if a square is, else
    refuted if one is, else undecided if one is, else proved if one is, else empty (nothing claimed)."""
    proof_status = np.asarray(proof_status)
    out = np.full(len(proof_status), EMPTY, np.int8)
    for code in (PROVED, UNDECIDED, REFUTED, PROOF_PENDING):  # later codes win
        out[np.any(proof_status == code, axis=1)] = code
    return out


def proof_counts(status: np.ndarray, proof_status: np.ndarray | None) -> dict[str, int]:
    """How many computed points (``status`` DONE) are proved, refuted, undecided, empty and pending.

    Examples
    --------
    >>> proof_counts(np.array([1, 1, 1, 2]), np.array([[1, 4], [1, 3], [2, 1], [0, 0]]))
    {'pending': 0, 'proved': 1, 'refuted': 1, 'undecided': 1, 'empty': 0}
    """
    done = np.asarray(status) == DONE
    if proof_status is None:
        return {"pending": int(done.sum()), **{name: 0 for name in PROOF_STATUSES[1:]}}
    codes = point_status(proof_status)[done]
    return {name: int(np.sum(codes == code)) for code, name in enumerate(PROOF_STATUSES)}
