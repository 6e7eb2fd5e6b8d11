"""The results of a sweep: a chunked zarr (v3) directory store, written chunk by chunk, with its provenance.

A store (e.g. ``runs/G.zarr``) is one zarr group with the arrays

==================  ============  =====================================================================
array               shape, dtype  contents
==================  ============  =====================================================================
``points``          (n, 2) f8     the ``(x, y)`` of each design (written once, at creation)
``eta``             (n,) f8       eta of each design (NaN until computed)
``regular_ratio``   (n,) f8       a_regular / rho_max
``rdw_center``      (n, 2) f8     centre of the RDW square in the half-section
``status``          (n,) i1       0 pending, 1 done, 2 failed
``error``           (n,) str      why a point failed ("" otherwise); only chunks holding a failure exist
``proof_status``    (n, 2) i1     per square (regular, RDW): the code in :data:`PROOF_STATUSES` of its proof
``proof_witness``   (n, 2, 2) f8  per square: the witness ``(rho, z)`` of a refuted proof, NaN otherwise
==================  ============  =====================================================================

and the attributes ``format`` (``"orthorobots-sweep"``), ``format_version``, ``provenance`` (options, package
version, evaluate function) and, once the optimiser has run, ``optimizer`` (its options and answer).

The proof arrays exist only in a store that a sweep with ``prove`` wrote (:meth:`SweepStore.add_proofs` adds them
and the attribute ``proof``: the method and ``max_boxes``, the smallest budget an undecided proof was tried with).

All per-design arrays are chunked along n with the same chunk length, so the designs of one chunk are recorded by
writing one chunk file of each array: :meth:`SweepStore.write_chunk` writes the values first and ``status`` last.
zarr writes every chunk file to a temporary name and renames it, so a run killed at any moment leaves every chunk
file as it was or complete, and a point is marked done only after its values are on disk.

Old ``.npz`` results files (:mod:`orthorobots.sweep._npz`) are still read by :meth:`SweepFile.load` and converted
by :func:`convert_npz`.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orthorobots.exceptions import StoreError
from orthorobots.sweep._integrity import (
    DONE,
    FAILED,
    PENDING,
    StoreDamage,
    inspect_blocks,
    read_block,
    settle,
    value_damage,
    write_failure,
)
from orthorobots.sweep._npz import read_npz
from orthorobots.sweep._proof_store import PROOF_ARRAYS, PROOF_STATUSES, check_proof_arrays, create_proof_arrays

__all__ = ["DONE", "FAILED", "FORMAT", "PENDING", "PROOF_ARRAYS", "PROOF_STATUSES", "StoreDamage", "SweepFile",
           "SweepStore", "convert_npz", "default_chunk", "value_damage"]

FORMAT, FORMAT_VERSION = "orthorobots-sweep", 1
#: Longest error message kept for a failed point.
MAX_ERROR = 300
_VALUE_ARRAYS = {"eta": ((), "float64"), "regular_ratio": ((), "float64"), "rdw_center": ((2,), "float64")}
_ARRAYS = {"points": ((2,), "float64"), **_VALUE_ARRAYS, "status": ((), "int8"), "error": ((), "str")}
_PER_DESIGN = ("status", "eta", "regular_ratio", "rdw_center", "error")  # written by the tasks, checked by inspect
_POINTS_CHUNK = 65536  # points are written once: few, large chunks


def default_chunk(n: int) -> int:
    """Designs per store chunk (and per task) for a sweep of ``n`` designs: a power of two from 8 to 256, about
    ``n / 64`` (each task then costs about 30 ms of store reads and writes against 8 or more analyses)."""
    return int(min(256, max(8, 2 ** round(math.log2(n / 64)) if n >= 64 else 8)))


def _zarr():
    import zarr

    return zarr


class SweepStore:
    """A sweep's zarr store on disk: create, open (validated), read and write whole chunks.

    Use :meth:`create` (only where nothing exists) or :meth:`open`, which checks what it finds and raises
    :class:`StoreError` (one line) for a damaged or foreign store without writing anything to it.
    """

    def __init__(self, path: Path, group, mode: str) -> None:
        self.path, self._group, self.mode = path, group, mode
        self._arrays: dict = {}
        status = self._array("status")
        self.n = int(status.shape[0])
        self.chunk = int(status.chunks[0])
        self.has_proofs = "proof_status" in group

    def _array(self, name: str):
        """The zarr array ``name``, opened once per store object (opening reads its metadata file, about 1 ms; the
        arrays' shapes and chunks never change, their data is read from disk at every access)."""
        if name not in self._arrays:
            self._arrays[name] = self._group[name]
        return self._arrays[name]

    # -- creating and opening ---------------------------------------------------------------------------------------
    @classmethod
    def create(cls, path: str | Path, points: np.ndarray, provenance: dict, chunk: int | None = None) -> SweepStore:
        """A new store at ``path`` (which must not exist) for ``points``, every design pending."""
        zarr = _zarr()
        path = Path(path)
        points = np.asarray(points, dtype=float)
        n = len(points)
        chunk = int(chunk or default_chunk(n))
        if os.path.lexists(path):
            raise StoreError(path, "already exists; a new sweep store is only created where nothing is")
        try:
            group = zarr.open_group(str(path), mode="w-", zarr_format=3)
            arr = group.create_array("points", shape=(n, 2), chunks=(min(_POINTS_CHUNK, max(n, 1)), 2),
                                     dtype="float64", fill_value=np.nan)
            for start in range(0, n, _POINTS_CHUNK):
                arr[start:start + _POINTS_CHUNK] = points[start:start + _POINTS_CHUNK]
            for name, (tail, dtype) in _VALUE_ARRAYS.items():
                group.create_array(name, shape=(n, *tail), chunks=(chunk, *tail), dtype=dtype, fill_value=np.nan)
            group.create_array("status", shape=(n,), chunks=(chunk,), dtype="int8", fill_value=PENDING)
            group.create_array("error", shape=(n,), chunks=(chunk,), dtype=str, fill_value="")
            group.attrs.update({"format": FORMAT, "format_version": FORMAT_VERSION,
                                "provenance": json.loads(json.dumps(provenance))})
        except OSError as error:
            raise write_failure(path, error, created=False) from None
        return cls(path, group, "r+")

    @classmethod
    def open(cls, path: str | Path, writable: bool = False, check: bool = True) -> SweepStore:
        """Open and validate an existing store; ``writable`` opens it for :meth:`write_chunk` and attributes.

        ``check=False`` skips the validation (for the tasks of a sweep whose client validated the store).

        Raises
        ------
        StoreError
            If ``path`` is not a complete orthorobots sweep store (missing, empty folder, not zarr, another
            format, missing or mis-shaped array, bad provenance).
        """
        zarr = _zarr()
        path = Path(path)
        if not check:
            return cls(path, zarr.open_group(str(path), mode="r+" if writable else "r"), "r+" if writable else "r")
        if not path.is_dir():
            raise StoreError(path, "is not a sweep store (a .zarr folder)" if path.exists() else "does not exist")
        if not (path / "zarr.json").is_file():
            raise StoreError(path, "is not a sweep store: no zarr.json in this folder"
                             + (" (an empty folder)" if not any(path.iterdir()) else ""))
        try:
            group = zarr.open_group(str(path), mode="r")
            attrs = dict(group.attrs)
        except Exception as error:  # zarr raises many types for unreadable metadata
            raise StoreError(path, f"is damaged: its zarr metadata cannot be read ({type(error).__name__})") from None
        if attrs.get("format") != FORMAT:
            raise StoreError(path, f"is not an orthorobots sweep store (format {attrs.get('format')!r})")
        if attrs.get("format_version") != FORMAT_VERSION:
            raise StoreError(path, f"has format version {attrs.get('format_version')!r}; this version reads "
                             f"{FORMAT_VERSION}")
        prov = attrs.get("provenance")
        if not (isinstance(prov, dict) and isinstance(prov.get("options"), dict) and "evaluate" in prov):
            raise StoreError(path, "is damaged: its provenance (options, evaluate) is missing or malformed")
        n = None
        for name, (tail, dtype) in _ARRAYS.items():
            try:
                arr = group[name]
            except Exception:
                raise StoreError(path, f"is damaged: array {name!r} is missing or unreadable") from None
            if n is None:
                n = arr.shape[0]
            kind_ok = (arr.dtype.kind in "OTU") if dtype == "str" else (str(arr.dtype) == dtype)
            if tuple(arr.shape) != (n, *tail) or not kind_ok:
                raise StoreError(path, f"is damaged: array {name!r} has shape {arr.shape} and dtype {arr.dtype}")
        proofs = check_proof_arrays(path, group, n)
        chunks = {group[name].chunks[0] for name in (*_ARRAYS, *proofs) if name != "points"}
        if len(chunks) != 1:
            raise StoreError(path, "is damaged: its per-design arrays are chunked differently")
        if writable:
            group = zarr.open_group(str(path), mode="r+")
        return cls(path, group, "r+" if writable else "r")

    # -- attributes -------------------------------------------------------------------------------------------------
    @property
    def provenance(self) -> dict:
        return dict(self._group.attrs["provenance"])

    def get_attr(self, name: str, default=None):
        return self._group.attrs.get(name, default)

    def set_attr(self, name: str, value) -> None:
        """Set one attribute (JSON-serialisable); the group's metadata file is replaced whole."""
        try:
            self._group.attrs[name] = json.loads(json.dumps(value))
        except OSError as error:
            raise write_failure(self.path, error) from None

    # -- reading ----------------------------------------------------------------------------------------------------
    def read(self, name: str, sel=slice(None)) -> np.ndarray:
        """``array[sel]`` of array ``name`` (:class:`StoreError` if a chunk is damaged)."""
        try:
            return np.asarray(self._array(name)[sel])
        except Exception as error:
            settle()
            raise StoreError(self.path, f"is damaged: array {name!r} cannot be read "
                             f"({type(error).__name__}: {str(error)[:120]})") from None

    def status(self) -> np.ndarray:
        """The status of every design (n bytes)."""
        return self.read("status")

    def _read_block(self, name: str, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """``array[start:stop]`` and a mask of the points whose chunk of it cannot be read (blank values there)."""
        tail, dtype = _ARRAYS[name]
        blank = (np.full(stop - start, "", dtype=object) if name == "error" else
                 np.full((stop - start, *tail), PENDING if name == "status" else np.nan, dtype=dtype))
        chunk = _POINTS_CHUNK if name == "points" else self.chunk
        return read_block(self._array(name), start, stop, chunk, blank)

    def inspect(self) -> StoreDamage:
        """Read every chunk of every array once and find the points that cannot be trusted.

        A point is damaged when a chunk of one of its arrays cannot be read, or its values cannot be right
        (:func:`value_damage`: a deleted value chunk reads as NaN).  A missing ``status`` chunk is a chunk not
        computed yet (pending), not damage.  Unreadable or non-finite grid ``points`` are :attr:`StoreDamage.fatal`.
        """
        return inspect_blocks(self._read_block, self.n, self.chunk * 1024, _POINTS_CHUNK, _PER_DESIGN)

    def verify(self) -> None:
        """Read every chunk of every array once: :class:`StoreError` (one line) if any point cannot be trusted
        (see :meth:`inspect`); :meth:`repair` computes exactly those points again."""
        damage = self.inspect()
        if damage:
            raise damage.error(self.path)
        step = max(self.chunk, 1) * 1024
        for name in PROOF_ARRAYS if self.has_proofs else ():
            for start in range(0, self.n, step):
                self.read(name, slice(start, start + step))

    def repair(self) -> np.ndarray:
        """Mark the damaged points (:meth:`inspect`) pending, so that the sweep computes them again; return them.

        Each chunk holding one is rewritten whole from what can be read, every sound point kept.

        Raises
        ------
        StoreError
            For damage this cannot repair (the grid points), or a store opened read-only.
        """
        damage = self.inspect()
        if damage.fatal:
            raise damage.error(self.path)
        for k in np.unique(damage.points // self.chunk):
            lo, hi = self.chunk_range(int(k))
            values = {name: self._read_block(name, lo, hi)[0] for name in _PER_DESIGN}
            j = damage.points[(damage.points >= lo) & (damage.points < hi)] - lo
            values["status"][j] = PENDING
            values["eta"][j] = values["regular_ratio"][j] = values["rdw_center"][j] = np.nan
            values["error"][j] = ""
            self.write_chunk(int(k), values, errors=True)
        return damage.points

    def chunk_range(self, k: int) -> tuple[int, int]:
        """``[start, stop)`` of chunk ``k``."""
        return k * self.chunk, min(self.n, (k + 1) * self.chunk)

    def read_chunk(self, k: int) -> dict[str, np.ndarray]:
        """Every array's slice of chunk ``k`` (only ``points`` and ``status`` are read if all of it is pending)."""
        sel = slice(*self.chunk_range(k))
        status = self.read("status", sel)
        if np.any(status != PENDING):
            return {name: self.read(name, sel) for name in (*_ARRAYS, *(PROOF_ARRAYS if self.has_proofs else ()))}
        m = len(status)
        values = {"points": self.read("points", sel), "eta": np.full(m, np.nan), "regular_ratio": np.full(m, np.nan),
                  "rdw_center": np.full((m, 2), np.nan), "status": status, "error": np.array([""] * m, dtype=object)}
        if self.has_proofs:  # (a proof written before a status that was not: recomputed with its point)
            values.update(proof_status=np.zeros((m, 2), np.int8), proof_witness=np.full((m, 2, 2), np.nan))
        return values

    def load(self) -> SweepFile:
        """The whole store in memory (for figures and analysis of a finished sweep); :class:`StoreError` if a
        recorded value cannot be right (:func:`value_damage`)."""
        status = self.status()
        failed = np.flatnonzero(status == FAILED)
        errors = {}
        if len(failed):
            messages = self.read("error")
            errors = {int(i): str(messages[i]) for i in failed}
        proofs = {}
        if self.has_proofs:
            proofs = {name: self.read(name) for name in PROOF_ARRAYS}
            proofs["proof"] = dict(self.get_attr("proof") or {})
        data = SweepFile(points=self.read("points"), eta=self.read("eta"),
                         regular_ratio=self.read("regular_ratio"), rdw_center=self.read("rdw_center"),
                         status=status, errors=errors, provenance=self.provenance, **proofs)
        damage = StoreDamage.from_masks(value_damage(data.status, data.eta, data.regular_ratio, data.rdw_center))
        if damage:
            raise damage.error(self.path)
        return data

    # -- writing ----------------------------------------------------------------------------------------------------
    def write_chunk(self, k: int, values: dict[str, np.ndarray], errors: bool = False) -> None:
        """Write chunk ``k`` whole: ``eta``, ``regular_ratio``, ``rdw_center`` and ``error`` first, then the proof
        arrays (when ``values`` holds them), ``status`` last.

        ``values`` holds the chunk's full slices (from :meth:`read_chunk`, updated).  The error chunk is written
        only if a point of the chunk failed (or had failed before), or ``errors``.  A write that fails (a full
        disk) is a :class:`StoreError`; the chunk keeps its old status, so the sweep resumes.
        """
        if self.mode != "r+":
            raise StoreError(self.path, "was opened read-only")
        sel = slice(*self.chunk_range(k))
        messages = np.asarray(values["error"], dtype=object)
        try:
            for name in _VALUE_ARRAYS:
                self._array(name)[sel] = values[name]
            if errors or any(messages):
                self._array("error")[sel] = messages
            if "proof_status" in values:
                self.write_proofs(k, values)
            self._array("status")[sel] = np.asarray(values["status"], dtype=np.int8)
        except OSError as error:
            settle()
            raise write_failure(self.path, error) from None

    def write_proofs(self, k: int, values: dict[str, np.ndarray]) -> None:
        """Write the proof arrays of chunk ``k``, ``proof_status`` last (a proof counts once its status is on disk)."""
        if self.mode != "r+":
            raise StoreError(self.path, "was opened read-only")
        sel = slice(*self.chunk_range(k))
        for name, (_, dtype) in PROOF_ARRAYS.items():
            self._array(name)[sel] = np.asarray(values[name], dtype=dtype)

    def add_proofs(self, record: dict) -> None:
        """Add the proof arrays (every proof pending, chunked as ``status``) and the ``proof`` attribute ``record``
        to a store that has none; nothing else of the store is touched."""
        if self.mode != "r+":
            raise StoreError(self.path, "was opened read-only")
        if self.has_proofs:
            raise StoreError(self.path, "already holds proof arrays")
        self.set_attr("proof", record)
        create_proof_arrays(self._group, self.n, self.chunk)
        self.has_proofs = True


@dataclass
class SweepFile:
    """In-memory copy of a sweep's results (from a zarr store or an old ``.npz`` file).

    Attributes
    ----------
    points, eta, regular_ratio, rdw_center, status : numpy.ndarray
        As in the store.
    errors : dict
        ``{index: message}`` of the failed points.
    provenance : dict
    proof_status, proof_witness, proof : numpy.ndarray, numpy.ndarray, dict or None
        The proof arrays and the ``proof`` attribute (method, ``max_boxes``); None when never proved.
    """

    points: np.ndarray
    eta: np.ndarray
    regular_ratio: np.ndarray
    rdw_center: np.ndarray
    status: np.ndarray
    errors: dict = field(default_factory=dict)
    provenance: dict = field(default_factory=dict)
    proof_status: np.ndarray | None = None
    proof_witness: np.ndarray | None = None
    proof: dict | None = None

    @classmethod
    def load(cls, path: str | Path) -> SweepFile:
        """Read a zarr sweep store, or an old ``.npz`` results file (:class:`StoreError` if damaged or foreign)."""
        path = Path(path)
        if path.is_file():
            return cls(**read_npz(path))
        return SweepStore.open(path).load()

    @property
    def pending(self) -> np.ndarray:
        return np.flatnonzero(self.status == PENDING)


def convert_npz(source: str | Path, target: str | Path, chunk: int | None = None) -> SweepStore:
    """Convert an old ``.npz`` results file into a new zarr store at ``target`` (which must not exist).

    The provenance is carried over unchanged, so the converted store resumes the same sweep.
    """
    data = SweepFile(**read_npz(Path(source)))
    store = SweepStore.create(target, data.points, data.provenance, chunk=chunk)
    error = np.array([""] * store.n, dtype=object)
    for i, message in data.errors.items():
        error[i] = message[:MAX_ERROR]
    for k in range(math.ceil(store.n / store.chunk)):
        sel = slice(*store.chunk_range(k))
        store.write_chunk(k, {"eta": data.eta[sel], "regular_ratio": data.regular_ratio[sel],
                              "rdw_center": data.rdw_center[sel], "error": error[sel], "status": data.status[sel]})
    return store
