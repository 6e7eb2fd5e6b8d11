"""Numeric guards shared by several layers of the package (robot, analysis, proof), defined once.

The tolerances that belong to one algorithm live in the module of that algorithm (e.g.
:data:`orthorobots.robot.trigpoly.CHECK_TOL`, :data:`orthorobots.robot.ik.FK_TOL`); only the guards that several
layers use with the same meaning are here.
"""

from __future__ import annotations

__all__ = ["TINY"]

#: The floor of a divisor or a norm that may vanish: ``x / max(y, TINY)`` is finite for every ``y >= 0``.  Far below
#: any length, determinant or ``k^-1`` the package computes, far above the smallest normal double (2.2e-308), so the
#: quotient of a value of order one does not overflow.
TINY = 1e-300
