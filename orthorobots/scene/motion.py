"""The motion of the scene: the tip running once around the RDW square, and the robot's configuration at each frame.

Pure kinematics (no meshcat): every configuration comes from :func:`orthorobots.robot.ik.inverse_kinematics` (a
design) or :func:`orthorobots.scene.chain_pose.chain_inverse_kinematics` (a robot chain), the solution closest to the
previous frame's, so that the joint angles vary continuously.
"""

from __future__ import annotations

import math

import numpy as np

from orthorobots.analysis.pipeline import Analysis
from orthorobots.exceptions import OrthorobotsError
from orthorobots.robot.ik import inverse_kinematics

__all__ = ["DEFAULT_FRAMES", "home_configuration", "motion", "solutions"]

#: Default number of animation frames along the RDW square (rounded up to a multiple of 4).
DEFAULT_FRAMES = 120


def _wrap(angle):
    return np.mod(np.asarray(angle) + np.pi, 2 * np.pi) - np.pi


def solutions(analysis: Analysis, targets) -> tuple[np.ndarray, np.ndarray]:
    """All configurations ``(n, 4, 3)`` (NaN-padded) reaching each target ``(x, y, z)``, and their counts: the
    closed-form IK of a design, the numeric IK of a robot chain."""
    if analysis.design is not None:
        return inverse_kinematics(analysis.design, targets)
    from orthorobots.scene.chain_pose import chain_inverse_kinematics

    return chain_inverse_kinematics(analysis.workspace, targets)


def _closest(solutions: np.ndarray, count: int, previous: np.ndarray) -> np.ndarray:
    """The solution closest to ``previous`` (angles compared modulo 2 pi), unwrapped to be continuous with it."""
    delta = _wrap(solutions[:count] - previous[None, :])
    best = int(np.argmin((delta ** 2).sum(axis=1)))
    return previous + delta[best]


def motion(analysis: Analysis, frames: int = DEFAULT_FRAMES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tip targets and configurations of the robot at the RDW centre and around the RDW square.

    The targets lie at azimuth 0 (the plane ``y = 0``, ``x = rho``): first the square's centre (the displayed pose,
    the first IK solution), then ``frames`` points evenly spread along its perimeter from the corner
    ``(rho_min, z_min)`` and, to close the loop, that corner again. Each configuration is the IK solution closest to
    the previous one, unwrapped so that the joint angles vary continuously.

    Parameters
    ----------
    analysis : Analysis
        Its RDW must not be empty.
    frames : int
        Points along the perimeter: ``4 * ceil(frames / 4)`` (at least 4).

    Returns
    -------
    home : numpy.ndarray, shape (3,)
        Configuration at the RDW centre.
    targets : numpy.ndarray, shape (n, 3)
        Tip positions of the animation frames, ``n = 4 * ceil(frames / 4) + 1`` (the last one repeats the first).
    configurations : numpy.ndarray, shape (n, 3)

    Raises
    ------
    OrthorobotsError
        If the RDW is empty or a target has no IK solution.
    """
    square = analysis.rdw
    if not square.edge > 0:
        raise OrthorobotsError("the RDW is empty: no motion to trace")
    per_side = max(math.ceil(frames / 4), 1)
    loop = square.perimeter(per_side + 1)
    loop = np.concatenate([loop, loop[:1]])
    points = np.concatenate([[square.center], loop])
    targets = np.column_stack([points[:, 0], np.zeros(len(points)), points[:, 1]])
    q, count = solutions(analysis, targets)
    if np.any(count == 0):
        raise OrthorobotsError("a point of the RDW square has no IK solution")
    home = q[0, 0].copy()
    configurations = np.empty((len(loop), 3))
    previous = home
    for i in range(len(loop)):
        previous = _closest(q[i + 1], int(count[i + 1]), previous)
        configurations[i] = previous
    return home, targets[1:], configurations


def home_configuration(analysis: Analysis) -> np.ndarray:
    """The displayed pose when there is no motion: tip at the regular square's centre if it has one, else zeros."""
    regular = analysis.regular
    if regular.edge > 0:
        q, count = solutions(analysis, [[regular.center[0], 0.0, regular.center[1]]])
        if count[0] > 0:
            return q[0, 0].copy()
    return np.zeros(3)
