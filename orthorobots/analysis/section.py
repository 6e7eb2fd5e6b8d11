"""The workspace half-section in ``(rho, z)``: reach, number of IK solutions and conditioning on a grid.

A point's conditioning index is the largest ``k^-1`` over its IK solutions (the paper's Step 4 rule).  Everything is
computed through the :class:`~orthorobots.analysis.workspace.Workspace` protocol, so DH designs and robot chains share
it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from orthorobots.robot._rows import row_nanmax, row_nanmin
from orthorobots.robot.conditioning import inverse_condition
from orthorobots.robot.design import Design
from orthorobots.robot.kinematics import reach

__all__ = ["DEFAULT_RESOLUTION", "MAX_RESOLUTION", "MIN_RESOLUTION", "HalfSection", "PointConditioning", "half_section",
           "json_area", "point_conditioning", "point_extremes", "reach"]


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
        return np.where(self.count > 0, row_nanmax(self.kinv), 0.0)

    @property
    def worst(self) -> np.ndarray:
        """Smallest ``k^-1`` over the solutions, 0 where the point is not reachable."""
        return np.where(self.count > 0, row_nanmin(self.kinv), 0.0)


#: Grid steps across the reach of a half-section: the default, and the range an analysis accepts (a 4096 section has
#: about 33 million nodes: minutes of IK, about 1 GB of result arrays).
DEFAULT_RESOLUTION = 64
MIN_RESOLUTION, MAX_RESOLUTION = 16, 4096
#: Points solved per call of the IK (bounds the memory of a fine section: a few hundred bytes per point).
CHUNK = 1 << 15
#: Points per call of a fused closed-form pass (its temporaries stay within a few MB; from 2048 to 16384 the time of a
#: preset's section is the same).
FUSED_CHUNK = 8192


def point_conditioning(workspace, rho, z) -> PointConditioning:
    """Solve the IK of each ``(rho, z)`` with ``workspace`` and evaluate ``k^-1`` at every solution.

    A workspace with a fused closed-form pass (a ``section_conditioning`` attribute that is not None: the
    closed-form DH backend) uses it; the others get the Jacobians of the solutions from ``workspace.jacobians``.
    """
    rho = np.ravel(np.asarray(rho, dtype=float))
    z = np.ravel(np.asarray(z, dtype=float))
    fused = getattr(workspace, "section_conditioning", None)
    chunk = FUSED_CHUNK if fused is not None else CHUNK
    parts = []
    for start in range(0, max(len(rho), 1), chunk):
        if fused is not None:
            t2, t3, kinv, count = fused(rho[start:start + chunk], z[start:start + chunk])
            parts.append((count, kinv, t2, t3))
            continue
        t2, t3, count = workspace.section_ik(rho[start:start + chunk], z[start:start + chunk])
        valid = np.isfinite(t2)
        kinv = np.full(t2.shape, np.nan)
        if valid.any():
            kinv[valid] = inverse_condition(workspace.jacobians(t2[valid], t3[valid]))
        parts.append((count, kinv, t2, t3))
    count, kinv, t2, t3 = (np.concatenate(p) for p in zip(*parts, strict=True))
    return PointConditioning(count=count, kinv=kinv, theta2=t2, theta3=t3)


def point_extremes(workspace, rho, z) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(best, worst, count)``: :attr:`PointConditioning.best`, :attr:`PointConditioning.worst` and the number of
    solutions of each point, without the joint angles when the workspace has a one-pass route for them (a
    ``section_best`` attribute that is not None: the closed-form DH backend)."""
    rho = np.ravel(np.asarray(rho, dtype=float))
    z = np.ravel(np.asarray(z, dtype=float))
    direct = getattr(workspace, "section_best", None)
    if direct is None:
        cond = point_conditioning(workspace, rho, z)
        return cond.best, cond.worst, cond.count
    parts = [direct(rho[start:start + FUSED_CHUNK], z[start:start + FUSED_CHUNK])
             for start in range(0, max(len(rho), 1), FUSED_CHUNK)]
    if len(parts) == 1:
        return parts[0]
    best, worst, count = (np.concatenate(p) for p in zip(*parts, strict=True))
    return best, worst, count


@dataclass(frozen=True)
class HalfSection:
    """The half-section sampled on a square grid.

    Attributes
    ----------
    design : Design or None
        The DH design (None for a robot chain).
    rho : numpy.ndarray, shape (nr,)
        Grid abscissae, from 0 to ``rho_max``.
    z : numpy.ndarray, shape (nz,)
        Grid ordinates covering ``[z_min, z_max]`` (symmetric about 0 for orthogonal designs).
    spacing : float
        Grid step (the same along rho and z).
    count : numpy.ndarray of int, shape (nz, nr)
        Number of IK solutions at each node.
    kinv : numpy.ndarray, shape (nz, nr)
        Largest ``k^-1`` over the solutions (0 outside the workspace).
    kinv_spread : numpy.ndarray, shape (nz, nr)
        Largest minus smallest ``k^-1`` over the solutions (0 outside).
    rho_max, z_max : float
        Reach: largest distance from the first axis, largest ``|z|``.
    z_min : float
        Smallest z of the workspace (``-z_max`` for orthogonal designs).
    solutions : PointConditioning or None
        Every node's IK solutions and their ``k^-1`` (kept when asked: ``half_section(..., keep_solutions=True)``).
    """

    design: Design | None
    rho: np.ndarray
    z: np.ndarray
    spacing: float
    count: np.ndarray
    kinv: np.ndarray
    kinv_spread: np.ndarray
    rho_max: float
    z_max: float
    z_min: float | None = None
    solutions: PointConditioning | None = field(default=None, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.z_min is None:
            object.__setattr__(self, "z_min", -self.z_max)

    def area_ratios(self) -> dict[int, float]:
        """Area covered by each number of IK solutions over ``rho_max ** 2``: unit-free, the same at any scale.

        Keys 0, 2 and 4 always; other counts (1 and 3 occur with joint limits) when present.
        """
        cell = (self.spacing / self.rho_max) ** 2 if self.rho_max > 0 else 0.0
        counts = sorted({0, 2, 4} | set(np.unique(self.count).tolist()))
        return {int(n): float((self.count == n).sum()) * cell for n in counts}

    def areas(self) -> dict[int, float]:
        """Area of the half-section covered by each number of IK solutions (nodes times cell area).

        Computed as :meth:`area_ratios` times ``rho_max`` twice, so an area is ``inf`` only when the true value
        exceeds the float range (lengths above about 1e154) and 0 only when it is below it; see
        :func:`json_area` for JSON.
        """
        rho_max = float(self.rho_max)
        return {n: ratio * rho_max * rho_max for n, ratio in self.area_ratios().items()}

    def scaled(self, factor: float, design: Design | None = None) -> HalfSection:
        """The same section with lengths multiplied by ``factor`` (and the given design)."""
        return HalfSection(design=design, rho=self.rho * factor, z=self.z * factor, spacing=self.spacing * factor,
                           count=self.count, kinv=self.kinv, kinv_spread=self.kinv_spread,
                           rho_max=self.rho_max * factor, z_max=self.z_max * factor, z_min=self.z_min * factor,
                           solutions=self.solutions)


def json_area(area: float) -> float | None:
    """``area`` for JSON: None (null) when it overflowed the float range (the ratios to ``rho_max ** 2`` are given
    beside it)."""
    return float(area) if math.isfinite(area) else None


def half_section(workspace, resolution: int = DEFAULT_RESOLUTION, keep_solutions: bool = False) -> HalfSection:
    """Sample the half-section of ``workspace`` with ``resolution`` grid steps along ``[0, rho_max]``.

    Parameters
    ----------
    workspace : Workspace
        A :class:`~orthorobots.analysis.workspace.Workspace`.
    resolution : int
        Number of grid steps across the reach; the step is ``rho_max / resolution``.
    keep_solutions : bool
        Keep every node's IK solutions in ``solutions``.
    """
    rho_max, z_min, z_max = workspace.reach()
    h = rho_max / resolution
    rho = np.linspace(0.0, rho_max, resolution + 1)
    if z_min == -z_max:  # symmetric (orthogonal designs): a grid symmetric about z = 0
        m = int(np.ceil(z_max / h))
        z = np.arange(-m, m + 1) * h
    else:
        z = np.arange(int(np.floor(z_min / h)), int(np.ceil(z_max / h)) + 1) * h
    shape = (len(z), len(rho))
    cond = None
    grid = getattr(workspace, "section_grid", None)  # a one-pass route over the grid (the compiled closed form)
    values = grid(rho, z, FUSED_CHUNK) if grid is not None and not keep_solutions else None
    if values is None:
        rr, zz = np.meshgrid(rho, z)
        if keep_solutions:
            cond = point_conditioning(workspace, rr, zz)
            values = cond.best, cond.worst, cond.count
        else:
            values = point_extremes(workspace, rr, zz)
    best, worst, count = (v.reshape(shape) for v in values)
    return HalfSection(design=workspace.design, rho=rho, z=z, spacing=h, count=count, kinv=best,
                       kinv_spread=np.where(count > 0, best - worst, 0.0), rho_max=rho_max,
                       z_max=max(abs(z_min), abs(z_max)), z_min=z_min, solutions=cond)
