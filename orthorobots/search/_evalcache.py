"""The cache of evaluated points of a search (:class:`orthorobots.search.evolution.Evaluations`): in memory, or a JSON
file that makes :func:`orthorobots.search.optimize.optimize` resumable."""

from __future__ import annotations

import json
import os
from pathlib import Path

from orthorobots.exceptions import InvalidParameter

__all__ = ["EvaluationCache"]


class EvaluationCache:
    """Evaluated points of one option set, kept in a JSON file or in memory (see the module notes).

    Parameters
    ----------
    path : str or Path or None
        The file (its point keys are strings); None keeps the points in memory only (any hashable keys).
    key : str
        What the records depend on, e.g. :meth:`SearchOptions.cache_key`; a file written for another key is refused.
    """

    def __init__(self, path, key: str) -> None:
        self.path = None if path is None else Path(path)
        self.key = key
        self.points: dict[str, dict] = {}
        self.reused = 0
        if self.path is not None and self.path.exists():
            data = json.loads(self.path.read_text(encoding="utf-8"))
            if data.get("key") != key:
                raise InvalidParameter("cache", str(self.path), f"a cache written for the same options (key {key}, "
                                       f"found {data.get('key')}); use another --cache file")
            self.points = data["points"]

    def __contains__(self, key: str) -> bool:
        return key in self.points

    def get(self, key: str) -> dict:
        return self.points[key]

    def put(self, key: str, record: dict) -> None:
        self.points[key] = record

    def save(self) -> None:
        """Write the file atomically (a temporary file renamed over it)."""
        if self.path is None:
            return
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_suffix(self.path.suffix + ".tmp")
        tmp.write_text(json.dumps({"key": self.key, "points": self.points}), encoding="utf-8")
        os.replace(tmp, self.path)
