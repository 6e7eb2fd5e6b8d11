"""A proof by interval arithmetic that a square of the half-section is regular, or lies in the RDW.

The proof shares no code with the analysis it checks: it reads the chain's geometry from a Pinocchio model itself
(:func:`geometry_from_model`), covers the (theta2, theta3) joint domain with boxes (a quadtree, refined only where an
enclosure meets the square), and encloses on each box the tip's (rho, z) and the 3x3 positional Jacobian with outward
rounding (:mod:`orthorobots.proof.interval`).

The chain at theta1 = 0, in a frame F whose origin is on joint 1's axis and whose z axis is that axis::

    p(t2, t3) = o2 + R2 Rot(a2, t2) (t23 + R23 Rot(a3, t3) p3),      rho = hypot(p_x, p_y),  z = p_z
    J = [e_z x p, dp/dt2, dp/dt3]                                    (dp/dt2 = w2 x (p - o2), dp/dt3 = w3 x (p - o3))

With ``Rot(a, t) = a a^T + cos t (I - a a^T) + sin t [a]_x`` every coordinate of p and of its derivatives is
``f(t2)^T C g(t3)`` with ``f = (1, cos t2, sin t2)``, ``g = (1, cos t3, sin t3)`` and a 3x3 float matrix C per
coordinate (:attr:`ChainGeometry.coefficients`); the proof is exact for that trigonometric polynomial.

Box enclosures (centre c, radii r): FK in the mean-value form ``p(c) + [dp/dt2] [-r2, r2] + [dp/dt3] [-r3, r3]``
(intersected with the direct interval evaluation), and ``||J(t) - J(c)||_2 <= eps`` with
``eps = || |dJ/dt2| r2 + |dJ/dt3| r3 ||_F`` from interval second derivatives. By Weyl's inequality the singular values
of J(t) are within ``eps`` of those of J(c); those are computed by LAPACK and padded by :data:`SVD_PAD` times
sigma_max (the one step that rests on a floating-point error bound, LAPACK's backward stability, not on interval
arithmetic).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field, replace

import numpy as np
import pinocchio as pin
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from tqdm import tqdm

from orthorobots.exceptions import InvalidParameter
from orthorobots.proof import interval as iv
from orthorobots.robot.design import Design
from orthorobots.robot.model import build_model

__all__ = [
    "SVD_PAD",
    "ChainGeometry",
    "SquareProof",
    "geometry_from_design",
    "geometry_from_model",
    "prove_rdw",
    "prove_regular",
]

#: Relative padding of the floating-point singular values of J(c): ``|sigma_computed - sigma| <= SVD_PAD sigma_max``.
#: LAPACK's SVD is backward stable with an error of a small multiple of u ||J|| (u = 1.1e-16) for a 3x3 matrix.
SVD_PAD = 1e-12
_TWO_PI = 2.0 * math.pi
_INITIAL_LEVEL = 4  # 16 x 16 boxes to start
_MAX_LEVEL = 27  # box keys pack (level, i, j) in 5 + 28 + 28 bits
_GRID = 257  # witness points per side of a square
_MIN_SUBSQUARE = 2.0**-10  # smallest sub-square edge, relative to the square
_DEFAULT_MAX_BOXES = 400_000
_SPLIT = 16  # split a sub-square when violations inside it are this many times smaller than it


# ---------------------------------------------------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------------------------------------------------
def _rodrigues_parts(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(a a^T, I - a a^T, [a]_x)`` so that ``Rot(a, t) = P + cos t Q + sin t K``."""
    a = axis / np.linalg.norm(axis)
    p = np.outer(a, a)
    k = np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])
    return p, np.eye(3) - p, k


def _rotation(axis: np.ndarray, angle: float) -> np.ndarray:
    p, q, k = _rodrigues_parts(axis)
    return p + math.cos(angle) * q + math.sin(angle) * k


@dataclass(frozen=True, eq=False)
class ChainGeometry:
    """The positioning chain of three revolute joints, in frame F, lengths divided by :attr:`scale`.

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
    limits2, limits3 : tuple of float or None
        ``(lo, hi)`` for a limited joint (radians), ``None`` for an unlimited one (the circle, period 2 pi).
    scale : float
        The length unit: every length above is in units of ``scale`` model lengths.
    frame_origin, frame_rotation : ndarray
        F in the model's world frame (model lengths): ``world = frame_origin + frame_rotation @ (scale * p)``.
    names : tuple of str
        The three joint names and the tip frame.
    """

    o2: np.ndarray
    r2: np.ndarray
    a2: np.ndarray
    t23: np.ndarray
    r23: np.ndarray
    a3: np.ndarray
    p3: np.ndarray
    limits2: tuple[float, float] | None
    limits3: tuple[float, float] | None
    scale: float
    frame_origin: np.ndarray = field(default_factory=lambda: np.zeros(3))
    frame_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    names: tuple[str, ...] = ()

    def __post_init__(self) -> None:
        for name in ("o2", "a2", "t23", "a3", "p3"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3,) or not np.all(np.isfinite(value)):
                raise InvalidParameter(name, value, "a finite 3-vector")
            object.__setattr__(self, name, value)
        for name in ("r2", "r23"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (3, 3) or not np.allclose(value.T @ value, np.eye(3), atol=1e-9):
                raise InvalidParameter(name, value, "a 3x3 rotation matrix")
            object.__setattr__(self, name, value)
        for name in ("a2", "a3"):
            if not abs(np.linalg.norm(getattr(self, name)) - 1.0) < 1e-9:
                raise InvalidParameter(name, getattr(self, name), "a unit axis")
        for name in ("limits2", "limits3"):
            value = getattr(self, name)
            if value is not None:
                lo, hi = (float(v) for v in value)
                if not (math.isfinite(lo) and math.isfinite(hi) and 0 < hi - lo < _TWO_PI):
                    raise InvalidParameter(name, value, "None (unlimited) or (lo, hi) with 0 < hi - lo < 2 pi")
                object.__setattr__(self, name, (lo, hi))
        if not (math.isfinite(self.scale) and self.scale > 0):
            raise InvalidParameter("scale", self.scale, "a finite length > 0")
        object.__setattr__(self, "_coefficients", self._build_coefficients())

    def _build_coefficients(self) -> np.ndarray:
        p2, q2, k2 = _rodrigues_parts(self.a2)
        p3, q3, k3 = _rodrigues_parts(self.a3)
        u = np.stack([self.t23 + self.r23 @ p3 @ self.p3, self.r23 @ q3 @ self.p3, self.r23 @ k3 @ self.p3], axis=1)
        c = np.stack([self.r2 @ m @ u for m in (p2, q2, k2)], axis=1)  # c[k, i, j]
        c[:, 0, 0] += self.o2
        return c

    @property
    def coefficients(self) -> np.ndarray:
        """``C[k, i, j]``: coordinate k of p is ``sum_ij C[k, i, j] f_i(t2) g_j(t3)`` (scaled lengths)."""
        return self._coefficients  # type: ignore[attr-defined]

    def domain(self, joint: int) -> tuple[float, float]:
        """``(lo, width)`` of joint 2 or 3's box (``(0, 2 pi)`` when unlimited)."""
        limits = self.limits2 if joint == 2 else self.limits3
        return (0.0, _TWO_PI) if limits is None else (limits[0], limits[1] - limits[0])

    # -- plain floating-point evaluation (for tests and reports) --------------------------------------------------
    def position(self, t2: np.ndarray, t3: np.ndarray) -> np.ndarray:
        """Tip positions in F, model lengths, shape ``(N, 3)``."""
        f, g = _trig(np.atleast_1d(t2)), _trig(np.atleast_1d(t3))
        return self.scale * np.einsum("kij,in,jn->nk", self.coefficients, f, g)

    def jacobian(self, t2: np.ndarray, t3: np.ndarray) -> np.ndarray:
        """Positional Jacobians ``[e_z x p, dp/dt2, dp/dt3]`` in F, model lengths, shape ``(N, 3, 3)``."""
        f, g = _trig(np.atleast_1d(t2)), _trig(np.atleast_1d(t3))
        c = self.coefficients
        p = np.einsum("kij,in,jn->nk", c, f, g)
        p2 = np.einsum("kij,in,jn->nk", c, _D @ f, g)
        p3 = np.einsum("kij,in,jn->nk", c, f, _D @ g)
        col1 = np.stack([-p[:, 1], p[:, 0], np.zeros(len(p))], axis=1)
        return self.scale * np.stack([col1, p2, p3], axis=2)


#: f'(t) = D f(t) for f = (1, cos t, sin t).
_D = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]])


def _trig(t: np.ndarray) -> np.ndarray:
    return np.stack([np.ones_like(t), np.cos(t), np.sin(t)])


def _hypot_norm(v: np.ndarray) -> float:
    return math.hypot(*(float(x) for x in v))


def _joint_axis_local(model: pin.Model, data: pin.Data, joint: int) -> np.ndarray | None:
    """The unit axis of a one-dof revolute joint in its own frame, or None when the joint is not one."""
    jmodel = model.joints[joint]
    if jmodel.nv != 1:
        return None
    jac = pin.getJointJacobian(model, data, joint, pin.ReferenceFrame.LOCAL)[:, jmodel.idx_v]
    linear, angular = jac[:3], jac[3:]
    if not (abs(np.linalg.norm(angular) - 1.0) < 1e-9 and np.linalg.norm(linear) < 1e-9):
        return None
    return angular / np.linalg.norm(angular)


def _limits(model: pin.Model, joint: int, name: str) -> tuple[float, float] | None:
    jmodel = model.joints[joint]
    if jmodel.nq != 1:  # continuous joints (cos, sin) are unlimited
        return None
    lo = float(model.lowerPositionLimit[jmodel.idx_q])
    hi = float(model.upperPositionLimit[jmodel.idx_q])
    if not (math.isfinite(lo) and math.isfinite(hi)) or hi - lo >= _TWO_PI:
        return None
    if not hi > lo:
        raise InvalidParameter("joints", name, f"a joint whose position limits span an interval (got [{lo}, {hi}])")
    return (lo, hi)


def _ancestors(model: pin.Model, joint: int) -> set[int]:
    out = set()
    while joint > 0:
        joint = model.parents[joint]
        out.add(joint)
    return out


def geometry_from_model(model: pin.Model, joints: tuple[str, str, str], tip: str) -> ChainGeometry:
    """Extract the chain of ``joints`` (joint 1, 2, 3) to the frame ``tip`` from a Pinocchio model.

    Other joints are frozen at ``pinocchio.neutral(model)``. Joint 1's limits are ignored (they only restrict the
    revolution); joints 2 and 3 are limited when their bounds are finite and span less than 2 pi.

    Raises
    ------
    InvalidParameter
        ``joints`` when a name is unknown, repeated, not a one-dof revolute joint or not in series;
        ``tip`` when the frame is unknown, not after joint 3, or on the axes (the chain has no length).
    """
    joints = tuple(joints)
    if len(joints) != 3 or len(set(joints)) != 3:
        raise InvalidParameter("joints", joints, "three distinct joint names")
    known = [model.names[i] for i in range(1, model.njoints)]
    ids = []
    for name in joints:
        if not model.existJointName(name):
            raise InvalidParameter("joints", name, f"one of the model's joints: {', '.join(known)}")
        ids.append(model.getJointId(name))
    if not model.existFrame(tip):
        raise InvalidParameter("tip", tip, f"one of the model's frames: {', '.join(f.name for f in model.frames)}")
    frame_id = model.getFrameId(tip)
    data = model.createData()
    q = pin.neutral(model)
    pin.computeJointJacobians(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    axes = []
    for name, jid in zip(joints, ids, strict=True):
        axis = _joint_axis_local(model, data, jid)
        if axis is None:
            raise InvalidParameter("joints", name, "a revolute joint with one degree of freedom")
        axes.append(axis)
    tip_joint = model.frames[frame_id].parentJoint
    if ids[0] not in _ancestors(model, ids[1]) or ids[1] not in _ancestors(model, ids[2]):
        raise InvalidParameter("joints", joints, "joints in series: joint 1 before joint 2 before joint 3")
    if tip_joint != ids[2] and ids[2] not in _ancestors(model, tip_joint):
        raise InvalidParameter("tip", tip, f"a frame moved by joint {joints[2]}")
    placements = [data.oMi[j] for j in ids]
    o1 = np.array(placements[0].translation)
    w1 = placements[0].rotation @ axes[0]
    helper = np.eye(3)[int(np.argmin(np.abs(w1)))]
    ex = np.cross(helper, w1)
    ex /= np.linalg.norm(ex)
    rf = np.stack([ex, np.cross(w1, ex), w1], axis=1)
    m2, m3 = placements[1], placements[2]
    tip_world = np.array(data.oMf[frame_id].translation)
    o2 = rf.T @ (np.array(m2.translation) - o1)
    t23 = m2.rotation.T @ (np.array(m3.translation) - np.array(m2.translation))
    p3 = m3.rotation.T @ (tip_world - np.array(m3.translation))
    scale = _hypot_norm(o2) + _hypot_norm(t23) + _hypot_norm(p3)
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidParameter("tip", tip, "a tip off joint 1's axis (the chain has no length)")
    return ChainGeometry(
        o2=o2 / scale, r2=rf.T @ m2.rotation, a2=axes[1], t23=t23 / scale, r23=m2.rotation.T @ m3.rotation,
        a3=axes[2], p3=p3 / scale, limits2=_limits(model, ids[1], joints[1]), limits3=_limits(model, ids[2], joints[2]),
        scale=scale, frame_origin=o1, frame_rotation=rf, names=(*joints, tip))


def geometry_from_design(design: Design) -> ChainGeometry:
    """:func:`geometry_from_model` of the design's URDF model (joints ``joint1..3``, tip ``tip``).

    The model is built for the design scaled to a unit length sum (the URDF text holds 17 significant digits but
    not every exponent survives the URDF round trip, e.g. lengths of 1e-150), and the scale is multiplied back.
    """
    unit = design.length_scale
    geometry = geometry_from_model(build_model(design.scaled(1.0 / unit)).model, ("joint1", "joint2", "joint3"), "tip")
    return replace(geometry, scale=geometry.scale * unit)


# ---------------------------------------------------------------------------------------------------------------------
# Box enclosures
# ---------------------------------------------------------------------------------------------------------------------
@dataclass
class _Enclosures:
    """Per-box enclosures (scaled lengths), arrays of length N."""

    rho: iv.Interval
    z: iv.Interval
    nonsingular: np.ndarray  # sigma_min > 0 proven on the box
    kinv_lo: np.ndarray
    kinv_hi: np.ndarray
    det_sign: np.ndarray  # sign of det J(c) when proven, else 0


def _products(cos2: iv.Interval, sin2: iv.Interval, cos3: iv.Interval, sin3: iv.Interval) -> iv.Interval:
    """The nine products ``f_i g_j`` (index 3 i + j) as an Interval of shape (9, N)."""
    one = iv.Interval.point(np.ones_like(cos2.lo))
    f, g = (one, cos2, sin2), (one, cos3, sin3)
    parts = []
    for i in range(3):
        for j in range(3):
            parts.append(g[j] if i == 0 else f[i] if j == 0 else f[i] * g[j])
    return iv.Interval(np.stack([p.lo for p in parts]), np.stack([p.hi for p in parts]))


def _rows(coefficients: np.ndarray, a: int, b: int) -> np.ndarray:
    """Rows (3, 9) of the derivative d^a/dt2^a d^b/dt3^b of p, on the products f_i g_j."""
    da, db = np.linalg.matrix_power(_D, a), np.linalg.matrix_power(_D, b)
    return np.stack([(da.T @ coefficients[k] @ db).reshape(9) for k in range(3)])


class _Evaluator:
    """Enclosures over boxes of a geometry (coefficient rows precomputed)."""

    def __init__(self, geometry: ChainGeometry) -> None:
        c = geometry.coefficients
        self.center_rows = np.concatenate([_rows(c, 0, 0), _rows(c, 1, 0), _rows(c, 0, 1)])
        self.box_rows = np.concatenate([_rows(c, *ab) for ab in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))])

    def __call__(self, c2: np.ndarray, r2: np.ndarray, c3: np.ndarray, r3: np.ndarray) -> _Enclosures:
        zero = np.zeros_like(c2)
        centre = iv.dot(self.center_rows, _products(*iv.cos_sin(c2, zero), *iv.cos_sin(c3, zero)))
        box = iv.dot(self.box_rows, _products(*iv.cos_sin(c2, r2), *iv.cos_sin(c3, r3)))
        p_c, p2_c, p3_c = centre[0:3], centre[3:6], centre[6:9]
        p_b, p2_b, p3_b, p22, p23, p33 = (box[3 * k:3 * k + 3] for k in range(6))
        # FK: mean-value form, intersected with the direct evaluation.
        pos = (p_c + p2_b.times_symmetric(r2) + p3_b.times_symmetric(r3)).intersect(p_b)
        rho = iv.hypot(pos[0], pos[1])
        z = pos[2]
        # J(c) as an interval matrix; its midpoint Jm and radius.
        zeros = iv.Interval.point(np.zeros_like(c2))
        col1 = (-p_c[1], p_c[0], zeros)
        cols = [col1, tuple(p2_c[k] for k in range(3)), tuple(p3_c[k] for k in range(3))]
        jm = np.stack([np.stack([cols[j][i].mid for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        jrad = np.stack([np.stack([cols[j][i].rad for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        # |dJ/dt2| and |dJ/dt3| over the box (entrywise magnitudes), (N, 3, 3).
        d2 = [(p2_b[1].mag, p2_b[0].mag, np.zeros_like(c2)), tuple(p22[k].mag for k in range(3)),
              tuple(p23[k].mag for k in range(3))]
        d3 = [(p3_b[1].mag, p3_b[0].mag, np.zeros_like(c2)), tuple(p23[k].mag for k in range(3)),
              tuple(p33[k].mag for k in range(3))]
        m2 = np.stack([np.stack([d2[j][i] for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        m3 = np.stack([np.stack([d3[j][i] for j in range(3)], axis=-1) for i in range(3)], axis=-2)
        bound = m2 * r2[:, None, None] + m3 * r3[:, None, None] + jrad
        # Sums and products of non-negative floats, < 40 operations: relative error < 40 u; pad by 1e-12.
        eps = np.sqrt(np.sum(bound * bound, axis=(1, 2))) * (1 + 1e-12) + 1e-300
        sigma = np.linalg.svd(jm, compute_uv=False)
        smax, smin = sigma[:, 0], sigma[:, 2]
        e = (eps + SVD_PAD * smax) * (1 + 1e-12)
        nonsingular = smin - e > 0
        kinv_lo = np.maximum((smin - e) / (smax + e) * (1 - 1e-14), 0.0)
        with np.errstate(divide="ignore", invalid="ignore"):
            kinv_hi = np.where(smax - e > 0, np.minimum((smin + e) / (smax - e) * (1 + 1e-14), 1.0), 1.0)
        det = col1[0] * (cols[1][1] * cols[2][2] - cols[1][2] * cols[2][1]) \
            - col1[1] * (cols[1][0] * cols[2][2] - cols[1][2] * cols[2][0])
        det_sign = np.where(det.lo > 0, 1, np.where(det.hi < 0, -1, 0))
        return _Enclosures(rho, z, nonsingular, kinv_lo, kinv_hi, det_sign)


# ---------------------------------------------------------------------------------------------------------------------
# The box covering
# ---------------------------------------------------------------------------------------------------------------------
_DIRECTIONS = [(di, dj) for di in (-1, 0, 1) for dj in (-1, 0, 1) if (di, dj) != (0, 0)]


def _endpoints(level: np.ndarray, index: np.ndarray, lo: float, width: float) -> tuple[np.ndarray, np.ndarray]:
    step = width / np.exp2(level)  # exact: a power-of-two division
    return lo + index * step, lo + (index + 1) * step


class _Covering:
    """The leaves of a quadtree over the (theta2, theta3) domain and their enclosures.

    A box at ``level`` l with indices (i, j) is the closed dyadic box ``[i, i+1] x [j, j+1] * width / 2^l`` of the
    exact domain; its enclosures are computed on ``[c - r, c + r]`` with r padded to contain it despite the rounding
    of its float end points (and, on the circle, the gap between fl(2 pi) and 2 pi).
    """

    def __init__(self, geometry: ChainGeometry, max_boxes: int, progress: bool) -> None:
        self.evaluate = _Evaluator(geometry)
        (self.lo2, self.w2), (self.lo3, self.w3) = geometry.domain(2), geometry.domain(3)
        self.torus2, self.torus3 = geometry.limits2 is None, geometry.limits3 is None
        self.max_boxes = max_boxes
        self.evaluated = 0
        self.bar = tqdm(total=max_boxes, unit="box", disable=not progress, leave=False)
        n = 2**_INITIAL_LEVEL
        i, j = np.meshgrid(np.arange(n), np.arange(n), indexing="ij")
        self.level = np.full(n * n, _INITIAL_LEVEL, dtype=np.int64)
        self.i, self.j = i.ravel().astype(np.int64), j.ravel().astype(np.int64)
        self.enc = self._evaluate(self.level, self.i, self.j)

    def close(self) -> None:
        self.bar.close()

    def _evaluate(self, level: np.ndarray, i: np.ndarray, j: np.ndarray) -> dict[str, np.ndarray]:
        a2, b2 = _endpoints(level, i, self.lo2, self.w2)
        a3, b3 = _endpoints(level, j, self.lo3, self.w3)
        c2, c3 = 0.5 * a2 + 0.5 * b2, 0.5 * a3 + 0.5 * b3
        r2 = np.nextafter(np.maximum(b2 - c2, c2 - a2), np.inf) + 4e-16 * (np.abs(c2) + self.w2 + 1.0)
        r3 = np.nextafter(np.maximum(b3 - c3, c3 - a3), np.inf) + 4e-16 * (np.abs(c3) + self.w3 + 1.0)
        e = self.evaluate(c2, r2, c3, r3)
        self.evaluated += len(level)
        self.bar.update(min(len(level), max(self.bar.total - self.bar.n, 0)))
        return {"rho_lo": e.rho.lo, "rho_hi": e.rho.hi, "z_lo": e.z.lo, "z_hi": e.z.hi,
                "nonsingular": e.nonsingular, "kinv_lo": e.kinv_lo, "kinv_hi": e.kinv_hi, "det_sign": e.det_sign,
                "c2": c2, "c3": c3, "a2": a2, "b2": b2, "a3": a3, "b3": b3, "size": np.maximum(b2 - a2, b3 - a3)}

    def __len__(self) -> int:
        return len(self.level)

    def can_split(self, mask: np.ndarray) -> np.ndarray:
        return mask & (self.level < _MAX_LEVEL)

    def split(self, mask: np.ndarray) -> None:
        """Replace the boxes of ``mask`` by their four children."""
        keep = ~mask
        lv, i, j = self.level[mask] + 1, 2 * self.i[mask], 2 * self.j[mask]
        lv = np.repeat(lv, 4)
        i = (i[:, None] + np.array([0, 0, 1, 1])).ravel()
        j = (j[:, None] + np.array([0, 1, 0, 1])).ravel()
        new = self._evaluate(lv, i, j)
        self.level = np.concatenate([self.level[keep], lv])
        self.i, self.j = np.concatenate([self.i[keep], i]), np.concatenate([self.j[keep], j])
        self.enc = {k: np.concatenate([v[keep], new[k]]) for k, v in self.enc.items()}

    # -- relations between boxes and squares ------------------------------------------------------------------------
    def meets(self, square: tuple[float, float, float, float]) -> np.ndarray:
        r0, r1, z0, z1 = square
        e = self.enc
        return (e["rho_lo"] <= r1) & (e["rho_hi"] >= r0) & (e["z_lo"] <= z1) & (e["z_hi"] >= z0)

    def inside(self, square: tuple[float, float, float, float]) -> np.ndarray:
        r0, r1, z0, z1 = square
        e = self.enc
        return (e["rho_lo"] >= r0) & (e["rho_hi"] <= r1) & (e["z_lo"] >= z0) & (e["z_hi"] <= z1)

    def diameter(self) -> np.ndarray:
        e = self.enc
        return np.maximum(e["rho_hi"] - e["rho_lo"], e["z_hi"] - e["z_lo"])

    def on_face(self) -> np.ndarray:
        """Boxes touching a joint-limit face of the domain."""
        last = 2**self.level - 1
        face = np.zeros(len(self), dtype=bool)
        if not self.torus2:
            face |= (self.i == 0) | (self.i == last)
        if not self.torus3:
            face |= (self.j == 0) | (self.j == last)
        return face

    def edges(self, subset: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs of touching boxes (closed boxes sharing an edge or a corner, across the circle's wrap) in ``subset``.

        Every leaf looks up, for each of its 8 same-level neighbour cells, that cell and its ancestors among the
        leaves of ``subset``: an equal or larger touching leaf contains one of those cells, and a smaller touching
        leaf finds this one from its side. Returns indices into the covering, each pair once (u < v).
        """
        idx = np.flatnonzero(subset)
        if len(idx) == 0:
            return np.zeros(0, dtype=np.int64), np.zeros(0, dtype=np.int64)
        level, i, j = self.level[idx], self.i[idx], self.j[idx]
        keys = (level << 56) | (i << 28) | j
        order = np.argsort(keys)
        sorted_keys = keys[order]
        lmin, lmax = int(level.min()), int(level.max())
        us, vs = [], []
        n = np.left_shift(1, level)
        for di, dj in _DIRECTIONS:
            ni, nj = i + di, j + dj
            valid = np.ones(len(idx), dtype=bool)
            if self.torus2:
                ni = np.mod(ni, n)
            else:
                valid &= (ni >= 0) & (ni < n)
            if self.torus3:
                nj = np.mod(nj, n)
            else:
                valid &= (nj >= 0) & (nj < n)
            for k in range(lmax - lmin + 1):
                ok = valid & (level - k >= lmin)
                if not ok.any():
                    break
                key = ((level - k) << 56) | ((ni >> k) << 28) | (nj >> k)
                pos = np.minimum(np.searchsorted(sorted_keys, key), len(idx) - 1)
                hit = ok & (sorted_keys[pos] == key)
                us.append(np.flatnonzero(hit))
                vs.append(order[pos[hit]])
        u, v = np.concatenate(us), np.concatenate(vs)
        u, v = idx[u], idx[v]
        keep = u != v
        lo, hi = np.minimum(u[keep], v[keep]), np.maximum(u[keep], v[keep])
        pairs = np.sort(lo * len(self) + hi)  # sort-based de-duplication (faster here than np.unique's hashing)
        pairs = pairs[np.concatenate([[True], pairs[1:] != pairs[:-1]])]
        return pairs // len(self), pairs % len(self)

    def coverage(self, mask: np.ndarray, square: tuple[float, float, float, float]) -> tuple[np.ndarray, np.ndarray,
                                                                                               np.ndarray]:
        """How many boxes of ``mask`` have an enclosure containing each point of a grid of ``square``.

        Exact float comparisons (``searchsorted`` on the grid coordinates): a point counted 0 is contained in no
        enclosure of ``mask``. Returns (counts (G, G), grid rho (G,), grid z (G,)).
        """
        r0, r1, z0, z1 = square
        rg = np.clip(r0 + (r1 - r0) * np.arange(_GRID) / (_GRID - 1), r0, r1)
        zg = np.clip(z0 + (z1 - z0) * np.arange(_GRID) / (_GRID - 1), z0, z1)
        rg[-1], zg[-1] = r1, z1
        e = self.enc
        rg, zg = np.maximum.accumulate(rg), np.maximum.accumulate(zg)  # sorted, for searchsorted
        sel = mask & self.meets(square)
        ilo = np.searchsorted(rg, e["rho_lo"][sel], side="left")  # first point >= lo
        ihi = np.searchsorted(rg, e["rho_hi"][sel], side="right") - 1  # last point <= hi
        jlo = np.searchsorted(zg, e["z_lo"][sel], side="left")
        jhi = np.searchsorted(zg, e["z_hi"][sel], side="right") - 1
        ok = (ilo <= ihi) & (jlo <= jhi)
        ilo, ihi, jlo, jhi = ilo[ok], ihi[ok], jlo[ok], jhi[ok]
        diff = np.zeros((_GRID + 1, _GRID + 1), dtype=np.int64)
        np.add.at(diff, (ilo, jlo), 1)
        np.add.at(diff, (ihi + 1, jlo), -1)
        np.add.at(diff, (ilo, jhi + 1), -1)
        np.add.at(diff, (ihi + 1, jhi + 1), 1)
        counts = np.cumsum(np.cumsum(diff, axis=0), axis=1)[:_GRID, :_GRID]
        return counts, rg, zg


# ---------------------------------------------------------------------------------------------------------------------
# The proofs
# ---------------------------------------------------------------------------------------------------------------------
Square = tuple[float, float, float, float]  # (rho0, rho1, z0, z1)


@dataclass(frozen=True)
class SquareProof:
    """The outcome of a proof attempt on one square.

    Attributes
    ----------
    status : {"proved", "refuted", "undecided"}
    claim : str
        What "proved" means for this square, in words.
    square : tuple of tuple of float
        ``((rho0, rho1), (z0, z1))`` in model lengths.
    witness : tuple of float or None
        For "refuted": a point ``(rho, z)`` of the square (model lengths) that contradicts the claim.
    explanation : str
        What the witness shows, or why the proof is undecided, or how it was proved.
    boxes : int
        Joint-space boxes evaluated.
    smallest_box : float
        Width in radians of the smallest box (the largest of its two sides).
    seconds : float
    components : tuple of dict
        For RDW proofs, per proved sub-square: ``subsquare`` (model lengths), ``det_sign`` (the sign of det J on the
        connected set of good boxes that covers it) and ``configuration`` ``(theta2, theta3)`` inside that set.
    """

    status: str
    claim: str
    square: tuple[tuple[float, float], tuple[float, float]]
    witness: tuple[float, float] | None
    explanation: str
    boxes: int
    smallest_box: float
    seconds: float
    components: tuple[dict, ...] = ()

    @property
    def proved(self) -> bool:
        return self.status == "proved"


def _check_square(square) -> tuple[float, float, float, float]:
    if hasattr(square, "center") and hasattr(square, "edge"):
        try:
            (cr, cz), edge = (float(v) for v in square.center), float(square.edge)
        except (TypeError, ValueError):
            raise InvalidParameter("square", square, "an object with .center = (rho, z) and .edge") from None
        if not (math.isfinite(edge) and edge > 0):
            raise InvalidParameter("square", square, "a square with edge > 0")
        bounds = (cr - edge / 2, cr + edge / 2, cz - edge / 2, cz + edge / 2)
    else:
        try:
            (r0, r1), (z0, z1) = square
            bounds = tuple(float(v) for v in (r0, r1, z0, z1))
        except (TypeError, ValueError):
            raise InvalidParameter("square", square, "((rho0, rho1), (z0, z1)) or an object with .center and .edge") \
                from None
    r0, r1, z0, z1 = bounds
    if not all(math.isfinite(v) for v in bounds):
        raise InvalidParameter("square", square, "finite bounds")
    if not (r1 > r0 and z1 > z0):
        raise InvalidParameter("square", square, "a square with edge > 0 (rho0 < rho1 and z0 < z1)")
    if r0 < 0:
        raise InvalidParameter("square", square, "rho0 >= 0 (a square of the half-section)")
    return bounds


def _scaled(bounds: Square, scale: float) -> tuple[Square, Square]:
    """The square in scaled lengths, rounded outward (for proofs) and inward (for witnesses)."""
    s = np.array(bounds) / scale
    out = (np.nextafter(s[0], -np.inf), np.nextafter(s[1], np.inf), np.nextafter(s[2], -np.inf),
           np.nextafter(s[3], np.inf))
    inn = (np.nextafter(s[0], np.inf), np.nextafter(s[1], -np.inf), np.nextafter(s[2], np.inf),
           np.nextafter(s[3], -np.inf))
    return tuple(float(v) for v in out), tuple(float(v) for v in inn)


def _check_budget(max_boxes) -> int:
    if isinstance(max_boxes, bool) or not isinstance(max_boxes, (int, np.integer)) or max_boxes < 1:
        raise InvalidParameter("max_boxes", max_boxes, "an integer >= 1")
    return int(max_boxes)


def _as_pair(bounds: Square) -> tuple[tuple[float, float], tuple[float, float]]:
    return (bounds[0], bounds[1]), (bounds[2], bounds[3])


def _point(geometry: ChainGeometry, t2: float, t3: float) -> tuple[float, float]:
    p = geometry.position(np.array([t2]), np.array([t3]))[0]
    return float(math.hypot(p[0], p[1])), float(p[2])


def _singular_image(geometry: ChainGeometry, a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """Image (rho, z) of a zero of det J found by floating-point bisection on the segment from a to b (where det J
    has opposite signs): an illustration of the witness; the proof of the refutation is the sign change itself."""
    a_, b_ = np.array(a, dtype=float), np.array(b, dtype=float)

    def det(t: np.ndarray) -> float:
        return float(np.linalg.det(geometry.jacobian(t[:1], t[1:])[0]))

    da = det(a_)
    for _ in range(60):
        mid = 0.5 * (a_ + b_)
        dm = det(mid)
        if (dm > 0) == (da > 0):
            a_, da = mid, dm
        else:
            b_ = mid
    return _point(geometry, *(0.5 * (a_ + b_)))


def _refute_regular(cov: _Covering, geometry: ChainGeometry, s_in: Square) -> tuple[tuple[float, float], str] | None:
    e = cov.enc
    idx = np.flatnonzero(~e["nonsingular"] & cov.inside(s_in))
    if len(idx):
        t2 = np.concatenate([e["a2"][idx], e["a2"][idx], e["b2"][idx], e["b2"][idx], e["c2"][idx]])
        t3 = np.concatenate([e["a3"][idx], e["b3"][idx], e["a3"][idx], e["b3"][idx], e["c3"][idx]])
        zero = np.zeros_like(t2)
        sign = cov.evaluate(t2, zero, t3, zero).det_sign.reshape(5, len(idx))
        change = np.flatnonzero((sign == 1).any(axis=0) & (sign == -1).any(axis=0))
        if len(change):
            c = change[0]
            k = idx[c]
            ends = [(t2[q * len(idx) + c], t3[q * len(idx) + c]) for q in range(5)]
            pos = next(x for q, x in enumerate(ends) if sign[q, c] == 1)
            neg = next(x for q, x in enumerate(ends) if sign[q, c] == -1)
            box = f"[{e['a2'][k]:.6g}, {e['b2'][k]:.6g}] x [{e['a3'][k]:.6g}, {e['b3'][k]:.6g}]"
            return (_singular_image(geometry, pos, neg),
                    f"det J takes both signs (proven) on the joint box {box}, whose whole FK enclosure lies in the "
                    f"square: a singular configuration maps into the square")
    # Two touching boxes with images inside the square and proven opposite signs of det J at their centres: det J
    # vanishes on their (path-connected) union, which maps into the square. Catches zeros on box edges.
    inside = cov.inside(s_in)
    u, v = cov.edges(inside)
    change = np.flatnonzero(e["det_sign"][u] * e["det_sign"][v] == -1)
    if len(change):
        k, m = u[change[0]], v[change[0]]
        return (_singular_image(geometry, (e["c2"][k], e["c3"][k]), (e["c2"][m], e["c3"][m])),
                f"det J has proven opposite signs at ({e['c2'][k]:.6g}, {e['c3'][k]:.6g}) and "
                f"({e['c2'][m]:.6g}, {e['c3'][m]:.6g}), centres of two touching joint boxes whose FK enclosures lie in "
                f"the square: a singular configuration maps into the square")
    counts, rg, zg = cov.coverage(np.ones(len(cov), dtype=bool), s_in)
    holes = np.argwhere(counts == 0)
    if len(holes):
        a, b = holes[0]
        return ((float(rg[a] * geometry.scale), float(zg[b] * geometry.scale)),
                "no box's FK enclosure contains this point: no configuration reaches it")
    return None


def _claim_regular(geometry: ChainGeometry) -> str:
    limits = "" if geometry.limits2 is None and geometry.limits3 is None else \
        " and no configuration on a joint-limit face maps into it"
    return f"the square lies in the workspace and no singular configuration (det J = 0) maps into it{limits}"


def prove_regular(geometry: ChainGeometry, square, max_boxes: int = _DEFAULT_MAX_BOXES,
                  progress: bool = False) -> SquareProof:
    """Prove that ``square`` is singularity-free and inside the workspace, or refute it with a witness.

    Proved when every box not proven nonsingular (or touching a joint-limit face) has an FK enclosure disjoint from
    the square, and some box's FK enclosure lies inside it: FK of the singular set (and of the limit faces), which
    contains the workspace's boundary, then misses the connected square, one point of which is reachable.

    Parameters
    ----------
    geometry : ChainGeometry
    square : ((rho0, rho1), (z0, z1)) or object with ``.center`` and ``.edge``
        In model lengths.
    max_boxes : int
        Budget of evaluated boxes; "undecided" when it is used up.
    progress : bool
        Show a tqdm bar of boxes evaluated.

    Returns
    -------
    SquareProof

    Examples
    --------
    >>> from orthorobots.robot.design import preset
    >>> geometry = geometry_from_design(preset("fig12-C"))
    >>> prove_regular(geometry, ((3.0, 5.0), (-1.0, 1.0))).status
    'proved'
    >>> proof = prove_regular(geometry, ((7.0, 9.0), (-1.0, 1.0)))
    >>> proof.status, proof.explanation
    ('refuted', "no box's FK enclosure contains this point: no configuration reaches it")
    """
    bounds = _check_square(square)
    max_boxes = _check_budget(max_boxes)
    s_out, s_in = _scaled(bounds, geometry.scale)
    start = time.perf_counter()
    cov = _Covering(geometry, max_boxes, progress)
    claim = _claim_regular(geometry)

    def result(status: str, witness=None, explanation: str = "") -> SquareProof:
        return SquareProof(status, claim, _as_pair(bounds), witness, explanation, cov.evaluated,
                           float(cov.enc["size"].min()), time.perf_counter() - start)

    try:
        while True:
            e = cov.enc
            meets = cov.meets(s_out)
            problem = meets & (~e["nonsingular"] | cov.on_face())
            witness = bool(cov.inside(s_out).any())
            if witness and not problem.any():
                return result("proved", None, "every box whose FK enclosure meets the square is proven nonsingular")
            refuted = _refute_regular(cov, geometry, s_in)
            if refuted is not None:
                return result("refuted", *refuted)
            refine = problem.copy()
            if not witness and meets.any():
                refine |= meets & (cov.level == cov.level[meets].min())
            refine = cov.can_split(refine)
            if not refine.any() or cov.evaluated + 4 * int(refine.sum()) > max_boxes:
                return result("undecided", None, f"box budget used up ({cov.evaluated} of {max_boxes} boxes) with "
                              f"{int(problem.sum())} boxes not proven nonsingular whose enclosures meet the square")
            cov.split(refine)
    finally:
        cov.close()


def _components(gs: np.ndarray, u: np.ndarray, v: np.ndarray, n: int) -> np.ndarray:
    """Connected-component labels (-1 outside ``gs``) of the boxes of ``gs`` joined by the edges (u, v)."""
    labels = np.full(n, -1, dtype=np.int64)
    idx = np.flatnonzero(gs)
    if len(idx) == 0:
        return labels
    local = np.full(n, -1, dtype=np.int64)
    local[idx] = np.arange(len(idx))
    both = gs[u] & gs[v]
    graph = coo_matrix((np.ones(int(both.sum())), (local[u[both]], local[v[both]])), shape=(len(idx), len(idx)))
    _, lab = connected_components(graph, directed=False)
    labels[idx] = lab
    return labels


def _suspects(cov: _Covering, good: np.ndarray, bad: np.ndarray, counts: np.ndarray, rg: np.ndarray,
              zg: np.ndarray, limit: int = 16) -> np.ndarray:
    """Boxes to refine in search of a refutation: the boxes not proven bad whose enclosures contain one of the
    grid points of the square (at most ``limit``, the least covered ones) that no good box's enclosure contains."""
    nongood_counts = counts  # coverage by boxes not proven bad
    good_counts, _, _ = cov.coverage(good, (rg[0], rg[-1], zg[0], zg[-1]))
    points = np.argwhere(good_counts == 0)
    mask = np.zeros(len(cov), dtype=bool)
    if len(points) == 0:
        return mask
    order = np.argsort(nongood_counts[points[:, 0], points[:, 1]], kind="stable")[:limit]
    e = cov.enc
    for a, b in points[order]:
        r, z = rg[a], zg[b]
        mask |= ~bad & (e["rho_lo"] <= r) & (e["rho_hi"] >= r) & (e["z_lo"] <= z) & (e["z_hi"] >= z)
    return mask


def _children(s: Square) -> list[Square]:
    r0, r1, z0, z1 = s
    rm, zm = 0.5 * r0 + 0.5 * r1, 0.5 * z0 + 0.5 * z1
    return [(r0, rm, z0, zm), (r0, rm, zm, z1), (rm, r1, z0, zm), (rm, r1, zm, z1)]


def prove_rdw(geometry: ChainGeometry, square, kmin: float, posture: str = "any",
              max_boxes: int = _DEFAULT_MAX_BOXES, progress: bool = False) -> SquareProof:
    """Prove that every point of ``square`` has an IK solution with ``k^-1 > kmin``, or refute it with a witness.

    A box is *good* when it is proven nonsingular with a ``k^-1`` lower bound above ``kmin``. For a (sub-)square s,
    let ``G_s`` be the good boxes whose FK enclosure meets s; a connected component C of ``G_s`` (boxes touching by
    an edge or a corner, across the circle's wrap) is accepted when no box of C touches a non-good box whose
    enclosure meets s or a joint-limit face, and some box of C has its enclosure inside s. Then FK(C) contains s:
    FK is a local diffeomorphism on C, the boundary of FK(C) lies in FK(boundary of C), which misses s, and s is
    connected. With ``posture="any"`` the square may be split into sub-squares, each with its own component;
    ``posture="fixed"`` needs one component for the whole square (one connected IK branch with ``k^-1 > kmin``).

    Refuted by a point of the square contained in no FK enclosure of a box that is not proven bad
    (``k^-1`` upper bound < kmin): every IK solution of that point, if any, has ``k^-1 < kmin``.

    Parameters
    ----------
    geometry : ChainGeometry
    square : ((rho0, rho1), (z0, z1)) or object with ``.center`` and ``.edge``
        In model lengths.
    kmin : float
        Bound on ``k^-1``, 0 < kmin < 1.
    posture : {"any", "fixed"}
    max_boxes : int
    progress : bool

    Returns
    -------
    SquareProof

    Examples
    --------
    >>> from orthorobots.robot.design import preset
    >>> geometry = geometry_from_design(preset("fig12-C"))
    >>> proof = prove_rdw(geometry, ((3.0, 4.0), (-0.5, 0.5)), kmin=0.25)
    >>> proof.status, proof.components[0]["det_sign"] in (-1, 1)
    ('proved', True)
    """
    bounds = _check_square(square)
    try:
        kmin_ok = 0 < float(kmin) < 1
    except (TypeError, ValueError):
        kmin_ok = False
    if not kmin_ok:
        raise InvalidParameter("kmin", kmin, "a number with 0 < kmin < 1")
    kmin = float(kmin)
    if posture not in ("any", "fixed"):
        raise InvalidParameter("posture", posture, "'any' (the paper's rule) or 'fixed' (one IK branch)")
    max_boxes = _check_budget(max_boxes)
    s_out, s_in = _scaled(bounds, geometry.scale)
    start = time.perf_counter()
    cov = _Covering(geometry, max_boxes, progress)
    if posture == "any":
        claim = f"every point of the square has an IK solution with k^-1 > {kmin:g}"
    else:
        claim = f"one connected set of configurations with k^-1 > {kmin:g} (one IK branch) covers the square"
    pending = [s_out]
    done: list[dict] = []
    min_edge = _MIN_SUBSQUARE * max(s_out[1] - s_out[0], s_out[3] - s_out[2])

    def result(status: str, witness=None, explanation: str = "") -> SquareProof:
        return SquareProof(status, claim, _as_pair(bounds), witness, explanation, cov.evaluated,
                           float(cov.enc["size"].min()), time.perf_counter() - start, tuple(done))

    try:
        while True:
            e = cov.enc
            n = len(cov)
            good = e["nonsingular"] & (e["kinv_lo"] > kmin)
            bad = e["kinv_hi"] < kmin
            face = cov.on_face()
            u, v = cov.edges(cov.meets(s_out))
            diameter = cov.diameter()
            refine = np.zeros(n, dtype=bool)
            still = []
            for s in pending:
                ms = cov.meets(s)
                inside = cov.inside(s)
                gs, ngs = good & ms, ~good & ms
                a, b = gs[u] & ngs[v], gs[v] & ngs[u]
                tainted = gs & face
                tainted[u[a]] = True
                tainted[v[b]] = True
                partners = np.zeros(n, dtype=bool)
                partners[v[a]] = True
                partners[u[b]] = True
                labels = _components(gs, u, v, n)
                ncomp = int(labels.max()) + 1
                has_inside = np.zeros(ncomp, dtype=bool)
                has_taint = np.zeros(ncomp, dtype=bool)
                has_inside[labels[gs & inside]] = True
                has_taint[labels[tainted]] = True
                accepted = np.flatnonzero(has_inside & ~has_taint)
                if len(accepted):
                    k = np.flatnonzero((labels == accepted[0]) & inside)[0]
                    done.append({"subsquare": _as_pair(tuple(float(x) * geometry.scale for x in s)),
                                 "det_sign": int(e["det_sign"][k]),
                                 "configuration": (float(e["c2"][k]), float(e["c3"][k]))})
                    continue
                violation = tainted | partners
                cand = violation | (~good & ~bad & ms)
                tainted_comp = np.zeros(n, dtype=bool)
                tainted_comp[gs] = has_taint[labels[gs]]
                edge = max(s[1] - s[0], s[3] - s[2])
                # No clean component reaches inside s: shrink the enclosures of the clean components, or of all the
                # boxes meeting s when no component reaches inside s either.
                pool = np.zeros(n, dtype=bool)
                if (gs & ~tainted_comp).any():
                    pool = gs & ~tainted_comp
                elif not has_inside.any():
                    pool = gs if gs.any() else ms
                if pool.any():
                    large = pool & (diameter > edge / 2)
                    cand |= large if large.any() else pool & (cov.level == cov.level[pool].min())
                if violation.any():  # good boxes straddling s in tainted components, much coarser than the taint
                    finest = int(cov.level[violation].max())
                    cand |= tainted_comp & ~inside & (cov.level < finest - 3)
                refine |= cand
                # A k^-1 = kmin curve seems to cross s (small violating boxes inside it): split s.
                crossing = violation & inside & (diameter < edge / _SPLIT)
                if posture == "any" and crossing.any() and edge / 2 >= min_edge:
                    still.extend(_children(s))
                else:
                    still.append(s)
            pending = still
            if not pending:
                return result("proved", None, f"{len(done)} sub-square(s), each covered by one connected set of "
                              "good boxes")
            counts, rg, zg = cov.coverage(~bad, s_in)
            holes = np.argwhere(counts == 0)
            if len(holes):
                a_, b_ = holes[0]
                point = (float(rg[a_] * geometry.scale), float(zg[b_] * geometry.scale))
                reach, _, _ = cov.coverage(np.ones(n, dtype=bool), s_in)
                what = "no configuration reaches it" if reach[a_, b_] == 0 else \
                    f"every box whose FK enclosure contains it has k^-1 < {kmin:g}: every IK solution is worse"
                return result("refuted", point, what)
            refine |= _suspects(cov, good, bad, counts, rg, zg)
            refine = cov.can_split(refine)
            if not refine.any() or cov.evaluated + 4 * int(refine.sum()) > max_boxes:
                first = _as_pair(tuple(float(x) * geometry.scale for x in pending[0]))
                return result("undecided", None, f"box budget used up ({cov.evaluated} of {max_boxes} boxes), "
                              f"{len(pending)} sub-square(s) unproven, the first {first}")
            cov.split(refine)
    finally:
        cov.close()
