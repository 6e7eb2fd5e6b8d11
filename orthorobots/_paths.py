"""Checks of output paths, before any work starts: the one place that says what an output path may be.

:func:`check_output_path` (a file) and :func:`check_output_folder` (a folder, or a folder store such as a sweep's
``.zarr``) are called by every command that writes, before it computes anything, and by the Python functions that
write (:func:`~orthorobots.figures.common.save_figure`, :func:`~orthorobots.sweep.run.run_sweep`,
:func:`~orthorobots.robot.urdf.write_urdf`), so that a bad path gives one line (an
:class:`~orthorobots.exceptions.InvalidParameter` naming the option) instead of a traceback after minutes of computing.
The file formats each kind of output is written in are named here too (:data:`FIGURE_SUFFIXES`, ...).

Missing parent folders are allowed when they can be made (the nearest existing ancestor is a writable folder); the
checks create nothing unless asked to (``create_parents``), so a command refused later leaves nothing behind.

The rule for an output file that exists, the same for every output option: a regular file is replaced, and the line
that reports the write says so (:func:`replaced_note`); a symbolic link is refused before any work, whether it points
to a file or to nothing, so that no file elsewhere is ever replaced through a link (give the path of the file itself).
Output *folders* (``reproduce --out``, a sweep's store) may be links: what is written inside them is theirs.
"""

from __future__ import annotations

import os
from pathlib import Path

from orthorobots.exceptions import InvalidParameter

__all__ = ["FIGURE_SUFFIXES", "HTML_SUFFIXES", "URDF_SUFFIXES", "check_output_folder", "check_output_path",
           "replaced_note"]

#: The figure formats ``--plot`` and :func:`~orthorobots.figures.common.save_figure` write, by file suffix.
FIGURE_SUFFIXES = (".png", ".svg", ".pdf")
#: The suffixes of a URDF file (``urdf -o``, ``design -o``).
URDF_SUFFIXES = (".urdf", ".xml")
#: The suffixes of a self-contained 3D scene page (``--html``).
HTML_SUFFIXES = (".html", ".htm")
#: Longest file name and path when the file system does not say (Linux's ``NAME_MAX`` and ``PATH_MAX``).
_NAME_MAX, _PATH_MAX = 255, 4096


def _text(path, name: str, what: str) -> str:
    text = os.fspath(path)
    if not isinstance(text, str):
        text = os.fsdecode(text)
    if not text.strip():
        raise InvalidParameter(name, text, f"a {what} path (it is empty)")
    if "\x00" in text:
        raise InvalidParameter(name, text, f"a {what} path without NUL characters")
    return text


def _check_suffix(text: str, out: Path, name: str, suffixes, what: str) -> None:
    if suffixes is not None:
        allowed = tuple(s.lower() for s in suffixes)
        if out.suffix.lower() not in allowed:
            raise InvalidParameter(name, text, f"a {what} name ending in {', '.join(allowed)}")


def _limit(folder: Path, key: str, default: int) -> int:
    try:
        return os.pathconf(folder, key)
    except (OSError, ValueError, AttributeError):  # pragma: no cover - no pathconf, or no limit for this key
        return default


def _nearest_existing(path: Path, text: str, name: str) -> Path:
    """``path`` or its nearest ancestor that exists; a symbolic link to nothing on the way is refused."""
    ancestor = path
    while not os.path.exists(ancestor) and ancestor != ancestor.parent:  # os.path: False, not an error, on any OSError
        if os.path.islink(ancestor):
            raise InvalidParameter(name, text, f"a path whose folders exist or can be made; {str(ancestor)!r} is a "
                                               "symbolic link to nothing")
        ancestor = ancestor.parent
    return ancestor


def _check_names(text: str, out: Path, name: str) -> None:
    """Every name in ``out`` and the whole path fit the file system (checked before anything asks it about ``out``,
    which would fail with "File name too long")."""
    ancestor = _nearest_existing(out.parent, text, name)
    name_max = _limit(ancestor, "PC_NAME_MAX", _NAME_MAX)
    long = [part for part in out.parts if len(os.fsencode(part)) > name_max]
    if long:
        raise InvalidParameter(name, text, f"file and folder names of at most {name_max} bytes "
                                           f"({len(os.fsencode(long[0]))} here)")
    if len(os.fsencode(os.path.abspath(text))) >= _limit(ancestor, "PC_PATH_MAX", _PATH_MAX):
        raise InvalidParameter(name, text, "a shorter path (it is longer than the file system allows)")


def _check_place(text: str, out: Path, name: str, create_parents: bool) -> None:
    """The nearest existing ancestor of ``out``'s folder is a writable folder and ``out`` is no symbolic link to
    nothing; the missing parents are made if ``create_parents``."""
    parent = out.parent
    ancestor = _nearest_existing(parent, text, name)
    if not ancestor.is_dir():
        raise InvalidParameter(name, text, f"a path in a folder; {str(ancestor)!r} is a file, not a folder")
    if not os.access(ancestor, os.W_OK | os.X_OK):
        raise InvalidParameter(name, text, f"a path in a writable folder; {str(ancestor)!r} is not writable")
    if os.path.islink(out):
        what = "to nothing" if not os.path.exists(out) else "(outputs are never written through a link)"
        raise InvalidParameter(name, text, f"a path that is not a symbolic link {what}; it points to "
                                           f"{os.readlink(out)!r}: give the path of the file itself")
    if create_parents and not parent.exists():
        try:
            parent.mkdir(parents=True, exist_ok=True)
        except OSError as error:
            raise InvalidParameter(name, text, f"a path whose folders can be made ({error.strerror})") from None


def check_output_path(path, name: str, suffixes=None, create_parents: bool = False) -> Path:
    """Check that ``path`` can be written as a file and return it as a :class:`~pathlib.Path`.

    Nothing is created or written, unless ``create_parents``, which makes the missing parent folders.

    Parameters
    ----------
    path : str or os.PathLike
        The output file.
    name : str
        The parameter as the user spells it (``"--html"``, ``"-o"``), for the error message.
    suffixes : sequence of str, optional
        Allowed file name endings, lower case with their dot (:data:`FIGURE_SUFFIXES`); any ending when None.
    create_parents : bool
        Make the missing parent folders now (they are checked in any case: they must be possible to make).

    Returns
    -------
    pathlib.Path

    Raises
    ------
    InvalidParameter
        If ``path`` is empty, is an existing folder, ends with a path separator, has a suffix not in ``suffixes``,
        lies under a regular file, has a name too long for the file system, is a symbolic link (to a file or to
        nothing), is a read-only file, or its folder (or the nearest existing one) is not writable.

    Examples
    --------
    >>> check_output_path("scene.html", "--html", suffixes=HTML_SUFFIXES).name
    'scene.html'
    >>> check_output_path("map.jpg", "--plot", suffixes=FIGURE_SUFFIXES)
    Traceback (most recent call last):
    ...
    orthorobots.exceptions.InvalidParameter: --plot='map.jpg' is not allowed: a file name ending in .png, .svg, .pdf
    """
    text = _text(path, name, "file")
    out = Path(text)
    _check_names(text, out, name)
    if text.endswith(("/", os.sep)) or out.is_dir():
        raise InvalidParameter(name, text, "a file path, not a folder")
    _check_suffix(text, out, name, suffixes, "file")
    _check_place(text, out, name, create_parents)
    if out.exists() and not os.access(out, os.W_OK):
        raise InvalidParameter(name, text, "a writable file (it exists and is read-only)")
    return out


def replaced_note(path) -> str:
    """``" (replaced the file that was there)"`` when ``path`` is an existing file, else ``""``: asked before an
    output is written, for the line that reports the write.

    Examples
    --------
    >>> replaced_note("no-such-file.png")
    ''
    """
    return " (replaced the file that was there)" if os.path.isfile(path) else ""


def check_output_folder(path, name: str, suffixes=None) -> Path:
    """Check that ``path`` is a writable folder, or can be made as one (nothing is made), and return it.

    Parameters
    ----------
    path : str or os.PathLike
        The output folder (``reproduce --out``; a folder store such as ``sweep --out STORE.zarr``).
    name : str
        The parameter as the user spells it, for the error message.
    suffixes : sequence of str, optional
        Allowed endings of the folder's name (``(".zarr",)``); any when None.

    Raises
    ------
    InvalidParameter
        If ``path`` is empty, is an existing file, has a suffix not in ``suffixes``, lies under a regular file, has a
        name too long for the file system, or is (or would be made in) a folder that is not writable.

    Examples
    --------
    >>> check_output_folder("runs/H.zarr", "--out", suffixes=(".zarr",)).name
    'H.zarr'
    """
    text = _text(path, name, "folder")
    out = Path(text.rstrip("/" + os.sep) or text)
    _check_names(text, out, name)
    if out.exists() and not out.is_dir():
        raise InvalidParameter(name, text, "a folder, not an existing file")
    _check_suffix(text, out, name, suffixes, "folder")
    if not out.is_dir():
        _check_place(text, out, name, create_parents=False)
    elif not os.access(out, os.W_OK | os.X_OK):
        raise InvalidParameter(name, text, "a writable folder (this one is not)")
    return out
