"""The geometry of a 3R positioning chain, read once from a Pinocchio model, and its forward kinematics.

Three revolute joints of a Pinocchio model are chosen (base to tip) with a tip frame; every other joint is frozen at
its neutral configuration (``pinocchio.neutral``). Positions are expressed in a frame ``F`` whose origin is the first
joint's origin and whose z axis is its axis, so that ``rho`` is the distance from that axis and ``z`` the coordinate
along it. Since theta1 only rotates the tip about that axis, everything is a function of ``(theta2, theta3)`` at
theta1 = 0::

    p(t2, t3) = o2 + R2 Rot(a2, t2) (t23 + R23 Rot(a3, t3) p3),      rho = hypot(p_x, p_y),  z = p_z
    J = [e_z x p, dp/dt2, dp/dt3]

With ``Rot(a, t) = a a^T + cos t (I - a a^T) + sin t [a]_x`` every coordinate of p is ``f(t2)^T C g(t3)`` with
``f = (1, cos t2, sin t2)``, ``g = (1, cos t3, sin t3)`` and a 3x3 float matrix C per coordinate
(:attr:`ChainGeometry.coefficients`); derivatives multiply f or g by :data:`TRIG_DERIVATIVE`. The numeric chain of the
analysis (:class:`orthorobots.analysis.chain.Chain`) evaluates this form in floating point, the interval proof
(:mod:`orthorobots.proof`) encloses it with outward rounding. The tests hold :func:`geometry_from_model` to
Pinocchio's ``framesForwardKinematics`` and ``computeFrameJacobian`` at random configurations.

Joint limits: a chosen joint is *limited* when the model's bounds are finite and span less than a full turn
(``upper - lower < 2 pi``); otherwise it ranges over the circle. The first joint's limits only restrict the
revolution of the section, not the section itself: they are read and reported, not used.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import Design

__all__ = [
    "TRIG_DERIVATIVE",
    "ChainGeometry",
    "check_joint_names",
    "geometry_from_design",
    "geometry_from_model",
    "pinocchio_jacobians",
    "pinocchio_positions",
]

_TWO_PI = 2.0 * math.pi
#: A joint whose limits span at least ``2 pi - LIMIT_SLACK`` is unlimited (a full turn).
LIMIT_SLACK = 1e-9
#: ``f'(t) = TRIG_DERIVATIVE @ f(t)`` for ``f = (1, cos t, sin t)``.
TRIG_DERIVATIVE = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _rodrigues_parts(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(a a^T, I - a a^T, [a]_x)`` so that ``Rot(a, t) = P + cos t Q + sin t K``."""
    p = np.outer(axis, axis)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return p, np.eye(3) - p, k


def _trig(t: np.ndarray) -> np.ndarray:
    return np.stack([np.ones_like(t), np.cos(t), np.sin(t)])


def _norm(v: np.ndarray) -> float:
    return math.hypot(*(float(x) for x in v))  # no overflow for lengths of 1e200


@dataclass(frozen=True, eq=False)
class ChainGeometry:
    """A 3R positioning chain in frame F (see the module notes); lengths in units of :attr:`unit` model lengths.

    Attributes
    ----------
    o2 : ndarray (3,)
        Joint 2's origin in F.
    r2 : ndarray (3, 3)
        Joint 2's orientation in F at theta2 = 0.
    a2 : ndarray (3,)
        Joint 2's unit axis in its own frame.
    t23, r23 : ndarray
        Placement of joint 3 in joint 2's frame (at theta2 = 0).
    a3 : ndarray (3,)
        Joint 3's unit axis in its own frame.
    p3 : ndarray (3,)
        The tip in joint 3's frame.
    joints : tuple of str
        The three joint names, base to tip.
    tip : str
        The tip frame.
    limits : tuple of three ((float, float) or None)
        ``(lo, hi)`` in radians for each limited joint (``0 < hi - lo < 2 pi``), ``None`` for an unlimited one.
    unit : float
        The length unit: every length above is in units of ``unit`` model lengths (1 unless :meth:`normalized`).
    frame_origin, frame_rotation : ndarray
        F in the model's world frame (model lengths): ``world = frame_origin + frame_rotation @ (unit * p)``.

    Examples
    --------
    >>> from orthorobots.robot.design import preset
    >>> geometry = geometry_from_design(preset("fig4-C"))  # r2 = 1, d4 = 1.5
    >>> rho, z = geometry.section_point(0.0, 0.0)
    >>> bool(abs(geometry.unit * rho - math.hypot(1.0, 1.5)) < 1e-12 and abs(z) < 1e-12)
    True
    """

    o2: np.ndarray
    r2: np.ndarray
    a2: np.ndarray
    t23: np.ndarray
    r23: np.ndarray
    a3: np.ndarray
    p3: np.ndarray
    joints: tuple[str, str, str]
    tip: str
    limits: tuple = (None, None, None)
    unit: float = 1.0
    frame_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    frame_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))

    def __post_init__(self) -> None:
        for name in ("o2", "a2", "t23", "a3", "p3", "frame_origin"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise InvalidParameter(name, value, "a finite 3-vector")
            object.__setattr__(self, name, value)
        for name in ("r2", "r23", "frame_rotation"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3, 3) or not np.allclose(value.T @ value, np.eye(3), atol=1e-9):
                raise InvalidParameter(name, value, "a 3x3 rotation matrix")
            object.__setattr__(self, name, value)
        for name in ("a2", "a3"):
            if not abs(np.linalg.norm(getattr(self, name)) - 1.0) < 1e-9:
                raise InvalidParameter(name, getattr(self, name), "a unit axis")
        limits = tuple(self.limits)
        if len(limits) != 3:
            raise InvalidParameter("limits", self.limits, "three entries, None (unlimited) or (lo, hi)")
        checked = []
        for value in limits:
            if value is not None:
                lo, hi = (float(v) for v in value)
                if not (math.isfinite(lo) and math.isfinite(hi) and 0 < hi - lo < _TWO_PI):
                    raise InvalidParameter("limits", self.limits,
                                           "None (unlimited) or (lo, hi) with 0 < hi - lo < 2 pi")
                value = (lo, hi)
            checked.append(value)
        object.__setattr__(self, "limits", tuple(checked))
        if not (isinstance(self.unit, (int, float)) and math.isfinite(self.unit) and self.unit > 0):
            raise InvalidParameter("unit", self.unit, "a finite length > 0")
        object.__setattr__(self, "unit", float(self.unit))
        joints = tuple(self.joints)
        if len(joints) != 3 or not all(isinstance(name, str) for name in joints) or not isinstance(self.tip, str):
            raise InvalidParameter("joints", self.joints, "three joint names and a tip frame name")
        object.__setattr__(self, "joints", joints)
        object.__setattr__(self, "_coefficients", self._build_coefficients())

    def _build_coefficients(self) -> np.ndarray:
        p2, q2, k2 = _rodrigues_parts(self.a2)
        p3, q3, k3 = _rodrigues_parts(self.a3)
        u = np.stack([self.t23 + self.r23 @ p3 @ self.p3, self.r23 @ q3 @ self.p3, self.r23 @ k3 @ self.p3], axis=1)
        c = np.stack([self.r2 @ m @ u for m in (p2, q2, k2)], axis=1)  # c[k, i, j]
        c[:, 0, 0] += self.o2
        return c

    # -- derived quantities --------------------------------------------------------------------------------------
    @property
    def coefficients(self) -> np.ndarray:
        """``C[k, i, j]``: coordinate k of p is ``sum_ij C[k, i, j] f_i(t2) g_j(t3)`` (lengths in :attr:`unit`)."""
        return self._coefficients  # type: ignore[attr-defined]

    @property
    def length_scale(self) -> float:
        """A reach-sized length: ``|o2| + |t23| + |p3|`` (joint 1 to joint 2 to joint 3 to the tip)."""
        return _norm(self.o2) + _norm(self.t23) + _norm(self.p3)

    @property
    def box(self) -> np.ndarray:
        """``[[lo2, hi2], [lo3, hi3]]``: each moving joint's limits, or ``[-pi, pi]`` when it is unlimited."""
        return np.array([list(lim) if lim is not None else [-math.pi, math.pi] for lim in self.limits[1:]])

    def normalized(self) -> ChainGeometry:
        """The same chain with lengths divided by :attr:`length_scale` (and :attr:`unit` multiplied by it)."""
        scale = self.length_scale
        return replace(self, o2=self.o2 / scale, t23=self.t23 / scale, p3=self.p3 / scale, unit=self.unit * scale)

    # -- floating-point kinematics at theta1 = 0, in F ------------------------------------------------------------
    def _evaluate(self, theta2, theta3, derivatives: bool) -> list[np.ndarray]:
        """``[p]`` or ``[p, dp/dtheta2, dp/dtheta3]``, each ``(..., 3)``."""
        theta2, theta3 = np.broadcast_arrays(np.asarray(theta2, dtype=float), np.asarray(theta3, dtype=float))
        f, g = _trig(theta2), _trig(theta3)
        pairs = [(f, g)]
        if derivatives:
            pairs += [(np.tensordot(TRIG_DERIVATIVE, f, axes=1), g), (f, np.tensordot(TRIG_DERIVATIVE, g, axes=1))]
        rows = self.coefficients.reshape(3, 9)
        return [np.moveaxis(np.tensordot(rows, (a[:, None] * b[None, :]).reshape(9, *theta2.shape), axes=1), 0, -1)
                for a, b in pairs]

    def position(self, theta2, theta3) -> np.ndarray:
        """Tip positions in F (lengths in :attr:`unit`): shape ``(..., 3)`` for broadcastable angle arrays."""
        return self._evaluate(theta2, theta3, False)[0]

    def derivatives(self, theta2, theta3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(p, dp/dtheta2, dp/dtheta3)``, each of shape ``(..., 3)``."""
        p, p2, p3 = self._evaluate(theta2, theta3, True)
        return p, p2, p3

    def jacobian(self, theta2, theta3) -> np.ndarray:
        """Positional Jacobians ``[e_z x p, dp/dtheta2, dp/dtheta3]`` in F axes: shape ``(..., 3, 3)``."""
        p, p2, p3 = self.derivatives(theta2, theta3)
        col1 = np.stack([-p[..., 1], p[..., 0], np.zeros(p.shape[:-1])], axis=-1)
        return np.stack([col1, p2, p3], axis=-1)

    def section_point(self, theta2, theta3) -> tuple[np.ndarray, np.ndarray]:
        """``(rho, z)`` of the tip."""
        p = self.position(theta2, theta3)
        return np.hypot(p[..., 0], p[..., 1]), p[..., 2]

    def det(self, theta2, theta3) -> np.ndarray:
        """``det J``."""
        return np.linalg.det(self.jacobian(theta2, theta3))


# -- the reader ------------------------------------------------------------------------------------------------------
def _orthonormal_frame(z_axis: np.ndarray) -> np.ndarray:
    z_axis = z_axis / np.linalg.norm(z_axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z_axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x_axis = helper - helper.dot(z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    return np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])


def check_joint_names(joints) -> tuple[str, str, str]:
    """``joints`` as a tuple when it is three distinct names (checked before any model is read).

    Raises
    ------
    InvalidParameter
        Naming ``joints``: not three names, or a name given more than once.
    """
    joints = tuple(joints)
    if len(joints) != 3 or not all(isinstance(name, str) for name in joints):
        raise InvalidParameter("joints", ",".join(map(str, joints)), "exactly three joint names, base to tip")
    repeated = sorted({name for name in joints if joints.count(name) > 1})
    if repeated:
        raise InvalidParameter("joints", ",".join(joints),
                               f"three distinct joints ({repeated[0]!r} is given more than once)")
    return joints


def _joint_ids(model, joints: tuple[str, ...], tip: str) -> tuple[list[int], int]:
    """The ids of ``joints`` and of the frame ``tip``, checked to be one serial chain above the tip."""
    joints = check_joint_names(joints)
    names = [model.names[i] for i in range(1, model.njoints)]
    for name in joints:
        if name not in names:
            raise InvalidParameter("joints", name, f"a joint of the model: {', '.join(names)}")
    ids = [model.getJointId(name) for name in joints]
    if not model.existFrame(tip):
        raise InvalidParameter("tip", tip, f"a frame of the model: {', '.join(f.name for f in model.frames)}")
    fid = model.getFrameId(tip)
    parent = model.frames[fid].parentJoint
    if not (ids[0] in model.supports[ids[1]] and ids[1] in model.supports[ids[2]]
            and ids[2] in model.supports[parent]):
        raise InvalidParameter("joints", ",".join(joints), f"joints of one serial chain, base to tip, above {tip!r}")
    return ids, fid


def _revolute_axis(pin, model, data, jid: int, name: str) -> np.ndarray:
    """The unit axis of a one-dof revolute joint in its own frame (from its motion subspace)."""
    if model.nvs[jid] != 1:
        raise InvalidParameter("joints", name, "a revolute joint (one degree of freedom)")
    column = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL)[:, model.idx_vs[jid]]
    linear, angular = np.asarray(column[:3]), np.asarray(column[3:])
    norm = float(np.linalg.norm(angular))
    if not math.isfinite(norm) or (norm <= 1e-12 and np.linalg.norm(linear) <= 1e-12):
        raise InvalidParameter("joints", name, "a revolute joint with a non-zero axis")
    if not (abs(norm - 1.0) < 1e-9 and np.linalg.norm(linear) < 1e-9):
        raise InvalidParameter("joints", name, "a revolute joint (one degree of freedom, a pure rotation)")
    return angular / norm


def _joint_limits(model, jid: int, name: str) -> tuple[float, float] | None:
    if model.nqs[jid] != 1:  # continuous joints (cos, sin) are unlimited
        return None
    iq = model.idx_qs[jid]
    lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
    if not lo < hi:
        raise InvalidParameter("joints", name, f"a joint whose limits have lower < upper (the model has "
                               f"lower = {lo:g}, upper = {hi:g})")
    limited = math.isfinite(lo) and math.isfinite(hi) and hi - lo < _TWO_PI - LIMIT_SLACK
    return (lo, hi) if limited else None


def geometry_from_model(model, joints, tip: str) -> ChainGeometry:
    """Read the chain of ``joints`` (three revolute joint names, base to tip) to the frame ``tip`` of a Pinocchio model.

    Other joints are frozen at ``pinocchio.neutral(model)``; lengths are in model units (``unit = 1``).

    Raises
    ------
    InvalidParameter
        ``joints`` for an unknown, repeated or non-revolute joint, a zero axis, limits with lower >= upper, or joints
        that are not one serial chain above the tip; ``tip`` for an unknown frame or a chain of zero length. (A chain
        that cannot position a point is still a geometry: :func:`orthorobots.analysis.chain.chain_from_model` refuses
        it as a workspace.)
    """
    import pinocchio as pin  # here: the geometry itself needs numpy only

    joints = tuple(joints)
    ids, fid = _joint_ids(model, joints, tip)
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    pin.computeJointJacobians(model, data, q0)
    axes = [_revolute_axis(pin, model, data, jid, name) for name, jid in zip(joints, ids, strict=True)]
    limits = tuple(_joint_limits(model, jid, name) for name, jid in zip(joints, ids, strict=True))
    m1, m2, m3 = (data.oMi[jid] for jid in ids)
    origin = np.array(m1.translation)
    rotation = _orthonormal_frame(m1.rotation @ axes[0])
    geometry = ChainGeometry(
        o2=rotation.T @ (np.array(m2.translation) - origin), r2=rotation.T @ m2.rotation, a2=axes[1],
        t23=m2.rotation.T @ (np.array(m3.translation) - np.array(m2.translation)), r23=m2.rotation.T @ m3.rotation,
        a3=axes[2], p3=m3.rotation.T @ (np.array(data.oMf[fid].translation) - np.array(m3.translation)),
        limits=limits, unit=1.0, frame_origin=origin, frame_rotation=rotation, joints=joints, tip=tip)
    scale = geometry.length_scale
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidParameter("tip", tip, "a tip away from the chain's joints (all lengths are zero)")
    return geometry


def geometry_from_design(design: Design) -> ChainGeometry:
    """:func:`geometry_from_model` of the design's URDF model (joints ``joint1..3``, tip ``tip``).

    The model is built for the design scaled to a unit length sum (the URDF text holds 17 significant digits but not
    every exponent survives the URDF round trip, e.g. lengths of 1e-150), and the scale is multiplied back into
    :attr:`ChainGeometry.unit` and the frame's origin.
    """
    from orthorobots.robot.model import build_model  # Pinocchio and the URDF writer, on first use
    from orthorobots.robot.urdf import JOINT_NAMES, TIP_FRAME

    unit = design.length_scale
    geometry = geometry_from_model(build_model(design.scaled(1.0 / unit)).model, JOINT_NAMES, TIP_FRAME)
    return replace(geometry, unit=geometry.unit * unit, frame_origin=geometry.frame_origin * unit)


# -- Pinocchio's own kinematics of the chosen joints, for cross-checks -----------------------------------------------
def _configuration(pin, model, geometry: ChainGeometry, q3) -> np.ndarray:
    v = np.zeros(model.nv)
    for name, angle in zip(geometry.joints, q3, strict=True):
        v[model.idx_vs[model.getJointId(name)]] = angle
    return pin.integrate(model, pin.neutral(model), v)


def pinocchio_positions(model, geometry: ChainGeometry, q3s) -> np.ndarray:
    """Tip positions in F (lengths in ``geometry.unit``) from Pinocchio's ``framesForwardKinematics``.

    Parameters
    ----------
    model : pinocchio.Model
        The model ``geometry`` was read from.
    geometry : ChainGeometry
    q3s : array_like, shape (n, 3)
        Rows ``(theta1, theta2, theta3)`` of the chosen joints (the others at neutral).
    """
    import pinocchio as pin

    data = model.createData()
    frame = model.getFrameId(geometry.tip)
    q3s = np.atleast_2d(np.asarray(q3s, dtype=float))
    out = np.empty((len(q3s), 3))
    for i, q3 in enumerate(q3s):
        pin.framesForwardKinematics(model, data, _configuration(pin, model, geometry, q3))
        out[i] = geometry.frame_rotation.T @ (np.array(data.oMf[frame].translation) - geometry.frame_origin)
    return out / geometry.unit


def pinocchio_jacobians(model, geometry: ChainGeometry, q3s) -> np.ndarray:
    """3x3 positional Jacobians in F axes (lengths in ``geometry.unit``) from Pinocchio's ``computeFrameJacobian``
    (LOCAL_WORLD_ALIGNED), columns of the three chosen joints; arguments as :func:`pinocchio_positions`."""
    import pinocchio as pin

    data = model.createData()
    frame = model.getFrameId(geometry.tip)
    cols = [model.idx_vs[model.getJointId(name)] for name in geometry.joints]
    q3s = np.atleast_2d(np.asarray(q3s, dtype=float))
    out = np.empty((len(q3s), 3, 3))
    for i, q3 in enumerate(q3s):
        jac = pin.computeFrameJacobian(model, data, _configuration(pin, model, geometry, q3), frame,
                                       pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
        out[i] = geometry.frame_rotation.T @ jac[:3, cols]
    return out / geometry.unit
