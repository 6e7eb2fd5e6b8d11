"""The meshcat scene: scene tree, self-contained page, animation kinematics, and a real headless-Chromium render."""

from __future__ import annotations

import base64
import json
import os
import re
import shutil
import subprocess
import time
import webbrowser
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import umsgpack
from PIL import Image

from orthorobots import preset
from orthorobots import scene as scene_mod
from orthorobots.analysis import analyze
from orthorobots.design import Design
from orthorobots.squares import Square
from orthorobots.urdf import LINK_COLORS, TIP_FRAME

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
    built = scene_mod.build_scene(analysis)
    yield built
    built.close()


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
        vertices, faces = scene_mod.ring_mesh(square, start, stop, steps=48)
        rho = np.hypot(vertices[:, 0], vertices[:, 1])
        assert rho.min() == pytest.approx(1.5) and rho.max() == pytest.approx(2.5)
        assert vertices[:, 2].min() == pytest.approx(0.0) and vertices[:, 2].max() == pytest.approx(1.0)
        assert faces.min() == 0 and faces.max() == len(vertices) - 1
        # every vertex lies on the boundary of the square in its (rho, z) plane
        assert np.all(perimeter_distance(square, rho, vertices[:, 2]) < 1e-12)
    phi = np.mod(np.arctan2(vertices[:, 1], vertices[:, 0]), 2 * np.pi)
    assert phi.min() == pytest.approx(0.5) and phi.max() == pytest.approx(5.0)


def test_revolved_curve_is_closed():
    curve = np.array([[1.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]])
    vertices, faces = scene_mod.revolve_curve(curve, steps=12)
    assert vertices.shape == (48, 3) and faces.shape == (96, 3)
    edges = np.sort(np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts == 2)  # a closed surface: every edge is shared by exactly two triangles


def test_workspace_boundary_of_the_type_c_lune():
    a = analyze(Design(r2=1.0, d4=1.5), backend="closed-form", resolution=32)  # the paper's Fig. 4
    curve = scene_mod.workspace_boundary(a.section)
    assert curve[:, 0].min() >= 0.0
    assert curve[:, 0].max() == pytest.approx(2.5, abs=a.section.spacing)
    # the outer boundary is the circle of centre (1, 0), radius 1.5 (where rho > 0.5 is not on the inner circle)
    outer = np.hypot(curve[:, 0] - 1.0, curve[:, 1])
    inner = np.hypot(curve[:, 0] + 1.0, curve[:, 1])
    assert np.all(np.minimum(np.abs(outer - 1.5), np.abs(inner - 1.5)) < a.section.spacing)
    assert np.mean(np.abs(outer - 1.5) < a.section.spacing / 4) > 0.5


# ----------------------------------------------------------------------------------------------- the scene


def test_scene_tree_paths_are_in_the_page(scene, decoded):
    objects = {c["path"] for c in decoded if c["type"] == "set_object"}
    for name in ("workspace", "regular", "rdw", "rdw_path"):
        assert f"/meshcat/{scene_mod.PATHS[name]}" in objects
    visuals = [g.name for g in scene.viewer.visual_model.geometryObjects]
    assert len(visuals) >= 5
    for name in visuals:
        assert f"/meshcat/{scene_mod.PATHS['robot']}/visuals/{name}" in objects
    assert set(scene.paths) == {"robot", "workspace", "regular", "rdw", "rdw_path"}


def test_rdw_ring_uses_rdw_color(decoded):
    (rdw,) = [c for c in decoded if c["type"] == "set_object" and c["path"].endswith("/rdw")]
    (material,) = rdw["object"]["materials"]
    r, g, b = scene_mod.RDW_COLOR
    assert material["color"] == (round(255 * r) << 16) + (round(255 * g) << 8) + round(255 * b)
    assert 0.5 <= material["opacity"] < 1.0


def test_camera_is_set(decoded):
    camera = [c for c in decoded if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>"]
    assert camera and camera[-1]["property"] == "position"
    assert np.linalg.norm(camera[-1]["value"]) > 8.0  # outside the workspace (rho_max = 8)


def test_page_is_self_contained(html):
    assert len(html) > 1_000_000  # the viewer bundle (~850 kB) and the scene are inlined
    assert "MeshCat.Viewer" in html
    assert not re.search(r"<script[^>]*\bsrc\s*=", html, flags=re.IGNORECASE)
    assert not re.search(r"""fetch\(\s*["']https?://""", html)
    assert not re.search(r"""<link[^>]*href\s*=\s*["']https?://""", html, flags=re.IGNORECASE)


def test_scene_html_and_write_html(analysis, tmp_path):
    path = scene_mod.write_html(analysis, tmp_path / "sub" / "scene.html", frames=8)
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
    assert len(tips) == scene_mod.DEFAULT_FRAMES + 1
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


def test_animation_in_the_page_moves_the_robot_visuals(scene, decoded, analysis):
    (cmd,) = [c for c in decoded if c["type"] == "set_animation"]
    assert cmd["options"]["play"] is False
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
    try:
        assert vis_scene.cutaway == (0.0, 0.0) and len(vis_scene.configurations) == 5
    finally:
        vis_scene.close()
    empty = analyze(preset("fig12-C"), backend="closed-form", kmin=0.99)
    assert empty.rdw.edge == 0
    vis_scene = scene_mod.build_scene(empty)
    try:
        assert vis_scene.animation is None and "rdw" not in vis_scene.paths and "regular" in vis_scene.paths
    finally:
        vis_scene.close()
    with pytest.raises(ValueError, match="empty"):
        scene_mod.motion(empty)


def test_show_serves_on_loopback_and_never_raises(analysis, monkeypatch):
    opened = []

    class FakeBrowser:
        def open(self, url, new=0):
            opened.append(url)
            return True

    monkeypatch.setattr(webbrowser, "get", lambda *args: FakeBrowser())
    try:
        url = scene_mod.show(analysis, frames=4)
        assert url.startswith("http://127.0.0.1:") and opened == [url]

        def no_browser(*args):
            raise webbrowser.Error("could not locate runnable browser")

        monkeypatch.setattr(webbrowser, "get", no_browser)
        assert scene_mod.show(analysis, frames=4).startswith("http://127.0.0.1:")
        assert scene_mod.show(analysis, open_browser=False, frames=4).startswith("http://127.0.0.1:")
    finally:
        assert scene_mod.stop_servers() == 3


# ----------------------------------------------------------------------------------------------- real browser


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is not installed: CI must install it (apt-get install -y chromium)")
        pytest.skip("chromium is not installed")
    return exe


@pytest.mark.browser
def test_headless_chromium_renders_the_scene(analysis, tmp_path):
    exe = _chromium()
    page = scene_mod.write_html(analysis, tmp_path / "scene.html")
    shot = tmp_path / "scene.png"
    args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
            "--virtual-time-budget=8000", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
            f"--screenshot={shot}", "--window-size=1024,768", page.as_uri()]
    start = time.perf_counter()
    result = subprocess.run(args, capture_output=True, text=True, timeout=120)
    elapsed = time.perf_counter() - start
    assert shot.exists(), f"no screenshot after {elapsed:.1f} s (rc {result.returncode}): {result.stderr[-2000:]}"
    ARTIFACTS.mkdir(exist_ok=True)
    shutil.copyfile(shot, ARTIFACTS / "scene-fig12-C.png")

    with Image.open(shot) as im:
        rgb = np.asarray(im.convert("RGB"), dtype=float) / 255.0
    assert rgb.shape == (768, 1024, 3)
    assert rgb.std() > 0.05, "blank screenshot"
    r, g, b = rgb[..., 0], rgb[..., 1], rgb[..., 2]
    # RDW_COLOR (green) under Lambert shading and a translucent envelope: green clearly dominant
    green = (g > r + 0.15) & (g > b + 0.15)
    assert green.mean() > 0.005, f"RDW colour on {green.mean():.2%} of the image"
    # the robot's links, LINK_COLORS["link"] (orange): red above green above blue, both gaps clear
    lr, lg, lb, _ = LINK_COLORS["link"]
    assert lr - lg > 0.2 and lg - lb > 0.2
    orange = (r > g + 0.12) & (g > b + 0.12) & (r > 0.35)
    assert orange.sum() > 300, f"robot orange on {int(orange.sum())} pixels"
    # the scene is framed: something drawn in each half of the image, and the objects are not all at one edge
    ys, xs = np.nonzero(green | orange)
    assert 0.25 * 1024 < xs.mean() < 0.75 * 1024 and 0.25 * 768 < ys.mean() < 0.75 * 768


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
    args = [exe, "--headless", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
            "--virtual-time-budget=8000", "--no-first-run", "--disable-background-networking",
            "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp_path / 'profile'}",
            "--window-size=1024,768", "--dump-dom", page.as_uri()]
    result = subprocess.run(args, capture_output=True, text=True, timeout=120)
    found = re.search(r'<pre id="probe">(.*?)</pre>', result.stdout)
    assert found, f"the probe did not run (rc {result.returncode}): {result.stderr[-2000:]}"
    actions, *position = json.loads(found.group(1))
    assert actions == 2 * len(scene.viewer.visual_model.geometryObjects)  # visuals and (hidden) collisions
    _, r1, z0, _ = analysis.rdw.bounds
    assert np.allclose(position, scene.targets[frame], atol=1e-6 * analysis.rho_max)  # float32 in three.js
    assert np.allclose(position, [r1, 0.0, z0], atol=1e-6 * analysis.rho_max)
