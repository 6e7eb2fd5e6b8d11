"""Sweeps of eta over a type's parameter space: parallel (joblib; Dask for clusters), resumable, with progress.

Each point of the grid is one :func:`~orthorobots.analysis.pipeline.analyze`.  Results go to a chunked zarr store
(:class:`~orthorobots.sweep.store.SweepStore`): every task is a few chunks of the store
(:mod:`orthorobots.sweep.tasks`), and
the worker that computes a chunk writes it (values first, status last), returning only a small summary of numbers.
So an interrupted run keeps every chunk it finished, the same command computes only what is missing, and two tasks
never write the same chunk.  A sweep with ``prove`` (:mod:`orthorobots.sweep.proofs`) also proves each design's two
squares, in the same tasks, and resumes the same way; on a store made without proofs it proves only what is missing
(the values already there are not recomputed).  A lock beside the store (``OUT.lock``) keeps a second sweep off the
same store while one runs.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable
from contextlib import ExitStack
from functools import cached_property
from pathlib import Path

import numpy as np

from orthorobots import __version__
from orthorobots._paths import check_output_folder
from orthorobots.analysis.options import merge_options
from orthorobots.analysis.pipeline import analyze
from orthorobots.exceptions import InvalidParameter, StoreError
from orthorobots.robot.design import Design
from orthorobots.robot.space import ParameterSpace
from orthorobots.sweep._lock import locked
from orthorobots.sweep.options import SweepOptions, available_cores, check_resources, sweep_options
from orthorobots.sweep.proofs import needs_proof, proof_counts, proof_record
from orthorobots.sweep.store import DONE, FAILED, PENDING, SweepFile, SweepStore
from orthorobots.sweep.tasks import map_local, plan_tasks, run_task

__all__ = ["SweepOptions", "SweepResult", "available_cores", "check_out_path", "check_resources",
           "evaluate_design", "failed_points", "run_sweep", "sweep_options"]


def evaluate_design(design: Design, options: SweepOptions) -> tuple[float, float, tuple[float, float]]:
    """``(eta, regular_ratio, rdw_center)`` of one design: the default work of a sweep point."""
    result = analyze(design, options=options.analysis)
    return result.eta, result.regular_ratio, result.rdw.center


class SweepResult:
    """A finished (or partly finished) sweep: the space, its store and what this run did.

    Attributes
    ----------
    space : ParameterSpace
    path : pathlib.Path or None
        The store (None for a sweep run without ``out``, whose results are only in :attr:`data`).
    computed : int
        Designs computed by this run (0: nothing was left to compute).
    proved : int
        Designs whose squares this run proved (``prove``).
    writers : frozenset of int
        Process ids of the workers that wrote chunks in this run.
    tasks : tuple of dict
        The summaries of this run's tasks, in the order they finished (see :func:`orthorobots.sweep.tasks.run_task`:
        chunks, counts, pid, start and stop times, seconds in ``evaluate`` and in the store).
    best_design : BestDesign or None
        The optimiser's answer, when the run was asked for it.
    optimizer_reused : bool
        True when :attr:`best_design` was read from the store instead of searched for again.
    """

    def __init__(self, space: ParameterSpace, path: Path | None, provenance: dict, computed: int = 0,
                 writers: frozenset = frozenset(), data: SweepFile | None = None, best_design=None,
                 optimizer_reused: bool = False, tasks: tuple = (), proved: int = 0) -> None:
        self.space, self.path, self.provenance = space, path, provenance
        self.computed, self.writers, self.tasks, self.proved = computed, writers, tasks, proved
        self.best_design, self.optimizer_reused = best_design, optimizer_reused
        if data is not None:
            self.__dict__["data"] = data

    @cached_property
    def data(self) -> SweepFile:
        """Every array of the store, in memory (read on first use)."""
        return SweepStore.open(self.path).load()

    @property
    def options(self) -> SweepOptions:
        """The options of the sweep, as its store records them (without the engine)."""
        return SweepOptions.from_record(self.provenance["options"])

    @property
    def status(self) -> np.ndarray:
        """The status of every design (read from the store alone if :attr:`data` was not loaded)."""
        if "data" in self.__dict__ or self.path is None:
            return self.data.status
        return SweepStore.open(self.path).status()

    def proof_counts(self) -> dict[str, int] | None:
        """How many computed points are proved, refuted, undecided, empty (nothing claimed) and not proved yet
        (:func:`~orthorobots.sweep.proofs.proof_counts`); None for a sweep never proved.  Reads the status and
        proof arrays alone if :attr:`data` was not loaded."""
        if "data" in self.__dict__ or self.path is None:
            status, proofs = self.data.status, self.data.proof_status
        else:
            store = SweepStore.open(self.path)
            status, proofs = store.status(), store.read("proof_status") if store.has_proofs else None
        return None if proofs is None else proof_counts(status, proofs)

    @property
    def proof_budget(self) -> int | None:
        """The box budget per square of the store's proofs (the smallest any undecided one had); None if never
        proved."""
        if "data" in self.__dict__ or self.path is None:
            record = self.data.proof
        else:
            record = SweepStore.open(self.path).get_attr("proof")
        return None if record is None else int(record["max_boxes"])

    def best(self) -> tuple[np.ndarray, float]:
        """The grid point with the largest eta and its eta (``-inf`` if no point was computed)."""
        if "data" in self.__dict__ or self.path is None:
            status, eta = self.data.status, self.data.eta

            def point_of(i):
                return self.data.points[i]
        else:  # status and eta only
            store = SweepStore.open(self.path)
            status, eta = store.status(), store.read("eta")

            def point_of(i):
                return store.read("points", slice(i, i + 1))[0]
        values = np.where(status == DONE, eta, -np.inf)
        i = int(np.argmax(values))
        point = point_of(i)
        return point, float(values[i])


# -- output paths ---------------------------------------------------------------------------------------------------
def check_out_path(out: str | Path, name: str = "--out") -> Path:
    """Check a sweep store's path before computing: a ``.zarr`` folder that can be made (missing parent folders
    too: nothing is made here), or an existing sweep store (checked by :meth:`SweepStore.open`).

    Raises
    ------
    InvalidParameter
        Naming ``name``, for a path :func:`orthorobots._paths.check_output_folder` refuses or an old ``.npz`` file.
    StoreError
        An existing folder that is not a sound sweep store.
    """
    if Path(out).suffix == ".npz":
        raise InvalidParameter(name, str(out), "a .zarr store (an old .npz results file converts with "
                               f"orthorobots sweep --convert {out} {Path(out).with_suffix('.zarr')})")
    path = check_output_folder(out, name, suffixes=(".zarr",))
    if os.path.lexists(path):
        SweepStore.open(path)  # refuses an empty or foreign folder, a damaged store
    return path


def _provenance(options: SweepOptions, evaluate: Callable) -> dict:
    return {"package": "orthorobots", "version": __version__, "options": options.to_record(),
            "evaluate": f"{evaluate.__module__}.{evaluate.__qualname__}",
            "note": ("scale-invariant type: points are the ratio curve (angles at radius HI)"
                     if options.space.scale_invariant else "grid nodes of [LO, HI]^2 allowed for the type")}


def _open_or_create(path: Path, options: SweepOptions, provenance: dict, chunk: int | None,
                    repair: bool = False) -> SweepStore:
    """The store at ``path``, checked against ``provenance`` and verified (or repaired); created (atomically, by a
    rename) if absent."""
    if os.path.lexists(path):
        store = SweepStore.open(path, writable=True)
        prov = store.provenance
        if prov.get("options") != provenance["options"] or prov.get("evaluate") != provenance["evaluate"]:
            raise InvalidParameter("out", str(path), "a results file of the same sweep options to resume "
                                   f"(this one was made with {prov.get('options')}, evaluate "
                                   f"{prov.get('evaluate')}); choose another --out or delete the store")
        store.repair() if repair else store.verify()
        return store
    for stale in path.parent.glob(f".{path.name}.creating-*"):  # left by a run killed while creating (we hold
        shutil.rmtree(stale, ignore_errors=True)                # the lock, so nobody else is creating)
    tmp = path.parent / f".{path.name}.creating-{os.getpid()}"
    try:
        store = SweepStore.create(tmp, options.space.grid_points(options.grid, *options.range), provenance,
                                  chunk=chunk)
        if options.prove:
            store.add_proofs(proof_record(options))
    except StoreError as error:  # named by the path asked for, not the temporary one
        raise StoreError(path, error.why) from None
    os.rename(tmp, path)
    return SweepStore.open(path, writable=True)


def _work(store: SweepStore, options: SweepOptions) -> tuple[np.ndarray, int]:
    """The designs this run computes or proves, and the store's proof budget (0 without ``prove``), after making
    the store ready for the run's proofs: proof arrays added if missing; a smaller budget recorded before it is
    used (the store's budget is the smallest any undecided proof of it had)."""
    status = store.status()
    work = status == PENDING
    if not options.prove:
        return np.flatnonzero(work), 0
    if not store.has_proofs:
        store.add_proofs(proof_record(options))
    budget = int(store.get_attr("proof")["max_boxes"])
    work |= needs_proof(status, store.read("proof_status"), options, budget)
    if work.any() and options.max_boxes < budget:
        store.set_attr("proof", proof_record(options))
        budget = options.max_boxes
    return np.flatnonzero(work), budget


def run_sweep(options: SweepOptions, out: str | Path | None = None, jobs: int = -1, scheduler: str | None = None,
              progress: bool = True, chunk: int | None = None, evaluate: Callable = evaluate_design,
              optimize: bool | dict = False, processes: bool | None = None, engine: str | None = None,
              repair: bool = False) -> SweepResult:
    """Evaluate every pending point of a sweep; each task writes its chunk of the store at ``out``.

    Parameters
    ----------
    options : SweepOptions
        From :func:`sweep_options`.
    out : path, optional
        Sweep store (a ``.zarr`` folder; parent folders are created).  If it exists and was made with the same
        options and evaluate function, only the points it lacks are computed; otherwise :class:`InvalidParameter`.
        Without ``out`` the sweep runs in a temporary store and the results are returned in memory.
    jobs : int
        Local workers: -1 for all cores, at most :func:`available_cores`.  More than one run in a pool of
        worker processes (loky's reusable executor, the one joblib uses); one runs in this process unless
        ``processes``.  With ``scheduler`` only the memory check uses it.
    scheduler : str, optional
        Address of a Dask distributed scheduler: the chunk tasks run on its workers, which write the store
        themselves (they must reach ``out`` at the same path).
    progress : bool
        Say how long the sweep will take when it is more than a minute, and show its progress: a bar of designs done
        on a terminal, plain lines at an interval elsewhere (:mod:`orthorobots._progress`).
    chunk : int, optional
        Designs per store chunk for a new store (default :func:`~orthorobots.sweep.store.default_chunk`); an existing
        store keeps its own.  A task computes one or more chunks (:func:`~orthorobots.sweep.tasks.plan_tasks`).
    evaluate : callable
        ``evaluate(design, options) -> (eta, regular_ratio, rdw_center)`` (``options`` the :class:`SweepOptions`);
        must be picklable for parallel runs.
    optimize : bool or dict
        Also find the best design with :func:`~orthorobots.search.type_optimum.best_design` (a dict gives its ``seed``,
        ``maxiter``, ``popsize``, ``workers``).  Its answer is kept in the store with those options and the grid
        point that seeds it, and reused (one analysis, no search) when they match.
    processes : bool, optional
        Run the tasks in worker processes even for ``jobs=1`` (default: only for more than one worker).  One
        worker process is how a benchmark compares one worker with two on the same footing.
    engine : {"auto", "numpy", "numba"}, optional
        The options' engine (a value beside ``options.engine`` must agree with it); with neither, the one
        requested now (:func:`orthorobots.engine.requested`).  It runs every analysis, in every worker.

    Notes
    -----
    With ``options.prove`` each design is also proved (:mod:`orthorobots.sweep.proofs`), in the task that computes
    it, and its proof is written with its chunk.  The store records the budget of its proofs (attribute ``proof``):
    a rerun with the same ``max_boxes`` proves only the designs not proved yet (none, once finished); with a larger
    one it proves those too and tries again the undecided ones; with a smaller one it proves those not proved yet
    with that budget.  A store made without ``prove`` is upgraded the same way: the values it holds are kept and
    only the proofs are computed.

    Raises
    ------
    InvalidParameter
        Options that are not a :class:`SweepOptions`, an ``engine`` that disagrees with them, bad ``jobs``, a sweep
        too large for the machine, or a store of other options.
    StoreError
        A damaged or foreign store (never written to, unless ``repair``), or a store that cannot be written (a full
        disk: the store resumes once there is space).
    OrthorobotsError
        Another sweep holds the store's lock.
    """
    from orthorobots import engine as engines

    if not isinstance(options, SweepOptions):
        raise InvalidParameter("options", options, "a SweepOptions (from sweep_options)")
    options = merge_options(options, SweepOptions, engine=engine)
    if options.engine is None:
        options = options.with_engine(engines.requested())
    engines.resolve(options.engine)  # numba when it cannot be imported: InvalidParameter (for "auto" the workers
    # decide; the client need not import numba)
    workers = check_resources(options, jobs, scheduler)
    provenance = _provenance(options, evaluate)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="orthorobots-sweep-") as tmp:
            result = run_sweep(options, Path(tmp) / "sweep.zarr", jobs, scheduler, progress, chunk, evaluate,
                               optimize, processes, repair=repair)
            result.data  # noqa: B018 - read into memory before the store goes
            result.path = None
            return result
    path = check_out_path(out, "out").absolute()
    path.parent.mkdir(parents=True, exist_ok=True)
    with locked(path):
        store = _open_or_create(path, options, provenance, chunk, repair)
        work, budget = _work(store, options)
        chunks = np.unique(work // store.chunk)
        tasks = []
        if len(chunks):
            tasks = _compute(store, chunks, len(work), options, evaluate, workers, scheduler, progress,
                             workers > 1 if processes is None else bool(processes))
        if options.prove and len(work) and options.max_boxes > budget:  # every undecided proof had the larger one
            store.set_attr("proof", proof_record(options))
        result = SweepResult(space=options.space, path=path, provenance=store.provenance,
                             computed=sum(t["done"] + t["failed"] for t in tasks),
                             writers=frozenset(t["pid"] for t in tasks), tasks=tuple(tasks),
                             proved=sum(t["proved"] for t in tasks))
        if optimize:
            with engines.use(options.engine), engines.batch():  # the answer's analysis and proof, here
                _optimize(result, store, options, optimize if isinstance(optimize, dict) else {}, workers)
        return result


def _compute(store: SweepStore, chunks: np.ndarray, n_pending: int, options: SweepOptions, evaluate: Callable,
             workers: int, scheduler: str | None, progress: bool, processes: bool) -> list[dict]:
    """Run the tasks of the pending ``chunks`` (planned by :func:`~orthorobots.sweep.tasks.plan_tasks`); return their
    summaries."""
    from orthorobots._progress import bar as progress_bar

    path = str(store.path)
    bar = progress_bar(n_pending, f"sweep {options.kind}", "design", enabled=progress, leave=True)
    summaries = []
    with bar, ExitStack() as stack:
        if scheduler is not None:
            from orthorobots.cluster import connect, map_unordered, total_threads

            client = stack.enter_context(connect(scheduler))
            workers = total_threads(client)
            tasks = plan_tasks(chunks, workers, store.chunk)
            results = map_unordered(client, run_task, [(path, t, options, evaluate) for t in tasks])
        elif processes:
            tasks = plan_tasks(chunks, workers, store.chunk)
            workers = min(workers, len(tasks))
            results = map_local(run_task, [(path, t, options, evaluate) for t in tasks], workers, available_cores())
        else:
            workers, tasks = 1, plan_tasks(chunks, 1, store.chunk)
            results = (run_task(path, t, options, evaluate) for t in tasks)
        if progress:
            _announce(options, n_pending, workers)
        for summary in results:
            summaries.append(summary)
            bar.update(summary["points"])
    return summaries


def _announce(options: SweepOptions, pending: int, workers: int) -> None:
    """Say how long the pending designs will take, when it is more than a minute (:mod:`orthorobots._estimates`)."""
    from orthorobots._estimates import BATCH, SWEEP_PROOF_SECONDS, time_notice

    each = BATCH.seconds(options.resolution) + (SWEEP_PROOF_SECONDS if options.prove else 0.0)
    notice = time_notice(pending * each / workers, f"{pending} designs, about {each * 1e3:.0f} ms of CPU each, on "
                                                   f"{workers} worker{'s' * (workers > 1)}")
    if notice is not None:
        print(f"sweep {options.kind}: {notice}", file=sys.stderr, flush=True)


def _optimize(result: SweepResult, store: SweepStore, options: SweepOptions, settings: dict, workers: int) -> None:
    from orthorobots.search.type_optimum import BestDesign, best_design

    settings = {"seed": 0, "maxiter": 30, "popsize": 10, "workers": 1 if workers == 1 else 2, **settings}
    point, _ = result.best()
    key = {"options": options.to_record(), "version": __version__, "x0": [float(v) for v in point], **settings}
    stored = store.get_attr("optimizer")
    if isinstance(stored, dict) and stored.get("key") == key and isinstance(stored.get("result"), dict):
        try:
            result.best_design = BestDesign.from_record(stored["result"], result.space, options.analysis)
            result.optimizer_reused = True
            return
        except (KeyError, TypeError, ValueError, IndexError):
            pass  # a malformed record: search again
    result.best_design = best_design(result.space, options.analysis, options.range, x0=point, engine=options.engine,
                                     **settings)
    store.set_attr("optimizer", {"key": key, "result": result.best_design.to_record()})


def failed_points(result: SweepResult) -> list[tuple[tuple[float, float], str]]:
    """The points that failed and why (reads the whole store only if a point failed)."""
    if not np.any(result.status == FAILED):
        return []
    data = result.data
    return [(tuple(float(v) for v in data.points[i]), data.errors.get(int(i), ""))
            for i in np.flatnonzero(data.status == FAILED)]
