"""The section-derived objects of the 3D scene and the floor's marks, drawn by
:func:`orthorobots.scene.scene.build_scene` from the analysis's
:class:`~orthorobots.analysis.geometry.SectionGeometry`: the envelope, the isolated singular circles, the plane of
the motion with its curves, squares and touching points, the floor grid, the axis triad and the scale bar.

Each function draws through :mod:`orthorobots.scene.drawing` (this module does not import meshcat) and records its
legend entries with ``note(key, label, colour, kind)``.
"""

from __future__ import annotations

import numpy as np

from orthorobots import colors
from orthorobots.scene import drawing
from orthorobots.scene.camera import AZIMUTH, ELEVATION
from orthorobots.scene.meshes import (
    facing,
    grid_segments,
    in_plane,
    nice_step,
    orient_reachable_left,
    revolve_curve,
    ring_mesh,
    square_outline,
)

__all__ = ["count_of", "envelope", "floor_marks", "isolated_circles", "merge_meshes", "section_plane"]


def count_of(analysis):
    """``count(rho, z)``: the number of IK solutions of points (the closed form, or the chain's numeric IK)."""
    if analysis.design is not None:
        from orthorobots.robot.ik import section_ik

        return lambda rho, z: section_ik(analysis.design, rho, z)[2]
    return lambda rho, z: analysis.workspace.section_ik(rho, z)[2]


def merge_meshes(meshes) -> tuple[np.ndarray, np.ndarray]:
    """One ``(vertices, faces)`` of several."""
    offsets = np.cumsum([0] + [len(v) for v, _ in meshes])
    return (np.concatenate([v for v, _ in meshes]),
            np.concatenate([f + o for (_, f), o in zip(meshes, offsets, strict=False)]))


def envelope(vis, path: str, analysis, curves, azimuths, steps: int, note, opacity: float) -> None:
    """The workspace envelope: the boundary curves revolved over ``azimuths`` ``(start, stop)``, each oriented with
    the reachable side on its left (:func:`~orthorobots.scene.meshes.orient_reachable_left`) and drawn with its
    faces towards the inside only (opaque), so that the far walls show in the envelope's colour and the near ones
    hide nothing. An always-singular design's sphere has no inside: translucent, both sides (``opacity < 1``)."""
    oriented = orient_reachable_left(curves, count_of(analysis), 1e-5 * analysis.rho_max)
    meshes = []
    for curve in oriented:
        closed = len(curve) > 3 and bool(np.allclose(curve[0], curve[-1]))
        meshes.append(revolve_curve(curve[:-1] if closed else curve, *azimuths, steps, closed=closed))
    vertices, faces = merge_meshes(meshes)
    if opacity < 1.0:
        value = drawing.surface(vis, path, vertices, faces, colors.WORKSPACE, opacity, depth_write=False)
        note("workspace", "workspace envelope", value)
    else:
        value = drawing.surface(vis, path, vertices, faces, colors.WORKSPACE, opacity, side=drawing.FRONT)
        note("workspace", "workspace envelope (its far walls, seen from inside)", value)


def isolated_circles(vis, path: str, points, size: float, steps: int) -> int:
    """Each isolated singular point ``(rho, z)`` of the section revolved: a thin ring of half-width ``size`` (a
    circle of singular points in space), in the singular curves' colour; its ``0xRRGGBB``."""
    meshes = [ring_mesh(drawing.Rectangle(r - size, r + size, z - size, z + size), 0.0, 2 * np.pi, steps)
              for r, z in points]
    return drawing.surface(vis, path, *merge_meshes(meshes), colors.SINGULAR, 1.0)


def section_plane(vis, paths: dict, analysis, geometry, curves, extent, eps: float, note, task=None) -> None:
    """The plane of the motion (azimuth 0), translucent, with the geometry's boundary, singular and
    ``k^-1 = kmin`` curves, its squares and the points where each touches what limits it drawn in it (each a little
    towards the camera)."""
    reach, zmin, zmax = extent
    plane = in_plane([[0.0, zmin], [reach, zmin], [reach, zmax], [0.0, zmax]], 0.0, -eps)
    note("section", "plane of the motion",
         drawing.surface(vis, paths["section"], plane, np.array([[0, 1, 2], [0, 2, 3]]), colors.SECTION_PLANE,
                         0.22, depth_write=False))
    note("boundary", "workspace boundary",
         drawing.lines(vis, paths["boundary"], curves, colors.WORKSPACE_EDGE, eps), "line")
    if geometry.curves["singular"]:
        note("singular", "singular curves inside the workspace (det J = 0)",
             drawing.lines(vis, paths["singular"], geometry.curves["singular"], colors.SINGULAR, 2 * eps), "line")
    if geometry.curves["kmin"]:
        note("kmin", f"k⁻¹ = k⁻¹min = {analysis.kmin:g}",
             drawing.lines(vis, paths["kmin"], geometry.curves["kmin"], colors.KINV_LEVEL, 2 * eps), "line")
    regular, rdw = geometry.squares["regular"], geometry.squares["rdw"]
    if regular.edge > 0:
        note("regular_outline", "regular square",
             drawing.lines(vis, paths["regular_outline"], [square_outline(regular)], colors.REGULAR, 3 * eps), "line")
    if rdw.edge > 0:
        note("rdw_path", "RDW square: the tip's path",
             drawing.lines(vis, paths["rdw_path"], [square_outline(rdw)], colors.RDW_EDGE, 3 * eps), "line")
    touches = [(t.point, name) for name in ("regular", "rdw") for t in geometry.squares[name].limits]
    for k, (point, square) in enumerate(touches):
        color = colors.REGULAR_EDGE if square == "regular" else colors.RDW_EDGE
        drawing.ball(vis, f"{paths['limits']}/{k}", in_plane(point, 0.0, 4 * eps)[0], 3 * eps, color)
    if touches:
        note("limits", "where a square touches what limits it (balls in the square's colour)",
             colors.to_int(colors.RDW_EDGE))
    if task is not None:
        note("task_outline", "task rectangle",
             drawing.lines(vis, paths["task_outline"], [square_outline(task)], colors.TASK, 4 * eps), "line")


def floor_marks(vis, paths: dict, reach: float, floor: float, scale: float, note) -> tuple[float, np.ndarray]:
    """A floor grid in length units at height ``floor`` (under the workspace), an axis triad at the foot of the
    first joint axis and a scale bar of one grid step under the plane of the motion's outer edge; their labels face
    the camera. Returns the step and the bar's ends."""
    step = nice_step(reach, 4)
    note("grid", f"grid ({step:g} length units)",
         drawing.lines_3d(vis, paths["grid"], grid_segments(1.05 * reach, step, floor), colors.GRID), "line")
    toward = np.array([np.cos(ELEVATION) * np.cos(AZIMUTH), np.cos(ELEVATION) * np.sin(AZIMUTH), np.sin(ELEVATION)])
    turn = facing(toward)
    note("triad", "axes x, y, z of the base (x towards the plane of the motion, z along the first joint axis)",
         drawing.triad(vis, paths["triad"], (0.0, 0.0, floor), step, 2.5e-3 * scale, turn), "line")
    bar = np.array([[reach - 1.2 * step, 0.02 * reach, floor], [reach - 0.2 * step, 0.02 * reach, floor]])
    note("scale_bar", f"scale bar: {step:g} length units",
         drawing.scale_bar(vis, paths["scale_bar"], bar, f"{step:g}", 2.5e-3 * scale, turn), "line")
    return step, bar
