"""Tip positions and 3x3 positional Jacobians of a design, for arrays of joint configurations.

Two backends sit behind one interface, :class:`Kinematics`, so the analysis cannot tell them apart:

- ``"pinocchio"``: Pinocchio's frame placement and ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED, linear rows) on
  the model built from the generated URDF;
- ``"closed-form"``: the vectorised closed forms below; the tests hold them to Pinocchio within 1e-10.

The closed form is the default backend of an analysis (:data:`DEFAULT_BACKEND`): it is many times faster, and
Pinocchio stays the route that verifies it (``tests/test_kinematics.py``, ``tests/test_ik.py``) and the route of robot
chains read from a URDF (:mod:`orthorobots.analysis.chain`).
"""

from __future__ import annotations

import functools
import math
from typing import Protocol

import numpy as np

from orthorobots.robot.design import Design

__all__ = [
    "BACKENDS",
    "DEFAULT_BACKEND",
    "ClosedFormKinematics",
    "Kinematics",
    "PinocchioKinematics",
    "det_jacobian",
    "dh_chain",
    "make_kinematics",
    "planar_jacobian",
    "planar_position",
    "reach",
    "tip_jacobian",
    "tip_position",
]

BACKENDS = ("pinocchio", "closed-form")
#: The backend of a DH design's analysis unless one is named (``analyze``, the command line).
DEFAULT_BACKEND = "closed-form"
#: The golden-section search of :func:`reach` stops when its bracket in theta3 is narrower than this (radians).
REACH_TOL = 1e-12


# -- closed forms: pure functions of (design, angles) --------------------------------------------------------------
def planar_position(design: Design, theta2, theta3):
    """Tip position with theta1 = 0: ``(x, y, z)`` arrays; ``rho = hypot(x, y)`` does not depend on theta1."""
    c2, s2, c3, s3 = np.cos(theta2), np.sin(theta2), np.cos(theta3), np.sin(theta3)
    u = design.d3 + c3 * design.d4
    x = design.d2 + c2 * u + design.r3 * s2
    y = design.r2 + s3 * design.d4 + 0.0 * c2
    z = -s2 * u + design.r3 * c2
    return x, y, z


def planar_jacobian(design: Design, theta2, theta3) -> np.ndarray:
    """Positional Jacobian with theta1 = 0, shape ``(..., 3, 3)``; columns d/dtheta1, d/dtheta2, d/dtheta3."""
    theta2, theta3 = np.broadcast_arrays(np.asarray(theta2, float), np.asarray(theta3, float))
    c2, s2, c3, s3 = np.cos(theta2), np.sin(theta2), np.cos(theta3), np.sin(theta3)
    u = design.d3 + c3 * design.d4
    x = design.d2 + c2 * u + design.r3 * s2
    y = design.r2 + s3 * design.d4
    z = -s2 * u + design.r3 * c2
    jac = np.empty((*theta2.shape, 3, 3))
    jac[..., 0, 0], jac[..., 1, 0], jac[..., 2, 0] = -y, x, 0.0
    jac[..., 0, 1], jac[..., 1, 1], jac[..., 2, 1] = z, 0.0, -(x - design.d2)
    jac[..., 0, 2], jac[..., 1, 2], jac[..., 2, 2] = -c2 * s3 * design.d4, c3 * design.d4, s2 * s3 * design.d4
    return jac


def det_jacobian(design: Design, theta2, theta3):
    """``det J`` in closed form (independent of theta1).

    ``det J = -d4 [ (c3 r2 - d3 s3) (c2 (d3 + c3 d4) + r3 s2) - d2 s3 (d3 + c3 d4) ]``
    """
    c2, s2, c3, s3 = np.cos(theta2), np.sin(theta2), np.cos(theta3), np.sin(theta3)
    u = design.d3 + c3 * design.d4
    return -design.d4 * ((c3 * design.r2 - design.d3 * s3) * (c2 * u + design.r3 * s2) - design.d2 * s3 * u)


def _rotate_z(theta1, vectors):
    c1, s1 = np.cos(theta1), np.sin(theta1)
    out = np.empty_like(vectors)
    out[..., 0, :] = c1[..., None] * vectors[..., 0, :] - s1[..., None] * vectors[..., 1, :]
    out[..., 1, :] = s1[..., None] * vectors[..., 0, :] + c1[..., None] * vectors[..., 1, :]
    out[..., 2, :] = vectors[..., 2, :]
    return out


def tip_position(design: Design, q) -> np.ndarray:
    """Tip positions for configurations ``q`` of shape ``(..., 3)``; returns ``(..., 3)``."""
    q = np.asarray(q, dtype=float)
    x, y, z = planar_position(design, q[..., 1], q[..., 2])
    c1, s1 = np.cos(q[..., 0]), np.sin(q[..., 0])
    return np.stack([c1 * x - s1 * y, s1 * x + c1 * y, z], axis=-1)


def tip_jacobian(design: Design, q) -> np.ndarray:
    """Positional Jacobians (LOCAL_WORLD_ALIGNED) for configurations ``q`` of shape ``(..., 3)``: ``(..., 3, 3)``."""
    q = np.asarray(q, dtype=float)
    planar = planar_jacobian(design, q[..., 1], q[..., 2])
    if not np.any(q[..., 0]):  # theta1 = 0 everywhere: the half-section's case
        return planar
    return _rotate_z(q[..., 0], planar)


def dh_chain(design: Design, q=(0.0, 0.0, 0.0)) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The links of ``design`` at joint angles ``q`` (one configuration) as a polyline, by products of the
    modified-DH transforms of :meth:`~orthorobots.robot.design.Design.dh_table` (a third route to the tip, besides
    the closed forms and Pinocchio; the morphology sketch draws it).

    Returns
    -------
    path : numpy.ndarray, shape (8, 3)
        Base, then for each joint the foot of its common normal and the joint origin, then the tip.
    origins : numpy.ndarray, shape (3, 3)
        Joint origins.
    axes : numpy.ndarray, shape (3, 3)
        Unit joint axes (the z of each joint frame).

    Examples
    --------
    >>> path, _, _ = dh_chain(Design(r2=1, d4=1.5))
    >>> path[-1].round(12).tolist()
    [1.5, 1.0, 0.0]
    """

    def rot_x(a):
        c, s = math.cos(a), math.sin(a)
        return np.array([[1, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1.0]])

    def rot_z(t):
        c, s = math.cos(t), math.sin(t)
        return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])

    def trans(x=0.0, z=0.0):
        m = np.eye(4)
        m[0, 3], m[2, 3] = x, z
        return m

    table = design.dh_table()
    frame = np.eye(4)
    path, origins, axes = [frame[:3, 3].copy()], [], []
    for (alpha, d, r), theta in zip(table[:3], q, strict=True):
        frame = frame @ rot_x(alpha) @ trans(x=d)
        path.append(frame[:3, 3].copy())
        frame = frame @ rot_z(float(theta)) @ trans(z=r)
        path.append(frame[:3, 3].copy())
        origins.append(frame[:3, 3].copy())
        axes.append(frame[:3, 2].copy())
    alpha, d, _ = table[3]
    frame = frame @ rot_x(alpha) @ trans(x=d)
    path.append(frame[:3, 3].copy())
    return np.array(path), np.array(origins), np.array(axes)


# -- the interface -------------------------------------------------------------------------------------------------
class Kinematics(Protocol):
    """What the analysis needs from a kinematics backend."""

    design: Design
    backend: str

    def positions(self, q: np.ndarray) -> np.ndarray:
        """Tip positions, ``(n, 3)`` for ``q`` of shape ``(n, 3)``."""

    def jacobians(self, q: np.ndarray) -> np.ndarray:
        """3x3 positional Jacobians in world axes, ``(n, 3, 3)`` for ``q`` of shape ``(n, 3)``."""


def _configurations(q) -> np.ndarray:
    """``q`` as an ``(n, 3)`` float array (:class:`InvalidParameter` for any other shape)."""
    from orthorobots.robot._checks import as_rows

    return as_rows(q, "q", 3, "configuration (theta1, theta2, theta3)")


class ClosedFormKinematics:
    """Vectorised closed-form kinematics of a design (see the module notes)."""

    backend = "closed-form"

    def __init__(self, design: Design) -> None:
        self.design = design

    def positions(self, q) -> np.ndarray:
        return tip_position(self.design, _configurations(q))

    def jacobians(self, q) -> np.ndarray:
        return tip_jacobian(self.design, _configurations(q))


class PinocchioKinematics:
    """Kinematics from Pinocchio's model of the generated URDF, one configuration at a time."""

    backend = "pinocchio"

    def __init__(self, design: Design) -> None:
        import pinocchio as pin

        from orthorobots.robot.model import build_model

        self._pin = pin
        self.design = design
        self.robot = build_model(design)
        self._data = self.robot.model.createData()

    def positions(self, q) -> np.ndarray:
        pin, model, data, frame = self._pin, self.robot.model, self._data, self.robot.tip_frame
        q = _configurations(q)
        out = np.empty((len(q), 3))
        for i, qi in enumerate(q):
            pin.framesForwardKinematics(model, data, qi)
            out[i] = data.oMf[frame].translation
        return out

    def jacobians(self, q) -> np.ndarray:
        pin, model, data, frame = self._pin, self.robot.model, self._data, self.robot.tip_frame
        q = _configurations(q)
        out = np.empty((len(q), 3, 3))
        world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        for i, qi in enumerate(q):
            out[i] = pin.computeFrameJacobian(model, data, qi, frame, world)[:3]
        return out


def make_kinematics(design: Design, backend: str = "pinocchio") -> Kinematics:
    """The kinematics of ``design`` from ``backend`` (one of :data:`BACKENDS`).

    Its ``positions(q)`` and ``jacobians(q)`` take ``q`` of shape ``(n, 3)`` only (:class:`InvalidParameter`
    otherwise).
    """
    from orthorobots.exceptions import InvalidParameter
    from orthorobots.robot._checks import as_design

    design = as_design(design)
    if backend == "pinocchio":
        return PinocchioKinematics(design)
    if backend == "closed-form":
        return ClosedFormKinematics(design)
    raise InvalidParameter("backend", backend, f"one of {', '.join(BACKENDS)}")


@functools.lru_cache(maxsize=1024)
@functools.lru_cache(maxsize=1024)
def reach(design: Design) -> tuple[float, float]:
    """``(rho_max, z_max)``: the largest distance from the first axis and the largest ``|z|`` in the workspace
    (remembered for the last 1024 designs: the analysis asks several times).

    ``rho^2 = (d2 + X)^2 + (r2 + d4 s3)^2`` with ``|X| <= sqrt(u^2 + r3^2)``, so ``rho_max`` is a one-dimensional
    maximum over theta3 (sampled, then refined by a golden-section search to 1e-12 rad);
    ``z_max = sqrt((d3 + d4)^2 + r3^2)``.
    """
    d2, d3, r2, r3, d4 = design.as_tuple()

    def rho2(t3):
        return (d2 + np.hypot(d3 + d4 * np.cos(t3), r3)) ** 2 + (r2 + d4 * np.sin(t3)) ** 2

    def rho2_scalar(t3: float) -> float:
        return (d2 + math.hypot(d3 + d4 * math.cos(t3), r3)) ** 2 + (r2 + d4 * math.sin(t3)) ** 2

    grid = np.linspace(-np.pi, np.pi, 4097)
    i = int(np.argmax(rho2(grid)))
    lo, hi = float(grid[max(i - 1, 0)]), float(grid[min(i + 1, len(grid) - 1)])
    # Golden-section search for the maximum inside the bracket (rho2 is unimodal there), to REACH_TOL.
    ratio = (math.sqrt(5.0) - 1.0) / 2.0
    a, b = hi - ratio * (hi - lo), lo + ratio * (hi - lo)
    fa, fb = rho2_scalar(a), rho2_scalar(b)
    while hi - lo > REACH_TOL:
        if fa >= fb:
            hi, b, fb = b, a, fa
            a = hi - ratio * (hi - lo)
            fa = rho2_scalar(a)
        else:
            lo, a, fa = a, b, fb
            b = lo + ratio * (hi - lo)
            fb = rho2_scalar(b)
    rho_max = float(np.sqrt(max(fa, fb, float(rho2(grid[i])))))
    return rho_max, float(np.hypot(d3 + d4, r3))
