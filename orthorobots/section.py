"""The workspace half-section in ``(rho, z)``: reach, number of IK solutions and conditioning on a grid.

A point's conditioning index is the largest ``k^-1`` over its IK solutions (the paper's Step 4 rule), with the
Jacobians taken from a :class:`~orthorobots.kinematics.Kinematics` backend.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from .conditioning import inverse_condition
from .design import Design
from .ik import section_ik
from .kinematics import Kinematics

__all__ = ["HalfSection", "PointConditioning", "half_section", "point_conditioning", "reach"]


def reach(design: Design) -> tuple[float, float]:
    """``(rho_max, z_max)``: the largest distance from the first axis and the largest ``|z|`` in the workspace.

    ``rho^2 = (d2 + X)^2 + (r2 + d4 s3)^2`` with ``|X| <= sqrt(u^2 + r3^2)``, so ``rho_max`` is a one-dimensional
    maximum over theta3 (sampled, then refined with a bounded scalar search); ``z_max = sqrt((d3 + d4)^2 + r3^2)``.
    """
    d2, d3, r2, r3, d4 = design.as_tuple()

    def rho2(t3):
        return (d2 + np.hypot(d3 + d4 * np.cos(t3), r3)) ** 2 + (r2 + d4 * np.sin(t3)) ** 2

    grid = np.linspace(-np.pi, np.pi, 4097)
    i = int(np.argmax(rho2(grid)))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, len(grid) - 1)]
    best = minimize_scalar(lambda t: -rho2(t), bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    rho_max = float(np.sqrt(max(rho2(best.x), rho2(grid[i]))))
    return rho_max, float(np.hypot(d3 + d4, r3))


@dataclass(frozen=True)
class PointConditioning:
    """Conditioning of points of the half-section over all their IK solutions.

    Attributes
    ----------
    count : numpy.ndarray of int, shape (n,)
        Number of IK solutions.
    kinv : numpy.ndarray, shape (n, 4)
        ``k^-1`` of each solution, NaN-padded.
    theta2, theta3 : numpy.ndarray, shape (n, 4)
        The solutions.
    """

    count: np.ndarray
    kinv: np.ndarray
    theta2: np.ndarray
    theta3: np.ndarray

    @property
    def best(self) -> np.ndarray:
        """Largest ``k^-1`` over the solutions of each point, 0 where the point is not reachable."""
        return np.where(self.count > 0, np.nanmax(np.where(np.isfinite(self.kinv), self.kinv, -1.0), axis=1), 0.0)

    @property
    def worst(self) -> np.ndarray:
        """Smallest ``k^-1`` over the solutions, 0 where the point is not reachable."""
        return np.where(self.count > 0, np.nanmin(np.where(np.isfinite(self.kinv), self.kinv, 2.0), axis=1), 0.0)


def point_conditioning(kinematics: Kinematics, rho, z) -> PointConditioning:
    """Solve the IK of each ``(rho, z)`` and evaluate ``k^-1`` at every solution with ``kinematics``."""
    design = kinematics.design
    rho = np.ravel(np.asarray(rho, dtype=float))
    z = np.ravel(np.asarray(z, dtype=float))
    t2, t3, count = section_ik(design, rho, z)
    valid = np.isfinite(t2)
    q = np.column_stack([np.zeros(valid.sum()), t2[valid], t3[valid]])
    kinv = np.full(t2.shape, np.nan)
    if len(q):
        kinv[valid] = inverse_condition(kinematics.jacobians(q))
    return PointConditioning(count=count, kinv=kinv, theta2=t2, theta3=t3)


@dataclass(frozen=True)
class HalfSection:
    """The half-section sampled on a square grid.

    Attributes
    ----------
    design : Design
    rho : numpy.ndarray, shape (nr,)
        Grid abscissae, from 0 to ``rho_max``.
    z : numpy.ndarray, shape (nz,)
        Grid ordinates, symmetric about 0, covering ``[-z_max, z_max]``.
    spacing : float
        Grid step (the same along rho and z).
    count : numpy.ndarray of int, shape (nz, nr)
        Number of IK solutions at each node.
    kinv : numpy.ndarray, shape (nz, nr)
        Largest ``k^-1`` over the solutions (0 outside the workspace).
    kinv_spread : numpy.ndarray, shape (nz, nr)
        Largest minus smallest ``k^-1`` over the solutions (0 outside).
    rho_max, z_max : float
        Reach.
    """

    design: Design
    rho: np.ndarray
    z: np.ndarray
    spacing: float
    count: np.ndarray
    kinv: np.ndarray
    kinv_spread: np.ndarray
    rho_max: float
    z_max: float

    def areas(self) -> dict[int, float]:
        """Area of the half-section covered by 0, 2 and 4 IK solutions (nodes times cell area)."""
        cell = self.spacing ** 2
        inside = (self.rho[None, :] >= 0) & (np.abs(self.z[:, None]) <= self.z_max)
        return {n: float(((self.count == n) & inside).sum() * cell) for n in (0, 2, 4)}



def half_section(kinematics: Kinematics, resolution: int = 96) -> HalfSection:
    """Sample the half-section of ``kinematics.design`` with ``resolution`` grid steps along ``[0, rho_max]``.

    Parameters
    ----------
    kinematics : Kinematics
        Source of the Jacobians.
    resolution : int
        Number of grid steps across the reach; the step is ``rho_max / resolution``.
    """
    design = kinematics.design
    rho_max, z_max = reach(design)
    h = rho_max / resolution
    rho = np.linspace(0.0, rho_max, resolution + 1)
    m = int(np.ceil(z_max / h))
    z = np.arange(-m, m + 1) * h
    rr, zz = np.meshgrid(rho, z)
    cond = point_conditioning(kinematics, rr, zz)
    shape = rr.shape
    best, worst = cond.best.reshape(shape), cond.worst.reshape(shape)
    return HalfSection(design=design, rho=rho, z=z, spacing=h, count=cond.count.reshape(shape), kinv=best,
                       kinv_spread=np.where(cond.count.reshape(shape) > 0, best - worst, 0.0),
                       rho_max=rho_max, z_max=z_max)
