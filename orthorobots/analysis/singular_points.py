"""Special points of the image of the singular curves in the half-section: cusps and nodes.

cusps
    Points of the half-section where the IK has a triple root.  On a singular curve of joint space the planar
    Jacobian ``Jp = d(rho, z) / d(theta2, theta3)`` has rank one; the image curve has a cusp where the tangent of the
    singular curve (perpendicular to ``grad det J``) lies in the kernel of ``Jp``, i.e. where the image velocity
    ``v = Jp t`` vanishes and reverses.  Along every traced branch the sign of ``v_i . v_{i+1}`` is checked (the
    tangent is oriented along the traversal), and each reversal is refined by bisection on ``v(q) . v_i`` with the
    midpoints projected back onto ``det J = 0`` by Newton steps.
nodes
    Transversal self-intersections of the image curves (two different branches, or non-neighbouring parts of one
    branch) in the interior of the section: away from the z axis and from the cusps.  Found as segment
    intersections of the image polylines (candidate pairs from a KD-tree on segment midpoints).

The half-section is symmetric about ``z = 0``, so cusps and nodes come in symmetric pairs or lie on ``z = 0``.
:func:`orthorobots.analysis.topology.classify` reports them with the regions and voids.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

from orthorobots._tolerances import TINY
from orthorobots.analysis.singular import SingularCurves, det_gradient, project_onto_singular
from orthorobots.robot._rows import wrap_angle
from orthorobots.robot.design import Design
from orthorobots.robot.ik import theta3_polynomial
from orthorobots.robot.kinematics import det_jacobian, planar_jacobian, planar_position

__all__ = ["CUSP_TOL", "TRIPLE_ROOT_TOL", "find_cusps", "find_nodes", "is_triple_root", "planar_velocity", "runs"]

#: Bisection of a cusp stops when its bracket in ``(theta2, theta3)`` is narrower than this (radians).
CUSP_TOL = 1e-12
#: ``f = f' = f'' = 0`` within this fraction of the coefficients' size: a triple root of the IK polynomial.
TRIPLE_ROOT_TOL = 1e-7
_FD = 1e-6  # finite-difference step of grad det J (radians)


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


def runs(curves: SingularCurves) -> list[np.ndarray]:
    """Index runs of the traced branches (each continuous by construction: see
    :class:`~orthorobots.analysis.singular.SingularCurves`), with at least three points."""
    runs = []
    for b in np.unique(curves.branch):
        idx = np.flatnonzero(curves.branch == b)
        if len(idx) > 2:
            runs.append(idx)
    return runs


def is_triple_root(design: Design, theta3: float, rho: float, z: float, tol: float = TRIPLE_ROOT_TOL) -> bool:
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
    scale = max(abs(a0), abs(a1), abs(b1), abs(a2), abs(b2), TINY)
    return bool(max(abs(v) for v in f[:3]) <= tol * scale and abs(f[3]) > 1e3 * tol * scale)


def find_cusps(design: Design, curves: SingularCurves, tol: float = CUSP_TOL) -> np.ndarray:
    """Cusps of the image of the singular curves: ``(k, 4)`` rows ``(theta2, theta3, rho, z)``.

    Only the branches traced from ``det J = A c2 + B s2 + C`` are searched; whole lines of singular configurations
    (``curves.line_branches``, non-generic designs) are not.  Every reversal kept is verified as a triple root of the
    IK polynomial (:func:`is_triple_root`).  Two kinds of reversal of the image are not
    cusps and are dropped: on the z axis (``rho`` is not differentiable there, the image is reflected) and where
    ``grad det J`` vanishes (two singular branches cross in joint space, so the tangent is not defined).
    """
    scale = max(design.length_scale, TINY)
    axis_tol = 1e-6 * scale
    flat_tol = 1e-6 * design.d4 * scale ** 2
    found = []
    for run in runs(curves):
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
            found.append([float(wrap_angle(c2[0])), float(wrap_angle(c3[0])), float(np.hypot(x, y)[0]), float(z[0])])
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
    for k, run in enumerate(runs(curves)):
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
    sine = np.abs(denom) / np.maximum(np.hypot(*r.T) * np.hypot(*s.T), TINY)
    hit = (denom != 0) & (t >= 0) & (t < 1) & (u >= 0) & (u < 1) & (sine > min_sine)
    points = p[i[hit]] + t[hit, None] * r[hit]
    points = points[points[:, 0] > away]
    if len(cusps) and len(points):
        near = cKDTree(cusps[:, 2:4]).query(points, k=1)[0]
        points = points[near > away]
    order = np.lexsort((points[:, 1], points[:, 0]))
    return _dedupe(points[order], away / 2)
