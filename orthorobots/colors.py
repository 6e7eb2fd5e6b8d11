"""Named colours shared by the figures (matplotlib) and the 3D scene (meshcat): one scheme, one place.

Every colour is an RGB triple of floats in ``[0, 1]``; :func:`to_hex` gives ``"#rrggbb"`` for matplotlib and
:func:`to_int` gives ``0xRRGGBB`` for meshcat materials.
"""

from __future__ import annotations

__all__ = [
    "AXIS",
    "BASE",
    "FOUR_SOLUTIONS",
    "GRID",
    "KINV_LEVEL",
    "LINK",
    "M0",
    "NO_RDW",
    "OPTIMUM",
    "PROOF_REFUTED",
    "PROOF_UNDECIDED",
    "RDW",
    "RDW_EDGE",
    "REGULAR",
    "SECTION_PLANE",
    "SINGULAR",
    "TASK",
    "TIP",
    "TWO_SOLUTIONS",
    "WORKSPACE",
    "WORKSPACE_EDGE",
    "to_hex",
    "to_int",
]

#: The robot's links (URDF material ``link``).
LINK = (0.95, 0.55, 0.10)
#: The robot's joint axes (URDF material ``axis``).
AXIS = (0.15, 0.30, 0.80)
#: The operation point P (URDF material ``tip``).
TIP = (0.85, 0.10, 0.10)
#: The robot's pedestal (URDF material ``base``).
BASE = (0.35, 0.35, 0.35)
#: The workspace envelope (3D) and its boundary (2D).
WORKSPACE = (0.55, 0.65, 0.80)
#: The regular workspace: the largest singularity-free square and its revolved ring.
REGULAR = (0.55, 0.35, 0.90)
#: The regular dextrous workspace (RDW): its square and its revolved ring.
RDW = (0.10, 0.75, 0.25)
#: Singular curves.
SINGULAR = (0.84, 0.15, 0.16)
#: The level curve ``k^-1 = kmin`` and the iso-``k^-1`` lines.
KINV_LEVEL = (0.12, 0.47, 0.71)
#: Shades of the half-section by number of IK solutions.
TWO_SOLUTIONS = (0.89, 0.89, 0.89)
FOUR_SOLUTIONS = (0.77, 0.77, 0.77)
#: A designer's task region (``orthorobots design``): its rectangle and its revolved ring.
TASK = (0.98, 0.74, 0.05)
#: The paper's initial centre M0 (Step 1).
M0 = (1.0, 0.50, 0.05)
#: Parameter-space maps: designs without any RDW (eta = 0).
NO_RDW = (0.80, 0.78, 0.76)
#: Parameter-space maps: the optimiser's best design.
OPTIMUM = (1.0, 0.50, 0.05)
#: Parameter-space maps of a proved sweep: points whose proof is refuted (a witness found) or undecided.
PROOF_REFUTED = (0.84, 0.15, 0.16)
PROOF_UNDECIDED = (1.0, 1.0, 1.0)


# Added for the 3D scene; the colours above are the figures' too.
#: The RDW square's outline in the plane of the motion, the path the tip traces (a darker RDW green).
RDW_EDGE = (0.00, 0.35, 0.10)
#: The workspace boundary's outline in the plane of the motion (a darker WORKSPACE).
WORKSPACE_EDGE = (0.25, 0.35, 0.55)
#: The plane of the motion (the section plane), drawn translucent.
SECTION_PLANE = (0.80, 0.83, 0.90)
#: The floor grid in length units.
GRID = (0.55, 0.57, 0.62)


def to_hex(rgb) -> str:
    """``"#rrggbb"`` of an RGB triple of floats in [0, 1] (values outside are clipped)."""
    return "#{:02x}{:02x}{:02x}".format(*(round(255 * min(max(float(c), 0.0), 1.0)) for c in rgb[:3]))


def to_int(rgb) -> int:
    """``0xRRGGBB`` of an RGB triple of floats in [0, 1], as meshcat materials take it.

    Examples
    --------
    >>> hex(to_int((1.0, 0.5, 0.0)))
    '0xff8000'
    """
    return int(to_hex(rgb)[1:], 16)

