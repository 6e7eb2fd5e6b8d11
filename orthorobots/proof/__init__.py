"""Proofs by outward-rounded interval arithmetic that a square is regular or lies in the RDW, and the certificates of an
analysis built from them.

``interval`` (the arithmetic) -> ``enclosures`` (FK and Jacobian bounds on a joint box) -> ``covering`` (the quadtree of
boxes, their adjacency and coverage) -> ``singularity`` and ``conditioning`` (the two arguments) -> ``prove``
(``prove_regular``, ``prove_rdw``) -> ``certificate`` (``certify``, the sampled ``quick_check``).
"""
