"""The best orthogonal 3R: the largest eta per family under a designer's constraints (``orthorobots optimize``).

Each family (:mod:`orthorobots.robot.families`) is searched over ``log10`` of its free ratios (``d4 = 1``) by the
search driver :mod:`orthorobots.search.evolution` (scipy's differential evolution, deterministic for a seed,
population updated once per generation so that the answer does not depend on the number of workers), then the best
few feasible points are polished by its parallel compass search.
Every point is analysed at the search resolution (default 32); the constraints (``non-cuspidal``,
``well-connected``, ``fully-4-solution``) are decided by :func:`orthorobots.analysis.topology.classify` at the search's
classify resolution (default 64).  An infeasible point scores the sum over its broken constraints of ``1 + distance``
(distance in [0, 1]: the 2-solution share of the workspace, the number of cusps / 10; any feasible point scores
``-eta <= 0``), a failed analysis ``+12``.

The answer of a family is verified: the best feasible point is analysed again at the final resolution (default 64,
both posture rules), classified at 128, and certified (:func:`orthorobots.proof.certificate.certify`); if it breaks
a constraint there, the next best feasible point is tried.

Resumable: every evaluated point is stored in a JSON cache named after a hash of the options that change its value
(kmin, posture, constraints, resolutions); a rerun with the same seed replays the same points from the cache, and
evaluates only what is missing (e.g. after an interruption or with a larger budget).
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from functools import partial
from pathlib import Path

import numpy as np

from orthorobots.analysis.options import DEFAULT_KMIN, AnalysisOptions, check_engine, check_integer, check_range
from orthorobots.exceptions import InvalidParameter, OrthorobotsError
from orthorobots.proof.certificate import Certificate
from orthorobots.robot.families import DEFAULT_RATIO_RANGE, Family, log_bounds, select_families
from orthorobots.search._evalcache import EvaluationCache
from orthorobots.search.evolution import Evaluations, certificate, compass, evolve, parallel, progress_bar

__all__ = ["REQUIREMENTS", "EvaluationCache", "FamilyBest", "OptimizeResult", "SearchOptions", "evaluate_point",
           "optimize", "optimize_family", "planned_evaluations"]

#: The constraints a designer may require, and the Topology property each one reads.
REQUIREMENTS = {"non-cuspidal": ("cuspidal", False), "well-connected": ("well_connected", True),
                "fully-4-solution": ("fully_4_solution", True)}
_FAILED = 4.0


@dataclass(frozen=True)
class SearchOptions:
    """Options of :func:`optimize`, checked once.

    Parameters
    ----------
    kmin : float
        Bound on ``k^-1`` in the RDW (0 < kmin < 1).
    posture : {"any", "fixed"}
        Rule of the RDW whose eta is maximised.
    requires : tuple of str
        Constraints, from :data:`REQUIREMENTS`.
    ratio_range : (float, float)
        Range of every free ratio, ``0 < lo < hi``.
    resolution : int
        Section resolution of the search (16 to 4096).
    final_resolution : int
        Section resolution of the verified answer.
    classify_resolution : int
        Resolution of ``classify`` during the search (the answer is classified at 128).
    seed : int
        Seed of differential evolution.
    generations : int
        Differential-evolution generations (``maxiter``).
    popsize : int
        Population per free ratio.
    polish : int
        Number of best feasible points polished by compass search.
    polish_steps : int
        Compass-search iterations per polished point. The step starts at 5 % of the widest log-ratio bound and
        halves when no poll improves: 8 steps end below 0.04 % of it. Three, the earlier default, stopped B1's
        search at d3/d4 = 1.632 (eta 0.557) beside its narrow peak at 1.59 (0.567), which the independent brute
        force of ``tests/reference_g_ray.json`` confirms.
    engine : {"auto", "numpy", "numba"}, optional
        Engine of the evaluations, in every worker (default: :func:`orthorobots.engine.requested` when the search
        starts).
    """

    kmin: float = DEFAULT_KMIN
    posture: str = "any"
    requires: tuple[str, ...] = ()
    ratio_range: tuple[float, float] = DEFAULT_RATIO_RANGE
    resolution: int = 32
    final_resolution: int = 64
    classify_resolution: int = 64
    seed: int = 0
    generations: int = 6
    popsize: int = 5
    polish: int = 2
    polish_steps: int = 8
    engine: str | None = None

    def __post_init__(self) -> None:
        AnalysisOptions(kmin=self.kmin, resolution=self.resolution, posture=self.posture)
        AnalysisOptions(kmin=self.kmin, resolution=self.final_resolution, posture=self.posture)
        for name in self.requires:
            if name not in REQUIREMENTS:
                raise InvalidParameter("require", name, f"one of {', '.join(REQUIREMENTS)}")
        object.__setattr__(self, "requires", tuple(sorted(set(self.requires))))
        object.__setattr__(self, "ratio_range", check_range("ratio_range", self.ratio_range))
        for name, low, high in (("classify_resolution", 16, 4096), ("seed", 0, 2**32 - 1), ("generations", 1, 10000),
                                ("popsize", 2, 1000), ("polish", 0, 100), ("polish_steps", 0, 100)):
            check_integer(name, getattr(self, name), low, high)
        check_engine(self.engine)

    def cache_key(self) -> str:
        """Hash of the options that change the value of a point (not the budget, not the seed)."""
        keep = {k: v for k, v in asdict(self).items() if k in ("kmin", "posture", "requires", "resolution",
                                                               "classify_resolution")}
        keep["record_format"] = 2
        text = json.dumps(keep, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]


def _point_key(family: Family, log_ratios) -> str:
    """The key of a point in the JSON cache (12 significant digits of each ``log10`` ratio)."""
    return family.name + "|" + ",".join(f"{float(v):.12g}" for v in log_ratios)


def evaluate_point(family: Family, log_ratios, options: SearchOptions) -> dict:
    """Analyse one point of a family's search space (``log10`` ratios): eta, both postures' inputs, topology.

    Returns a JSON-ready record ``{"eta", "regular_ratio", "rho_max", "flags", "broken", "error"}``; ``flags`` holds
    the topology properties read by the required constraints (classify runs only when some are required).
    """
    from orthorobots.analysis.pipeline import analyze

    record = {"ratios": [float(10.0 ** v) for v in log_ratios], "eta": 0.0, "regular_ratio": 0.0, "rho_max": None,
              "flags": {}, "broken": [], "violation": 0.0, "error": None}
    try:
        design = family.design(record["ratios"])
        result = analyze(design, options=AnalysisOptions(kmin=options.kmin, resolution=options.resolution,
                                                         backend="closed-form", posture=options.posture))
        record.update(eta=float(result.eta), regular_ratio=float(result.regular_ratio), rho_max=float(result.rho_max))
        if options.requires:
            from orthorobots.analysis.topology import classify

            topo = classify(design, options.classify_resolution)
            for name in options.requires:
                prop, wanted = REQUIREMENTS[name]
                record["flags"][prop] = bool(getattr(topo, prop))
                if bool(getattr(topo, prop)) != wanted:
                    record["broken"].append(name)
                    record["violation"] += 1.0 + _distance(name, topo)
    except OrthorobotsError as error:  # an analysis that fails is an infeasible point, recorded with its reason
        record["error"] = f"{type(error).__name__}: {error}"
    return record


def _distance(name: str, topo) -> float:
    """How far a design is from meeting a constraint it breaks, in [0, 1] (a slope for the search)."""
    share = min(float(topo.two_solution_ratio), 1.0)
    if name == "non-cuspidal":
        return min(len(topo.cusps), 10) / 10.0
    if name == "fully-4-solution":
        return share
    return min(share + 0.5 * (topo.toroidal_voids > 0) + 0.5 * (not topo.t_connected), 1.0)


def score(record: dict) -> float:
    """The minimised objective: ``-eta`` of a feasible point; for an infeasible one, the sum over the broken
    constraints of ``1 + distance`` (the 2-solution share of the workspace, the number of cusps / 10, ...)."""
    if record["error"] is not None:
        return _FAILED * len(REQUIREMENTS)
    if record["broken"]:
        return float(record.get("violation") or len(record["broken"]))
    return -float(record["eta"])


@dataclass(frozen=True)
class FamilyBest:
    """The verified best design of one family (``design`` is None when no feasible point was found; ``certificate``
    None when it was not asked for)."""

    family: Family
    design: object
    eta: float
    eta_by_posture: dict
    regular_ratio: float
    topology: dict
    certificate: Certificate | None
    search_eta: float
    evaluations: int
    feasible: int
    failed: int
    seconds: float
    note: str = ""
    analysis: object = field(default=None, repr=False, compare=False)

    def to_dict(self, detail: bool = True) -> dict:
        """JSON-ready fields; ``detail``: the certificate's per-sub-square entries too
        (:meth:`~orthorobots.proof.certificate.Certificate.to_dict`)."""
        out = {"family": self.family.name, "type_selected": self.family.kind, "free": list(self.family.free),
               "design": None if self.design is None else self.design.as_dict(),
               "design_type": None if self.design is None else self.design.type,
               "eta": self.eta, "eta_by_posture": self.eta_by_posture, "regular_ratio": self.regular_ratio,
               "topology": self.topology, "search_eta": self.search_eta,
               "certificate": None if self.certificate is None else self.certificate.to_dict(detail),
               "evaluations": self.evaluations, "feasible_evaluations": self.feasible,
               "failed_evaluations": self.failed, "seconds": self.seconds}
        if self.note:
            out["note"] = self.note
        return out


def _verify(family: Family, ratios, options: SearchOptions, certify: bool, max_boxes: int | None):
    """Analysis at the final resolution (both postures), classify at 128, the certificate; None when infeasible."""
    from orthorobots.analysis.pipeline import analyze
    from orthorobots.analysis.topology import classify

    design = family.design(ratios)
    result = analyze(design, options=AnalysisOptions(kmin=options.kmin, resolution=options.final_resolution,
                                                     posture=options.posture, both_postures=True))
    topo = classify(design, 128)
    for name in options.requires:
        prop, wanted = REQUIREMENTS[name]
        if bool(getattr(topo, prop)) != wanted:
            return None
    topology = {"cuspidal": bool(topo.cuspidal), "well_connected": bool(topo.well_connected),
                "fully_4_solution": bool(topo.fully_4_solution)}
    return result, topology, certificate(result, certify, max_boxes)


def planned_evaluations(dimension: int, options: SearchOptions) -> int:
    """Points a family's search of ``dimension`` free ratios evaluates at most (its population each generation and the
    initial one, then the polls of the compass polish; points already in the cache are not computed again).

    Examples
    --------
    >>> planned_evaluations(2, SearchOptions(generations=6, popsize=5, polish=2, polish_steps=3))
    96
    """
    return (max(5, options.popsize * dimension) * (options.generations + 1)
            + options.polish * (options.polish_steps * 2 * dimension + 1))


def optimize_family(family: Family, options: SearchOptions, cache: EvaluationCache | None = None, jobs: int = 1,
                    progress: bool = False, certify: bool = True, max_boxes: int | None = None) -> FamilyBest:
    """Search one family (see the module notes) and verify its answer.

    Parameters
    ----------
    family : Family
    options : SearchOptions
    cache : EvaluationCache, optional
        Evaluated points (in memory when omitted).
    jobs : int
        joblib workers (-1: all cores); under a Dask ``parallel_config`` they run on the cluster.
    progress : bool
        A progress bar (tqdm on a terminal, plain lines elsewhere) of the evaluations.
    certify : bool
        Certify the answer (:func:`orthorobots.proof.certificate.certify`).
    max_boxes : int, optional
        Box budget of the proof.

    Returns
    -------
    FamilyBest
    """
    started = time.perf_counter()
    cache = cache if cache is not None else EvaluationCache(None, options.cache_key())
    bounds = log_bounds(family.bounds(options.ratio_range))
    bar = progress_bar(planned_evaluations(family.dimension, options), family.label, "pt", progress)
    evaluations = Evaluations(partial(evaluate_point, family, options=options), jobs=jobs, engine=options.engine,
                              cache=cache, key=partial(_point_key, family), bar=bar)
    try:
        evolve(evaluations, score, bounds, seed=options.seed, maxiter=options.generations, popsize=options.popsize)
        ranked = sorted((score(cache.get(k)), k) for k in evaluations.seen)
        starts = [np.array([float(v) for v in k.split("|")[1].split(",")]) for s, k in ranked[:options.polish] if s < 0]
        if starts and options.polish_steps:
            compass(evaluations, score, starts, bounds, options.polish_steps)
    finally:
        bar.close()
    mine = evaluations.seen_records()
    feasible = sorted((r for r in mine if r["error"] is None and not r["broken"]), key=lambda r: -r["eta"])
    failed = sum(r["error"] is not None for r in mine)
    common = {"evaluations": evaluations.evaluated, "feasible": len(feasible), "failed": failed}
    for record in feasible[:5]:
        verified = _verify(family, record["ratios"], options, certify, max_boxes)
        if verified is None:
            continue
        result, topology, cert = verified
        return FamilyBest(family=family, design=result.design, eta=float(result.eta),
                          eta_by_posture={k: float(v.edge / result.rho_max) for k, v in
                                          result.rdw_by_posture.items()},
                          regular_ratio=float(result.regular_ratio), topology=topology, certificate=cert,
                          search_eta=float(record["eta"]), seconds=time.perf_counter() - started, analysis=result,
                          **common)
    note = ("no feasible point found" if not feasible else
            "the best feasible points broke a constraint when classified at resolution 128")
    return FamilyBest(family=family, design=None, eta=0.0, eta_by_posture={}, regular_ratio=0.0, topology={},
                      certificate=None, search_eta=0.0, seconds=time.perf_counter() - started, note=note, **common)


@dataclass(frozen=True)
class OptimizeResult:
    """:func:`optimize`'s answer: the best per family, and overall."""

    options: SearchOptions
    families: list[FamilyBest]
    seconds: float
    cache_path: str | None = None
    reused: int = 0

    @property
    def best(self) -> FamilyBest | None:
        """The family answer with the largest verified eta (None when no family has a feasible design)."""
        found = [f for f in self.families if f.design is not None]
        return max(found, key=lambda f: f.eta) if found else None

    def to_dict(self, detail: bool = True) -> dict:
        """JSON-ready fields: the options, one entry per family and the best overall (:meth:`FamilyBest.to_dict`,
        with ``detail`` or not)."""
        best = self.best
        return {"options": {**asdict(self.options), "requires": list(self.options.requires)},
                "families": [f.to_dict(detail) for f in self.families],
                "overall": None if best is None else best.to_dict(detail), "seconds": self.seconds,
                "cache": self.cache_path, "cached_evaluations_reused": self.reused}

    def table(self) -> str:
        """A Markdown table, one row per family."""
        other = "fixed" if self.options.posture == "any" else "any"
        lines = [f"| family | design (d4 = 1) | eta ({self.options.posture}) | eta ({other}) | a_reg/rho_max | "
                 "cuspidal | well-connected | certificate |", "|---|---|---|---|---|---|---|---|"]
        for f in self.families:
            if f.design is None:
                lines.append(f"| {f.family.label} | {f.note} | | | | | | |")
                continue
            lengths = ", ".join(f"{k}={v:.4g}" for k, v in f.design.as_dict().items() if v)
            lines.append(f"| {f.family.label} | {lengths} | {f.eta:.3f} | {f.eta_by_posture.get(other, math.nan):.3f} "
                         f"| {f.regular_ratio:.3f} | {f.topology['cuspidal']} | {f.topology['well_connected']} | "
                         f"{'not run' if f.certificate is None else f.certificate.status} |")
        best = self.best
        if best is not None:
            lines.append(f"\noverall: {best.family.label}, eta = {best.eta:.3f} ({self.seconds:.0f} s)")
        return "\n".join(lines)


def default_cache_path(options: SearchOptions) -> Path:
    """``runs/optimize-<key>.json``: the default cache of an option set."""
    return Path("runs") / f"optimize-{options.cache_key()}.json"


def optimize(selector: str = "all", options: SearchOptions | None = None, cache_path=None, jobs: int = 1,
             scheduler: str | None = None, progress: bool = False, certify: bool = True,
             max_boxes: int | None = None) -> OptimizeResult:
    """The best design of each selected family under the constraints, and the best overall.

    Parameters
    ----------
    selector : str
        ``"all"``, ``"types"``, a family (``"d3,d4"``, ``"general"``) or a type (``"H"``).
    options : SearchOptions, optional
    cache_path : str or Path, optional
        The JSON cache of evaluated points (default :func:`default_cache_path`); ``False`` for none.
    jobs : int
        joblib workers (-1: all cores).
    scheduler : str, optional
        Address of a Dask scheduler: the evaluations run on its workers.
    progress : bool
        A progress bar (tqdm on a terminal, plain lines elsewhere) per family.
    certify : bool
        Certify each family's answer.
    max_boxes : int, optional
        Box budget of the proof.

    Returns
    -------
    OptimizeResult
    """
    options = options or SearchOptions()
    families = select_families(selector)
    if cache_path is None:
        cache_path = default_cache_path(options)
    cache = EvaluationCache(cache_path or None, options.cache_key())
    started = time.perf_counter()
    with parallel(jobs, scheduler) as n_jobs:
        out = [optimize_family(fam, options, cache, jobs=n_jobs, progress=progress, certify=certify,
                               max_boxes=max_boxes) for fam in families]
    return OptimizeResult(options=options, families=out, seconds=time.perf_counter() - started,
                          cache_path=None if not cache_path else str(cache_path), reused=cache.reused)
