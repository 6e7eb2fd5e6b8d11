"""Sweeps of eta over a type's parameter space: parallel (joblib; Dask for clusters), resumable, with progress.

Each point of the grid is one :func:`~orthorobots.analysis.analyze`; results go to a
:class:`~orthorobots.store.SweepFile` after every finished chunk, so an interrupted run keeps everything it
computed and the same command computes only what is missing.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

from . import __version__
from .analysis import DEFAULT_KMIN, DEFAULT_RESOLUTION, analyze, check_options
from .design import Design
from .exceptions import InvalidParameter
from .space import DEFAULT_RANGE, ParameterSpace, space
from .store import DONE, FAILED, SweepFile

__all__ = ["SweepResult", "evaluate_design", "run_sweep", "sweep_options"]

DEFAULT_GRID = 50


def evaluate_design(design: Design, options: dict) -> tuple[float, float, tuple[float, float]]:
    """``(eta, regular_ratio, rdw_center)`` of one design: the default work of a sweep point."""
    result = analyze(design, kmin=options["kmin"], method=options["method"], resolution=options["resolution"],
                     backend=options["backend"])
    return result.eta, result.regular_ratio, result.rdw.center


def _run_chunk(indices, points, sp: ParameterSpace, options: dict, evaluate: Callable) -> list:
    out = []
    for i, (x, y) in zip(indices, points, strict=True):
        try:
            eta, ratio, center = evaluate(sp.design(x, y), options)
            out.append((int(i), float(eta), float(ratio), tuple(map(float, center)), None))
        except Exception as error:  # a failing point is recorded with its reason; the sweep goes on
            out.append((int(i), np.nan, np.nan, (np.nan, np.nan), f"{type(error).__name__}: {error}"))
    return out


@dataclass(frozen=True)
class SweepResult:
    """A finished (or partly finished) sweep: the space, the file contents and where they are."""

    space: ParameterSpace
    data: SweepFile
    path: Path | None

    @property
    def options(self) -> dict:
        return self.data.provenance["options"]

    def best(self) -> tuple[np.ndarray, float]:
        """The grid point with the largest eta and its eta."""
        eta = np.where(self.data.status == DONE, self.data.eta, -np.inf)
        i = int(np.argmax(eta))
        return self.data.points[i], float(eta[i])

    def eta_map(self, grid: int | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x, y, eta)`` on a ``grid x grid`` mesh of the plane (NaN where not allowed or not computed).

        For scale-invariant types the map is the ratio curve evaluated at each node's angle.
        """
        opts = self.options
        lo, hi = opts["range"]
        grid = grid or opts["grid"]
        values = np.linspace(lo, hi, grid if not self.space.scale_invariant else max(grid, 101))
        xx, yy = np.meshgrid(values, values)
        done = self.data.status == DONE
        if self.space.scale_invariant:
            phi = np.arctan2(self.data.points[done, 1], self.data.points[done, 0])
            order = np.argsort(phi)
            eta = np.interp(np.arctan2(yy, xx), phi[order], self.data.eta[done][order], left=np.nan, right=np.nan)
        else:
            eta = np.full(xx.shape, np.nan)
            step = (hi - lo) / (grid - 1)
            cols = np.rint((self.data.points[done, 0] - lo) / step).astype(int)
            rows = np.rint((self.data.points[done, 1] - lo) / step).astype(int)
            eta[rows, cols] = self.data.eta[done]
        eta[~self.space.allowed(xx, yy)] = np.nan
        return xx, yy, eta


def sweep_options(kind: str, grid: int = DEFAULT_GRID, value_range=DEFAULT_RANGE, kmin: float = DEFAULT_KMIN,
                  method: str = "global", resolution: int = DEFAULT_RESOLUTION, backend: str = "closed-form") -> dict:
    """Validated options of a sweep (what its provenance records)."""
    space(kind)
    check_options(kmin, method, resolution, backend)
    if not (isinstance(grid, int) and 2 <= grid <= 2000):
        raise InvalidParameter("grid", grid, "an integer from 2 to 2000")
    lo, hi = (float(v) for v in value_range)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise InvalidParameter("range", f"{lo}:{hi}", "LO:HI with 0 < LO < HI")
    return {"type": kind, "grid": grid, "range": [lo, hi], "kmin": float(kmin), "method": method,
            "resolution": resolution, "backend": backend}


def run_sweep(options: dict, out: str | Path | None = None, jobs: int = -1, scheduler: str | None = None,
              progress: bool = True, chunk: int = 4, evaluate: Callable = evaluate_design) -> SweepResult:
    """Evaluate every pending point of a sweep, writing ``out`` after each finished chunk.

    Parameters
    ----------
    options : dict
        From :func:`sweep_options`.
    out : path, optional
        Results file (``.npz``). If it exists and was made with the same options, only the points it lacks are
        computed; if it was made with other options, :class:`InvalidParameter` is raised.
    jobs : int
        joblib workers on this machine (-1: all cores). Ignored with ``scheduler``.
    scheduler : str, optional
        Address of a Dask distributed scheduler: the same tasks run on that cluster.
    progress : bool
        Show a progress bar (only when standard error is a terminal).
    chunk : int
        Designs per task.
    evaluate : callable
        ``evaluate(design, options) -> (eta, regular_ratio, rdw_center)``; must be picklable for parallel runs.
    """
    sp = space(options["type"])
    lo, hi = options["range"]
    points = sp.grid_points(options["grid"], lo, hi)
    provenance = {"package": "orthorobots", "version": __version__, "options": options,
                  "evaluate": f"{evaluate.__module__}.{evaluate.__qualname__}",
                  "note": ("scale-invariant type: points are the ratio curve (angles at radius HI)"
                           if sp.scale_invariant else "grid nodes of [LO, HI]^2 allowed for the type")}
    path = Path(out) if out is not None else None
    data = None
    if path is not None and path.exists():
        data = SweepFile.load(path)
        if data.provenance.get("options") != options or data.provenance.get("evaluate") != provenance["evaluate"]:
            raise InvalidParameter("out", str(path), "a results file of the same sweep options to resume "
                                   f"(this one was made with {data.provenance.get('options')}); "
                                   "choose another --out or delete the file")
    if data is None:
        data = SweepFile.new(points, provenance)
    pending = data.pending
    if len(pending):
        chunks = [pending[i:i + chunk] for i in range(0, len(pending), chunk)]
        tasks = (delayed(_run_chunk)(c, data.points[c], sp, options, evaluate) for c in chunks)

        def consume(results):
            from tqdm.auto import tqdm

            bar = tqdm(total=len(pending), unit="design", desc=f"sweep {options['type']}",
                       disable=not (progress and sys.stderr.isatty()), file=sys.stderr)
            with bar:
                for rows in results:
                    for i, eta, ratio, center, error in rows:
                        data.record(i, eta, ratio, center, error)
                    if path is not None:
                        data.save(path)
                    bar.update(len(rows))

        if scheduler is not None:
            from .cluster import dask_backend

            with dask_backend(scheduler):
                consume(Parallel(return_as="generator_unordered")(tasks))
        else:
            consume(Parallel(n_jobs=jobs, return_as="generator_unordered")(tasks))
    if path is not None and (len(pending) or not path.exists()):
        data.save(path)
    return SweepResult(space=sp, data=data, path=path)


def failed_points(result: SweepResult) -> list[tuple[tuple[float, float], str]]:
    """The points that failed and why."""
    idx = np.flatnonzero(result.data.status == FAILED)
    return [(tuple(result.data.points[i]), str(result.data.error[i])) for i in idx]
