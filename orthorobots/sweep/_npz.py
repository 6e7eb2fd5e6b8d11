"""The previous results file of a sweep, an ``.npz`` (before the zarr store): read and checked, for
:meth:`orthorobots.sweep.store.SweepFile.load` and :func:`orthorobots.sweep.store.convert_npz`."""

from __future__ import annotations

import json
import zipfile
from pathlib import Path

import numpy as np

from orthorobots.exceptions import StoreError
from orthorobots.sweep._integrity import DONE, FAILED, PENDING

__all__ = ["read_npz"]

_NPZ_KEYS = ("points", "eta", "regular_ratio", "rdw_center", "status", "error", "provenance")


def read_npz(path: Path) -> dict:
    """The arrays of an old ``.npz`` results file, as the keywords of
    :class:`~orthorobots.sweep.store.SweepFile`, checked: :class:`StoreError` for anything that is not a complete one of
    ours."""
    try:
        with np.load(path, allow_pickle=False) as data:
            missing = [k for k in _NPZ_KEYS if k not in data.files]
            if missing:
                raise StoreError(path, f"is not an orthorobots results file (missing {', '.join(missing)})")
            arrays = {k: data[k] for k in _NPZ_KEYS}
    except StoreError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, KeyError) as error:
        raise StoreError(path, f"is not a readable .npz results file ({type(error).__name__}: "
                         f"{str(error)[:120]})") from None
    try:
        provenance = json.loads(str(arrays["provenance"]))
    except ValueError:
        raise StoreError(path, "is damaged: its provenance is not JSON") from None
    if not (isinstance(provenance, dict) and provenance.get("package") == "orthorobots"
            and isinstance(provenance.get("options"), dict)):
        raise StoreError(path, "is not an orthorobots results file (no orthorobots provenance)")
    n = len(arrays["points"])
    shapes = {"points": (n, 2), "eta": (n,), "regular_ratio": (n,), "rdw_center": (n, 2), "status": (n,),
              "error": (n,)}
    for key, shape in shapes.items():
        if arrays[key].shape != shape:
            raise StoreError(path, f"is damaged: {key} has shape {arrays[key].shape}, expected {shape}")
    status = arrays["status"].astype(np.int8)
    if not np.isin(status, (PENDING, DONE, FAILED)).all():
        raise StoreError(path, "is damaged: status values other than 0, 1, 2")
    errors = {int(i): str(arrays["error"][i]) for i in np.flatnonzero(status == FAILED)}
    return {"points": arrays["points"].astype(float), "eta": arrays["eta"].astype(float),
            "regular_ratio": arrays["regular_ratio"].astype(float), "rdw_center": arrays["rdw_center"].astype(float),
            "status": status, "errors": errors, "provenance": provenance}
