"""The best design of a type: eta maximised over its parameter space by differential evolution (scipy)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution

from orthorobots.analysis.pipeline import Analysis, analyze
from orthorobots.engine import batched
from orthorobots.proof.certificate import Certificate, certify
from orthorobots.robot.space import ParameterSpace

__all__ = ["BestDesign", "best_design"]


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
    def from_record(cls, record: dict, sp: ParameterSpace, options: dict) -> BestDesign:
        """The answer rebuilt from :meth:`to_record`: one analysis of the stored point (not a new search)."""
        point = (float(record["point"][0]), float(record["point"][1]))
        analysis = _analyze(sp, point, options)
        return cls(point=point, analysis=analysis, certificate=certify(analysis),
                   evaluations=int(record["evaluations"]))


def _analyze(sp: ParameterSpace, point, options: dict) -> Analysis:
    o = options
    return analyze(sp.design(*point), kmin=o["kmin"], method=o["method"], resolution=o["resolution"],
                   backend=o["backend"], posture=o.get("posture", "any"))


class _Objective:
    """Picklable ``-eta`` of a point of the search box (an angle for scale-invariant types)."""

    def __init__(self, sp: ParameterSpace, options: dict) -> None:
        self.sp, self.options = sp, options

    def point(self, v) -> tuple[float, float]:
        if self.sp.scale_invariant:
            radius = self.options["range"][1]
            return radius * math.cos(v[0]), radius * math.sin(v[0])
        return float(v[0]), float(v[1])

    @batched
    def __call__(self, v) -> float:
        x, y = self.point(v)
        if not bool(self.sp.allowed(x, y)):
            return 0.0
        o = self.options
        try:
            return -analyze(self.sp.design(x, y), kmin=o["kmin"], method=o["method"], resolution=o["resolution"],
                            backend=o["backend"], posture=o.get("posture", "any")).eta
        except Exception:
            return 0.0


def best_design(sp: ParameterSpace, options: dict, seed: int = 0, maxiter: int = 30, popsize: int = 10,
                workers: int = 1, x0=None) -> BestDesign:
    """Maximise eta over the type's plane within the sweep's range with ``scipy.optimize.differential_evolution``.

    Deterministic for a given ``seed``. ``x0`` (e.g. the best grid point) seeds the population.
    """
    lo, hi = options["range"]
    objective = _Objective(sp, options)
    if sp.scale_invariant:
        a, b = sp.angle_range(lo, hi)
        eps = 1e-6 if sp.kind == "B1" else 0.0  # B1 is open at d3 = d4
        bounds = [(a, b - eps)]
        x0 = None if x0 is None else [math.atan2(x0[1], x0[0])]
    else:
        bounds = [(lo, hi), (lo, hi)]
    result = differential_evolution(objective, bounds, seed=seed, maxiter=maxiter, popsize=popsize, tol=1e-4,
                                    polish=False, workers=workers, updating="deferred" if workers != 1 else "immediate",
                                    x0=x0, init="sobol" if not sp.scale_invariant else "latinhypercube")
    point = objective.point(np.atleast_1d(result.x))
    analysis = _analyze(sp, point, options)
    return BestDesign(point=point, analysis=analysis, certificate=certify(analysis), evaluations=int(result.nfev))
