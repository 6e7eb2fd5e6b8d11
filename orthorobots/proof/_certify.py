"""One entry point for the certificate of an analysis, used by the design searches (``optimize``, ``design``).

:func:`certify_analysis` proves the squares by interval arithmetic (:func:`orthorobots.proof.certificate.certify`) when
the prover :mod:`orthorobots.proof.prove` is importable, and falls back to the sampled check
(:func:`orthorobots.proof.certificate.quick_check`, not a proof) otherwise; the result records which one ran.
"""

from __future__ import annotations

import importlib.util

__all__ = ["certify_analysis", "proof_available"]


def proof_available() -> bool:
    """True when :mod:`orthorobots.proof.prove` (the interval-arithmetic prover) can be imported."""
    try:
        return importlib.util.find_spec("orthorobots.proof.prove") is not None
    except (ImportError, ValueError):
        return False


def certify_analysis(result, max_boxes: int | None = None) -> dict:
    """Certificate of both squares of ``result`` (an :class:`~orthorobots.analysis.pipeline.Analysis`).

    Parameters
    ----------
    result : Analysis
    max_boxes : int, optional
        Box budget per square of the proof (default: the prover's).

    Returns
    -------
    dict
        ``{"method": "proof" | "sampled", "status": ..., "passed": bool, "detail": {...}}``; ``status`` is the
        proof's ``"proved"``, ``"refuted"``, ``"undecided"`` or ``"empty"``, or ``"passed"``/``"failed"`` for the
        sampled check.
    """
    from orthorobots.proof.certificate import certify, quick_check

    if proof_available():
        kwargs = {} if max_boxes is None else {"max_boxes": int(max_boxes)}
        cert = certify(result, **kwargs)
        return {"method": "proof", "status": cert.status, "passed": cert.status in ("proved", "empty"),
                "detail": cert.to_dict()}
    check = quick_check(result)
    return {"method": "sampled", "status": "passed" if check.passed else "failed", "passed": bool(check.passed),
            "detail": check.to_dict()}
