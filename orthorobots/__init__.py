"""orthorobots: kinematic design of 3R orthogonal positioning manipulators.

The flow: :class:`Design` -> URDF (:mod:`orthorobots.robot.urdf`) -> Pinocchio model (:mod:`orthorobots.robot.model`) ->
positions and Jacobians (:mod:`orthorobots.robot.kinematics`) -> IK (:mod:`orthorobots.robot.ik`), half-section
(:mod:`orthorobots.analysis.section`) and singular curves (:mod:`orthorobots.analysis.singular`) -> squares
(:mod:`orthorobots.analysis.squares`) -> regular workspace and RDW (:mod:`orthorobots.analysis.rdw`) -> eta
(:mod:`orthorobots.analysis.pipeline`) -> sweeps, figures and the meshcat scene.
"""

__version__ = "0.1.0"

from orthorobots.exceptions import InvalidParameter, InvariantError, OrthorobotsError, UnknownPreset
from orthorobots.robot.design import PARAMETERS, PRESETS, Design, preset


def __getattr__(name: str):
    """Import the URDF writer (yourdfpy and trimesh: most of the import time), the kinematics and the analysis (numpy)
    only when they are asked for, so that ``orthorobots --help`` imports no numpy."""
    if name == "make_kinematics":
        from orthorobots.robot.kinematics import make_kinematics

        return make_kinematics
    if name in ("urdf_string", "write_urdf"):
        from orthorobots.robot import urdf

        return getattr(urdf, name)
    if name in ("analyze", "certify"):
        from orthorobots.analysis import pipeline as analysis
        from orthorobots.proof import certificate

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
