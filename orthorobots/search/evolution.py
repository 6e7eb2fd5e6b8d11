"""The one driver of the design searches: differential evolution over a cached, parallel map of evaluations.

The three searches (:func:`~orthorobots.search.type_optimum.best_design` over a type's plane,
:func:`~orthorobots.search.optimize.optimize` over a family's ratios, :func:`~orthorobots.search.task.design_for_task`
over the shapes that hold a task) differ in what a point is worth and in how their answer is checked.  What they share
is here, written once:

- :class:`Evaluations`: the map ``point -> record`` of one search.  Each point is evaluated once (the records live in
  an :class:`~orthorobots.search._evalcache.EvaluationCache`, in memory or in a JSON file that makes a search
  resumable); the missing points of a batch run in parallel with joblib (loky worker processes, or a Dask cluster
  inside :func:`parallel`).
- The engine (:mod:`orthorobots.engine`) travels with the evaluations: the one the search was started with (its
  options' ``engine``, else :func:`orthorobots.engine.requested` at the start) is applied around every evaluation in
  the worker (:func:`run_point`), so ``with engine.use("numpy"):`` reaches worker processes that never saw the
  caller's context variable.
- :func:`evolve`: scipy's ``differential_evolution``, deterministic for a seed.  In parallel mode the population is
  updated once per generation (``updating="deferred"``) and each generation is one batch, so the answer does not
  depend on the number of workers.
- :func:`compass`: a parallel compass search that polishes the best points of a search through the same map.
- :func:`certificate`: the certificate of an answer, the proof's own
  :class:`~orthorobots.proof.certificate.Certificate` (or None when it was not asked for): one shape for every search.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager

import numpy as np

from orthorobots import engine as engines
from orthorobots.proof.certificate import DEFAULT_MAX_BOXES, Certificate
from orthorobots.search._evalcache import EvaluationCache

__all__ = ["Evaluations", "certificate", "compass", "evolve", "exact_key", "parallel", "progress_bar", "run_point",
           "search_engine"]


def search_engine(name: str | None) -> str:
    """The engine a search runs its evaluations with: ``name``, else the one requested now (checked)."""
    name = engines.requested() if name is None else name
    engines.resolve(name)  # an unknown name, or numba when it cannot be imported: InvalidParameter
    return name


def run_point(engine: str, function: Callable, point):
    """``function(point)`` as one analysis of a batch, under ``engine`` (runs in the worker)."""
    with engines.use(engine), engines.batch():
        return function(point)


def exact_key(point) -> tuple[float, ...]:
    """The key of a point in a cache kept in memory: its coordinates, exactly."""
    return tuple(float(v) for v in point)


class Evaluations:
    """The cached, parallel map ``point -> record`` of one search.

    Parameters
    ----------
    function : callable
        ``function(point) -> record`` (a JSON-ready dict when the cache is a file); picklable for ``jobs != 1``.
    jobs : int
        joblib workers (-1: all cores; 1: in this process).
    engine : str, optional
        Engine of the evaluations (default :func:`search_engine`).
    cache : EvaluationCache, optional
        Where the records live (default: in memory).
    key : callable
        ``key(point)``: the cache key of a point (default :func:`exact_key`).
    bar : tqdm, optional
        Advanced by the points asked for.

    Attributes
    ----------
    seen : dict
        The keys asked for by this search, in order (its answer depends on them, not on what else the cache holds).
    evaluated : int
        Points asked for (a point asked for twice counts twice).
    """

    def __init__(self, function: Callable, jobs: int = 1, engine: str | None = None,
                 cache: EvaluationCache | None = None, key: Callable = exact_key, bar=None) -> None:
        self.function, self.jobs, self.engine = function, jobs, search_engine(engine)
        self.cache = cache if cache is not None else EvaluationCache(None, "memory")
        self.key, self.bar = key, bar
        self.seen: dict = {}
        self.evaluated = 0

    def _compute(self, points: list) -> list:
        if self.jobs == 1 or len(points) <= 1:
            return [run_point(self.engine, self.function, p) for p in points]
        from joblib import Parallel, delayed

        return Parallel(n_jobs=self.jobs)(delayed(run_point)(self.engine, self.function, p) for p in points)

    def records(self, points: Sequence, count: bool = True) -> list:
        """The records of ``points``, computing the missing ones in one parallel batch (``count``: count them)."""
        points = [np.asarray(p, dtype=float) for p in points]
        keys = [self.key(p) for p in points]
        self.seen.update(dict.fromkeys(keys))
        missing = {}
        for k, p in zip(keys, points, strict=True):
            if k not in self.cache:
                missing.setdefault(k, p)
            elif count:
                self.cache.reused += 1
        if missing:
            for k, record in zip(missing, self._compute(list(missing.values())), strict=True):
                self.cache.put(k, record)
            self.cache.save()
        if count:
            self.evaluated += len(points)
            if self.bar is not None:
                self.bar.update(len(points))
        return [self.cache.get(k) for k in keys]

    def seen_records(self) -> list:
        """The records of the points this search asked for, in order."""
        return [self.cache.get(k) for k in self.seen]


def evolve(evaluations: Evaluations, objective: Callable, bounds, *, seed: int, maxiter: int, popsize: int,
           tol: float = 0.0, init: str = "latinhypercube", x0=None, batched: bool = True):
    """Minimise ``objective(record)`` over ``bounds`` with scipy's differential evolution (no polish).

    Parameters
    ----------
    evaluations : Evaluations
        The map that gives each point its record.
    objective : callable
        ``objective(record) -> float``, minimised.
    bounds : sequence of (float, float)
    seed, maxiter, popsize : int
        As scipy's (deterministic for a seed).
    tol : float
        scipy's relative convergence tolerance (0: run every generation).
    init : str
        scipy's initial population (``"latinhypercube"``, ``"sobol"``, ...).
    x0 : array-like, optional
        A point put into the initial population.
    batched : bool
        True: one batch per generation, the population updated once per generation (``updating="deferred"``);
        False: scipy evaluates one point at a time and updates the population at once (``"immediate"``).

    Returns
    -------
    scipy.optimize.OptimizeResult
    """
    from scipy.optimize import differential_evolution

    def scalar(x) -> float:  # batched, scipy calls it only inside batch(), on records made (and counted) there
        return objective(evaluations.records([x], count=not batched)[0])

    def batch(func, iterable) -> list:
        points = list(iterable)
        evaluations.records(points)
        return [func(p) for p in points]

    return differential_evolution(scalar, bounds, seed=seed, maxiter=maxiter, popsize=popsize, tol=tol, polish=False,
                                  updating="deferred" if batched else "immediate", workers=batch if batched else 1,
                                  init=init, x0=x0)


def compass(evaluations: Evaluations, objective: Callable, starts: list, bounds, steps: int) -> None:
    """Parallel compass search from each start: all poll points of a round in one batch of ``evaluations``.

    The step starts at 5 % of the widest bound and halves when no poll point improves on a start.
    """
    lo, hi = np.array([b[0] for b in bounds]), np.array([b[1] for b in bounds])
    current = [np.asarray(s, dtype=float) for s in starts]
    values = [objective(r) for r in evaluations.records(current)]
    step = [0.05 * (hi - lo).max()] * len(current)
    for _ in range(steps):
        polls, owner = [], []
        for i, x in enumerate(current):
            for j in range(len(x)):
                for sign in (1.0, -1.0):
                    p = x.copy()
                    p[j] = np.clip(p[j] + sign * step[i], lo[j], hi[j])
                    polls.append(p)
                    owner.append(i)
        scores = [objective(r) for r in evaluations.records(polls)]
        for i in range(len(current)):
            s, k = min((s, k) for k, (s, o) in enumerate(zip(scores, owner, strict=True)) if o == i)
            if s < values[i]:
                current[i], values[i] = polls[k], s
            else:
                step[i] /= 2


@contextmanager
def parallel(jobs: int, scheduler: str | None = None) -> Iterator[int]:
    """The joblib ``n_jobs`` of a search's evaluations: ``jobs``, or -1 with every batch routed to the Dask
    scheduler at ``scheduler`` for the duration (:func:`orthorobots.cluster.dask_backend`)."""
    if not scheduler:
        yield jobs
        return
    from orthorobots.cluster import dask_backend

    with dask_backend(scheduler):
        yield -1


def progress_bar(total: int, desc: str, unit: str, enabled: bool):
    """The progress bar of a search's evaluations (:func:`orthorobots._progress.bar`: tqdm on a terminal, plain lines
    at an interval elsewhere; a disabled one when not ``enabled``)."""
    from orthorobots._progress import bar

    return bar(total, desc, unit, enabled=enabled)


def certificate(analysis, certify: bool = True, max_boxes: int | None = None) -> Certificate | None:
    """The certificate of a search's answer: :func:`orthorobots.proof.certificate.certify` of ``analysis``.

    Returns
    -------
    Certificate or None
        None when ``certify`` is False (not asked for).
    """
    if not certify:
        return None
    from orthorobots.proof.certificate import certify as prove

    return prove(analysis, max_boxes=DEFAULT_MAX_BOXES if max_boxes is None else int(max_boxes))
