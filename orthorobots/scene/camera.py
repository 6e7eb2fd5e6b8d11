"""Framing the scene for meshcat's camera: pure geometry (no meshcat).

meshcat 0.3.2's default camera is a perspective camera (vertical field of view 75 degrees, far plane at 100) whose
orbit controls always look at the world origin. :func:`fit_view` therefore moves the scene, not the camera's target:
it returns the shift that centres the scene's projection in the view and the camera position at which the scene
fills a stated fraction of it.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["ASPECT", "AZIMUTH", "ELEVATION", "FILL", "FOV", "VIEW_RADIUS", "fit_view", "project"]

#: Camera: azimuth (in the cut-away quarter), elevation above the plane z = 0, meshcat's vertical field of view,
#: the aspect ratio (width / height) of the viewer the framing is made for (a 1280 x 800 window less the page's
#: panel: a workspace is wider than tall, so framing it for a square view would leave a third of a wide one empty
#: above and below), and the fraction of the view it fills.
AZIMUTH = math.radians(52.0)
ELEVATION = math.radians(40.0)
FOV = math.radians(75.0)
ASPECT = 1.25
FILL = 0.92
#: Radius (viewer units) of the scene's bounding sphere after scaling: well inside meshcat's far plane (100).
VIEW_RADIUS = 5.0


def project(points: np.ndarray, position: np.ndarray) -> np.ndarray:
    """Normalised screen coordinates ``(x, y)`` (``|x|, |y| <= 1`` in view) of a camera at ``position`` looking at
    the origin with meshcat's field of view, for the aspect :data:`ASPECT`."""
    forward = -position / np.linalg.norm(position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    v = points - position
    depth = v @ forward
    t = math.tan(FOV / 2)
    return np.column_stack([(v @ right) / depth / (t * ASPECT), (v @ up) / depth / t])


def fit_view(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Shift of the points and camera position so that the points fill :data:`FILL` of the view, centred.

    meshcat 0.3.2's orbit controls look at the world origin, so the scene is moved instead of the camera's target.
    """
    direction = np.array([math.cos(ELEVATION) * math.cos(AZIMUTH),
                          math.cos(ELEVATION) * math.sin(AZIMUTH), math.sin(ELEVATION)])
    shift = np.zeros(3)
    distance = 2 * VIEW_RADIUS
    for _ in range(6):
        lo, hi = 0.5, 200.0
        for _ in range(50):  # smallest distance at which every point is in view (and in front of the camera)
            mid = (lo + hi) / 2
            pos = mid * direction
            p = points + shift
            if np.all((p - pos) @ (-direction) > 0.05) and np.abs(project(p, pos)).max() <= FILL:
                hi = mid
            else:
                lo = mid
        distance = hi
        pos = distance * direction
        xy = project(points + shift, pos)
        centre = (xy.max(axis=0) + xy.min(axis=0)) / 2
        forward = -direction
        right = np.cross(forward, [0.0, 0.0, 1.0])
        right /= np.linalg.norm(right)
        up = np.cross(right, forward)
        t = math.tan(FOV / 2)
        shift -= distance * t * (centre[0] * ASPECT * right + centre[1] * up) * 0.9
    return shift, distance * direction
