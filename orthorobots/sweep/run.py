"""Sweeps of eta over a type's parameter space: parallel (joblib; Dask for clusters), resumable, with progress.

Each point of the grid is one :func:`~orthorobots.analysis.pipeline.analyze`.  Results go to a chunked zarr store
(:class:`~orthorobots.sweep.store.SweepStore`): every task is a few chunks of the store
(:mod:`orthorobots.sweep.tasks`), and
the worker that computes a chunk writes it (values first, status last), returning only a small summary of numbers.
So an interrupted run keeps every chunk it finished, the same command computes only what is missing, and two tasks
never write the same chunk.  A lock beside the store (``OUT.lock``) keeps a second sweep off the same store while
one runs.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from functools import cached_property
from pathlib import Path

import numpy as np

from orthorobots import __version__
from orthorobots.analysis.pipeline import DEFAULT_KMIN, DEFAULT_RESOLUTION, AnalysisOptions, analyze
from orthorobots.exceptions import InvalidParameter, OrthorobotsError
from orthorobots.robot.design import Design
from orthorobots.robot.space import DEFAULT_RANGE, ParameterSpace, space
from orthorobots.sweep.store import DONE, FAILED, PENDING, SweepFile, SweepStore
from orthorobots.sweep.tasks import map_local, plan_tasks, run_task

__all__ = ["SweepResult", "available_cores", "check_out_path", "check_plot_path", "check_resources",
           "evaluate_design", "failed_points", "run_sweep", "sweep_options"]

DEFAULT_GRID = 50
#: Fraction of the machine's physical memory a sweep may plan to use.
MEMORY_FRACTION = 0.75
# Memory model (measured with the closed-form backend: one analysis peaks at about 160 MB at resolution 256 and
# 400 MB at 512): the client holds about this many bytes per design (points, status, pending indices, and the arrays
# and map grids of a figure), and one analysis needs a fixed part plus a part per cell of the section grid.
_CLIENT_BYTES_PER_DESIGN = 200
_ANALYSIS_FIXED_BYTES = 120e6
_ANALYSIS_BYTES_PER_CELL = 1300


def evaluate_design(design: Design, options: dict) -> tuple[float, float, tuple[float, float]]:
    """``(eta, regular_ratio, rdw_center)`` of one design: the default work of a sweep point."""
    result = analyze(design, kmin=options["kmin"], method=options["method"], resolution=options["resolution"],
                     backend=options["backend"], posture=options.get("posture", "any"))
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
                 optimizer_reused: bool = False, tasks: tuple = ()) -> None:
        self.space, self.path, self.provenance = space, path, provenance
        self.computed, self.writers, self.tasks = computed, writers, tasks
        self.best_design, self.optimizer_reused = best_design, optimizer_reused
        if data is not None:
            self.__dict__["data"] = data

    @cached_property
    def data(self) -> SweepFile:
        """Every array of the store, in memory (read on first use)."""
        return SweepStore.open(self.path).load()

    @property
    def options(self) -> dict:
        return self.provenance["options"]

    @property
    def status(self) -> np.ndarray:
        """The status of every design (read from the store alone if :attr:`data` was not loaded)."""
        if "data" in self.__dict__ or self.path is None:
            return self.data.status
        return SweepStore.open(self.path).status()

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
            if len(phi):
                eta = np.interp(np.arctan2(yy, xx), phi[order], self.data.eta[done][order], left=np.nan,
                                right=np.nan)
            else:
                eta = np.full(xx.shape, np.nan)
        else:
            eta = np.full(xx.shape, np.nan)
            step = (hi - lo) / (grid - 1)
            cols = np.rint((self.data.points[done, 0] - lo) / step).astype(int)
            rows = np.rint((self.data.points[done, 1] - lo) / step).astype(int)
            eta[rows, cols] = self.data.eta[done]
        eta[~self.space.allowed(xx, yy)] = np.nan
        return xx, yy, eta


def sweep_options(kind: str, grid: int = DEFAULT_GRID, value_range=DEFAULT_RANGE, kmin: float = DEFAULT_KMIN,
                  method: str = "global", resolution: int = DEFAULT_RESOLUTION, backend: str = "closed-form",
                  posture: str = "any") -> dict:
    """Validated options of a sweep (what its provenance records; ``posture`` only when it is not the paper's
    ``"any"``, so that stores made before the option existed still resume)."""
    space(kind)
    AnalysisOptions(kmin=kmin, method=method, resolution=resolution, backend=backend, posture=posture)
    if not (isinstance(grid, int) and 2 <= grid <= 2000):
        raise InvalidParameter("grid", grid, "an integer from 2 to 2000")
    lo, hi = (float(v) for v in value_range)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0 < lo < hi):
        raise InvalidParameter("range", f"{lo}:{hi}", "LO:HI with 0 < LO < HI")
    options = {"type": kind, "grid": grid, "range": [lo, hi], "kmin": float(kmin), "method": method,
               "resolution": resolution, "backend": backend}
    if posture != "any":
        options["posture"] = posture
    return options


# -- limits of the machine ------------------------------------------------------------------------------------------
def available_cores() -> int:
    """Cores this process may run on (``os.sched_getaffinity``)."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _physical_memory() -> int:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        return 0


def check_resources(options: dict, jobs: int, scheduler: str | None = None) -> int:
    """Refuse a sweep this machine cannot run; return the number of local workers.

    ``jobs`` above :func:`available_cores` is refused (not capped); ``-1`` means all of them.  The memory the sweep
    would need here (client arrays, plus one analysis at the sweep's resolution per local worker) is estimated and
    refused above :data:`MEMORY_FRACTION` of the physical memory.

    Raises
    ------
    InvalidParameter
        ``jobs``, ``grid`` or ``resolution``, with the limit.
    """
    cores = available_cores()
    if not isinstance(jobs, int) or isinstance(jobs, bool) or jobs == 0 or jobs < -1:
        raise InvalidParameter("jobs", jobs, "-1 (all cores) or a count >= 1")
    if jobs > cores:
        raise InvalidParameter("jobs", jobs, f"at most the {cores} cores this process may use (or -1 for all)")
    workers = cores if jobs == -1 else jobs
    local_workers = 0 if scheduler is not None else workers
    grid, resolution = options["grid"], options["resolution"]
    n = grid if space(options["type"]).scale_invariant else grid * grid
    client = n * _CLIENT_BYTES_PER_DESIGN
    analysis = _ANALYSIS_FIXED_BYTES + _ANALYSIS_BYTES_PER_CELL * resolution**2
    need = client + max(local_workers, 1) * analysis
    memory = _physical_memory()
    if memory and need > MEMORY_FRACTION * memory:
        gib = 2.0**30
        text = (f"the sweep would need about {need / gib:.1f} GiB here (estimate: {n} designs, "
                f"{max(local_workers, 1)} analys{'is' if max(local_workers, 1) == 1 else 'es'} of "
                f"{resolution}x{resolution} at once), more than "
                f"{MEMORY_FRACTION:.0%} of this machine's {memory / gib:.1f} GiB")
        if client > analysis * max(local_workers, 1):
            raise InvalidParameter("grid", grid, text + "; use a smaller --grid")
        raise InvalidParameter("resolution", resolution, text + "; use a lower --resolution or fewer --jobs")
    return workers


# -- output paths ---------------------------------------------------------------------------------------------------
def _check_parent(name: str, path: Path) -> None:
    for parent in path.parents:
        if parent.exists():
            if not parent.is_dir():
                raise InvalidParameter(name, str(path), f"a path in a folder ({parent} is a file)")
            break
    if not path.parent.is_dir():
        raise InvalidParameter(name, str(path), f"a path in an existing folder ({path.parent} does not exist)")
    if not os.access(path.parent, os.W_OK):
        raise InvalidParameter(name, str(path), f"a path in a folder you may write ({path.parent} is not)")


def check_out_path(out: str | Path) -> Path:
    """Check ``sweep --out`` before computing: a ``.zarr`` store to create in an existing folder, or an existing
    sweep store (checked by :meth:`SweepStore.open`).  Raises :class:`InvalidParameter` / :class:`StoreError`."""
    if str(out) == "":
        raise InvalidParameter("--out", "", "a path ending in .zarr")
    path = Path(out)
    if path.suffix == ".npz" and path.is_file():
        raise InvalidParameter("--out", str(path), "a .zarr store; convert this old .npz results file first with "
                               f"orthorobots sweep --convert {path} {path.with_suffix('.zarr')}")
    if path.suffix != ".zarr":
        raise InvalidParameter("--out", str(path), "a path ending in .zarr (a zarr directory store)")
    _check_parent("--out", path)
    if os.path.lexists(path):
        SweepStore.open(path)  # refuses a file, an empty or foreign folder, a damaged store
    return path


def check_plot_path(plot: str | Path) -> Path:
    """Check ``--plot`` before computing: a file name with an image suffix matplotlib writes, in an existing
    folder, not a folder itself."""
    from matplotlib.backend_bases import FigureCanvasBase

    formats = sorted(FigureCanvasBase.get_supported_filetypes())
    if str(plot) == "":
        raise InvalidParameter("--plot", "", "a file name such as map.png")
    path = Path(plot)
    suffix = path.suffix.lower().lstrip(".")
    if suffix not in formats:
        raise InvalidParameter("--plot", str(path), f"a file name ending in one of .{', .'.join(formats)}")
    if path.is_dir():
        raise InvalidParameter("--plot", str(path), "a file name, not a folder")
    _check_parent("--plot", path)
    return path


# -- the lock -------------------------------------------------------------------------------------------------------
@contextmanager
def _locked(path: Path) -> Iterator[None]:
    """Hold ``PATH.lock`` (filelock) for the duration; refuse if another process holds it."""
    from filelock import FileLock, Timeout

    lock_path = Path(f"{path}.lock")
    lock = FileLock(str(lock_path), timeout=0)
    try:
        lock.acquire()
    except Timeout:
        try:
            owner = lock_path.read_text().strip()
        except OSError:
            owner = ""
        who = f" (pid {owner})" if owner.isdigit() else ""
        raise OrthorobotsError(f"{path} is being written by another sweep{who}; wait for it to finish or "
                               "choose another --out") from None
    try:
        try:
            lock_path.write_text(str(os.getpid()))
        except OSError:
            pass
        yield
    finally:
        lock.release()


def _provenance(sp: ParameterSpace, options: dict, evaluate: Callable) -> dict:
    return {"package": "orthorobots", "version": __version__, "options": options,
            "evaluate": f"{evaluate.__module__}.{evaluate.__qualname__}",
            "note": ("scale-invariant type: points are the ratio curve (angles at radius HI)"
                     if sp.scale_invariant else "grid nodes of [LO, HI]^2 allowed for the type")}


def _open_or_create(path: Path, sp: ParameterSpace, options: dict, provenance: dict,
                    chunk: int | None) -> SweepStore:
    """The store at ``path``, checked against ``provenance``; created (atomically, by a rename) if absent."""
    if os.path.lexists(path):
        store = SweepStore.open(path, writable=True)
        prov = store.provenance
        if prov.get("options") != options or prov.get("evaluate") != provenance["evaluate"]:
            raise InvalidParameter("out", str(path), "a results file of the same sweep options to resume "
                                   f"(this one was made with {prov.get('options')}, evaluate "
                                   f"{prov.get('evaluate')}); choose another --out or delete the store")
        store.verify()
        return store
    for stale in path.parent.glob(f".{path.name}.creating-*"):  # left by a run killed while creating (we hold
        shutil.rmtree(stale, ignore_errors=True)                # the lock, so nobody else is creating)
    lo, hi = options["range"]
    tmp = path.parent / f".{path.name}.creating-{os.getpid()}"
    SweepStore.create(tmp, sp.grid_points(options["grid"], lo, hi), provenance, chunk=chunk)
    os.rename(tmp, path)
    return SweepStore.open(path, writable=True)


def run_sweep(options: dict, out: str | Path | None = None, jobs: int = -1, scheduler: str | None = None,
              progress: bool = True, chunk: int | None = None, evaluate: Callable = evaluate_design,
              optimize: bool | dict = False, processes: bool | None = None, engine: str | None = None) -> SweepResult:
    """Evaluate every pending point of a sweep; each task writes its chunk of the store at ``out``.

    Parameters
    ----------
    options : dict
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
        Show a progress bar of designs done (only when standard error is a terminal).
    chunk : int, optional
        Designs per store chunk for a new store (default :func:`~orthorobots.sweep.store.default_chunk`); an existing
        store keeps its own.  A task computes one or more chunks (:func:`~orthorobots.sweep.tasks.plan_tasks`).
    evaluate : callable
        ``evaluate(design, options) -> (eta, regular_ratio, rdw_center)``; must be picklable for parallel runs.
    optimize : bool or dict
        Also find the best design with :func:`~orthorobots.search.type_optimum.best_design` (a dict gives its ``seed``,
        ``maxiter``, ``popsize``, ``workers``).  Its answer is kept in the store with those options and the grid
        point that seeds it, and reused (one analysis, no search) when they match.
    processes : bool, optional
        Run the tasks in worker processes even for ``jobs=1`` (default: only for more than one worker).  One
        worker process is how a benchmark compares one worker with two on the same footing.

    Raises
    ------
    InvalidParameter
        Bad ``jobs``, a sweep too large for the machine, or a store of other options.
    StoreError
        A damaged or foreign store (never written to).
    OrthorobotsError
        Another sweep holds the store's lock.
    """
    from orthorobots import engine as engines

    engine = engines.requested() if engine is None else engine
    engines.resolve(engine)  # an unknown name, or numba when it cannot be imported: InvalidParameter (for "auto" the
    # workers decide; the client need not import numba)
    sp = space(options["type"])
    workers = check_resources(options, jobs, scheduler)
    provenance = _provenance(sp, options, evaluate)
    if out is None:
        with tempfile.TemporaryDirectory(prefix="orthorobots-sweep-") as tmp:
            result = run_sweep(options, Path(tmp) / "sweep.zarr", jobs, scheduler, progress, chunk, evaluate,
                               optimize, processes, engine)
            result.data  # noqa: B018 - read into memory before the store goes
            result.path = None
            return result
    path = Path(out).absolute()
    if path.suffix == ".npz":
        raise InvalidParameter("out", str(out), "a .zarr store (old .npz files: convert them with "
                               "orthorobots sweep --convert OLD.npz NEW.zarr)")
    path.parent.mkdir(parents=True, exist_ok=True)
    with _locked(path):
        store = _open_or_create(path, sp, options, provenance, chunk)
        status = store.status()
        pending = np.flatnonzero(status == PENDING)
        chunks = np.unique(pending // store.chunk)
        tasks = []
        if len(chunks):
            tasks = _compute(store, chunks, len(pending), sp, options, evaluate, workers, scheduler, progress,
                             workers > 1 if processes is None else bool(processes), engine)
        result = SweepResult(space=sp, path=path, provenance=store.provenance,
                             computed=sum(t["done"] + t["failed"] for t in tasks),
                             writers=frozenset(t["pid"] for t in tasks), tasks=tuple(tasks))
        if optimize:
            with engines.use(engine), engines.batch():
                _optimize(result, store, optimize if isinstance(optimize, dict) else {}, workers)
        return result


def _compute(store: SweepStore, chunks: np.ndarray, n_pending: int, sp: ParameterSpace, options: dict,
             evaluate: Callable, workers: int, scheduler: str | None, progress: bool,
             processes: bool, engine: str) -> list[dict]:
    """Run the tasks of the pending ``chunks`` (planned by :func:`~orthorobots.sweep.tasks.plan_tasks`); return their
    summaries."""
    from tqdm.auto import tqdm

    path = str(store.path)
    bar = tqdm(total=n_pending, unit="design", desc=f"sweep {options['type']}",
               disable=not (progress and sys.stderr.isatty()), file=sys.stderr)
    summaries = []
    with bar, ExitStack() as stack:
        if scheduler is not None:
            from orthorobots.cluster import connect, map_unordered, total_threads

            client = stack.enter_context(connect(scheduler))
            tasks = plan_tasks(chunks, total_threads(client), store.chunk)
            results = map_unordered(client, run_task, [(path, t, sp, options, evaluate, engine) for t in tasks])
        elif processes:
            tasks = plan_tasks(chunks, workers, store.chunk)
            results = map_local(run_task, [(path, t, sp, options, evaluate, engine) for t in tasks],
                                min(workers, len(tasks)), available_cores())
        else:
            tasks = plan_tasks(chunks, 1, store.chunk)
            results = (run_task(path, t, sp, options, evaluate, engine) for t in tasks)
        for summary in results:
            summaries.append(summary)
            bar.update(summary["done"] + summary["failed"])
    return summaries


def _optimize(result: SweepResult, store: SweepStore, settings: dict, workers: int) -> None:
    from orthorobots.search.type_optimum import BestDesign, best_design

    settings = {"seed": 0, "maxiter": 30, "popsize": 10, "workers": 1 if workers == 1 else 2, **settings}
    point, _ = result.best()
    key = {"options": result.options, "version": __version__, "x0": [float(v) for v in point], **settings}
    stored = store.get_attr("optimizer")
    if isinstance(stored, dict) and stored.get("key") == key and isinstance(stored.get("result"), dict):
        try:
            result.best_design = BestDesign.from_record(stored["result"], result.space, result.options)
            result.optimizer_reused = True
            return
        except (KeyError, TypeError, ValueError, IndexError):
            pass  # a malformed record: search again
    result.best_design = best_design(result.space, result.options, x0=point, **settings)
    store.set_attr("optimizer", {"key": key, "result": result.best_design.to_record()})


def failed_points(result: SweepResult) -> list[tuple[tuple[float, float], str]]:
    """The points that failed and why (reads the whole store only if a point failed)."""
    if not np.any(result.status == FAILED):
        return []
    data = result.data
    return [(tuple(float(v) for v in data.points[i]), data.errors.get(int(i), ""))
            for i in np.flatnonzero(data.status == FAILED)]
