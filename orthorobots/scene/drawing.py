"""Meshcat objects from arrays: the drawing primitives of :func:`orthorobots.scene.scene.build_scene`.

Surfaces and line sets of the design's geometry (from :mod:`orthorobots.scene.meshes`), the robot's placements in an
animation frame and the points its visuals sweep, the camera and the background.  Like :mod:`orthorobots.scene.scene`,
:mod:`orthorobots.scene.page` and :mod:`orthorobots.scene.server`, this module imports :mod:`meshcat`.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from orthorobots import colors
from orthorobots.robot.model import RobotModel
from orthorobots.scene.camera import VIEW_RADIUS, fit_view
from orthorobots.scene.meshes import in_plane

with warnings.catch_warnings():  # meshcat imports the deprecated zmq.eventloop.ioloop
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"zmq(\..*)?")
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

__all__ = ["BACKGROUND", "Rectangle", "frame_scene", "lines", "lines_3d", "pinocchio_int", "place_robot",
           "robot_points_at", "set_camera", "surface"]

#: Top and bottom colours of the viewer's background gradient.
BACKGROUND = ((0.97, 0.97, 0.98), (0.80, 0.82, 0.86))


def pinocchio_int(rgb) -> int:
    """``0xRRGGBB`` as Pinocchio's ``MeshcatVisualizer`` writes a URDF colour (it truncates ``c * 255``)."""
    r, g, b = (int(float(c) * 255) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


@dataclass(frozen=True)
class Rectangle:
    """An axis-aligned rectangle of the half-section, with the ``bounds`` a ring needs."""

    rho0: float
    rho1: float
    z0: float
    z1: float

    @property
    def bounds(self) -> tuple[float, float, float, float]:
        return self.rho0, self.rho1, self.z0, self.z1


def surface(vis, path: str, vertices, faces, color, opacity: float, depth_write: bool = True) -> int:
    """Draw a triangle mesh at ``path`` in ``color`` (an RGB triple); its ``0xRRGGBB``."""
    value = colors.to_int(color)
    material = mg.MeshLambertMaterial(color=value, opacity=opacity, transparent=opacity < 1.0,
                                      depthWrite=depth_write)
    vis[path].set_object(mg.TriangularMeshGeometry(np.asarray(vertices, dtype=float), np.asarray(faces)), material)
    return value


def lines(vis, path: str, polylines, color, offset: float) -> int:
    """Draw ``(rho, z)`` polylines in the plane of the motion, ``offset`` towards the camera, as line segments."""
    segments = []
    for line in polylines:
        pts = in_plane(line, 0.0, offset)
        if len(pts) < 2:
            continue
        segments.append(np.repeat(pts, 2, axis=0)[1:-1])
    value = colors.to_int(color)
    if segments:
        data = np.concatenate(segments).T.astype(np.float32)
        vis[path].set_object(mg.LineSegments(mg.PointsGeometry(data), mg.LineBasicMaterial(color=value)))
    return value


def lines_3d(vis, path: str, segments: np.ndarray, color) -> int:
    """Draw line segments (``(2k, 3)``, design coordinates) at ``path``; their ``0xRRGGBB``."""
    value = colors.to_int(color)
    vis[path].set_object(mg.LineSegments(mg.PointsGeometry(segments.T.astype(np.float32)),
                                         mg.LineBasicMaterial(color=value)))
    return value


def place_robot(viewer: MeshcatVisualizer, q: np.ndarray, frame) -> None:
    """Write the placements of every robot geometry at ``q`` into an animation frame."""
    pin.forwardKinematics(viewer.model, viewer.data, q)
    for gtype, gmodel, gdata in ((pin.GeometryType.VISUAL, viewer.visual_model, viewer.visual_data),
                                 (pin.GeometryType.COLLISION, viewer.collision_model, viewer.collision_data)):
        if gmodel is None:
            continue
        pin.updateGeometryPlacements(viewer.model, viewer.data, gmodel, gdata)
        for k, obj in enumerate(gmodel.geometryObjects):
            T = applyScalingOnHomegeneousTransform(gdata.oMg[k].homogeneous, obj.meshScale)
            frame[viewer.getViewerNodeName(obj, gtype)].set_transform(T)


def robot_points_at(robot: RobotModel, viewer: MeshcatVisualizer, configurations: np.ndarray) -> np.ndarray:
    """Centres and axis end points of the robot's visuals over ``configurations`` (design coordinates)."""
    model, data = robot.model, viewer.data
    gmodel, gdata = viewer.visual_model, viewer.visual_data
    out = []
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        for k, obj in enumerate(gmodel.geometryObjects):
            M = gdata.oMg[k]
            half = float(getattr(obj.geometry, "halfLength", 0.0))
            out += [M.translation + s * half * M.rotation[:, 2] for s in (-1.0, 0.0, 1.0)]
    return np.asarray(out).reshape(-1, 3)


def set_camera(vis, position: np.ndarray) -> None:
    """Put meshcat's default camera at ``position`` (world coordinates), looking at the origin.

    The camera node is rotated by +90 deg about x (three.js is y-up): a world offset ``(x, y, z)`` is the local
    position ``(x, z, -y)``.
    """
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(position[0]), float(position[2]),
                                                                       float(-position[1])])


def frame_scene(vis, root: str, points: list[np.ndarray], reach: float, zmin: float, zmax: float,
                scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale and centre the node ``root`` for meshcat's camera (its orbit controls look at the world origin, its far
    plane is at 100) and put the camera where it sees the workspace's rims and ``points`` (design coordinates);
    set the background, hide meshcat's grid and axes.

    Returns
    -------
    transform : numpy.ndarray, shape (4, 4)
        Design coordinates to the viewer's world coordinates.
    position : numpy.ndarray, shape (3,)
        The camera's position (world coordinates).
    """
    phi = np.linspace(0.0, 2 * np.pi, 73)
    rims = [np.column_stack([reach * np.cos(phi), reach * np.sin(phi), np.full(len(phi), z)]) for z in (zmin, zmax)]
    sigma = VIEW_RADIUS / scale
    centre = np.array([0.0, 0.0, (zmin + zmax) / 2])
    shift, position = fit_view(sigma * (np.concatenate([*rims, *points]) - centre))
    transform = np.eye(4)
    transform[:3, :3] *= sigma
    transform[:3, 3] = shift - sigma * centre
    vis[root].set_transform(transform)
    vis["/Background"].set_property("top_color", list(BACKGROUND[0]))
    vis["/Background"].set_property("bottom_color", list(BACKGROUND[1]))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    set_camera(vis, position)
    return transform, position
