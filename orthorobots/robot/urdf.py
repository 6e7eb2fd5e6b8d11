"""URDF of a design, built with yourdfpy's object model.

The robot has three revolute joints ``joint1..3`` whose angles are the DH angles theta1..3 (zero offset), a fixed joint
to a link ``tip`` at the operation point P, and primitive visuals: a cylinder along every non-zero DH length, a short
thick cylinder along every joint axis and a sphere at the tip.

Joint limits: the paper's joints are unlimited. URDF ``continuous`` joints would make Pinocchio use two configuration
variables per joint (nq = 6), so the joints are ``revolute`` with limits ``[-2 pi, 2 pi]``: every angle in
``[-pi, pi]`` fits with a full turn to spare in each direction, so no configuration of the analysis is ever cut off.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import yourdfpy
from lxml import etree

from orthorobots import colors
from orthorobots._paths import check_output_path
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot._checks import as_design
from orthorobots.robot.design import Design

__all__ = ["JOINT_LIMIT", "JOINT_NAMES", "LINK_COLORS", "TIP_FRAME", "check_robot_name", "urdf_robot", "urdf_string",
           "write_urdf"]

_NAME = re.compile(r"[A-Za-z0-9_.\-]+")
#: Names of the three actuated joints, base to tip.
JOINT_NAMES = ("joint1", "joint2", "joint3")
#: Name of the link (and Pinocchio frame) at the operation point P.
TIP_FRAME = "tip"
#: The joint limit used for "unlimited" joints (radians), see the module notes.
JOINT_LIMIT = 2.0 * math.pi
#: RGBA colours of the visuals, by role: :mod:`orthorobots.colors` ``LINK``, ``AXIS``, ``TIP`` and ``BASE``. The scene
#: test looks for LINK_COLORS["link"] in screenshots.
LINK_COLORS = {role: (*(float(c) for c in getattr(colors, role.upper())), 1.0)
               for role in ("link", "axis", "tip", "base")}


def _origin(xyz=(0.0, 0.0, 0.0), roll=0.0, pitch=0.0) -> np.ndarray:
    """Homogeneous matrix of ``Trans(xyz) Rot_y(pitch) Rot_x(roll)`` (URDF rpy with yaw = 0)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    rot_x = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    rot_y = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    matrix = np.eye(4)
    matrix[:3, :3] = rot_y @ rot_x
    matrix[:3, 3] = xyz
    matrix[np.abs(matrix) < 1e-15] = 0.0  # cos(pi/2) noise would otherwise be written as 6e-17
    return matrix


def _material(role: str) -> yourdfpy.Material:
    return yourdfpy.Material(name=role, color=yourdfpy.Color(rgba=np.array(LINK_COLORS[role])))


def _cylinder(name: str, origin: np.ndarray, radius: float, length: float, role: str) -> yourdfpy.Visual:
    geometry = yourdfpy.Geometry(cylinder=yourdfpy.Cylinder(radius=float(radius), length=float(length)))
    return yourdfpy.Visual(name=name, origin=origin, geometry=geometry, material=_material(role))


#: Largest radius used for the placeholder inertias (keeps ``0.4 m r^2`` finite for lengths up to 1e200).
_INERTIA_RADIUS = 1e100


def _inertial(mass: float, radius: float) -> yourdfpy.Inertial:
    """A small, valid inertial (a solid sphere) so that simulators load the model; kinematics ignore it.

    The radius is capped at 1e100 so that the moments stay finite (they are placeholders)."""
    radius = min(radius, _INERTIA_RADIUS)
    moment = 0.4 * mass * radius * radius
    return yourdfpy.Inertial(origin=np.eye(4), mass=mass, inertia=np.diag([moment, moment, moment]))


def _link_visuals(prefix: str, d_next: float, r_next: float, alpha_next: float, radius: float) -> list:
    """Visuals of the body that carries the next joint: its axis, its length along x, its offset along z_next."""
    visuals = [_cylinder(f"{prefix}_axis", _origin(), 1.6 * radius, 5.0 * radius, "axis")]
    if d_next > 0:
        visuals.append(_cylinder(f"{prefix}_d", _origin((d_next / 2, 0.0, 0.0), pitch=math.pi / 2),
                                 radius, d_next, "link"))
    if r_next > 0:
        direction = np.array([0.0, -math.sin(alpha_next), math.cos(alpha_next)])
        centre = np.array([d_next, 0.0, 0.0]) + direction * r_next / 2
        visuals.append(_cylinder(f"{prefix}_r", _origin(tuple(centre), roll=alpha_next), radius, r_next, "link"))
    return visuals


def check_robot_name(name: str) -> str:
    """Return ``name`` if it is a valid robot name (letters, digits, ``_ . -``, 1 to 100 characters).

    Raises
    ------
    InvalidParameter
        Naming ``name`` and what is allowed.
    """
    if not (isinstance(name, str) and 0 < len(name) <= 100 and _NAME.fullmatch(name)):
        raise InvalidParameter("name", name, "1 to 100 letters, digits, '_', '.' or '-' (a URDF robot name)")
    return name


def urdf_robot(design: Design, name: str = "orthogonal_3r", scene: bool = True) -> yourdfpy.URDF:
    """The yourdfpy model of ``design``.

    Parameters
    ----------
    design : Design
        The five DH lengths.
    name : str
        Name of the ``<robot>`` element.
    scene : bool
        Build yourdfpy's scene graph (needed for its forward kinematics; trimesh cannot mesh lengths far from 1).

    Returns
    -------
    yourdfpy.URDF
        A model whose joints ``joint1..3`` take the DH angles and whose link ``tip`` is the operation point.
    """
    design = as_design(design)
    check_robot_name(name)
    table = design.dh_table()  # rows (alpha, d, r): joint1, joint2, joint3, tip
    scale = max(design.as_tuple())
    radius = 0.035 * scale
    links = [yourdfpy.Link(name="base_link", inertial=_inertial(1.0, radius), visuals=[
        _cylinder("base_pedestal", _origin((0.0, 0.0, -3.0 * radius)), 2.5 * radius, 3.0 * radius, "base")])]
    joints = []
    parent = "base_link"
    for j, joint_name in enumerate(JOINT_NAMES):
        alpha, d, r = table[j]
        child = f"link{j + 1}"
        alpha_next, d_next, r_next = table[j + 1]
        links.append(yourdfpy.Link(name=child, inertial=_inertial(1.0, radius),
                                   visuals=_link_visuals(child, d_next, r_next, alpha_next, radius)))
        origin = _origin((d, -r * math.sin(alpha), r * math.cos(alpha)), roll=alpha)
        joints.append(yourdfpy.Joint(
            name=joint_name, type="revolute", parent=parent, child=child, origin=origin,
            axis=np.array([0.0, 0.0, 1.0]),
            limit=yourdfpy.Limit(effort=100.0, velocity=10.0, lower=-JOINT_LIMIT, upper=JOINT_LIMIT)))
        parent = child
    tip_visual = yourdfpy.Visual(name="tip_ball", origin=_origin(),
                                 geometry=yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=2.0 * radius)),
                                 material=_material("tip"))
    links.append(yourdfpy.Link(name=TIP_FRAME, inertial=_inertial(0.01, radius), visuals=[tip_visual]))
    joints.append(yourdfpy.Joint(name="tip_joint", type="fixed", parent=parent, child=TIP_FRAME,
                                 origin=_origin((design.d4, 0.0, 0.0))))
    robot = yourdfpy.Robot(name=name, links=links, joints=joints,
                           materials=[_material(role) for role in LINK_COLORS])
    return yourdfpy.URDF(robot=robot, load_meshes=False, build_scene_graph=scene, build_collision_scene_graph=False)


def urdf_string(design: Design, name: str = "orthogonal_3r") -> str:
    """The URDF text of ``design``: deterministic, the same design always gives the same bytes."""
    design = as_design(design)
    element = urdf_robot(design, name, scene=False).write_xml()
    comment = etree.Comment(
        " orthorobots: 3R orthogonal manipulator, modified DH (Khalil-Kleinfinger); "
        + " ".join(f"{k}={v!r}" for k, v in design.as_dict().items()) + " ")
    element.getroot().insert(0, comment)
    text = etree.tostring(element, xml_declaration=True, pretty_print=True, encoding="UTF-8")
    return text.decode("utf-8")


def write_urdf(design: Design, path: str | Path, name: str = "orthogonal_3r") -> Path:
    """Write the URDF of ``design`` to ``path`` (missing parent folders are made) and return the path.

    Raises
    ------
    InvalidParameter
        Naming ``path``, when it cannot be written (:func:`~orthorobots._paths.check_output_path`).
    """
    path = check_output_path(path, "path", create_parents=True)
    path.write_text(urdf_string(design, name), encoding="utf-8")
    return path
