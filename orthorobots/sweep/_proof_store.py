"""The proof arrays of a sweep store (see :mod:`orthorobots.sweep.store`): their layout, creation and checks.

A store gains them when a sweep with ``prove`` first writes it (:meth:`~orthorobots.sweep.store.SweepStore.add_proofs`):
``proof_witness`` is created first and ``proof_status`` last, so a run killed while adding them leaves a store
without proofs (a lone ``proof_witness`` is ignored and replaced), never a half-made pair.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from orthorobots.exceptions import StoreError

__all__ = ["PROOF_ARRAYS", "PROOF_STATUSES", "check_proof_arrays", "create_proof_arrays"]

#: The codes of ``proof_status``, by index: 0 not proved yet, then the outcomes of
#: :func:`orthorobots.proof.certificate.certify` for one square ("empty": no square, nothing claimed).
PROOF_STATUSES = ("pending", "proved", "refuted", "undecided", "empty")
#: The arrays of a proved sweep, in the order they are created and written (the status last).
PROOF_ARRAYS = {"proof_witness": ((2, 2), "float64"), "proof_status": ((2,), "int8")}


def create_proof_arrays(group, n: int, chunk: int) -> None:
    """Create the proof arrays of ``n`` designs (every proof pending, chunks of ``chunk`` designs) in ``group``."""
    for name, (tail, dtype) in PROOF_ARRAYS.items():
        group.create_array(name, shape=(n, *tail), chunks=(chunk, *tail), dtype=dtype,
                           fill_value=0 if dtype == "int8" else np.nan, overwrite=True)


def check_proof_arrays(path: Path, group, n: int) -> tuple[str, ...]:
    """The proof arrays of a store that has them (else ``()``); :class:`StoreError` for a mis-shaped one or a
    missing ``proof`` attribute."""
    if "proof_status" not in group:
        return ()
    record = group.attrs.get("proof")
    budget = record.get("max_boxes") if isinstance(record, dict) else None
    if "proof_witness" not in group or not (isinstance(budget, int) and not isinstance(budget, bool) and budget >= 1):
        raise StoreError(path, "is damaged: its proof arrays (proof_status, proof_witness) and proof attribute "
                         "(with max_boxes) are incomplete")
    for name, (tail, dtype) in PROOF_ARRAYS.items():
        arr = group[name]
        if tuple(arr.shape) != (n, *tail) or str(arr.dtype) != dtype:
            raise StoreError(path, f"is damaged: array {name!r} has shape {arr.shape} and dtype {arr.dtype}")
    return tuple(PROOF_ARRAYS)
