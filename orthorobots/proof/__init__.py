"""Proofs by outward-rounded interval arithmetic that a square is regular or lies in the RDW, and the certificates of an
analysis built from them.

``interval`` (the arithmetic) -> ``singular_values`` (verified bounds of a float 3x3 matrix) and ``determinant``
(det J as a trigonometric polynomial) -> ``enclosures`` (FK and Jacobian bounds on a joint box) -> ``covering`` (the
tree of boxes and their adjacency) and ``coverage`` (how their enclosures cover a square's grid) -> ``singularity``
and ``conditioning`` (the two arguments) -> ``prove`` (``prove_regular``, ``prove_rdw``) -> ``certificate``
(``certify``, the sampled ``quick_check``). The ``_*_kernels`` modules are the compiled (numba)
forms of the hot loops, beside their numpy references.
"""
