"""A meshcat scene of one analysis: the robot, its workspace, the regular workspace, the RDW, the plane of the motion
and a motion, with a page that explains itself.

The scene modules are the only ones of orthorobots that import :mod:`meshcat` (this one, its drawing primitives
:mod:`orthorobots.scene.drawing`, :mod:`orthorobots.scene.page` and :mod:`orthorobots.scene.server`); the geometry is
in :mod:`orthorobots.scene.meshes`, the motion in :mod:`orthorobots.scene.motion`, a robot chain's poses in
:mod:`orthorobots.scene.chain_pose`, the camera's framing in :mod:`orthorobots.scene.camera` and the panel's text in
:mod:`orthorobots.scene.panel` (none of which imports meshcat).

Everything section-derived is drawn from the analysis's :class:`~orthorobots.analysis.geometry.SectionGeometry`
(the object ``analyze --export`` writes and the figures draw): the envelope revolves its boundary curves, the plane
of the motion holds its boundary, singular and ``k^-1 = kmin`` curves, its squares and the points where each touches
what limits it, and each isolated singular point revolves to a circle.

The scene tree, under the visualizer's root (``/meshcat``), holds one node per object so that each can be toggled in
the viewer's "Scene" menu (paths in :data:`PATHS`): the robot (a design: Pinocchio's ``MeshcatVisualizer`` of its
URDF's primitives, made thicker; a robot chain: its links, joint axes and operation point, :class:`StickRobot`), the
workspace envelope (drawn from inside: only the faces towards the workspace, so it never hides what it holds), the
regular ring and the RDW ring, the plane of the motion (azimuth 0) with the curves and squares drawn in it, a floor
grid, an axis triad at the foot of the first joint axis and a scale bar in length units. The revolved surfaces leave
out the same range of azimuths, the quarter :data:`orthorobots.scene.meshes.CUTAWAY` widened to hold the robot's
every pose (:func:`~orthorobots.scene.meshes.cutaway_around`). The node ``orthorobots`` scales and centres the whole
scene for meshcat's camera (its orbit controls look at the world origin, its far plane is at 100), whatever the
design's size, framed on what is drawn (the envelope, the robot, the plane of the motion).

The motion is a meshcat animation, playing on load, in which the tip runs around the RDW square at azimuth 0
(:func:`orthorobots.scene.motion.motion`). The page has a title (the same as the figures': the preset's name and
:func:`~orthorobots.analysis.report.analysis_label`) and an information panel (design or chain, lengths, kmin, eta,
a_RDW, a_regular, rho_max, the grid's step, a legend whose swatches are the scene's material colours, and a
Play/Pause button).

:func:`scene_html` and :func:`write_html` give a self-contained page (meshcat bundles its viewer; no network and no
server: the scene is recorded in memory); :func:`orthorobots.scene.live.show` serves it live from
:class:`orthorobots.scene.server.MeshcatServer`, on 127.0.0.1 unless another host is asked for.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from orthorobots import colors
from orthorobots._paths import check_output_path
from orthorobots.analysis.geometry import section_geometry
from orthorobots.analysis.pipeline import Analysis
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.model import RobotModel, build_model
from orthorobots.scene import drawing, layers
from orthorobots.scene.meshes import AZIMUTH_STEPS, LAYER_STEP, cutaway_around, in_plane, ring_mesh
from orthorobots.scene.motion import DEFAULT_FRAMES, home_configuration, motion
from orthorobots.scene.page import Recorder
from orthorobots.scene.panel import panel_html, panel_info

with warnings.catch_warnings():  # meshcat imports the deprecated zmq.eventloop.ioloop
    warnings.filterwarnings("ignore", category=DeprecationWarning, module=r"zmq(\..*)?")
    import meshcat
    import meshcat.animation
    from pinocchio.visualize import MeshcatVisualizer

__all__ = ["DEFAULT_FRAMES", "FPS", "OPACITY", "PATHS", "RDW_COLOR", "REGULAR_COLOR", "ROOT", "WORKSPACE_COLOR",
           "Scene", "build_scene", "panel_info", "scene_html", "write_html"]

#: Name of the scene-tree folder that holds every object of the scene.
ROOT = "orthorobots"
#: Scene-tree paths of the objects, relative to the visualizer's root.
PATHS = {
    "robot": f"{ROOT}/robot",
    "workspace": f"{ROOT}/workspace",
    "regular": f"{ROOT}/regular",
    "rdw": f"{ROOT}/rdw",
    "isolated": f"{ROOT}/isolated",
    "rdw_path": f"{ROOT}/section/rdw",
    "section": f"{ROOT}/section/plane",
    "boundary": f"{ROOT}/section/boundary",
    "singular": f"{ROOT}/section/singular",
    "kmin": f"{ROOT}/section/kmin",
    "regular_outline": f"{ROOT}/section/regular",
    "limits": f"{ROOT}/section/limits",
    "grid": f"{ROOT}/grid",
    "triad": f"{ROOT}/triad",
    "scale_bar": f"{ROOT}/scale_bar",
    "task": f"{ROOT}/task",
    "task_outline": f"{ROOT}/section/task",
}
#: Colours of the surfaces (from :mod:`orthorobots.colors`, shared with the figures).
RDW_COLOR = colors.RDW
REGULAR_COLOR = colors.REGULAR
WORKSPACE_COLOR = colors.WORKSPACE
#: Opacities of the surfaces (``"workspace"``: the translucent envelope of an always-singular design and of the
#: studio's view; ``show`` draws every other envelope opaque, its inside faces only, :data:`ENVELOPE_OPACITY`).
OPACITY = {"workspace": 0.14, "regular": 0.3, "rdw": 0.85, "section": 0.22, "task": 0.9}
ENVELOPE_OPACITY = 1.0
#: Frame rate of the animation.
FPS = 30
#: How much thicker than in its URDF the 3D scene draws a design's links (and a chain's, against its length).
ROBOT_THICKNESS = 1.8
CHAIN_RADIUS = 0.035


@dataclass
class Scene:
    """What :func:`build_scene` put in a visualizer.

    Attributes
    ----------
    vis : meshcat.Visualizer
    viewer : pinocchio.visualize.MeshcatVisualizer or StickRobot
        What draws the robot: Pinocchio's visualizer of a design's URDF (its ``viewer`` is ``vis``), or a robot
        chain's :class:`~orthorobots.scene.drawing.StickRobot`.
    robot : RobotModel or None
        A design's model (None for a robot chain).
    analysis : Analysis
    geometry : SectionGeometry
        What the section-derived objects are drawn from.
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
        Azimuth range ``(start, stop)`` (radians) cut away from the innermost ring; ``(0, 0)`` when closed.
    camera : tuple of numpy.ndarray
        ``(target, position)`` of the camera in the viewer's world coordinates.
    transform : numpy.ndarray, shape (4, 4)
        Transform of the node ``orthorobots``: design coordinates to the viewer's world coordinates.
    grid_step : float
        Side of a grid square and length of the scale bar (length units of the design).
    legend : list of dict
        ``{"key", "label", "color", "kind"}`` of each object drawn, ``color`` the ``0xRRGGBB`` of its material.
    title, panel : str
        The page's title and the HTML of its information panel.
    robot_points : numpy.ndarray, shape (m, 3)
        Points of the robot over its poses (design coordinates): what the cut-away holds.
    """

    vis: meshcat.Visualizer
    viewer: object
    robot: RobotModel | None
    analysis: Analysis = field(repr=False)
    geometry: object = field(repr=False)
    home: np.ndarray
    targets: np.ndarray
    configurations: np.ndarray
    animation: meshcat.animation.Animation | None
    paths: dict
    cutaway: tuple[float, float]
    camera: tuple[np.ndarray, np.ndarray]
    transform: np.ndarray
    grid_step: float
    legend: list
    title: str
    panel: str = field(repr=False)
    robot_points: np.ndarray = field(default=None, repr=False)

    def html(self) -> str:
        """The self-contained page of the scene (requires the default, recording visualizer)."""
        return self.vis.static_html()


#: Reaches the 3D viewer can draw: meshcat's vertices are float32 (largest about 3.4e38), with room to spare.
VIEWER_RANGE = (1e-30, 1e30)


def _robot(analysis, vis):
    """The robot's drawer, its model (a design's) and ``(roles, colour)`` of its legend entries."""
    if analysis.design is not None:
        robot = build_model(analysis.design)
        visual = robot.visual_model()
        drawing.thicken(visual, ROBOT_THICKNESS)
        viewer = MeshcatVisualizer(robot.model, visual, visual)
        viewer.initViewer(viewer=vis)
        viewer.loadViewerModel(rootNodeName=PATHS["robot"])
        return viewer, robot, drawing.pinocchio_int
    chain = analysis.workspace
    origins, _ = _chain_origins(chain)
    radius = CHAIN_RADIUS * ROBOT_THICKNESS * float(np.linalg.norm(np.diff(origins, axis=0), axis=1).max())
    return drawing.StickRobot(vis, PATHS["robot"], chain.geometry, radius), None, colors.to_int


def _chain_origins(chain):
    from orthorobots.scene.chain_pose import chain_pose

    return chain_pose(chain.geometry, np.zeros(3))


def build_scene(analysis: Analysis, vis: meshcat.Visualizer | None = None, frames: int = DEFAULT_FRAMES,
                cutaway: bool = True, steps: int = AZIMUTH_STEPS, name: str | None = None,
                play: bool = True, task=None, geometry=None) -> Scene:
    """Draw ``analysis`` in a meshcat visualizer: robot, surfaces, plane of the motion, grid, camera and motion.

    Parameters
    ----------
    analysis : Analysis
        Of a design or of a robot chain (``analyze(chain_from_robot("ur5"))``).
    vis : meshcat.Visualizer, optional
        Where to draw; by default a visualizer that records the scene in memory (no server, no socket), whose
        :meth:`Scene.html` is the self-contained page.
    frames : int
        Animation frames along the RDW square (see :func:`orthorobots.scene.motion.motion`).
    cutaway : bool
        Leave a range of azimuths out of every revolved surface (default: the quarter
        :data:`orthorobots.scene.meshes.CUTAWAY` and the robot's poses); False draws closed surfaces.
    steps : int
        Azimuth steps of a full revolution.
    name : str, optional
        The design's name (a preset's name) for the title and the panel.
    play : bool
        Start the animation when the page loads.
    task : ((rho0, rho1), (z0, z1)), optional
        A designer's task rectangle of the half-section (``orthorobots design``): drawn as its revolved ring
        (:data:`orthorobots.colors.TASK`) and as an outline in the plane of the motion.
    geometry : SectionGeometry, optional
        The analysis's :func:`~orthorobots.analysis.geometry.section_geometry`, when the caller has it.

    Returns
    -------
    Scene

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis.pipeline import analyze
    >>> scene = build_scene(analyze(preset("fig4-C"), backend="closed-form"), frames=8, name="fig4-C")
    >>> scene.title
    'orthorobots — fig4-C (type C: r2 = 1, d4 = 1.5)'
    >>> "<title>orthorobots — fig4-C" in scene.html()
    True
    """
    if not VIEWER_RANGE[0] <= analysis.rho_max <= VIEWER_RANGE[1]:
        raise InvalidParameter("lengths", f"rho_max = {analysis.rho_max:g}",
                               f"a reach from {VIEWER_RANGE[0]:g} to {VIEWER_RANGE[1]:g} for the 3D viewer, which "
                               "draws in single precision (scale the lengths: only their ratios matter)")
    geometry = section_geometry(analysis) if geometry is None else geometry
    recorder = None
    if vis is None:
        recorder = Recorder()
        vis = meshcat.Visualizer(window=recorder)
    viewer, robot, robot_color = _robot(analysis, vis)
    paths = {"robot": PATHS["robot"]}
    legend = []

    def note(key: str, label: str, color: int, kind: str = "surface") -> None:
        paths[key] = PATHS[key]
        legend.append({"key": key, "label": label, "color": color, "kind": kind})

    rdw, regular = geometry.squares["rdw"], geometry.squares["regular"]
    if rdw.edge > 0:
        home, targets, configurations = motion(analysis, frames)
    else:
        targets, configurations = np.empty((0, 3)), np.empty((0, 3))
        home = home_configuration(analysis)
    poses = np.concatenate([home[None], configurations])
    if robot is not None:
        robot_points = drawing.robot_points_at(robot, viewer, poses)
    else:
        robot_points = viewer.points(poses)

    curves = [c for c in geometry.curves["boundary"] if len(c) > 1]
    reach = max(float(np.max(c[:, 0])) for c in curves)
    zmin = min(float(np.min(c[:, 1])) for c in curves)
    zmax = max(float(np.max(c[:, 1])) for c in curves)
    scale = float(np.hypot(reach, max(abs(zmin), abs(zmax))))
    cut = cutaway_around(robot_points, reach) if cutaway else (0.0, 0.0)
    start, stop = (cut[1], cut[0] + 2 * np.pi) if cutaway else (0.0, 2 * np.pi)
    layer = LAYER_STEP if cutaway else 0.0

    always_singular = analysis.design is not None and analysis.design.always_singular
    layers.envelope(vis, PATHS["workspace"], analysis, curves, (start + 2 * layer, stop - 2 * layer), steps, note,
                    ENVELOPE_OPACITY if not always_singular else OPACITY["workspace"])
    if regular.edge > 0:
        vertices, faces = ring_mesh(regular, start + layer, stop - layer, steps)
        note("regular", "regular workspace (ring)",
             drawing.surface(vis, PATHS["regular"], vertices, faces, colors.REGULAR, OPACITY["regular"],
                             depth_write=False))
    if rdw.edge > 0:
        vertices, faces = ring_mesh(rdw, start, stop, steps)
        note("rdw", "RDW (ring)", drawing.surface(vis, PATHS["rdw"], vertices, faces, colors.RDW, OPACITY["rdw"]))
    if task is not None:
        rect = drawing.Rectangle(*map(float, (*task[0], *task[1])))
        vertices, faces = ring_mesh(rect, start - layer, stop + layer, steps)
        note("task", "task region (ring)",
             drawing.surface(vis, PATHS["task"], vertices, faces, colors.TASK, OPACITY["task"]))
    if len(geometry.isolated):
        note("isolated", "isolated singular point, revolved: a circle",
             layers.isolated_circles(vis, PATHS["isolated"], geometry.isolated, 4e-3 * scale, steps))
    layers.section_plane(vis, PATHS, analysis, geometry, curves, (reach, zmin, zmax), 2e-3 * scale, note,
                         rect if task is not None else None)
    grid_step, bar = layers.floor_marks(vis, PATHS, reach, zmin - 0.02 * scale, scale, note)
    for role, label in (("link", "robot: links"), ("axis", "robot: joint axes"), ("tip", "robot: operation point P"),
                        ("base", "robot: pedestal")):
        legend.append({"key": f"robot_{role}", "label": label, "color": robot_color(getattr(colors, role.upper())),
                       "kind": "surface"})

    viewer.display(home)
    animation = None
    if len(configurations):
        animation = meshcat.animation.Animation(default_framerate=FPS)
        for i, q in enumerate(configurations):
            with animation.at_frame(vis, i) as frame:
                if robot is not None:
                    drawing.place_robot(viewer, q, frame)
                else:
                    viewer.display(q, frame)
        vis.set_animation(animation, play=play, repetitions=100000)
        viewer.display(home)  # leave the model's data at the displayed pose

    # Scale and centre the scene for meshcat's camera, framed on what is drawn: the envelope (where it is not cut
    # away), the boundary in the plane of the motion, the robot and the scale bar.
    sample = np.concatenate([c[:: max(len(c) // 60, 1)] for c in curves])
    phi = np.linspace(start + 2 * layer, stop - 2 * layer, 25) if cutaway else np.linspace(0, 2 * np.pi, 25)
    shell = np.concatenate([np.column_stack([sample[:, 0] * np.cos(p), sample[:, 0] * np.sin(p), sample[:, 1]])
                            for p in phi])
    transform, position = drawing.frame_scene(vis, ROOT, [shell, in_plane(sample), robot_points, bar], scale)

    info = panel_info(analysis, name)
    title = f"orthorobots — {info['label']}"
    panel = panel_html(info, legend, grid_step, max(len(configurations) - 1, 0), FPS, always_singular, cut)
    if recorder is not None:
        recorder.title, recorder.panel = title, panel
    return Scene(vis=vis, viewer=viewer, robot=robot, analysis=analysis, geometry=geometry, home=home,
                 targets=targets, configurations=configurations, animation=animation, paths=paths,
                 cutaway=(float(cut[0]), float(cut[1])), camera=(np.zeros(3), position), transform=transform,
                 grid_step=grid_step, legend=legend, title=title, panel=panel, robot_points=robot_points)


# --------------------------------------------------------------------------------------------------------- output


def scene_html(analysis: Analysis, frames: int = DEFAULT_FRAMES, cutaway: bool = True, name: str | None = None,
               task=None, geometry=None) -> str:
    """A self-contained HTML page of the scene of ``analysis`` (viewer code and scene inlined; works offline).

    No server is started: the scene is recorded in memory.

    Parameters
    ----------
    analysis : Analysis
    frames, cutaway, name, task, geometry
        See :func:`build_scene`.

    Returns
    -------
    str
    """
    return build_scene(analysis, frames=frames, cutaway=cutaway, name=name, task=task, geometry=geometry).html()


def write_html(analysis: Analysis, path: str | Path, frames: int = DEFAULT_FRAMES, cutaway: bool = True,
               name: str | None = None, task=None, geometry=None) -> Path:
    """Write :func:`scene_html` of ``analysis`` to ``path`` (parent folders created; checked first by
    :func:`orthorobots._paths.check_output_path`) and return the path."""
    path = check_output_path(path, "path")
    page = scene_html(analysis, frames=frames, cutaway=cutaway, name=name, task=task, geometry=geometry)
    path = check_output_path(path, "path", create_parents=True)
    path.write_text(page, encoding="utf-8")
    return path
