"""One analysis of one manipulator: half-section, singular curves, regular workspace, RDW and eta.

:func:`analyze` is the single entry point, for a DH design and for a robot chain alike (both are
:class:`~orthorobots.analysis.workspace.Workspace` implementations); :class:`Analysis` is the one result object whose
numbers the CLI, the sweeps, the comparisons and the report print; :class:`AnalysisOptions`
(:mod:`orthorobots.analysis.options`) is the one place where the options are checked.

The pipeline runs on the normalised workspace (lengths divided by the length scale) and scales the squares, the
section and the curves back, so the ratios do not depend on the unit.  Every result is checked against invariants
that any correct answer satisfies (:func:`check_invariants`); a violation raises :class:`InvariantError`.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import numpy as np

from orthorobots import engine
from orthorobots.analysis.options import (
    DEFAULT_KMIN,
    DEFAULT_RESOLUTION,
    DEFAULT_SCAN,
    MAX_RESOLUTION,
    AnalysisOptions,
    merge_options,
)
from orthorobots.analysis.posture import POSTURES, fixed_rdw
from orthorobots.analysis.rdw import (
    conservative_regular,
    polish_rdw,
    rdw_global,
    rdw_paper,
    regular_global,
    regular_paper,
    z_axis_segment,
)
from orthorobots.analysis.section import MIN_RESOLUTION, HalfSection, half_section, json_area
from orthorobots.analysis.singular import SingularCurves
from orthorobots.analysis.squares import Square
from orthorobots.analysis.workspace import Workspace, as_workspace
from orthorobots.exceptions import InvalidParameter, InvariantError
from orthorobots.robot.design import Design
from orthorobots.robot.trigpoly import SMALL

__all__ = ["DEFAULT_KMIN", "DEFAULT_RESOLUTION", "DEFAULT_SCAN", "MAX_RESOLUTION", "Analysis", "AnalysisOptions",
           "analyze", "check_invariants"]


@dataclass(frozen=True)
class Analysis:
    """Result of :func:`analyze`.

    Attributes
    ----------
    design : Design or None
        The DH design; None for a robot chain (see ``workspace``).
    kmin : float
        Bound on the conditioning index ``k^-1`` inside the RDW.
    method : str
        ``"global"`` or ``"paper"``.
    backend : str
        Source of the Jacobians (``"pinocchio"``, ``"closed-form"`` or ``"chain"``).
    resolution : int
        Grid steps across the reach.
    rho_max, z_max : float
        Reach: largest distance from the first axis, largest ``|z|``.
    regular : Square
        Largest singularity-free square of the half-section (the regular workspace section).
    rdw : Square
        Largest square inside which every point has ``k^-1 > kmin`` (the RDW section); edge 0 when empty.
    tolerance : float
        Stated accuracy of the squares' half-edges (length units), see :mod:`orthorobots.analysis.rdw`.
    section : HalfSection
    singular : SingularCurves
    workspace : Workspace
        What was analysed.
    z_min : float
        Smallest z of the workspace (``-z_max`` for orthogonal designs).
    posture : str
        Rule of ``rdw``: ``"any"`` (the paper's) or ``"fixed"`` (one IK branch).
    rdw_other : Square or None
        The RDW under the other rule, when it was computed.
    branch : dict or None
        The IK branch of the fixed-posture RDW (aspect, sign of det J, joint angles and ``k^-1`` at its centre), when
        that rule was computed.
    step1 : tuple of float or None
        M0 when it is known; see :attr:`m0`.
    aspects : Aspects or None
        The joint-space aspects the fixed-posture rule used (:mod:`orthorobots.analysis.posture`), when it ran.
    """

    design: Design | None
    kmin: float
    method: str
    backend: str
    resolution: int
    rho_max: float
    z_max: float
    regular: Square
    rdw: Square
    tolerance: float
    section: HalfSection = field(repr=False)
    singular: SingularCurves = field(repr=False)
    workspace: Workspace | None = field(default=None, repr=False, compare=False)
    z_min: float | None = None
    posture: str = "any"
    rdw_other: Square | None = None
    branch: dict | None = None
    step1: tuple[float, float] | None = field(default=None, repr=False, compare=False)
    aspects: object | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.z_min is None:
            object.__setattr__(self, "z_min", -self.z_max)

    @property
    def m0(self) -> tuple[float, float]:
        """The paper's initial centre M0 (Step 1): the middle of the longest singularity-free piece of ``z = 0``
        (NaN when there is none).  The paper's method computes it; the global search does not use it, so there it
        is computed on first access (about one IK call per refinement round, see
        :func:`orthorobots.analysis.rdw.z_axis_segment`)."""
        if self.step1 is None:
            workspace = self.workspace if self.workspace is not None else as_workspace(self.design, "closed-form")
            a, b = z_axis_segment(self.section, self.singular, workspace)
            object.__setattr__(self, "step1", ((a + b) / 2, 0.0))
        return self.step1

    @property
    def label(self) -> str:
        """Short name of what was analysed, e.g. ``"type C: r2=1, d4=1.5"``."""
        if self.workspace is not None:
            return self.workspace.label
        return as_workspace(self.design, "closed-form").label

    @property
    def eta(self) -> float:
        """The paper's index ``a_RDW / rho_max`` (eq. 4)."""
        return self.rdw.edge / self.rho_max

    @property
    def regular_ratio(self) -> float:
        """``a_regular / rho_max``: the same ratio for the singularity-free square."""
        return self.regular.edge / self.rho_max

    @property
    def rdw_by_posture(self) -> dict[str, Square]:
        """The RDW under each rule that was computed."""
        out = {self.posture: self.rdw}
        if self.rdw_other is not None:
            out[next(p for p in POSTURES if p != self.posture)] = self.rdw_other
        return out

    @property
    def kinv_spread(self) -> float:
        """Largest difference of ``k^-1`` between the IK solutions of one point over the section grid."""
        return float(self.section.kinv_spread.max())

    def to_dict(self) -> dict:
        """JSON-ready summary: the keys the CLI's ``--json`` promises, and a few more."""
        areas = self.section.areas()
        described = (self.workspace.describe() if self.workspace is not None
                     else as_workspace(self.design, "closed-form").describe())
        return {
            **described,
            "label": self.label,
            "kmin": self.kmin,
            "method": self.method,
            "backend": self.backend,
            "resolution": self.resolution,
            "rho_max": self.rho_max,
            "z_min": self.z_min,
            "z_max": self.z_max,
            "m0": list(self.m0) if np.isfinite(self.m0[0]) else None,
            "regular": self.regular.summary(self.rho_max),
            "rdw": self.rdw.summary(self.rho_max),
            "eta": float(self.eta),
            "posture": self.posture,
            "eta_by_posture": {k: float(v.edge / self.rho_max) for k, v in self.rdw_by_posture.items()},
            "rdw_by_posture": {k: v.summary(self.rho_max) for k, v in self.rdw_by_posture.items()},
            "fixed_branch": self.branch,
            "regular_ratio": float(self.regular_ratio),
            "tolerance": self.tolerance,
            "ik_region_areas": {str(k): json_area(v) for k, v in areas.items()},
            "ik_region_area_ratios": {str(k): v for k, v in self.section.area_ratios().items()},
            "kinv_spread_over_solutions": self.kinv_spread,
        }


def _analyze_unit(workspace: Workspace, options: AnalysisOptions) -> dict:
    """The pipeline on a workspace of length scale about 1: the numbers of an :class:`Analysis`, unscaled."""
    global_method = options.method == "global"
    need_fixed = global_method and (options.posture == "fixed" or options.both_postures)
    need_any = options.posture == "any" or options.both_postures
    section = half_section(workspace, options.resolution, keep_solutions=need_fixed)
    spacing = min(5e-4 * section.rho_max, section.spacing / 4)
    singular = workspace.singular_curves(spacing)
    tol = 1e-4 * section.rho_max
    m0 = None  # the global search does not use Step 1: Analysis.m0 computes it when asked
    squares, branch, table = {}, None, None
    if global_method:
        regular = conservative_regular(regular_global(section, singular, tol), singular)
        if need_any:
            squares["any"] = polish_rdw(workspace, rdw_global(section, singular, options.kmin, tol), options.kmin,
                                        singular)
        if need_fixed:
            squares["fixed"], branch, table = fixed_rdw(workspace, section, singular, options.kmin, tol)
        tolerance = float(tol + singular.spacing)
    else:
        regular, m0 = regular_paper(section, singular, tol, workspace)
        regular = conservative_regular(regular, singular)
        squares["any"] = rdw_paper(workspace, regular, options.kmin, options.scan)
        tolerance = float(regular.edge / options.scan) if regular.edge > 0 else 0.0
    other = next((v for k, v in squares.items() if k != options.posture), None)
    return {"section": section, "singular": singular, "regular": regular, "rdw": squares[options.posture],
            "rdw_other": other, "branch": branch, "m0": m0, "tolerance": tolerance, "aspects": table}


def check_invariants(result: Analysis, unit_workspace: Workspace | None = None) -> None:
    """Raise :class:`InvariantError` unless ``result`` satisfies what every correct analysis satisfies.

    Both squares have edges in ``[0, min(rho_max, z_max - z_min)]``, lie in ``rho >= 0``, and a non-empty square's
    centre is reachable; the global method's RDW centre has ``k^-1 > kmin`` (the paper's Steps 4-5 test scan points
    only, and may not: see the README's differences from the paper); eta and ``a_regular / rho_max`` are in ``[0, 1]``.
    ``unit_workspace`` is ``result.workspace.normalized()`` when the caller has it.
    """
    from orthorobots.analysis.section import point_extremes

    height = result.z_max - result.z_min
    slack = 1e-9 * result.rho_max
    bound = min(result.rho_max, height)
    centres = []
    for name, square in (("regular", result.regular), ("rdw", result.rdw)):
        if not (0.0 <= square.edge <= bound + slack):
            raise InvariantError(f"{name} edge {square.edge:.6g} outside [0, min(rho_max, height) = {bound:.6g}]")
        if square.edge == 0:
            continue
        if square.bounds[0] < -slack:
            raise InvariantError(f"{name} square crosses the first axis (rho_min = {square.bounds[0]:.6g})")
        centres.append((name, square.center))
    if result.workspace is not None and centres:
        if unit_workspace is None:
            unit_workspace = result.workspace.normalized()
        unit = result.workspace.length_scale
        rho, z = np.array([c[0] / unit for _, c in centres]), np.array([c[1] / unit for _, c in centres])
        direct = getattr(unit_workspace, "section_best", None)
        if direct is not None:
            # The closed form solves the centres repeated to SMALL points, as the compiled kernel does (cheap); two
            # points alone would take the companion route of a few points, which only the numpy reference has.
            best, _, count = direct(np.resize(rho, SMALL), np.resize(z, SMALL))
        else:
            best, _, count = point_extremes(unit_workspace, rho, z)
        for k, (name, center) in enumerate(centres):
            if count[k] == 0:
                raise InvariantError(f"{name} centre {center} is not reachable")
            if name == "rdw" and result.method == "global" and not best[k] > result.kmin:
                raise InvariantError(f"RDW centre has k^-1 = {best[k]:.6g} <= kmin = {result.kmin:g}")
    if not (0.0 <= result.eta <= 1.0 and 0.0 <= result.regular_ratio <= 1.0):
        raise InvariantError(f"eta = {result.eta:.6g} or a_regular / rho_max = {result.regular_ratio:.6g} "
                             "outside [0, 1]")


def analyze(target, kmin: float | None = None, method: str | None = None, resolution: int | None = None,
            backend: str | None = None, scan: int | None = None, posture: str | None = None,
            options: AnalysisOptions | None = None) -> Analysis:
    """Compute the half-section, singular curves, regular workspace, RDW and eta.

    Parameters
    ----------
    target : Design or Workspace
        A DH design, or a robot chain (:func:`orthorobots.analysis.chain.chain_from_robot`, ``chain_from_urdf``).
    kmin : float, optional
        Bound on ``k^-1`` (0 < kmin < 1); default :data:`DEFAULT_KMIN`, the paper's 0.25.
    method : {"global", "paper"}, optional
        See :mod:`orthorobots.analysis.rdw` (default ``"global"``).
    resolution : int, optional
        Grid steps across the reach for the half-section (default 64; see the convergence study).
    backend : {"closed-form", "pinocchio"}, optional
        Source of the Jacobians of a design (identical to 1e-10; default the closed form, many times faster; Pinocchio
        is the route that verifies it).
    scan : int, optional
        Scan steps across the regular square for the paper's Steps 4-5 (default 100).
    posture : {"any", "fixed"}, optional
        Rule of the RDW (see :class:`AnalysisOptions`; default ``"any"``).
    options : AnalysisOptions, optional
        All of the above at once; a keyword given beside it must agree with it.

    Raises
    ------
    InvalidParameter
        An option outside what is allowed, or a keyword that disagrees with ``options`` (naming both).

    Returns
    -------
    Analysis

    Examples
    --------
    >>> from orthorobots import preset
    >>> result = analyze(preset("fig4-C"))
    >>> round(result.rho_max, 6), [round(c, 6) for c in result.m0]
    (2.5, [1.5, 0.0])
    """
    options = merge_options(options, AnalysisOptions, kmin=kmin, method=method, resolution=resolution,
                            backend=backend, scan=scan, posture=posture)
    workspace = as_workspace(target, options.backend)
    scale = float(workspace.length_scale)
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidParameter("lengths", scale, "finite lengths whose sum is > 0")
    with engine.analysis(warm=_warm_up):  # one engine for the whole analysis; "auto" may load the kernels
        unit_workspace = workspace.normalized()
        unit = _analyze_unit(unit_workspace, options)
        section, singular = unit["section"], unit["singular"]
        m0 = unit["m0"]
        step1 = None if m0 is None else (float(m0[0]) * scale, float(m0[1]) * scale)
        result = Analysis(design=workspace.design, kmin=options.kmin, method=options.method,
                          backend=workspace.backend, resolution=options.resolution, rho_max=section.rho_max * scale,
                          z_max=section.z_max * scale, regular=unit["regular"].scaled(scale),
                          rdw=unit["rdw"].scaled(scale),
                          step1=step1, tolerance=unit["tolerance"] * scale,
                          section=section.scaled(scale, workspace.design), singular=singular.scaled(scale),
                          workspace=workspace, z_min=section.z_min * scale, posture=options.posture,
                          rdw_other=None if unit["rdw_other"] is None else unit["rdw_other"].scaled(scale),
                          branch=unit["branch"], aspects=unit["aspects"])
        check_invariants(result, unit_workspace)
    return result


def _warm_up() -> tuple:
    """The steps of the background load of the compiled kernels (:func:`orthorobots.engine.analysis`): a small
    analysis of a general design under both posture rules calls every kernel that an analysis calls."""
    options = AnalysisOptions(resolution=MIN_RESOLUTION, backend="closed-form", both_postures=True)
    return (functools.partial(analyze, Design(d2=0.5, d3=0.4, r2=0.3, r3=0.2, d4=1.0), options=options),)
