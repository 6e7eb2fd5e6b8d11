"""The state of the studio's page: one design and the analysis options, checked once, to and from a URL query.

The page keeps its whole state in the URL (``?family=C&r2=4&d4=4&kmin=0.25...``), so that a reload or a shared link
brings the same design back; the server rebuilds a :class:`StudioState` from every request's query.  A family
(one of the paper's types, or ``general``) fixes which lengths are free: the others are 0.
"""

from __future__ import annotations

import math
import shlex
from dataclasses import dataclass, replace

from orthorobots.analysis.pipeline import DEFAULT_KMIN, DEFAULT_RESOLUTION, AnalysisOptions
from orthorobots.analysis.posture import POSTURES
from orthorobots.analysis.rdw import METHODS
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PARAMETERS, PRESETS, Design
from orthorobots.robot.families import TYPES

__all__ = ["BACKEND", "FAMILIES", "RESOLUTIONS", "StudioState", "free_lengths"]

#: The families the page offers: the paper's five types, then ``general`` (every length free).
FAMILIES = (*TYPES, "general")
#: Resolutions the page offers (grid steps across the reach); any from 16 to 256 is accepted.
RESOLUTIONS = (32, 48, 64, 96, 128)
#: Largest resolution a page may ask for (a slider follows only fast analyses).
MAX_RESOLUTION = 256
#: Source of the Jacobians (identical to Pinocchio's to 1e-10, and faster).
BACKEND = "closed-form"


def free_lengths(family: str) -> tuple[str, ...]:
    """The lengths a family leaves free, in the order of :data:`orthorobots.robot.design.PARAMETERS`."""
    if family == "general":
        return PARAMETERS
    if family not in TYPES:
        raise InvalidParameter("family", family, f"one of {', '.join(FAMILIES)}")
    return tuple(p for p in PARAMETERS if p in TYPES[family].split(","))


def _number(name: str, text) -> float:
    try:
        value = float(text)
    except (TypeError, ValueError):
        raise InvalidParameter(name, text, "a number") from None
    if not math.isfinite(value):
        raise InvalidParameter(name, text, "a finite number")
    return value


def _family_of(design: Design) -> str:
    return design.type if design.type is not None else "general"


@dataclass(frozen=True)
class StudioState:
    """What the page shows: the design's family and lengths, the RDW's options and the preset it came from.

    Parameters
    ----------
    family : str
        One of :data:`FAMILIES`; the lengths it does not leave free are set to 0.
    lengths : dict of str to float
        The five DH lengths (missing ones are 0).  They are not checked here: :meth:`design` builds the
        :class:`~orthorobots.robot.design.Design`, whose refusal the page shows.
    kmin, method, posture, resolution
        As :class:`~orthorobots.analysis.pipeline.AnalysisOptions` (resolution 16 to :data:`MAX_RESOLUTION`).
    preset : str or None
        The preset the lengths came from (kept while they are unchanged).

    Examples
    --------
    >>> state = StudioState.from_query({"preset": "fig12-C"})
    >>> state.family, state.lengths["r2"], state.query()
    ('C', 4.0, 'family=C&r2=4&d4=4&kmin=0.25&method=global&posture=any&resolution=64&preset=fig12-C')
    """

    family: str
    lengths: dict
    kmin: float = DEFAULT_KMIN
    method: str = "global"
    posture: str = "any"
    resolution: int = DEFAULT_RESOLUTION
    preset: str | None = None

    def __post_init__(self) -> None:
        free = free_lengths(self.family)
        lengths = {p: (float(self.lengths.get(p, 0.0)) if p in free else 0.0) for p in PARAMETERS}
        object.__setattr__(self, "lengths", lengths)
        self.options()  # checks kmin, method, posture
        if not (isinstance(self.resolution, int) and 16 <= self.resolution <= MAX_RESOLUTION):
            raise InvalidParameter("resolution", self.resolution, f"an integer from 16 to {MAX_RESOLUTION}")
        if self.preset is not None:
            if self.preset not in PRESETS:
                raise InvalidParameter("preset", self.preset, f"one of {', '.join(PRESETS)}")
            if PRESETS[self.preset].as_dict() != lengths:  # edited since: no longer the preset
                object.__setattr__(self, "preset", None)

    @classmethod
    def from_query(cls, query: dict) -> StudioState:
        """The state of a URL query (a dict of str to str; unknown keys are refused, missing ones take their
        defaults; ``preset`` alone selects a preset's design)."""
        known = {"family", *PARAMETERS, "kmin", "method", "posture", "resolution", "preset", "field"}
        unknown = sorted(set(query) - known)
        if unknown:
            raise InvalidParameter(unknown[0], query[unknown[0]], f"one of the page's keys {', '.join(sorted(known))}")
        preset = query.get("preset") or None
        if preset is not None and preset not in PRESETS:
            raise InvalidParameter("preset", preset, f"one of {', '.join(PRESETS)}")
        lengths = {p: _number(p, query[p]) for p in PARAMETERS if query.get(p) not in (None, "")}
        if preset is not None and not lengths:
            lengths = PRESETS[preset].as_dict()
        elif not lengths:
            lengths = PRESETS["fig12-C"].as_dict()
            preset = "fig12-C"
        family = query.get("family") or (_family_of(Design(**lengths)) if "d4" in lengths and lengths["d4"] > 0
                                         else "general")
        resolution = query.get("resolution", DEFAULT_RESOLUTION)
        try:
            resolution = int(resolution)
        except (TypeError, ValueError):
            raise InvalidParameter("resolution", resolution, f"an integer from 16 to {MAX_RESOLUTION}") from None
        return cls(family=family, lengths=lengths, kmin=_number("kmin", query.get("kmin", DEFAULT_KMIN)),
                   method=query.get("method", "global"), posture=query.get("posture", "any"), resolution=resolution,
                   preset=preset)

    @classmethod
    def from_design(cls, design: Design, preset: str | None = None, **options) -> StudioState:
        """The state of a design (family: its type, else ``general``)."""
        return cls(family=_family_of(design), lengths=design.as_dict(), preset=preset, **options)

    def query(self) -> str:
        """The URL query of this state (the free lengths only, shortest float text)."""
        parts = [f"family={self.family}"]
        parts += [f"{p}={self.lengths[p]:.17g}" for p in free_lengths(self.family)]
        parts += [f"kmin={self.kmin:.17g}", f"method={self.method}", f"posture={self.posture}",
                  f"resolution={self.resolution}"]
        if self.preset is not None:
            parts.append(f"preset={self.preset}")
        return "&".join(parts)

    def design(self) -> Design:
        """The design; raises the :class:`~orthorobots.exceptions.InvalidParameter` that a refused design raises."""
        return Design(**self.lengths)

    def options(self) -> AnalysisOptions:
        """The analysis options (the studio always uses the closed-form Jacobians, :data:`BACKEND`)."""
        if self.method not in METHODS:
            raise InvalidParameter("method", self.method, f"one of {', '.join(METHODS)}")
        if self.posture not in POSTURES:
            raise InvalidParameter("posture", self.posture, f"one of {', '.join(POSTURES)}")
        return AnalysisOptions(kmin=self.kmin, method=self.method, resolution=self.resolution, backend=BACKEND,
                               posture=self.posture)

    def with_lengths(self, **lengths: float) -> StudioState:
        """The same state with some lengths changed."""
        return replace(self, lengths={**self.lengths, **lengths})

    def cli(self) -> str:
        """The ``orthorobots analyze`` command that computes the same numbers."""
        args = ["orthorobots", "analyze"]
        if self.preset is not None:
            args += ["--preset", self.preset]
        else:
            for p in PARAMETERS:
                if self.lengths[p]:
                    args += [f"--{p}", f"{self.lengths[p]:.17g}"]
        args += ["--kmin", f"{self.kmin:.17g}", "--method", self.method, "--posture", self.posture,
                 "--resolution", str(self.resolution), "--backend", BACKEND]
        return shlex.join(args)
