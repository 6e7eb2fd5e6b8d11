"""The geometry of one analysis as data: what a figure, the 3D page, the studio and an export draw.

:func:`section_geometry` turns an :class:`~orthorobots.analysis.pipeline.Analysis` into one frozen
:class:`SectionGeometry`: the workspace boundary, the other singular curves and the level curve ``k^-1 = kmin`` as
polylines ``(rho, z)``, the regions by number of IK solutions as polygons, both squares with what limits each (the
obstacles each touches, and where), the paper's M0 when its method ran, and the ``k^-1`` grid.  Everything is in the
design's own length units; :meth:`SectionGeometry.to_dict` is JSON-ready and deterministic, and
:meth:`SectionGeometry.export` writes it (``.json``) or its curves (``.csv``).

How each piece is made:

- the singular curves are the analysis's own points, thinned to about ``rho_max / 400`` apart (a curve that
  retraces another, the image of a second IK branch, once); a vertex is on the
  *boundary* when the exact IK has no solution on one side of the curve (``1e-5 rho_max`` along its normal), else it
  is on an interior singular curve (*singular*); branches whose image is a point are *isolated* singular points;
- the *kmin* curve is the marching-squares level curve the RDW search avoids (on the fixed-posture branch's field
  when ``posture="fixed"``), densified and moved onto the exact level by false position on exact evaluations;
- the region outlines come from the section grid's counts, each vertex moved onto the exact change of count;
- a square's *limits* are the obstacles (``boundary``, ``singular``, ``isolated``, ``kmin``, the first ``axis``
  ``rho = 0`` and, for the paper's RDW, the ``regular`` square it stays in) whose Chebyshev distance from the centre
  exceeds the half-edge by at most :attr:`SectionGeometry.touch_tolerance`; each limit names its touching point and
  that gap.  The regular square avoids the singular curves and the axis; the RDW also the kmin curve.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orthorobots._paths import check_output_path
from orthorobots.analysis._curves import (
    chebyshev_to_segments,
    classify_boundary,
    drop_repeats,
    refine_level,
    region_polygons,
    simplify,
    split_runs,
    thin,
)
from orthorobots.analysis.rdw import kinv_level_curve
from orthorobots.analysis.section import point_extremes
from orthorobots.exceptions import InvalidParameter

__all__ = ["CURVE_KINDS", "DRAW_STEPS", "FORMAT", "SectionGeometry", "SquareGeometry", "Touch", "section_geometry",
           "simplify", "thin"]

#: Name and version of the exported format.
FORMAT = ("orthorobots.section-geometry", 1)
#: The polylines of the export, in drawing order.
CURVE_KINDS = ("boundary", "singular", "kmin")
#: Vertices per ``rho_max`` along the exported singular curves.
DRAW_STEPS = 400
#: Distance (fraction of rho_max) within which a singular polyline that retraces another is dropped.
REPEAT = 2e-5
#: Significant digits of the exported polylines, polygons and grid (relative to ``rho_max``).
DIGITS = 12


@dataclass(frozen=True)
class Touch:
    """Where a square meets an obstacle: its ``kind``, the touching ``point`` ``(rho, z)`` of the obstacle and the
    ``gap`` (Chebyshev distance from the square's centre minus its half-edge; 0 when they touch exactly)."""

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
        The obstacles within the touch tolerance, nearest first (empty for an empty square).
    nearest : dict of str to Touch
        The nearest point of every obstacle kind the square avoids, touching or not.
    avoids : tuple of str
        The obstacle kinds the square must not contain.
    """

    center: tuple[float, float] | None
    edge: float
    limits: tuple[Touch, ...] = ()
    nearest: dict = field(default_factory=dict)
    avoids: tuple[str, ...] = ()

    @property
    def half(self) -> float:
        return self.edge / 2.0

    def to_dict(self) -> dict:
        return {"center": None if self.center is None else [float(c) for c in self.center], "edge": float(self.edge),
                "half": float(self.half), "avoids": list(self.avoids),
                "limited_by": sorted({t.kind for t in self.limits}), "limits": [t.to_dict() for t in self.limits],
                "nearest": {k: t.to_dict() for k, t in self.nearest.items()}}


@dataclass(frozen=True)
class SectionGeometry:
    """The drawable geometry of one analysis (see the module notes); lengths in the design's units.

    Attributes
    ----------
    summary : dict
        ``Analysis.to_dict()``: design, options and the numbers (eta, the squares, rho_max...).
    curves : dict of str to tuple of numpy.ndarray
        Polylines ``(m, 2)`` of each kind of :data:`CURVE_KINDS`.
    isolated : numpy.ndarray, shape (k, 2)
        Isolated singular points.
    regions : dict of int to list
        For each number of IK solutions (> 0), its polygons: outer ring then holes, ``(m, 2)`` closed rings.
    squares : dict of str to SquareGeometry
        ``"regular"`` and ``"rdw"``.
    m0 : tuple of float or None
        The paper's M0 (paper method only).
    kinv_rho, kinv_z, kinv : numpy.ndarray
        The section grid and ``k^-1`` of each node (largest over the IK solutions; 0 outside the workspace).
    branch_kinv : numpy.ndarray or None
        ``k^-1`` of the fixed-posture branch on the same grid (``posture="fixed"`` only).
    touch_tolerance : float
        Largest gap at which a square is said to touch an obstacle.
    """

    summary: dict
    curves: dict
    isolated: np.ndarray
    regions: dict
    squares: dict
    m0: tuple[float, float] | None
    kinv_rho: np.ndarray
    kinv_z: np.ndarray
    kinv: np.ndarray
    branch_kinv: np.ndarray | None
    touch_tolerance: float

    def to_dict(self) -> dict:
        """JSON-ready dict: ``format``, ``version``, the analysis summary, the curves as lists of ``[rho, z]``
        pairs, the regions, the squares with their limits, M0 and the ``k^-1`` grid."""
        rho_max = float(self.summary["rho_max"])
        decimals = DIGITS - math.ceil(math.log10(rho_max)) if rho_max > 0 else DIGITS

        def arr(a):
            return np.round(np.asarray(a, dtype=float), decimals).tolist()

        grid = {"rho": arr(self.kinv_rho), "z": arr(self.kinv_z), "values": np.round(self.kinv, 12).tolist(),
                "rule": "largest over the IK solutions"}
        if self.branch_kinv is not None:
            grid["branch_values"] = np.round(self.branch_kinv, 12).tolist()
        return {
            "format": FORMAT[0], "version": FORMAT[1], "units": "length units of the design",
            "summary": self.summary,
            "curves": {k: [arr(line) for line in self.curves[k]] for k in CURVE_KINDS},
            "isolated_singular_points": arr(self.isolated),
            "regions": [{"count": n, "area": self.summary["ik_region_areas"].get(str(n)),
                         "polygons": [[arr(r) for r in polygon] for polygon in polygons]}
                        for n, polygons in self.regions.items()],
            "squares": {k: v.to_dict() for k, v in self.squares.items()},
            "m0": None if self.m0 is None else [float(v) for v in self.m0],
            "touch_tolerance": self.touch_tolerance,
            "kinv": grid,
        }

    def to_json(self, indent: int | None = None) -> str:
        """:meth:`to_dict` as JSON text (no NaN: an empty square has no centre)."""
        separators = (",", ":") if indent is None else (",", ": ")
        return json.dumps(self.to_dict(), indent=indent, separators=separators, allow_nan=False)

    def curves_csv(self) -> str:
        """The curves as CSV: ``curve,piece,rho,z`` (one row per vertex; ``piece`` numbers the polylines of a kind)."""
        out = io.StringIO()
        writer = csv.writer(out, lineterminator="\n")
        writer.writerow(["curve", "piece", "rho", "z"])
        for kind in CURVE_KINDS:
            for k, line in enumerate(self.curves[kind]):
                for r, z in line:
                    writer.writerow([kind, k, repr(float(r)), repr(float(z))])
        for k, (r, z) in enumerate(self.isolated):
            writer.writerow(["isolated", k, repr(float(r)), repr(float(z))])
        return out.getvalue()

    def export(self, path: str | Path) -> Path:
        """Write the geometry to ``path``: ``.json`` (everything) or ``.csv`` (the curves); parent folders are
        created.  Returns the path."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".json", ".csv"):
            raise InvalidParameter("path", str(path), "a file name ending in .json (the geometry) or .csv (curves)")
        path = check_output_path(path, "path", create_parents=True)
        path.write_text(self.to_json(indent=1) + "\n" if suffix == ".json" else self.curves_csv(), encoding="utf-8")
        return path


def _isolated(singular, rho_max: float) -> tuple[list[np.ndarray], np.ndarray]:
    """The singular polylines, and the isolated points: branches whose image spans less than ``1e-6 rho_max`` and
    lies farther than 10 point spacings from every curve (coincident points once)."""
    tiny = 1e-6 * rho_max
    lines, points = [], []
    for line in singular.polylines():
        extent = max(np.ptp(line[:, 0]), np.ptp(line[:, 1]))  # column by column: reductions along a length-2 axis
        (points if extent < tiny else lines).append(line)  # are slow
    if len(singular.branch):  # one-point branches are not polylines
        sizes = np.bincount(singular.branch - singular.branch.min())
        for b in np.flatnonzero(sizes == 1) + singular.branch.min():
            points.append(singular.points[singular.branch == b])
    curve = np.concatenate(lines) if lines else np.empty((0, 2))
    near = 10 * max(singular.spacing, tiny)
    out: list[np.ndarray] = []
    for pts in points:
        c = pts.mean(axis=0)
        on_curve = len(curve) and np.maximum(np.abs(curve[:, 0] - c[0]), np.abs(curve[:, 1] - c[1])).min() <= near
        if not on_curve and all(np.abs(c - o).max() >= tiny for o in out):
            out.append(c)
    return lines, np.array(out).reshape(-1, 2)


def _touches(center, half: float, kind: str, lines: list[np.ndarray], tol: float) -> tuple[list[Touch], Touch | None]:
    """The touching points of one obstacle kind (one per run of consecutive touching segments) and its nearest."""
    dist, closest, owner = chebyshev_to_segments(center, lines)
    if not len(dist):
        return [], None
    gap = dist - half
    k = int(np.argmin(gap))
    nearest = Touch(kind, (float(closest[k, 0]), float(closest[k, 1])), float(gap[k]))
    touching = np.flatnonzero(gap <= tol)
    out = []
    if len(touching):
        runs = np.split(touching, np.flatnonzero((np.diff(touching) != 1) | (np.diff(owner[touching]) != 0)) + 1)
        for run in runs:
            j = run[int(np.argmin(gap[run]))]
            out.append(Touch(kind, (float(closest[j, 0]), float(closest[j, 1])), float(gap[j])))
    return out, nearest


def _square(square, obstacles: dict, tol: float, container=None) -> SquareGeometry:
    avoids = (*obstacles, "axis", *(("regular",) if container is not None else ()))
    if not square.edge > 0:
        return SquareGeometry(center=None, edge=0.0, avoids=avoids)
    center, half = np.asarray(square.center, dtype=float), square.half
    limits, nearest = [], {}
    for kind, lines in obstacles.items():
        found, near = _touches(center, half, kind, lines, tol)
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
                          limits=tuple(limits[:12]), nearest=nearest, avoids=avoids)


def section_geometry(analysis) -> SectionGeometry:
    """The :class:`SectionGeometry` of ``analysis`` (see the module notes).

    Parameters
    ----------
    analysis : Analysis

    Returns
    -------
    SectionGeometry

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis.pipeline import analyze
    >>> geometry = section_geometry(analyze(preset("fig12-C"), backend="closed-form"))
    >>> sorted({t.kind for t in geometry.squares["regular"].limits})
    ['boundary']
    >>> geometry.to_dict()["summary"]["eta"] == analyze(preset("fig12-C"), backend="closed-form").eta
    True
    """
    workspace = analysis.workspace
    unit_ws = workspace.normalized()
    unit = float(workspace.length_scale)
    section, rho_max = analysis.section, float(analysis.rho_max)

    def count(rho, z):
        return point_extremes(unit_ws, np.asarray(rho) / unit, np.asarray(z) / unit)[2]

    # Singular curves: thinned, each vertex on the boundary or not.
    lines, isolated = _isolated(analysis.singular, rho_max)
    lines = drop_repeats([thin(line, analysis.singular.spacing, rho_max / DRAW_STEPS) for line in lines],
                         REPEAT * rho_max)
    flags = classify_boundary(lines, count, 1e-5 * rho_max)
    curves: dict = {"boundary": [], "singular": []}
    for line, f in zip(lines, flags, strict=True):
        for on_boundary, piece in split_runs(line, f):
            if len(piece) > 1:
                curves["boundary" if on_boundary else "singular"].append(piece)

    # The level curve k^-1 = kmin of the RDW's rule, on the exact level.
    branch_kinv = None
    if analysis.posture == "fixed" and analysis.branch is not None and "aspect" in analysis.branch:
        from orthorobots.analysis.posture import aspect_table, branch_fields, branch_score, solution_aspects

        table = analysis.aspects if analysis.aspects is not None else aspect_table(unit_ws, section)
        owner = solution_aspects(unit_ws, table, section.solutions)
        aspect = int(analysis.branch["aspect"])
        branch_kinv = branch_fields(section, section.solutions, owner).get(aspect, np.zeros_like(section.kinv))
        unit_score = branch_score(unit_ws, table, aspect)

        def score(rho, z):
            return unit_score(np.asarray(rho) / unit, np.asarray(z) / unit)
    else:
        def score(rho, z):
            return point_extremes(unit_ws, np.asarray(rho) / unit, np.asarray(z) / unit)[0]

    field = section.kinv if branch_kinv is None else branch_kinv
    level = kinv_level_curve(section, analysis.kmin, field)
    curves["kmin"] = [line for line in refine_level(level, section.rho, section.z, field, score, analysis.kmin)
                      if len(line) > 1]

    regions = region_polygons(section.rho, section.z, section.count, count)
    tol = float(analysis.tolerance + section.spacing / 8)
    singular_kinds = {"boundary": curves["boundary"], "singular": curves["singular"],
                      "isolated": [p[None] for p in isolated]}
    squares = {"regular": _square(analysis.regular, singular_kinds, tol),
               "rdw": _square(analysis.rdw, {**singular_kinds, "kmin": curves["kmin"]}, tol,
                              container=analysis.regular if analysis.method == "paper" else None)}
    m0 = analysis.step1 if analysis.method == "paper" and analysis.step1 is not None else None
    if m0 is not None and not np.isfinite(m0[0]):
        m0 = None
    return SectionGeometry(summary=analysis.to_dict(), curves={k: tuple(v) for k, v in curves.items()},
                           isolated=isolated, regions=regions, squares=squares, m0=m0, kinv_rho=section.rho,
                           kinv_z=section.z, kinv=section.kinv, branch_kinv=branch_kinv, touch_tolerance=tol)
