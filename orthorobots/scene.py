"""A meshcat scene of one analysis: the robot, its workspace, the regular workspace and the RDW, and a motion.

This is the only module of orthorobots that imports :mod:`meshcat` and :mod:`pinocchio.visualize`.

The scene tree, under the visualizer's root (``/meshcat``), holds one node per object so that each can be toggled
in the viewer's "Scene" menu:

- ``orthorobots/robot``: the URDF primitive visuals, drawn by Pinocchio's ``MeshcatVisualizer``;
- ``orthorobots/workspace``: the outer boundary of the half-section revolved about the first axis (translucent);
- ``orthorobots/regular``: the regular-workspace square revolved, a ring of square cross-section (translucent);
- ``orthorobots/rdw``: the RDW square revolved, a ring of square cross-section (:data:`RDW_COLOR`);
- ``orthorobots/rdw_path``: the RDW square in the plane of the motion, the path the tip traces.

The robot sits inside both rings, so they are drawn as cut-aways: a wedge of azimuths around the robot is left out
(the RDW ring less than the regular ring, so that each layer shows its square cross-section), and the camera looks
into that wedge. ``cutaway=False`` draws closed rings.

The motion is a meshcat animation (paused; play it from the viewer's "Animations" menu) in which the tip runs once
around the RDW square at azimuth 0; every frame's configuration comes from
:func:`orthorobots.ik.inverse_kinematics`, the solution closest to the previous frame's.

:func:`scene_html` and :func:`write_html` give a self-contained page (meshcat bundles its viewer, no network);
:func:`show` serves the scene live on 127.0.0.1.
"""

from __future__ import annotations

import contextlib
import io
import math
import warnings
import webbrowser
from dataclasses import dataclass, field
from pathlib import Path

import contourpy
import numpy as np
import pinocchio as pin

from .analysis import Analysis
from .ik import inverse_kinematics, section_ik
from .model import RobotModel, build_model
from .section import HalfSection
from .squares import Square

with warnings.catch_warnings():  # meshcat's server module imports the deprecated zmq.eventloop.ioloop
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"zmq(\..*)?")
    import meshcat
    import meshcat.animation
    import meshcat.geometry as mg
    from pinocchio.visualize import MeshcatVisualizer
    from pinocchio.visualize.meshcat_visualizer import applyScalingOnHomegeneousTransform

__all__ = [
    "AZIMUTH_STEPS",
    "DEFAULT_FRAMES",
    "FPS",
    "OPACITY",
    "PATHS",
    "RDW_COLOR",
    "REGULAR_COLOR",
    "ROOT",
    "WORKSPACE_COLOR",
    "Scene",
    "build_scene",
    "close_visualizer",
    "motion",
    "revolve_curve",
    "ring_mesh",
    "scene_html",
    "show",
    "stop_servers",
    "workspace_boundary",
    "write_html",
]

#: Name of the scene-tree folder that holds every object of the scene.
ROOT = "orthorobots"
#: Scene-tree paths of the objects, relative to the visualizer's root.
PATHS = {
    "robot": f"{ROOT}/robot",
    "workspace": f"{ROOT}/workspace",
    "regular": f"{ROOT}/regular",
    "rdw": f"{ROOT}/rdw",
    "rdw_path": f"{ROOT}/rdw_path",
}
#: RGB colour of the RDW ring: a green far in hue from the robot's orange (``LINK_COLORS["link"]``).
RDW_COLOR = (0.1, 0.75, 0.25)
#: RGB colour of the regular-workspace ring.
REGULAR_COLOR = (0.55, 0.35, 0.9)
#: RGB colour of the workspace envelope.
WORKSPACE_COLOR = (0.55, 0.65, 0.8)
#: Opacities of the three surfaces.
OPACITY = {"workspace": 0.12, "regular": 0.3, "rdw": 0.85}
#: Azimuth steps of a full revolution.
AZIMUTH_STEPS = 96
#: Default number of animation frames along the RDW square (rounded up to a multiple of 4), at 30 frames/s.
DEFAULT_FRAMES = 120
#: Frame rate of the animation.
FPS = 30
#: Extra angle (radians) by which the regular ring is cut back behind the RDW ring, and margin around the robot.
_LAYER_STEP = math.radians(12.0)
_ROBOT_MARGIN = math.radians(15.0)
_MAX_CUTAWAY = math.radians(180.0)
#: Smallest angle between the camera's azimuth and the plane of the motion.
_MIN_OBLIQUITY = math.radians(30.0)
#: Camera elevation above the plane z = 0 (radians) and vertical field of view of meshcat's default camera.
_ELEVATION = math.radians(28.0)
_FOV = math.radians(75.0)
#: Camera distance relative to the one at which the workspace's bounding sphere (centred at the origin) just fits.
_ZOOM = 0.92
_BACKGROUND = ((0.97, 0.97, 0.98), (0.78, 0.80, 0.84))
#: Scenes served by :func:`show`, kept until :func:`stop_servers`.
_LIVE: list = []


def _hex(rgb) -> int:
    """``0xRRGGBB`` of an RGB triple of floats in [0, 1]."""
    r, g, b = (round(255 * min(max(float(c), 0.0), 1.0)) for c in rgb[:3])
    return (r << 16) + (g << 8) + b


# --------------------------------------------------------------------------------------------------------- geometry


def _simplify(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Ramer-Douglas-Peucker simplification of an open polyline (end points kept)."""
    keep = np.zeros(len(points), dtype=bool)
    keep[[0, -1]] = True
    stack = [(0, len(points) - 1)]
    while stack:
        i, j = stack.pop()
        if j <= i + 1:
            continue
        a, b = points[i], points[j]
        ab = b - a
        norm = float(np.hypot(*ab))
        rel = points[i + 1:j] - a
        dist = np.abs(ab[0] * rel[:, 1] - ab[1] * rel[:, 0]) / norm if norm > 0 else np.hypot(rel[:, 0], rel[:, 1])
        k = int(np.argmax(dist))
        if dist[k] > tolerance:
            keep[i + 1 + k] = True
            stack += [(i, i + 1 + k), (i + 1 + k, j)]
    return points[keep]


def workspace_boundary(section: HalfSection, refine: int = 4) -> np.ndarray:
    """Outer boundary of the half-section: the contour of ``count > 0``, the closed curve of largest area.

    The number of IK solutions is sampled again (closed-form IK, cheap) on a grid ``refine`` times finer than the
    section's, padded with one row of unreachable nodes on every side so that every contour is closed; the
    contour's marching-squares zigzag is smoothed out over a few fine steps and the curve simplified to within a
    fifth of a fine step. Points that fall on the padding beyond the first axis are clipped to ``rho = 0``.

    Parameters
    ----------
    section : HalfSection
    refine : int
        Refinement of the section's grid (1 uses ``section.count`` as it is).

    Returns
    -------
    numpy.ndarray, shape (m, 2)
        ``(rho, z)`` of the curve, counter-clockwise, not repeating its first point.

    Raises
    ------
    ValueError
        If no node of the section is reachable.
    """
    h = section.spacing / refine
    if refine == 1:
        rho, z, count = section.rho, section.z, section.count
    else:
        rho = np.linspace(section.rho[0], section.rho[-1], (len(section.rho) - 1) * refine + 1)
        z = np.linspace(section.z[0], section.z[-1], (len(section.z) - 1) * refine + 1)
        rr, zz = np.meshgrid(rho, z)
        count = section_ik(section.design, rr.ravel(), zz.ravel())[2].reshape(rr.shape)
    rho = np.concatenate([[rho[0] - h], rho, [rho[-1] + h]])
    z = np.concatenate([[z[0] - h], z, [z[-1] + h]])
    mask = np.zeros((len(z), len(rho)))
    mask[1:-1, 1:-1] = count > 0
    lines = contourpy.contour_generator(rho, z, mask, line_type=contourpy.LineType.Separate).lines(0.5)
    best, best_area = None, 0.0
    for line in lines:
        if len(line) < 4 or not np.allclose(line[0], line[-1]):
            continue
        x, y = line[:-1, 0], line[:-1, 1]
        area = 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))
        if abs(area) > abs(best_area):
            best, best_area = line, area
    if best is None:
        raise ValueError("the half-section has no reachable node")
    if best_area < 0:
        best = best[::-1]
    # Marching squares on a 0/1 field zigzags by up to half a step: resample evenly, smooth over a few steps,
    # then drop the points a straight segment represents to within a fifth of a step.
    seg = np.hypot(*np.diff(best, axis=0).T)
    arc = np.concatenate([[0.0], np.cumsum(seg)])
    n = max(int(arc[-1] / h), 8)
    s = np.linspace(0.0, arc[-1], n, endpoint=False)
    curve = np.column_stack([np.interp(s, arc, best[:, 0]), np.interp(s, arc, best[:, 1])])
    kernel = np.exp(-0.5 * (np.arange(-4, 5) / 1.5) ** 2)
    kernel /= kernel.sum()
    padded = np.concatenate([curve[-4:], curve, curve[:4]])
    curve = np.column_stack([np.convolve(padded[:, k], kernel, mode="valid") for k in range(2)])
    curve[:, 0] = np.maximum(curve[:, 0], 0.0)
    far = int(np.argmax(np.hypot(*(curve - curve[0]).T)))
    closed = np.concatenate([curve, curve[:1]])
    return np.concatenate([_simplify(closed[:far + 1], 0.2 * h)[:-1], _simplify(closed[far:], 0.2 * h)[:-1]])


def revolve_curve(curve, steps: int = AZIMUTH_STEPS) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of a closed ``(rho, z)`` curve revolved a full turn about the z axis.

    Parameters
    ----------
    curve : array_like, shape (m, 2)
        Closed curve, first point not repeated.
    steps : int
        Azimuth steps.

    Returns
    -------
    vertices : numpy.ndarray, shape (m * steps, 3)
    faces : numpy.ndarray of int, shape (2 * m * steps, 3)
    """
    curve = np.asarray(curve, dtype=float)
    m = len(curve)
    phi = np.linspace(0.0, 2 * np.pi, steps, endpoint=False)
    rho, z = curve[:, 0], curve[:, 1]
    vertices = np.stack([rho[None, :] * np.cos(phi)[:, None], rho[None, :] * np.sin(phi)[:, None],
                         np.broadcast_to(z, (steps, m))], axis=-1).reshape(-1, 3)
    j, i = np.meshgrid(np.arange(steps), np.arange(m), indexing="ij")
    a = j * m + i
    b = j * m + (i + 1) % m
    c = ((j + 1) % steps) * m + (i + 1) % m
    d = ((j + 1) % steps) * m + i
    faces = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    return vertices, faces


def ring_mesh(square: Square, start: float = 0.0, stop: float = 2 * np.pi,
              steps: int = AZIMUTH_STEPS) -> tuple[np.ndarray, np.ndarray]:
    """Triangle mesh of a square of the half-section revolved from azimuth ``start`` to ``stop``.

    Each side of the square is its own strip of vertices, so that the viewer's vertex normals stay sharp at the
    ring's edges.  A ring of less than a full turn is closed by two square end caps.

    Parameters
    ----------
    square : Square
        Cross-section ``(rho, z)``; ``rho_min`` should be >= 0.
    start, stop : float
        Azimuth range (radians), ``start < stop``; a range of ``2 pi`` or more gives a closed ring.
    steps : int
        Azimuth steps of a full turn (a partial ring gets a proportional number, at least 2).

    Returns
    -------
    vertices : numpy.ndarray, shape (n, 3)
    faces : numpy.ndarray of int, shape (k, 3)
    """
    r0, r1, z0, z1 = square.bounds
    corners = np.array([[r0, z0], [r1, z0], [r1, z1], [r0, z1]])
    full = stop - start >= 2 * np.pi - 1e-12
    if full:
        n = steps
        phi = start + np.arange(n) * (2 * np.pi / n)
    else:
        n = max(math.ceil(steps * (stop - start) / (2 * np.pi)), 2) + 1
        phi = np.linspace(start, stop, n)
    cos, sin = np.cos(phi), np.sin(phi)
    vertices, faces = [], []
    offset = 0
    cols = n if full else n - 1
    for k in range(4):
        (ra, za), (rb, zb) = corners[k], corners[(k + 1) % 4]
        strip = np.empty((n, 2, 3))
        strip[:, 0] = np.column_stack([ra * cos, ra * sin, np.full(n, za)])
        strip[:, 1] = np.column_stack([rb * cos, rb * sin, np.full(n, zb)])
        vertices.append(strip.reshape(-1, 3))
        j = np.arange(cols)
        jn = (j + 1) % n
        a, b, c, d = offset + 2 * j, offset + 2 * j + 1, offset + 2 * jn + 1, offset + 2 * jn
        faces += [np.column_stack([a, b, c]), np.column_stack([a, c, d])]
        offset += 2 * n
    if not full:
        for angle in (start, stop):
            ca, sa = math.cos(angle), math.sin(angle)
            vertices.append(np.column_stack([corners[:, 0] * ca, corners[:, 0] * sa, corners[:, 1]]))
            faces += [np.array([[offset, offset + 1, offset + 2], [offset, offset + 2, offset + 3]])]
            offset += 4
    return np.concatenate(vertices), np.concatenate(faces).astype(np.int64)


# --------------------------------------------------------------------------------------------------------- motion


def _wrap(angle):
    return np.mod(np.asarray(angle) + np.pi, 2 * np.pi) - np.pi


def _closest(solutions: np.ndarray, count: int, previous: np.ndarray) -> np.ndarray:
    """The solution closest to ``previous`` (angles compared modulo 2 pi), unwrapped to be continuous with it."""
    delta = _wrap(solutions[:count] - previous[None, :])
    best = int(np.argmin((delta ** 2).sum(axis=1)))
    return previous + delta[best]


def motion(analysis: Analysis, frames: int = DEFAULT_FRAMES) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Tip targets and configurations of the robot at the RDW centre and around the RDW square.

    The targets lie at azimuth 0 (the plane ``y = 0``, ``x = rho``): first the square's centre (the displayed pose,
    the first IK solution), then ``frames`` points evenly spread along its perimeter from the corner
    ``(rho_min, z_min)`` and, to close the loop, that corner again. Each configuration is the IK solution closest to
    the previous one, unwrapped so that the joint angles vary continuously.

    Parameters
    ----------
    analysis : Analysis
        Its RDW must not be empty.
    frames : int
        Points along the perimeter: ``4 * ceil(frames / 4)`` (at least 4).

    Returns
    -------
    home : numpy.ndarray, shape (3,)
        Configuration at the RDW centre.
    targets : numpy.ndarray, shape (n, 3)
        Tip positions of the animation frames, ``n = 4 * ceil(frames / 4) + 1`` (the last one repeats the first).
    configurations : numpy.ndarray, shape (n, 3)

    Raises
    ------
    ValueError
        If the RDW is empty or a target has no IK solution.
    """
    square = analysis.rdw
    if square.edge <= 0:
        raise ValueError("the RDW is empty: no motion to trace")
    per_side = max(math.ceil(frames / 4), 1)
    loop = square.perimeter(per_side + 1)
    loop = np.concatenate([loop, loop[:1]])
    points = np.concatenate([[square.center], loop])
    targets = np.column_stack([points[:, 0], np.zeros(len(points)), points[:, 1]])
    q, count = inverse_kinematics(analysis.design, targets)
    if np.any(count == 0):
        raise ValueError("a point of the RDW square has no IK solution")
    home = q[0, 0].copy()
    configurations = np.empty((len(loop), 3))
    previous = home
    for i in range(len(loop)):
        previous = _closest(q[i + 1], int(count[i + 1]), previous)
        configurations[i] = previous
    return home, targets[1:], configurations


# --------------------------------------------------------------------------------------------------------- scene


@dataclass
class Scene:
    """What :func:`build_scene` put in a visualizer.

    Attributes
    ----------
    vis : meshcat.Visualizer
    viewer : pinocchio.visualize.MeshcatVisualizer
        Pinocchio's visualizer of the robot (its ``viewer`` is ``vis``).
    robot : RobotModel
    analysis : Analysis
    home : numpy.ndarray, shape (3,)
        Displayed configuration (tip at the RDW centre, or at the regular square's centre when the RDW is empty).
    targets : numpy.ndarray, shape (n, 3)
        Tip positions of the animation frames (empty when the RDW is empty).
    configurations : numpy.ndarray, shape (n, 3)
        Configurations of the animation frames.
    animation : meshcat.animation.Animation or None
    paths : dict of str to str
        Scene-tree paths of the objects drawn, relative to ``vis``.
    cutaway : tuple of float
        Azimuth range ``(start, stop)`` (radians) left out of the RDW ring; ``(0, 0)`` when the rings are closed.
    camera : tuple of numpy.ndarray
        ``(target, position)`` of the camera in world coordinates.
    owns_server : bool
        True when :func:`build_scene` started the meshcat server (then :meth:`close` stops it).
    """

    vis: meshcat.Visualizer
    viewer: MeshcatVisualizer
    robot: RobotModel
    analysis: Analysis = field(repr=False)
    home: np.ndarray
    targets: np.ndarray
    configurations: np.ndarray
    animation: meshcat.animation.Animation | None
    paths: dict
    cutaway: tuple[float, float]
    camera: tuple[np.ndarray, np.ndarray]
    owns_server: bool = False

    @property
    def url(self) -> str:
        """The URL of the live viewer."""
        return self.vis.url()

    def close(self) -> None:
        """Stop the meshcat server if :func:`build_scene` started it (``meshcat.Visualizer.close`` is broken)."""
        if self.owns_server:
            close_visualizer(self.vis)
            self.owns_server = False


def _new_visualizer() -> meshcat.Visualizer:
    """A meshcat visualizer with its own server on 127.0.0.1 (the banner it prints is swallowed)."""
    with contextlib.redirect_stdout(io.StringIO()):
        return meshcat.Visualizer()


def close_visualizer(vis: meshcat.Visualizer) -> None:
    """Stop the server subprocess of a visualizer created by ``meshcat.Visualizer()`` and close its socket.

    ``meshcat.Visualizer.close`` raises in meshcat 0.3.2; this does what it should. A visualizer connected to a server
    it did not start only has its socket closed.
    """
    window = vis.window
    with contextlib.suppress(Exception):
        window.zmq_socket.close(linger=0)
    proc = getattr(window, "server_proc", None)
    if proc is not None:
        if proc.poll() is None:
            proc.kill()
        proc.wait()
        for stream in (proc.stdout, proc.stderr):
            if stream is not None:
                stream.close()


def _robot_azimuths(robot: RobotModel, viewer: MeshcatVisualizer, configurations: np.ndarray) -> np.ndarray:
    """Azimuths (relative to the x axis) of the visuals' centres and axis end points over ``configurations``."""
    model, data = robot.model, viewer.data
    gmodel, gdata = viewer.visual_model, viewer.visual_data
    scale = robot.design.length_scale
    out = []
    for q in configurations:
        pin.forwardKinematics(model, data, q)
        pin.updateGeometryPlacements(model, data, gmodel, gdata)
        for k, obj in enumerate(gmodel.geometryObjects):
            M = gdata.oMg[k]
            half = float(getattr(obj.geometry, "halfLength", 0.0))
            for s in (-1.0, 0.0, 1.0):
                p = M.translation + s * half * M.rotation[:, 2]
                if math.hypot(p[0], p[1]) > 0.05 * scale:
                    out.append(math.atan2(p[1], p[0]))
    return np.asarray(out)


def _cutaway_range(azimuths: np.ndarray) -> tuple[float, float]:
    """Azimuth range around the tip's plane (azimuth 0) that holds the robot, with a margin, at most 180 deg wide.

    A robot that sweeps more than that gets the range -60..120 deg: the tip's plane stays in view, obliquely.
    """
    lo = min(0.0, float(azimuths.min())) if len(azimuths) else 0.0
    hi = max(0.0, float(azimuths.max())) if len(azimuths) else 0.0
    lo, hi = lo - _ROBOT_MARGIN, hi + _ROBOT_MARGIN
    if hi - lo > _MAX_CUTAWAY:
        lo, hi = -_MAX_CUTAWAY / 3, 2 * _MAX_CUTAWAY / 3
    return lo, hi


def _surface(vis, path: str, vertices, faces, color, opacity: float, depth_write: bool = True) -> None:
    material = mg.MeshLambertMaterial(color=_hex(color), opacity=opacity, transparent=opacity < 1.0,
                                      depthWrite=depth_write)
    vis[path].set_object(mg.TriangularMeshGeometry(vertices, faces), material)


def _set_camera(vis, position: np.ndarray) -> None:
    """Put meshcat's default camera at ``position`` (world coordinates), looking at the origin.

    In meshcat 0.3.2 the orbit controls always look at the world origin: moving ``/Cameras/default`` would only
    shift the camera, so it is kept at the identity.  The camera node is rotated by +90 deg about x (three.js is
    y-up): a world offset ``(x, y, z)`` is the local position ``(x, z, -y)``.
    """
    vis["/Cameras/default"].set_transform(np.eye(4))
    vis["/Cameras/default/rotated/<object>"].set_property("position", [float(position[0]), float(position[2]),
                                                                       float(-position[1])])


def _place(viewer: MeshcatVisualizer, q: np.ndarray, frame) -> None:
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


def build_scene(analysis: Analysis, vis: meshcat.Visualizer | None = None, frames: int = DEFAULT_FRAMES,
                cutaway: bool = True, steps: int = AZIMUTH_STEPS) -> Scene:
    """Draw ``analysis`` in a meshcat visualizer: robot, workspace, regular ring, RDW ring, camera and motion.

    Parameters
    ----------
    analysis : Analysis
    vis : meshcat.Visualizer, optional
        Where to draw; by default a new ``meshcat.Visualizer()``, which starts a server on 127.0.0.1 (stop it with
        :meth:`Scene.close`).
    frames : int
        Animation frames along the RDW square (see :func:`motion`).
    cutaway : bool
        Leave out of the rings the wedge of azimuths that holds the robot and its motion (default), so that the
        robot and the rings' cross-sections are visible; False draws closed rings.
    steps : int
        Azimuth steps of a full revolution.

    Returns
    -------
    Scene

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis import analyze
    >>> scene = build_scene(analyze(preset("fig12-C"), backend="closed-form"))  # doctest: +SKIP
    >>> scene.url  # doctest: +SKIP
    'http://127.0.0.1:7000/static/'
    """
    owns = vis is None
    if vis is None:
        vis = _new_visualizer()
    try:
        return _build(analysis, vis, frames, cutaway, steps, owns)
    except BaseException:
        if owns:
            close_visualizer(vis)
        raise


def _build(analysis: Analysis, vis, frames: int, cutaway: bool, steps: int, owns: bool) -> Scene:
    design = analysis.design
    robot = build_model(design)
    visual = robot.visual_model()
    viewer = MeshcatVisualizer(robot.model, visual, visual)
    viewer.initViewer(viewer=vis)
    viewer.loadViewerModel(rootNodeName=PATHS["robot"])
    paths = {"robot": PATHS["robot"]}

    rdw, regular = analysis.rdw, analysis.regular
    if rdw.edge > 0:
        home, targets, configurations = motion(analysis, frames)
    else:
        targets, configurations = np.empty((0, 3)), np.empty((0, 3))
        home = np.zeros(3)
        if regular.edge > 0:
            q, count = inverse_kinematics(design, [[regular.center[0], 0.0, regular.center[1]]])
            if count[0] > 0:
                home = q[0, 0].copy()

    if cutaway:
        lo, hi = _cutaway_range(_robot_azimuths(robot, viewer, np.concatenate([home[None], configurations])))
    else:
        lo = hi = 0.0

    boundary = workspace_boundary(analysis.section)
    vertices, faces = revolve_curve(boundary, steps)
    _surface(vis, PATHS["workspace"], vertices, faces, WORKSPACE_COLOR, OPACITY["workspace"], depth_write=False)
    paths["workspace"] = PATHS["workspace"]
    if regular.edge > 0:
        step = _LAYER_STEP if cutaway else 0.0
        vertices, faces = ring_mesh(regular, hi + step, lo + 2 * np.pi - step, steps)
        _surface(vis, PATHS["regular"], vertices, faces, REGULAR_COLOR, OPACITY["regular"], depth_write=False)
        paths["regular"] = PATHS["regular"]
    if rdw.edge > 0:
        vertices, faces = ring_mesh(rdw, hi, lo + 2 * np.pi, steps)
        _surface(vis, PATHS["rdw"], vertices, faces, RDW_COLOR, OPACITY["rdw"])
        paths["rdw"] = PATHS["rdw"]
        loop = rdw.perimeter(2)
        line = np.column_stack([loop[:, 0], np.zeros(len(loop)), loop[:, 1]]).T.astype(np.float32)
        vis[PATHS["rdw_path"]].set_object(mg.LineLoop(mg.PointsGeometry(line),
                                                      mg.LineBasicMaterial(color=_hex((0.0, 0.35, 0.1)))))
        paths["rdw_path"] = PATHS["rdw_path"]

    viewer.display(home)

    animation = None
    if len(configurations):
        animation = meshcat.animation.Animation(default_framerate=FPS)
        for i, q in enumerate(configurations):
            with animation.at_frame(vis, i) as frame:
                _place(viewer, q, frame)
        vis.set_animation(animation, play=False, repetitions=1000)
        viewer.display(home)  # leave the model's data at the displayed pose

    # Looks: light background, no ground grid (z = 0 is mid-workspace here), camera looking into the cut-away.
    vis["/Background"].set_property("top_color", list(_BACKGROUND[0]))
    vis["/Background"].set_property("bottom_color", list(_BACKGROUND[1]))
    vis["/Grid"].set_property("visible", False)
    zmin, zmax = float(boundary[:, 1].min()), float(boundary[:, 1].max())
    reach = float(boundary[:, 0].max())
    target = np.zeros(3)  # meshcat 0.3.2's orbit controls always look at the world origin
    radius = math.hypot(reach, max(abs(zmin), abs(zmax)))
    distance = _ZOOM * radius / math.sin(_FOV / 2)
    azimuth = (lo + hi) / 2 if cutaway else _MIN_OBLIQUITY
    if abs(azimuth) < _MIN_OBLIQUITY:  # do not look at the tip's plane edge-on
        azimuth = math.copysign(_MIN_OBLIQUITY, azimuth)
    direction = np.array([math.cos(_ELEVATION) * math.cos(azimuth), math.cos(_ELEVATION) * math.sin(azimuth),
                          math.sin(_ELEVATION)])
    position = target + distance * direction
    _set_camera(vis, position)
    return Scene(vis=vis, viewer=viewer, robot=robot, analysis=analysis, home=home, targets=targets,
                 configurations=configurations, animation=animation, paths=paths,
                 cutaway=(float(lo), float(hi)), camera=(target, position), owns_server=owns)


# --------------------------------------------------------------------------------------------------------- output


def scene_html(analysis: Analysis, frames: int = DEFAULT_FRAMES, cutaway: bool = True) -> str:
    """A self-contained HTML page of the scene of ``analysis`` (viewer code and scene inlined; works offline).

    A meshcat server is started on 127.0.0.1 for the time it takes to build the page, then stopped.

    Parameters
    ----------
    analysis : Analysis
    frames, cutaway
        See :func:`build_scene`.

    Returns
    -------
    str
    """
    scene = build_scene(analysis, frames=frames, cutaway=cutaway)
    try:
        return scene.vis.static_html()
    finally:
        scene.close()


def write_html(analysis: Analysis, path: str | Path, frames: int = DEFAULT_FRAMES, cutaway: bool = True) -> Path:
    """Write :func:`scene_html` of ``analysis`` to ``path`` (parent folders created) and return the path."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(scene_html(analysis, frames=frames, cutaway=cutaway), encoding="utf-8")
    return path


def show(analysis: Analysis, open_browser: bool = True, frames: int = DEFAULT_FRAMES, cutaway: bool = True) -> str:
    """Serve the scene of ``analysis`` live on 127.0.0.1 and return the viewer's URL.

    The server runs until :func:`stop_servers` is called or the Python process exits. With ``open_browser`` a
    browser tab is opened with :mod:`webbrowser` when a graphical browser is available; having none is not an
    error (console browsers, which would block, are not used).

    Parameters
    ----------
    analysis : Analysis
    open_browser : bool
    frames, cutaway
        See :func:`build_scene`.

    Returns
    -------
    str
        The URL, e.g. ``http://127.0.0.1:7000/static/``.
    """
    scene = build_scene(analysis, frames=frames, cutaway=cutaway)
    _LIVE.append(scene)
    url = scene.url
    if open_browser:
        _open_browser(url)
    return url


def _open_browser(url: str) -> bool:
    """Open ``url`` in a graphical browser if there is one; never raises. True when a browser was asked."""
    try:
        browser = webbrowser.get()
        if isinstance(browser, webbrowser.GenericBrowser) and not isinstance(browser, webbrowser.BackgroundBrowser):
            return False  # a console browser (lynx, w3m...) would take over the terminal until it exits
        return bool(browser.open(url, new=2))
    except Exception:
        return False


def stop_servers() -> int:
    """Stop the meshcat servers started by :func:`show`; return how many were stopped."""
    n = 0
    while _LIVE:
        _LIVE.pop().close()
        n += 1
    return n
