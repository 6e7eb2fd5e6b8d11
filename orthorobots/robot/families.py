"""The families of orthogonal 3R designs searched by the optimisers: which lengths are free, and their ratios.

Eta is scale invariant, so a design is its four ratios ``d2/d4, d3/d4, r2/d4, r3/d4`` with ``d4 = 1``.  A *family*
is the set of non-zero lengths, spelt as :attr:`orthorobots.robot.design.Design.family` spells it (``"r2,d4"``,
``"d3,d4,r3"``); the ratios of the other lengths are fixed at 0.  Every set of non-zero lengths with at least one
zero is listed except the two that are always singular (``d2 = d3 = r2 = 0``: ``"d4"`` and ``"r3,d4"``): thirteen
families.  The paper counts ten, from a tree in its reference [9] that our copy of the paper does not show, so the
thirteen here are the plain enumeration and contain the paper's ten whatever their tree merges.  The fourteenth,
``"general"``, has all four ratios free.

A family can also be selected by one of the paper's types (``B1``, ``C``, ``E``, ``G``, ``H``): the type's family,
with ``d3/d4 > 1`` for B1.

Examples
--------
>>> fam = family("H")
>>> fam.name, fam.free
('r2,r3,d4', ('r2', 'r3'))
>>> fam.design([2.0, 0.5]).as_dict()
{'d2': 0.0, 'd3': 0.0, 'r2': 2.0, 'r3': 0.5, 'd4': 1.0}
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass

import numpy as np

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PARAMETERS, WELL_CONNECTED_TYPES, Design

__all__ = ["DEFAULT_RATIO_RANGE", "FAMILIES", "FREE_LENGTHS", "TYPES", "Family", "family", "log_bounds",
           "select_families"]

#: The lengths whose ratio to d4 may be free.
FREE_LENGTHS = ("d2", "d3", "r2", "r3")
#: Default range of every free ratio (length / d4).
DEFAULT_RATIO_RANGE = (0.05, 5.0)
#: The paper's five types, by name: their family.
TYPES = {kind: ",".join(p for p in PARAMETERS if p in lengths) for lengths, kind in WELL_CONNECTED_TYPES.items()}
#: Smallest excess of d3/d4 over 1 searched for type B1 (B1 is open at d3 = d4).
_B1_GAP = 1e-6


@dataclass(frozen=True)
class Family:
    """A set of non-zero lengths, searched through the ratios of its free lengths to ``d4 = 1``.

    Attributes
    ----------
    name : str
        ``Design.family`` of its members, or ``"general"`` (no zero length).
    free : tuple of str
        The lengths with a free ratio, in the order of :data:`FREE_LENGTHS`.
    kind : str or None
        The paper's type when the family was selected as a type (bounds then enforce it: B1 has ``d3/d4 > 1``).
    """

    name: str
    free: tuple[str, ...]
    kind: str | None = None

    def __post_init__(self) -> None:
        if not self.free or any(f not in FREE_LENGTHS for f in self.free):
            raise InvalidParameter("free", self.free, f"a non-empty subset of {', '.join(FREE_LENGTHS)}")

    @property
    def dimension(self) -> int:
        """Number of free ratios."""
        return len(self.free)

    @property
    def label(self) -> str:
        """The name, with the type when the family was selected as one (``"d3,d4 (B1)"``)."""
        return self.name if self.kind is None else f"{self.name} ({self.kind})"

    def bounds(self, ratio_range: tuple[float, float] = DEFAULT_RATIO_RANGE) -> list[tuple[float, float]]:
        """Bounds of each free ratio: ``ratio_range``, narrowed to ``d3/d4 > 1`` for B1.

        Raises
        ------
        InvalidParameter
            When the range leaves nothing of the family (B1 with a range below 1).
        """
        lo, hi = ratio_range
        out = []
        for name in self.free:
            low = lo
            if self.kind == "B1" and name == "d3":
                low = max(lo, 1.0 + _B1_GAP)
                if low >= hi:
                    raise InvalidParameter("ratio_range", ratio_range, "a range reaching above 1 for type B1 "
                                           "(B1 needs d3 > d4)")
            out.append((low, hi))
        return out

    def design(self, ratios) -> Design:
        """The design with ``d4 = 1`` and the free lengths equal to ``ratios`` (in the order of ``free``)."""
        ratios = np.ravel(np.asarray(ratios, dtype=float))
        if len(ratios) != self.dimension:
            raise InvalidParameter("ratios", list(ratios), f"{self.dimension} numbers: {', '.join(self.free)}")
        if not np.all(np.isfinite(ratios)) or np.any(ratios <= 0):
            raise InvalidParameter("ratios", list(ratios), "finite ratios > 0 (a zero length is another family)")
        return Design(d4=1.0, **{name: float(v) for name, v in zip(self.free, ratios, strict=True)})

    def ratios(self, design: Design) -> tuple[float, ...]:
        """The free ratios of ``design`` (any scale); the design must belong to the family."""
        name = design.family or "general"
        if name != self.name:
            raise InvalidParameter("design", name, f"a design of the family {self.name}")
        return tuple(getattr(design, f) / design.d4 for f in self.free)


def _all_families() -> dict[str, Family]:
    out = {}
    for size in range(1, len(FREE_LENGTHS)):
        for free in itertools.combinations(FREE_LENGTHS, size):
            if set(free) <= {"r3"}:
                continue  # d2 = d3 = r2 = 0: always singular
            name = Design(d4=1.0, **dict.fromkeys(free, 1.0)).family
            out[name] = Family(name=name, free=free)
    out["general"] = Family(name="general", free=FREE_LENGTHS)
    return out


#: Every family searched by ``--family all``: thirteen with a zero length, then ``"general"``.
FAMILIES: dict[str, Family] = _all_families()


def family(name: str) -> Family:
    """The family called ``name``: a ``Design.family`` spelling (any order of the lengths), ``"general"``, or one
    of the paper's types ``B1, C, E, G, H``.

    Raises
    ------
    InvalidParameter
        Listing the names that exist.
    """
    text = str(name).strip()
    if text in TYPES:
        base = FAMILIES[TYPES[text]]
        return Family(name=base.name, free=base.free, kind=text)
    if text in FAMILIES:
        return FAMILIES[text]
    parts = {p.strip() for p in text.split(",") if p.strip()}
    if parts and parts <= set(PARAMETERS):
        canonical = ",".join(p for p in PARAMETERS if p in parts)
        if canonical in FAMILIES:
            return FAMILIES[canonical]
        if "d4" not in parts:
            raise InvalidParameter("family", name, "a set of non-zero lengths that includes d4 (d4 > 0 always)")
        if len(parts) == len(PARAMETERS):
            return FAMILIES["general"]
        raise InvalidParameter("family", name, "a family that is not always singular (d2, d3 or r2 non-zero)")
    raise InvalidParameter("family", name, "all, general, a type (" + ", ".join(TYPES) + ") or one of "
                           + "; ".join(n for n in FAMILIES if n != "general"))


def select_families(selector: str) -> list[Family]:
    """``"all"``: every family of :data:`FAMILIES`; ``"types"``: the paper's five types; else :func:`family`."""
    if selector == "all":
        return list(FAMILIES.values())
    if selector == "types":
        return [family(kind) for kind in TYPES]
    return [family(selector)]


def log_bounds(bounds: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The bounds in ``log10`` of the ratios (the optimisers search the ratios on a log scale)."""
    return [(math.log10(lo), math.log10(hi)) for lo, hi in bounds]
