"""orthorobots: kinematic design of 3R orthogonal positioning manipulators.

The subpackages are the stages of the pipeline, each importing only those below it (the import-linter contract in
``pyproject.toml``):

- :mod:`orthorobots.robot`: a :class:`Design`'s DH lengths -> URDF -> Pinocchio model -> positions, Jacobians,
  conditioning and all IK solutions;
- :mod:`orthorobots.analysis`: the half-section, singular curves, squares, regular workspace, RDW and eta of one
  chain (:func:`analyze`);
- :mod:`orthorobots.proof`: interval-arithmetic proofs of the squares (:func:`certify`);
- :mod:`orthorobots.search` and :mod:`orthorobots.sweep`: many analyses (design searches, parameter-space sweeps);
- :mod:`orthorobots.figures` and :mod:`orthorobots.scene`: matplotlib figures and the meshcat scene;
- :mod:`orthorobots.cli`: the command line.

The names below are the front door.  Everything but the design and the exceptions is imported when first used, so
``import orthorobots`` stays cheap (no numpy, Pinocchio or matplotlib until they are needed).
"""

__version__ = "0.1.0"

import importlib as _importlib

from orthorobots.exceptions import InvalidParameter, InvariantError, OrthorobotsError, UnknownPreset
from orthorobots.robot.design import PARAMETERS, PRESETS, Design, preset

#: The lazily imported names of the front door, and the module that defines each.
_LAZY = {
    "AnalysisOptions": "orthorobots.analysis.pipeline",
    "analyze": "orthorobots.analysis.pipeline",
    "certify": "orthorobots.proof.certificate",
    "inverse_kinematics": "orthorobots.robot.ik",
    "make_kinematics": "orthorobots.robot.kinematics",
    "run_sweep": "orthorobots.sweep.run",
    "urdf_string": "orthorobots.robot.urdf",
    "write_urdf": "orthorobots.robot.urdf",
}


def __getattr__(name: str):
    """Import a front-door name from its module when it is first asked for (see ``_LAZY``)."""
    if name in _LAZY:
        value = getattr(_importlib.import_module(_LAZY[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'orthorobots' has no attribute {name!r}")


def __dir__() -> list[str]:
    """What ``dir(orthorobots)`` and IDEs list: the front door and the subpackages, lazy names included."""
    return sorted({*globals(), *_LAZY})


__all__ = [
    "PARAMETERS",
    "PRESETS",
    "AnalysisOptions",
    "Design",
    "InvalidParameter",
    "InvariantError",
    "OrthorobotsError",
    "UnknownPreset",
    "__version__",
    "analyze",
    "certify",
    "inverse_kinematics",
    "make_kinematics",
    "preset",
    "run_sweep",
    "urdf_string",
    "write_urdf",
]
