"""Parameter spaces of the paper's five types (its Section IV) and the designs of a sweep grid.

============  ===========  ==========  =============  ==================================================
type          axes (x, y)  fixed       default range  notes
============  ===========  ==========  =============  ==================================================
B1            (d3, d4)     -           0.25 to 5      only d3 > d4 (the B1/B2 transition is d3 = d4)
C             (r2, d4)     -           0.25 to 5
E             (d2, d4)     -           0.25 to 5
G             (d3, d4)     r3 = 1      0.25 to 10     normalised by r3; eta grows towards type B1's best
H             (r2, d4)     r3 = 1      0.25 to 8      normalised by r3; best near r2 = 5.9, d4 = 6.3
============  ===========  ==========  =============  ==================================================

eta is invariant under a uniform scaling of all lengths, so for B1, C and E (two non-zero lengths) it depends only on
the angle ``phi = atan2(y, x)`` of a point of the plane: their sweeps compute eta along ``phi`` once (the *ratio
curve*) and the map is the one that curve implies (iso-eta lines are rays through the origin).

The default ranges of G and H go beyond the paper's designs (lengths up to 4) so that the optimum is inside: H's best
eta (0.583 at resolution 64) is near ``r2 = 5.9, d4 = 6.3``, inside 0.25 to 8. G has no optimum at finite lengths:
as ``d3`` and ``d4`` grow against ``r3 = 1`` it tends to type B1, whose best eta (0.567, at ``d4 / d3 = 0.63``) G
approaches from below (0.559 at ``d3 = 5``, 0.561 at 10, 0.567 at 40); its range stops at 10, where the map shows
that trend, and its optimum stays on the edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import Design

__all__ = ["DEFAULT_RANGE", "SPACES", "ParameterSpace", "space"]

#: Default range of both axes: covers the designs of the paper's Fig. 12 (lengths up to 4). G and H have their own
#: (:attr:`ParameterSpace.default_range`).
DEFAULT_RANGE = (0.25, 5.0)


@dataclass(frozen=True)
class ParameterSpace:
    """The plane of one type's free parameters.

    Attributes
    ----------
    kind : str
        Type name.
    axes : tuple of str
        Names of the x and y parameters.
    fixed : dict
        Lengths held fixed (r3 = 1 for G and H).
    scale_invariant : bool
        True when eta depends only on ``y / x`` (two non-zero lengths).
    default_range : tuple of float
        The range of both axes a sweep takes when none is given (see the module notes for G and H).
    """

    kind: str
    axes: tuple[str, str]
    fixed: dict = field(default_factory=dict)
    scale_invariant: bool = False
    default_range: tuple[float, float] = DEFAULT_RANGE

    def design(self, x: float, y: float) -> Design:
        """The design at ``(x, y)`` of the plane."""
        return Design(**{self.axes[0]: float(x), self.axes[1]: float(y)}, **self.fixed)

    def allowed(self, x, y) -> np.ndarray:
        """Where the plane belongs to the type (B1: d3 > d4)."""
        x, y = np.asarray(x, float), np.asarray(y, float)
        ok = (x > 0) & (y > 0)
        return ok & (x > y) if self.kind == "B1" else ok

    def angle_range(self, lo: float, hi: float) -> tuple[float, float]:
        """Angles ``phi = atan2(y, x)`` covered by the square ``[lo, hi]^2`` and allowed for the type."""
        upper = math.atan2(hi, lo)
        if self.kind == "B1":
            upper = math.pi / 4
        return math.atan2(lo, hi), upper

    def grid_points(self, grid: int, lo: float, hi: float) -> np.ndarray:
        """The ``(x, y)`` points a sweep evaluates, shape ``(n, 2)``.

        Scale-invariant types: ``grid`` angles spread over :meth:`angle_range` (at radius ``hi``), the ends excluded
        for B1's transition.  Others: the ``grid x grid`` nodes of ``[lo, hi]^2`` in row-major order (y slowest).
        """
        if self.scale_invariant:
            a, b = self.angle_range(lo, hi)
            if self.kind == "B1":  # open at phi = pi / 4 (d3 = d4 is not B1)
                phi = a + (b - a) * (np.arange(grid) + 0.5) / grid
            else:
                phi = np.linspace(a, b, grid)
            return np.column_stack([hi * np.cos(phi), hi * np.sin(phi)])
        values = np.linspace(lo, hi, grid)
        xx, yy = np.meshgrid(values, values)
        pts = np.column_stack([xx.ravel(), yy.ravel()])
        return pts[self.allowed(pts[:, 0], pts[:, 1])]


SPACES = {
    "B1": ParameterSpace("B1", ("d3", "d4"), scale_invariant=True),
    "C": ParameterSpace("C", ("r2", "d4"), scale_invariant=True),
    "E": ParameterSpace("E", ("d2", "d4"), scale_invariant=True),
    "G": ParameterSpace("G", ("d3", "d4"), fixed={"r3": 1.0}, default_range=(0.25, 10.0)),
    "H": ParameterSpace("H", ("r2", "d4"), fixed={"r3": 1.0}, default_range=(0.25, 8.0)),
}


def space(kind: str) -> ParameterSpace:
    """The parameter space of type ``kind`` (``B1``, ``C``, ``E``, ``G`` or ``H``)."""
    try:
        return SPACES[kind]
    except (KeyError, TypeError):  # TypeError: an unhashable value
        raise InvalidParameter("type", kind, f"one of {', '.join(SPACES)}") from None
