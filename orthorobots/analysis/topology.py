"""Workspace topology of any orthogonal 3R manipulator: cusps, nodes, IK-solution regions, voids, connectivity.

All five lengths are free.  The cusps and nodes of the singular curves' image are found by
:mod:`orthorobots.analysis.singular_points`; this module adds, each a pure function of arrays:

regions, voids
    Connected components of the 0-, 2- and 4-solution nodes of the section grid.  A void is a component of the
    0-solution region that touches neither the outer border of the grid box nor, in 3D, the outside: the grid is
    padded with 0-solution cells on the top, bottom and right (the left edge is the z axis, across which the section
    continues by mirror symmetry), and components not connected to the padding are voids; a void is ``"toroidal"``
    when it does not touch the z axis (a hole of the half-section) and ``"axial"`` when it does (a revolved hole
    around the axis, such as the unreachable inner ball of a spherical shell).
well-connected
    ``fully_4_solution`` (the 2-solution area is below ``FOUR_SOLUTION_TOL`` of the workspace area), no toroidal void
    and ``t_connected``: no singular *curve* inside the 4-solution region.  A singular point is inside when exact
    closed-form IK counts at eight points on a small circle around it (radius ``PROBE`` times ``rho_max``, mirrored at
    the axis) are all 4; points near the z axis, and branches whose whole image is a single point (a line of
    singular configurations that maps to one point, e.g. ``c3 = 0`` of type E) do not count, since a point cannot
    separate a region.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import label

from orthorobots.analysis.section import MAX_RESOLUTION, MIN_RESOLUTION, HalfSection, half_section, json_area
from orthorobots.analysis.singular import SingularCurves, singular_curves
from orthorobots.analysis.singular_points import find_cusps, find_nodes, runs
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot._checks import as_design
from orthorobots.robot.design import Design
from orthorobots.robot.ik import section_ik

__all__ = ["CLASSIFY_RESOLUTION", "CURVE_SPACING", "FOUR_SOLUTION_TOL", "MIN_CELLS", "PROBE", "Topology", "classify",
           "format_topology"]

#: Largest 2-solution area, relative to the workspace area, still called "fully 4-solution" (grid nodes next to a
#: fold may be counted on either side).
FOUR_SOLUTION_TOL = 2e-3
#: Radius of the probe circle of the t-connectivity check, relative to rho_max.
PROBE = 2e-3
#: Smallest connected component of a region, in grid cells, that counts (single nodes on a fold are noise).
MIN_CELLS = 4
#: Grid steps across the reach of :func:`classify`'s section (finer than an analysis': voids and regions).
CLASSIFY_RESOLUTION = 128
#: Spacing of the traced singular curves, relative to rho_max.
CURVE_SPACING = 2e-3


def _interior_singular(design: Design, curves: SingularCurves, rho_max: float) -> np.ndarray:
    """Singular points (not on degenerate pieces, away from the axis) with 4 IK solutions all around them."""
    radius = PROBE * rho_max
    chosen = []
    for run in runs(curves):
        pts = curves.points[run]
        if np.ptp(pts, axis=0).max() <= 10 * radius:
            continue
        chosen.append(pts)
    if not chosen:
        return np.empty((0, 2))
    pts = np.concatenate(chosen)
    pts = pts[pts[:, 0] > 3 * radius]
    angles = np.arange(8) * np.pi / 4
    probe_r = np.abs(pts[:, 0, None] + radius * np.cos(angles))
    probe_z = pts[:, 1, None] + radius * np.sin(angles)
    _, _, count = section_ik(design, probe_r.ravel(), probe_z.ravel())
    inside = (count.reshape(probe_r.shape) == 4).all(axis=1)
    return pts[inside]


def _regions(section: HalfSection) -> tuple[dict, list[dict]]:
    cell = section.spacing ** 2
    regions = {}
    for n in (0, 2, 4):
        labels, k = label(section.count == n)
        sizes = np.bincount(labels.ravel(), minlength=k + 1)[1:]
        regions[str(n)] = {"area": float((section.count == n).sum() * cell),
                           "components": int((sizes >= MIN_CELLS).sum())}
    other = sorted(set(np.unique(section.count).tolist()) - {0, 2, 4})
    for n in other:
        regions[str(n)] = {"area": float((section.count == n).sum() * cell), "components": None}
    # Voids: 0-solution components not connected to the padding (top, bottom and right; the left edge is the axis).
    empty = np.pad(section.count == 0, ((1, 1), (0, 1)), constant_values=True)
    labels, k = label(empty)
    outside = set(np.unique(np.concatenate([labels[0], labels[-1], labels[:, -1]])).tolist()) - {0}
    voids = []
    for v in range(1, k + 1):
        if v in outside:
            continue
        rows, cols = np.nonzero(labels == v)
        if len(rows) < MIN_CELLS:
            continue
        rows = rows - 1
        voids.append({
            "area": float(len(rows) * cell),
            "kind": "axial" if cols.min() == 0 else "toroidal",
            "rho": [float(section.rho[cols.min()]), float(section.rho[cols.max()])],
            "z": [float(section.z[rows.min()]), float(section.z[rows.max()])],
        })
    return regions, voids


# -- the result ----------------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class Topology:
    """Result of :func:`classify`.

    Attributes
    ----------
    design : Design
    resolution : int
        Grid steps across the reach of the section used for regions and voids.
    rho_max, z_max : float
    cusps : numpy.ndarray, shape (k, 4)
        ``(theta2, theta3, rho, z)`` of every cusp of the half-section.
    nodes : numpy.ndarray, shape (m, 2)
        ``(rho, z)`` of every node.
    regions : dict
        ``{"0": {"area", "components"}, "2": ..., "4": ...}`` from the section grid (the 0 region over the whole grid
        box ``[0, rho_max] x [-z_max, z_max]``); components of fewer than :data:`MIN_CELLS` nodes are not counted.
    voids : list of dict
        ``{"area", "kind", "rho", "z"}`` of every void (``kind`` ``"axial"`` or ``"toroidal"``).
    interior_singular : numpy.ndarray, shape (p, 2)
        Singular points found inside the 4-solution region (empty when t-connected).
    section : HalfSection
    singular : SingularCurves
    """

    design: Design
    resolution: int
    rho_max: float
    z_max: float
    cusps: np.ndarray
    nodes: np.ndarray
    regions: dict
    voids: list
    interior_singular: np.ndarray
    section: HalfSection = field(repr=False)
    singular: SingularCurves = field(repr=False)

    @property
    def workspace_area(self) -> float:
        """Area of the half-section with at least one IK solution (``inf`` only beyond the float range)."""
        return self.workspace_ratio * self.rho_max * self.rho_max

    @property
    def workspace_ratio(self) -> float:
        """:attr:`workspace_area` over ``rho_max ** 2`` (unit-free)."""
        return float((self.section.count > 0).sum()) * (self.section.spacing / self.rho_max) ** 2

    @property
    def two_solution_ratio(self) -> float:
        """Area with exactly 2 solutions over the workspace area."""
        return float((self.section.count == 2).sum()) / max(float((self.section.count > 0).sum()), 1.0)

    @property
    def fully_4_solution(self) -> bool:
        """The 2-solution area is negligible (below :data:`FOUR_SOLUTION_TOL` of the workspace area)."""
        return self.two_solution_ratio <= FOUR_SOLUTION_TOL

    @property
    def toroidal_voids(self) -> int:
        return sum(1 for v in self.voids if v["kind"] == "toroidal")

    @property
    def t_connected(self) -> bool:
        """No singular curve crosses the inside of the 4-solution region."""
        return len(self.interior_singular) == 0

    @property
    def well_connected(self) -> bool:
        """Fully 4-solution, no toroidal void and t-connected."""
        return self.fully_4_solution and self.toroidal_voids == 0 and self.t_connected

    @property
    def cuspidal(self) -> bool:
        return len(self.cusps) > 0

    def to_dict(self) -> dict:
        """JSON-ready summary."""
        return {
            "design": self.design.as_dict(),
            "family": self.design.family,
            "type": self.design.type,
            "classification": self.design.describe_type(),
            "resolution": self.resolution,
            "rho_max": self.rho_max,
            "z_max": self.z_max,
            "cuspidal": self.cuspidal,
            "cusps": len(self.cusps),
            "cusp_points": [[float(r), float(z)] for r, z in self.cusps[:, 2:4]],
            "nodes": len(self.nodes),
            "node_points": [[float(r), float(z)] for r, z in self.nodes],
            "regions": {n: {**v, "area": json_area(v["area"])} for n, v in self.regions.items()},
            "region_area_ratios": {str(n): v for n, v in self.section.area_ratios().items()},
            "workspace_area": json_area(self.workspace_area),
            "workspace_ratio": self.workspace_ratio,
            "two_solution_ratio": self.two_solution_ratio,
            "voids": [{**v, "area": json_area(v["area"])} for v in self.voids],
            "fully_4_solution": self.fully_4_solution,
            "t_connected": self.t_connected,
            "interior_singular_points": len(self.interior_singular),
            "well_connected": self.well_connected,
        }


def classify(design: Design, resolution: int = CLASSIFY_RESOLUTION) -> Topology:
    """The workspace topology of ``design`` (see the module notes for every criterion).

    Parameters
    ----------
    design : Design
    resolution : int
        Grid steps across the reach for the IK-solution regions and voids (16 to 4096).

    Returns
    -------
    Topology

    Examples
    --------
    >>> from orthorobots import preset
    >>> t = classify(preset("fig4-C"), resolution=32)
    >>> t.cuspidal, len(t.nodes), t.fully_4_solution
    (False, 0, True)
    """
    if not (isinstance(resolution, int) and not isinstance(resolution, bool)
            and MIN_RESOLUTION <= resolution <= MAX_RESOLUTION):
        raise InvalidParameter("resolution", resolution, f"an integer from {MIN_RESOLUTION} to {MAX_RESOLUTION}")
    design = as_design(design)
    # Computed on the normalised design (lengths over their sum, as the analysis), scaled back for output.
    scale = design.length_scale
    unit = design.scaled(1.0 / scale)
    section = half_section(DHWorkspace(unit, "closed-form"), resolution)
    curves = singular_curves(unit, CURVE_SPACING * section.rho_max)
    cusps = find_cusps(unit, curves)
    nodes = find_nodes(curves, cusps, section.rho_max)
    regions, voids = _regions(section)
    interior = _interior_singular(unit, curves, section.rho_max)
    for v in [*regions.values(), *voids]:
        v["area"] = v["area"] * scale * scale  # inf only when the true area exceeds the float range
    for v in voids:
        v["rho"], v["z"] = [x * scale for x in v["rho"]], [x * scale for x in v["z"]]
    cusps[:, 2:4] *= scale
    return Topology(design=design, resolution=resolution, rho_max=section.rho_max * scale,
                    z_max=section.z_max * scale, cusps=cusps, nodes=nodes * scale, regions=regions, voids=voids,
                    interior_singular=interior * scale, section=section.scaled(scale, design),
                    singular=curves.scaled(scale))


def format_topology(topology: Topology) -> str:
    """The readable table ``orthorobots classify`` prints (the same numbers as ``to_dict``)."""
    d = topology.to_dict()

    def points(rows):
        return "  ".join(f"({r:.4f}, {z:.4f})" for r, z in rows) or "-"

    regions = "  ".join(f"{n}: {v['area']:.4g}" + (f" ({v['components']} part{'s' if v['components'] != 1 else ''})"
                                                   if v["components"] is not None else "")
                        for n, v in topology.regions.items())
    voids = "  ".join(f"{v['kind']} area {v['area']:.4g}" for v in topology.voids) or "none"
    rows = [
        ("design", "  ".join(f"{k}={v:g}" for k, v in d["design"].items())),
        ("classification", d["classification"]),
        ("cuspidal", f"{'yes' if d['cuspidal'] else 'no'} ({d['cusps']} cusps)"),
        ("cusps (rho, z)", points(d["cusp_points"])),
        ("nodes (rho, z)", f"{d['nodes']}: " + points(d["node_points"])),
        ("areas by IK solutions", regions),
        ("2-solution share", f"{d['two_solution_ratio']:.4f}"),
        ("voids", voids),
        ("fully 4-solution", "yes" if d["fully_4_solution"] else "no"),
        ("t-connected", "yes" if d["t_connected"] else f"no ({d['interior_singular_points']} singular points inside)"),
        ("well-connected", "yes" if d["well_connected"] else "no"),
    ]
    width = max(len(k) for k, _ in rows)
    return "\n".join(f"{k:<{width}}  {v}" for k, v in rows)
