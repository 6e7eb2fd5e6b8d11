"""The meshcat scene: scene tree, self-contained page, animation kinematics, and a real headless-Chromium render."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from PIL import Image

from orthorobots import colors, preset
from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.squares import Square
from orthorobots.exceptions import InvalidParameter, OrthorobotsError
from orthorobots.robot.design import Design
from orthorobots.robot.urdf import LINK_COLORS, TIP_FRAME
from orthorobots.scene import camera as camera_mod
from orthorobots.scene import meshes
from orthorobots.scene import motion as motion_mod
from orthorobots.scene import scene as scene_mod

ROOT = Path(__file__).resolve().parent.parent
ARTIFACTS = ROOT / "test-artifacts"
COMMAND = re.compile(r'fetch\("data:application/octet-binary;base64,([A-Za-z0-9+/=]+)"\)')


def commands(html: str) -> list[dict]:
    """The meshcat commands embedded in a static page, decoded."""
    return [umsgpack.unpackb(base64.b64decode(blob)) for blob in COMMAND.findall(html)]


def perimeter_distance(square: Square, rho, z) -> np.ndarray:
    """Distance from ``(rho, z)`` to the boundary of ``square`` along the worse axis (0 on the perimeter)."""
    rc, zc = square.center
    return np.abs(np.maximum(np.abs(np.asarray(rho) - rc), np.abs(np.asarray(z) - zc)) - square.half)


@pytest.fixture(scope="module")
def analysis():
    return analyze(preset("fig12-C"), backend="closed-form")


@pytest.fixture(scope="module")
def scene(analysis):
    return scene_mod.build_scene(analysis, name="fig12-C")


@pytest.fixture(scope="module")
def html(scene):
    return scene.vis.static_html()


@pytest.fixture(scope="module")
def decoded(html):
    return commands(html)


# ----------------------------------------------------------------------------------------------- geometry helpers


def test_ring_mesh_has_the_square_cross_section():
    square = Square(center=(2.0, 0.5), edge=1.0)
    for start, stop in ((0.0, 2 * np.pi), (0.5, 5.0)):
        vertices, faces = meshes.ring_mesh(square, start, stop, steps=48)
        rho = np.hypot(vertices[:, 0], vertices[:, 1])
        assert rho.min() == pytest.approx(1.5) and rho.max() == pytest.approx(2.5)
        assert vertices[:, 2].min() == pytest.approx(0.0) and vertices[:, 2].max() == pytest.approx(1.0)
        assert faces.min() == 0 and faces.max() == len(vertices) - 1
        # every vertex lies on the boundary of the square in its (rho, z) plane
        assert np.all(perimeter_distance(square, rho, vertices[:, 2]) < 1e-12)
    phi = np.mod(np.arctan2(vertices[:, 1], vertices[:, 0]), 2 * np.pi)
    assert phi.min() == pytest.approx(0.5) and phi.max() == pytest.approx(5.0)


def _edge_counts(faces):
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    return np.unique(edges, axis=0, return_counts=True)[1]


def test_revolved_curve_is_closed():
    curve = np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]])
    vertices, faces = meshes.revolve_curve(curve, steps=12)
    assert vertices.shape == (48, 3) and faces.shape == (96, 3)
    assert np.all(_edge_counts(faces) == 2)  # a closed surface: every edge is shared by exactly two triangles


def test_partial_revolution_spans_its_azimuths_and_has_a_free_rim():
    curve = np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]])
    start, stop = meshes.CUTAWAY[1], 2 * np.pi
    vertices, faces = meshes.revolve_curve(curve, start, stop, steps=12)
    phi = np.mod(np.arctan2(vertices[:, 1], vertices[:, 0]), 2 * np.pi)
    phi[phi < 1e-9] = 2 * np.pi
    assert phi.min() == pytest.approx(start) and phi.max() == pytest.approx(stop)
    counts = _edge_counts(faces)
    assert np.sum(counts == 1) == 2 * len(curve)  # the two cut rims are open: each of their edges is used once
    assert faces.max() == len(vertices) - 1


def test_grid_segments_are_round_and_in_length_units():
    segments = meshes.grid_segments(8.4, 2.0, -3.0)
    assert np.all(segments[:, 2] == -3.0)
    assert np.hypot(segments[:, 0], segments[:, 1]).max() <= 8.4 + 1e-12
    ticks = np.unique(np.round(np.concatenate([segments[0::4, 0], segments[2::4, 1]]), 9))
    assert np.allclose(ticks, np.arange(-8, 9, 2.0))
    assert meshes.nice_step(8.0) == 2.0 and meshes.nice_step(0.3) == 0.1 and meshes.nice_step(40.0) == 10.0


@pytest.mark.parametrize("length", [0.0, -1.0, float("nan"), float("inf")])
def test_nice_step_refuses_a_length_that_is_not_finite_and_positive(length):
    with pytest.raises(InvalidParameter, match=r"length=.* is not allowed: a finite number > 0"):
        meshes.nice_step(length)


def test_in_plane_puts_points_at_their_azimuth():
    pts = meshes.in_plane([[2.0, 1.0]], azimuth=np.pi / 2, offset=0.5)
    assert np.allclose(pts, [[-0.5, 2.0, 1.0]])
    assert np.allclose(meshes.in_plane([[3.0, -1.0]]), [[3.0, 0.0, -1.0]])


def test_boundary_curves_are_oriented_with_the_workspace_on_their_left():
    """The envelope revolves the geometry's boundary curves, each turned so that the reachable side is on its left:
    the type C lune, one curve given either way round, comes out the same way round."""
    from orthorobots.analysis.geometry import section_geometry
    from orthorobots.robot.ik import section_ik

    a = analyze(Design(r2=1.0, d4=1.5), backend="closed-form", resolution=32)  # the paper's Fig. 4
    curves = section_geometry(a).curves["boundary"]

    def count(rho, z):
        return section_ik(a.design, rho, z)[2]

    for given in (curves, [c[::-1] for c in curves]):
        for line in meshes.orient_reachable_left(given, count, 1e-4):
            mid = len(line) // 2
            t = line[mid + 1] - line[mid - 1]
            left = line[mid] + 1e-3 * np.array([-t[1], t[0]]) / np.hypot(*t)
            right = line[mid] - 1e-3 * np.array([-t[1], t[0]]) / np.hypot(*t)
            assert count([left[0]], [left[1]])[0] > 0 and count([right[0]], [right[1]])[0] == 0


def test_the_cutaway_holds_the_quarter_and_the_robot_but_not_what_lies_behind_the_axis():
    reach = 1.0
    assert meshes.cutaway_around(np.empty((0, 3)), reach) == meshes.CUTAWAY
    near_axis = np.array([[0.01, -0.01, 0.0]])  # too close to the axis to matter
    assert meshes.cutaway_around(near_axis, reach) == meshes.CUTAWAY
    phi = np.radians([-30.0, 40.0, 120.0])
    start, stop = meshes.cutaway_around(np.column_stack([np.cos(phi), np.sin(phi), np.zeros(3)]), reach)
    assert start == pytest.approx(np.radians(-30) - meshes.CUT_MARGIN)
    assert stop == pytest.approx(np.radians(120) + meshes.CUT_MARGIN)
    behind = np.array([[-1.0, -0.05, 0.0]])  # azimuth about -177 degrees: no cut within the limits holds it
    assert meshes.cutaway_around(behind, reach) == meshes.CUTAWAY


def test_a_label_faces_the_camera():
    turn = meshes.facing([1.0, 1.0, 1.0])
    assert np.allclose(turn.T @ turn, np.eye(3)) and np.linalg.det(turn) == pytest.approx(1.0)
    assert np.allclose(turn[:, 2], np.array([1.0, 1.0, 1.0]) / np.sqrt(3))
    assert turn[2, 0] == pytest.approx(0.0) and turn[2, 1] > 0  # its x axis level, its y axis up


# ----------------------------------------------------------------------------------------------- the scene


def _objects(decoded):
    return {c["path"]: c for c in decoded if c["type"] == "set_object"}


def _positions(command) -> np.ndarray:
    """Vertex positions of a decoded set_object command (meshcat packs them as a float32 msgpack extension)."""
    array = command["object"]["geometries"][0]["data"]["attributes"]["position"]["array"]
    assert array.type == 0x17  # Float32Array
    return np.frombuffer(array.data, dtype=np.float32).astype(float).reshape(-1, 3)


def _material_color(command) -> int:
    (material,) = command["object"]["materials"]
    return material["color"]


def test_scene_tree_paths_are_in_the_page(scene, decoded):
    objects = _objects(decoded)
    expected = {"robot", "workspace", "regular", "rdw", "rdw_path", "section", "boundary", "kmin", "limits",
                "regular_outline", "grid", "triad", "scale_bar"}
    assert set(scene.paths) == expected  # fig12-C has no interior singular curve and no isolated singular point
    for name in expected - {"robot"}:
        path = f"/meshcat/{scene_mod.PATHS[name]}"
        assert path in objects or any(p.startswith(path + "/") for p in objects), name
    visuals = [g.name for g in scene.viewer.visual_model.geometryObjects]
    assert len(visuals) >= 5
    for name in visuals:
        assert f"/meshcat/{scene_mod.PATHS['robot']}/visuals/{name}" in objects


def test_every_object_uses_the_shared_colour_scheme(decoded):
    objects = _objects(decoded)
    expected = {"workspace": colors.WORKSPACE, "regular": colors.REGULAR, "rdw": colors.RDW,
                "section": colors.SECTION_PLANE, "boundary": colors.WORKSPACE_EDGE, "kmin": colors.KINV_LEVEL,
                "regular_outline": colors.REGULAR, "rdw_path": colors.RDW_EDGE, "grid": colors.GRID}
    for name, rgb in expected.items():
        assert _material_color(objects[f"/meshcat/{scene_mod.PATHS[name]}"]) == colors.to_int(rgb), name
    (material,) = objects[f"/meshcat/{scene_mod.PATHS['rdw']}"]["object"]["materials"]
    assert 0.5 <= material["opacity"] < 1.0
    # the envelope is opaque and drawn from inside (front faces, towards the workspace): in its own colour, hiding
    # nothing it holds
    (material,) = objects[f"/meshcat/{scene_mod.PATHS['workspace']}"]["object"]["materials"]
    assert material["opacity"] == 1.0 and material["side"] == 0 and not material["transparent"]
    assert scene_mod.RDW_COLOR == colors.RDW  # the figures draw the RDW with the same colour


def test_legend_swatches_are_the_drawn_material_colours(scene, decoded):
    objects = _objects(decoded)
    legend = {item["key"]: item["color"] for item in scene.legend}
    for key, path in scene.paths.items():
        if key == "robot":
            continue
        path = f"/meshcat/{path}"
        if path in objects:
            assert legend[key] == _material_color(objects[path]), key
        else:  # a folder of objects (the touching balls, the triad, the scale bar): its swatch is one of theirs
            found = {_material_color(c) for p, c in objects.items() if p.startswith(path + "/")
                     and c["object"]["materials"][0].get("map") is None}
            assert legend[key] in found, (key, found)
    robot = f"/meshcat/{scene_mod.PATHS['robot']}/visuals/"
    roles = {}
    for obj in scene.viewer.visual_model.geometryObjects:  # the role of each visual is its URDF colour
        (role,) = [k for k, rgba in LINK_COLORS.items() if np.allclose(obj.meshColor, rgba)]
        roles.setdefault(role, set()).add(_material_color(objects[robot + obj.name]))
    assert set(roles) == {"link", "axis", "tip", "base"}
    for role, found in roles.items():
        assert found == {legend[f"robot_{role}"]}, role
    # every swatch is in the panel with its colour
    for item in scene.legend:
        assert f'data-color="#{item["color"]:06x}" style="background: #{item["color"]:06x}"' in scene.panel


def test_page_has_a_title_and_a_panel_with_the_numbers(scene, html, analysis):
    assert "<title>orthorobots — fig12-C (type C: r2 = 4, d4 = 4)</title>" in html
    assert '<div id="orthorobots-panel">' in html and scene.panel in html
    info = scene_mod.panel_info(analysis, "fig12-C")
    assert info["eta"] == pytest.approx(analysis.eta) and info["a_rdw"] == pytest.approx(analysis.rdw.edge)
    assert info["a_regular"] == pytest.approx(analysis.regular.edge) and info["rho_max"] == pytest.approx(8.0)
    for text in ("type C (well-connected workspace)", "family r2,d4 &middot; type C", f"{analysis.eta:.4g}",
                 f"{analysis.rdw.edge:.4g}", f"{analysis.regular.edge:.4g}", ">8<", ">0.25<", "d2", "r2", "d4", "Pause",
                 f"squares of <span id=\"orthorobots-grid\">{scene.grid_step:g}</span> length units"):
        assert text in scene.panel, text


def test_panel_falls_back_when_keys_are_missing(analysis, monkeypatch):
    full = analysis.to_dict()
    partial = {k: v for k, v in full.items() if k not in ("design", "family", "type", "classification", "label")}
    monkeypatch.setattr(type(analysis), "to_dict", lambda self: partial)
    info = scene_mod.panel_info(analysis)
    from orthorobots.analysis.report import analysis_label

    assert info["label"] == analysis_label(analysis) == "type C: r2 = 4, d4 = 4"  # as the figures name it
    assert info["lengths"] is None and info["eta"] == pytest.approx(analysis.eta)


def test_cutaway_holds_the_quarter_and_every_pose_of_the_robot():
    for kind in ("fig4-C", "fig12-B1", "fig12-G"):
        scene = scene_mod.build_scene(analyze(preset(kind), backend="closed-form", resolution=32), frames=8)
        start, stop = scene.cutaway
        assert start <= meshes.CUTAWAY[0] and stop >= meshes.CUTAWAY[1]
        pts = scene.robot_points
        far = np.hypot(pts[:, 0], pts[:, 1]) > 0.03 * scene.analysis.rho_max
        phi = np.arctan2(pts[far, 1], pts[far, 0])
        held = (phi >= meshes.CUT_LIMITS[0] + meshes.CUT_MARGIN) & (phi <= meshes.CUT_LIMITS[1] - meshes.CUT_MARGIN)
        assert held.mean() > 0.9, kind
        assert np.all((phi[held] >= start + meshes.CUT_MARGIN - 1e-9) & (phi[held] <= stop - meshes.CUT_MARGIN
                                                                         + 1e-9)), kind
        objects = _objects(commands(scene.html()))
        for name, layer in (("rdw", 0), ("regular", 1), ("workspace", 2)):
            xyz = _positions(objects[f"/meshcat/{scene_mod.PATHS[name]}"])
            away = np.hypot(xyz[:, 0], xyz[:, 1]) > 1e-9
            # from the cut's end (float32 vertices: the end itself may come out a hair below it)
            phi = np.mod(np.arctan2(xyz[away, 1], xyz[away, 0]) - stop + 1e-4, 2 * np.pi) - 1e-4
            assert phi.min() == pytest.approx(layer * meshes.LAYER_STEP, abs=1e-5), (kind, name)
            assert phi.max() == pytest.approx(2 * np.pi - (stop - start) - layer * meshes.LAYER_STEP,
                                              abs=1e-5), (kind, name)


def test_section_plane_holds_the_geometry_curves_squares_and_touching_points(scene, decoded, analysis):
    """What the plane of the motion shows is the section geometry's: its curves vertex for vertex, its squares,
    and a ball at each point where a square touches what limits it."""
    objects = _objects(decoded)
    for name in ("kmin", "regular_outline", "rdw_path", "boundary"):
        xyz = _positions(objects[f"/meshcat/{scene_mod.PATHS[name]}"])
        assert np.abs(xyz[:, 1]).max() < 1e-2 * analysis.rho_max, name  # in the plane y = 0 (offset towards camera)
        assert xyz[:, 0].min() >= -1e-6, name
    xyz = _positions(objects[f"/meshcat/{scene_mod.PATHS['rdw_path']}"])
    r0, r1, z0, z1 = analysis.rdw.bounds
    assert xyz[:, 0].min() == pytest.approx(r0, rel=1e-6) and xyz[:, 0].max() == pytest.approx(r1, rel=1e-6)
    assert xyz[:, 2].min() == pytest.approx(z0, abs=1e-6 * analysis.rho_max)
    assert xyz[:, 2].max() == pytest.approx(z1, abs=1e-6 * analysis.rho_max)
    geometry = scene.geometry
    for name, kind in (("kmin", "kmin"), ("boundary", "boundary")):
        xyz = _positions(objects[f"/meshcat/{scene_mod.PATHS[name]}"])
        drawn = np.unique(np.round(xyz[:, [0, 2]], 5), axis=0)
        exported = np.unique(np.round(np.concatenate(geometry.curves[kind]).astype(np.float32), 5), axis=0)
        np.testing.assert_allclose(drawn, exported, atol=1e-5 * analysis.rho_max)
    balls = [p for p in objects if p.startswith(f"/meshcat/{scene_mod.PATHS['limits']}/")]
    touches = [t.point for name in ("regular", "rdw") for t in geometry.squares[name].limits]
    assert len(balls) == len(touches) > 0
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in decoded if c["type"] == "set_transform"}
    centres = np.array([transforms[p][[0, 2], 3] for p in sorted(balls, key=lambda p: int(p.rsplit("/", 1)[1]))])
    np.testing.assert_allclose(centres, touches, atol=1e-9 * analysis.rho_max)


def test_fig12_e_isolated_singular_point_revolves_to_a_circle():
    a = analyze(preset("fig12-E"), backend="closed-form", resolution=32)
    scene = scene_mod.build_scene(a, frames=8)
    assert "isolated" in scene.paths
    xyz = _positions(_objects(commands(scene.html()))[f"/meshcat/{scene_mod.PATHS['isolated']}"])
    rho = np.hypot(xyz[:, 0], xyz[:, 1])
    size = 4e-3 * np.hypot(a.rho_max, a.z_max)
    assert np.abs(rho - 4 * np.sqrt(2)).max() <= size * 1.0001 and np.abs(xyz[:, 2]).max() <= size * 1.0001
    phi = np.mod(np.arctan2(xyz[:, 1], xyz[:, 0]), 2 * np.pi)
    assert phi.max() - phi.min() > 1.9 * np.pi  # a whole circle, across the cut-away too
    assert any(item["key"] == "isolated" and item["color"] == colors.to_int(colors.SINGULAR) for item in scene.legend)


def test_scene_is_scaled_and_framed_for_the_camera(scene, decoded, analysis):
    camera = [c for c in decoded if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"]
    assert camera and camera[-1]["property"] == "position"
    x, y, z = camera[-1]["value"]
    position = np.array([x, -z, y])  # three.js y-up local coordinates back to the world's z-up
    assert np.allclose(position, scene.camera[1])
    assert 3.0 < np.linalg.norm(position) < 60.0  # inside meshcat's far plane (100), whatever the design's size
    sigma = scene.transform[0, 0]
    assert sigma == pytest.approx(camera_mod.VIEW_RADIUS / np.hypot(8.0, 4.0), rel=0.02)
    big = scene_mod.build_scene(analyze(preset("fig12-C").scaled(100.0), backend="closed-form", resolution=32),
                                frames=8)
    assert np.linalg.norm(big.camera[1]) == pytest.approx(np.linalg.norm(scene.camera[1]), rel=0.05)
    # the envelope where it is drawn, the robot and the section in the plane of the motion are in view, filling it
    boundary = np.concatenate(scene.geometry.curves["boundary"])
    start, stop = scene.cutaway
    phi = np.linspace(stop + 2 * meshes.LAYER_STEP, start + 2 * np.pi - 2 * meshes.LAYER_STEP, 37)
    shell = np.concatenate([np.column_stack([boundary[:, 0] * np.cos(p), boundary[:, 0] * np.sin(p),
                                             boundary[:, 1]]) for p in phi])
    drawn = np.concatenate([shell, scene.robot_points, meshes.in_plane(boundary)])  # and the plane's boundary
    world = (scene.transform @ np.column_stack([drawn, np.ones(len(drawn))]).T).T[:, :3]
    xy = camera_mod.project(world, scene.camera[1])
    assert np.abs(xy).max() <= 1.0
    span = xy.max(axis=0) - xy.min(axis=0)  # the view is 2 x 2 in these coordinates (the aspect divided out)
    assert span[0] > 1.7 and span[1] > 1.2, span


def test_axis_triad_and_scale_bar_are_in_length_units(scene, decoded):
    transforms = {c["path"]: np.array(c["matrix"]).reshape(4, 4).T for c in decoded if c["type"] == "set_transform"}
    objects = _objects(decoded)
    triad = f"/meshcat/{scene_mod.PATHS['triad']}"
    for k, axis in enumerate("xyz"):
        rod = transforms[f"{triad}/{axis}"]
        length = objects[f"{triad}/{axis}"]["object"]["geometries"][0]["height"]
        assert length == pytest.approx(scene.grid_step)
        direction = np.zeros(3)
        direction[k] = 1.0
        assert np.allclose(rod[:3, 1], direction)  # meshcat's cylinder axis (y) along the base frame's axis
        assert f"{triad}/{axis}_label" in objects
    bar = f"/meshcat/{scene_mod.PATHS['scale_bar']}"
    assert objects[f"{bar}/bar"]["object"]["geometries"][0]["height"] == pytest.approx(scene.grid_step)
    assert f"scale bar: {scene.grid_step:g} length units" in {item["label"] for item in scene.legend}
    texture = objects[f"{bar}/label"]["object"]["textures"][0]
    assert texture["type"] == "_text" and texture["text"] == f"{scene.grid_step:g}"


def test_page_is_self_contained(html):
    assert len(html) > 1_000_000  # the viewer bundle (~850 kB) and the scene are inlined
    assert "MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, flags=re.IGNORECASE)
    assert not re.search(r"""fetch\(\s*["']https?://""", html)
    assert not re.search(r"""<link[^>]*href\s*=\s*["']https?://""", html, flags=re.IGNORECASE)


def test_scene_html_and_write_html(analysis, tmp_path):
    path = scene_mod.write_html(analysis, tmp_path / "sub" / "scene.html", frames=8, name="fig12-C")
    text = path.read_text(encoding="utf-8")
    assert path.exists() and len(text) > 1_000_000 and "<script src=" not in text
    assert f"/meshcat/{scene_mod.PATHS['rdw']}" in {c["path"] for c in commands(text)}


def test_home_pose_puts_the_tip_at_the_rdw_centre(scene, analysis):
    model = scene.robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, scene.home)
    tip = data.oMf[model.getFrameId(TIP_FRAME)].translation
    rc, zc = analysis.rdw.center
    assert np.allclose(tip, [rc, 0.0, zc], atol=1e-9 * analysis.rho_max)


def test_every_animation_frame_puts_the_tip_on_the_rdw_perimeter(scene, analysis):
    model = scene.robot.model
    data = model.createData()
    tip_id = model.getFrameId(TIP_FRAME)
    tips = []
    for q in scene.configurations:
        pin.framesForwardKinematics(model, data, q)
        tips.append(data.oMf[tip_id].translation.copy())
    tips = np.array(tips)
    tol = 1e-9 * analysis.rho_max
    assert len(tips) == motion_mod.DEFAULT_FRAMES + 1
    assert np.all(np.abs(tips[:, 1]) < tol)  # azimuth 0
    assert np.all(perimeter_distance(analysis.rdw, np.hypot(tips[:, 0], tips[:, 1]), tips[:, 2]) < tol)
    assert np.allclose(tips, scene.targets, atol=tol)
    # the loop closes and goes all the way round
    assert np.allclose(tips[0], tips[-1], atol=tol)
    r0, r1, z0, z1 = analysis.rdw.bounds
    assert tips[:, 0].min() == pytest.approx(r0) and tips[:, 0].max() == pytest.approx(r1)
    assert tips[:, 2].min() == pytest.approx(z0) and tips[:, 2].max() == pytest.approx(z1)
    # continuity: the joints move by small steps
    assert np.abs(np.diff(scene.configurations, axis=0)).max() < 0.5


def test_animation_in_the_page_plays_on_load_and_moves_the_robot_visuals(scene, decoded, analysis):
    (cmd,) = [c for c in decoded if c["type"] == "set_animation"]
    assert cmd["options"]["play"] is True and cmd["options"]["repetitions"] >= 1000
    assert decoded[-1] is cmd  # after the objects it moves
    clips = {a["path"]: a["clip"] for a in cmd["animations"]}
    robot = f"/meshcat/{scene_mod.PATHS['robot']}"
    visuals = {f"{robot}/visuals/{g.name}" for g in scene.viewer.visual_model.geometryObjects}
    assert visuals <= set(clips)
    # the tip ball sits at the tip frame: its animated positions are the tip positions on the RDW perimeter
    tip_ball = [p for p in clips if p.startswith(f"/meshcat/{scene_mod.PATHS['robot']}/visuals/tip")]
    (track,) = [t for t in clips[tip_ball[0]]["tracks"] if t["name"] == ".position"]
    assert [k["time"] for k in track["keys"]] == list(range(len(scene.configurations)))
    positions = np.array([k["value"] for k in track["keys"]])
    assert np.allclose(positions, scene.targets, atol=1e-9 * analysis.rho_max)


def test_closed_rings_and_an_empty_rdw_do_not_break(analysis):
    vis_scene = scene_mod.build_scene(analysis, frames=4, cutaway=False)
    assert vis_scene.cutaway == (0.0, 0.0) and len(vis_scene.configurations) == 5
    empty = analyze(preset("fig12-C"), backend="closed-form", kmin=0.99)
    assert empty.rdw.edge == 0
    vis_scene = scene_mod.build_scene(empty)
    assert vis_scene.animation is None and "rdw" not in vis_scene.paths and "regular" in vis_scene.paths
    assert "No motion: the RDW is empty." in vis_scene.panel and 'id="orthorobots-play"' not in vis_scene.panel
    with pytest.raises(OrthorobotsError, match="empty"):
        motion_mod.motion(empty)


def test_always_singular_design_draws_its_sphere():
    a = analyze(Design(r3=0.5, d4=1.0), backend="closed-form", resolution=24)
    vis_scene = scene_mod.build_scene(a)
    assert set(vis_scene.paths) == {"robot", "workspace", "section", "boundary", "grid", "triad", "scale_bar"}
    (material,) = _objects(commands(vis_scene.html()))[f"/meshcat/{scene_mod.PATHS['workspace']}"]["object"][
        "materials"]
    assert material["opacity"] < 1 and material["side"] == 2  # a sphere has no inside: translucent, both sides
    assert "always singular" in vis_scene.panel and vis_scene.animation is None
    assert "<title>orthorobots — family r3,d4: r3 = 0.5, d4 = 1</title>" in vis_scene.html()


# ----------------------------------------------------------------------------------------------- real browser


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: CI must install it (apt-get install -y chromium)")
        pytest.skip("chromium is not installed")
    return exe


def _chromium_args(exe: str, tmp_path: Path, *extra: str) -> list[str]:
    """Headless Chromium as root on a machine with no network: no sandbox, no GPU, no background networking, no
    component updates or sync (each would try to reach the network), a fresh profile."""
    profile = tmp_path / f"profile-{len(list(tmp_path.glob('profile-*')))}"
    return [exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
            "--virtual-time-budget=8000", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}", "--window-size=1280,800",
            *extra]


PANEL_PROBE = """<script>
setTimeout(() => {
    const swatches = Array.from(document.querySelectorAll("#orthorobots-panel .swatch")).map(el => {
        const r = el.getBoundingClientRect();
        return {key: el.dataset.key, color: getComputedStyle(el).backgroundColor,
                x: r.left + r.width / 2, y: r.top + r.height / 2, w: r.width, h: r.height};
    });
    const cells = Array.from(document.querySelectorAll("#orthorobots-panel table.lengths tr")).map(
        row => Array.from(row.children).map(c => c.getBoundingClientRect().right));
    const playingOnLoad = viewer.animator.playing;
    const button = document.getElementById("orthorobots-play");
    const before = button.textContent;
    button.click();
    const out = document.createElement("pre");
    out.id = "probe";
    out.style.display = "none";
    out.textContent = JSON.stringify({title: document.title, swatches: swatches, cells: cells,
        playingOnLoad: playingOnLoad,
        before: before, after: button.textContent, playingAfterClick: viewer.animator.playing,
        panel: document.getElementById("orthorobots-panel").innerText});
    document.body.appendChild(out);
}, 2000);
</script>
"""


@pytest.mark.slow
@pytest.mark.browser
def test_headless_chromium_renders_the_page_with_its_panel(scene, html, analysis, tmp_path):
    exe = _chromium()
    page = tmp_path / "scene.html"
    page.write_text(html, encoding="utf-8")
    shot = tmp_path / "scene.png"
    start = time.perf_counter()
    result = subprocess.run(_chromium_args(exe, tmp_path, f"--screenshot={shot}", page.as_uri()),
                            capture_output=True, text=True, timeout=120)
    elapsed = time.perf_counter() - start
    assert shot.exists(), f"no screenshot after {elapsed:.1f} s (rc {result.returncode}): {result.stderr[-2000:]}"
    ARTIFACTS.mkdir(exist_ok=True)
    shutil.copyfile(shot, ARTIFACTS / "scene-fig12-C.png")

    # The DOM as rendered: the panel's text, the swatches' places and colours, the animation playing on load.
    probe_page = tmp_path / "probe.html"
    end = html.rindex("</body>")
    probe_page.write_text(html[:end] + PANEL_PROBE + html[end:], encoding="utf-8")
    result = subprocess.run(_chromium_args(exe, tmp_path, "--dump-dom", probe_page.as_uri()),
                            capture_output=True, text=True, timeout=120)
    found = re.search(r'<pre id="probe" style="display: none;">(.*?)</pre>', result.stdout, flags=re.DOTALL)
    assert found, f"the probe did not run (rc {result.returncode}): {result.stderr[-2000:]}"
    probe = json.loads(found.group(1).replace("&amp;", "&").replace("&lt;", "<").replace("&gt;", ">"))
    assert probe["title"] == scene.title == "orthorobots — fig12-C (type C: r2 = 4, d4 = 4)"
    headers, values = probe["cells"]  # each length's name right-aligned over its value
    assert len(headers) == len(values) == 5 and np.abs(np.subtract(headers, values)).max() <= 1.0
    text = probe["panel"]
    for expected in ("fig12-C", "type C (well-connected workspace)", f"{analysis.eta:.4g}",
                     f"{analysis.rdw.edge:.4g}", f"{analysis.regular.edge:.4g}", "reach", "RDW (ring)",
                     "regular workspace (ring)", "workspace envelope", "k⁻¹ = k⁻¹min", "scale bar", "grid"):
        assert expected in text, expected
    assert probe["playingOnLoad"] is True
    assert (probe["before"], probe["after"], probe["playingAfterClick"]) == ("Pause", "Play", False)

    with Image.open(shot) as im:
        pixels = np.asarray(im.convert("RGB"), dtype=int)
    assert pixels.shape == (800, 1280, 3)
    legend = {item["key"]: item["color"] for item in scene.legend}
    assert {s["key"] for s in probe["swatches"]} == set(legend)
    for swatch in probe["swatches"]:
        want = legend[swatch["key"]]
        rgb = ((want >> 16) & 255, (want >> 8) & 255, want & 255)
        assert swatch["color"] == "rgb({}, {}, {})".format(*rgb), swatch  # the CSS colour is the material's
        x, y = round(swatch["x"]), round(swatch["y"])
        assert np.abs(pixels[y, x] - rgb).max() <= 3, (swatch, pixels[y, x])  # and it is what the screen shows

    # The 3D view (right of the panel) shows the envelope in its swatch's colour, the RDW ring in its colour and the
    # robot's orange links, large.
    from orthorobots.scene.page import PANEL_WIDTH

    view = pixels[:, PANEL_WIDTH + 2:]
    swatch = np.array([(legend["workspace"] >> s) & 255 for s in (16, 8, 0)])
    envelope = np.abs(view - swatch).max(axis=2) <= 12
    assert envelope.mean() > 0.01, f"the envelope's swatch colour on {envelope.mean():.2%} of the view"
    view = view / 255.0
    assert view.std() > 0.05, "blank 3D view"
    r, g, b = view[..., 0], view[..., 1], view[..., 2]
    green = (g > r + 0.15) & (g > b + 0.15)  # colors.RDW under Lambert shading
    assert green.mean() > 0.01, f"RDW colour on {green.mean():.2%} of the view"
    lr, lg, lb, _ = LINK_COLORS["link"]
    assert lr - lg > 0.2 and lg - lb > 0.2
    orange = (r > g + 0.12) & (g > b + 0.12) & (r > 0.35)
    assert orange.sum() > 1500, f"robot orange on {int(orange.sum())} pixels"
    # framed: the drawn objects are spread over the view, centred, from near its top to near its bottom, and few
    # rows show nothing but the background and the floor's grid lines
    drawn = np.abs(view - view[:, -1:, :]).max(axis=2) > 0.08  # differs from the background at the right edge
    drawn[:24] = False  # meshcat's "Open Controls" bar
    ys, xs = np.nonzero(drawn)
    h, w = drawn.shape
    assert 0.3 * w < xs.mean() < 0.7 * w and 0.3 * h < ys.mean() < 0.7 * h
    assert xs.min() < 0.15 * w and xs.max() > 0.85 * w, (xs.min() / w, xs.max() / w)
    busy = np.flatnonzero(drawn.mean(axis=1) >= 0.05)  # not only background and the floor's thin grid lines
    # little empty floor: the drawn scene reaches down to the bottom quarter of the view (it stopped at 61 % of its
    # height when the framing held the whole floor grid; 80 % now)
    assert busy.min() < 0.25 * h and busy.max() > 0.75 * h, (busy.min() / h, busy.max() / h)


PROBE = """<script>
setTimeout(() => {{
    const animator = viewer.animator;
    animator.play();
    animator.pause();
    animator.seek({time});
    const p = viewer.scene_tree.find({path}).object.position;
    const out = document.createElement("pre");
    out.id = "probe";
    out.textContent = JSON.stringify([animator.actions.length, p.x, p.y, p.z]);
    document.body.appendChild(out);
}}, 1500);
</script>
"""


@pytest.mark.slow
@pytest.mark.browser
def test_headless_chromium_plays_the_animation(scene, html, analysis, tmp_path):
    exe = _chromium()
    (tip,) = [g.name for g in scene.viewer.visual_model.geometryObjects if g.name.startswith(TIP_FRAME)]
    path = ["meshcat", *scene_mod.PATHS["robot"].split("/"), "visuals", tip]
    frame = len(scene.configurations) // 4  # a quarter of the way round: the corner (rho_max, z_min)
    probe = PROBE.format(time=frame / scene_mod.FPS, path=json.dumps(path))
    end = html.rindex("</body>")
    page = tmp_path / "probe.html"
    page.write_text(html[:end] + probe + html[end:], encoding="utf-8")
    result = subprocess.run(_chromium_args(exe, tmp_path, "--dump-dom", page.as_uri()), capture_output=True,
                            text=True, timeout=120)
    found = re.search(r'<pre id="probe">(.*?)</pre>', result.stdout)
    assert found, f"the probe did not run (rc {result.returncode}): {result.stderr[-2000:]}"
    actions, *position = json.loads(found.group(1))
    assert actions == 2 * len(scene.viewer.visual_model.geometryObjects)  # visuals and (hidden) collisions
    _, r1, z0, _ = analysis.rdw.bounds
    assert np.allclose(position, scene.targets[frame], atol=1e-6 * analysis.rho_max)  # float32 in three.js
    assert np.allclose(position, [r1, 0.0, z0], atol=1e-6 * analysis.rho_max)


def test_task_ring_is_drawn_in_the_task_colour(tmp_path):
    """``orthorobots design --html``: the task rectangle as a ring and an outline, with a legend swatch."""
    result = analyze(preset("fig12-C"), backend="closed-form")
    built = scene_mod.build_scene(result, frames=8, task=((4.0, 6.0), (-1.0, 1.0)))
    entries = {item["key"]: item for item in built.legend}
    assert entries["task"]["label"] == "task region (ring)"
    assert entries["task"]["color"] == colors.to_int(colors.TASK)
    assert "task_outline" in entries and "task" not in scene_mod.build_scene(result, frames=8).paths
    assert "task region (ring)" in built.panel


@pytest.mark.slow
def test_design_writes_the_scene_with_the_task(tmp_path):
    import subprocess
    import sys

    page = tmp_path / "task.html"
    result = subprocess.run([sys.executable, "-m", "orthorobots", "design", "--rho", "0.8:1.4", "--z=-0.25:0.35",
                             "--type", "C", "--quick", "--no-certify", "--no-progress", "--html", str(page)],
                            capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "task region (ring)" in page.read_text()


# ----------------------------------------------------------------------------------------------- a robot's chain


@pytest.mark.slow
def test_the_ur5_positioning_chain_in_3d_with_its_workspace_and_rdw(tmp_path, monkeypatch):
    """``show --robot ur5``: the chain drawn as links, joint axes and its operation point, posed by the chain's own
    kinematics (the drawn tip is Pinocchio's wrist_1_link frame), the tip at the RDW centre at home and on the RDW
    square in every frame, the envelope and both rings of its analysis, the title the figures give it."""
    from orthorobots.analysis.chain import chain_from_robot
    from orthorobots.cli import main

    chain = chain_from_robot("ur5")
    a = analyze(chain, resolution=16)
    scene = scene_mod.build_scene(a, frames=8)
    assert scene.robot is None and scene.title == f"orthorobots — {a.label}"
    tip_path = f"{scene_mod.PATHS['robot']}/tip"
    home_tip = scene.viewer.transforms(scene.home)[tip_path][:3, 3]
    np.testing.assert_allclose(home_tip, [a.rdw.center[0], 0.0, a.rdw.center[1]], atol=1e-6 * a.rho_max)
    np.testing.assert_allclose(chain.pinocchio_positions(scene.home[None])[0], home_tip, atol=1e-9)
    tips = np.array([scene.viewer.transforms(q)[tip_path][:3, 3] for q in scene.configurations])
    assert np.abs(tips[:, 1]).max() < 1e-6 * a.rho_max
    assert perimeter_distance(a.rdw, tips[:, 0], tips[:, 2]).max() < 1e-6 * a.rho_max
    objects = _objects(commands(scene.html()))
    for name in ("workspace", "regular", "rdw", "kmin", "rdw_path"):
        assert f"/meshcat/{scene_mod.PATHS[name]}" in objects, name
    for part in ("link2", "link3", "axis1", "axis2", "axis3", "tip", "base"):
        assert f"/meshcat/{scene_mod.PATHS['robot']}/{part}" in objects, part
    assert "positioning chain of ur5" in scene.panel
    import orthorobots.analysis.pipeline as pipeline

    seen = []  # the CLI analyses the chain of --robot (the analysis above, not computed twice)
    monkeypatch.setattr(pipeline, "analyze", lambda target, options: seen.append((target, options)) or a)
    page = tmp_path / "ur5.html"
    assert main(["show", "--robot", "ur5", "--resolution", "16", "--html", str(page)]) == 0
    (target, options), = seen
    assert target.robot == "ur5" and target.joints == chain.joints and options.resolution == 16
    assert "<title>orthorobots — ur5: shoulder_pan_joint, shoulder_lift_joint, elbow_joint -&gt; wrist_1_link" \
           "</title>" in page.read_text(encoding="utf-8")
