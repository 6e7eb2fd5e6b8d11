"""Certificates of an analysis's squares.

:func:`certify` is a proof: interval arithmetic over a box covering of the joint domain (:mod:`orthorobots.proof.prove`)
of the chain's geometry (:class:`~orthorobots.robot.chain_geometry.ChainGeometry`: read from the generated URDF's
Pinocchio model for a design, the chain's own for a robot chain), sharing no code with the square search. Each square
is ``proved``, ``refuted`` (with a witness point) or ``undecided`` (box budget used up). What is proved:

- regular square: no singular configuration maps into it, and it lies inside the workspace;
- RDW square, both parts of its definition: *singularity-free* (the regular square's claim, for the RDW square) and
  *conditioning* (the paper's rule, ``posture="any"``: every point of it has an IK solution with ``k^-1 > kmin``;
  with ``posture="fixed"``, one IK branch covers it with ``k^-1 > kmin``). It is "proved" only when both parts are.

:func:`quick_check` is the older sampled check, kept under that name: dense samples of each square solved by the
analysis's own IK, FK(IK(p)) = p with Pinocchio, ``k^-1`` from numpy's SVD of Pinocchio's Jacobians, a constant
number of IK solutions, and no sign change of ``det J`` on a joint grid inside the regular square.  It is fast and
catches gross errors, but it is neither independent nor a proof: it can pass a wrong square.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from orthorobots.analysis.posture import POSTURES
from orthorobots.exceptions import InvalidParameter
from orthorobots.proof.prove import DEFAULT_MAX_BOXES, prove_rdw, prove_regular

__all__ = ["DEFAULT_MAX_BOXES", "POSTURES", "Certificate", "QuickCheck", "certify",
           "quick_check"]

#: The two parts of the RDW claim, in the order they are proved and reported.
RDW_PARTS = ("singularity_free", "conditioning")


@dataclass(frozen=True)
class Certificate:
    """Outcome of :func:`certify`.

    Attributes
    ----------
    status : str
        ``"proved"`` (every non-empty square proved), ``"refuted"`` (some square refuted), ``"undecided"``, or
        ``"empty"`` (both squares empty: nothing is claimed).
    squares : dict
        Per square (``"regular"``, ``"rdw"``): ``{"status", "claim", "witness", "explanation", "boxes",
        "smallest_box", "seconds", "components"}`` (:meth:`orthorobots.proof.prove.SquareProof.to_dict`), the RDW's
        with its two parts under ``"singularity_free"`` and ``"conditioning"`` (the same keys each); or
        ``{"status": "empty"}``.
    seconds : float
        Wall time of the whole certificate.
    posture : str
        Rule of the RDW proof.
    max_boxes : int
        Box budget per square.
    proofs : dict of str to SquareProof
        The proofs themselves.
    """

    status: str
    squares: dict
    seconds: float
    posture: str = "any"
    max_boxes: int = DEFAULT_MAX_BOXES
    proofs: dict = field(default_factory=dict, repr=False, compare=False)

    @property
    def passed(self) -> bool:
        """True when every non-empty square is proved."""
        return self.status == "proved"

    def to_dict(self, detail: bool = True) -> dict:
        """JSON-ready fields; without ``detail`` each square's ``components`` (one entry per sub-square of a proof
        of conditioning: hundreds for a large RDW) are left out, their number stays in its ``explanation``."""
        squares = self.squares if detail else {name: _summary(info) for name, info in self.squares.items()}
        return {"method": "interval arithmetic (orthorobots.proof)", "status": self.status,
                "passed": self.passed, "posture": self.posture, "max_boxes": self.max_boxes, "seconds": self.seconds,
                "squares": squares}

    def summary(self) -> str:
        """One line per square (and per part of the RDW claim)."""
        lines = []
        for name, info in self.squares.items():
            if info["status"] == "empty":
                lines.append(f"{name:8s} empty (nothing claimed)")
                continue
            lines.append(f"{name:8s} {info['status'].upper()}" + ("" if name == "rdw" else f": {_line(info)}"))
            for part in RDW_PARTS if name == "rdw" else ():
                lines.append(f"  {part.replace('_', '-'):16s} {info[part]['status'].upper()}: {_line(info[part])}")
        return "\n".join(lines)


def _summary(info: dict) -> dict:
    """A square's entry without the per-sub-square ``components`` (in it and in its parts)."""
    return {key: _summary(value) if key in RDW_PARTS else value for key, value in info.items() if key != "components"}


def _line(info: dict) -> str:
    text = f"{info['claim']}  [{info['boxes']} boxes, smallest {info['smallest_box']:.2g} rad, {info['seconds']:.2f} s]"
    if info.get("witness") is not None:
        text += f"\n         witness (rho, z) = ({info['witness'][0]:.6g}, {info['witness'][1]:.6g})"
    if info["status"] != "proved" and info.get("explanation"):
        text += f"\n         {info['explanation']}"
    return text


def _geometry(analysis):
    """The chain geometry of an analysis: a design's URDF model read once here, a robot chain's own."""
    if analysis.design is not None:
        from orthorobots.robot.chain_geometry import geometry_from_design

        return geometry_from_design(analysis.design)
    return analysis.workspace.geometry


def _overall(statuses: list[str]) -> str:
    claimed = [s for s in statuses if s != "empty"]
    if not claimed:
        return "empty"
    for status in ("refuted", "undecided"):
        if status in claimed:
            return status
    return "proved"


def _check_analysis(analysis) -> None:
    """:class:`InvalidParameter` unless ``analysis`` is an :class:`~orthorobots.analysis.pipeline.Analysis`."""
    from orthorobots.analysis.pipeline import Analysis

    if not isinstance(analysis, Analysis):
        shown = analysis if isinstance(analysis, (str, int, float)) else type(analysis).__name__
        raise InvalidParameter("analysis", shown, "an Analysis, the result of orthorobots.analyze(design)")


def certify(analysis, max_boxes: int = DEFAULT_MAX_BOXES, posture: str | None = None,
            progress: bool = False) -> Certificate:
    """Prove (or refute) both squares of ``analysis`` by interval arithmetic (see the module notes).

    Parameters
    ----------
    analysis : Analysis
    max_boxes : int
        Box budget per square (at least 1); the RDW's two parts share it.
    posture : {"any", "fixed"}, optional
        Rule of the RDW: some IK solution at every point (the paper's), or one IK branch over the whole square;
        default: the rule the analysis used (``analysis.posture``).
    progress : bool
        Show a progress bar of the boxes.

    Returns
    -------
    Certificate
    """
    _check_analysis(analysis)
    posture = getattr(analysis, "posture", "any") if posture is None else posture
    if posture not in POSTURES:
        raise InvalidParameter("posture", posture, f"one of {', '.join(POSTURES)}")
    if not (isinstance(max_boxes, int) and max_boxes >= 1):
        raise InvalidParameter("max_boxes", max_boxes, "an integer >= 1")
    started = time.perf_counter()
    geometry = _geometry(analysis)
    squares, proofs = {}, {}
    for name, square in (("regular", analysis.regular), ("rdw", analysis.rdw)):
        if square.edge <= 0:
            squares[name] = {"status": "empty"}
            continue
        if name == "regular":
            result = prove_regular(geometry, square, max_boxes=max_boxes, progress=progress)
        else:
            result = prove_rdw(geometry, square, analysis.kmin, posture=posture, max_boxes=max_boxes,
                               progress=progress)
        proofs[name] = result
        squares[name] = result.to_dict()
    return Certificate(status=_overall([s["status"] for s in squares.values()]), squares=squares,
                       seconds=time.perf_counter() - started, posture=posture, max_boxes=max_boxes, proofs=proofs)


# -- the sampled check -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class QuickCheck:
    """Outcome of :func:`quick_check`: named checks and the numbers behind them (a sampled check, not a proof)."""

    passed: bool
    checks: dict[str, bool]
    details: dict[str, float]

    def to_dict(self) -> dict:
        return {"method": "sampled check (not a proof)", "passed": self.passed, "checks": self.checks,
                "details": self.details}

    def summary(self) -> str:
        """One line per check, then the numbers."""
        lines = [f"{'PASS' if ok else 'FAIL'}  {name}" for name, ok in self.checks.items()]
        lines += [f"      {k} = {v:.6g}" for k, v in self.details.items()]
        return "\n".join(lines)


class _PinocchioChecker:
    """Tip positions ``(rho, z)`` and Jacobians at ``theta1 = 0`` from Pinocchio, for a design or a chain."""

    def __init__(self, workspace) -> None:
        if workspace.design is not None:
            from orthorobots.robot.kinematics import make_kinematics

            self._kin = make_kinematics(workspace.design, "pinocchio")
            self._chain = None
        else:
            self._kin, self._chain = None, workspace

    def evaluate(self, t2, t3):
        q = np.column_stack([np.zeros(len(t2)), t2, t3])
        if self._chain is not None:
            p, jac = self._chain.pinocchio_positions(q), self._chain.pinocchio_jacobians(q)
        else:
            p, jac = self._kin.positions(q), self._kin.jacobians(q)
        return np.column_stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]]), jac


def quick_check(analysis, samples: int = 41, grid: int = 361) -> QuickCheck:
    """Sampled check of ``analysis`` (see the module notes: fast, not a proof).

    Parameters
    ----------
    analysis : Analysis
    samples : int
        Samples per edge of each square (``samples**2`` points, edges included).
    grid : int
        Joint grid per axis of the singular trace.

    Returns
    -------
    QuickCheck
    """
    _check_analysis(analysis)
    unit = analysis.workspace.length_scale  # work in normalised lengths (any scale; see orthorobots.analysis.workspace)
    workspace = analysis.workspace.normalized()
    checker = _PinocchioChecker(workspace)
    scale = analysis.rho_max / unit
    checks: dict[str, bool] = {}
    details: dict[str, float] = {}
    for name, square in (("regular", analysis.regular), ("rdw", analysis.rdw)):
        if square.edge <= 0:
            details[f"{name}_empty"] = 1.0
            continue
        pts = square.scaled(1.0 / unit).samples(samples)
        t2, t3, count = workspace.section_ik(pts[:, 0], pts[:, 1])
        valid = np.isfinite(t2)
        reached, jac = checker.evaluate(t2[valid], t3[valid])
        expected = np.repeat(pts, valid.sum(axis=1), axis=0)
        fk_error = float(np.abs(reached - expected).max()) if len(expected) else np.inf
        sigma = np.linalg.svd(jac, compute_uv=False) if len(jac) else np.zeros((0, 3))
        kinv = np.full(t2.shape, -1.0)
        kinv[valid] = sigma[:, 2] / np.maximum(sigma[:, 0], 1e-300)
        best = kinv.max(axis=1)
        checks[f"{name}_reachable"] = bool(count.min() > 0)
        checks[f"{name}_fk_ik"] = fk_error <= 1e-8 * scale
        checks[f"{name}_constant_solution_count"] = bool(count.min() == count.max())
        checks[f"{name}_in_half_plane"] = square.bounds[0] >= 0
        details[f"{name}_fk_error"] = fk_error * unit
        details[f"{name}_solutions"] = float(count.max())
        details[f"{name}_min_kinv"] = float(best.min())
        if name == "rdw":
            checks["rdw_kinv_above_kmin"] = bool(best.min() > analysis.kmin)
    if analysis.regular.edge > 0:
        images = _joint_grid_singular_images(workspace, grid)
        r0, r1, z0, z1 = analysis.regular.scaled(1.0 / unit).bounds
        inside = (images[:, 0] > r0) & (images[:, 0] < r1) & (images[:, 1] > z0) & (images[:, 1] < z1)
        checks["regular_no_singular_image_inside"] = not bool(inside.any())
        details["joint_grid_singular_points"] = float(len(images))
    passed = bool(checks) and all(checks.values())
    return QuickCheck(passed=passed, checks=checks, details=details)


def _joint_grid_singular_images(workspace, n: int) -> np.ndarray:
    """Images of sign changes of det J between neighbours of an n x n joint grid (of a chain's joint box)."""
    box = getattr(workspace, "box", np.array([[-np.pi, np.pi], [-np.pi, np.pi]]))
    t2, t3 = np.meshgrid(np.linspace(*box[0], n), np.linspace(*box[1], n))
    det = np.reshape(workspace.det(t2.ravel(), t3.ravel()), t2.shape)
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
        rho, z = workspace.section_point(g2, g3)
        points.append(np.column_stack([rho, z]))
    return np.concatenate(points)
