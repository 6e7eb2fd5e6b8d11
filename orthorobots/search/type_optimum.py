"""The best design of a type: eta maximised over its parameter space by differential evolution (scipy).

The search runs on the driver :mod:`orthorobots.search.evolution` (the one the other design searches use): seeded,
each point analysed once, ``workers`` evaluations at a time in worker processes under the caller's engine.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import partial

import numpy as np

from orthorobots.analysis.options import AnalysisOptions, check_integer
from orthorobots.analysis.pipeline import Analysis, analyze
from orthorobots.proof.certificate import Certificate
from orthorobots.robot.space import ParameterSpace
from orthorobots.search.evolution import Evaluations, certificate, evolve

__all__ = ["DEFAULT_POPSIZE", "BestDesign", "best_design"]

#: Population of differential evolution per search dimension (scipy's ``popsize``).
DEFAULT_POPSIZE = 10


@dataclass(frozen=True)
class BestDesign:
    """The optimiser's answer for one type.

    Attributes
    ----------
    point : tuple of float
        ``(x, y)`` in the type's plane (for scale-invariant types, on the circle of radius HI).
    analysis : Analysis
        Full analysis of the optimum at the sweep's options.
    certificate : Certificate
    evaluations : int
    """

    point: tuple[float, float]
    analysis: Analysis
    certificate: Certificate
    evaluations: int

    @property
    def eta(self) -> float:
        return self.analysis.eta

    def to_record(self) -> dict:
        """What a sweep store keeps of this answer (JSON): the point, eta and the number of analyses."""
        return {"point": [float(v) for v in self.point], "eta": float(self.eta), "evaluations": self.evaluations}

    @classmethod
    def from_record(cls, record: dict, sp: ParameterSpace, options: AnalysisOptions) -> BestDesign:
        """The answer rebuilt from :meth:`to_record`: one analysis of the stored point (not a new search)."""
        point = (float(record["point"][0]), float(record["point"][1]))
        analysis = analyze(sp.design(*point), options=options)
        return cls(point=point, analysis=analysis, certificate=certificate(analysis),
                   evaluations=int(record["evaluations"]))


def _point(sp: ParameterSpace, radius: float, v) -> tuple[float, float]:
    """The point of the type's plane of a search coordinate (an angle on the circle of ``radius`` for scale-invariant
    types)."""
    if sp.scale_invariant:
        return radius * math.cos(v[0]), radius * math.sin(v[0])
    return float(v[0]), float(v[1])


def _minus_eta(sp: ParameterSpace, radius: float, options: AnalysisOptions, v) -> float:
    """``-eta`` of a search coordinate (0 where the type does not allow the point or the analysis fails)."""
    x, y = _point(sp, radius, v)
    if not bool(sp.allowed(x, y)):
        return 0.0
    try:
        return -analyze(sp.design(x, y), options=options).eta
    except Exception:  # a point that cannot be analysed is no optimum
        return 0.0


def best_design(sp: ParameterSpace, options: AnalysisOptions, value_range, seed: int = 0, maxiter: int = 30,
                popsize: int = DEFAULT_POPSIZE, workers: int = 1, x0=None, engine: str | None = None) -> BestDesign:
    """Maximise eta over the type's plane within ``value_range`` with scipy's differential evolution.

    Parameters
    ----------
    sp : ParameterSpace
        The type.
    options : AnalysisOptions
        The options of every analysis (a sweep's ``SweepOptions.analysis``).
    value_range : (float, float)
        ``(LO, HI)``: the search box ``[LO, HI]^2`` (for scale-invariant types, the arc of the circle of radius HI).
    seed, maxiter, popsize : int
        Differential evolution (deterministic for a seed).
    workers : int
        1: one point at a time, the population updated at once; more (-1: all cores): a generation at a time in that
        many joblib workers (the answer does not depend on their number, but differs from ``workers=1``).
    x0 : (float, float), optional
        A point of the plane put into the initial population (e.g. the best grid point).
    engine : str, optional
        Engine of the analyses in every worker (default: the one requested now).

    Returns
    -------
    BestDesign
    """
    lo, hi = (float(v) for v in value_range)
    for name, value, low in (("seed", seed, 0), ("maxiter", maxiter, 1), ("popsize", popsize, 2)):
        check_integer(name, value, low)
    if workers != -1:
        check_integer("workers", workers, 1)
    if sp.scale_invariant:
        a, b = sp.angle_range(lo, hi)
        eps = 1e-6 if sp.kind == "B1" else 0.0  # B1 is open at d3 = d4
        bounds = [(a, b - eps)]
        x0 = None if x0 is None else [math.atan2(x0[1], x0[0])]
    else:
        bounds = [(lo, hi), (lo, hi)]
    evaluations = Evaluations(partial(_minus_eta, sp, hi, options), jobs=workers, engine=engine)
    result = evolve(evaluations, float, bounds, seed=seed, maxiter=maxiter, popsize=popsize, tol=1e-4, x0=x0,
                    init="sobol" if not sp.scale_invariant else "latinhypercube", batched=workers != 1)
    point = _point(sp, hi, np.atleast_1d(result.x))
    analysis = analyze(sp.design(*point), options=options)
    return BestDesign(point=point, analysis=analysis, certificate=certificate(analysis),
                      evaluations=int(result.nfev))
