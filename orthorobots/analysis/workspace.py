"""A 3R positioning workspace: what the analysis pipeline needs, and its closed-form (DH) implementation.

Every analysis step (half-section, singular curves, squares, RDW, eta) sees a manipulator only through the
:class:`Workspace` protocol, which has two implementations:

- :class:`DHWorkspace`: an orthogonal design given by its DH lengths (:class:`~orthorobots.robot.design.Design`), with
  closed-form IK (:mod:`orthorobots.robot.ik`), closed-form singular curves (:mod:`orthorobots.analysis.singular`) and
  Jacobians
  from Pinocchio or the closed form (:mod:`orthorobots.robot.kinematics`);
- :class:`orthorobots.analysis.chain.Chain`: any three revolute joints and a tip frame of a Pinocchio model (a URDF or
  an
  example-robot-data robot), with numeric IK and traced singular curves.

Angles are ``(theta2, theta3)`` at ``theta1 = 0`` (theta1 only rotates the tip about the first axis); a section point
is ``(rho, z)``: the distance from the first axis and the coordinate along it.

Every ratio the analysis reports (eta, ``a_regular / rho_max``) is invariant under a uniform scaling of the lengths,
so the pipeline analyses :meth:`Workspace.normalized` (lengths divided by :attr:`Workspace.length_scale`) and scales
the results back: any lengths from 1e-150 to 1e150 give the ratios of scale 1.
"""

from __future__ import annotations

from functools import cached_property
from typing import Protocol, runtime_checkable

import numpy as np

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import Design
from orthorobots.robot.kinematics import DEFAULT_BACKEND

__all__ = ["DHWorkspace", "Workspace", "as_workspace"]


@runtime_checkable
class Workspace(Protocol):
    """What the analysis needs from a 3R positioning manipulator (see the module notes)."""

    #: Short human-readable name, e.g. ``"type C: r2=1, d4=1.5"`` or ``"ur5: j1, j2, j3 -> tip"``.
    label: str
    #: The DH design, or None for a robot chain.
    design: Design | None
    #: Source of the Jacobians (``"pinocchio"``, ``"closed-form"`` or ``"chain"``).
    backend: str

    @property
    def length_scale(self) -> float:
        """A reach-sized length (the sum of the link lengths): the unit of :meth:`normalized`."""

    def normalized(self) -> Workspace:
        """The same manipulator with every length divided by :attr:`length_scale`."""

    def reach(self) -> tuple[float, float, float]:
        """``(rho_max, z_min, z_max)`` of the workspace."""

    def section_point(self, theta2, theta3) -> tuple[np.ndarray, np.ndarray]:
        """``(rho, z)`` of the tip."""

    def jacobians(self, theta2, theta3) -> np.ndarray:
        """3x3 positional Jacobians at ``theta1 = 0``, columns d/dtheta1..3: ``(n, 3, 3)``."""

    def det(self, theta2, theta3) -> np.ndarray:
        """``det J`` (independent of theta1)."""

    def section_ik(self, rho, z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """All ``(theta2, theta3)`` reaching each ``(rho, z)``: ``(n, 4)`` NaN-padded arrays and counts ``(n,)``."""

    def singular_curves(self, spacing: float):
        """The singular curves (:class:`~orthorobots.analysis.singular.SingularCurves`), points at most ``spacing``
        apart."""

    def describe(self) -> dict:
        """JSON-ready description of the manipulator (the keys the reports print before the numbers)."""


class DHWorkspace:
    """The workspace of an orthogonal design (closed-form IK and singular curves).

    Parameters
    ----------
    design : Design
    backend : {"closed-form", "pinocchio"}
        Source of the Jacobians (identical to 1e-10; the closed form, the default, is faster).

    Examples
    --------
    >>> ws = DHWorkspace(Design(r2=1, d4=1.5), backend="closed-form")
    >>> [round(v, 6) for v in ws.reach()]
    [2.5, -1.5, 1.5]
    """

    def __init__(self, design: Design, backend: str = DEFAULT_BACKEND) -> None:
        from orthorobots.robot.kinematics import BACKENDS

        if backend not in BACKENDS:
            raise InvalidParameter("backend", backend, f"one of {', '.join(BACKENDS)}")
        self.design = design
        self.backend = backend
        self._kinematics = None  # built on first use (a Pinocchio model for the "pinocchio" backend)
        #: IK and ``k^-1`` of every solution in one pass, ``(theta2, theta3, kinv, count)``, for the closed-form
        #: backend (:func:`orthorobots.robot.ik.section_conditioning`); None for Pinocchio's Jacobians.
        self.section_conditioning = self._fused if backend == "closed-form" else None
        #: The best and worst ``k^-1`` and the number of solutions of each point, ``(best, worst, count)``, in one
        #: pass for the closed-form backend (:func:`orthorobots.robot.ik.section_best`); None otherwise.
        self.section_best = self._best if backend == "closed-form" else None
        #: :func:`orthorobots.robot.ik.section_grid`, the same over a grid ``(rho, z, chunk)`` in one compiled pass
        #: (it returns None when the numpy engine runs), for the closed-form backend; None otherwise.
        self.section_grid = self._grid if backend == "closed-form" else None
        #: :func:`orthorobots.robot.ik.square_least_best`, the least best ``k^-1`` over a square's sample points
        #: ``(center, half, perimeter, samples)`` in one compiled pass (None when the numpy engine runs or another
        #: route is needed), for the closed-form backend; None otherwise.
        self.square_least_best = self._least if backend == "closed-form" else None

    @cached_property
    def label(self) -> str:
        design = self.design
        lengths = ", ".join(f"{k}={v:g}" for k, v in design.as_dict().items() if v)
        if design.type:
            return f"type {design.type}: {lengths}"
        return f"family {design.family}: {lengths}" if design.family else f"general: {lengths}"

    @property
    def length_scale(self) -> float:
        return self.design.length_scale

    def normalized(self) -> DHWorkspace:
        scale = self.length_scale
        design = Design(**{k: v / scale for k, v in self.design.as_dict().items()})
        return DHWorkspace(design, self.backend)

    def reach(self) -> tuple[float, float, float]:
        from orthorobots.robot.kinematics import reach

        rho_max, z_max = reach(self.design)
        return rho_max, -z_max, z_max

    def section_point(self, theta2, theta3):
        from orthorobots.robot.kinematics import planar_position

        x, y, z = planar_position(self.design, theta2, theta3)
        return np.hypot(x, y), z

    def jacobians(self, theta2, theta3) -> np.ndarray:
        theta2 = np.ravel(np.asarray(theta2, dtype=float))
        theta3 = np.ravel(np.asarray(theta3, dtype=float))
        if self._kinematics is None:
            from orthorobots.robot.kinematics import make_kinematics

            self._kinematics = make_kinematics(self.design, self.backend)
        return self._kinematics.jacobians(np.column_stack([np.zeros_like(theta2), theta2, theta3]))

    def det(self, theta2, theta3):
        from orthorobots.robot.kinematics import det_jacobian

        return det_jacobian(self.design, theta2, theta3)

    def section_ik(self, rho, z):
        from orthorobots.robot.ik import section_ik

        return section_ik(self.design, rho, z)

    def _fused(self, rho, z):
        from orthorobots.robot.ik import section_conditioning

        return section_conditioning(self.design, rho, z)

    def _best(self, rho, z):
        from orthorobots.robot.ik import section_best

        return section_best(self.design, rho, z)

    def _least(self, center, half: float, perimeter: int, samples: int):
        from orthorobots.robot.ik import square_least_best

        return square_least_best(self.design, center, half, perimeter, samples)

    def _grid(self, rho, z, chunk: int):
        from orthorobots.robot.ik import section_grid

        return section_grid(self.design, rho, z, chunk)

    def singular_curves(self, spacing: float):
        from orthorobots.analysis.singular import singular_curves

        return singular_curves(self.design, spacing)

    def describe(self) -> dict:
        return {"design": self.design.as_dict(), "family": self.design.family, "type": self.design.type,
                "classification": self.design.describe_type()}


def as_workspace(target, backend: str = DEFAULT_BACKEND) -> Workspace:
    """The :class:`Workspace` of a :class:`~orthorobots.robot.design.Design` (with ``backend``) or of a workspace."""
    if isinstance(target, Design):
        return DHWorkspace(target, backend)
    if isinstance(target, Workspace):
        return target
    raise InvalidParameter("target", type(target).__name__,
                           "a Design, a robot chain (orthorobots.analysis.chain.Chain) or another Workspace")
