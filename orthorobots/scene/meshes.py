"""Pure geometry of the 3D scene (no meshcat): the workspace boundary, revolved surfaces, rings, the cut-away, the
section plane and a grid in length units.

Every surface of the scene is a curve or a square of the half-section ``(rho, z)`` revolved about the first joint
axis (the world z axis). The same quarter of azimuths, :data:`CUTAWAY` (from the plane of the motion, azimuth 0, to
azimuth 90 degrees), is left out of every revolved surface of every design, layer by layer (:data:`LAYER_STEP`), so
that the rings' square cross-sections and the inside of the envelope are visible and the plane of the motion is in
the open. Arrays in, arrays out; :mod:`orthorobots.scene.scene` turns them into meshcat objects.
"""

from __future__ import annotations

import math

import contourpy
import numpy as np

from orthorobots.analysis.section import HalfSection
from orthorobots.analysis.squares import Square
from orthorobots.exceptions import InvalidParameter, OrthorobotsError
from orthorobots.robot.ik import section_ik

__all__ = [
    "AZIMUTH_STEPS",
    "CUTAWAY",
    "LAYER_STEP",
    "grid_segments",
    "in_plane",
    "nice_step",
    "revolve_curve",
    "ring_mesh",
    "square_outline",
    "workspace_boundary",
]

#: Azimuth steps of a full revolution.
AZIMUTH_STEPS = 96
#: The azimuth range (radians) left out of every revolved surface: a quarter, from the plane of the motion on.
CUTAWAY = (0.0, math.pi / 2)
#: Extra angle (radians) by which each outer layer (regular ring, then envelope) is cut back beyond the inner one, so
#: that their cut faces are not coplanar.
LAYER_STEP = math.radians(6.0)
#: A revolution this close to a full turn (radians) is closed.
FULL_TURN_TOL = 1e-12


def _simplify(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker simplification of an open polyline (end points kept)."""
    keep = np.zeros(len(points), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        ab = b - a
        norm = float(np.hypot(*ab))
        rel = points[i + 1:j] - a
        dist = np.abs(ab[0] * rel[:, 1] - ab[1] * rel[:, 0]) / norm if norm > 0 else np.hypot(rel[:, 0], rel[:, 1])
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return points[keep]


def _sphere_boundary(radius: float, n: int = 65) -> np.ndarray:
    """Half-section of a sphere about the origin: the half circle ``rho = R cos t, z = R sin t``, counter-clockwise."""
    t = np.linspace(-np.pi / 2, np.pi / 2, n)
    return np.column_stack([radius * np.cos(t), radius * np.sin(t)])


def workspace_boundary(section: HalfSection, refine: int = 4) -> np.ndarray:
    """Outer boundary of the half-section: the contour of ``count > 0``, the closed curve of largest area.

    The number of IK solutions is sampled again (closed-form IK, cheap) on a grid ``refine`` times finer than the
    section's, padded with one row of unreachable nodes on every side so that every contour is closed; the
    contour's marching-squares zigzag is smoothed out over a few fine steps and the curve simplified to within a
    fifth of a fine step. Points that fall on the padding beyond the first axis are clipped to ``rho = 0``.

    An always-singular design (``d2 = d3 = r2 = 0``) reaches only the sphere of radius ``sqrt(r3^2 + d4^2)``, a
    surface with no interior: its boundary is that half circle, exactly.

    Parameters
    ----------
    section : HalfSection
    refine : int
        Refinement of the section's grid (1 uses ``section.count`` as it is).

    Returns
    -------
    numpy.ndarray, shape (m, 2)
        ``(rho, z)`` of the curve, counter-clockwise, not repeating its first point (the half circle of an
        always-singular design is open: its two ends lie on the axis).

    Raises
    ------
    OrthorobotsError
        If no node of the section is reachable (and the design is not always singular).
    """
    design = section.design
    if design.always_singular:
        return _sphere_boundary(math.hypot(design.r3, design.d4))
    h = section.spacing / refine
    if refine == 1:
        rho, z, count = section.rho, section.z, section.count
    else:
        rho = np.linspace(section.rho[0], section.rho[-1], (len(section.rho) - 1) * refine + 1)
        z = np.linspace(section.z[0], section.z[-1], (len(section.z) - 1) * refine + 1)
        rr, zz = np.meshgrid(rho, z)
        count = section_ik(design, rr.ravel(), zz.ravel())[2].reshape(rr.shape)
    rho = np.concatenate([[rho[0] - h], rho, [rho[-1] + h]])
    z = np.concatenate([[z[0] - h], z, [z[-1] + h]])
    mask = np.zeros((len(z), len(rho)))
    mask[1:-1, 1:-1] = count > 0
    lines = contourpy.contour_generator(rho, z, mask, line_type=contourpy.LineType.Separate).lines(0.5)
    best, best_area = None, 0.0
    for line in lines:
        if len(line) < 4 or not np.allclose(line[0], line[-1]):
            continue
        x, y = line[:-1, 0], line[:-1, 1]
        area = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        if abs(area) > abs(best_area):
            best, best_area = line, area
    if best is None:
        raise OrthorobotsError(f"the half-section of {design} has no reachable node at this resolution: "
                               "nothing to draw")
    if best_area < 0:
        best = best[::-1]
    # Marching squares on a 0/1 field zigzags by up to half a step: resample evenly, smooth over a few steps,
    # then drop the points a straight segment represents to within a fifth of a step.
    seg = np.hypot(*np.diff(best, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(arc[-1] / h), 8)
    s = np.linspace(0.0, arc[-1], n, endpoint=False)
    curve = np.column_stack([np.interp(s, arc, best[:, 0]), np.interp(s, arc, best[:, 1])])
    kernel = np.exp(-0.5 * (np.arange(-4, 5) / 1.5) ** 2)
    kernel /= kernel.sum()
    padded = np.concatenate([curve[-4:], curve, curve[:4]])
    curve = np.column_stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)])
    curve[:, 0] = np.maximum(curve[:, 0], 0.0)
    far = int(np.argmax(np.hypot(*(curve - curve[0]).T)))
    closed = np.concatenate([curve, curve[:1]])
    return np.concatenate([_simplify(closed[:far + 1], 0.2 * h)[:-1], _simplify(closed[far:], 0.2 * h)[:-1]])


def _azimuths(start: float, stop: float, steps: int) -> tuple[np.ndarray, bool]:
    """Azimuths of a revolution from ``start`` to ``stop`` and whether it is a full (closed) turn."""
    if stop - start >= 2 * np.pi - FULL_TURN_TOL:
        return start + np.arange(steps) * (2 * np.pi / steps), True
    n = max(math.ceil(steps * (stop - start) / (2 * np.pi)), 2) + 1
    return np.linspace(start, stop, n), False


def revolve_curve(curve, start: float = 0.0, stop: float = 2 * np.pi, steps: int = AZIMUTH_STEPS,
                  closed: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of a ``(rho, z)`` curve revolved about the z axis from azimuth ``start`` to ``stop``.

    Parameters
    ----------
    curve : array_like, shape (m, 2)
        The curve, first point not repeated.
    start, stop : float
        Azimuth range (radians), ``start < stop``; a range of ``2 pi`` or more gives a closed surface.
    steps : int
        Azimuth steps of a full turn (a partial turn gets a proportional number, at least 2).
    closed : bool
        Join the curve's last point to its first (a closed curve, e.g. a region's boundary).

    Returns
    -------
    vertices : numpy.ndarray, shape (m * n, 3)
    faces : numpy.ndarray of int, shape (k, 3)
    """
    curve = np.asarray(curve, dtype=float)
    m = len(curve)
    phi, full = _azimuths(start, stop, steps)
    n = len(phi)
    rho, z = curve[:, 0], curve[:, 1]
    vertices = np.stack([rho[None, :] * np.cos(phi)[:, None], rho[None, :] * np.sin(phi)[:, None],
                         np.broadcast_to(z, (n, m))], axis=-1).reshape(-1, 3)
    cols = n if full else n - 1
    rows = m if closed else m - 1
    j, i = np.meshgrid(np.arange(cols), np.arange(rows), indexing="ij")
    a = j * m + i
    b = j * m + (i + 1) % m
    c = ((j + 1) % n) * m + (i + 1) % m
    d = ((j + 1) % n) * m + i
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return vertices, faces.astype(np.int64)


def ring_mesh(square: Square, start: float = 0.0, stop: float = 2 * np.pi,
              steps: int = AZIMUTH_STEPS) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of a square of the half-section revolved from azimuth ``start`` to ``stop``.

    Each side of the square is its own strip of vertices, so that the viewer's vertex normals stay sharp at the
    ring's edges.  A ring of less than a full turn is closed by two square end caps.

    Parameters
    ----------
    square : Square
        Cross-section ``(rho, z)``; ``rho_min`` should be >= 0.
    start, stop : float
        Azimuth range (radians), ``start < stop``; a range of ``2 pi`` or more gives a closed ring.
    steps : int
        Azimuth steps of a full turn (a partial ring gets a proportional number, at least 2).

    Returns
    -------
    vertices : numpy.ndarray, shape (n, 3)
    faces : numpy.ndarray of int, shape (k, 3)
    """
    r0, r1, z0, z1 = square.bounds
    corners = np.array([[r0, z0], [r1, z0], [r1, z1], [r0, z1]])
    phi, full = _azimuths(start, stop, steps)
    n = len(phi)
    cos, sin = np.cos(phi), np.sin(phi)
    vertices, faces = [], []
    offset = 0
    cols = n if full else n - 1
    for k in range(4):
        (ra, za), (rb, zb) = corners[k], corners[(k + 1) % 4]
        strip = np.empty((n, 2, 3))
        strip[:, 0] = np.column_stack([ra * cos, ra * sin, np.full(n, za)])
        strip[:, 1] = np.column_stack([rb * cos, rb * sin, np.full(n, zb)])
        vertices.append(strip.reshape(-1, 3))
        j = np.arange(cols)
        jn = (j + 1) % n
        a, b, c, d = offset + 2 * j, offset + 2 * j + 1, offset + 2 * jn + 1, offset + 2 * jn
        faces += [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
        offset += 2 * n
    if not full:
        for angle in (start, stop):
            ca, sa = math.cos(angle), math.sin(angle)
            vertices.append(np.column_stack([corners[:, 0] * ca, corners[:, 0] * sa, corners[:, 1]]))
            faces += [np.array([[offset, offset + 1, offset + 2], [offset, offset + 2, offset + 3]])]
            offset += 4
    return np.concatenate(vertices), np.concatenate(faces).astype(np.int64)


def in_plane(points, azimuth: float = 0.0, offset: float = 0.0) -> np.ndarray:
    """World coordinates of ``(rho, z)`` points of the half-plane at ``azimuth``, moved by ``offset`` along its normal.

    Parameters
    ----------
    points : array_like, shape (m, 2)
    azimuth : float
        Azimuth of the half-plane (radians); 0 is the plane of the motion, ``y = 0, x = rho >= 0``.
    offset : float
        Distance along the normal ``(-sin azimuth, cos azimuth, 0)`` (towards increasing azimuth).

    Returns
    -------
    numpy.ndarray, shape (m, 3)
    """
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    c, s = math.cos(azimuth), math.sin(azimuth)
    rho, z = points[:, 0], points[:, 1]
    return np.column_stack([rho * c - offset * s, rho * s + offset * c, z])


def square_outline(square: Square) -> np.ndarray:
    """The four corners of ``square`` followed by the first again: a closed ``(5, 2)`` polyline ``(rho, z)``."""
    r0, r1, z0, z1 = square.bounds
    return np.array([[r0, z0], [r1, z0], [r1, z1], [r0, z1], [r0, z0]])


def nice_step(length: float, divisions: int = 4) -> float:
    """The round step (1, 2 or 5 times a power of ten) nearest to ``length / divisions`` on a log scale.

    Examples
    --------
    >>> nice_step(8.0), nice_step(2.5), nice_step(0.03)
    (2.0, 0.5, 0.01)
    """
    if not (math.isfinite(length) and length > 0):
        raise InvalidParameter("length", length, "a finite number > 0")
    raw = length / divisions
    power = 10.0 ** math.floor(math.log10(raw))
    candidates = [f * power for f in (1.0, 2.0, 5.0, 10.0)]
    best = min(candidates, key=lambda c: abs(math.log(c / raw)))
    return float(f"{best:.12g}")


def grid_segments(radius: float, step: float, z: float) -> np.ndarray:
    """Line segments of a square grid of ``step`` centred on the axis, clipped to the disc of ``radius``, in the
    plane ``z``: a round floor in length units.

    Returns
    -------
    numpy.ndarray, shape (2 k, 3)
        Pairs of end points (meshcat's ``LineSegments``).
    """
    n = max(math.floor(radius / step + 1e-9), 0)
    segments = []
    for t in np.arange(-n, n + 1) * step:
        half = math.sqrt(max(radius * radius - t * t, 0.0))
        if half <= 0:
            continue
        segments += [[t, -half, z], [t, half, z], [-half, t, z], [half, t, z]]
    return np.asarray(segments, dtype=float).reshape(-1, 3)
