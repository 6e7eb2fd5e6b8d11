"""The cache of evaluated points of a search (:class:`orthorobots.search.evolution.Evaluations`): in memory, or a JSON
file that makes :func:`orthorobots.search.optimize.optimize` resumable."""

from __future__ import annotations

import json
import os
from pathlib import Path

from orthorobots.exceptions import InvalidParameter

__all__ = ["EvaluationCache"]


def _read(path: Path) -> dict:
    """The JSON object of an existing cache file; :class:`InvalidParameter` naming ``cache`` for anything else (a
    device, an unreadable file, text that is not UTF-8 JSON, JSON that is not a cache)."""
    if not path.is_file():
        raise InvalidParameter("cache", str(path), "a regular file (a search's JSON cache), not a device or a folder")
    other = "; remove it or give another --cache"
    try:
        data = json.loads(path.read_bytes().decode("utf-8"))
    except OSError as error:
        raise InvalidParameter("cache", str(path), f"a readable file ({error.strerror})") from None
    except (UnicodeDecodeError, ValueError):  # json.JSONDecodeError is a ValueError
        raise InvalidParameter("cache", str(path), "a search's JSON cache (this file is not UTF-8 JSON)" + other) \
            from None
    if not (isinstance(data, dict) and isinstance(data.get("points"), dict)):
        raise InvalidParameter("cache", str(path), "a search's JSON cache (this JSON has no \"points\" object)" + other)
    return data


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
            data = _read(self.path)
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
