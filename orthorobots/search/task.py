"""A design for a task: the smallest reach whose dextrous region contains a task rectangle (``orthorobots design``).

For each family (:mod:`orthorobots.robot.families`) the outer search minimises ``rho_max = s * rho_max(shape)`` over the
ratios (``d4 = 1``) by seeded differential evolution (population updated once per generation, as
:mod:`orthorobots.search.optimize`), where ``s`` is the smallest scale whose dextrous region holds the rectangle
(:func:`orthorobots.search.containment.smallest_scale`).  The answer of a family is checked again, independently of the
search (:func:`orthorobots.search.containment.dense_check`: 4 times denser samples, Pinocchio's Jacobians, the
design's own scale), its squares are certified (:func:`orthorobots.proof.certificate.certify_analysis`), and the growth
of the rectangle that still fits is measured.  An infeasible task gets the nearest miss: the largest
``min k^-1 - kmin`` over every shape and scale tried.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from orthorobots.engine import batched
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.families import DEFAULT_RATIO_RANGE, Family, log_bounds, select_families
from orthorobots.search.containment import DEFAULT_KINV_MARGIN, ShapeProbe, Task, dense_check, smallest_scale
from orthorobots.search.containment import growth as rectangle_growth

__all__ = ["Task", "TaskDesign", "TaskResult", "design_for_task"]


def _finite(x) -> bool:
    return isinstance(x, (int, float, np.floating, np.integer)) and not isinstance(x, bool) and math.isfinite(x)

@batched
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


def _search_family(family: Family, task: Task, kmin: float, posture: str, seed: int, generations: int,
                   popsize: int, ratio_range, jobs: int, kinv_margin: float, bar, certify: bool) -> TaskDesign:
    from scipy.optimize import differential_evolution

    from orthorobots.analysis.pipeline import AnalysisOptions, analyze
    from orthorobots.proof.certificate import certify_analysis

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
                      branch=top["branch"], growth=rectangle_growth(design, task, kmin, posture, kinv_margin),
                      check=check, inside_rdw_square=inside, certificate=certificate, nearest_miss=nearest,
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
        ``"types"`` (the paper's five, default), ``"all"``, a family or a type
        (:func:`~orthorobots.robot.families.family`).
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
        Certify the squares of each answer (:func:`orthorobots.proof.certificate.certify_analysis`).

    Returns
    -------
    TaskResult
    """
    from contextlib import nullcontext

    from tqdm.auto import tqdm

    from orthorobots.analysis.pipeline import AnalysisOptions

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
        from orthorobots.cluster import dask_backend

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
