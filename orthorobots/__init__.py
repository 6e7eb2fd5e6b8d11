"""orthorobots: kinematic design of 3R orthogonal positioning manipulators.

The flow: :class:`Design` -> URDF (:mod:`orthorobots.urdf`) -> Pinocchio model (:mod:`orthorobots.model`) ->
positions and Jacobians (:mod:`orthorobots.kinematics`) -> IK (:mod:`orthorobots.ik`), half-section
(:mod:`orthorobots.section`) and singular curves (:mod:`orthorobots.singular`) -> squares
(:mod:`orthorobots.squares`) -> regular workspace and RDW (:mod:`orthorobots.rdw`) -> eta
(:mod:`orthorobots.analysis`) -> sweeps, figures and the meshcat scene.
"""

__version__ = "0.1.0"

from .design import PARAMETERS, PRESETS, Design, preset
from .exceptions import InvalidParameter, InvariantError, OrthorobotsError, UnknownPreset


def __getattr__(name: str):
    """Import the URDF writer (yourdfpy and trimesh: most of the import time), the kinematics and the analysis (numpy)
    only when they are asked for, so that ``orthorobots --help`` imports no numpy."""
    if name == "make_kinematics":
        from .kinematics import make_kinematics

        return make_kinematics
    if name in ("urdf_string", "write_urdf"):
        from . import urdf

        return getattr(urdf, name)
    if name in ("analyze", "certify"):
        from . import analysis, certificate

        return getattr(analysis if name == "analyze" else certificate, name)
    raise AttributeError(f"module 'orthorobots' has no attribute {name!r}")

__all__ = [
    "PARAMETERS",
    "PRESETS",
    "Design",
    "InvalidParameter",
    "InvariantError",
    "OrthorobotsError",
    "UnknownPreset",
    "__version__",
    "analyze",
    "certify",
    "make_kinematics",
    "preset",
    "urdf_string",
    "write_urdf",
]
