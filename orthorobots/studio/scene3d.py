"""The studio's live 3D view: meshcat commands for the robot, the workspace envelope, the regular ring and the RDW
ring of a design, and for the robot's pose at a clicked point.

The page hosts meshcat's own viewer (its bundled ``main.min.js``, served by the studio) and applies these commands
itself, so that a change of design updates the scene at once and the page knows when it is drawn.  The objects are
those of ``orthorobots show`` (:mod:`orthorobots.scene.scene`: the same colours, opacities, cut-away quarter and
revolved meshes from :mod:`orthorobots.scene.meshes`), drawn from the analysis's
:class:`~orthorobots.analysis.geometry.SectionGeometry`: the envelope revolves the geometry's boundary curves.  The
camera is set once (the scene is scaled to a fixed size), and there is no animation: a click poses the robot.

What a change of design sends is kept small, because in a browser without a GPU (WebGL in software) every frame
costs in proportion to its triangles: the revolved curves are simplified to about a pixel of the view
(:data:`CURVE_TOLERANCE`) and revolved in :data:`STEPS` azimuth steps, and the robot is made of unit primitives
(:class:`Robot`) that the page keeps while the design's links keep their kinds: a new design moves and sizes them
with one transform each (a slider's move sends no robot geometry).
"""

from __future__ import annotations

import hashlib
import math
import struct
import warnings

import numpy as np
import pinocchio as pin

from orthorobots import colors
from orthorobots.analysis.geometry import simplify
from orthorobots.exceptions import InvariantError
from orthorobots.robot.ik import inverse_kinematics
from orthorobots.robot.model import build_model
from orthorobots.scene.camera import AZIMUTH, ELEVATION, FILL, FOV, VIEW_RADIUS
from orthorobots.scene.drawing import BACKGROUND  # show's background gradient
from orthorobots.scene.meshes import CUTAWAY, LAYER_STEP, in_plane, revolve_curve, ring_mesh, square_outline
from orthorobots.scene.scene import OPACITY, PATHS, ROOT
from orthorobots.studio.drawing import simplified

with warnings.catch_warnings():  # meshcat imports the deprecated zmq.eventloop.ioloop
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"zmq(\..*)?")
    import meshcat
    import meshcat.geometry as mg
    import umsgpack

__all__ = ["CURVE_TOLERANCE", "STEPS", "LiveScene", "Robot", "camera_commands", "camera_position", "frame_commands",
           "live_scene"]

#: Azimuth steps of a full turn of the revolved surfaces (``show`` uses 96; fewer keep the page's update quick).
STEPS = 20
#: The camera's distance, as a fraction of the distance at which the scene's bounding sphere fills the view (the
#: sphere is mostly empty: the envelope's cut-away quarter and the floor are not drawn).
ZOOM = 0.72
#: Largest distance (fraction of rho_max) of a dropped vertex of the 3D view's curves from the simplified curve:
#: about a pixel of the page's view, whose width spans some 2.3 rho_max over 380 pixels.  An eighth of it goes to
#: :data:`CURVE_PASSES` cheap passes of :func:`orthorobots.studio.drawing.simplified` (up to 16 times fewer
#: vertices), the rest to Douglas-Peucker on what they leave (:func:`orthorobots.analysis.geometry.simplify`, whose
#: cost grows with the vertices it is given): as few vertices as Douglas-Peucker alone, in two thirds of its time.
CURVE_TOLERANCE = 1 / 200
CURVE_PASSES = 4
#: Radial segments of the robot's cylinders (meshcat's default is 50), and the rings and segments of its tip ball.
ROBOT_SEGMENTS = 16
#: The scene-tree folders a new design replaces (the robot is kept, and moved).
DESIGN_PATHS = (PATHS["workspace"], PATHS["regular"], PATHS["rdw"], f"{ROOT}/section")


def _packer():
    """``packb(data)``: msgpack's compiled packer when it is installed (several times faster), else meshcat's own
    (``umsgpack``); the bytes decode the same in the viewer."""
    try:
        import msgpack
    except ImportError:  # pragma: no cover - msgpack comes with dask
        return umsgpack.packb

    def ext(value):
        if isinstance(value, umsgpack.Ext):
            return msgpack.ExtType(value.type, value.data)
        raise TypeError(f"cannot pack {type(value).__name__}")

    packer = msgpack.Packer(default=ext, use_bin_type=True)
    return packer.pack


class Capture:
    """A meshcat window that keeps the commands sent to it, packed, in order (``meshcat.Visualizer(window=...)``)."""

    web_url = None

    def __init__(self) -> None:
        self.commands: list[tuple[str, str, bytes]] = []
        self._pack = _packer()

    def send(self, command) -> None:
        data = command.lower()
        self.commands.append((data["type"], data["path"], self._pack(data)))


def frame_commands(commands) -> bytes:
    """Commands ``(type, path, msgpack bytes)`` as one body: each command's bytes after their length (4 bytes,
    big-endian), the framing the page's viewer reads."""
    return b"".join(struct.pack(">I", len(data)) + data for _, _, data in commands)


def _surface(vis, path: str, vertices, faces, color, opacity: float, depth_write: bool = True) -> None:
    material = mg.MeshLambertMaterial(color=colors.to_int(color), opacity=opacity, transparent=opacity < 1.0,
                                      depthWrite=depth_write)
    vis[path].set_object(mg.TriangularMeshGeometry(np.asarray(vertices, dtype=float), np.asarray(faces)), material)


def _lines(vis, path: str, polylines, color, offset: float) -> None:
    segments = [np.repeat(in_plane(line, 0.0, offset), 2, axis=0)[1:-1] for line in polylines if len(line) > 1]
    if segments:
        data = np.concatenate(segments).T.astype(np.float32)
        vis[path].set_object(mg.LineSegments(mg.PointsGeometry(data), mg.LineBasicMaterial(
            color=colors.to_int(color))))


def camera_position() -> list[float]:
    """Where meshcat's camera goes (world coordinates, looking at the origin) so that the scaled scene fills the
    view (up to :data:`ZOOM`): the azimuth and elevation of ``show``'s camera (:mod:`orthorobots.scene.camera`)."""
    distance = ZOOM * VIEW_RADIUS / math.sin(FOV / 2) / FILL
    return [distance * math.cos(ELEVATION) * math.cos(AZIMUTH), distance * math.cos(ELEVATION) * math.sin(AZIMUTH),
            distance * math.sin(ELEVATION)]


#: Scene-tree folder of the objects that keep the viewer's shader programs alive between two designs.
KEEP = "/meshcat/studio_programs"


def camera_commands() -> bytes:
    """The framed commands of a page's first scene: meshcat's default camera at :func:`camera_position`, looking at
    the origin, ``show``'s background, and one invisible (zero-area) object per kind of material the scene uses.

    A new design replaces every object of the scene; without these, three.js would free the shader programs with
    the last material that used them and compile them again for the new objects, which costs most of an update
    where WebGL runs in software."""
    recorder = Capture()
    vis = meshcat.Visualizer(window=recorder)
    x, y, z = camera_position()
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [x, z, -y])  # three.js is y-up
    vis["/Background"].set_property("top_color", list(BACKGROUND[0]))  # once: each call makes a new texture
    vis["/Background"].set_property("bottom_color", list(BACKGROUND[1]))
    vis["/Grid"].set_property("visible", False)
    vis["/Axes"].set_property("visible", False)
    point = mg.TriangularMeshGeometry(np.zeros((3, 3)), np.array([[0, 1, 2]]))
    for name, material in (("lambert", mg.MeshLambertMaterial(opacity=0.5, transparent=True)),
                           ("phong", mg.MeshPhongMaterial())):
        vis[f"{KEEP}/{name}"].set_object(point, material)
    vis[f"{KEEP}/line"].set_object(mg.LineSegments(mg.PointsGeometry(np.zeros((3, 2), dtype=np.float32)),
                                                   mg.LineBasicMaterial()))
    return frame_commands(recorder.commands)


class _UnitCylinder(mg.Cylinder):
    """meshcat's cylinder of radius 1 and height 1 along z (three.js makes it along y), with fewer segments."""

    def __init__(self) -> None:
        super().__init__(1.0, 1.0)
        self.radialSegments = ROBOT_SEGMENTS

    def intrinsic_transform(self):
        return np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, 0.0], [0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])


class _UnitSphere(mg.Sphere):
    def __init__(self) -> None:
        super().__init__(1.0)

    def lower(self, object_data):
        return {**super().lower(object_data), "widthSegments": ROBOT_SEGMENTS, "heightSegments": ROBOT_SEGMENTS // 2}


class Robot:
    """The robot of a design as meshcat objects: one unit primitive per visual of its URDF
    (:func:`orthorobots.robot.urdf.urdf_string`, Pinocchio's geometry model of it), placed and sized by one transform
    each.

    Attributes
    ----------
    key : str
        Names the objects (each visual's name, shape and colour): two designs with the same key differ only in
        their transforms, so a page that holds one's objects draws the other by :meth:`transforms` alone.
    """

    def __init__(self, design) -> None:
        robot = build_model(design)
        self._model, self._visual = robot.model, robot.visual_model()
        self._data, self._geometry_data = self._model.createData(), pin.GeometryData(self._visual)
        parts, sizes = [], []
        for obj in self._visual.geometryObjects:
            shape, kind = obj.geometry, type(obj.geometry).__name__
            if kind == "Cylinder":
                sizes.append(np.diag([shape.radius, shape.radius, 2.0 * shape.halfLength, 1.0]))
            elif kind == "Sphere":
                sizes.append(np.diag([shape.radius] * 3 + [1.0]))
            else:  # pragma: no cover - the URDF generator writes cylinders and a sphere only
                raise InvariantError(f"the robot's visual {obj.name} is a {kind}: the studio draws cylinders and "
                                     "spheres")
            parts.append((obj.name, kind, colors.to_hex(obj.meshColor), float(obj.meshColor[3])))
        self._parts, self._sizes = tuple(parts), sizes
        self.key = hashlib.sha1(repr(self._parts).encode()).hexdigest()[:16]

    def objects(self, vis) -> None:
        """Record the unit primitives (a new robot folder) in the visualizer ``vis``."""
        vis[PATHS["robot"]].delete()
        for name, kind, color, opacity in self._parts:
            material = mg.MeshPhongMaterial(color=int(color[1:], 16), opacity=opacity, transparent=opacity < 1.0)
            vis[f"{PATHS['robot']}/{name}"].set_object(_UnitCylinder() if kind == "Cylinder" else _UnitSphere(),
                                                       material)

    def transforms(self, vis, q) -> None:
        """Record the transforms that put the primitives where the visuals are at joint angles ``q``."""
        pin.forwardKinematics(self._model, self._data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(self._model, self._data, self._visual, self._geometry_data)
        for (name, *_), size, placement in zip(self._parts, self._sizes, self._geometry_data.oMg, strict=True):
            vis[f"{PATHS['robot']}/{name}"].set_transform(placement.homogeneous @ size)


class LiveScene:
    """The 3D scene of one analysis: its commands (the robot's apart), and its robot for poses."""

    def __init__(self, computed) -> None:
        analysis, geometry = computed.analysis, computed.geometry
        recorder = Capture()
        vis = meshcat.Visualizer(window=recorder)
        for path in DESIGN_PATHS:
            vis[path].delete()
        start, stop = CUTAWAY[1], CUTAWAY[0] + 2 * np.pi
        tolerance = CURVE_TOLERANCE * analysis.rho_max

        def coarse(lines):
            return [simplify(simplified(c, tolerance / 8, CURVE_PASSES), tolerance * 7 / 8) for c in lines]

        curves = coarse(geometry.curves["boundary"])
        reach = max(float(np.max(c[:, 0])) for c in curves) if curves else analysis.rho_max
        top = max((float(np.max(np.abs(c[:, 1]))) for c in curves), default=analysis.z_max)
        for k, curve in enumerate(curves):
            closed = bool(np.allclose(curve[0], curve[-1]))
            vertices, faces = revolve_curve(curve[:-1] if closed else curve, start + 2 * LAYER_STEP,
                                            stop - 2 * LAYER_STEP, STEPS, closed=closed)
            _surface(vis, f"{PATHS['workspace']}/{k}", vertices, faces, colors.WORKSPACE, OPACITY["workspace"],
                     depth_write=False)
        if analysis.regular.edge > 0:
            vertices, faces = ring_mesh(analysis.regular, start + LAYER_STEP, stop - LAYER_STEP, STEPS)
            _surface(vis, PATHS["regular"], vertices, faces, colors.REGULAR, OPACITY["regular"], depth_write=False)
        if analysis.rdw.edge > 0:
            vertices, faces = ring_mesh(analysis.rdw, start, stop, STEPS)
            _surface(vis, PATHS["rdw"], vertices, faces, colors.RDW, OPACITY["rdw"])
        scale = math.hypot(reach, top)
        eps = 2e-3 * scale
        _lines(vis, PATHS["boundary"], curves, colors.WORKSPACE_EDGE, eps)
        _lines(vis, PATHS["singular"], coarse(geometry.curves["singular"]), colors.SINGULAR, 2 * eps)
        if analysis.regular.edge > 0:
            _lines(vis, PATHS["regular_outline"], [square_outline(analysis.regular)], colors.REGULAR, 3 * eps)
        if analysis.rdw.edge > 0:
            _lines(vis, PATHS["rdw_path"], [square_outline(analysis.rdw)], colors.RDW_EDGE, 3 * eps)
        sigma = VIEW_RADIUS / scale
        transform = np.eye(4)
        transform[:3, :3] *= sigma
        transform[2, 3] = -sigma * (analysis.z_min + analysis.z_max) / 2
        vis[ROOT].set_transform(transform)
        self.robot = Robot(analysis.design)
        self.home = self._home(analysis)
        self.robot.transforms(vis, self.home)
        self.vis, self.design = vis, analysis.design
        self.commands = recorder.commands
        self._objects: list | None = None

    @staticmethod
    def _home(analysis) -> np.ndarray:
        """The displayed pose: the first IK solution at the RDW's centre, else the regular square's, else zeros."""
        for square in (analysis.rdw, analysis.regular):
            if square.edge > 0:
                q, count = inverse_kinematics(analysis.design, [[square.center[0], 0.0, square.center[1]]])
                if count[0] > 0:
                    return q[0, 0].copy()
        return np.zeros(3)

    def robot_objects(self) -> list:
        """The commands that make the robot's primitives (recorded once)."""
        if self._objects is None:
            recorder = Capture()
            self.robot.objects(meshcat.Visualizer(window=recorder))
            self._objects = recorder.commands
        return self._objects

    def body(self, camera: bool = False, robot: str | None = None) -> bytes:
        """The scene's commands, framed (:func:`frame_commands`): with ``camera`` first those that put meshcat's
        camera where ``show`` puts it (the page asks once: later scenes keep the camera the user moved); the robot's
        primitives unless ``robot`` is their :attr:`Robot.key` (the page holds them), then every object of the
        design and the transforms of the robot at its home pose."""
        objects = [] if robot == self.robot.key else self.robot_objects()
        return (camera_commands() if camera else b"") + frame_commands([*objects, *self.commands])

    def pose(self, q) -> bytes:
        """The framed ``set_transform`` commands that put the robot at joint angles ``q``."""
        recorder = Capture()
        self.robot.transforms(meshcat.Visualizer(window=recorder), q)
        return frame_commands(recorder.commands)


def live_scene(computed) -> LiveScene:
    """The :class:`LiveScene` of a :class:`~orthorobots.studio.compute.Computed` analysis."""
    return LiveScene(computed)
