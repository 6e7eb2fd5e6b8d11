"""What limits a square of the section: where it touches the obstacles its search avoided.

Private helpers of :mod:`orthorobots.analysis.geometry` (which re-exports :class:`Touch` and :class:`SquareGeometry`):
the one place where "what limits a square" is computed, for the export, the figures, the 3D page and the studio.
Every obstacle is a set of polylines ``(rho, z)`` (a single point is a one-vertex polyline); a square touches an
obstacle where the exact Chebyshev distance from its centre to the obstacle's segments
(:func:`~orthorobots.analysis._curves.chebyshev_to_segments`) exceeds its half-edge by at most the touch tolerance.

Kinds of obstacle, in the order a legend names them (:data:`KINDS`):

``"boundary"``
    the singular curves that bound the workspace (on one side of them no point is reachable);
``"singular"``
    the singular curves inside the workspace;
``"isolated"``
    isolated singular points (a branch of singularities whose image is one point, e.g. (4 sqrt 2, 0) of fig12-E);
``"kmin"``
    the level curve ``k^-1 = kmin`` of the square's rule (the RDWs only);
``"axis"``
    the first axis ``rho = 0``;
``"regular"``
    the regular square's edge (the paper's RDW, whose Steps 4-5 keep it inside the regular square).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orthorobots.analysis._curves import chebyshev_to_segments

__all__ = ["KINDS", "MAX_TOUCHES", "SquareGeometry", "Touch", "square_geometry"]

#: The kinds of obstacle, in the order a legend names them.
KINDS = ("boundary", "singular", "isolated", "kmin", "axis", "regular")
#: Most touching points kept per square (nearest first).
MAX_TOUCHES = 12


@dataclass(frozen=True)
class Touch:
    """Where a square meets an obstacle: its ``kind``, the touching ``point`` ``(rho, z)`` of the obstacle and the
    ``gap`` (Chebyshev distance from the square's centre minus its half-edge; 0 when they touch exactly, negative
    when the square crosses the obstacle)."""

    kind: str
    point: tuple[float, float]
    gap: float

    def to_dict(self) -> dict:
        return {"kind": self.kind, "point": [float(self.point[0]), float(self.point[1])], "gap": float(self.gap)}


@dataclass(frozen=True)
class SquareGeometry:
    """A square of the section with what limits it.

    Attributes
    ----------
    center : tuple of float or None
        None for an empty square.
    edge : float
    limits : tuple of Touch
        The obstacles within the touch tolerance, nearest first (empty for an empty square); one touch per run of
        touching segments, touches of one kind closer than :func:`merge distance <square_geometry>` counted once.
    nearest : dict of str to Touch
        The nearest point of every obstacle kind the square avoids, touching or not.
    avoids : tuple of str
        The obstacle kinds the square must not contain.
    rule : str or None
        The RDW rule the square was searched under (``"any"``: the largest ``k^-1`` over the IK solutions;
        ``"fixed"``: one IK branch); None for the regular square.
    """

    center: tuple[float, float] | None
    edge: float
    limits: tuple[Touch, ...] = ()
    nearest: dict = field(default_factory=dict)
    avoids: tuple[str, ...] = ()
    rule: str | None = None

    @property
    def half(self) -> float:
        return self.edge / 2.0

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(rho_min, rho_max, z_min, z_max)``; NaNs for an empty square."""
        if self.center is None:
            return (math.nan,) * 4
        (r, z), h = self.center, self.half
        return r - h, r + h, z - h, z + h

    @property
    def limited_by(self) -> list[str]:
        """The kinds of obstacle touched, in the order of :data:`KINDS`."""
        kinds = {t.kind for t in self.limits}
        return [k for k in KINDS if k in kinds]

    def to_dict(self) -> dict:
        return {"center": None if self.center is None else [float(c) for c in self.center], "edge": float(self.edge),
                "half": float(self.half), "rule": self.rule, "avoids": list(self.avoids),
                "limited_by": sorted({t.kind for t in self.limits}), "limits": [t.to_dict() for t in self.limits],
                "nearest": {k: t.to_dict() for k, t in self.nearest.items()}}


def _touches(center, half: float, kind: str, lines: list[np.ndarray], tol: float,
             merge: float) -> tuple[list[Touch], Touch | None]:
    """The touching points of one obstacle kind and its nearest point: one touch per run of consecutive touching
    segments of a polyline, then, of the touches closer than ``merge`` to each other (where two polylines meet, or
    a curve retraced by another), the one of least gap."""
    dist, closest, owner = chebyshev_to_segments(center, lines)
    if not len(dist):
        return [], None
    gap = dist - half
    k = int(np.argmin(gap))
    nearest = Touch(kind, (float(closest[k, 0]), float(closest[k, 1])), float(gap[k]))
    touching = np.flatnonzero(gap <= tol)
    found = []
    if len(touching):
        runs = np.split(touching, np.flatnonzero((np.diff(touching) != 1) | (np.diff(owner[touching]) != 0)) + 1)
        for run in runs:
            j = run[int(np.argmin(gap[run]))]
            found.append(Touch(kind, (float(closest[j, 0]), float(closest[j, 1])), float(gap[j])))
    kept: list[Touch] = []
    for t in sorted(found, key=lambda t: t.gap):
        if all(max(abs(t.point[0] - o.point[0]), abs(t.point[1] - o.point[1])) > merge for o in kept):
            kept.append(t)
    return kept, nearest


def square_geometry(square, obstacles: dict, tol: float, container=None, rule: str | None = None) -> SquareGeometry:
    """The :class:`SquareGeometry` of ``square`` (a :class:`~orthorobots.analysis.squares.Square`).

    Parameters
    ----------
    square : Square
    obstacles : dict of str to list of numpy.ndarray
        The polylines of each kind of :data:`KINDS` the square avoids (besides the axis, always avoided).
    tol : float
        Largest gap at which the square touches an obstacle.
    container : Square, optional
        The square it must stay in (the paper's RDW: the regular square).
    rule : str, optional
        The RDW rule of the square (None: the regular square).

    Touches of one kind closer to each other than ``max(0.05 edge, 4 tol)`` count once.
    """
    avoids = (*obstacles, "axis", *(("regular",) if container is not None else ()))
    if not square.edge > 0:
        return SquareGeometry(center=None, edge=0.0, avoids=avoids, rule=rule)
    center, half = np.asarray(square.center, dtype=float), square.half
    merge = max(0.05 * square.edge, 4 * tol)
    limits, nearest = [], {}
    for kind, lines in obstacles.items():
        found, near = _touches(center, half, kind, lines, tol, merge)
        limits += found
        if near is not None:
            nearest[kind] = near
    axis = Touch("axis", (0.0, float(center[1])), float(center[0] - half))
    nearest["axis"] = axis
    if axis.gap <= tol:
        limits.append(axis)
    if container is not None:
        offset = center - np.asarray(container.center)
        k = int(np.argmax(np.abs(offset)))
        point = center.copy()
        point[k] += math.copysign(half, offset[k] if offset[k] != 0 else 1.0)
        room = Touch("regular", (float(point[0]), float(point[1])), float(container.half - np.abs(offset).max() - half))
        nearest["regular"] = room
        if room.gap <= tol:
            limits.append(room)
    limits.sort(key=lambda t: (t.gap, t.kind))
    return SquareGeometry(center=(float(center[0]), float(center[1])), edge=float(square.edge),
                          limits=tuple(limits[:MAX_TOUCHES]), nearest=nearest, avoids=avoids, rule=rule)
