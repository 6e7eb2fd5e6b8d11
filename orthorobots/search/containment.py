"""Is a task rectangle inside the dextrous region of a design?  The sampled test and the 1-D search in the scale.

The task is a rectangle ``[A, B] x [C, D]`` of the half-section ``(rho, z)`` (a revolved ring in 3D), or the
bounding rectangle of 3D points revolved into the half-section (:meth:`Task.from_points`).  The *dextrous region* of
a design is the set of points reached without crossing a singularity with ``k^-1 > kmin`` under the posture rule:
some IK solution (``"any"``, the paper's rule) or one IK branch for the whole rectangle (``"fixed"``, an aspect of
:mod:`orthorobots.analysis.posture`, scored by :func:`orthorobots.analysis.posture.branch_score`).

Containment test (:class:`ShapeProbe`): a rectangle is inside when dense IK samples of its boundary (41 per edge)
and interior (11 x 11) all have the same non-zero number of IK solutions and ``k^-1 > kmin + kinv_margin``, and no
point of the traced singular curves lies inside it.  This is a sampled test, not a proof.

Eta is scale invariant, but the task is not: rho is measured from the first axis, so the rectangle cannot move.
For a shape (the ratios, ``d4 = 1``) the design is the shape scaled by ``s``, and the rectangle is inside the scaled
region when ``rectangle / s`` is inside the shape's region: a 1-D problem in ``s``.  :func:`smallest_scale` scans
``s`` on a log grid from the smallest scale that reaches the rectangle (48 steps up to 30 times it, 7.4 % apart) and
bisects the first transition to infeasible-below / feasible-above to a relative 1e-3.  A feasible interval of
``s`` narrower than a grid step can be missed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from orthorobots.exceptions import InvalidParameter

__all__ = ["DEFAULT_KINV_MARGIN", "MAX_POINTS_BYTES", "DenseCheck", "ScaleSearch", "ShapeProbe", "Task", "dense_check",
           "growth", "rectangle_samples", "smallest_scale"]

DEFAULT_KINV_MARGIN = 0.005
_GRID, _SPAN, _RTOL = 48, 30.0, 1e-3
_EDGE, _INNER = 41, 11
#: Largest task file :meth:`Task.from_csv` reads (bytes): about a million points.
MAX_POINTS_BYTES = 64 * 2**20


def _finite(x) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool) and math.isfinite(x)


@dataclass(frozen=True)
class Task:
    """A task rectangle of the half-section: ``rho`` in ``[A, B]``, ``z`` in ``[C, D]`` (length units).

    Raises
    ------
    InvalidParameter
        ``rho`` needs ``0 <= A < B``; ``z`` needs ``C < D``.
    """

    rho: tuple[float, float]
    z: tuple[float, float]
    source: str = "rectangle"

    def __post_init__(self) -> None:
        a, b = self.rho
        c, d = self.z
        if not (_finite(a) and _finite(b) and 0 <= a < b):
            raise InvalidParameter("rho", f"{a}:{b}", "A:B with 0 <= A < B (distances from the first axis)")
        if not (_finite(c) and _finite(d) and c < d):
            raise InvalidParameter("z", f"{c}:{d}", "C:D with C < D")
        object.__setattr__(self, "rho", (float(a), float(b)))
        object.__setattr__(self, "z", (float(c), float(d)))

    @classmethod
    def from_points(cls, points) -> Task:
        """The bounding rectangle of 3D points ``(n, 3)`` revolved into the half-section (``rho = hypot(x, y)``)."""
        pts = np.asarray(points, dtype=float)
        if pts.ndim != 2 or pts.shape[1] != 3 or len(pts) < 1 or not np.all(np.isfinite(pts)):
            raise InvalidParameter("points", f"array of shape {pts.shape}", "finite 3D points x, y, z, one per row")
        rho = np.hypot(pts[:, 0], pts[:, 1])
        a, b, c, d = rho.min(), rho.max(), pts[:, 2].min(), pts[:, 2].max()
        if b - a <= 0 or d - c <= 0:
            raise InvalidParameter("points", f"{len(pts)} points", "points spanning a rectangle of non-zero width in "
                                   "rho and in z")
        return cls(rho=(a, b), z=(c, d), source=f"bounding rectangle of {len(pts)} points revolved about z")

    @classmethod
    def from_csv(cls, path) -> Task:
        """:meth:`from_points` of a CSV file of ``x,y,z`` lines (a first line that is not numbers is a header)."""
        path = Path(path)
        try:
            with path.open("rb") as stream:  # a bounded read: a device or a pipe may never end
                data = stream.read(MAX_POINTS_BYTES + 1)
        except OSError as error:
            raise InvalidParameter("--points", str(path), f"a readable CSV file ({error.strerror})") from None
        if len(data) > MAX_POINTS_BYTES:
            raise InvalidParameter("--points", str(path), f"a CSV file of at most {MAX_POINTS_BYTES // 2**20} MiB")
        try:
            text = data.decode("utf-8")
        except UnicodeDecodeError:
            raise InvalidParameter("--points", str(path), "a text CSV file (UTF-8) of x,y,z lines; this one is "
                                   "binary") from None
        lines = [ln.strip() for ln in text.splitlines() if ln.strip()]
        rows = []
        for i, line in enumerate(lines):
            parts = [p.strip() for p in line.split(",")]
            try:
                values = [float(p) for p in parts]
            except ValueError:
                if i == 0:
                    continue
                raise InvalidParameter("--points", f"line {i + 1}: {line!r}", "x,y,z numbers") from None
            if len(values) != 3:
                raise InvalidParameter("--points", f"line {i + 1}: {line!r}", "three numbers x,y,z per line")
            rows.append(values)
        if not rows:
            raise InvalidParameter("--points", str(path), "at least one line x,y,z")
        return cls.from_points(rows)

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        """``(rho_min, rho_max, z_min, z_max)``."""
        return (*self.rho, *self.z)

    def grown(self, delta: float) -> Task:
        """The rectangle grown by ``delta`` on every side (``rho_min`` kept >= 0)."""
        a, b, c, d = self.bounds
        return Task(rho=(max(a - delta, 0.0), b + delta), z=(c - delta, d + delta), source=self.source)


def rectangle_samples(bounds, edge: int = _EDGE, inner: int = _INNER) -> np.ndarray:
    """Points of the closed rectangle ``(r0, r1, z0, z1)``: ``edge`` per side and an ``inner x inner`` grid."""
    r0, r1, z0, z1 = bounds
    t = np.linspace(0.0, 1.0, edge)
    sides = [np.column_stack([r0 + (r1 - r0) * t, np.full(edge, z0)]),
             np.column_stack([r0 + (r1 - r0) * t, np.full(edge, z1)]),
             np.column_stack([np.full(edge, r0), z0 + (z1 - z0) * t]),
             np.column_stack([np.full(edge, r1), z0 + (z1 - z0) * t])]
    rr, zz = np.meshgrid(np.linspace(r0, r1, inner), np.linspace(z0, z1, inner))
    return np.concatenate([*sides, np.column_stack([rr.ravel(), zz.ravel()])])


class ShapeProbe:
    """The containment test of rectangles in the dextrous region of one design (see the module notes).

    Parameters
    ----------
    design : Design
        Any scale (the shape of a search has ``d4 = 1``).
    kmin : float
    posture : {"any", "fixed"}
    backend : {"closed-form", "pinocchio"}
        Source of the Jacobians.
    edge, inner : int
        Samples per side, and per axis of the interior grid.
    """

    def __init__(self, design, kmin: float, posture: str = "any", backend: str = "closed-form",
                 edge: int = _EDGE, inner: int = _INNER) -> None:
        from orthorobots.analysis.workspace import DHWorkspace

        self.design, self.kmin, self.posture, self.edge, self.inner = design, kmin, posture, edge, inner
        self.workspace = DHWorkspace(design, backend)
        self.rho_max, _, self.z_max = self.workspace.reach()
        self.singular = self.workspace.singular_curves(5e-4 * design.length_scale).points
        self.table = None
        if posture == "fixed":
            from orthorobots.analysis.posture import aspects

            self.table = aspects(self.workspace, n=512)

    def margins(self, rectangles: list) -> list[tuple[float, int | None]]:
        """For each rectangle ``(r0, r1, z0, z1)``: ``(min k^-1 - kmin, branch)``; the margin is ``-kmin`` when a
        sample is unreachable, the solution count changes, or a singular point lies inside."""
        from orthorobots.analysis.section import point_conditioning

        if not rectangles:
            return []
        parts = [rectangle_samples(b, self.edge, self.inner) for b in rectangles]
        pts = np.concatenate(parts)
        cond = point_conditioning(self.workspace, pts[:, 0], pts[:, 1])
        fields: dict = {}
        if self.posture == "any":
            fields[None] = cond.best
        else:
            from orthorobots.analysis.posture import branch_score

            for aspect in sorted(self.table.sign):
                fields[aspect] = branch_score(self.workspace, self.table, aspect)(pts[:, 0], pts[:, 1])
        out, start = [], 0
        for bounds, p in zip(rectangles, parts, strict=True):
            sl = slice(start, start + len(p))
            start += len(p)
            count = cond.count[sl]
            r0, r1, z0, z1 = bounds
            s = self.singular
            crossed = bool(np.any((s[:, 0] >= r0) & (s[:, 0] <= r1) & (s[:, 1] >= z0) & (s[:, 1] <= z1)))
            if count.min() == 0 or count.min() != count.max() or crossed or r0 <= 0:
                out.append((-self.kmin, None))
                continue
            best = max(((float(v[sl].min()), a) for a, v in fields.items()), key=lambda t: t[0])
            out.append((best[0] - self.kmin, best[1]))
        return out


@dataclass(frozen=True)
class ScaleSearch:
    """:func:`smallest_scale`'s answer for one shape."""

    scale: float | None  # smallest feasible scale found (None: none)
    best_margin: float  # largest min k^-1 - kmin over the scales tried
    best_scale: float  # where it was
    branch: int | None = None
    evaluations: int = 0


def smallest_scale(probe: ShapeProbe, task: Task, kinv_margin: float = DEFAULT_KINV_MARGIN) -> ScaleSearch:
    """The smallest ``s`` such that ``task / s`` is inside ``probe``'s dextrous region (see the module notes)."""
    a, b, c, d = task.bounds
    s_lo = max(b / probe.rho_max, max(abs(c), abs(d)) / probe.z_max)
    scales = s_lo * _SPAN ** (np.arange(_GRID) / (_GRID - 1))

    def rects(ss):
        return [(a / s, b / s, c / s, d / s) for s in ss]

    values = probe.margins(rects(scales))
    ok = [m > kinv_margin for m, _ in values]
    i_best = int(np.argmax([m for m, _ in values]))
    best_margin, best_scale = values[i_best][0], float(scales[i_best])
    evaluations = len(scales)
    if not any(ok):
        return ScaleSearch(None, best_margin, best_scale, evaluations=evaluations)
    k = ok.index(True)
    hi, branch = float(scales[k]), values[k][1]
    lo = float(scales[k - 1]) if k > 0 else s_lo * (1 - 1e-9)
    while hi - lo > _RTOL * hi:
        mid = 0.5 * (lo + hi)
        m, br = probe.margins(rects([mid]))[0]
        evaluations += 1
        if m > kinv_margin:
            hi, branch = mid, br
        else:
            lo = mid
    return ScaleSearch(hi, best_margin, best_scale, branch, evaluations)


@dataclass(frozen=True)
class DenseCheck:
    """Outcome of :func:`dense_check` (a sampled test, not a proof).

    Attributes
    ----------
    samples : int
        Points of the rectangle tested.
    min_kinv_minus_kmin : float
        Smallest ``k^-1 - kmin`` over them (``-kmin`` when a sample is unreachable, the solution count changes or a
        singular point lies inside).
    """

    samples: int
    min_kinv_minus_kmin: float

    @property
    def passed(self) -> bool:
        """True when every sample has ``k^-1 > kmin``."""
        return self.min_kinv_minus_kmin > 0

    def to_dict(self) -> dict:
        return {"method": "sampled IK (Pinocchio Jacobians), not a proof", "samples": self.samples,
                "min_kinv_minus_kmin": self.min_kinv_minus_kmin, "passed": self.passed}


def dense_check(design, task: Task, kmin: float, posture: str, branch: int | None = None) -> DenseCheck:
    """Independent of the search: the rectangle sampled 4 times finer with Pinocchio's Jacobians, at the design's
    own scale; passed when every sample has ``k^-1 > kmin`` (the branch's for ``"fixed"``) with a constant
    solution count and no singular point inside."""
    probe = ShapeProbe(design, kmin, posture, backend="pinocchio", edge=4 * _EDGE, inner=4 * _INNER)
    if posture == "fixed" and branch is not None:
        from orthorobots.analysis.posture import branch_score

        pts = rectangle_samples(task.bounds, probe.edge, probe.inner)
        margin, _ = probe.margins([task.bounds])[0]
        values = branch_score(probe.workspace, probe.table, branch)(pts[:, 0], pts[:, 1])
        margin = min(margin, float(values.min()) - kmin)  # the search's branch, not the best of all
    else:
        margin, _ = probe.margins([task.bounds])[0]
    return DenseCheck(samples=4 * probe.edge + probe.inner ** 2, min_kinv_minus_kmin=float(margin))


def growth(design, task: Task, kmin: float, posture: str, kinv_margin: float) -> float:
    """Largest ``delta`` (bisection to 1e-4 of the reach) with the grown rectangle still inside."""
    probe = ShapeProbe(design, kmin, posture)
    if probe.margins([task.bounds])[0][0] <= kinv_margin:
        return 0.0
    lo, hi = 0.0, probe.rho_max
    while hi - lo > 1e-4 * probe.rho_max:
        mid = 0.5 * (lo + hi)
        if probe.margins([task.grown(mid).bounds])[0][0] > kinv_margin:
            lo = mid
        else:
            hi = mid
    return lo
