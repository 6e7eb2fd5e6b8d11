"""The options of a sweep, checked once (:class:`SweepOptions`), and the limits of the machine it runs on.

A sweep's options are what its store records as provenance (:meth:`SweepOptions.to_record`): a store made with other
options is never resumed.  The engine (:mod:`orthorobots.engine`) is an option too, carried to every worker, but not
part of the record: both engines compute the same numbers, so a store made with one resumes with the other.  Nor are
``prove`` and its budget ``max_boxes`` (:mod:`orthorobots.sweep.proofs`): proofs add to a store's values without
changing them, so a store made without proofs is completed by a sweep with ``prove``, and the store keeps the budget
of its proofs in an attribute of its own.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field

from orthorobots._estimates import BATCH, MEMORY_FRACTION, SWEEP_CLIENT_BYTES_PER_DESIGN, check_memory
from orthorobots.analysis.options import (
    DEFAULT_KMIN,
    DEFAULT_RESOLUTION,
    AnalysisOptions,
    check_engine,
    check_integer,
    check_range,
)
from orthorobots.cluster import available_cores, check_jobs
from orthorobots.exceptions import InvalidParameter
from orthorobots.proof.prove import DEFAULT_MAX_BOXES
from orthorobots.robot.space import ParameterSpace, space

__all__ = ["DEFAULT_GRID", "DEFAULT_MAX_BOXES", "MAX_BOXES", "MAX_GRID", "MEMORY_FRACTION", "SweepOptions",
           "available_cores", "check_resources", "sweep_options"]

DEFAULT_GRID = 50
#: Largest grid per axis.
MAX_GRID = 2000
#: Largest box budget per square of a proved sweep.
MAX_BOXES = 10**9
@dataclass(frozen=True)
class SweepOptions:
    """The options of a sweep (:func:`~orthorobots.sweep.run.run_sweep`), checked once.

    Parameters
    ----------
    kind : str
        The type whose parameter space is swept (``B1``, ``C``, ``E``, ``G``, ``H``; see
        :mod:`orthorobots.robot.space`).
    grid : int
        Grid nodes per axis of ``[LO, HI]^2`` (ratios along the ratio curve of a scale-invariant type), 2 to 2000.
    range : (float, float), optional
        ``(LO, HI)``, ``0 < LO < HI``; None (the default): the type's
        :attr:`~orthorobots.robot.space.ParameterSpace.default_range`.
    kmin, method, resolution, backend, posture
        The options of every analysis (:class:`~orthorobots.analysis.options.AnalysisOptions`); the backend defaults
        to the closed form here.
    engine : {"auto", "numpy", "numba"}, optional
        Engine of the analyses in every worker; None: :func:`orthorobots.engine.requested` when the sweep starts.
    prove : bool
        Also prove each design's regular square and RDW by interval arithmetic (:mod:`orthorobots.sweep.proofs`).
    max_boxes : int
        Box budget of each square's proof, 1 to :data:`MAX_BOXES` (default: the proof's
        :data:`~orthorobots.proof.prove.DEFAULT_MAX_BOXES`); only with ``prove``.

    Attributes
    ----------
    analysis : AnalysisOptions
        The options of each analysis of the sweep.

    Raises
    ------
    InvalidParameter
        Naming the first option outside what is allowed.
    """

    kind: str
    grid: int = DEFAULT_GRID
    range: tuple[float, float] | None = None
    kmin: float = DEFAULT_KMIN
    method: str = "global"
    resolution: int = DEFAULT_RESOLUTION
    backend: str = "closed-form"
    posture: str = "any"
    engine: str | None = None
    prove: bool = False
    max_boxes: int = DEFAULT_MAX_BOXES
    analysis: AnalysisOptions = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        kind = space(self.kind)
        analysis = AnalysisOptions(kmin=self.kmin, method=self.method, resolution=self.resolution,
                                   backend=self.backend, posture=self.posture)
        object.__setattr__(self, "grid", check_integer("grid", self.grid, 2, MAX_GRID))
        object.__setattr__(self, "range", check_range("range", kind.default_range if self.range is None
                                                      else self.range))
        check_engine(self.engine)
        if not isinstance(self.prove, bool):
            raise InvalidParameter("prove", self.prove, "True or False")
        object.__setattr__(self, "max_boxes", check_integer("max_boxes", self.max_boxes, 1, MAX_BOXES))
        if not self.prove and self.max_boxes != DEFAULT_MAX_BOXES:
            raise InvalidParameter("max_boxes", self.max_boxes, "the budget of the proofs of a sweep with prove "
                                   "(without prove it is not used)")
        object.__setattr__(self, "kmin", analysis.kmin)
        object.__setattr__(self, "resolution", analysis.resolution)
        object.__setattr__(self, "analysis", analysis)

    @property
    def space(self) -> ParameterSpace:
        """The parameter space of :attr:`kind`."""
        return space(self.kind)

    def to_record(self) -> dict:
        """What the store's provenance keeps (JSON): every option but the engine, ``prove`` and ``max_boxes``,
        ``posture`` only when it is not the paper's ``"any"`` (so that stores made before the option existed still
        resume)."""
        record = {"type": self.kind, "grid": self.grid, "range": list(self.range), "kmin": self.kmin,
                  "method": self.method, "resolution": self.resolution, "backend": self.backend}
        if self.posture != "any":
            record["posture"] = self.posture
        return record

    @classmethod
    def from_record(cls, record: dict, engine: str | None = None) -> SweepOptions:
        """The options of a store's provenance (:meth:`to_record`; without proofs)."""
        return cls(kind=record["type"], grid=record["grid"], range=tuple(record["range"]), kmin=record["kmin"],
                   method=record["method"], resolution=record["resolution"], backend=record["backend"],
                   posture=record.get("posture", "any"), engine=engine)

    def with_engine(self, engine: str) -> SweepOptions:
        """The same options with ``engine``."""
        return dataclasses.replace(self, engine=engine)


def sweep_options(kind: str, grid: int = DEFAULT_GRID, value_range=None, kmin: float = DEFAULT_KMIN,
                  method: str = "global", resolution: int = DEFAULT_RESOLUTION, backend: str = "closed-form",
                  posture: str = "any", engine: str | None = None, prove: bool = False,
                  max_boxes: int = DEFAULT_MAX_BOXES) -> SweepOptions:
    """The :class:`SweepOptions` of a sweep of type ``kind`` (the keyword ``value_range`` is its ``range``; None: the
    type's own range).

    Examples
    --------
    >>> sweep_options("H", grid=4).to_record()["grid"]
    4
    >>> sweep_options("H", grid=4, prove=True, max_boxes=1000).max_boxes
    1000
    """
    return SweepOptions(kind=kind, grid=grid, range=value_range, kmin=kmin, method=method, resolution=resolution,
                        backend=backend, posture=posture, engine=engine, prove=prove, max_boxes=max_boxes)


# -- limits of the machine ------------------------------------------------------------------------------------------
def check_resources(options: SweepOptions, jobs: int, scheduler: str | None = None) -> int:
    """Refuse a sweep this machine cannot run; return the number of local workers.

    ``jobs`` above :func:`available_cores` is refused (not capped); ``-1`` means all of them.  The memory the sweep
    would need here (client arrays, plus one analysis at the sweep's resolution per local worker: the cost model of
    :mod:`orthorobots._estimates`) is refused above :data:`MEMORY_FRACTION` of the physical memory.

    Raises
    ------
    InvalidParameter
        ``jobs``, ``grid`` or ``resolution``, with the limit.
    """
    workers = check_jobs(jobs)
    held = max(0 if scheduler is not None else workers, 1)
    grid, resolution = options.grid, options.resolution
    n = grid if options.space.scale_invariant else grid * grid
    client = n * SWEEP_CLIENT_BYTES_PER_DESIGN
    analysis = BATCH.bytes(resolution)
    what = (f"the sweep ({n} designs, {held} analys{'is' if held == 1 else 'es'} of {resolution} x {resolution} at "
            "once)")
    need = client + held * analysis
    if client > analysis * held:
        check_memory(need, "grid", grid, what, "use a smaller --grid")
    else:
        check_memory(need, "resolution", resolution, what, "use a lower --resolution or fewer --jobs")
    return workers
