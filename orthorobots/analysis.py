"""One analysis of one design: half-section, singular curves, regular workspace, RDW and eta.

:func:`analyze` is the single entry point; :class:`Analysis` is the one result object whose numbers the CLI, the
sweeps and the report print.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .design import Design
from .exceptions import InvalidParameter
from .kinematics import BACKENDS, Kinematics, make_kinematics
from .rdw import EMPTY, METHODS, rdw_global, rdw_paper, regular_global, regular_paper, z_axis_segment
from .section import HalfSection, half_section, point_conditioning
from .singular import SingularCurves, singular_curves
from .squares import Obstacles, Square

__all__ = ["DEFAULT_KMIN", "DEFAULT_RESOLUTION", "Analysis", "SquareRatios", "analyze", "check_options"]

DEFAULT_KMIN = 0.25
DEFAULT_RESOLUTION = 64
DEFAULT_SCAN = 100
#: Margin in k^-1 kept by the conservative polish of the global RDW (every certified point has k^-1 > kmin).
POLISH_MARGIN = 1e-4


def check_options(kmin: float, method: str, resolution: int, backend: str, scan: int = DEFAULT_SCAN) -> None:
    """Raise :class:`InvalidParameter` for any option outside what :func:`analyze` accepts."""
    if not (isinstance(kmin, (int, float)) and math.isfinite(kmin) and 0.0 < kmin < 1.0):
        raise InvalidParameter("kmin", kmin, "a number with 0 < kmin < 1")
    if method not in METHODS:
        raise InvalidParameter("method", method, f"one of {', '.join(METHODS)}")
    if not (isinstance(resolution, int) and 16 <= resolution <= 4096):
        raise InvalidParameter("resolution", resolution, "an integer from 16 to 4096")
    if backend not in BACKENDS:
        raise InvalidParameter("backend", backend, f"one of {', '.join(BACKENDS)}")
    if not (isinstance(scan, int) and 4 <= scan <= 2000):
        raise InvalidParameter("scan", scan, "an integer from 4 to 2000")


class SquareRatios:
    """eta and the regular ratio of any result with ``regular``, ``rdw`` and ``rho_max``."""

    regular: Square
    rdw: Square
    rho_max: float

    @property
    def eta(self) -> float:
        """The paper's index ``a_RDW / rho_max`` (eq. 4)."""
        return self.rdw.edge / self.rho_max

    @property
    def regular_ratio(self) -> float:
        """``a_regular / rho_max``: the same ratio for the singularity-free square."""
        return self.regular.edge / self.rho_max


@dataclass(frozen=True)
class Analysis(SquareRatios):
    """Result of :func:`analyze`.

    Attributes
    ----------
    design : Design
    kmin : float
        Bound on the conditioning index ``k^-1`` inside the RDW.
    method : str
        ``"global"`` or ``"paper"``.
    backend : str
        Source of the Jacobians.
    resolution : int
        Grid steps across the reach.
    rho_max, z_max : float
        Reach.
    regular : Square
        Largest singularity-free square of the half-section (the regular workspace section).
    rdw : Square
        Largest square inside which every point has ``k^-1 > kmin`` (the RDW section); edge 0 when empty.
    m0 : tuple of float
        The paper's initial centre M0 (Step 1).
    tolerance : float
        Stated accuracy of the squares' half-edges (length units), see :mod:`orthorobots.rdw`.
    section : HalfSection
    singular : SingularCurves
    """

    design: Design
    kmin: float
    method: str
    backend: str
    resolution: int
    rho_max: float
    z_max: float
    regular: Square
    rdw: Square
    m0: tuple[float, float]
    tolerance: float
    section: HalfSection = field(repr=False)
    singular: SingularCurves = field(repr=False)

    @property
    def kinv_spread(self) -> float:
        """Largest difference of ``k^-1`` between the IK solutions of one point over the section grid."""
        return float(self.section.kinv_spread.max())

    def to_dict(self) -> dict:
        """JSON-ready summary: the keys the CLI's ``--json`` promises, and a few more."""
        areas = self.section.areas()
        return {
            "design": self.design.as_dict(),
            "family": self.design.family,
            "type": self.design.type,
            "classification": self.design.describe_type(),
            "kmin": self.kmin,
            "method": self.method,
            "backend": self.backend,
            "resolution": self.resolution,
            "rho_max": self.rho_max,
            "z_max": self.z_max,
            "m0": list(self.m0) if np.isfinite(self.m0[0]) else None,
            "regular": self.regular.summary(self.rho_max),
            "rdw": self.rdw.summary(self.rho_max),
            "eta": float(self.eta),
            "regular_ratio": float(self.regular_ratio),
            "tolerance": self.tolerance,
            "ik_region_areas": {str(k): v for k, v in areas.items()},
            "kinv_spread_over_solutions": self.kinv_spread,
        }


def _polish_rdw(kinematics: Kinematics, square: Square, kmin: float, singular_free: float) -> Square:
    """Shrink the global RDW until exact IK evaluations on its boundary and inside all exceed ``kmin + margin``.

    The search works on interpolated level curves; this makes the reported square conservative with respect to
    the true conditioning field.
    """
    if square.edge <= 0:
        return square
    center = np.asarray(square.center)

    def ok(half: float) -> bool:
        probe = Square(center=square.center, edge=2 * half)
        pts = np.concatenate([probe.perimeter(97), probe.samples(9)])
        return bool(np.all(point_conditioning(kinematics, pts[:, 0], pts[:, 1]).best > kmin + POLISH_MARGIN))

    hi = min(square.half, singular_free)
    if ok(hi):
        return Square(center=square.center, edge=2 * hi)
    lo = 0.998 * hi  # the interpolated level curve is close to the true one: start the bisection close
    while not ok(lo):
        hi, lo = lo, lo / 2
        if lo < 1e-9 * max(abs(center).max(), 1.0):
            return EMPTY
    while hi - lo > 1e-5 * hi:
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return Square(center=square.center, edge=2 * lo)


def _conservative(square: Square, singular: SingularCurves) -> Square:
    """Shrink a singularity-free square by the spacing of the singular points: the distance to a point cloud may
    exceed the distance to the curve through it by half the spacing on each side."""
    if square.edge <= 0:
        return square
    return Square(center=square.center, edge=max(square.edge - singular.spacing, 0.0))


def analyze(design: Design, kmin: float = DEFAULT_KMIN, method: str = "global",
            resolution: int = DEFAULT_RESOLUTION, backend: str = "pinocchio", scan: int = DEFAULT_SCAN) -> Analysis:
    """Compute the half-section, singular curves, regular workspace, RDW and eta of ``design``.

    Parameters
    ----------
    design : Design
    kmin : float
        Bound on ``k^-1`` (0 < kmin < 1); the paper uses 0.25.
    method : {"global", "paper"}
        See :mod:`orthorobots.rdw`.
    resolution : int
        Grid steps across the reach for the half-section (default 64; see the convergence study).
    backend : {"pinocchio", "closed-form"}
        Source of the Jacobians (identical to 1e-10; the closed form is faster).
    scan : int
        Scan steps across the regular square for the paper's Steps 4-5.

    Returns
    -------
    Analysis

    Examples
    --------
    >>> from orthorobots import preset
    >>> result = analyze(preset("fig4-C"))
    >>> round(result.rho_max, 6), result.m0
    (2.5, (1.5, 0.0))
    """
    check_options(kmin, method, resolution, backend, scan)
    kinematics = make_kinematics(design, backend)
    section = half_section(kinematics, resolution)
    spacing = min(5e-4 * section.rho_max, section.spacing / 4)
    singular = singular_curves(design, spacing)
    tol = 1e-4 * section.rho_max
    a, b = z_axis_segment(section, singular)
    m0 = ((a + b) / 2, 0.0)
    if method == "global":
        sing = Obstacles(singular.points)
        regular = _conservative(regular_global(section, singular, tol), singular)
        rdw = rdw_global(section, singular, kmin, tol)
        if rdw.edge > 0:
            free = float(sing.distance(np.asarray(rdw.center)[None])[0]) - singular.spacing / 2
            rdw = _polish_rdw(kinematics, rdw, kmin, free)
        tolerance = float(tol + singular.spacing)
    else:
        regular, m0 = regular_paper(section, singular, tol)
        regular = _conservative(regular, singular)
        rdw = rdw_paper(kinematics, regular, kmin, scan)
        tolerance = float(regular.edge / scan) if regular.edge > 0 else 0.0
    return Analysis(design=design, kmin=float(kmin), method=method, backend=backend, resolution=resolution,
                    rho_max=section.rho_max, z_max=section.z_max, regular=regular, rdw=rdw,
                    m0=(float(m0[0]), float(m0[1])), tolerance=tolerance, section=section, singular=singular)
