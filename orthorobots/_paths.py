"""Checks of output paths given on the command line, before any work starts.

One function, :func:`check_output_path`, shared by every command that writes a file, so that a bad path gives one
line (an :class:`~orthorobots.exceptions.InvalidParameter` naming the option) instead of a traceback after minutes of
computing.
"""

from __future__ import annotations

import os
from pathlib import Path

from orthorobots.exceptions import InvalidParameter

__all__ = ["check_output_folder", "check_output_path"]


def check_output_path(path, name: str, suffixes=None, create_parents: bool = False) -> Path:
    """Check that ``path`` can be written as a file and return it as a :class:`~pathlib.Path`.

    Nothing is created or written (unless ``create_parents``, which makes the missing parent folders).

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    name : str
        The parameter as the user spells it (``"--html"``, ``"-o"``), for the error message.
    suffixes : sequence of str, optional
        Allowed file name endings, lower case with their dot (``(".html",)``); any ending when None.
    create_parents : bool
        Create missing parent folders (only for commands whose documentation says so); by default a missing
        parent folder is an error.

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InvalidParameter
        If ``path`` is empty, is an existing folder, ends with a path separator, has a suffix not in ``suffixes``,
        lies under a regular file, lies in a missing folder (unless ``create_parents``), or its folder is not
        writable.

    Examples
    --------
    >>> check_output_path("scene.html", "--html", suffixes=(".html",)).name
    'scene.html'
    >>> check_output_path("", "--html")
    Traceback (most recent call last):
    ...
    orthorobots.exceptions.InvalidParameter: --html='' is not allowed: a file path (it is empty)
    """
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    if not text.strip():
        raise InvalidParameter(name, text, "a file path (it is empty)")
    if "\x00" in text:
        raise InvalidParameter(name, text, "a file path without NUL characters")
    out = Path(text)
    if text.endswith(("/", os.sep)) or out.is_dir():
        raise InvalidParameter(name, text, "a file path, not a folder")
    if suffixes is not None:
        allowed = tuple(s.lower() for s in suffixes)
        if out.suffix.lower() not in allowed:
            raise InvalidParameter(name, text, f"a file name ending in {', '.join(allowed)}")
    # Walk up to the nearest existing ancestor: it must be a folder, and then the path's own folder must exist.
    parent = out.parent
    ancestor = parent
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise InvalidParameter(name, text, f"a path in a folder; {str(ancestor)!r} is a file, not a folder")
    if not parent.exists():
        if not create_parents:
            raise InvalidParameter(name, text, f"a path in an existing folder; {str(parent)!r} does not exist "
                                               "(create it first)")
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise InvalidParameter(name, text, f"a path whose folder can be created ({error.strerror})") from None
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InvalidParameter(name, text, f"a path in a writable folder; {str(parent)!r} is not writable")
    if out.exists() and not os.access(out, os.W_OK):
        raise InvalidParameter(name, text, "a writable file (it exists and is read-only)")
    return out


def check_output_folder(path, name: str) -> Path:
    """Check that ``path`` is, or can be created as, a folder (nothing is created) and return it.

    Raises
    ------
    InvalidParameter
        If ``path`` is empty, is an existing file, or lies under a regular file.
    """
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    if not text.strip():
        raise InvalidParameter(name, text, "a folder path (it is empty)")
    out = Path(text)
    if out.exists() and not out.is_dir():
        raise InvalidParameter(name, text, "a folder, not an existing file")
    ancestor = out
    while not ancestor.exists() and ancestor != ancestor.parent:
        ancestor = ancestor.parent
    if ancestor.exists() and not ancestor.is_dir():
        raise InvalidParameter(name, text, f"a path in a folder; {str(ancestor)!r} is a file, not a folder")
    return out
