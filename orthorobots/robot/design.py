"""The design of a 3R orthogonal manipulator: five DH lengths, their family and type, and the paper's presets.

Convention: modified Denavit-Hartenberg (Khalil-Kleinfinger), as in Zein, Wenger and Chablat.
Frame j relative to frame j-1 is ``Rot_x(alpha_j) Trans_x(d_j) Rot_z(theta_j) Trans_z(r_j)``.

======  =========  ======  ======
joint   alpha      d       r
======  =========  ======  ======
1       0          0       0
2       -90 deg    d2      r2
3       +90 deg    d3      r3
tip     0          d4      0
======  =========  ======  ======
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

from orthorobots.exceptions import InvalidParameter, UnknownPreset

__all__ = [
    "DH_ALPHAS",
    "LENGTH_RANGE",
    "MIN_LENGTH_RATIO",
    "PARAMETERS",
    "PRESETS",
    "WELL_CONNECTED_TYPES",
    "Design",
    "preset",
]

#: The five DH lengths, in the order used everywhere (arrays, files, CLI).
PARAMETERS = ("d2", "d3", "r2", "r3", "d4")

#: Smallest and largest non-zero length: every computation runs on lengths divided by their sum, so the lengths
#: themselves may be of any unit, from 1e-200 to 1e200.
LENGTH_RANGE = (1e-200, 1e200)
#: Smallest ratio of a non-zero length to the largest one (smaller lengths are zeros in all but name and make the
#: kinematics numerically degenerate).
MIN_LENGTH_RATIO = 1e-12

#: Twist angles of joints 1, 2, 3 in radians.
DH_ALPHAS = (0.0, -math.pi / 2, math.pi / 2)

#: The paper's five types with a well-connected workspace, by the set of their non-zero lengths.
WELL_CONNECTED_TYPES = {
    frozenset({"d3", "d4"}): "B1",  # and d3 > d4
    frozenset({"r2", "d4"}): "C",
    frozenset({"d2", "d4"}): "E",
    frozenset({"d3", "d4", "r3"}): "G",
    frozenset({"r2", "d4", "r3"}): "H",
}


@dataclass(frozen=True)
class Design:
    """The five lengths of a 3R orthogonal manipulator.

    Parameters
    ----------
    d4 : float
        Offset of the tip along the x axis of frame 3; must be > 0 (with d4 = 0 the robot is always singular).
    d2, d3, r2, r3 : float, optional
        The other DH lengths, >= 0, default 0.

    Raises
    ------
    InvalidParameter
        When a length is not a finite real number (text and booleans are refused), is negative, or ``d4`` is not
        positive; when a non-zero length is outside :data:`LENGTH_RANGE` or below :data:`MIN_LENGTH_RATIO` times the
        largest length.

    Examples
    --------
    >>> d = Design(r2=1, d4=1.5)
    >>> d.family, d.type
    ('r2,d4', 'C')
    """

    d4: float
    d2: float = 0.0
    d3: float = 0.0
    r2: float = 0.0
    r3: float = 0.0

    def __post_init__(self) -> None:
        for name in PARAMETERS:
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real):  # no text, no True/False
                raise InvalidParameter(name, value, "a finite number of length units (an int or a float, not "
                                       f"{type(value).__name__})")
            number = float(value)
            if not math.isfinite(number):
                raise InvalidParameter(name, value, "a finite number of length units")
            if name == "d4":
                if number <= 0:
                    raise InvalidParameter(name, value, "d4 > 0 (with d4 = 0 the manipulator is always singular)")
            elif number < 0:
                raise InvalidParameter(name, value, f"{name} >= 0 (a length)")
            if number != 0 and not LENGTH_RANGE[0] <= number <= LENGTH_RANGE[1]:
                raise InvalidParameter(name, value, f"0 or a length from {LENGTH_RANGE[0]:g} to {LENGTH_RANGE[1]:g} "
                                       "(lengths are in any unit; only their ratios matter)")
            object.__setattr__(self, name, number + 0.0)  # +0.0 turns -0.0 into 0.0
        largest = max(self.as_tuple())
        for name in PARAMETERS:
            value = getattr(self, name)
            if 0 < value < MIN_LENGTH_RATIO * largest:
                raise InvalidParameter(name, value, f"0 or at least {MIN_LENGTH_RATIO:g} times the largest length "
                                       f"({largest:g}): a smaller length is a zero in all but name")

    # -- views -----------------------------------------------------------------------------------------------------
    def as_dict(self) -> dict[str, float]:
        """The five lengths as a dict in the order of :data:`PARAMETERS`."""
        return {name: getattr(self, name) for name in PARAMETERS}

    def as_tuple(self) -> tuple[float, float, float, float, float]:
        """``(d2, d3, r2, r3, d4)``."""
        return self.d2, self.d3, self.r2, self.r3, self.d4

    @classmethod
    def from_dict(cls, values: dict[str, float]) -> Design:
        """Build a design from a mapping with some of the keys of :data:`PARAMETERS`; unknown keys are an error."""
        unknown = set(values) - set(PARAMETERS)
        if unknown:
            name = sorted(unknown)[0]
            raise InvalidParameter(name, values[name], f"one of the DH lengths {', '.join(PARAMETERS)}")
        if "d4" not in values:
            raise InvalidParameter("d4", None, "d4 is required and must be > 0")
        return cls(**values)

    def scaled(self, factor: float) -> Design:
        """The same design with every length multiplied by ``factor`` (> 0)."""
        if not (math.isfinite(factor) and factor > 0):
            raise InvalidParameter("factor", factor, "a finite number > 0")
        return Design(**{k: v * factor for k, v in self.as_dict().items()})

    def dh_table(self) -> list[tuple[float, float, float]]:
        """Rows ``(alpha_j, d_j, r_j)`` for joints 1, 2, 3 and the fixed tip (alpha in radians)."""
        return [
            (DH_ALPHAS[0], 0.0, 0.0),
            (DH_ALPHAS[1], self.d2, self.r2),
            (DH_ALPHAS[2], self.d3, self.r3),
            (0.0, self.d4, 0.0),
        ]

    @property
    def length_scale(self) -> float:
        """Sum of the five lengths: a reach-sized scale for tolerances."""
        return self.d2 + self.d3 + self.r2 + self.r3 + self.d4

    # -- classification --------------------------------------------------------------------------------------------
    @property
    def nonzero(self) -> frozenset[str]:
        """Names of the lengths that are not zero."""
        return frozenset(name for name in PARAMETERS if getattr(self, name) != 0.0)

    @property
    def family(self) -> str | None:
        """The family with geometric simplifications: the non-zero lengths, e.g. ``'d3,d4,r3'``.

        ``None`` when no length is zero (a general orthogonal manipulator, outside the paper's families).
        """
        if len(self.nonzero) == len(PARAMETERS):
            return None
        return ",".join(name for name in PARAMETERS if name in self.nonzero)

    @property
    def always_singular(self) -> bool:
        """True when det J vanishes identically (d2 = d3 = r2 = 0, whatever r3)."""
        return self.d2 == 0.0 and self.d3 == 0.0 and self.r2 == 0.0

    @property
    def type(self) -> str | None:
        """One of the paper's well-connected types ``'B1'``, ``'C'``, ``'E'``, ``'G'``, ``'H'``, else ``None``.

        B1 needs d3 > d4; a design of the (d3, d4) family with d3 <= d4 is not B1 and gets ``None``.
        """
        kind = WELL_CONNECTED_TYPES.get(self.nonzero)
        if kind == "B1" and not self.d3 > self.d4:
            return None
        return kind

    def describe_type(self) -> str:
        """One plain sentence on what the classification knows about this design."""
        if self.type is not None:
            return f"type {self.type} (well-connected workspace)"
        if self.family is None:
            return "a general orthogonal manipulator (no zero length): none of the paper's families"
        if self.always_singular:
            return f"family {self.family}: always singular (d2 = d3 = r2 = 0), none of the five types"
        if self.nonzero == frozenset({"d3", "d4"}):
            return f"family {self.family} with d3 <= d4: not type B1 (B1 needs d3 > d4), none of the five types"
        return f"family {self.family}: none of the five well-connected types B1, C, E, G, H"


#: The paper's designs, by exact name.
PRESETS: dict[str, Design] = {
    "fig4-C": Design(r2=1.0, d4=1.5),
    "fig12-B1": Design(d3=4.0, d4=2.2),
    "fig12-C": Design(r2=4.0, d4=4.0),
    "fig12-E": Design(d2=4.0, d4=4.0),
    "fig12-G": Design(d3=4.0, d4=2.5, r3=1.0),
    "fig12-H": Design(r2=4.0, d4=4.0, r3=1.0),
}


def preset(name: str) -> Design:
    """The preset design called ``name`` (see :data:`PRESETS`).

    Raises
    ------
    UnknownPreset
        With the list of existing names.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise UnknownPreset(name, list(PRESETS)) from None
