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

__all__ = ["BACKGROUND", "Rectangle", "StickRobot", "ball", "frame_scene", "label", "lines", "lines_3d",
           "pinocchio_int", "place_robot", "robot_points_at", "rod", "scale_bar", "set_camera", "surface", "thicken",
           "triad"]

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


#: three.js's ``side`` of a material: the front faces only, or both.
FRONT, DOUBLE = 0, 2


def surface(vis, path: str, vertices, faces, color, opacity: float, depth_write: bool = True,
            side: int = DOUBLE) -> int:
    """Draw a triangle mesh at ``path`` in ``color`` (an RGB triple), both sides or (``side=FRONT``) its front
    faces only; its ``0xRRGGBB``."""
    value = colors.to_int(color)
    material = mg.MeshLambertMaterial(color=value, opacity=opacity, transparent=opacity < 1.0,
                                      depthWrite=depth_write, side=side)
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


class _PlaneGeometry(mg.Geometry):
    """three.js's ``PlaneGeometry`` (in its x-y plane, with texture coordinates), which meshcat does not wrap."""

    def __init__(self, width: float, height: float) -> None:
        super().__init__()
        self.width, self.height = float(width), float(height)

    def lower(self, object_data):
        return {"uuid": self.uuid, "type": "PlaneGeometry", "width": self.width, "height": self.height}


def label(vis, path: str, text: str, position, size: float, orientation: np.ndarray) -> None:
    """A flat text label (black on transparent, meshcat's ``_text`` canvas texture) of ``size`` length units
    centred at ``position``, turned by ``orientation`` (:func:`~orthorobots.scene.meshes.facing`)."""
    texture = mg.GenericTexture({"type": "_text", "text": text, "font_size": 120, "font_face": "sans-serif"})
    material = mg.MeshBasicMaterial(map=texture, transparent=True, depthWrite=False, side=DOUBLE)
    vis[path].set_object(_PlaneGeometry(size, size), material)
    transform = np.eye(4)
    transform[:3, :3] = orientation
    transform[:3, 3] = position
    vis[path].set_transform(transform)


def rod(a, b) -> np.ndarray:
    """The transform that puts meshcat's cylinder (axis y, centred) from point ``a`` to point ``b``."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    y = b - a
    length = float(np.linalg.norm(y))
    y = y / length if length > 0 else np.array([0.0, 0.0, 1.0])
    helper = np.array([1.0, 0.0, 0.0]) if abs(y[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(y, helper)
    x /= np.linalg.norm(x)
    transform = np.eye(4)
    transform[:3, :3] = np.column_stack([x, y, np.cross(x, y)])
    transform[:3, 3] = (a + b) / 2
    return transform


def thicken(visual, factor: float) -> None:
    """Make the primitives of a design's visual model ``factor`` times thicker, in place: the links' radii (not
    their lengths), the joint-axis markers and the tip ball whole. The 3D scene draws a robot whose links would
    otherwise be thin lines beside its workspace."""
    import coal

    for k, obj in enumerate(visual.geometryObjects):
        shape = obj.geometry
        if isinstance(shape, coal.Sphere):
            obj.geometry = coal.Sphere(factor * shape.radius)
        elif isinstance(shape, coal.Cylinder):
            axis_marker = 2 * shape.halfLength < 4 * shape.radius  # the joints' short, wide cylinders
            length = 2 * shape.halfLength * (factor if axis_marker else 1.0)
            obj.geometry = coal.Cylinder(factor * shape.radius, length)
        visual.geometryObjects[k] = obj


class StickRobot:
    """A robot chain drawn as the figures draw a design: a pedestal, links between the joint origins, each joint's
    axis and the operation point, in the palette's robot colours (:data:`PARTS`), posed by
    :func:`~orthorobots.scene.chain_pose.chain_pose`.

    Parameters
    ----------
    vis : meshcat.Visualizer
    path : str
        Scene-tree folder of the parts.
    geometry : ChainGeometry
    radius : float
        The links' radius (length units).
    """

    #: The parts' roles, as the URDF of a design names its materials.
    PARTS = ("link", "axis", "tip", "base")

    def __init__(self, vis, path: str, geometry, radius: float) -> None:
        self.vis, self.path, self.geometry, self.radius = vis, path, geometry, float(radius)
        from orthorobots.scene.chain_pose import chain_pose

        self._pose = chain_pose
        origins, _ = chain_pose(geometry, np.zeros(3))
        self.lengths = np.linalg.norm(np.diff(origins, axis=0), axis=1)
        r = self.radius

        def material(role):
            return mg.MeshLambertMaterial(color=colors.to_int(getattr(colors, role.upper())))

        vis[f"{path}/base"].set_object(mg.Cylinder(3.0 * r, 2.5 * r), material("base"))
        vis[f"{path}/base"].set_transform(rod([0, 0, -3.0 * r], [0, 0, 0]))
        for k, length in enumerate(self.lengths):
            if length > 1e-9 * max(self.lengths.max(), 1e-300):
                vis[f"{path}/link{k + 1}"].set_object(mg.Cylinder(float(length), r), material("link"))
        for k in range(3):
            vis[f"{path}/axis{k + 1}"].set_object(mg.Cylinder(5.0 * r, 1.6 * r), material("axis"))
        vis[f"{path}/tip"].set_object(mg.Sphere(2.0 * r), material("tip"))

    def transforms(self, q) -> dict:
        """The transform of every moving part at ``q``, by its path."""
        origins, axes = self._pose(self.geometry, q)
        r = self.radius
        out = {}
        for k, length in enumerate(self.lengths):
            if length > 1e-9 * max(self.lengths.max(), 1e-300):
                out[f"{self.path}/link{k + 1}"] = rod(origins[k], origins[k + 1])
        for k in range(3):
            out[f"{self.path}/axis{k + 1}"] = rod(origins[k] - 2.5 * r * axes[k], origins[k] + 2.5 * r * axes[k])
        tip = np.eye(4)
        tip[:3, 3] = origins[3]
        out[f"{self.path}/tip"] = tip
        return out

    def display(self, q, frame=None) -> None:
        """Pose the parts at ``q`` (in an animation ``frame`` when given)."""
        target = self.vis if frame is None else frame
        for path, transform in self.transforms(q).items():
            target[path].set_transform(transform)

    def points(self, configurations) -> np.ndarray:
        """The joint origins and the tip over ``configurations`` (for the camera's framing and the cut-away)."""
        return np.concatenate([self._pose(self.geometry, q)[0] for q in configurations]).reshape(-1, 3)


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


def ball(vis, path: str, position, radius: float, color) -> int:
    """A sphere of ``radius`` at ``position`` in ``color``; its ``0xRRGGBB``."""
    value = colors.to_int(color)
    vis[path].set_object(mg.Sphere(float(radius)), mg.MeshLambertMaterial(color=value))
    transform = np.eye(4)
    transform[:3, 3] = position
    vis[path].set_transform(transform)
    return value


def triad(vis, path: str, origin, length: float, radius: float, orientation: np.ndarray) -> int:
    """Three rods of ``length`` along x, y and z from ``origin`` (the base frame's axes), in the marks' colour,
    each labelled at its end; the labels turned by ``orientation``. Returns the colour's ``0xRRGGBB``."""
    value = colors.to_int(colors.MARK)
    origin = np.asarray(origin, dtype=float)
    for k, name in enumerate("xyz"):
        end = origin.copy()
        end[k] += length
        vis[f"{path}/{name}"].set_object(mg.Cylinder(float(length), float(radius)), mg.MeshLambertMaterial(color=value))
        vis[f"{path}/{name}"].set_transform(rod(origin, end))
        tip = origin.copy()
        tip[k] += 1.25 * length
        label(vis, f"{path}/{name}_label", name, tip, 0.45 * length, orientation)
    return value


def scale_bar(vis, path: str, ends: np.ndarray, text: str, radius: float, orientation: np.ndarray) -> int:
    """A bar between the two points ``ends`` with a tick at each end and ``text`` above its middle, in the marks'
    colour. Returns the colour's ``0xRRGGBB``."""
    value = colors.to_int(colors.MARK)
    a, b = np.asarray(ends, dtype=float)
    length = float(np.linalg.norm(b - a))
    material = mg.MeshLambertMaterial(color=value)
    vis[f"{path}/bar"].set_object(mg.Cylinder(length, float(radius)), material)
    vis[f"{path}/bar"].set_transform(rod(a, b))
    up = np.array([0.0, 0.0, 0.08 * length])
    for name, end in (("start", a), ("end", b)):
        vis[f"{path}/{name}"].set_object(mg.Cylinder(float(np.linalg.norm(up)), float(radius)), material)
        vis[f"{path}/{name}"].set_transform(rod(end, end + up))
    label(vis, f"{path}/label", text, (a + b) / 2 + 2.5 * up, 0.5 * length, orientation)
    return value


def frame_scene(vis, root: str, points: list[np.ndarray], scale: float) -> tuple[np.ndarray, np.ndarray]:
    """Scale and centre the node ``root`` for meshcat's camera (its orbit controls look at the world origin, its far
    plane is at 100) and put the camera where it sees ``points`` (design coordinates: what is drawn); set the
    background, hide meshcat's grid and axes.

    Returns
    -------
    transform : numpy.ndarray, shape (4, 4)
        Design coordinates to the viewer's world coordinates.
    position : numpy.ndarray, shape (3,)
        The camera's position (world coordinates).
    """
    pts = np.concatenate([np.asarray(p, dtype=float).reshape(-1, 3) for p in points])
    sigma = VIEW_RADIUS / scale
    centre = (pts.min(axis=0) + pts.max(axis=0)) / 2
    shift, position = fit_view(sigma * (pts - centre))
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
