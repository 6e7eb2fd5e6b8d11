"""Any 3R positioning chain of any robot (URDF / Pinocchio model) as a
:class:`~orthorobots.analysis.workspace.Workspace`:
kinematics, numeric IK and traced singular curves, analysed by the same pipeline as a DH design
(:func:`orthorobots.analysis.pipeline.analyze`).

Three revolute joints of a Pinocchio model are chosen (base to tip) with a tip frame; every other joint is frozen at
its neutral configuration (``pinocchio.neutral``).  The section is taken about the axis of the FIRST chosen joint:
positions are expressed in a frame ``F`` whose origin is that joint's origin and whose z axis is its axis, so that
``rho`` is the distance from the axis and ``z`` the coordinate along it.  Since theta1 only rotates the tip about that
axis, everything is computed at theta1 = 0 over ``(theta2, theta3)``.

Kinematics.  The placements at the neutral configuration are read once from Pinocchio; the tip position is then the
product ``o2 + R_F2 Rot(a2, theta2) (t23 + R23 Rot(a3, theta3) p3)`` evaluated in vectorised numpy, and the 3x3
positional Jacobian has the columns ``e_z x p``, ``w2 x (p - o2)`` and ``w3 x (p - o3)``.  The tests hold both to
Pinocchio's ``framesForwardKinematics`` and ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED).

Inverse kinematics.  No closed form applies, so each ``(rho, z)`` is solved by damped Newton steps on the smooth
residual ``(x^2 + y^2 - rho^2, z_tip - z)`` over ``(theta2, theta3)`` from an ``m x m`` grid of seeds, all points and
seeds at once; converged solutions inside the joint limits are deduplicated on the joint torus.

Singular curves.  ``det J`` is sampled on a joint grid over the allowed box, its zero level is traced by marching
squares (contourpy), and every vertex is projected onto ``det J = 0`` by Newton steps along the gradient; segments
whose images are farther apart than the target spacing are subdivided and projected again.  Only sign-changing
zeros are traced (the generic case; a double zero such as the ``c3^2`` factor of type C is not).  With joint limits
the images of the edges of the allowed box are added to the obstacles: crossing them changes the number of
solutions just as a singular curve does.

Joint limits.  A chosen joint is *limited* when the model's bounds are finite and span less than a full turn
(``upper - lower < 2 pi``); otherwise it is unlimited and its angle ranges over ``[-pi, pi)``.  The first joint's
limits only restrict the revolution of the section, not the section itself; they are reported, not used.

Degenerate chains are refused when they are built (:class:`~orthorobots.exceptions.InvalidParameter`, naming the
defect): repeated joints, joints that are not three distinct revolute joints in series above the tip, a tip on the
last joint's axis, and a positional Jacobian that is rank deficient everywhere (e.g. three parallel axes).
"""

from __future__ import annotations

import contextlib
import math
import os
import sys
import tempfile
from dataclasses import dataclass, field, replace
from pathlib import Path

import contourpy
import numpy as np

from orthorobots.analysis.singular import SingularCurves, det_gradient, project_onto_singular
from orthorobots.exceptions import InvalidParameter

__all__ = [
    "ROBOT_CHAINS",
    "Chain",
    "chain_from_model",
    "chain_from_robot",
    "chain_from_urdf",
    "chain_section_ik",
    "chain_singular_curves",
]

#: Default positioning chains of example-robot-data robots: (joints, tip frame).  UR5/UR10: the first three joints,
#: tip at the wrist-1 frame (on the wrist-1 axis).  Panda: joints 1, 2, 4 (joint 3, the upper-arm roll, frozen at
#: 0), tip at ``panda_link5`` whose origin is where the axes of joints 5 and 6 meet; joints 2 and 4 are limited.
ROBOT_CHAINS = {
    "ur5": (("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"), "wrist_1_link"),
    "ur10": (("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"), "wrist_1_link"),
    "panda": (("panda_joint1", "panda_joint2", "panda_joint4"), "panda_link5"),
}
_TWO_PI = 2.0 * math.pi


# -- geometry helpers ----------------------------------------------------------------------------------------------
def _rodrigues(axis: np.ndarray, theta) -> np.ndarray:
    """Rotation matrices about the unit ``axis`` by ``theta`` (any shape): ``(..., 3, 3)``."""
    theta = np.asarray(theta, dtype=float)
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    s, c = np.sin(theta)[..., None, None], np.cos(theta)[..., None, None]
    return np.eye(3) + s * k + (1.0 - c) * (k @ k)


def _orthonormal_frame(z_axis: np.ndarray) -> np.ndarray:
    z_axis = z_axis / np.linalg.norm(z_axis)
    helper = np.array([1.0, 0.0, 0.0]) if abs(z_axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x_axis = helper - helper.dot(z_axis) * z_axis
    x_axis /= np.linalg.norm(x_axis)
    return np.column_stack([x_axis, np.cross(z_axis, x_axis), z_axis])


@dataclass(frozen=True)
class Chain:
    """A 3R positioning chain extracted from a Pinocchio model (see the module notes).

    Attributes
    ----------
    robot : str
        Name of the robot (model name, or the example-robot-data name).
    joints : tuple of str
        The three chosen joints, base to tip.
    tip : str
        The tip frame.
    limits : tuple of (float, float) or None
        Allowed interval of each chosen joint, ``None`` when unlimited.
    box : numpy.ndarray, shape (2, 2)
        ``[[lo2, hi2], [lo3, hi3]]``: the ranges of theta2 and theta3 used by the analysis.
    """

    robot: str
    joints: tuple[str, str, str]
    tip: str
    limits: tuple
    box: np.ndarray
    frame: np.ndarray = field(repr=False)  # 4x4 placement of F in the world (neutral configuration)
    o2: np.ndarray = field(repr=False)
    r_f2: np.ndarray = field(repr=False)
    a2: np.ndarray = field(repr=False)
    t23: np.ndarray = field(repr=False)
    r23: np.ndarray = field(repr=False)
    a3: np.ndarray = field(repr=False)
    p3: np.ndarray = field(repr=False)
    model: object = field(repr=False, compare=False)
    #: Length unit of the vectors above, in the model's units (1 unless :meth:`normalized`).
    unit: float = 1.0
    #: Newton seeds per joint of the numeric IK.
    seeds: int = 6

    design = None
    backend = "chain"

    @property
    def label(self) -> str:
        return f"{self.robot}: {', '.join(self.joints)} -> {self.tip}"

    @property
    def length_scale(self) -> float:
        """A reach-sized length: the sum of the distances between the joint origins and the tip."""
        return float(np.linalg.norm(self.o2) + np.linalg.norm(self.t23) + np.linalg.norm(self.p3))

    # -- the Workspace protocol -----------------------------------------------------------------------------------
    def normalized(self) -> Chain:
        """The chain with lengths divided by :attr:`length_scale` (the Pinocchio cross-checks keep model units)."""
        scale = self.length_scale
        return replace(self, o2=self.o2 / scale, t23=self.t23 / scale, p3=self.p3 / scale, unit=self.unit * scale)

    def reach(self) -> tuple[float, float, float]:
        """``(rho_max, z_min, z_max)`` over the joint box."""
        return _reach(self)

    def jacobians(self, theta2, theta3) -> np.ndarray:
        return self.jacobian(np.ravel(theta2), np.ravel(theta3))

    def section_ik(self, rho, z):
        return chain_section_ik(self, rho, z, seeds=self.seeds)

    def singular_curves(self, spacing: float) -> SingularCurves:
        return chain_singular_curves(self, spacing)

    def describe(self) -> dict:
        return {"robot": self.robot, "joints": list(self.joints), "tip": self.tip,
                "joint_limits": {name: (list(lim) if lim is not None else None)
                                 for name, lim in zip(self.joints, self.limits, strict=True)},
                "ik_seeds": self.seeds ** 2}

    # -- vectorised kinematics at theta1 = 0, in F ---------------------------------------------------------------
    def _parts(self, theta2, theta3):
        theta2, theta3 = np.broadcast_arrays(np.asarray(theta2, float), np.asarray(theta3, float))
        rot2 = self.r_f2 @ _rodrigues(self.a2, theta2)  # (..., 3, 3)
        rot3 = self.r23 @ _rodrigues(self.a3, theta3)
        local = self.t23 + np.einsum("...ij,j->...i", rot3, self.p3)
        p = self.o2 + np.einsum("...ij,...j->...i", rot2, local)
        o3 = self.o2 + np.einsum("...ij,j->...i", rot2, self.t23)
        w2 = np.broadcast_to(self.r_f2 @ self.a2, p.shape)
        w3 = np.einsum("...ij,j->...i", rot2 @ self.r23, self.a3)
        return p, o3, w2, w3

    def position(self, theta2, theta3) -> np.ndarray:
        """Tip position in F at theta1 = 0: ``(..., 3)``."""
        return self._parts(theta2, theta3)[0]

    def section_point(self, theta2, theta3):
        """``(rho, z)`` of the tip."""
        p = self.position(theta2, theta3)
        return np.hypot(p[..., 0], p[..., 1]), p[..., 2]

    def jacobian(self, theta2, theta3) -> np.ndarray:
        """3x3 positional Jacobian in F axes at theta1 = 0, columns d/dtheta1..3: ``(..., 3, 3)``."""
        p, o3, w2, w3 = self._parts(theta2, theta3)
        ez = np.zeros_like(p)
        ez[..., 2] = 1.0
        return np.stack([np.cross(ez, p), np.cross(w2, p - self.o2), np.cross(w3, p - o3)], axis=-1)

    def det(self, theta2, theta3):
        """``det J``."""
        return np.linalg.det(self.jacobian(theta2, theta3))

    def allowed(self, theta2, theta3) -> np.ndarray:
        """True where both angles are inside the box (angles as given, no wrapping)."""
        (lo2, hi2), (lo3, hi3) = self.box
        return (theta2 >= lo2) & (theta2 <= hi2) & (theta3 >= lo3) & (theta3 <= hi3)

    def wrap(self, theta2, theta3):
        """Angles mapped into ``[lo, lo + 2 pi)`` of each joint's box."""
        lo2, lo3 = self.box[0, 0], self.box[1, 0]
        return np.mod(theta2 - lo2, _TWO_PI) + lo2, np.mod(theta3 - lo3, _TWO_PI) + lo3

    # -- Pinocchio, for cross-checks ------------------------------------------------------------------------------
    def pinocchio_configuration(self, q3) -> np.ndarray:
        """The model's configuration with the chosen joints at ``q3 = (theta1, theta2, theta3)``."""
        import pinocchio as pin

        model = self.model
        v = np.zeros(model.nv)
        for name, angle in zip(self.joints, q3, strict=True):
            v[model.idx_vs[model.getJointId(name)]] = angle
        return pin.integrate(model, pin.neutral(model), v)

    def pinocchio_positions(self, q3s) -> np.ndarray:
        """Tip positions in F from Pinocchio's forward kinematics, for rows ``(theta1, theta2, theta3)``."""
        import pinocchio as pin

        model = self.model
        data = model.createData()
        frame = model.getFrameId(self.tip)
        inv = np.linalg.inv(self.frame)
        out = np.empty((len(q3s), 3))
        for i, q3 in enumerate(np.atleast_2d(q3s)):
            pin.framesForwardKinematics(model, data, self.pinocchio_configuration(q3))
            out[i] = inv[:3, :3] @ data.oMf[frame].translation + inv[:3, 3]
        return out / self.unit

    def pinocchio_jacobians(self, q3s) -> np.ndarray:
        """3x3 positional Jacobians in F axes from ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED)."""
        import pinocchio as pin

        model = self.model
        data = model.createData()
        frame = model.getFrameId(self.tip)
        cols = [model.idx_vs[model.getJointId(name)] for name in self.joints]
        rot = self.frame[:3, :3].T
        out = np.empty((len(q3s), 3, 3))
        for i, q3 in enumerate(np.atleast_2d(q3s)):
            jac = pin.computeFrameJacobian(model, data, self.pinocchio_configuration(q3), frame,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            out[i] = rot @ jac[:3, cols]
        return out / self.unit


def chain_from_model(model, joints, tip: str, robot: str | None = None) -> Chain:
    """Extract the positioning chain ``joints`` (three revolute joint names, base to tip) and ``tip`` (a frame name)
    of a Pinocchio ``model``.

    Raises
    ------
    InvalidParameter
        For an unknown joint or frame, a joint that is not revolute or has no axis, a repeated joint, joints that
        are not one serial chain ending before the tip, a tip on the last joint's axis, or a chain whose positional
        Jacobian is rank deficient everywhere (e.g. three parallel axes).
    """
    import pinocchio as pin

    joints = tuple(joints)
    if len(joints) != 3:
        raise InvalidParameter("joints", ",".join(joints), "exactly three joint names, base to tip")
    repeated = sorted({name for name in joints if joints.count(name) > 1})
    if repeated:
        raise InvalidParameter("joints", ",".join(joints),
                               f"three distinct joints ({repeated[0]!r} is given more than once)")
    names = [model.names[i] for i in range(1, model.njoints)]
    ids = []
    for name in joints:
        if name not in names:
            raise InvalidParameter("joints", name, f"a joint of the model: {', '.join(names)}")
        jid = model.getJointId(name)
        if model.nvs[jid] != 1 or "R" not in model.joints[jid].shortname().replace("JointModel", "")[:2]:
            raise InvalidParameter("joints", name, "a revolute joint (one degree of freedom)")
        ids.append(jid)
    frames = [f.name for f in model.frames]
    if not model.existFrame(tip):
        raise InvalidParameter("tip", tip, f"a frame of the model: {', '.join(frames)}")
    fid = model.getFrameId(tip)
    parent = model.frames[fid].parentJoint
    if not (ids[0] in model.supports[ids[1]] and ids[1] in model.supports[ids[2]]
            and ids[2] in model.supports[parent]):
        raise InvalidParameter("joints", ",".join(joints), f"joints of one serial chain, base to tip, above {tip!r}")
    data = model.createData()
    q0 = pin.neutral(model)
    pin.framesForwardKinematics(model, data, q0)
    pin.computeJointJacobians(model, data, q0)
    axes = []
    for name, jid in zip(joints, ids, strict=True):
        local = pin.getJointJacobian(model, data, jid, pin.ReferenceFrame.LOCAL)[3:, model.idx_vs[jid]]
        norm = float(np.linalg.norm(local))
        if not (math.isfinite(norm) and norm > 1e-12):
            raise InvalidParameter("joints", name, "a revolute joint with a non-zero axis")
        axes.append(local / norm)
    place = [data.oMi[jid].homogeneous for jid in ids]
    frame = np.eye(4)
    frame[:3, :3] = _orthonormal_frame(place[0][:3, :3] @ axes[0])
    frame[:3, 3] = place[0][:3, 3]
    f2 = np.linalg.inv(frame) @ place[1]
    t23 = np.linalg.inv(place[1]) @ place[2]
    tip_world = data.oMf[fid].homogeneous
    p3 = (np.linalg.inv(place[2]) @ tip_world)[:3, 3]
    limits, box = [], []
    for k, jid in enumerate(ids):
        iq = model.idx_qs[jid]
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if model.nqs[jid] == 1 and not lo < hi:
            raise InvalidParameter("joints", joints[k], f"a joint whose limits have lower < upper (the model has "
                                   f"lower = {lo:g}, upper = {hi:g})")
        limited = model.nqs[jid] == 1 and math.isfinite(lo) and math.isfinite(hi) and hi - lo < _TWO_PI - 1e-9
        limits.append((lo, hi) if limited else None)
        if k:
            box.append([lo, hi] if limited else [-math.pi, math.pi])
    chain = Chain(robot=robot or model.name, joints=joints, tip=tip, limits=tuple(limits), box=np.array(box),
                  frame=frame, o2=f2[:3, 3], r_f2=f2[:3, :3], a2=axes[1], t23=t23[:3, 3], r23=t23[:3, :3],
                  a3=axes[2], p3=p3, model=model)
    _check_not_degenerate(chain)
    return chain


def _check_not_degenerate(chain: Chain) -> None:
    """Refuse chains that cannot position a point: tip on the last axis, or rank-deficient everywhere."""
    scale = chain.length_scale
    if not (math.isfinite(scale) and scale > 0):
        raise InvalidParameter("tip", chain.tip, "a tip away from the chain's joints (all lengths are zero)")
    if np.linalg.norm(np.cross(chain.a3, chain.p3)) <= 1e-9 * scale:
        raise InvalidParameter("tip", chain.tip, f"a frame off the axis of the last joint {chain.joints[2]!r} "
                               "(a tip on that axis does not move with it)")
    rng = np.random.default_rng(0)
    (lo2, hi2), (lo3, hi3) = chain.box
    t2, t3 = rng.uniform(lo2, hi2, 256), rng.uniform(lo3, hi3, 256)
    sigma = np.linalg.svd(chain.normalized().jacobian(t2, t3), compute_uv=False)
    if float(np.max(sigma[:, 2] / np.maximum(sigma[:, 0], 1e-300))) < 1e-9:
        raise InvalidParameter("joints", ",".join(chain.joints), "joints whose positional Jacobian has full rank "
                               "somewhere (this chain is singular everywhere, e.g. three parallel axes)")


@contextlib.contextmanager
def _captured_stderr():
    """Capture what C++ code (urdfdom) writes to file descriptor 2; yields a function returning its lines."""
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as sink:
        os.dup2(sink.fileno(), 2)
        lines: list[str] = []
        try:
            yield lambda: lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            sink.seek(0)
            lines += [line.strip() for line in sink.read().decode("utf-8", "replace").splitlines() if line.strip()]


def chain_from_urdf(urdf, joints, tip: str, robot: str | None = None) -> Chain:
    """The chain of a URDF given as a path or as XML text."""
    import pinocchio as pin

    text = str(urdf)
    inline = text.lstrip().startswith("<")
    if not inline and not Path(text).is_file():
        raise InvalidParameter("urdf", text, "an existing URDF file")
    with _captured_stderr() as said:
        try:
            model = pin.buildModelFromXML(text) if inline else pin.buildModelFromUrdf(text)
        except (ValueError, RuntimeError) as error:
            model, failure = None, str(error)
    if model is None:
        shown = "the URDF text" if inline else text
        detail = " ".join(said()[0:1]) or failure
        raise InvalidParameter("urdf", shown, f"a URDF that Pinocchio can read ({detail.strip()})")
    return chain_from_model(model, joints, tip, robot=robot)


def chain_from_robot(name: str, joints=None, tip: str | None = None) -> Chain:
    """The chain of an example-robot-data robot; ``joints`` and ``tip`` default to :data:`ROBOT_CHAINS`."""
    import example_robot_data

    try:
        loaded = example_robot_data.load(name)
    except Exception as error:  # the loader raises ValueError with the list of robots
        raise InvalidParameter("robot", name, f"an example-robot-data robot ({error})") from None
    default = ROBOT_CHAINS.get(name)
    if joints is None or tip is None:
        if default is None:
            raise InvalidParameter("joints", None, f"--joints and --tip for {name!r} (defaults exist for "
                                   f"{', '.join(ROBOT_CHAINS)})")
        joints = default[0] if joints is None else joints
        tip = default[1] if tip is None else tip
    return chain_from_model(loaded.model, joints, tip, robot=name)


# -- numeric inverse kinematics ------------------------------------------------------------------------------------
def chain_section_ik(chain: Chain, rho, z, seeds: int = 6, iterations: int = 40, max_solutions: int = 4):
    """All ``(theta2, theta3)`` inside the joint box that put the tip at ``(rho, z)``, by Newton from seeds.

    Parameters
    ----------
    chain : Chain
    rho, z : array_like, shape (n,)
    seeds : int
        Seeds per joint (``seeds**2`` starts per point on a regular grid of the box).
    iterations : int
        Newton steps.
    max_solutions : int
        Columns of the result (a 3R positioning chain has at most 4 solutions of a section point).

    Returns
    -------
    theta2, theta3 : numpy.ndarray, shape (n, max_solutions)
        NaN-padded, valid first.
    count : numpy.ndarray of int, shape (n,)
    """
    rho = np.ravel(np.asarray(rho, dtype=float))
    z = np.ravel(np.asarray(z, dtype=float))
    n = len(rho)
    scale = max(chain.length_scale, 1e-9)
    (lo2, hi2), (lo3, hi3) = chain.box
    g2 = lo2 + (np.arange(seeds) + 0.5) * (hi2 - lo2) / seeds
    g3 = lo3 + (np.arange(seeds) + 0.5) * (hi3 - lo3) / seeds
    s2, s3 = (a.ravel() for a in np.meshgrid(g2, g3))
    m = len(s2)
    t2 = np.tile(s2, n)
    t3 = np.tile(s3, n)
    tr = np.repeat(rho, m)
    tz = np.repeat(z, m)
    active = np.arange(n * m)
    tol = 1e-12 * scale
    converged = np.zeros(n * m, dtype=bool)
    for _ in range(iterations):
        a2, a3 = t2[active], t3[active]
        p, o3, w2, w3 = chain._parts(a2, a3)
        c2, c3 = np.cross(w2, p - chain.o2), np.cross(w3, p - o3)
        f1 = (p[:, 0] ** 2 + p[:, 1] ** 2 - tr[active] ** 2) / (2 * scale)
        f2 = p[:, 2] - tz[active]
        j11 = (p[:, 0] * c2[:, 0] + p[:, 1] * c2[:, 1]) / scale
        j12 = (p[:, 0] * c3[:, 0] + p[:, 1] * c3[:, 1]) / scale
        j21, j22 = c2[:, 2], c3[:, 2]
        done = np.hypot(f1, f2) < tol
        converged[active[done]] = True
        keep = ~done
        if not keep.any():
            active = active[keep]
            break
        # Levenberg-Marquardt step with a small damping, clipped to 0.5 rad.
        lam = 1e-10 + 1e-3 * (f1 * f1 + f2 * f2)
        a11, a12, a22 = j11 * j11 + j21 * j21 + lam, j11 * j12 + j21 * j22, j12 * j12 + j22 * j22 + lam
        b1, b2 = j11 * f1 + j21 * f2, j12 * f1 + j22 * f2
        det = a11 * a22 - a12 * a12
        d2 = -(a22 * b1 - a12 * b2) / det
        d3 = -(a11 * b2 - a12 * b1) / det
        size = np.maximum(np.hypot(d2, d3) / 0.5, 1.0)
        t2[active[keep]] = a2[keep] + d2[keep] / size[keep]
        t3[active[keep]] = a3[keep] + d3[keep] / size[keep]
        active = active[keep]
    w2_, w3_ = chain.wrap(t2, t3)
    ok = converged & chain.allowed(w2_, w3_)
    w2_ = np.where(ok, w2_, np.nan).reshape(n, m)
    w3_ = np.where(ok, w3_, np.nan).reshape(n, m)
    return _dedupe_solutions(chain, w2_, w3_, max_solutions)


def _dedupe_solutions(chain: Chain, t2: np.ndarray, t3: np.ndarray, columns: int, tol: float = 1e-6):
    """Keep one of every group of solutions within ``tol`` (radians, on the torus) in each row."""
    m = t2.shape[1]
    order = np.argsort(np.isnan(t2), axis=1, kind="stable")
    t2 = np.take_along_axis(t2, order, axis=1)
    t3 = np.take_along_axis(t3, order, axis=1)
    valid = np.isfinite(t2)
    d2 = np.abs(np.angle(np.exp(1j * (t2[:, :, None] - t2[:, None, :]))))
    d3 = np.abs(np.angle(np.exp(1j * (t3[:, :, None] - t3[:, None, :]))))
    same = (np.maximum(d2, d3) < tol) & valid[:, :, None] & valid[:, None, :]
    earlier = np.tril(same, k=-1).any(axis=2)  # a copy of an earlier solution
    unique = valid & ~earlier
    order = np.argsort(~unique, axis=1, kind="stable")
    t2 = np.take_along_axis(np.where(unique, t2, np.nan), order, axis=1)
    t3 = np.take_along_axis(np.where(unique, t3, np.nan), order, axis=1)
    count = unique.sum(axis=1)
    pad = max(columns - m, 0)
    if pad:
        t2 = np.pad(t2, ((0, 0), (0, pad)), constant_values=np.nan)
        t3 = np.pad(t3, ((0, 0), (0, pad)), constant_values=np.nan)
    return t2[:, :columns], t3[:, :columns], count


# -- reach and singular curves -------------------------------------------------------------------------------------
def _reach(chain: Chain, n: int = 361) -> tuple[float, float, float]:
    """``(rho_max, z_min, z_max)`` over the joint box: a grid, then a bounded local search from the best nodes."""
    from scipy.optimize import minimize  # imported here: scipy.optimize costs ~0.35 s at start-up

    (lo2, hi2), (lo3, hi3) = chain.box
    t2, t3 = np.meshgrid(np.linspace(lo2, hi2, n), np.linspace(lo3, hi3, n))
    p = chain.position(t2, t3)
    values = [np.hypot(p[..., 0], p[..., 1]), p[..., 2], -p[..., 2]]
    out = []
    for k, v in enumerate(values):
        i = np.unravel_index(np.argmax(v), v.shape)

        def negative(x, k=k):
            q = chain.position(x[0], x[1])
            return -(np.hypot(q[0], q[1]) if k == 0 else (q[2] if k == 1 else -q[2]))

        res = minimize(negative, [t2[i], t3[i]], method="L-BFGS-B", bounds=[(lo2, hi2), (lo3, hi3)],
                       options={"ftol": 1e-15, "gtol": 1e-12})
        out.append(max(float(v[i]), float(-res.fun)))
    return out[0], -out[2], out[1]


def _gradient(chain: Chain, t2, t3):
    return det_gradient(chain.det, t2, t3)


def _project(chain: Chain, t2, t3, steps: int = 8):
    return project_onto_singular(chain.det, t2, t3, steps)


def _densify(chain: Chain, a2, a3, spacing: float, steps: int, rounds: int = 8, most: int = 64):
    """Subdivide a projected polyline until consecutive images are at most ``spacing`` apart."""
    for _ in range(rounds):
        rho, z = chain.section_point(a2, a3)
        gap = np.hypot(np.diff(rho), np.diff(z))
        k = np.clip(np.ceil(gap / spacing), 1, most).astype(int)
        if k.max() == 1:
            break
        t = np.concatenate([np.arange(j) / j for j in k] + [[0.0]])
        start = np.concatenate([np.repeat(np.arange(len(k)), k), [len(k)]])
        nxt = np.minimum(start + 1, len(a2) - 1)
        a2 = a2[start] + t * (a2[nxt] - a2[start])
        a3 = a3[start] + t * (a3[nxt] - a3[start])
        a2, a3 = _project(chain, a2, a3, steps)
    return a2, a3


def chain_singular_curves(chain: Chain, spacing: float, grid: int = 257) -> SingularCurves:
    """Singular curves of the chain (points at most about ``spacing`` apart in the section) plus, with joint limits,
    the images of the edges of the joint box (branch labels after those of the curves).

    Sign-changing zeros of ``det J`` are traced as the zero contour of ``det J`` on a joint grid; double zeros
    (``det J`` touches 0 without changing sign, like the ``c3^2`` factor of type C) as the zero contours of its
    partial derivatives along which ``det J`` and its gradient vanish.  Every vertex is projected onto
    ``det J = 0`` by Newton steps along the gradient.
    """
    # An unlimited joint's grid overlaps a full turn by a margin, shifted by an irrational fraction of a step, so that
    # zeros on special angles (theta = pi: a folded elbow) are neither on the grid's edge nor on its nodes.
    ranges = []
    for k, (lo, hi) in enumerate(chain.box):
        if chain.limits[k + 1] is None:
            shift = (np.sqrt(5.0) - 1.0) / 2.0 * (hi - lo) / grid
            lo, hi = lo - 0.05 + shift, hi + 0.05 + shift
        ranges.append(np.linspace(lo, hi, grid))
    g2, g3 = ranges
    mesh2, mesh3 = np.meshgrid(g2, g3)
    det = chain.det(mesh2, mesh3)
    scale_det = max(float(np.abs(det).max()), 1e-300)
    d3, d2 = np.gradient(det, g3, g2)  # axis 0 is theta3, axis 1 is theta2
    scale_grad = max(float(np.hypot(d2, d3).max()), 1e-300)
    step = max(g2[1] - g2[0], g3[1] - g3[0])
    pieces = []  # (theta2, theta3) runs of singular points

    def contour(values):
        generator = contourpy.contour_generator(x=g2, y=g3, z=values, line_type=contourpy.LineType.Separate)
        return [line for line in generator.lines(0.0) if len(line) >= 2]

    def keep(a2, a3, good):
        w2, w3 = chain.wrap(a2, a3)
        a2 = w2 if chain.limits[1] is None else a2
        a3 = w3 if chain.limits[2] is None else a3
        good = good & chain.allowed(a2, a3)
        cut = np.flatnonzero(~good)
        for piece in np.split(np.arange(len(a2)), cut):
            piece = piece[good[piece]]
            if len(piece):
                pieces.append((a2[piece], a3[piece]))

    for line in contour(det):
        a2, a3 = _project(chain, line[:, 0], line[:, 1])
        a2, a3 = _densify(chain, a2, a3, spacing, steps=8)
        keep(a2, a3, np.abs(chain.det(a2, a3)) <= 1e-9 * scale_det)
    for derivative in (d2, d3):
        for line in contour(derivative):
            near = np.abs(chain.det(line[:, 0], line[:, 1])) <= 1e-2 * scale_det
            if not near.any():
                continue
            a2, a3 = _project(chain, line[:, 0], line[:, 1], steps=60)
            moved = np.hypot(a2 - line[:, 0], a3 - line[:, 1])
            gr2, gr3 = _gradient(chain, a2, a3)
            double = (near & (moved <= 2 * step) & (np.abs(chain.det(a2, a3)) <= 1e-9 * scale_det)
                      & (np.hypot(gr2, gr3) <= 1e-4 * scale_grad))
            if double.sum() < 2:
                continue
            for run in np.split(np.arange(len(a2)), np.flatnonzero(~double)):
                run = run[double[run]]
                if len(run) < 2:
                    continue
                b2, b3 = _densify(chain, a2[run], a3[run], spacing, steps=60)
                gr2, gr3 = _gradient(chain, b2, b3)
                keep(b2, b3, (np.abs(chain.det(b2, b3)) <= 1e-9 * scale_det)
                     & (np.hypot(gr2, gr3) <= 1e-4 * scale_grad))
    theta2 = [p[0] for p in pieces]
    theta3 = [p[1] for p in pieces]
    branch = [np.full(len(p[0]), k) for k, p in enumerate(pieces)]
    label = len(pieces)
    edges = []
    speed = max(chain.length_scale, 1e-9)
    for k, (lo, hi) in enumerate(chain.box):
        if chain.limits[k + 1] is None:
            continue
        other = chain.box[1 - k]
        count = int(np.ceil((other[1] - other[0]) * speed / spacing)) + 2
        run = np.linspace(other[0], other[1], count)
        for edge in (lo, hi):
            fixed = np.full(count, edge)
            edges.append((fixed, run) if k == 0 else (run, fixed))
    for e2, e3 in edges:
        theta2.append(e2)
        theta3.append(e3)
        branch.append(np.full(len(e2), label))
        label += 1
    if not theta2:
        empty = np.empty(0)
        return SingularCurves(theta2=empty, theta3=empty, rho=empty, z=empty, branch=np.empty(0, int), spacing=0.0)
    theta2, theta3, branch = map(np.concatenate, (theta2, theta3, branch))
    rho, z = chain.section_point(theta2, theta3)
    steps = np.hypot(np.diff(rho), np.diff(z))
    # Gaps next to the first axis do not count: the axis rho = 0 is an obstacle of every square search itself.
    counted = (np.diff(branch) == 0) & (np.minimum(rho[:-1], rho[1:]) > steps) & (steps <= 4 * spacing)
    achieved = float(np.max(steps[counted], initial=0.0))
    return SingularCurves(theta2=theta2, theta3=theta3, rho=rho, z=z, branch=branch, spacing=achieved)
