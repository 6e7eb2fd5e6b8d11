"""The design studio (issue 22): its state and URL, its server's guards and process hygiene, and its page driven in
real headless Chromium (slider -> eta as analyze() computes it, hover -> inverse_kinematics, Prove -> proved, a
refused design -> the refusal's message, no console error, nothing listening beyond loopback, nothing left)."""

from __future__ import annotations

import ipaddress
import json
import os
import shlex
import shutil
import signal
import subprocess
import sys
import urllib.error
import urllib.request
from xml.etree import ElementTree

import numpy as np
import psutil
import pytest

from orthorobots.analysis.pipeline import analyze
from orthorobots.cli import main
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PRESETS, Design
from orthorobots.robot.ik import inverse_kinematics
from orthorobots.studio import Studio, StudioState
from orthorobots.studio.compute import Workbench

ETA_TOL = 1e-9


# -------------------------------------------------------------------------------------------- state, CLI, server
def test_state_round_trips_through_its_query_and_locks_the_family_zeros():
    state = StudioState.from_query({"family": "H", "r2": "2.5", "r3": "1", "d4": "1.8", "d3": "7", "kmin": "0.3",
                                    "posture": "fixed"})
    assert state.lengths == {"d2": 0.0, "d3": 0.0, "r2": 2.5, "r3": 1.0, "d4": 1.8}  # H leaves d3 at 0
    again = StudioState.from_query(dict(p.split("=") for p in state.query().split("&")))
    assert again == state and again.options().posture == "fixed"
    assert StudioState.from_query({"preset": "fig12-E"}).design() == PRESETS["fig12-E"]
    edited = StudioState.from_query({"preset": "fig12-E", "family": "E", "d2": "4.5", "d4": "4"})
    assert edited.preset is None  # no longer the preset
    with pytest.raises(InvalidParameter, match="kmin"):
        StudioState.from_query({"preset": "fig4-C", "kmin": "1.5"})
    with pytest.raises(InvalidParameter, match="bogus"):
        StudioState.from_query({"bogus": "1"})


def test_the_cli_command_of_a_state_prints_the_pages_numbers(capsys):
    state = StudioState.from_query({"family": "G", "d3": "3.5", "r3": "1", "d4": "2.2", "kmin": "0.3"})
    page = Workbench().section(state)
    assert main([*shlex.split(state.cli())[1:], "--json"]) == 0
    printed = json.loads(capsys.readouterr().out)
    assert printed["eta"] == page["readout"]["eta"] == page["geometry"]["summary"]["eta"]
    assert printed["rdw"]["edge"] == page["readout"]["a_rdw"]


def _segment_distance(points: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Euclidean distance from each point to the polyline ``line`` (its segments; a single vertex as a point)."""
    if len(line) == 1:
        return np.hypot(*(points - line[0]).T)
    a, ab = line[:-1], line[1:] - line[:-1]
    rel = points[:, None, :] - a[None]
    t = np.clip((rel * ab).sum(-1) / np.maximum((ab * ab).sum(-1), 1e-300), 0.0, 1.0)
    return np.hypot(*(rel - t[..., None] * ab).transpose(2, 0, 1)).min(axis=1)


@pytest.mark.parametrize("name", ["fig12-C", "fig12-G", "fig12-E", "fig4-C"])
def test_the_page_draws_the_geometry_to_a_fraction_of_a_pixel(name):
    """The page's drawing (integer polylines, simplified) stays within TOLERANCE rho_max plus half a grid step of
    every vertex of the geometry's curves and region rings, draws only points of them (to the rounding), keeps the
    squares, their touching points and M0 as they are, and sends the k^-1 grid (as bytes) only when asked."""
    from orthorobots.studio.drawing import STEPS, TOLERANCE, drawing

    state = StudioState.from_query({"preset": name})
    geometry = Workbench().computed(state).geometry
    rho_max = geometry.summary["rho_max"]
    page = drawing(geometry)
    unit = page["unit"]
    assert unit == rho_max / STEPS and "kinv" not in page
    bound = TOLERANCE * rho_max + unit  # the simplification, then the rounding of both ends of a segment
    pairs = [(line, flat, False) for kind in geometry.curves for line, flat in zip(geometry.curves[kind],
                                                                                 page["curves"][kind], strict=True)]
    rings = [ring for polygons in geometry.regions.values() for polygon in polygons for ring in polygon]
    drawn_rings = [flat for region in page["regions"] for flat in region["rings"]]
    assert [r["count"] for r in page["regions"]] == list(geometry.regions)
    pairs += [(ring, flat, True) for ring, flat in zip(rings, drawn_rings, strict=True)]
    assert pairs
    fewer = 0
    for line, flat, closed in pairs:
        drawn = np.asarray(flat, dtype=float).reshape(-1, 2) * unit
        if closed:
            drawn = np.vstack([drawn, drawn[:1]])
        assert _segment_distance(line, drawn).max() <= bound
        assert _segment_distance(drawn, line).max() <= unit  # a drawn vertex is a vertex of the geometry, rounded
        fewer += len(line) - len(drawn)
    assert fewer > 0  # it did simplify
    for key, square in geometry.squares.items():
        sent = page["squares"][key]
        assert sent["edge"] == square.edge and sent["center"] == (None if square.center is None
                                                                  else list(square.center))
        assert [(t["kind"], tuple(t["point"])) for t in sent["limits"]] == [(t.kind, t.point) for t in square.limits]
    assert page["m0"] == (None if geometry.m0 is None else list(geometry.m0))
    assert page["isolated"] == geometry.isolated.tolist()
    grid = drawing(geometry, grid=True)["kinv"]
    values = np.asarray(grid["values"]).reshape(grid["nz"], grid["nr"])
    assert np.all((values == 0) == (geometry.kinv <= 0))
    assert np.abs(values / 255 - np.clip(geometry.kinv, 0, 1)).max() <= 1 / 255
    assert len(json.dumps(page)) < len(geometry.to_json()) / 8


def _unpack(data: bytes) -> dict:
    import msgpack

    return msgpack.unpackb(data, raw=False)


def test_a_new_design_moves_the_robot_and_sends_no_robot_geometry():
    """The 3D view of a design: the robot's unit primitives once, then per design only their transforms, which put
    the tip ball at the forward kinematics of the pose and size each cylinder as the URDF's visual."""
    from orthorobots.robot.kinematics import tip_position
    from orthorobots.scene.scene import PATHS
    from orthorobots.studio.scene3d import live_scene

    workbench = Workbench()
    state = StudioState.from_query({"preset": "fig12-C"})
    first, second = (live_scene(workbench.computed(s)) for s in (state, state.with_lengths(r2=3.5)))
    assert first.robot.key == second.robot.key
    robot_objects = [c for c in second.robot_objects() if c[0] == "set_object"]
    assert robot_objects and all(path.startswith(f"/meshcat/{PATHS['robot']}/") for _, path, _ in robot_objects)
    alone = second.body(robot=first.robot.key)
    assert second.body() == second.body(robot="unknown")  # a key the page does not hold: the objects are sent
    assert len(alone) < len(second.body())
    assert all(data not in alone for _, _, data in robot_objects)
    general = StudioState.from_query({"family": "general", "d2": "1", "r2": "3.5", "d3": "0.5", "r3": "0.5",
                                      "d4": "4"})
    assert live_scene(workbench.computed(general)).robot.key != first.robot.key  # more links: new primitives
    # The transforms: the tip ball at P, each cylinder of its visual's radius and length.
    import meshcat

    from orthorobots.studio.scene3d import Capture

    recorder = Capture()
    q = np.array([0.3, -1.1, 2.0])
    second.robot.transforms(meshcat.Visualizer(window=recorder), q)
    matrices = {path.rsplit("/", 1)[1]: np.array(_unpack(data)["matrix"]).reshape(4, 4).T
                for kind, path, data in recorder.commands if kind == "set_transform"}
    tip = np.asarray(tip_position(second.design, q)).reshape(3)
    np.testing.assert_allclose(matrices["tip_0"][:3, 3], tip, atol=1e-12)
    visual = second.robot._visual
    for obj in visual.geometryObjects:
        scales = np.linalg.norm(matrices[obj.name][:3, :3], axis=0)
        if type(obj.geometry).__name__ == "Cylinder":
            np.testing.assert_allclose(scales, [obj.geometry.radius] * 2 + [2 * obj.geometry.halfLength], rtol=1e-12)
        else:
            np.testing.assert_allclose(scales, [obj.geometry.radius] * 3, rtol=1e-12)


def test_the_studio_runs_the_compiled_engine_and_times_each_step():
    from orthorobots import engine
    from orthorobots.studio.server import server_timing

    page = Workbench().section(StudioState.from_query({"preset": "fig4-C"}))
    assert page["engine"] == ("numba" if engine.available() else "numpy")
    timing = page["timing"]
    assert set(timing) == {"analysis", "geometry", "drawing"}
    assert all(t["wall"] > 0 and t["cpu"] >= 0 for t in timing.values())
    header = server_timing(timing)
    assert header.count(";dur=") == 6 and "analysis-cpu;dur=" in header


@pytest.mark.parametrize(("args", "message"), [
    (["--d4", "0"], "d4 > 0"),
    (["--preset", "fig4-C", "--d2", "1"], "--preset cannot be combined"),
    (["--preset", "nope"], "unknown preset"),
    (["--preset", "fig4-C", "--port", "70000"], "70000 is not allowed"),
    (["--preset", "fig4-C", "--resolution", "9999"], "9999 is not allowed"),
    (["--preset", "fig4-C", "--host", "no such host.invalid"], "--host"),
])
def test_bad_flags_are_one_line_and_exit_2(args, message):
    result = subprocess.run([sys.executable, "-m", "orthorobots", "studio", "--no-browser", *args],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and message in result.stderr, result.stderr


def _tree(pid: int) -> list[psutil.Process]:
    root = psutil.Process(pid)
    return [root, *root.children(recursive=True)]


def _gone(processes, timeout: float = 15.0) -> bool:
    _, alive = psutil.wait_procs(processes, timeout=timeout)
    return not [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


@pytest.mark.parametrize("stop", ["SIGTERM", "SIGINT", "SIGKILL-parent"])
def test_the_cli_serves_on_loopback_and_leaves_nothing_after_a_signal(stop):
    proc = subprocess.Popen([sys.executable, "-m", "orthorobots", "studio", "--preset", "fig4-C", "--no-browser",
                             "--port", "0", "--resolution", "32"], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()
        assert "http://127.0.0.1:" in line, (line, proc.poll())
        url = line.split()[-1]
        assert "family=C" in url and "preset=fig4-C" in url
        with urllib.request.urlopen(url, timeout=30) as page:
            assert "orthorobots studio" in page.read().decode()
        topology = url.replace("/?", "/api/topology?")  # starts the server's worker process
        with urllib.request.urlopen(topology, timeout=120) as answer:
            assert json.loads(answer.read())["well_connected"] is True
        tree = _tree(proc.pid)
        assert len(tree) >= 3, tree  # the command, its server and the server's worker
        listening = [c for p in tree for c in p.net_connections("inet") if c.status == psutil.CONN_LISTEN]
        assert listening and all(ipaddress.ip_address(c.laddr.ip).is_loopback for c in listening)
        if stop == "SIGKILL-parent":
            proc.kill()
        else:
            proc.send_signal(getattr(signal, stop))
            assert proc.wait(timeout=30) in (0, 128 + signal.SIGTERM)
        assert _gone(tree)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.communicate(timeout=30)


@pytest.fixture(scope="module")
def studio():
    with Studio(preset="fig12-C", port=0) as running:
        yield running
    assert not running.alive()


def _status(url: str, **headers) -> int:
    request = urllib.request.Request(url, headers=headers, method=headers.pop("method", "GET"))
    try:
        with urllib.request.urlopen(request, timeout=60) as response:
            return response.status
    except urllib.error.HTTPError as error:
        return error.code


def test_host_and_origin_are_checked_and_nothing_comes_from_outside(studio):
    base = studio.base_url
    port = base.rsplit(":", 1)[1].strip("/")
    assert _status(base + "api/config") == 200
    assert _status(base + "api/config", Host=f"localhost:{port}") == 200
    assert _status(base + "api/config", Host=f"attacker.example:{port}") == 403  # DNS rebinding
    assert _status(base + "api/config", Origin="http://attacker.example") == 403
    assert _status(base + "api/prove?" + studio.state.query(), method="POST") == 403  # a POST from no page
    with urllib.request.urlopen(base, timeout=30) as page:
        html = page.read().decode()
        assert "default-src 'self'" in page.headers["Content-Security-Policy"]
    assert "http" not in html.replace('xmlns="http://www.w3.org/2000/svg"', "")  # every file from this server


def test_downloads_are_the_geometry_and_the_urdf_of_the_design(studio):
    from orthorobots.analysis.geometry import section_geometry
    from orthorobots.robot.urdf import urdf_string

    query = studio.state.query()
    with urllib.request.urlopen(studio.base_url + "api/geometry?" + query, timeout=60) as response:
        assert "attachment" in response.headers["Content-Disposition"]
        exported = response.read().decode()
    assert exported == section_geometry(analyze(PRESETS["fig12-C"], backend="closed-form")).to_json(indent=1)
    with urllib.request.urlopen(studio.base_url + "api/urdf?" + query, timeout=60) as response:
        assert response.read().decode() == urdf_string(PRESETS["fig12-C"])


def test_a_refused_design_answers_the_refusals_message(studio):
    with pytest.raises(InvalidParameter) as refusal:
        Design(r2=1e-13, d4=4.0)
    with urllib.request.urlopen(studio.base_url + "api/section?family=C&r2=1e-13&d4=4", timeout=60) as response:
        answer = json.loads(response.read())
    assert answer == {"ok": False, "error": str(refusal.value), "parameter": "r2"}


# -------------------------------------------------------------------------------------------- in headless Chromium
def _browser():
    missing = shutil.which("chromium") is None or shutil.which("chromedriver") is None
    try:
        import selenium  # noqa: F401
    except ImportError:
        missing = True
    if missing:
        if os.environ.get("CI"):
            pytest.fail("chromium, chromium-driver and selenium are needed: CI must install them")
        pytest.skip("chromium, chromium-driver or selenium is not installed")
    from orthorobots.studio import headless

    return headless


@pytest.fixture(scope="module")
def page(studio):
    headless = _browser()
    driver = headless.chromium()
    browser = _tree(driver.service.process.pid)
    log: list = []
    driver.console = log
    try:
        yield driver, headless
    finally:
        headless.close(driver)
        assert _gone(browser), "the browser left processes running"


def _console(driver) -> list:
    driver.console += [e for e in driver.get_log("browser") if e["level"] == "SEVERE"]
    return driver.console


def _value(driver, key: str) -> float:
    return float(driver.find_element("id", f"r-{key}").get_attribute("data-value"))


@pytest.mark.browser
def test_moving_a_slider_gives_the_eta_of_analyze(studio, page):
    driver, headless = page
    headless.open_page(driver, studio.url)
    assert _value(driver, "eta") == pytest.approx(analyze(PRESETS["fig12-C"], backend="closed-form").eta,
                                                  abs=ETA_TOL)
    headless.move_slider(driver, "r2", 3.37)
    expected = analyze(Design(r2=3.37, d4=4.0), backend="closed-form")
    assert abs(_value(driver, "eta") - expected.eta) <= ETA_TOL
    assert abs(_value(driver, "a_rdw") - expected.rdw.edge) <= ETA_TOL * expected.rho_max
    assert driver.find_element("id", "r2").get_attribute("value") == "3.37"
    # The URL holds the state (written within URL_EVERY = 0.4 s of a change): a reload brings the same design back.
    headless.wait_for(driver, "return location.search.indexOf('r2=3.37') >= 0", timeout=2)
    assert "r2=3.37" in driver.current_url and "preset" not in driver.current_url
    headless.open_page(driver, driver.current_url)
    assert abs(_value(driver, "eta") - expected.eta) <= ETA_TOL
    assert driver.find_element("id", "r2").get_attribute("value") == "3.37"
    assert _console(driver) == []


@pytest.mark.browser
def test_hover_shows_the_ik_solutions_and_a_click_poses_the_robot(studio, page):
    from selenium.webdriver.common.action_chains import ActionChains

    driver, headless = page
    headless.open_page(driver, studio.base_url + "?preset=fig12-G")
    design = PRESETS["fig12-G"]
    target = (3.1, 0.7)
    svg = driver.find_element("id", "section")
    offset = driver.execute_script(
        "const svg = arguments[0], p = svg.createSVGPoint(); p.x = arguments[1]; p.y = -arguments[2];"
        "const q = p.matrixTransform(svg.getScreenCTM()), r = svg.getBoundingClientRect();"
        "return [q.x - (r.left + r.width / 2), q.y - (r.top + r.height / 2)];", svg, *target)
    ActionChains(driver).move_to_element_with_offset(svg, round(offset[0]), round(offset[1])).perform()
    point = headless.wait_for(driver, "return window.studio.point")
    assert abs(point["rho"] - target[0]) < 0.05 and abs(point["z"] - target[1]) < 0.05  # within a pixel or two
    q, count = inverse_kinematics(design, [[point["rho"], 0.0, point["z"]]])
    assert point["count"] == int(count[0]) == 4
    assert int(driver.find_element("id", "h-count").text) == point["count"]
    shown = np.array([s["q"] for s in point["solutions"]])
    expected = q[0, :int(count[0])]
    for row in expected:  # the same set of solutions (to round-off: the page's server runs the compiled engine)
        assert np.abs(np.angle(np.exp(1j * (shown - row)))).max(axis=1).min() < 1e-9
    kinv = [float(c.text) for c in driver.find_elements("css selector", "#h-solutions .kinv")]
    np.testing.assert_allclose(kinv, [s["kinv"] for s in point["solutions"]], atol=5e-5)
    ActionChains(driver).click().perform()
    posed = headless.wait_for(driver, "return window.studio.posed")
    assert posed["index"] == 0 and np.allclose(posed["q"], point["solutions"][0]["q"])
    ActionChains(driver).click().perform()
    headless.wait_for(driver, "return window.studio.posed && window.studio.posed.index === 1")
    # The SVG export is the section as drawn: well-formed, with both squares.
    figure = ElementTree.fromstring(driver.execute_script("return window.studio.svgText()"))
    ids = {e.get("id") for e in figure.iter()}
    assert {"rdw-square", "regular-square", "kmin-curve", "boundary-curves"} <= ids
    assert _console(driver) == []


@pytest.mark.browser
def test_prove_reads_proved(studio, page):
    driver, headless = page
    headless.open_page(driver, studio.base_url + "?preset=fig12-B1")
    driver.find_element("id", "prove").click()
    headless.wait_for(driver, "const s = window.studio.proof; return s && !s.running", timeout=120, every=0.2)
    assert driver.find_element("id", "proof-status").text == "proved"
    for name in ("regular", "rdw"):
        assert driver.find_element("id", f"proof-{name}").text.split(": ")[1].startswith("proved")
    assert _console(driver) == []


@pytest.mark.browser
def test_a_refused_design_shows_its_message_and_no_stale_figure(studio, page):
    driver, headless = page
    headless.open_page(driver, studio.url)
    driver.execute_script("const n = document.getElementById('r2'); n.value = '1e-13';"
                          "n.dispatchEvent(new Event('change'));")
    message = headless.wait_for(driver, "return window.studio.error")
    with pytest.raises(InvalidParameter) as refusal:
        Design(r2=1e-13, d4=4.0)
    assert message == str(refusal.value) == driver.find_element("id", "error").text
    assert driver.execute_script("return document.getElementById('section').childElementCount") == 0
    assert _console(driver) == []


@pytest.mark.browser
def test_nothing_listens_beyond_loopback(studio, page):
    driver, _ = page
    processes = [*_tree(studio.pid), *_tree(driver.service.process.pid)]
    listening = []
    for proc in processes:
        try:
            listening += [c for c in proc.net_connections("inet") if c.status == psutil.CONN_LISTEN]
        except psutil.NoSuchProcess:
            pass
    assert listening and all(ipaddress.ip_address(c.laddr.ip).is_loopback for c in listening), listening
