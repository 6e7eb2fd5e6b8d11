"""Independent checks of an analysis: what a reader needs to trust its squares.

The certificate does not reuse the search: it samples the squares densely (edges included), solves the IK again,
checks every solution by Pinocchio's forward kinematics, recomputes ``k^-1`` and ``det J`` from Pinocchio's frame
Jacobians, and looks for singular configurations on a joint-space grid whose images fall inside the regular square.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .analysis import Analysis
from .conditioning import inverse_condition
from .ik import section_ik
from .kinematics import det_jacobian, make_kinematics, planar_position
from .squares import Square

__all__ = ["Certificate", "certify"]


@dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify`.

    Attributes
    ----------
    passed : bool
        All checks hold.
    checks : dict of str to bool
        Each named check.
    details : dict of str to float
        The measured numbers behind the checks.
    """

    passed: bool
    checks: dict[str, bool]
    details: dict[str, float]

    def summary(self) -> str:
        """One line per check, then the numbers."""
        lines = [f"{'PASS' if ok else 'FAIL'}  {name}" for name, ok in self.checks.items()]
        lines += [f"      {k} = {v:.6g}" for k, v in self.details.items()]
        return "\n".join(lines)


def _evaluate(robot, design, square: Square, n: int):
    """IK at n x n samples of the square; Pinocchio FK error, k^-1 and det J of every solution."""
    pts = square.samples(n)
    t2, t3, count = section_ik(design, pts[:, 0], pts[:, 1])
    valid = np.isfinite(t2)
    q = np.column_stack([np.zeros(valid.sum()), t2[valid], t3[valid]])
    positions = robot.positions(q)
    target = np.column_stack([np.hypot(positions[:, 0], positions[:, 1]), positions[:, 2]])
    expected = np.repeat(pts, valid.sum(axis=1), axis=0)
    fk_error = float(np.abs(target - expected).max()) if len(q) else 0.0
    jac = robot.jacobians(q)
    kinv = np.full(t2.shape, np.nan)
    det = np.full(t2.shape, np.nan)
    kinv[valid] = inverse_condition(jac)
    det[valid] = np.linalg.det(jac)
    return count, kinv, det, fk_error


def _joint_grid_singular_images(design, n: int = 721) -> np.ndarray:
    """Images of sign changes of det J between neighbours of an n x n joint grid (an independent singular trace)."""
    t = np.linspace(-np.pi, np.pi, n)
    t2, t3 = np.meshgrid(t, t)
    det = det_jacobian(design, t2, t3)
    points = []
    for axis in (0, 1):
        a = det[:-1, :] if axis == 0 else det[:, :-1]
        b = det[1:, :] if axis == 0 else det[:, 1:]
        i, j = np.nonzero(a * b < 0)
        w = a[i, j] / (a[i, j] - b[i, j])
        if axis == 0:
            g2, g3 = t2[i, j], t3[i, j] + w * (t3[i + 1, j] - t3[i, j])
        else:
            g2, g3 = t2[i, j] + w * (t2[i, j + 1] - t2[i, j]), t3[i, j]
        x, y, z = planar_position(design, g2, g3)
        points.append(np.column_stack([np.hypot(x, y), z]))
    return np.concatenate(points)


def certify(analysis: Analysis, samples: int = 41) -> Certificate:
    """Check ``analysis`` independently with Pinocchio.

    Parameters
    ----------
    analysis : Analysis
    samples : int
        Samples per edge of each square (``samples**2`` points, edges included).

    Returns
    -------
    Certificate

    Notes
    -----
    Checks: every sample of both squares is reachable and every IK solution satisfies FK(IK(p)) = p to 1e-9 of the
    length scale (Pinocchio); every RDW sample has ``k^-1 > kmin`` (largest over its solutions, Jacobians from
    Pinocchio); neither square contains a singular point: the number of IK solutions is the same at every sample,
    ``det J`` never vanishes, and no sign change of ``det J`` on a 721 x 721 joint grid maps strictly inside the
    regular square; both squares lie in ``rho >= 0``.
    """
    design = analysis.design
    robot = make_kinematics(design, "pinocchio")
    scale = max(design.length_scale, 1.0)
    checks: dict[str, bool] = {}
    details: dict[str, float] = {}
    for name, square in (("regular", analysis.regular), ("rdw", analysis.rdw)):
        if square.edge <= 0:
            checks[f"{name}_nonempty_or_skipped"] = True
            continue
        count, kinv, det, fk_error = _evaluate(robot, design, square, samples)
        best = np.nanmax(np.where(np.isfinite(kinv), kinv, -1.0), axis=1)
        checks[f"{name}_reachable"] = bool(count.min() > 0)
        checks[f"{name}_fk_ik"] = fk_error <= 1e-9 * scale
        checks[f"{name}_constant_solution_count"] = bool(count.min() == count.max())
        checks[f"{name}_det_nonzero"] = bool(np.nanmin(np.abs(det)) > 0)
        checks[f"{name}_in_half_plane"] = square.bounds[0] >= 0
        details[f"{name}_fk_error"] = fk_error
        details[f"{name}_min_abs_det"] = float(np.nanmin(np.abs(det)))
        details[f"{name}_solutions"] = float(count.max())
        details[f"{name}_min_kinv"] = float(best.min())
        if name == "rdw":
            checks["rdw_kinv_above_kmin"] = bool(best.min() > analysis.kmin)
    if analysis.regular.edge > 0:
        images = _joint_grid_singular_images(design)
        r0, r1, z0, z1 = analysis.regular.bounds
        shrink = 1e-9 * scale
        inside = ((images[:, 0] > r0 + shrink) & (images[:, 0] < r1 - shrink)
                  & (images[:, 1] > z0 + shrink) & (images[:, 1] < z1 - shrink))
        checks["regular_no_singular_image_inside"] = not bool(inside.any())
        details["joint_grid_singular_points"] = float(len(images))
    passed = all(checks.values())
    return Certificate(passed=passed, checks=checks, details=details)
