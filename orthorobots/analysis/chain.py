"""Any 3R positioning chain of any robot (URDF / Pinocchio model) as a
:class:`~orthorobots.analysis.workspace.Workspace`, analysed by the same pipeline as a DH design
(:func:`orthorobots.analysis.pipeline.analyze`).

Three revolute joints of a Pinocchio model are chosen (base to tip) with a tip frame; every other joint is frozen at
its neutral configuration. The chain's geometry is read once from the model
(:func:`orthorobots.robot.chain_geometry.geometry_from_model`: the frame F on the first joint's axis, the placements,
the axes and the joint limits) into a :class:`~orthorobots.robot.chain_geometry.ChainGeometry`, the value object the
interval proof uses too; its vectorised forward kinematics and Jacobians are held to Pinocchio's by the tests.

The pieces of the workspace protocol that a chain computes numerically live beside this module: the inverse kinematics
by damped Newton steps from a grid of seeds (:mod:`orthorobots.analysis.chain_ik`) and the singular curves traced on a
joint grid (:mod:`orthorobots.analysis.chain_singular`).

Joint limits. A chosen joint is *limited* when the model's bounds are finite and span less than a full turn
(``upper - lower < 2 pi``); otherwise it is unlimited and its angle ranges over ``[-pi, pi)``. The first joint's
limits only restrict the revolution of the section, not the section itself; they are reported, not used.

Degenerate chains are refused when they are read (:class:`~orthorobots.exceptions.InvalidParameter`, naming the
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

import numpy as np

from orthorobots.analysis.chain_ik import DEFAULT_SEEDS, chain_section_ik
from orthorobots.analysis.chain_singular import chain_singular_curves
from orthorobots.analysis.singular import SingularCurves
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.chain_geometry import (
    ChainGeometry,
    geometry_from_model,
    pinocchio_jacobians,
    pinocchio_positions,
)

__all__ = ["ROBOT_CHAINS", "Chain", "chain_from_model", "chain_from_robot", "chain_from_urdf"]

#: Default positioning chains of example-robot-data robots: (joints, tip frame).  UR5/UR10: the first three joints,
#: tip at the wrist-1 frame (on the wrist-1 axis).  Panda: joints 1, 2, 4 (joint 3, the upper-arm roll, frozen at
#: 0), tip at ``panda_link5`` whose origin is where the axes of joints 5 and 6 meet; joints 2 and 4 are limited.
ROBOT_CHAINS = {
    "ur5": (("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"), "wrist_1_link"),
    "ur10": (("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"), "wrist_1_link"),
    "panda": (("panda_joint1", "panda_joint2", "panda_joint4"), "panda_link5"),
}
_TWO_PI = 2.0 * math.pi


@dataclass(frozen=True, eq=False)
class Chain:
    """A 3R positioning chain of a Pinocchio model, as a workspace (see the module notes).

    Attributes
    ----------
    geometry : ChainGeometry
        The chain read from the model; its lengths are in units of ``geometry.unit`` model lengths.
    model : pinocchio.Model
        The model it was read from (for the Pinocchio cross-checks).
    robot : str
        Name of the robot (model name, or the example-robot-data name).
    seeds : int
        Newton seeds per joint of the numeric IK.
    """

    geometry: ChainGeometry
    model: object = field(repr=False)
    robot: str = ""
    seeds: int = DEFAULT_SEEDS

    design = None
    backend = "chain"

    # -- what the geometry holds ----------------------------------------------------------------------------------
    @property
    def joints(self) -> tuple[str, str, str]:
        """The three chosen joints, base to tip."""
        return self.geometry.joints

    @property
    def tip(self) -> str:
        """The tip frame."""
        return self.geometry.tip

    @property
    def limits(self) -> tuple:
        """Allowed interval of each chosen joint, ``None`` when unlimited."""
        return self.geometry.limits

    @property
    def box(self) -> np.ndarray:
        """``[[lo2, hi2], [lo3, hi3]]``: the ranges of theta2 and theta3 used by the analysis."""
        return self.geometry.box

    @property
    def unit(self) -> float:
        """Length unit of the chain's lengths, in the model's units (1 unless :meth:`normalized`)."""
        return self.geometry.unit

    @property
    def label(self) -> str:
        return f"{self.robot}: {', '.join(self.joints)} -> {self.tip}"

    @property
    def length_scale(self) -> float:
        """A reach-sized length: the sum of the distances between the joint origins and the tip."""
        return self.geometry.length_scale

    # -- the Workspace protocol -----------------------------------------------------------------------------------
    def normalized(self) -> Chain:
        """The chain with lengths divided by :attr:`length_scale` (the Pinocchio cross-checks keep model units)."""
        return replace(self, geometry=self.geometry.normalized())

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
    def position(self, theta2, theta3) -> np.ndarray:
        """Tip position in F at theta1 = 0: ``(..., 3)``."""
        return self.geometry.position(theta2, theta3)

    def section_point(self, theta2, theta3):
        """``(rho, z)`` of the tip."""
        return self.geometry.section_point(theta2, theta3)

    def jacobian(self, theta2, theta3) -> np.ndarray:
        """3x3 positional Jacobian in F axes at theta1 = 0, columns d/dtheta1..3: ``(..., 3, 3)``."""
        return self.geometry.jacobian(theta2, theta3)

    def det(self, theta2, theta3):
        """``det J``."""
        return self.geometry.det(theta2, theta3)

    def allowed(self, theta2, theta3) -> np.ndarray:
        """True where both angles are inside the box (angles as given, no wrapping)."""
        (lo2, hi2), (lo3, hi3) = self.box
        return (theta2 >= lo2) & (theta2 <= hi2) & (theta3 >= lo3) & (theta3 <= hi3)

    def wrap(self, theta2, theta3):
        """Angles mapped into ``[lo, lo + 2 pi)`` of each joint's box."""
        box = self.box
        lo2, lo3 = box[0, 0], box[1, 0]
        return np.mod(theta2 - lo2, _TWO_PI) + lo2, np.mod(theta3 - lo3, _TWO_PI) + lo3

    # -- Pinocchio, for cross-checks ------------------------------------------------------------------------------
    def pinocchio_positions(self, q3s) -> np.ndarray:
        """Tip positions in F from Pinocchio's forward kinematics, for rows ``(theta1, theta2, theta3)``."""
        return pinocchio_positions(self.model, self.geometry, q3s)

    def pinocchio_jacobians(self, q3s) -> np.ndarray:
        """3x3 positional Jacobians in F axes from ``computeFrameJacobian`` (LOCAL_WORLD_ALIGNED)."""
        return pinocchio_jacobians(self.model, self.geometry, q3s)


def chain_from_model(model, joints, tip: str, robot: str | None = None) -> Chain:
    """The positioning chain ``joints`` (three revolute joint names, base to tip) and ``tip`` (a frame name) of a
    Pinocchio ``model``.

    Raises
    ------
    InvalidParameter
        As :func:`orthorobots.robot.chain_geometry.geometry_from_model`: an unknown joint or frame, a joint that is
        not revolute or has no axis, a repeated joint, joints that are not one serial chain ending before the tip, a
        tip on the last joint's axis, or a chain whose positional Jacobian is rank deficient everywhere.
    """
    geometry = geometry_from_model(model, joints, tip)
    _check_not_degenerate(geometry)
    return Chain(geometry=geometry, model=model, robot=robot or model.name)


def _check_not_degenerate(geometry: ChainGeometry) -> None:
    """Refuse chains that cannot position a point: a tip on the last axis, or rank-deficient everywhere."""
    scale = geometry.length_scale
    if np.linalg.norm(np.cross(geometry.a3, geometry.p3)) <= 1e-9 * scale:
        raise InvalidParameter("tip", geometry.tip, f"a frame off the axis of the last joint {geometry.joints[2]!r} "
                               "(a tip on that axis does not move with it)")
    rng = np.random.default_rng(0)
    (lo2, hi2), (lo3, hi3) = geometry.box
    t2, t3 = rng.uniform(lo2, hi2, 256), rng.uniform(lo3, hi3, 256)
    sigma = np.linalg.svd(geometry.normalized().jacobian(t2, t3), compute_uv=False)
    if float(np.max(sigma[:, 2] / np.maximum(sigma[:, 0], 1e-300))) < 1e-9:
        raise InvalidParameter("joints", ",".join(geometry.joints), "joints whose positional Jacobian has full rank "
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
