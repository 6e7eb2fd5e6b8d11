"""Workspace topology of any orthogonal 3R manipulator: cusps, nodes, IK-solution regions, voids, connectivity.

All five lengths are free.  The pieces, each a pure function of arrays:

cusps
    Points of the half-section where the IK has a triple root.  On a singular curve of joint space the planar
    Jacobian ``Jp = d(rho, z) / d(theta2, theta3)`` has rank one; the image curve has a cusp where the tangent of the
    singular curve (perpendicular to ``grad det J``) lies in the kernel of ``Jp``, i.e. where the image velocity
    ``v = Jp t`` vanishes and reverses.  Along every traced branch the sign of ``v_i . v_{i+1}`` is checked (the
    tangent is oriented along the traversal), and each reversal is refined by bisection on ``v(q) . v_i`` with the
    midpoints projected back onto ``det J = 0`` by Newton steps.
node
    A transversal self-intersection of the image curves (two different branches, or non-neighbouring parts of one
    branch) in the interior of the section: away from the z axis and from the cusps.  Found as segment
    intersections of the image polylines (candidate pairs from a KD-tree on segment midpoints).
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

The half-section is symmetric about ``z = 0``, so cusps and nodes come in symmetric pairs or lie on ``z = 0``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from scipy.ndimage import label
from scipy.spatial import cKDTree

from orthorobots.analysis.section import HalfSection, half_section, json_area
from orthorobots.analysis.singular import SingularCurves, det_gradient, project_onto_singular, singular_curves
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot._checks import as_design
from orthorobots.robot.design import Design
from orthorobots.robot.ik import section_ik, theta3_polynomial
from orthorobots.robot.kinematics import det_jacobian, planar_jacobian, planar_position

__all__ = ["FOUR_SOLUTION_TOL", "MIN_CELLS", "PROBE", "Topology", "classify", "find_cusps", "find_nodes",
           "format_topology", "is_triple_root", "planar_velocity"]

#: Largest 2-solution area, relative to the workspace area, still called "fully 4-solution" (grid nodes next to a
#: fold may be counted on either side).
FOUR_SOLUTION_TOL = 2e-3
#: Radius of the probe circle of the t-connectivity check, relative to rho_max.
PROBE = 2e-3
#: Smallest connected component of a region, in grid cells, that counts (single nodes on a fold are noise).
MIN_CELLS = 4
_FD = 1e-6  # finite-difference step of grad det J (radians)


# -- pure array functions ------------------------------------------------------------------------------------------
def _grad_det(design: Design, t2, t3):
    return det_gradient(lambda a, b: det_jacobian(design, a, b), t2, t3, h=_FD)


def _project(design: Design, t2, t3, steps: int = 6):
    """Newton steps along ``grad det J`` onto ``det J = 0``."""
    return project_onto_singular(lambda a, b: det_jacobian(design, a, b), t2, t3, steps)


def planar_velocity(design: Design, t2, t3):
    """Image velocity ``v = Jp t`` of the singular curve: ``(vr, vz, t2dot, t3dot)`` for unit tangents
    ``t = (-dD/dtheta3, dD/dtheta2) / |grad D|`` (``D = det J``), not yet oriented."""
    g2, g3 = _grad_det(design, t2, t3)
    norm = np.hypot(g2, g3)
    norm = np.where(norm > 0, norm, 1.0)
    a, b = -g3 / norm, g2 / norm
    jac = planar_jacobian(design, t2, t3)
    x, y, _ = planar_position(design, t2, t3)
    rho = np.hypot(x, y)
    rho = np.where(rho > 0, rho, 1.0)
    drho2 = (x * jac[..., 0, 1] + y * jac[..., 1, 1]) / rho
    drho3 = (x * jac[..., 0, 2] + y * jac[..., 1, 2]) / rho
    vr = drho2 * a + drho3 * b
    vz = jac[..., 2, 1] * a + jac[..., 2, 2] * b
    return vr, vz, a, b


def _wrap(angle):
    return np.mod(angle + np.pi, 2 * np.pi) - np.pi


def _runs(curves: SingularCurves) -> list[np.ndarray]:
    """Index runs of the traced branches (each continuous by construction: see
    :class:`~orthorobots.analysis.singular.SingularCurves`), with at least three points."""
    runs = []
    for b in np.unique(curves.branch):
        idx = np.flatnonzero(curves.branch == b)
        if len(idx) > 2:
            runs.append(idx)
    return runs


def is_triple_root(design: Design, theta3: float, rho: float, z: float, tol: float = 1e-7) -> bool:
    """True when ``theta3`` is a root of multiplicity three of the IK polynomial of ``(rho, z)``.

    The polynomial is :func:`orthorobots.robot.ik.theta3_polynomial`; the test is ``f = f' = f'' = 0`` within ``tol`` of
    the size of its coefficients, with a non-zero third derivative.  With ``d2 = 0`` the polynomial has degree 1:
    no triple root.
    """
    if design.d2 == 0.0:
        return False
    a0, a1, b1, a2, b2 = theta3_polynomial(design, [rho], [z])[0]
    c, s, c2, s2 = np.cos(theta3), np.sin(theta3), np.cos(2 * theta3), np.sin(2 * theta3)
    f = [a0 + a1 * c + b1 * s + a2 * c2 + b2 * s2, -a1 * s + b1 * c - 2 * a2 * s2 + 2 * b2 * c2,
         -a1 * c - b1 * s - 4 * a2 * c2 - 4 * b2 * s2, a1 * s - b1 * c + 8 * a2 * s2 - 8 * b2 * c2]
    scale = max(abs(a0), abs(a1), abs(b1), abs(a2), abs(b2), 1e-300)
    return bool(max(abs(v) for v in f[:3]) <= tol * scale and abs(f[3]) > 1e3 * tol * scale)


def find_cusps(design: Design, curves: SingularCurves, tol: float = 1e-12) -> np.ndarray:
    """Cusps of the image of the singular curves: ``(k, 4)`` rows ``(theta2, theta3, rho, z)``.

    Only the branches traced from ``det J = A c2 + B s2 + C`` are searched; whole lines of singular configurations
    (``curves.line_branches``, non-generic designs) are not.  Every reversal kept is verified as a triple root of the
    IK polynomial (:func:`is_triple_root`).  Two kinds of reversal of the image are not
    cusps and are dropped: on the z axis (``rho`` is not differentiable there, the image is reflected) and where
    ``grad det J`` vanishes (two singular branches cross in joint space, so the tangent is not defined).
    """
    scale = max(design.length_scale, 1e-300)
    axis_tol = 1e-6 * scale
    flat_tol = 1e-6 * design.d4 * scale ** 2
    found = []
    for run in _runs(curves):
        if curves.branch[run[0]] in curves.line_branches:
            continue
        t2, t3 = curves.theta2[run], curves.theta3[run]
        vr, vz, a, b = planar_velocity(design, t2, t3)
        # Orient the tangent along the traversal (central differences of the wrapped path).
        path2 = np.unwrap(t2)
        path3 = np.unwrap(t3)
        step2, step3 = np.gradient(path2), np.gradient(path3)
        sign = np.sign(a * step2 + b * step3)
        sign[sign == 0] = 1.0
        vr, vz = vr * sign, vz * sign
        flips = np.flatnonzero(vr[:-1] * vr[1:] + vz[:-1] * vz[1:] < 0)
        for i in flips:
            lo = np.array([path2[i], path3[i]])
            hi = np.array([path2[i + 1], path3[i + 1]])
            ref = np.array([vr[i], vz[i]])
            direction = hi - lo
            for _ in range(60):
                if np.abs(hi - lo).max() < tol:
                    break
                mid = (lo + hi) / 2
                m2, m3 = _project(design, np.array([mid[0]]), np.array([mid[1]]))
                mr, mz, ma, mb = planar_velocity(design, m2, m3)
                s = 1.0 if ma[0] * direction[0] + mb[0] * direction[1] >= 0 else -1.0
                mid = np.array([m2[0], m3[0]])
                if s * (mr[0] * ref[0] + mz[0] * ref[1]) > 0:
                    lo = mid
                else:
                    hi = mid
            c2, c3 = _project(design, np.array([(lo[0] + hi[0]) / 2]), np.array([(lo[1] + hi[1]) / 2]))
            x, y, z = planar_position(design, c2, c3)
            g2, g3 = _grad_det(design, c2, c3)
            if np.hypot(x, y)[0] <= axis_tol or np.hypot(g2, g3)[0] <= flat_tol:
                continue
            if not is_triple_root(design, float(c3[0]), float(np.hypot(x, y)[0]), float(z[0])):
                continue  # a reversal of the traced image that is not a cusp
            found.append([float(_wrap(c2[0])), float(_wrap(c3[0])), float(np.hypot(x, y)[0]), float(z[0])])
    return _dedupe(np.array(found).reshape(-1, 4), 1e-7 * max(design.length_scale, 1.0), columns=(2, 3))


def _dedupe(rows: np.ndarray, tol: float, columns=(0, 1)) -> np.ndarray:
    keep: list[int] = []
    cols = list(columns)
    for i in range(len(rows)):
        if all(np.abs(rows[i, cols] - rows[j, cols]).max() > tol for j in keep):
            keep.append(i)
    return rows[keep]


def _segments(curves: SingularCurves, degenerate: float):
    """Segments of the image polylines: ``(start, end, piece id, index within piece)``; degenerate pieces dropped."""
    starts, ends, piece, index = [], [], [], []
    for k, run in enumerate(_runs(curves)):
        pts = curves.points[run]
        if np.ptp(pts, axis=0).max() <= degenerate:
            continue
        starts.append(pts[:-1])
        ends.append(pts[1:])
        piece.append(np.full(len(pts) - 1, k))
        index.append(np.arange(len(pts) - 1))
    if not starts:
        empty = np.empty((0, 2))
        return empty, empty, np.empty(0, int), np.empty(0, int)
    return np.concatenate(starts), np.concatenate(ends), np.concatenate(piece), np.concatenate(index)


def find_nodes(curves: SingularCurves, cusps: np.ndarray, rho_max: float, min_sine: float = 0.05) -> np.ndarray:
    """Transversal crossings of the image curves, away from the z axis and the cusps: ``(k, 2)`` rows ``(rho, z)``.

    Two segments count when they belong to different traced pieces, or to one piece more than two segments apart,
    and cross at an angle whose sine exceeds ``min_sine`` (overlapping images of two branches are not nodes).
    """
    away = 20 * max(curves.spacing, 1e-6 * rho_max)
    p, q, piece, index = _segments(curves, degenerate=away)
    if len(p) < 2:
        return np.empty((0, 2))
    mid = (p + q) / 2
    reach_len = float(np.hypot(*(q - p).T).max())
    pairs = cKDTree(mid).query_pairs(r=reach_len, output_type="ndarray")
    if not len(pairs):
        return np.empty((0, 2))
    i, j = pairs[:, 0], pairs[:, 1]
    distinct = (piece[i] != piece[j]) | (np.abs(index[i] - index[j]) > 2)
    i, j = i[distinct], j[distinct]
    r, s = q[i] - p[i], q[j] - p[j]
    denom = r[:, 0] * s[:, 1] - r[:, 1] * s[:, 0]
    w = p[j] - p[i]
    safe = np.where(denom != 0, denom, 1.0)
    t = (w[:, 0] * s[:, 1] - w[:, 1] * s[:, 0]) / safe
    u = (w[:, 0] * r[:, 1] - w[:, 1] * r[:, 0]) / safe
    sine = np.abs(denom) / np.maximum(np.hypot(*r.T) * np.hypot(*s.T), 1e-300)
    hit = (denom != 0) & (t >= 0) & (t < 1) & (u >= 0) & (u < 1) & (sine > min_sine)
    points = p[i[hit]] + t[hit, None] * r[hit]
    points = points[points[:, 0] > away]
    if len(cusps) and len(points):
        near = cKDTree(cusps[:, 2:4]).query(points, k=1)[0]
        points = points[near > away]
    order = np.lexsort((points[:, 1], points[:, 0]))
    return _dedupe(points[order], away / 2)


def _interior_singular(design: Design, curves: SingularCurves, rho_max: float) -> np.ndarray:
    """Singular points (not on degenerate pieces, away from the axis) with 4 IK solutions all around them."""
    radius = PROBE * rho_max
    chosen = []
    for run in _runs(curves):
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


def classify(design: Design, resolution: int = 128) -> Topology:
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
    if not (isinstance(resolution, int) and not isinstance(resolution, bool) and 16 <= resolution <= 4096):
        raise InvalidParameter("resolution", resolution, "an integer from 16 to 4096")
    design = as_design(design)
    # Computed on the normalised design (lengths over their sum, as the analysis), scaled back for output.
    scale = design.length_scale
    unit = design.scaled(1.0 / scale)
    section = half_section(DHWorkspace(unit, "closed-form"), resolution)
    curves = singular_curves(unit, 2e-3 * section.rho_max)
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
