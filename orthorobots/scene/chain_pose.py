"""A robot's 3R positioning chain posed in the 3D scene: IK of points of the plane of the motion, and the joint
origins and axes of a configuration (pure kinematics, no meshcat).

A chain (:class:`~orthorobots.analysis.chain.Chain`) is analysed in its frame F (origin on the first joint's axis,
z along it); the scene draws it there, as the figures draw a design: links between the joint origins, each joint's
axis, the operation point (the chain's tip frame). The other joints of the robot are frozen, as in the analysis.
Everything comes from the chain's :class:`~orthorobots.robot.chain_geometry.ChainGeometry` (the value object the
analysis and the proof use), so the drawn tip is the analysed one.
"""

from __future__ import annotations

import numpy as np

__all__ = ["chain_inverse_kinematics", "chain_pose", "rotation"]


def rotation(axis, angle: float) -> np.ndarray:
    """The rotation ``(3, 3)`` by ``angle`` about the unit ``axis`` (Rodrigues)."""
    k = np.asarray(axis, dtype=float)
    skew = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + np.sin(angle) * skew + (1.0 - np.cos(angle)) * skew @ skew


def chain_pose(geometry, q) -> tuple[np.ndarray, np.ndarray]:
    """Joint origins and axes of the chain at ``q = (theta1, theta2, theta3)``, in F (lengths times
    ``geometry.unit``).

    Returns
    -------
    origins : numpy.ndarray, shape (4, 3)
        Joint 1, joint 2 and joint 3's origins, then the tip.
    axes : numpy.ndarray, shape (3, 3)
        The unit axis of each joint (rows).
    """
    t1, t2, t3 = (float(v) for v in q)
    base = rotation((0.0, 0.0, 1.0), t1)
    frame2 = base @ geometry.r2 @ rotation(geometry.a2, t2)
    o3 = base @ geometry.o2 + frame2 @ geometry.t23
    frame3 = frame2 @ geometry.r23 @ rotation(geometry.a3, t3)
    tip = o3 + frame3 @ geometry.p3
    origins = np.array([np.zeros(3), base @ geometry.o2, o3, tip]) * geometry.unit
    axes = np.array([[0.0, 0.0, 1.0], frame2 @ geometry.a2, frame3 @ geometry.a3])
    return origins, axes


def chain_inverse_kinematics(chain, points) -> tuple[np.ndarray, np.ndarray]:
    """All configurations of ``chain`` that put its tip at each point ``(x, y, z)`` of F (the numeric IK of the
    analysis for ``(theta2, theta3)``, then ``theta1`` turns the tip to the point's azimuth).

    Returns
    -------
    q : numpy.ndarray, shape (n, 4, 3)
        NaN-padded, valid first.
    count : numpy.ndarray of int, shape (n,)
    """
    points = np.asarray(points, dtype=float).reshape(-1, 3)
    t2, t3, count = chain.section_ik(np.hypot(points[:, 0], points[:, 1]), points[:, 2])
    tip = chain.position(np.nan_to_num(t2), np.nan_to_num(t3))  # (n, 4, 3) at theta1 = 0
    t1 = np.arctan2(points[:, 1], points[:, 0])[:, None] - np.arctan2(tip[..., 1], tip[..., 0])
    t1 = np.mod(t1 + np.pi, 2 * np.pi) - np.pi
    q = np.stack([t1, t2, t3], axis=-1)
    q[~np.isfinite(t2)] = np.nan
    return q, np.asarray(count, dtype=int)
