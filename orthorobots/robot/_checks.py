"""Argument checks shared by the public functions: a design, arrays of rows of a given width.

Each raises :class:`~orthorobots.exceptions.InvalidParameter` naming the argument and what would be valid, instead
of the ``AttributeError`` or ``IndexError`` that the arithmetic would raise further in.
"""

from __future__ import annotations

import numpy as np

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PRESETS, Design

__all__ = ["as_design", "as_rows"]


def as_design(value, name: str = "design") -> Design:
    """``value`` if it is a :class:`Design`, else :class:`InvalidParameter` (a preset name says how to get one).

    Examples
    --------
    >>> as_design("fig4-C")
    Traceback (most recent call last):
    ...
    orthorobots.exceptions.InvalidParameter: design='fig4-C' is not allowed: a Design; for the preset, preset('fig4-C')
    """
    if isinstance(value, Design):
        return value
    if isinstance(value, str) and value in PRESETS:
        raise InvalidParameter(name, value, f"a Design; for the preset, preset({value!r})")
    raise InvalidParameter(name, value if isinstance(value, (str, int, float)) else type(value).__name__,
                           "a Design, e.g. Design(r2=1, d4=1.5) or preset('fig4-C')")


def as_rows(value, name: str, width: int, what: str, single: bool = False) -> np.ndarray:
    """``value`` as a float array of shape ``(n, width)``; ``single`` also takes one row of shape ``(width,)``.

    Parameters
    ----------
    value : array_like
    name : str
        The argument's name, for the error.
    width : int
        Number of columns.
    what : str
        What one row holds, e.g. ``"(theta1, theta2, theta3)"``.
    single : bool
        Accept a single row (returned as shape ``(1, width)``).

    Raises
    ------
    InvalidParameter
        If ``value`` is not numeric or has another shape.
    """
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidParameter(name, type(value).__name__, f"an array of numbers of shape (n, {width}), one {what} "
                               "per row") from None
    if single and array.shape == (width,):
        array = array[None, :]
    if array.ndim != 2 or array.shape[1] != width:
        raise InvalidParameter(name, f"an array of shape {array.shape}",
                               f"shape (n, {width}), one {what} per row" + (f", or ({width},)" if single else ""))
    return array
