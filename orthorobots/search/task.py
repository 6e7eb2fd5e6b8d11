"""A design for a task: the smallest reach whose dextrous region contains a task rectangle (``orthorobots design``).

For each family (:mod:`orthorobots.robot.families`) the outer search minimises ``rho_max = s * rho_max(shape)`` over the
ratios (``d4 = 1``) on the search driver :mod:`orthorobots.search.evolution` (seeded differential evolution,
population updated once per generation), where ``s`` is the smallest scale whose dextrous region holds the rectangle
(:func:`orthorobots.search.containment.smallest_scale`).  The answer of a family is checked again, independently of the
search (:func:`orthorobots.search.containment.dense_check`: 4 times denser samples, Pinocchio's Jacobians, the
design's own scale), its squares are certified (:func:`orthorobots.proof.certificate.certify`), and the growth of the
rectangle that still fits is measured.  An infeasible task gets the nearest miss: the largest ``min k^-1 - kmin`` over
every shape and scale tried.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from functools import partial

from orthorobots.analysis.options import (
    DEFAULT_KMIN,
    AnalysisOptions,
    check_engine,
    check_integer,
    check_range,
    merge_options,
)
from orthorobots.exceptions import InvalidParameter
from orthorobots.proof.certificate import Certificate
from orthorobots.robot.design import LENGTH_RANGE
from orthorobots.robot.families import DEFAULT_RATIO_RANGE, Family, log_bounds, select_families
from orthorobots.search.containment import (
    DEFAULT_KINV_MARGIN,
    DenseCheck,
    ShapeProbe,
    Task,
    dense_check,
    smallest_scale,
)
from orthorobots.search.containment import growth as rectangle_growth
from orthorobots.search.evolution import Evaluations, certificate, evolve, parallel, progress_bar

__all__ = ["Task", "TaskDesign", "TaskOptions", "TaskResult", "check_task_scale", "design_for_task",
           "planned_shapes"]


@dataclass(frozen=True)
class TaskOptions:
    """Options of :func:`design_for_task`, checked once.

    Parameters
    ----------
    kmin : float
        Bound on ``k^-1`` (0 < kmin < 1).
    posture : {"any", "fixed"}
        Rule of the dextrous region.
    seed, generations, popsize : int
        Differential evolution of the ratios (deterministic for a seed).
    ratio_range : (float, float)
        Range of every free ratio, ``0 < lo < hi``.
    kinv_margin : float
        Required excess of ``k^-1`` over kmin at every sample, from 0 to below ``1 - kmin``.
    engine : {"auto", "numpy", "numba"}, optional
        Engine of the evaluations, in every worker (default: :func:`orthorobots.engine.requested` at the start).
    """

    kmin: float = DEFAULT_KMIN
    posture: str = "any"
    seed: int = 0
    generations: int = 8
    popsize: int = 6
    ratio_range: tuple[float, float] = DEFAULT_RATIO_RANGE
    kinv_margin: float = DEFAULT_KINV_MARGIN
    engine: str | None = None

    def __post_init__(self) -> None:
        AnalysisOptions(kmin=self.kmin, posture=self.posture)
        object.__setattr__(self, "kmin", float(self.kmin))
        margin = self.kinv_margin
        if not (isinstance(margin, (int, float)) and not isinstance(margin, bool) and math.isfinite(margin)
                and 0 <= margin < 1 - self.kmin):
            raise InvalidParameter("kinv_margin", margin, f"a number from 0 to below 1 - kmin = {1 - self.kmin:g}")
        for name, low in (("seed", 0), ("generations", 1), ("popsize", 2)):
            check_integer(name, getattr(self, name), low)
        object.__setattr__(self, "ratio_range", check_range("ratio_range", self.ratio_range))
        check_engine(self.engine)


def _shape_value(family: Family, task: Task, options: TaskOptions, log_ratios) -> dict:
    """One shape of the outer search: the reach of its smallest containing design, or its nearest miss."""
    ratios = [float(10.0 ** v) for v in log_ratios]
    probe = ShapeProbe(family.design(ratios), options.kmin, options.posture)
    found = smallest_scale(probe, task, options.kinv_margin)
    reach = None if found.scale is None else float(found.scale * probe.rho_max)
    return {"ratios": ratios, "scale": found.scale, "rho_max": reach, "best_margin": float(found.best_margin),
            "best_scale": found.best_scale, "branch": found.branch}


def _objective(task: Task, record: dict) -> float:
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
    check: DenseCheck | None  # independent dense sampling of the rectangle (Pinocchio Jacobians, finer samples)
    inside_rdw_square: bool | None
    certificate: Certificate | None  # None when not asked for (or no design)
    nearest_miss: dict
    evaluations: int
    seconds: float
    analysis: object = field(default=None, repr=False, compare=False)

    def to_dict(self, detail: bool = True) -> dict:
        """JSON-ready fields; ``detail``: the certificate's per-sub-square entries too
        (:meth:`~orthorobots.proof.certificate.Certificate.to_dict`)."""
        return {"family": self.family.name, "type_selected": self.family.kind,
                "design": None if self.design is None else self.design.as_dict(),
                "design_type": None if self.design is None else self.design.type,
                "rho_max": self.rho_max, "scale": self.scale, "fixed_branch_aspect": self.branch,
                "growth": self.growth,
                "growth_ratio": None if self.growth is None or not self.rho_max else self.growth / self.rho_max,
                "dense_check": None if self.check is None else self.check.to_dict(),
                "inside_rdw_square": self.inside_rdw_square,
                "certificate": None if self.certificate is None else self.certificate.to_dict(detail),
                "nearest_miss": self.nearest_miss,
                "evaluations": self.evaluations, "seconds": self.seconds}


@dataclass(frozen=True)
class TaskResult:
    """:func:`design_for_task`'s answer: per family and overall."""

    task: Task
    options: TaskOptions
    families: list[TaskDesign]
    seconds: float
    reason: str = ""

    @property
    def kmin(self) -> float:
        return self.options.kmin

    @property
    def posture(self) -> str:
        return self.options.posture

    @property
    def kinv_margin(self) -> float:
        return self.options.kinv_margin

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
            proof = "not run" if f.certificate is None else f.certificate.status
            lines.append(f"| {f.family.label} | {lengths} | {f.rho_max:.5g} | {f.growth:.3g} | "
                         f"{'passed' if f.check.passed else 'FAILED'} ({f.check.min_kinv_minus_kmin:+.4f}) | "
                         f"{f.inside_rdw_square} | {proof} |")
        lines += ["", self.statement() + f" ({self.seconds:.0f} s)"]
        return "\n".join(lines)

    def to_dict(self, detail: bool = True) -> dict:
        """JSON-ready fields: the task, one entry per family and the best overall (:meth:`TaskDesign.to_dict`, with
        ``detail`` or not)."""
        best = self.best
        return {"task": {"rho": list(self.task.rho), "z": list(self.task.z), "source": self.task.source},
                "kmin": self.kmin, "posture": self.posture, "kinv_margin": self.kinv_margin, "feasible": self.feasible,
                "statement": self.statement(), "families": [f.to_dict(detail) for f in self.families],
                "overall": None if best is None else best.to_dict(detail), "nearest_miss": self.nearest_miss(),
                "seconds": self.seconds}


def _search_family(family: Family, task: Task, options: TaskOptions, jobs: int, bar, certify: bool) -> TaskDesign:
    from orthorobots.analysis.pipeline import analyze

    started = time.perf_counter()
    evaluations = Evaluations(partial(_shape_value, family, task, options), jobs=jobs, engine=options.engine, bar=bar)
    evolve(evaluations, partial(_objective, task), log_bounds(family.bounds(options.ratio_range)), seed=options.seed,
           maxiter=options.generations, popsize=options.popsize)
    records = list(evaluations.cache.points.values())
    feasible = sorted((r for r in records if r["rho_max"] is not None), key=lambda r: r["rho_max"])
    miss = max(records, key=lambda r: r["best_margin"])
    nearest = {"family": family.label, "design": family.design(miss["ratios"]).scaled(miss["best_scale"]).as_dict(),
               "best_margin": miss["best_margin"]}
    if not feasible:
        return TaskDesign(family=family, design=None, rho_max=None, scale=None, branch=None, growth=None, check=None,
                          inside_rdw_square=None, certificate=None, nearest_miss=nearest, evaluations=len(records),
                          seconds=time.perf_counter() - started)
    top, kmin, posture = feasible[0], options.kmin, options.posture
    design = family.design(top["ratios"]).scaled(top["scale"])
    check = dense_check(design, task, kmin, posture, top["branch"])
    result = analyze(design, options=AnalysisOptions(kmin=kmin, posture=posture))
    a, b, c, d = task.bounds
    r0, r1, z0, z1 = result.rdw.bounds
    inside = bool(result.rdw.edge > 0 and r0 <= a and b <= r1 and z0 <= c and d <= z1)
    return TaskDesign(family=family, design=design, rho_max=float(top["rho_max"]), scale=float(top["scale"]),
                      branch=top["branch"], growth=rectangle_growth(design, task, kmin, posture, options.kinv_margin),
                      check=check, inside_rdw_square=inside, certificate=certificate(result, certify),
                      nearest_miss={}, evaluations=len(records), seconds=time.perf_counter() - started,
                      analysis=result)


def check_task_scale(task: Task, ratio_range=DEFAULT_RATIO_RANGE) -> None:
    """Refuse a task no design of the search could hold: its designs have lengths of about the task's size times
    ratios up to ``ratio_range`` and the scales the search tries, which must stay inside
    :data:`~orthorobots.robot.design.LENGTH_RANGE`.

    Raises
    ------
    InvalidParameter
        Naming ``rho`` or ``z`` (the coordinate that is too large), or ``rho`` for too small a rectangle.
    """
    lo, hi = LENGTH_RANGE
    r0, r1 = (float(v) for v in check_range("ratio_range", ratio_range))
    margin = 1e3 * r1 / r0  # the ratios of the designs, and the span of the scales the search tries
    a, b, c, d = task.bounds
    extent = max(abs(b), abs(c), abs(d))
    if extent * margin > hi:
        name, value = ("rho", f"{a:g}:{b:g}") if abs(b) >= max(abs(c), abs(d)) else ("z", f"{c:g}:{d:g}")
        raise InvalidParameter(name, value, f"a task within {hi / margin:.0e} of the first axis and of z = 0 (the "
                               f"designs that could hold it would have lengths above {hi:g})")
    if min(b - a, d - c) / margin < lo:
        raise InvalidParameter("rho", f"{a:g}:{b:g}", f"a task rectangle whose sides are at least {lo * margin:.0e} "
                               f"(the designs that could hold it would have lengths below {lo:g})")


def planned_shapes(families, options: TaskOptions) -> int:
    """Task shapes the search of ``families`` evaluates (each family's population, every generation and the first).

    Examples
    --------
    >>> from orthorobots.robot.families import select_families
    >>> planned_shapes(select_families("C"), TaskOptions(generations=8, popsize=6))
    54
    """
    return sum(max(5, options.popsize * f.dimension) * (options.generations + 1) for f in families)


def design_for_task(task: Task, options: TaskOptions | None = None, *, selector: str = "types", jobs: int = 1,
                    scheduler: str | None = None, progress: bool = False, certify: bool = True,
                    kmin: float | None = None, posture: str | None = None, seed: int | None = None,
                    generations: int | None = None, popsize: int | None = None, ratio_range=None,
                    kinv_margin: float | None = None, engine: str | None = None) -> TaskResult:
    """The design of smallest reach per family whose dextrous region contains ``task`` (see the module notes).

    Parameters
    ----------
    task : Task
    options : TaskOptions, optional
        The options of the search; or give them as the keywords ``kmin``, ``posture``, ``seed``, ``generations``,
        ``popsize``, ``ratio_range``, ``kinv_margin``, ``engine`` (see :class:`TaskOptions`; a keyword given beside
        ``options`` must agree with it).
    selector : str
        ``"types"`` (the paper's five, default), ``"all"``, a family or a type
        (:func:`~orthorobots.robot.families.family`).
    jobs : int
        joblib workers; ``scheduler`` routes them to a Dask cluster.
    progress : bool
        A progress bar (tqdm on a terminal, plain lines elsewhere).
    certify : bool
        Certify the squares of each answer (:func:`orthorobots.proof.certificate.certify`).

    Returns
    -------
    TaskResult

    Raises
    ------
    InvalidParameter
        An option outside what is allowed, or a keyword that disagrees with ``options`` (naming both).
    """
    options = merge_options(options, TaskOptions, kmin=kmin, posture=posture, seed=seed, generations=generations,
                            popsize=popsize, ratio_range=ratio_range, kinv_margin=kinv_margin, engine=engine)
    families = select_families(selector)
    check_task_scale(task, options.ratio_range)
    started = time.perf_counter()
    if task.rho[0] <= 0:
        return TaskResult(task=task, options=options, families=[], seconds=0.0,
                          reason="the rectangle touches rho = 0, the first axis, where every design is singular "
                                 "(the first column of J is e_z x P)")
    bar = progress_bar(planned_shapes(families, options), "shapes", "shape", progress)
    try:
        with parallel(jobs, scheduler) as n_jobs:
            out = [_search_family(fam, task, options, n_jobs, bar, certify) for fam in families]
    finally:
        bar.close()
    reason = "" if any(f.design is not None for f in out) else (
        "no shape in the searched ratio range holds the rectangle with k^-1 > kmin at every sample")
    return TaskResult(task=task, options=options, families=out, seconds=time.perf_counter() - started,
                      reason=reason)
