"""The previous results file of a sweep (before the zarr store): a ``.npz`` rewritten whole, atomically.

Kept importable for ``scripts/bench_store.py`` (bytes written per point, old against new) and as the reference of
the format :meth:`orthorobots.sweep.store.SweepFile.load` still reads and :func:`orthorobots.sweep.store.convert_npz`
converts.
Not used by sweeps any more.

Arrays: ``points (n, 2)``, ``eta (n,)``, ``regular_ratio (n,)``, ``rdw_center (n, 2)``, ``status (n,)``
(0 pending, 1 done, 2 failed), ``error (n,)`` (the reason a point failed) and ``provenance`` (a JSON string).
Every write goes to a temporary file in the same folder which then replaces the old file, so a run killed at any
moment leaves either the previous complete file or the new one.
"""

from __future__ import annotations

import json
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

__all__ = ["DONE", "FAILED", "PENDING", "SweepFile"]

PENDING, DONE, FAILED = 0, 1, 2


@dataclass
class SweepFile:
    """In-memory copy of a sweep's results file."""

    points: np.ndarray
    eta: np.ndarray
    regular_ratio: np.ndarray
    rdw_center: np.ndarray
    status: np.ndarray
    error: np.ndarray
    provenance: dict

    @classmethod
    def new(cls, points: np.ndarray, provenance: dict) -> SweepFile:
        n = len(points)
        return cls(points=np.asarray(points, float), eta=np.full(n, np.nan), regular_ratio=np.full(n, np.nan),
                   rdw_center=np.full((n, 2), np.nan), status=np.zeros(n, np.int8),
                   error=np.array([""] * n, dtype="<U200"), provenance=dict(provenance))

    @classmethod
    def load(cls, path: str | Path) -> SweepFile:
        with np.load(path, allow_pickle=False) as data:
            return cls(points=data["points"], eta=data["eta"], regular_ratio=data["regular_ratio"],
                       rdw_center=data["rdw_center"], status=data["status"], error=data["error"],
                       provenance=json.loads(str(data["provenance"])))

    def save(self, path: str | Path) -> None:
        """Write atomically (temporary file in the same folder, then ``os.replace``)."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
        try:
            with os.fdopen(fd, "wb") as handle:
                np.savez(handle, points=self.points, eta=self.eta, regular_ratio=self.regular_ratio,
                         rdw_center=self.rdw_center, status=self.status, error=self.error,
                         provenance=np.array(json.dumps(self.provenance, sort_keys=True)))
                handle.flush()
                os.fsync(handle.fileno())
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise

    @property
    def pending(self) -> np.ndarray:
        return np.flatnonzero(self.status == PENDING)

    def record(self, index: int, eta: float, regular_ratio: float, center, error: str | None) -> None:
        if error is None:
            self.eta[index], self.regular_ratio[index] = eta, regular_ratio
            self.rdw_center[index] = center
            self.status[index] = DONE
        else:
            self.status[index] = FAILED
            self.error[index] = error[:200]
