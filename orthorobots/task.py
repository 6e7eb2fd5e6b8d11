"""A design for a task: the smallest reach whose dextrous region contains a task rectangle (``orthorobots design``).

The task is a rectangle ``[A, B] x [C, D]`` of the half-section ``(rho, z)`` (a revolved ring in 3D), or the
bounding rectangle of 3D points revolved into the half-section.  The *dextrous region* of a design is the set of
points reached without crossing a singularity with ``k^-1 > kmin`` under the posture rule: some IK solution
(``"any"``, the paper's rule) or one IK branch for the whole rectangle (``"fixed"``, an aspect of
:mod:`orthorobots.posture`, scored by :func:`orthorobots.posture.branch_score`).

Containment test (:class:`ShapeProbe`): a rectangle is inside when dense IK samples of its boundary (41 per edge)
and interior (11 x 11) all have the same non-zero number of IK solutions and ``k^-1 > kmin + kinv_margin``, and no
point of the traced singular curves lies inside it.  This is a sampled test, not a proof.

Eta is scale invariant, but the task is not: rho is measured from the first axis, so the rectangle cannot move.
For a shape (the ratios, ``d4 = 1``) the design is the shape scaled by ``s``, and the rectangle is inside the scaled
region when ``rectangle / s`` is inside the shape's region: a 1-D problem in ``s``.  :func:`smallest_scale` scans
``s`` on a log grid from the smallest scale that reaches the rectangle (48 steps up to 30 times it, 7.4 % apart) and
bisects the first transition to infeasible-below / feasible-above to a relative 1e-3.  A feasible interval of
``s`` narrower than a grid step can be missed.  The outer search minimises ``rho_max = s * rho_max(shape)`` over the
ratios of each family by seeded differential evolution (as :mod:`orthorobots.best`).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from .exceptions import InvalidParameter
from .families import DEFAULT_RATIO_RANGE, Family, log_bounds, select_families

__all__ = ["DEFAULT_KINV_MARGIN", "ScaleSearch", "ShapeProbe", "Task", "TaskDesign", "TaskResult", "design_for_task",
           "smallest_scale"]

#: Required excess of ``k^-1`` over kmin at every sample of the rectangle.
DEFAULT_KINV_MARGIN = 0.005
_GRID, _SPAN, _RTOL = 48, 30.0, 1e-3
_EDGE, _INNER = 41, 11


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
            lines = [ln.strip() for ln in path.read_text(encoding="utf-8").splitlines() if ln.strip()]
        except OSError as error:
            raise InvalidParameter("--points", str(path), f"a readable CSV file ({error.strerror})") from None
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
        from .workspace import DHWorkspace

        self.design, self.kmin, self.posture, self.edge, self.inner = design, kmin, posture, edge, inner
        self.workspace = DHWorkspace(design, backend)
        self.rho_max, _, self.z_max = self.workspace.reach()
        self.singular = self.workspace.singular_curves(5e-4 * design.length_scale).points
        self.table = None
        if posture == "fixed":
            from .posture import aspects

            self.table = aspects(self.workspace, n=512)

    def margins(self, rectangles: list) -> list[tuple[float, int | None]]:
        """For each rectangle ``(r0, r1, z0, z1)``: ``(min k^-1 - kmin, branch)``; the margin is ``-kmin`` when a
        sample is unreachable, the solution count changes, or a singular point lies inside."""
        from .section import point_conditioning

        if not rectangles:
            return []
        parts = [rectangle_samples(b, self.edge, self.inner) for b in rectangles]
        pts = np.concatenate(parts)
        cond = point_conditioning(self.workspace, pts[:, 0], pts[:, 1])
        fields: dict = {}
        if self.posture == "any":
            fields[None] = cond.best
        else:
            from .posture import branch_score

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


def _shape_value(family: Family, log_ratios, task: Task, kmin: float, posture: str, kinv_margin: float) -> dict:
    """One shape of the outer search: the reach of its smallest containing design, or its nearest miss."""
    ratios = [float(10.0 ** v) for v in log_ratios]
    probe = ShapeProbe(family.design(ratios), kmin, posture)
    found = smallest_scale(probe, task, kinv_margin)
    reach = None if found.scale is None else float(found.scale * probe.rho_max)
    return {"ratios": ratios, "scale": found.scale, "rho_max": reach, "best_margin": float(found.best_margin),
            "best_scale": found.best_scale, "branch": found.branch}


def _objective(record: dict, task: Task) -> float:
    if record["rho_max"] is not None:
        return record["rho_max"]
    return 1e6 * task.rho[1] * (1.0 + max(0.0, -record["best_margin"]))


@dataclass(frozen=True)
class TaskDesign:
    """The smallest design of one family for a task, with its checks (``design`` None when infeasible)."""

    family: Family
    design: object
    rho_max: float | None
    scale: float | None
    branch: int | None
    growth: float | None  # how far the rectangle could grow on every side (length units), by the search's test
    check: dict  # independent dense sampling of the rectangle (Pinocchio Jacobians, finer samples)
    inside_rdw_square: bool | None
    certificate: dict
    nearest_miss: dict
    evaluations: int
    seconds: float
    analysis: object = field(default=None, repr=False, compare=False)

    def to_dict(self) -> dict:
        return {"family": self.family.name, "type_selected": self.family.kind,
                "design": None if self.design is None else self.design.as_dict(),
                "design_type": None if self.design is None else self.design.type,
                "rho_max": self.rho_max, "scale": self.scale, "fixed_branch_aspect": self.branch,
                "growth": self.growth,
                "growth_ratio": None if self.growth is None or not self.rho_max else self.growth / self.rho_max,
                "dense_check": self.check, "inside_rdw_square": self.inside_rdw_square,
                "certificate": self.certificate, "nearest_miss": self.nearest_miss,
                "evaluations": self.evaluations, "seconds": self.seconds}


@dataclass(frozen=True)
class TaskResult:
    """:func:`design_for_task`'s answer: per family and overall."""

    task: Task
    kmin: float
    posture: str
    families: list[TaskDesign]
    seconds: float
    reason: str = ""
    kinv_margin: float = DEFAULT_KINV_MARGIN

    @property
    def best(self) -> TaskDesign | None:
        found = [f for f in self.families if f.design is not None]
        return min(found, key=lambda f: f.rho_max) if found else None

    @property
    def feasible(self) -> bool:
        return self.best is not None

    def nearest_miss(self) -> dict | None:
        """The infeasible answer closest to feasible: largest ``min k^-1 - kmin`` over every shape and scale."""
        misses = [f.nearest_miss for f in self.families if f.nearest_miss]
        return max(misses, key=lambda m: m["best_margin"]) if misses else None

    def statement(self) -> str:
        """One sentence: the answer, or why there is none and the nearest miss."""
        best = self.best
        if best is not None:
            lengths = ", ".join(f"{k}={v:.6g}" for k, v in best.design.as_dict().items() if v)
            return (f"smallest design: {best.family.label}: {lengths}; rho_max = {best.rho_max:.6g}; the rectangle "
                    f"could grow by {best.growth:.3g} on every side")
        miss = self.nearest_miss()
        text = "no design found"
        if self.reason:
            text += f": {self.reason}"
        if miss is not None:
            lengths = ", ".join(f"{k}={v:.4g}" for k, v in miss["design"].items() if v)
            text += (f"; nearest miss: {miss['family']} ({lengths}) has min k^-1 - kmin = {miss['best_margin']:.4g} "
                     f"on the rectangle (needs > {self.kinv_margin:g})")
        return text

    def table(self) -> str:
        """A Markdown table, one row per family, then the statement."""
        a, b, c, d = self.task.bounds
        lines = [f"task: rho {a:g}:{b:g}, z {c:g}:{d:g} ({self.task.source}), kmin {self.kmin:g}, posture "
                 f"{self.posture}", "",
                 "| family | design | rho_max | growth | dense check | inside RDW square | certificate |",
                 "|---|---|---|---|---|---|---|"]
        for f in self.families:
            if f.design is None:
                lines.append(f"| {f.family.label} | none (best min k^-1 - kmin "
                             f"{f.nearest_miss['best_margin']:.4g}) | | | | | |")
                continue
            lengths = ", ".join(f"{k}={v:.5g}" for k, v in f.design.as_dict().items() if v)
            lines.append(f"| {f.family.label} | {lengths} | {f.rho_max:.5g} | {f.growth:.3g} | "
                         f"{'passed' if f.check['passed'] else 'FAILED'} ({f.check['min_kinv_minus_kmin']:+.4f}) | "
                         f"{f.inside_rdw_square} | {f.certificate.get('method')}: {f.certificate.get('status')} |")
        lines += ["", self.statement() + f" ({self.seconds:.0f} s)"]
        return "\n".join(lines)

    def to_dict(self) -> dict:
        best = self.best
        return {"task": {"rho": list(self.task.rho), "z": list(self.task.z), "source": self.task.source},
                "kmin": self.kmin, "posture": self.posture, "kinv_margin": self.kinv_margin, "feasible": self.feasible,
                "statement": self.statement(), "families": [f.to_dict() for f in self.families],
                "overall": None if best is None else best.to_dict(), "nearest_miss": self.nearest_miss(),
                "seconds": self.seconds}


def dense_check(design, task: Task, kmin: float, posture: str, branch: int | None = None) -> dict:
    """Independent of the search: the rectangle sampled 4 times finer with Pinocchio's Jacobians, at the design's
    own scale; ``passed`` when every sample has ``k^-1 > kmin`` (the branch's for ``"fixed"``) with a constant
    solution count and no singular point inside."""
    probe = ShapeProbe(design, kmin, posture, backend="pinocchio", edge=4 * _EDGE, inner=4 * _INNER)
    if posture == "fixed" and branch is not None:
        from .posture import branch_score

        pts = rectangle_samples(task.bounds, probe.edge, probe.inner)
        margin, _ = probe.margins([task.bounds])[0]
        values = branch_score(probe.workspace, probe.table, branch)(pts[:, 0], pts[:, 1])
        margin = min(margin, float(values.min()) - kmin)  # the search's branch, not the best of all
    else:
        margin, _ = probe.margins([task.bounds])[0]
    return {"method": "sampled IK (Pinocchio Jacobians), not a proof", "samples": 4 * probe.edge + probe.inner ** 2,
            "min_kinv_minus_kmin": float(margin), "passed": bool(margin > 0)}


def _growth(design, task: Task, kmin: float, posture: str, kinv_margin: float) -> float:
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


def _search_family(family: Family, task: Task, kmin: float, posture: str, seed: int, generations: int,
                   popsize: int, ratio_range, jobs: int, kinv_margin: float, bar, certify: bool) -> TaskDesign:
    from scipy.optimize import differential_evolution

    from ._certify import certify_analysis
    from .analysis import AnalysisOptions, analyze

    started = time.perf_counter()
    records: dict[tuple, dict] = {}

    def evaluate(points):
        points = [tuple(float(v) for v in p) for p in points]
        missing = [p for p in dict.fromkeys(points) if p not in records]
        if missing:
            if jobs == 1 or len(missing) == 1:
                values = [_shape_value(family, p, task, kmin, posture, kinv_margin) for p in missing]
            else:
                from joblib import Parallel, delayed

                values = Parallel(n_jobs=jobs)(delayed(_shape_value)(family, p, task, kmin, posture, kinv_margin)
                                               for p in missing)
            records.update(zip(missing, values, strict=True))
        if bar is not None:
            bar.update(len(points))
        return [records[p] for p in points]

    def objective(x):
        return _objective(evaluate([x])[0], task)

    def mapper(func, iterable):
        pts = list(iterable)
        evaluate(pts)
        return [func(p) for p in pts]

    bounds = log_bounds(family.bounds(ratio_range))
    differential_evolution(objective, bounds, seed=seed, maxiter=generations, popsize=popsize, tol=0.0,
                           polish=False, updating="deferred", workers=mapper, init="latinhypercube")
    feasible = sorted((r for r in records.values() if r["rho_max"] is not None), key=lambda r: r["rho_max"])
    miss = max(records.values(), key=lambda r: r["best_margin"])
    nearest = {"family": family.label, "design": family.design(miss["ratios"]).scaled(miss["best_scale"]).as_dict(),
               "best_margin": miss["best_margin"]}
    if not feasible:
        return TaskDesign(family=family, design=None, rho_max=None, scale=None, branch=None, growth=None, check={},
                          inside_rdw_square=None, certificate={}, nearest_miss=nearest, evaluations=len(records),
                          seconds=time.perf_counter() - started)
    top, nearest = feasible[0], {}
    design = family.design(top["ratios"]).scaled(top["scale"])
    check = dense_check(design, task, kmin, posture, top["branch"])
    result = analyze(design, options=AnalysisOptions(kmin=kmin, posture=posture))
    a, b, c, d = task.bounds
    r0, r1, z0, z1 = result.rdw.bounds
    inside = bool(result.rdw.edge > 0 and r0 <= a and b <= r1 and z0 <= c and d <= z1)
    certificate = certify_analysis(result) if certify else {"method": "none", "status": "not run", "passed": False}
    return TaskDesign(family=family, design=design, rho_max=float(top["rho_max"]), scale=float(top["scale"]),
                      branch=top["branch"], growth=_growth(design, task, kmin, posture, kinv_margin), check=check,
                      inside_rdw_square=inside, certificate=certificate, nearest_miss=nearest,
                      evaluations=len(records), seconds=time.perf_counter() - started, analysis=result)


def design_for_task(task: Task, kmin: float = 0.25, selector: str = "types", posture: str = "any", seed: int = 0,
                    generations: int = 8, popsize: int = 6, ratio_range=DEFAULT_RATIO_RANGE, jobs: int = 1,
                    scheduler: str | None = None, kinv_margin: float = DEFAULT_KINV_MARGIN, progress: bool = False,
                    certify: bool = True) -> TaskResult:
    """The design of smallest reach per family whose dextrous region contains ``task`` (see the module notes).

    Parameters
    ----------
    task : Task
    kmin : float
        Bound on ``k^-1`` (0 < kmin < 1).
    selector : str
        ``"types"`` (the paper's five, default), ``"all"``, a family or a type (:func:`~orthorobots.families.family`).
    posture : {"any", "fixed"}
    seed, generations, popsize : int
        Differential evolution of the ratios (deterministic for a seed).
    ratio_range : (float, float)
        Range of every free ratio.
    jobs : int
        joblib workers; ``scheduler`` routes them to a Dask cluster.
    kinv_margin : float
        Required excess of ``k^-1`` over kmin at every sample.
    progress : bool
        A tqdm bar.
    certify : bool
        Certify the squares of each answer (:func:`orthorobots._certify.certify_analysis`).

    Returns
    -------
    TaskResult
    """
    from contextlib import nullcontext

    from tqdm.auto import tqdm

    from .analysis import AnalysisOptions

    AnalysisOptions(kmin=kmin, posture=posture)
    if not (_finite(kinv_margin) and 0 <= kinv_margin < 1 - kmin):
        raise InvalidParameter("kinv_margin", kinv_margin, f"a number from 0 to below 1 - kmin = {1 - kmin:g}")
    for name, value, low in (("seed", seed, 0), ("generations", generations, 1), ("popsize", popsize, 2)):
        if not (isinstance(value, int) and not isinstance(value, bool) and value >= low):
            raise InvalidParameter(name, value, f"an integer >= {low}")
    families = select_families(selector)
    started = time.perf_counter()
    if task.rho[0] <= 0:
        return TaskResult(task=task, kmin=kmin, posture=posture, families=[], seconds=0.0, kinv_margin=kinv_margin,
                          reason="the rectangle touches rho = 0, the first axis, where every design is singular "
                                 "(the first column of J is e_z x P)")
    context = nullcontext()
    if scheduler:
        from .cluster import dask_backend

        context, jobs = dask_backend(scheduler), -1
    total = sum(popsize * f.dimension * (generations + 1) for f in families)
    bar = tqdm(total=total, desc="shapes", unit="shape", disable=not progress, leave=False)
    out = []
    try:
        with context:
            for fam in families:
                out.append(_search_family(fam, task, kmin, posture, seed, generations, popsize, ratio_range, jobs,
                                          kinv_margin, bar, certify))
    finally:
        bar.close()
    reason = "" if any(f.design is not None for f in out) else (
        "no shape in the searched ratio range holds the rectangle with k^-1 > kmin at every sample")
    return TaskResult(task=task, kmin=kmin, posture=posture, families=out, seconds=time.perf_counter() - started,
                      reason=reason, kinv_margin=kinv_margin)
