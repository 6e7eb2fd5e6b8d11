"""Pinocchio model of a design, built from its generated URDF."""

from __future__ import annotations

from dataclasses import dataclass

import pinocchio as pin

from orthorobots.exceptions import InvariantError
from orthorobots.robot.design import Design
from orthorobots.robot.urdf import JOINT_NAMES, TIP_FRAME, urdf_string

__all__ = ["RobotModel", "build_model"]


@dataclass(frozen=True)
class RobotModel:
    """A Pinocchio model with the ids the analysis needs.

    Attributes
    ----------
    design : Design
    urdf : str
        The URDF text the model was built from.
    model : pinocchio.Model
    tip_frame : int
        Id of the frame ``tip`` (the operation point P).
    """

    design: Design
    urdf: str
    model: pin.Model
    tip_frame: int

    def visual_model(self) -> pin.GeometryModel:
        """The URDF's primitive visuals as a Pinocchio geometry model (for meshcat)."""
        return pin.buildGeomFromUrdfString(self.model, self.urdf, pin.GeometryType.VISUAL)


def build_model(design: Design) -> RobotModel:
    """Build the Pinocchio model of ``design`` from :func:`orthorobots.robot.urdf.urdf_string`.

    The model has nq = nv = 3 and its configuration vector is ``(theta1, theta2, theta3)``.
    """
    xml = urdf_string(design)
    model = pin.buildModelFromXML(xml)
    names = [model.names[i] for i in range(1, model.njoints)]
    if tuple(names) != JOINT_NAMES or model.nq != 3:  # guards the generator
        raise InvariantError(f"the Pinocchio model of {design} has joints {names} and nq={model.nq}; "
                             f"a model of this package has joints {list(JOINT_NAMES)} and nq=3")
    return RobotModel(design=design, urdf=xml, model=model, tip_frame=model.getFrameId(TIP_FRAME))
