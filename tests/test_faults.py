"""The second fault campaign (issue 20), library side: every case that gave a traceback, a wrong answer or was
accepted, with the behaviour it has now.

Items: 1 the topology does not depend on the unit; 2 no overflow on the lengths the README allows; 3 a damaged sweep
store is refused in one line and repaired point for point; 4 a full disk is one clear error and the sweep resumes;
7 the Host-header guard holds on every interface; 9 API misuse raises the package's own errors; 11 no lock file is
left beside a store.  Warnings are errors (pyproject), so "no RuntimeWarning" is checked by every test.
"""

from __future__ import annotations

import base64
import contextlib
import errno
import json
import math
import os
import shutil
import socket
import subprocess
import sys
from http.client import HTTPConnection
from pathlib import Path

import numpy as np
import pytest

from orthorobots import Design, InvalidParameter, OrthorobotsError, analyze, preset
from orthorobots.analysis.topology import classify
from orthorobots.exceptions import StoreError
from orthorobots.sweep.run import run_sweep, sweep_options
from orthorobots.sweep.store import DONE, FAILED, SweepFile, SweepStore

PYTHON = [sys.executable, "-m", "orthorobots"]


def run_cli(*args, timeout=600):
    return subprocess.run([*PYTHON, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def strict_json(text: str):
    """``json.loads`` that refuses NaN and Infinity (not JSON)."""
    def refuse(name):
        raise ValueError(f"{name} in the JSON output")

    return json.loads(text, parse_constant=refuse)


def snapshot(path: Path) -> dict:
    return {str(p.relative_to(path)): p.read_bytes() if p.is_file() else None for p in sorted(path.rglob("*"))}


# -- 1: the topology does not depend on the unit ------------------------------------------------------------------
def scaled_design(s: float) -> Design:
    return Design(d2=s, d3=2 * s, r2=s, r3=0.5 * s, d4=1.5 * s)  # cuspidal: 4 cusps at s = 1


@pytest.fixture(scope="module")
def unit_topology():
    return classify(scaled_design(1.0), resolution=32)


@pytest.mark.parametrize("s", [1e-150, 1e-50, 1e-8, 1e-3, 1e50, 1e100, 1e150])
def test_classify_is_the_same_at_every_scale(unit_topology, s):
    ref, topo = unit_topology.to_dict(), classify(scaled_design(s), resolution=32)
    got = topo.to_dict()
    assert ref["cusps"] == 4 and ref["cuspidal"]
    for key in ("cusps", "nodes", "cuspidal", "fully_4_solution", "t_connected", "well_connected",
                "interior_singular_points"):
        assert got[key] == ref[key], key
    assert len(got["voids"]) == len(ref["voids"])
    # ratios: the same grid counts, so equal to rounding (1e-12)
    assert got["two_solution_ratio"] == pytest.approx(ref["two_solution_ratio"], rel=1e-12)
    assert got["workspace_ratio"] == pytest.approx(ref["workspace_ratio"], rel=1e-12)
    for n, ratio in ref["region_area_ratios"].items():
        assert got["region_area_ratios"][n] == pytest.approx(ratio, rel=1e-12, abs=1e-15)
    # lengths scale with s (to 1e-9: the cusps are refined to 1e-12 rad), areas with s**2 while they fit a float
    np.testing.assert_allclose(np.array(got["cusp_points"]) / s, ref["cusp_points"], rtol=1e-9, atol=1e-9)
    assert got["rho_max"] / s == pytest.approx(ref["rho_max"], rel=1e-12)
    assert topo.workspace_area / s**2 == pytest.approx(unit_topology.workspace_area, rel=1e-12)
    strict_json(json.dumps(got))


@pytest.mark.parametrize("lengths", [{"r2": 1e-200, "d4": 1.5e-200}, {"r2": 1e200, "d4": 1e200},
                                     {"d2": 1e200, "d3": 1e200, "r2": 1e200, "r3": 1e200, "d4": 1e200}])
def test_classify_at_the_ends_of_the_length_range(lengths):
    topo = classify(Design(**lengths), resolution=16)
    unit = classify(Design(**lengths).scaled(1 / Design(**lengths).length_scale), resolution=16)
    assert topo.to_dict()["cusps"] == unit.to_dict()["cusps"]
    assert topo.two_solution_ratio == pytest.approx(unit.two_solution_ratio, rel=1e-12)
    payload = strict_json(json.dumps(topo.to_dict()))
    big = max(lengths.values()) > 1
    assert (payload["workspace_area"] is None) == big  # 1e400 does not fit a float: null, with its ratio beside it
    assert payload["workspace_ratio"] == pytest.approx(unit.workspace_ratio, rel=1e-12)


# -- 2: no overflow on the lengths the README allows --------------------------------------------------------------
@pytest.fixture(scope="module")
def unit_analysis():
    return analyze(Design(r2=1.0, d4=1.0), resolution=16, backend="closed-form")


@pytest.mark.parametrize(("s", "backend"), [(1e180, "closed-form"), (1e190, "closed-form"), (1e200, "closed-form"),
                                            (1e180, "pinocchio"), (1e200, "pinocchio"), (1e-200, "closed-form"),
                                            (1e150, "closed-form")])
def test_analyze_huge_and_tiny_lengths(unit_analysis, s, backend):
    result = analyze(Design(r2=s, d4=s), resolution=16, backend=backend)
    assert result.eta == pytest.approx(unit_analysis.eta, rel=1e-9)
    ratios, unit_ratios = result.section.area_ratios(), unit_analysis.section.area_ratios()
    assert ratios == pytest.approx(unit_ratios, rel=1e-12)
    rho_max = result.rho_max
    for n, area in result.section.areas().items():
        if ratios[n] == 0:
            assert area == 0
        elif math.log10(ratios[n]) + 2 * math.log10(rho_max) > 308.3:  # the true area exceeds the float range
            assert area == math.inf
        elif math.log10(ratios[n]) + 2 * math.log10(rho_max) > -307:
            assert area / rho_max / rho_max == pytest.approx(ratios[n], rel=1e-12)
    payload = strict_json(json.dumps(result.to_dict()))
    assert payload["ik_region_area_ratios"] == pytest.approx({str(k): v for k, v in unit_ratios.items()}, rel=1e-12)


@pytest.mark.parametrize("args", [
    ["analyze", "--r2", "1e180", "--d4", "1e180", "--resolution", "16", "--backend", "closed-form"],
    ["analyze", "--r2", "1e200", "--d4", "1e200", "--resolution", "16", "--json"],
    ["classify", "--r2", "1e-200", "--d4", "1.5e-200", "--resolution", "16"],
    ["classify", "--d2", "1e100", "--d3", "2e100", "--r2", "1e100", "--r3", "5e99", "--d4", "1.5e100",
     "--resolution", "16", "--json"],
])
def test_cli_on_huge_and_tiny_lengths_exits_0_without_a_warning(args):
    result = run_cli(*args)
    assert result.returncode == 0, result.stderr
    assert "Traceback" not in result.stderr and "Warning" not in result.stderr, result.stderr
    if "--json" in args:
        strict_json(result.stdout)


# -- 3: damaged stores are refused in one line and repaired point for point ---------------------------------------
STORE_OPTIONS = {"grid": 4, "resolution": 16}
SWEEP = ["sweep", "--type", "G", "--grid", "4", "--resolution", "16", "--jobs", "1", "--no-optimize", "--out"]


@pytest.fixture(scope="module")
def finished_store(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "G.zarr"
    run_sweep(sweep_options("G", **STORE_OPTIONS), out, jobs=1, progress=False, chunk=4)
    return out


def test_a_finished_sweep_leaves_no_lock_file(finished_store):  # item 11
    assert sorted(p.name for p in finished_store.parent.iterdir()) == ["G.zarr"]


def _set_status(path, points, value):
    import zarr

    zarr.open_group(str(path), mode="r+")["status"][points] = value


def _junk(path, name, k):
    chunk = path / name / "c" / str(k)
    if name == "rdw_center":
        chunk = chunk / "0"
    chunk.write_bytes(np.random.default_rng(k).integers(0, 256, 64, dtype=np.uint8).tobytes())


def _first_done_with_rdw(path) -> int:
    data = SweepStore.open(path).load()
    return int(np.flatnonzero((data.status == DONE) & (data.eta > 0))[0])


DAMAGES = {  # name: (damage, damaged points (None: those of the chunk of the first point with an RDW), message)
    "one eta chunk deleted": (lambda p: (p / "eta" / "c" / "1").unlink(), range(4, 8),
                              "done points without a finite eta: 4"),
    "every eta chunk deleted": (lambda p: shutil.rmtree(p / "eta" / "c"), range(16),
                                "done points without a finite eta: 16"),
    "status 7": (lambda p: _set_status(p, [3, 5, 6], 7), [3, 5, 6], "status values other than 0, 1, 2: 3"),
    "junk eta chunk": (lambda p: _junk(p, "eta", 2), range(8, 12), "unreadable chunks of array 'eta': 4"),
    "junk status chunk": (lambda p: _junk(p, "status", 3), range(12, 16), "unreadable chunks of array 'status': 4"),
    "rdw_center chunk deleted": (
        lambda p: shutil.rmtree(p / "rdw_center" / "c" / str(_first_done_with_rdw(p) // 4)), None,
        "done points with an RDW but no centre"),
}


def _damaged(finished_store, tmp_path, case):
    out = tmp_path / "G.zarr"
    shutil.copytree(finished_store, out)
    damage, points, message = DAMAGES[case]
    if points is None:
        k = _first_done_with_rdw(out) // 4
        data = SweepStore.open(out).load()
        points = [i for i in range(4 * k, 4 * k + 4) if data.eta[i] > 0]
    damage(out)
    return out, sorted(points), message


@pytest.mark.parametrize("case", DAMAGES)
def test_a_damaged_store_is_refused_in_one_line_and_left_as_it_is(finished_store, tmp_path, case):
    out, _, message = _damaged(finished_store, tmp_path, case)
    before = snapshot(out)
    with pytest.raises(StoreError, match=message) as error:
        run_sweep(sweep_options("G", **STORE_OPTIONS), out, jobs=1, progress=False)
    assert "\n" not in str(error.value) and "repair" in str(error.value)
    assert snapshot(out) == before and not Path(f"{out}.lock").exists()


@pytest.mark.parametrize("case", DAMAGES)
def test_repair_recomputes_exactly_the_damaged_points(finished_store, tmp_path, case):
    out, points, _ = _damaged(finished_store, tmp_path, case)
    found = SweepStore.open(out).inspect()
    assert found.points.tolist() == points and found.fatal is None
    result = run_sweep(sweep_options("G", **STORE_OPTIONS), out, jobs=1, progress=False, repair=True)
    assert result.computed == len(points)
    SweepStore.open(out).verify()
    repaired, reference = SweepStore.open(out).load(), SweepStore.open(finished_store).load()
    np.testing.assert_array_equal(repaired.status, reference.status)
    np.testing.assert_allclose(repaired.eta, reference.eta, rtol=0, atol=1e-12)
    np.testing.assert_allclose(repaired.rdw_center, reference.rdw_center, rtol=0, atol=1e-12)
    assert not Path(f"{out}.lock").exists()


@pytest.mark.parametrize("case", ["one eta chunk deleted", "status 7", "junk eta chunk"])
def test_the_sweep_command_refuses_a_damaged_store_with_exit_2(finished_store, tmp_path, case):
    out, _, message = _damaged(finished_store, tmp_path, case)
    result = run_cli(*SWEEP, out)
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2 and len(lines) == 1 and message in lines[0], result.stderr
    assert "nothing to compute" not in result.stdout


def test_the_sweep_command_repairs_with_repair(finished_store, tmp_path):
    out, points, _ = _damaged(finished_store, tmp_path, "status 7")
    result = run_cli(*SWEEP, out, "--repair")
    assert result.returncode == 0, result.stderr
    assert f"{len(points)} of" not in result.stdout or "nothing to compute" not in result.stdout
    SweepStore.open(out).verify()
    np.testing.assert_array_equal(SweepStore.open(out).load().status, SweepStore.open(finished_store).load().status)


def test_a_junk_chunk_of_a_large_store_gives_one_line_not_event_loop_tracebacks(finished_store, tmp_path):
    """72 chunks: zarr reads many at once, and the reads left pending used to be reported at exit."""
    from orthorobots.robot.space import space

    options = sweep_options("G", grid=24, resolution=16)
    provenance = {**SweepStore.open(finished_store).provenance, "options": options.to_record()}
    out = tmp_path / "big.zarr"
    store = SweepStore.create(out, space("G").grid_points(24, *options.range), provenance, chunk=8)
    for k in range(math.ceil(store.n / store.chunk)):
        values = store.read_chunk(k)
        values["eta"][:], values["regular_ratio"][:], values["rdw_center"][:], values["status"][:] = 0.3, 0.5, 1.0, 1
        store.write_chunk(k, values)
    _junk(out, "eta", 30)
    result = run_cli("sweep", "--type", "G", "--grid", "24", "--resolution", "16", "--jobs", "1", "--no-optimize",
                     "--out", out)
    assert result.returncode == 2 and result.stderr.count("\n") == 1, result.stderr
    assert "unreadable chunks of array 'eta': 8" in result.stderr


def test_damaged_values_are_refused_when_a_store_is_loaded(finished_store, tmp_path):
    out, _, _ = _damaged(finished_store, tmp_path, "one eta chunk deleted")
    with pytest.raises(StoreError, match="done points without a finite eta: 4"):
        SweepFile.load(out)


def test_damaged_grid_points_cannot_be_repaired(finished_store, tmp_path):
    out = tmp_path / "G.zarr"
    shutil.copytree(finished_store, out)
    (out / "points" / "c" / "0" / "0").write_bytes(b"junk")
    for repair in (False, True):
        with pytest.raises(StoreError, match="grid points cannot be read"):
            run_sweep(sweep_options("G", **STORE_OPTIONS), out, jobs=1, progress=False, repair=repair)


def nan_eta(design, options):
    return math.nan, 0.5, (1.0, 0.0)


def test_a_non_finite_evaluation_is_recorded_as_a_failure_not_as_damage(tmp_path):
    out = tmp_path / "C.zarr"
    result = run_sweep(sweep_options("C", grid=3, resolution=16), out, jobs=1, progress=False, evaluate=nan_eta)
    assert (result.status == FAILED).all() and "evaluate gave eta=nan" in result.data.errors[0]
    SweepStore.open(out).verify()


# -- 4: a full disk is one clear error, and the sweep resumes -----------------------------------------------------
def smooth(design, options):
    """A fast deterministic stand-in for the analysis."""
    x, y = design.d2 + design.d3 + design.r2, design.d4
    eta = 0.5 + 0.1 * math.sin(x) * math.cos(y)
    return eta, 0.8 * eta, (1.0 + 0.1 * x, 0.05 * y)


def _disk_full_after(monkeypatch, writes: int) -> None:
    """Chunk files after the first ``writes`` fail with ENOSPC (zarr's local store writes every file by ``_put``)."""
    import zarr.storage._local as local

    put, count = local._put, [0]

    def full(path, value, exclusive=False):
        if "/c/" in str(path):
            count[0] += 1
            if count[0] > writes:
                raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return put(path, value, exclusive=exclusive)

    monkeypatch.setattr(local, "_put", full)


@pytest.mark.parametrize("writes", [0, 5, 13])
def test_disk_full_is_one_store_error_and_the_sweep_resumes_to_the_same_result(tmp_path, monkeypatch, writes):
    options = sweep_options("H", grid=6, resolution=16)
    out = tmp_path / "H.zarr"
    with monkeypatch.context() as patch:
        _disk_full_after(patch, writes)
        with pytest.raises(StoreError) as error:
            run_sweep(options, out, jobs=1, progress=False, chunk=4, evaluate=smooth)
    message = str(error.value)
    assert str(out) in message and "no space left" in message and "\n" not in message
    assert error.value.__cause__ is None and error.value.__suppress_context__  # no chained KeyError or OSError
    assert not Path(f"{out}.lock").exists()
    if writes:  # else the store could not be created: the next run creates it
        SweepStore.open(out).verify()  # what was written is sound
    resumed = run_sweep(options, out, jobs=1, progress=False, evaluate=smooth)
    whole = run_sweep(options, tmp_path / "whole.zarr", jobs=1, progress=False, chunk=4, evaluate=smooth)
    assert resumed.computed > 0
    for name in ("status", "eta", "regular_ratio", "rdw_center"):
        np.testing.assert_array_equal(getattr(resumed.data, name), getattr(whole.data, name))


def test_disk_full_through_the_command_is_exit_2_and_one_line(tmp_path, monkeypatch, capsys):
    from orthorobots.cli import main

    _disk_full_after(monkeypatch, 6)
    out = tmp_path / "G.zarr"
    assert main([*SWEEP, str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "no space left on the device" in err and "Traceback" not in err


def test_a_store_error_travels_back_from_a_worker_process_whole():
    import pickle

    error = pickle.loads(pickle.dumps(StoreError("/x/G.zarr", "cannot be written: no space left on the device")))
    assert isinstance(error, StoreError) and error.path == "/x/G.zarr" and str(error).startswith("/x/G.zarr: ")


# -- 7: the Host-header guard holds on every interface ------------------------------------------------------------
@contextlib.contextmanager
def server_on_every_interface(**kwargs):
    """A real server bound to 0.0.0.0 on a free port: ``(server, port)``; ended (and checked gone) after."""
    psutil = pytest.importorskip("psutil")
    from orthorobots.scene.server import MeshcatServer

    server = MeshcatServer(host="0.0.0.0", port=0, **kwargs)
    child = psutil.Process(server.pid)
    try:
        yield server, int(server.web_url.rsplit(":", 1)[1].split("/")[0])
    finally:
        server.close()
        alive = psutil.wait_procs([child], timeout=10)[1]
        assert not [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE]


@pytest.fixture(scope="module")
def open_server():
    with server_on_every_interface() as running:
        yield running


def _status(port: int, host: str, websocket: bool) -> int:
    """Status of a GET of the page (or of a websocket upgrade) at 127.0.0.1:port sent with ``Host: host``."""
    headers = {"Host": host}
    if websocket:
        headers.update({"Upgrade": "websocket", "Connection": "Upgrade", "Sec-WebSocket-Version": "13",
                        "Sec-WebSocket-Key": base64.b64encode(os.urandom(16)).decode()})
    connection = HTTPConnection("127.0.0.1", port, timeout=20)
    try:
        connection.request("GET", "/" if websocket else "/static/", headers=headers)
        return connection.getresponse().status
    finally:
        connection.close()


@pytest.mark.parametrize(("host", "allowed"), [
    ("attacker.example:{port}", False), ("attacker.example", False), ("localhost.attacker.example:{port}", False),
    ("127.0.0.1:{port}", True), ("localhost:{port}", True), ("LocalHost:{port}", True), ("0.0.0.0:{port}", True),
    ("{hostname}:{port}", True), ("mybox.test:{port}", False),
])
@pytest.mark.parametrize("websocket", [False, True])
def test_a_server_on_every_interface_answers_only_its_own_names(open_server, host, allowed, websocket):
    _, port = open_server
    status = _status(port, host.format(port=port, hostname=socket.gethostname()), websocket)
    assert status == ((101 if websocket else 200) if allowed else 403)


@pytest.mark.parametrize(("host", "allowed"), [("mybox.test:{port}", True), ("MYBOX.test:{port}", True),
                                              ("mybox.test:1", False), ("other.test:{port}", False)])
def test_allow_hosts_adds_names(host, allowed):
    with server_on_every_interface(allow_hosts=["mybox.test"]) as (_, port):
        for websocket in (False, True):
            assert _status(port, host.format(port=port), websocket) == ((101 if websocket else 200) if allowed
                                                                        else 403)


@pytest.mark.parametrize("names", [["http://mybox.test"], ["my box"], [""], ["a/b"], "mybox.test", [3]])
def test_allow_hosts_takes_host_names_only(names):
    from orthorobots.scene.server import MeshcatServer

    with pytest.raises(InvalidParameter, match="allow_hosts"):
        MeshcatServer(allow_hosts=names)


# -- 9: API misuse raises the package's own errors, naming what is valid ------------------------------------------
def _kinematics(backend):
    from orthorobots import make_kinematics

    return make_kinematics(preset("fig4-C"), backend)


def _misuse():
    from orthorobots import certify, make_kinematics, urdf_string
    from orthorobots.proof.certificate import quick_check
    from orthorobots.robot.conditioning import inverse_condition
    from orthorobots.robot.ik import inverse_kinematics

    d = preset("fig4-C")
    return {
        "certify('x')": (lambda tmp: certify("x"), "analysis='x'.*an Analysis"),
        "certify(design)": (lambda tmp: certify(d), "analysis=.*orthorobots.analyze"),
        "quick_check('x')": (lambda tmp: quick_check("x"), "analysis='x'.*an Analysis"),
        "urdf_string(preset name)": (lambda tmp: urdf_string("fig4-C"), r"design='fig4-C'.*preset\('fig4-C'\)"),
        "inverse_kinematics(preset name)": (lambda tmp: inverse_kinematics("fig4-C", [[1.5, 0, 0]]),
                                            "design='fig4-C'"),
        "classify(preset name)": (lambda tmp: classify("fig4-C"), r"design='fig4-C'.*preset\('fig4-C'\)"),
        "make_kinematics(preset name)": (lambda tmp: make_kinematics("fig4-C", "closed-form"), "design='fig4-C'"),
        "inverse_kinematics two columns": (lambda tmp: inverse_kinematics(d, [[1.5, 0]]),
                                           r"points=.*\(1, 2\).*shape \(n, 3\)"),
        "inverse_kinematics text": (lambda tmp: inverse_kinematics(d, "abc"), r"points=.*shape \(n, 3\)"),
        "inverse_condition 2x2": (lambda tmp: inverse_condition(np.zeros((2, 2))), r"jacobians=.*\(\.\.\., 3, 3\)"),
        "run_sweep partial options": (lambda tmp: run_sweep({"type": "H"}, None, jobs=1, progress=False),
                                      "options=.*sweep_options"),
        "write_urdf onto a folder": (lambda tmp: _write_urdf(d, tmp), "path=.*not a folder"),
        "write_urdf under a file": (lambda tmp: _write_urdf(d, _a_file(tmp) / "r.urdf"), "path=.*"),
        "positions (3,)": (lambda tmp: _kinematics("closed-form").positions(np.zeros(3)), r"q=.*\(3,\).*\(n, 3\)"),
        "positions (2, 4)": (lambda tmp: _kinematics("closed-form").positions(np.zeros((2, 4))), r"q=.*\(2, 4\)"),
        "jacobians (2, 4)": (lambda tmp: _kinematics("closed-form").jacobians(np.zeros((2, 4))), r"q=.*\(2, 4\)"),
        "pinocchio positions (2, 4)": (lambda tmp: _kinematics("pinocchio").positions(np.zeros((2, 4))),
                                       r"q=.*\(2, 4\)"),
        "Design(d4='1.5')": (lambda tmp: Design(d4="1.5"), "d4='1.5'.*not str"),
        "Design(d4=True)": (lambda tmp: Design(d4=True), "d4=True.*not bool"),
        "Design(r2=numpy True)": (lambda tmp: Design(d4=1.0, r2=np.True_), "r2=.*not bool"),
        "sweep_options text range": (lambda tmp: sweep_options("H", value_range=(1, "a")), "range="),
    }


def _write_urdf(design, path):
    from orthorobots import write_urdf

    return write_urdf(design, path)


@pytest.mark.parametrize("case", list(_misuse()))
def test_api_misuse_raises_invalid_parameter_naming_what_is_valid(case, tmp_path):
    call, match = _misuse()[case]
    with pytest.raises(InvalidParameter, match=match):
        call(tmp_path)


def test_the_valid_neighbours_of_the_misuse_cases_still_work(tmp_path):
    from orthorobots import write_urdf
    from orthorobots.robot.ik import inverse_kinematics

    d = Design(d4=np.float64(1.5), r2=np.int64(1))
    assert d == preset("fig4-C")
    q, n = inverse_kinematics(d, [1.5, 0.0, 0.0])  # one point
    assert q.shape == (1, 4, 3) and int(n[0]) == 4
    assert _kinematics("closed-form").positions(np.zeros((2, 3))).shape == (2, 3)
    assert write_urdf(d, tmp_path / "r.urdf").read_text().startswith("<?xml")


# -- 11: no lock file beside a store ------------------------------------------------------------------------------
def _a_file(folder):
    path = folder / "a-file"
    path.write_text("x")
    return path


def test_a_refused_sweep_onto_a_regular_file_leaves_no_lock(tmp_path):
    target = tmp_path / "afile"
    target.write_text("not a store")
    with pytest.raises(InvalidParameter, match=r"out=.*not an existing file"):
        run_sweep(sweep_options("C", grid=3, resolution=16), target, jobs=1, progress=False, evaluate=smooth)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_the_lock_refuses_a_second_holder_and_is_removed_on_release(tmp_path):
    from orthorobots.sweep._lock import locked

    store = tmp_path / "G.zarr"
    with locked(store):
        assert Path(f"{store}.lock").read_text() == str(os.getpid())
        with pytest.raises(OrthorobotsError, match=rf"being written by another sweep \(pid {os.getpid()}\)"):
            with locked(store):
                pass
    assert not Path(f"{store}.lock").exists()
    with locked(store):  # free again
        pass
    assert list(tmp_path.iterdir()) == []
