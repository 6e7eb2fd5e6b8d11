"""A meshcat scene of one analysis: the robot, its workspace, the regular workspace, the RDW, the plane of the motion
and a motion, with a page that explains itself.

The scene modules are the only ones of orthorobots that import :mod:`meshcat` (this one, its drawing primitives
:mod:`orthorobots.scene.drawing`, :mod:`orthorobots.scene.page` and :mod:`orthorobots.scene.server`); the geometry is
in :mod:`orthorobots.scene.meshes`, the motion in :mod:`orthorobots.scene.motion`, the camera's framing in
:mod:`orthorobots.scene.camera` and the panel's text in :mod:`orthorobots.scene.panel` (none of which imports
meshcat).

The scene tree, under the visualizer's root (``/meshcat``), holds one node per object so that each can be toggled in
the viewer's "Scene" menu (paths in :data:`PATHS`): the robot (Pinocchio's ``MeshcatVisualizer`` of the URDF
primitives), the workspace envelope, the regular ring and the RDW ring (the half-section's boundary and squares
revolved about the first axis, each with the same quarter cut away, :data:`orthorobots.scene.meshes.CUTAWAY`), the plane
of the motion (azimuth 0) with the singular curves, the boundary and both squares drawn in it, and a floor grid in
length units. The node ``orthorobots`` scales and centres the whole scene for meshcat's camera (its orbit controls
look at the world origin, its far plane is at 100), whatever the design's size.

The motion is a meshcat animation, playing on load, in which the tip runs around the RDW square at azimuth 0
(:func:`orthorobots.scene.motion.motion`). The page has a title and an information panel (design, type, lengths, kmin,
eta,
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
from orthorobots.analysis.pipeline import Analysis
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.model import RobotModel, build_model
from orthorobots.scene import drawing
from orthorobots.scene.meshes import (
    AZIMUTH_STEPS,
    CUTAWAY,
    LAYER_STEP,
    grid_segments,
    in_plane,
    nice_step,
    revolve_curve,
    ring_mesh,
    square_outline,
    workspace_boundary,
)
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
    "rdw_path": f"{ROOT}/section/rdw",
    "section": f"{ROOT}/section/plane",
    "boundary": f"{ROOT}/section/boundary",
    "singular": f"{ROOT}/section/singular",
    "regular_outline": f"{ROOT}/section/regular",
    "grid": f"{ROOT}/grid",
    "task": f"{ROOT}/task",
    "task_outline": f"{ROOT}/section/task",
}
#: Colours of the surfaces (from :mod:`orthorobots.colors`, shared with the figures).
RDW_COLOR = colors.RDW
REGULAR_COLOR = colors.REGULAR
WORKSPACE_COLOR = colors.WORKSPACE
#: Opacities of the surfaces.
OPACITY = {"workspace": 0.14, "regular": 0.3, "rdw": 0.85, "section": 0.22, "task": 0.9}
#: Frame rate of the animation.
FPS = 30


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
        Azimuth range ``(start, stop)`` (radians) cut away from the innermost ring; ``(0, 0)`` when closed.
    camera : tuple of numpy.ndarray
        ``(target, position)`` of the camera in the viewer's world coordinates.
    transform : numpy.ndarray, shape (4, 4)
        Transform of the node ``orthorobots``: design coordinates to the viewer's world coordinates.
    grid_step : float
        Side of a grid square (length units of the design).
    legend : list of dict
        ``{"key", "label", "color", "kind"}`` of each object drawn, ``color`` the ``0xRRGGBB`` of its material.
    title, panel : str
        The page's title and the HTML of its information panel.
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
    transform: np.ndarray
    grid_step: float
    legend: list
    title: str
    panel: str = field(repr=False)

    def html(self) -> str:
        """The self-contained page of the scene (requires the default, recording visualizer)."""
        return self.vis.static_html()


#: Reaches the 3D viewer can draw: meshcat's vertices are float32 (largest about 3.4e38), with room to spare.
VIEWER_RANGE = (1e-30, 1e30)


def build_scene(analysis: Analysis, vis: meshcat.Visualizer | None = None, frames: int = DEFAULT_FRAMES,
                cutaway: bool = True, steps: int = AZIMUTH_STEPS, name: str | None = None,
                play: bool = True, task=None) -> Scene:
    """Draw ``analysis`` in a meshcat visualizer: robot, surfaces, plane of the motion, grid, camera and motion.

    Parameters
    ----------
    analysis : Analysis
    vis : meshcat.Visualizer, optional
        Where to draw; by default a visualizer that records the scene in memory (no server, no socket), whose
        :meth:`Scene.html` is the self-contained page.
    frames : int
        Animation frames along the RDW square (see :func:`orthorobots.scene.motion.motion`).
    cutaway : bool
        Leave the quarter :data:`orthorobots.scene.meshes.CUTAWAY` out of every revolved surface (default); False draws
        closed surfaces.
    steps : int
        Azimuth steps of a full revolution.
    name : str, optional
        The design's name (a preset's name) for the title and the panel.
    play : bool
        Start the animation when the page loads.
    task : ((rho0, rho1), (z0, z1)), optional
        A designer's task rectangle of the half-section (``orthorobots design``): drawn as its revolved ring
        (:data:`orthorobots.colors.TASK`) and as an outline in the plane of the motion.

    Returns
    -------
    Scene

    Examples
    --------
    >>> from orthorobots import preset
    >>> from orthorobots.analysis.pipeline import analyze
    >>> scene = build_scene(analyze(preset("fig4-C"), backend="closed-form"), frames=8, name="fig4-C")
    >>> scene.title
    'orthorobots — fig4-C (type C: r2=1, d4=1.5)'
    >>> "<title>orthorobots — fig4-C" in scene.html()
    True
    """
    if analysis.design is None:
        raise InvalidParameter("design", analysis.label, "a DH design (the 3D scene draws the generated URDF)")
    if not VIEWER_RANGE[0] <= analysis.rho_max <= VIEWER_RANGE[1]:
        raise InvalidParameter("lengths", f"rho_max = {analysis.rho_max:g}",
                               f"a reach from {VIEWER_RANGE[0]:g} to {VIEWER_RANGE[1]:g} for the 3D viewer, which "
                               "draws in single precision (scale the lengths: only their ratios matter)")
    recorder = None
    if vis is None:
        recorder = Recorder()
        vis = meshcat.Visualizer(window=recorder)
    design = analysis.design
    robot = build_model(design)
    visual = robot.visual_model()
    viewer = MeshcatVisualizer(robot.model, visual, visual)
    viewer.initViewer(viewer=vis)
    viewer.loadViewerModel(rootNodeName=PATHS["robot"])
    paths = {"robot": PATHS["robot"]}
    legend = []

    def note(key: str, label: str, color: int, kind: str = "surface") -> None:
        paths[key] = PATHS[key]
        legend.append({"key": key, "label": label, "color": color, "kind": kind})

    rdw, regular = analysis.rdw, analysis.regular
    if rdw.edge > 0:
        home, targets, configurations = motion(analysis, frames)
    else:
        targets, configurations = np.empty((0, 3)), np.empty((0, 3))
        home = home_configuration(analysis)

    boundary = workspace_boundary(analysis.section)
    scale = float(np.hypot(boundary[:, 0].max(), np.abs(boundary[:, 1]).max()))
    start, stop = (CUTAWAY[1], CUTAWAY[0] + 2 * np.pi) if cutaway else (0.0, 2 * np.pi)
    layer = LAYER_STEP if cutaway else 0.0
    vertices, faces = revolve_curve(boundary, start + 2 * layer, stop - 2 * layer, steps,
                                    closed=not design.always_singular)
    note("workspace", "workspace envelope",
         drawing.surface(vis, PATHS["workspace"], vertices, faces, colors.WORKSPACE, OPACITY["workspace"],
                  depth_write=False))
    if regular.edge > 0:
        vertices, faces = ring_mesh(regular, start + layer, stop - layer, steps)
        note("regular", "regular workspace (ring)",
             drawing.surface(vis, PATHS["regular"], vertices, faces, colors.REGULAR, OPACITY["regular"],
                             depth_write=False))
    if rdw.edge > 0:
        vertices, faces = ring_mesh(rdw, start, stop, steps)
        note("rdw", "RDW (ring)",
             drawing.surface(vis, PATHS["rdw"], vertices, faces, colors.RDW, OPACITY["rdw"]))
    if task is not None:
        rect = drawing.Rectangle(*map(float, (*task[0], *task[1])))
        vertices, faces = ring_mesh(rect, start - layer, stop + layer, steps)
        note("task", "task region (ring)",
             drawing.surface(vis, PATHS["task"], vertices, faces, colors.TASK, OPACITY["task"]))

    # The plane of the motion (azimuth 0): a translucent half-plane behind the lines drawn in it.
    zmin, zmax = float(boundary[:, 1].min()), float(boundary[:, 1].max())
    reach = float(boundary[:, 0].max())
    eps = 2e-3 * scale
    plane = in_plane([[0.0, zmin], [reach, zmin], [reach, zmax], [0.0, zmax]], 0.0, -eps)
    note("section", "plane of the motion",
         drawing.surface(vis, PATHS["section"], plane, np.array([[0, 1, 2], [0, 2, 3]]), colors.SECTION_PLANE,
                  OPACITY["section"], depth_write=False))
    closed = boundary if design.always_singular else np.concatenate([boundary, boundary[:1]])
    note("boundary", "workspace boundary", drawing.lines(vis, PATHS["boundary"], [closed],
                                                                colors.WORKSPACE_EDGE, eps), "line")
    singular = analysis.singular.polylines()
    if singular:
        note("singular", "singular curves (det J = 0)", drawing.lines(vis, PATHS["singular"], singular, colors.SINGULAR,
                                                                 2 * eps), "line")
    if regular.edge > 0:
        note("regular_outline", "regular square",
             drawing.lines(vis, PATHS["regular_outline"], [square_outline(regular)], colors.REGULAR, 3 * eps), "line")
    if rdw.edge > 0:
        note("rdw_path", "RDW square: the tip's path",
             drawing.lines(vis, PATHS["rdw_path"], [square_outline(rdw)], colors.RDW_EDGE, 3 * eps), "line")
    if task is not None:
        note("task_outline", "task rectangle",
             drawing.lines(vis, PATHS["task_outline"], [square_outline(rect)], colors.TASK, 4 * eps), "line")

    # A floor grid in length units, under the workspace.
    grid_step = nice_step(reach, 4)
    note("grid", f"grid ({grid_step:g} length units)", drawing.lines_3d(vis, PATHS["grid"],
                                                                           grid_segments(1.05 * reach, grid_step, zmin),
                                                                           colors.GRID), "line")
    for role, label in (("link", "robot: links"), ("axis", "robot: joint axes"), ("tip", "robot: operation point P"),
                        ("base", "robot: pedestal")):
        color = drawing.pinocchio_int(getattr(colors, role.upper()))
        legend.append({"key": f"robot_{role}", "label": label, "color": color, "kind": "surface"})

    viewer.display(home)
    animation = None
    if len(configurations):
        animation = meshcat.animation.Animation(default_framerate=FPS)
        for i, q in enumerate(configurations):
            with animation.at_frame(vis, i) as frame:
                drawing.place_robot(viewer, q, frame)
        vis.set_animation(animation, play=play, repetitions=100000)
        viewer.display(home)  # leave the model's data at the displayed pose

    # Scale and centre the scene for meshcat's camera; frame it from inside the cut-away quarter.
    robot_points = drawing.robot_points_at(robot, viewer, np.concatenate([home[None], configurations]))
    transform, position = drawing.frame_scene(vis, ROOT, [robot_points, grid_segments(1.05 * reach, grid_step, zmin)],
                                      reach, zmin, zmax, scale)

    info = panel_info(analysis, name)
    title = f"orthorobots — {info['label']}"
    panel = panel_html(info, legend, grid_step, max(len(configurations) - 1, 0), FPS, design.always_singular,
                       cutaway)
    if recorder is not None:
        recorder.title, recorder.panel = title, panel
    return Scene(vis=vis, viewer=viewer, robot=robot, analysis=analysis, home=home, targets=targets,
                 configurations=configurations, animation=animation, paths=paths,
                 cutaway=(float(CUTAWAY[0]), float(CUTAWAY[1])) if cutaway else (0.0, 0.0),
                 camera=(np.zeros(3), position), transform=transform, grid_step=grid_step, legend=legend,
                 title=title, panel=panel)


# --------------------------------------------------------------------------------------------------------- output


def scene_html(analysis: Analysis, frames: int = DEFAULT_FRAMES, cutaway: bool = True, name: str | None = None,
               task=None) -> str:
    """A self-contained HTML page of the scene of ``analysis`` (viewer code and scene inlined; works offline).

    No server is started: the scene is recorded in memory.

    Parameters
    ----------
    analysis : Analysis
    frames, cutaway, name, task
        See :func:`build_scene`.

    Returns
    -------
    str
    """
    return build_scene(analysis, frames=frames, cutaway=cutaway, name=name, task=task).html()


def write_html(analysis: Analysis, path: str | Path, frames: int = DEFAULT_FRAMES, cutaway: bool = True,
               name: str | None = None, task=None) -> Path:
    """Write :func:`scene_html` of ``analysis`` to ``path`` (parent folders created; checked first by
    :func:`orthorobots._paths.check_output_path`) and return the path."""
    path = check_output_path(path, "path")
    page = scene_html(analysis, frames=frames, cutaway=cutaway, name=name, task=task)
    path = check_output_path(path, "path", create_parents=True)
    path.write_text(page, encoding="utf-8")
    return path
