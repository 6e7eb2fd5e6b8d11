"""The geometry of one analysis as data: what the figures, the 3D page, the studio and an export draw.

:func:`section_geometry` turns an :class:`~orthorobots.analysis.pipeline.Analysis` into one frozen
:class:`SectionGeometry`: the workspace boundary, the other singular curves and the level curve ``k^-1 = kmin`` as
polylines ``(rho, z)``, the regions by number of IK solutions as polygons, the squares with what limits each (the
obstacles each touches, and where), the paper's M0 when its method ran, and the ``k^-1`` grid.  It is the one place
where "what limits a square" is computed: the figures (:mod:`orthorobots.figures`) and the 3D page
(:mod:`orthorobots.scene`) draw from it, so what is drawn and what is exported cannot disagree.  Everything is in
the design's own length units; :meth:`SectionGeometry.to_dict` is JSON-ready and deterministic, and
:meth:`SectionGeometry.export` writes it (``.json``) or its curves (``.csv``).

How each piece is made (with the closed-form Jacobians for a DH design, identical to Pinocchio's to 1e-10):

- the singular curves are the analysis's own points, thinned to about ``rho_max / 400`` apart (``/ 160`` for a
  robot chain, whose numeric IK is slower; a curve that
  retraces another, the image of a second IK branch, once); a vertex is on the
  *boundary* when the exact IK has no solution on one side of the curve (``1e-5 rho_max`` along its normal), else it
  is on an interior singular curve (*singular*); branches whose image is a point are *isolated* singular points;
  for a fixed posture, each polyline is also told whether it is a singular curve of the RDW's IK branch
  (:attr:`SectionGeometry.of_branch`);
- the *kmin* curve is the marching-squares level curve the RDW search avoids (on the fixed-posture branch's field
  when ``posture="fixed"``), moved onto the exact level by false position on exact evaluations; *kmin_other* is the
  other rule's, when the analysis computed the RDW under both rules (``Analysis.rdw_other``);
- the region outlines come from the section grid's counts, each vertex moved onto the exact change of count;
- a square's *limits* (:mod:`orthorobots.analysis._touch`) are the obstacles (``boundary``, ``singular``,
  ``isolated``, ``kmin``, the first ``axis`` ``rho = 0`` and, for the paper's RDW, the ``regular`` square it stays
  in) whose Chebyshev distance from the centre exceeds the half-edge by at most
  :attr:`SectionGeometry.touch_tolerance`; each limit names its touching point and that gap.  The regular square
  avoids the singular curves and the axis; an RDW also its rule's kmin curve.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orthorobots._paths import check_output_path
from orthorobots.analysis._curves import (
    classify_boundary,
    drop_repeats,
    refine_level,
    region_polygons,
    simplify,
    split_runs,
    thin,
)
from orthorobots.analysis._touch import KINDS, SquareGeometry, Touch, square_geometry
from orthorobots.analysis.rdw import kinv_level_curve
from orthorobots.analysis.section import point_extremes
from orthorobots.exceptions import InvalidParameter

__all__ = ["CURVE_KINDS", "DRAW_STEPS", "FORMAT", "KINDS", "SectionGeometry", "SquareGeometry", "Touch",
           "section_geometry", "simplify", "thin"]

#: Name and version of the exported format.
FORMAT = ("orthorobots.section-geometry", 1)
#: The polylines of the export, in drawing order (``kmin_other``: the other RDW rule's level, often empty).
CURVE_KINDS = ("boundary", "singular", "kmin", "kmin_other")
#: Vertices per ``rho_max`` along the exported singular curves (a DH design; a robot chain, whose numeric IK each
#: vertex's boundary probes need is slower, gets :data:`CHAIN_DRAW_STEPS`).
DRAW_STEPS = 400
CHAIN_DRAW_STEPS = 160
#: Distance (fraction of rho_max) within which a singular polyline that retraces another is dropped.
REPEAT = 2e-5
#: Significant digits of the exported polylines, polygons and grid (relative to ``rho_max``).
DIGITS = 12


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
        ``"regular"`` and ``"rdw"`` and, when the analysis computed the RDW under both rules, ``"rdw_other"``
        (limited by the ``kmin_other`` curve).
    m0 : tuple of float or None
        The paper's M0 (paper method only).
    kinv_rho, kinv_z, kinv : numpy.ndarray
        The section grid and ``k^-1`` of each node (largest over the IK solutions; 0 outside the workspace).
    branch_kinv : numpy.ndarray or None
        ``k^-1`` of the fixed-posture branch on the same grid (``posture="fixed"`` only).
    touch_tolerance : float
        Largest gap at which a square is said to touch an obstacle.
    of_branch : dict or None
        For a fixed posture with a non-empty RDW, ``{"boundary": flags, "singular": flags}``: one boolean per
        polyline of that kind, True for a singular curve of the RDW's IK branch; None otherwise.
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
    of_branch: dict | None = None

    @property
    def rho_max(self) -> float:
        return float(self.summary["rho_max"])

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
            "of_branch": None if self.of_branch is None else {k: list(v) for k, v in self.of_branch.items()},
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


def _fast_workspace(analysis):
    """The analysis's workspace, with the closed-form Jacobians for a DH design (identical to 1e-10, faster)."""
    if getattr(analysis, "design", None) is not None:
        from orthorobots.analysis.workspace import DHWorkspace

        return DHWorkspace(analysis.design, "closed-form")
    return analysis.workspace


def _level(analysis, rule: str, unit_ws, unit: float, table):
    """The level curve ``k^-1 = kmin`` of the RDW rule ``rule`` on the exact level, and the rule's field on the
    section grid (None for the paper's rule, whose field is ``section.kinv``)."""
    section = analysis.section
    if rule == "fixed":
        from orthorobots.analysis.posture import branch_fields, branch_score, solution_aspects

        owner = solution_aspects(unit_ws, table, section.solutions)
        aspect = int(analysis.branch["aspect"])
        values = branch_fields(section, section.solutions, owner).get(aspect, np.zeros_like(section.kinv))
        unit_score = branch_score(unit_ws, table, aspect)
    else:
        values = None

        def unit_score(rho, z):
            return point_extremes(unit_ws, rho, z)[0]

    def score(rho, z):
        return unit_score(np.asarray(rho) / unit, np.asarray(z) / unit)

    field = section.kinv if values is None else values
    level = kinv_level_curve(section, analysis.kmin, field)
    lines = [line for line in refine_level(level, section.rho, section.z, field, score, analysis.kmin)
             if len(line) > 1]
    return lines, values


def _of_branch(analysis, unit_ws, table, curves: dict) -> tuple[dict, dict]:
    """The boundary and singular polylines cut where they stop being singular curves of the RDW's IK branch, and one
    flag per piece: a vertex is the branch's when a singular point of the branch lies within three tracing steps
    (a curve that retraces another keeps the flag of either)."""
    from scipy.spatial import cKDTree

    from orthorobots.analysis.posture import branch_singular

    sing = analysis.singular
    mine = branch_singular(unit_ws, table, sing, int(analysis.branch["aspect"]))
    tree = cKDTree(sing.points[mine]) if mine.any() else None
    reach = 3 * sing.spacing + 1e-9 * analysis.rho_max
    cut, flags = {}, {}
    for kind in ("boundary", "singular"):
        cut[kind], flags[kind] = [], []
        for line in curves[kind]:
            own = np.zeros(len(line), dtype=bool) if tree is None else tree.query(line)[0] <= reach
            for flag, piece in split_runs(line, own):
                if len(piece) > 1:
                    cut[kind].append(piece)
                    flags[kind].append(flag)
        flags[kind] = tuple(flags[kind])
    return cut, flags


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
    >>> geometry.squares["regular"].limited_by, geometry.squares["rdw"].limited_by
    (['boundary'], ['kmin'])
    >>> geometry.to_dict()["summary"]["eta"] == analyze(preset("fig12-C"), backend="closed-form").eta
    True
    """
    workspace = _fast_workspace(analysis)
    unit_ws = workspace.normalized()
    unit = float(workspace.length_scale)
    section, rho_max = analysis.section, float(analysis.rho_max)

    def count(rho, z):  # the number of IK solutions only: no conditioning
        return np.asarray(unit_ws.section_ik(np.ravel(rho) / unit, np.ravel(z) / unit)[2])

    # Singular curves: thinned, each vertex on the boundary or not.
    lines, isolated = _isolated(analysis.singular, rho_max)
    steps = DRAW_STEPS if getattr(analysis, "design", None) is not None else CHAIN_DRAW_STEPS
    lines = drop_repeats([thin(line, analysis.singular.spacing, rho_max / steps) for line in lines],
                         REPEAT * rho_max)
    flags = classify_boundary(lines, count, 1e-5 * rho_max)
    curves: dict = {"boundary": [], "singular": []}
    for line, f in zip(lines, flags, strict=True):
        for on_boundary, piece in split_runs(line, f):
            if len(piece) > 1:
                curves["boundary" if on_boundary else "singular"].append(piece)

    # The level curves k^-1 = kmin of the RDW's rule (and of the other rule), on the exact level.
    has_branch = bool(analysis.branch) and "aspect" in analysis.branch
    table = None
    if has_branch:
        from orthorobots.analysis.posture import aspect_table

        table = analysis.aspects if analysis.aspects is not None else aspect_table(unit_ws, section)
    rule = "fixed" if analysis.posture == "fixed" and has_branch else "any"
    curves["kmin"], branch_kinv = _level(analysis, rule, unit_ws, unit, table)
    other_rule = "any" if analysis.posture == "fixed" else "fixed"
    other = analysis.rdw_other
    if other is not None and (other_rule == "any" or has_branch):
        curves["kmin_other"], _ = _level(analysis, other_rule, unit_ws, unit, table)
    else:
        other, curves["kmin_other"] = None, []
    of_branch = None
    if rule == "fixed":
        cut, of_branch = _of_branch(analysis, unit_ws, table, curves)
        curves.update(cut)

    regions = region_polygons(section.rho, section.z, section.count, count)
    tol = float(analysis.tolerance + section.spacing / 8)
    singular_kinds = {"boundary": curves["boundary"], "singular": curves["singular"],
                      "isolated": [p[None] for p in isolated]}
    container = analysis.regular if analysis.method == "paper" else None
    squares = {"regular": square_geometry(analysis.regular, singular_kinds, tol),
               "rdw": square_geometry(analysis.rdw, {**singular_kinds, "kmin": curves["kmin"]}, tol,
                                      container=container, rule=analysis.posture)}
    if other is not None:
        squares["rdw_other"] = square_geometry(other, {**singular_kinds, "kmin": curves["kmin_other"]}, tol,
                                               rule=other_rule)
    m0 = analysis.step1 if analysis.method == "paper" and analysis.step1 is not None else None
    if m0 is not None and not np.isfinite(m0[0]):
        m0 = None
    return SectionGeometry(summary=analysis.to_dict(), curves={k: tuple(v) for k, v in curves.items()},
                           isolated=isolated, regions=regions, squares=squares, m0=m0, kinv_rho=section.rho,
                           kinv_z=section.z, kinv=section.kinv, branch_kinv=branch_kinv, touch_tolerance=tol,
                           of_branch=of_branch)
