"""The options of an analysis, checked once, and the one rule for an entry point given options and keywords.

:class:`AnalysisOptions` is the frozen, validated options object of :func:`~orthorobots.analysis.pipeline.analyze`;
the sweeps and the design searches build theirs (``SweepOptions``, ``SearchOptions``, ``TaskOptions``) the same way
and hand an :class:`AnalysisOptions` to every analysis they run.

:func:`merge_options` is how every entry point that takes both an ``options=`` object and keyword arguments reads
them: the keywords alone build the options; with an options object, a keyword that agrees with it is accepted and one
that disagrees is an error naming both (never silently dropped).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from orthorobots.analysis.posture import POSTURES
from orthorobots.analysis.rdw import METHODS
from orthorobots.analysis.section import DEFAULT_RESOLUTION, MAX_RESOLUTION, MIN_RESOLUTION
from orthorobots.engine import ENGINES
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.kinematics import BACKENDS, DEFAULT_BACKEND

__all__ = ["DEFAULT_KMIN", "DEFAULT_RESOLUTION", "DEFAULT_SCAN", "MAX_RESOLUTION", "MIN_RESOLUTION",
           "AnalysisOptions", "check_engine", "check_integer", "check_range", "merge_options"]

#: The paper's bound on ``k^-1`` inside the RDW.
DEFAULT_KMIN = 0.25
#: Scan steps across the regular square for the paper's Steps 4-5.
DEFAULT_SCAN = 100


def _is_int(value) -> bool:
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool)


def check_integer(name: str, value, low: int, high: int | None = None) -> int:
    """``value`` as an int when it is an integer (not a bool) from ``low`` to ``high``; else :class:`InvalidParameter`
    naming ``name``.

    Examples
    --------
    >>> check_integer("seed", np.int64(3), 0)
    3
    """
    if not (_is_int(value) and low <= value and (high is None or value <= high)):
        allowed = f"an integer from {low} to {high}" if high is not None else f"an integer >= {low}"
        raise InvalidParameter(name, value, allowed)
    return int(value)


def check_engine(value: str | None) -> str | None:
    """``value`` when it is None (the engine requested when the work starts) or an engine name of
    :mod:`orthorobots.engine`; else :class:`InvalidParameter` naming ``engine``."""
    if value is not None and value not in ENGINES:
        raise InvalidParameter("engine", value, f"one of {', '.join(ENGINES)} (or None)")
    return value


def check_range(name: str, value) -> tuple[float, float]:
    """``value`` as ``(lo, hi)`` floats when it is two finite numbers with ``0 < lo < hi``; else
    :class:`InvalidParameter` naming ``name``.

    Examples
    --------
    >>> check_range("range", [1, 5])
    (1.0, 5.0)
    """
    try:
        lo, hi = (float(v) for v in value)
    except (TypeError, ValueError):
        raise InvalidParameter(name, value, "LO:HI, two numbers with 0 < LO < HI") from None
    if not (math.isfinite(lo) and math.isfinite(hi) and 0 < lo < hi):
        raise InvalidParameter(name, f"{lo}:{hi}", "LO:HI with 0 < LO < HI")
    return lo, hi


def merge_options(options, cls: type, **given):
    """The options of an entry point from its ``options=`` argument and its keyword arguments.

    Parameters
    ----------
    options : cls or None
        The options object the caller passed, if any.
    cls : type
        The frozen options dataclass of the entry point.
    **given
        The entry point's keyword arguments that are fields of ``cls``; None means "not passed".

    Returns
    -------
    cls
        ``cls(**given)`` without ``options``; else ``options`` itself.

    Raises
    ------
    InvalidParameter
        ``options`` is not a ``cls``; or a keyword was passed that disagrees with ``options`` (the message names the
        keyword and ``options``); or a keyword is outside what ``cls`` allows.

    Examples
    --------
    >>> merge_options(None, AnalysisOptions, kmin=0.5).kmin
    0.5
    >>> merge_options(AnalysisOptions(kmin=0.5), AnalysisOptions, kmin=0.5, resolution=None).kmin
    0.5
    >>> merge_options(AnalysisOptions(), AnalysisOptions, kmin=0.5)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    orthorobots.exceptions.InvalidParameter: kmin=0.5 is not allowed: ...
    """
    given = {name: value for name, value in given.items() if value is not None}
    if options is None:
        return cls(**given)
    if not isinstance(options, cls):
        raise InvalidParameter("options", options, f"a {cls.__name__} (or None)")
    merged = dataclasses.replace(options, **given)  # checks the keywords and normalises them like the options
    for name, value in given.items():
        if getattr(merged, name) != getattr(options, name):
            raise InvalidParameter(name, value, f"the value in options= ({cls.__name__}.{name} = "
                                   f"{getattr(options, name)!r}): pass {name}= or options=, not both with different "
                                   "values")
    return options


@dataclass(frozen=True)
class AnalysisOptions:
    """The options of :func:`~orthorobots.analysis.pipeline.analyze`, checked once.

    Parameters
    ----------
    kmin : float
        Bound on ``k^-1`` inside the RDW, ``0 < kmin < 1`` (the paper uses 0.25).
    method : {"global", "paper"}
        Square search (see :mod:`orthorobots.analysis.rdw`).
    resolution : int
        Grid steps across the reach of the half-section, 16 to 4096.
    backend : {"closed-form", "pinocchio"}
        Source of the Jacobians of a DH design (default the closed form,
        :data:`~orthorobots.robot.kinematics.DEFAULT_BACKEND`; a robot chain always uses its own, from Pinocchio).
    scan : int
        Scan steps across the regular square for the paper's Steps 4-5, 4 to 2000.
    posture : {"any", "fixed"}
        Rule of the RDW: some IK solution with ``k^-1 > kmin`` at every point (``"any"``, the paper's), or one IK
        branch over the whole square (``"fixed"``, see :mod:`orthorobots.analysis.posture`; global method only).
    both_postures : bool
        Also compute the RDW under the other rule (``Analysis.rdw_other``).

    Raises
    ------
    InvalidParameter
        Naming the first option outside what is allowed.
    """

    kmin: float = DEFAULT_KMIN
    method: str = "global"
    resolution: int = DEFAULT_RESOLUTION
    backend: str = DEFAULT_BACKEND
    scan: int = DEFAULT_SCAN
    posture: str = "any"
    both_postures: bool = False

    def __post_init__(self) -> None:
        kmin = self.kmin
        if not (isinstance(kmin, (int, float, np.floating)) and not isinstance(kmin, bool)
                and math.isfinite(kmin) and 0.0 < kmin < 1.0):
            raise InvalidParameter("kmin", kmin, "a number with 0 < kmin < 1")
        if self.method not in METHODS:
            raise InvalidParameter("method", self.method, f"one of {', '.join(METHODS)}")
        check_integer("resolution", self.resolution, MIN_RESOLUTION, MAX_RESOLUTION)
        if self.backend not in BACKENDS:
            raise InvalidParameter("backend", self.backend, f"one of {', '.join(BACKENDS)}")
        check_integer("scan", self.scan, 4, 2000)
        if self.posture not in POSTURES:
            raise InvalidParameter("posture", self.posture, f"one of {', '.join(POSTURES)}")
        if self.posture == "fixed" and self.method != "global":
            raise InvalidParameter("posture", self.posture, "any with the paper's method (its Steps 4-5 use the "
                                   "paper's rule); use the global method for a fixed posture")
        object.__setattr__(self, "kmin", float(kmin))
        object.__setattr__(self, "resolution", int(self.resolution))
        object.__setattr__(self, "scan", int(self.scan))
