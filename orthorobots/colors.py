"""Named colours shared by the figures (matplotlib) and the 3D scene (meshcat): one scheme, one place.

One meaning per colour. The hues carry what is computed (singular curves, the level ``k^-1 = kmin``, the two squares,
the task, the optimiser's design); the robot is orange and grey, the marks of the paper's construction (segment AB,
M0, the tip) are black, the regions of IK solutions are greys. The hues are chosen to stay apart under the three
common colour-vision deficiencies: the test suite simulates deuteranopia, protanopia and tritanopia (colorspacious,
severity 100) and checks that every pair that must be told apart (:data:`DISTINCT`) is more than
:data:`MIN_DISTANCE` apart in CAM02-UCS.

Every colour is an RGB triple of floats in ``[0, 1]``; :func:`to_hex` gives ``"#rrggbb"`` for matplotlib and
:func:`to_int` gives ``0xRRGGBB`` for meshcat materials.
"""

from __future__ import annotations

__all__ = [
    "AXIS",
    "BASE",
    "DISTINCT",
    "FOUR_SOLUTIONS",
    "GRID",
    "KINV_LEVEL",
    "LINK",
    "M0",
    "MARK",
    "MIN_DISTANCE",
    "NO_RDW",
    "OPTIMUM",
    "PROOF_REFUTED",
    "PROOF_UNDECIDED",
    "RDW",
    "RDW_EDGE",
    "REGULAR",
    "REGULAR_EDGE",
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

#: The marks of the paper's construction and of annotations: segment AB, points A and B, M0, the tip.
MARK = (0.0, 0.0, 0.0)

# -- the robot (URDF materials of the same names) -------------------------------------------------------------------
#: The robot's links (URDF material ``link``).
LINK = (0.95, 0.55, 0.10)
#: The robot's joint axes (URDF material ``axis``).
AXIS = (0.30, 0.30, 0.30)
#: The operation point P (URDF material ``tip``), a mark.
TIP = MARK
#: The robot's pedestal (URDF material ``base``).
BASE = (0.55, 0.55, 0.55)

# -- what is computed -----------------------------------------------------------------------------------------------
#: Singular curves (``det J = 0``), the workspace boundary among them.
SINGULAR = (0.70, 0.08, 0.12)
#: The level curve ``k^-1 = kmin`` and the iso-``k^-1`` lines.
KINV_LEVEL = (0.08, 0.27, 0.50)
#: The regular workspace: the largest singularity-free square and its revolved ring.
REGULAR = (0.55, 0.33, 0.80)
#: The regular square's outline and its centre M (a darker REGULAR).
REGULAR_EDGE = (0.36, 0.18, 0.56)
#: The regular dextrous workspace (RDW): its square and its revolved ring.
RDW = (0.08, 0.58, 0.36)
#: The RDW square's outline, its centre M_RDW, and in 3D the path the tip traces (a darker RDW green).
RDW_EDGE = (0.00, 0.35, 0.10)
#: A designer's task region (``orthorobots design``): its rectangle and its revolved ring (amber).
TASK = (1.0, 0.82, 0.12)
#: Parameter-space maps: the optimiser's best design.
OPTIMUM = (0.59, 0.82, 0.97)

# -- marks and grounds ----------------------------------------------------------------------------------------------
#: The paper's initial centre M0 (Step 1), a mark.
M0 = MARK
#: Shades of the half-section by number of IK solutions.
TWO_SOLUTIONS = (0.89, 0.89, 0.89)
FOUR_SOLUTIONS = (0.77, 0.77, 0.77)
#: Parameter-space maps: designs without any RDW (eta = 0).
NO_RDW = (0.80, 0.78, 0.76)
#: Parameter-space maps of a proved sweep: points whose proof is refuted (a witness found) or undecided.
PROOF_REFUTED = (0.84, 0.15, 0.16)
PROOF_UNDECIDED = (1.0, 1.0, 1.0)

# -- the 3D scene ---------------------------------------------------------------------------------------------------
#: The workspace envelope (3D).
WORKSPACE = (0.55, 0.65, 0.80)
#: The workspace boundary's outline in the plane of the motion (a darker WORKSPACE).
WORKSPACE_EDGE = (0.25, 0.35, 0.55)
#: The plane of the motion (the section plane), drawn translucent.
SECTION_PLANE = (0.80, 0.83, 0.90)
#: The floor grid in length units.
GRID = (0.55, 0.57, 0.62)

#: The hues that carry a meaning: every pair of them must be told apart.
_HUES = ("SINGULAR", "KINV_LEVEL", "REGULAR", "RDW", "TASK", "OPTIMUM", "LINK")
#: Pairs of colours (by name) that one figure or scene shows together and a reader must tell apart: the hues with
#: each other, the section's hues with the greys of the regions they are drawn on, the 3D scene's with the envelope,
#: and the optimiser's star with the maps' no-RDW colour.
DISTINCT = tuple(
    [(a, b) for i, a in enumerate(_HUES) for b in _HUES[i + 1:]]
    + [(a, b) for a in _HUES[:5] for b in ("FOUR_SOLUTIONS", "TWO_SOLUTIONS")]
    + [(a, "WORKSPACE") for a in ("SINGULAR", "REGULAR", "RDW", "TASK", "LINK")]
    + [("OPTIMUM", "NO_RDW")]
)
#: Least CAM02-UCS distance of every :data:`DISTINCT` pair, with normal vision and under each simulated deficiency.
MIN_DISTANCE = 15.0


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
