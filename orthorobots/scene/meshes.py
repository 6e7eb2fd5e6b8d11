"""Pure geometry of the 3D scene (no meshcat): revolved surfaces, rings, the cut-away, the section plane, a grid in
length units, and the orientations the scene's labels and boundary curves need.

Every surface of the scene is a curve or a square of the half-section ``(rho, z)`` revolved about the first joint
axis (the world z axis); the curves are those of the analysis's
:class:`~orthorobots.analysis.geometry.SectionGeometry`. A range of azimuths is left out of every revolved surface
of every design, layer by layer (:data:`LAYER_STEP`): at least the quarter :data:`CUTAWAY` (from the plane of the
motion, azimuth 0, to azimuth 90 degrees), widened to hold the robot's every pose (:func:`cutaway_around`), so that
the rings' square cross-sections, the inside of the envelope and the robot are in the open. Arrays in, arrays out;
:mod:`orthorobots.scene.scene` turns them into meshcat objects.
"""

from __future__ import annotations

import math

import numpy as np

from orthorobots.analysis.squares import Square
from orthorobots.exceptions import InvalidParameter

__all__ = [
    "AZIMUTH_STEPS",
    "CUTAWAY",
    "LAYER_STEP",
    "cutaway_around",
    "facing",
    "grid_segments",
    "in_plane",
    "nice_step",
    "orient_reachable_left",
    "revolve_curve",
    "ring_mesh",
    "square_outline",
]

#: Azimuth steps of a full revolution.
AZIMUTH_STEPS = 96
#: The least azimuth range (radians) left out of every revolved surface: a quarter, from the plane of the motion on.
CUTAWAY = (0.0, math.pi / 2)
#: Extra angle (radians) by which each outer layer (regular ring, then envelope) is cut back beyond the inner one, so
#: that their cut faces are not coplanar.
LAYER_STEP = math.radians(6.0)
#: A revolution this close to a full turn (radians) is closed.
FULL_TURN_TOL = 1e-12
#: Angle (radians) kept between the robot and the cut faces of the rings, and the widest cut-away on each side of
#: the quarter.
CUT_MARGIN = math.radians(10.0)
CUT_LIMITS = (-math.pi / 2, math.pi)


def orient_reachable_left(lines, count, delta: float) -> list[np.ndarray]:
    """The polylines of the workspace boundary, each reversed if needed so that the reachable side is on its left.

    ``count(rho, z)`` gives the number of IK solutions of points (vectorised); one probe per polyline, ``delta``
    beside its middle vertex along the left normal. Revolved with :func:`revolve_curve`, a curve so oriented has its
    triangles' front faces towards the inside of the workspace: drawn front faces only, the envelope shows its far
    walls from inside and never hides what the workspace holds.
    """
    lines = [np.asarray(line, dtype=float) for line in lines if len(line) > 1]
    if not lines:
        return []
    probes = []
    for line in lines:
        k = len(line) // 2
        a, b = line[max(k - 1, 0)], line[min(k + 1, len(line) - 1)]
        t = (b - a) / max(float(np.hypot(*(b - a))), 1e-300)
        probes.append(line[k] + delta * np.array([-t[1], t[0]]))
    probes = np.array(probes)
    left = np.asarray(count(probes[:, 0], probes[:, 1])) > 0
    return [line if ok else line[::-1] for line, ok in zip(lines, left, strict=True)]


def cutaway_around(points: np.ndarray, reach: float) -> tuple[float, float]:
    """The azimuth range ``(start, stop)`` (radians, ``start <= 0 < pi / 2 <= stop``) to leave out of the revolved
    surfaces: the quarter :data:`CUTAWAY`, widened by :data:`CUT_MARGIN` beyond every one of ``points`` (``(n, 3)``,
    e.g. the robot's over its motion) farther than ``0.03 reach`` from the axis whose azimuth a cut within
    :data:`CUT_LIMITS` can hold (a point behind the axis, e.g. a shoulder turned away, is left where it is)."""
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    far = np.hypot(points[:, 0], points[:, 1]) > 0.03 * reach
    phi = np.arctan2(points[far, 1], points[far, 0])
    phi = np.where(phi < CUT_LIMITS[0], phi + 2 * np.pi, phi)  # (-pi, -pi/2) is behind: past pi on the other side
    phi = phi[(phi >= CUT_LIMITS[0] + CUT_MARGIN) & (phi <= CUT_LIMITS[1] - CUT_MARGIN)]
    start, stop = CUTAWAY
    if len(phi):
        start = min(start, float(phi.min()) - CUT_MARGIN)
        stop = max(stop, float(phi.max()) + CUT_MARGIN)
    return start, stop


def facing(direction, up=(0.0, 0.0, 1.0)) -> np.ndarray:
    """Rotation ``(3, 3)`` whose z column is the unit ``direction`` and whose y column is ``up`` made orthogonal to
    it: the orientation of a flat label (drawn in its x-y plane) that faces a camera along ``direction``."""
    n = np.asarray(direction, dtype=float)
    n = n / np.linalg.norm(n)
    x = np.cross(np.asarray(up, dtype=float), n)
    x = x / np.linalg.norm(x)
    return np.column_stack([x, np.cross(n, x), n])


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
