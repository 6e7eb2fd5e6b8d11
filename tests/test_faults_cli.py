"""Faults at the command line (issue 20, its CLI items): each gives exit code 2, one line on stderr, no traceback,
and nothing written where the command refused.

- item 5: ``--jobs`` above the cores is refused on every command that takes it, before any work;
- item 8: ``reproduce --jobs 1000`` is refused before it writes anything;
- item 10: outputs in folders that do not exist yet are written, the folders made (as the default ``--out`` does);
- item 6: ``urdf -o`` onto a symbolic link to nothing or with a name too long, standard output on ``/dev/full`` or
  closed, ``optimize --cache`` on a folder, a file that is no cache (not UTF-8, not JSON, a device) or on a read-only
  file system, ``design --points`` on a binary file, ``/dev/zero`` or a folder;
- item 10: ``--json`` prints the summary (the proofs' per-sub-square entries behind ``--detail``); a repeated joint
  is refused before the robot is loaded;
- item 11: the one rule for outputs that exist: a regular file is replaced and the "wrote" line says so, a symbolic
  link is refused (no file elsewhere is replaced through it).

Items 5 and 10's memory, time and progress are in ``tests/test_faults_budget.py``.
"""

from __future__ import annotations

import importlib
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest

from orthorobots.cli import main
from orthorobots.cluster import available_cores

CLI = [sys.executable, "-m", "orthorobots"]
#: Where each command's work starts (replaced by a function that fails the test if it is called).
WORK = {"sweep": ("orthorobots.sweep.run", "run_sweep"), "reproduce": ("orthorobots.reproduce", "reproduce"),
        "optimize": ("orthorobots.search.optimize", "optimize"),
        "design": ("orthorobots.search.task", "design_for_task")}
#: A valid command line of each command that takes --jobs.
WITH_JOBS = {"sweep": ["sweep", "--type", "C", "--grid", "3", "--out", "{d}/C.zarr", "--no-optimize"],
             "reproduce": ["reproduce", "--out", "{d}/rep"],
             "optimize": ["optimize", "--family", "E", "--quick", "--no-cache"],
             "design": ["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--type", "C", "--quick"]}


def _forbid_work(monkeypatch, command: str) -> None:
    module, name = WORK[command]

    def refuse(*args, **kwargs):
        raise AssertionError(f"{command} started its work before refusing")

    monkeypatch.setattr(importlib.import_module(module), name, refuse)


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in text, text
    return lines[0]


def run(*args, **kwargs) -> subprocess.CompletedProcess:
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=300, **kwargs)


@pytest.mark.parametrize("jobs", [available_cores() + 1, 1000])
@pytest.mark.parametrize("command", list(WITH_JOBS))
def test_jobs_above_the_cores_is_refused_before_any_work(tmp_path, monkeypatch, capsys, command, jobs):
    _forbid_work(monkeypatch, command)
    argv = [a.format(d=tmp_path) for a in WITH_JOBS[command]] + ["--jobs", str(jobs)]
    assert main(argv) == 2
    line = one_line(capsys.readouterr().err)
    cores = available_cores()
    assert line == (f"orthorobots {command}: error: --jobs={jobs} is not allowed: at most the {cores} cores this "
                    "process may use (or -1 for all)")
    assert list(tmp_path.iterdir()) == []  # reproduce --out DIR: not made


@pytest.mark.parametrize("command", list(WITH_JOBS))
def test_jobs_up_to_the_cores_reaches_the_work(tmp_path, monkeypatch, command):
    """The control of the test above: with --jobs = the cores the same command line gets to its work."""
    _forbid_work(monkeypatch, command)
    argv = [a.format(d=tmp_path) for a in WITH_JOBS[command]] + ["--jobs", str(available_cores())]
    with pytest.raises(AssertionError, match="started its work"):
        main(argv)


def test_outputs_in_missing_folders_are_written_and_the_folders_made(tmp_path, capsys):
    """Issue 20, item 10: ``sweep --out runs/C.zarr --plot runs/C.png`` exited 2 when runs/ did not exist."""
    urdf = tmp_path / "a" / "b" / "c.urdf"
    assert main(["urdf", "--preset", "fig4-C", "-o", str(urdf)]) == 0
    assert urdf.read_text(encoding="utf-8").startswith("<?xml")
    section = tmp_path / "figures" / "deep" / "fig4.svg"
    assert main(["analyze", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "16",
                 "--plot", str(section)]) == 0
    assert b"<svg" in section.read_bytes()[:400]
    store, plot = tmp_path / "runs" / "C.zarr", tmp_path / "maps" / "C.png"
    assert main(["sweep", "--type", "C", "--grid", "4", "--resolution", "16", "--jobs", "1", "--no-optimize",
                 "--no-progress", "--out", str(store), "--plot", str(plot)]) == 0
    assert (store / "zarr.json").is_file() or (store / ".zgroup").is_file()
    assert plot.read_bytes()[:4] == b"\x89PNG"
    capsys.readouterr()


def test_a_refused_command_makes_no_folder(tmp_path, capsys):
    argv = ["sweep", "--type", "C", "--grid", "3", "--out", str(tmp_path / "runs" / "C.zarr"),
            "--plot", str(tmp_path / "maps" / "C.jpg")]
    assert main(argv) == 2
    assert "ending in .png, .svg, .pdf" in one_line(capsys.readouterr().err)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize(("make", "message"), [
    (lambda d: d / "dangling.urdf", "symbolic link to nothing"),
    (lambda d: d / ("r" * 251 + ".urdf"), "names of at most 255 bytes (256 here)"),
    (lambda d: d / ("f" * 300) / "c.urdf", "names of at most 255 bytes (300 here)"),
    (lambda d: d / "gone" / "c.urdf", "gone' is a symbolic link to nothing"),
])
def test_urdf_output_faults_are_one_line(tmp_path, capsys, make, message):
    (tmp_path / "dangling.urdf").symlink_to(tmp_path / "missing" / "target.urdf")
    (tmp_path / "gone").symlink_to(tmp_path / "nowhere")
    before = sorted(p.name for p in tmp_path.iterdir())
    assert main(["urdf", "--preset", "fig4-C", "-o", str(make(tmp_path))]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("orthorobots urdf: error: -o=") and message in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == before  # no target, no folder made


@pytest.mark.parametrize("argv", [["urdf", "--preset", "fig4-C"],
                                  ["analyze", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "16"]])
def test_standard_output_on_a_full_device_is_one_line(argv):
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full on this system")
    with open("/dev/full", "w") as full:
        result = subprocess.run([*CLI, *argv], stdout=full, stderr=subprocess.PIPE, text=True, timeout=300)
    assert result.returncode == 2
    assert one_line(result.stderr).startswith(f"orthorobots {argv[0]}: error: No space left on device")


def test_urdf_to_a_closed_standard_output_is_one_line():
    result = subprocess.run(["sh", "-c", 'exec "$0" -m orthorobots urdf --preset fig4-C >&-', sys.executable],
                            capture_output=False, stderr=subprocess.PIPE, text=True, timeout=300)
    assert result.returncode == 2
    assert one_line(result.stderr) == ("orthorobots urdf: error: standard output is closed; write the URDF to a file "
                                       "with -o PATH")


@pytest.mark.parametrize(("cache", "message"), [("{d}", "a file path, not a folder"),
                                                ("{d}/f/cache.json", "is a file, not a folder")])
def test_optimize_cache_on_a_folder_is_refused_before_any_work(tmp_path, monkeypatch, capsys, cache, message):
    _forbid_work(monkeypatch, "optimize")
    (tmp_path / "f").write_text("x")
    assert main(["optimize", "--family", "E", "--quick", "--cache", cache.format(d=tmp_path)]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith("orthorobots optimize: error: --cache=") and message in line


def test_a_sweep_where_every_point_fails_is_an_error(tmp_path, monkeypatch, capsys):
    """Item 8: "0 of 4 points computed" used to exit 0."""
    import orthorobots.sweep.run as run_module

    real = run_module.run_sweep

    def failing(*args, **kwargs):
        def evaluate(design, options):
            raise RuntimeError("no analysis here")

        return real(*args, **{**kwargs, "evaluate": evaluate})

    monkeypatch.setattr(run_module, "run_sweep", failing)
    code = main(["sweep", "--type", "C", "--grid", "4", "--resolution", "16", "--jobs", "1", "--no-optimize",
                 "--no-progress", "--out", str(tmp_path / "C.zarr")])
    err = capsys.readouterr().err
    assert code == 2 and "every point of the sweep failed (4 of 4)" in one_line(err)


@pytest.mark.parametrize("name", ["http://evil.example", "a b", ""])
def test_a_bad_allow_host_is_one_line_naming_the_option(capsys, name):
    """Item 7: ``show --allow-host`` takes host names only (the guard stays on for every interface)."""
    assert main(["show", "--preset", "fig4-C", "--resolution", "16", "--allow-host", name, "--no-browser"]) == 2
    assert "--allow-host" in one_line(capsys.readouterr().err)


# -- item 10: summary-first JSON; the per-sub-square entries of the proofs behind --detail ---------------------------
def _keys(value) -> set[str]:
    """Every key of a JSON value, at any depth."""
    if isinstance(value, dict):
        return set(value) | {k for v in value.values() for k in _keys(v)}
    if isinstance(value, list):
        return {k for v in value for k in _keys(v)}
    return set()


def _without(value, drop: tuple[str, ...]):
    """``value`` without the keys ``drop``, at any depth."""
    if isinstance(value, dict):
        return {k: _without(v, drop) for k, v in value.items() if k not in drop}
    if isinstance(value, list):
        return [_without(v, drop) for v in value]
    return value


JSON_COMMANDS = {
    "certify": ["certify", "--preset", "fig12-C", "--json", "--no-progress"],
    "analyze --certify": ["analyze", "--preset", "fig12-C", "--certify", "--json", "--no-progress"],
    "optimize": ["optimize", "--family", "C", "--quick", "--no-cache", "--jobs", "1", "--json", "--no-progress"],
    "design": ["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--type", "C", "--quick", "--jobs", "1", "--json",
               "--no-progress"],
}


@pytest.mark.parametrize("case", list(JSON_COMMANDS))
def test_json_is_the_summary_and_detail_adds_the_sub_squares(capsys, case):
    """``certify --preset fig12-C --json`` printed 3013 lines (85 sub-squares of the RDW's proof, each a few lines)."""
    import json

    argv = JSON_COMMANDS[case]
    assert main(argv) == 0
    text = capsys.readouterr().out
    summary = json.loads(text)
    assert main([*argv, "--detail"]) == 0
    detail = json.loads(capsys.readouterr().out)
    assert "components" not in _keys(summary) and "components" in _keys(detail)
    assert _without(detail, ("components", "seconds")) == _without(summary, ("seconds",))  # all else the same
    assert len(text.splitlines()) < 400


def test_a_certificate_summary_leaves_out_the_components_only():
    from orthorobots.proof.certificate import Certificate

    part = {"status": "proved", "claim": "c", "witness": None, "explanation": "2 sub-square(s)", "boxes": 9,
            "smallest_box": 0.1, "seconds": 0.5, "components": [{"det_sign": 1}, {"det_sign": -1}]}
    cert = Certificate(status="proved", seconds=1.0, squares={
        "regular": {**part, "components": []}, "rdw": {**part, "singularity_free": dict(part), "conditioning": part}})
    full, summary = cert.to_dict(), cert.to_dict(detail=False)
    assert full["squares"]["rdw"]["conditioning"]["components"] == part["components"]
    assert "components" not in _keys(summary)
    assert _without(full, ("components",)) == summary


@pytest.mark.parametrize(("argv", "work"), [
    (["certify", "--preset", "fig4-C", "--detail"], ("orthorobots.analysis.pipeline", "analyze")),
    (["analyze", "--preset", "fig4-C", "--certify", "--detail"], ("orthorobots.analysis.pipeline", "analyze")),
    (["optimize", "--family", "E", "--quick", "--detail"], ("orthorobots.search.optimize", "optimize")),
    (["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--quick", "--detail"], ("orthorobots.search.task",
                                                                             "design_for_task")),
])
def test_detail_without_json_is_one_line_before_any_work(monkeypatch, capsys, argv, work):
    module, name = work
    monkeypatch.setattr(importlib.import_module(module), name, _refuse)
    with pytest.raises(SystemExit) as exited:  # the parser's error: exit code 2
        main(argv)
    assert exited.value.code == 2
    assert one_line(capsys.readouterr().err) == (f"orthorobots {argv[0]}: error: --detail needs --json (it adds the "
                                                 "proofs' per-sub-square entries to the JSON)")


def _refuse(*args, **kwargs):
    raise AssertionError("the work started before refusing")


# -- item 10: a repeated joint is refused before the robot is loaded ------------------------------------------------
URDF = Path(__file__).resolve().parents[1] / "urdf" / "fig4-C.urdf"


@pytest.mark.parametrize("command", ["analyze", "certify"])
@pytest.mark.parametrize("source", [["--robot", "ur5"], ["--urdf", str(URDF), "--tip", "tip"]])
@pytest.mark.parametrize(("joints", "repeated"), [("shoulder_pan_joint,shoulder_pan_joint,elbow_joint",
                                                   "shoulder_pan_joint"), ("joint1,joint2,joint2", "joint2")])
def test_repeated_joints_are_refused_before_the_robot_is_loaded(monkeypatch, capsys, command, source, joints,
                                                               repeated):
    """The duplicate-joints error of the docs' example came after the robot was loaded (31 s in the issue)."""
    import orthorobots.analysis.chain as chain

    monkeypatch.setattr(chain, "chain_from_robot", _refuse)
    monkeypatch.setattr(chain, "chain_from_urdf", _refuse)
    assert main([command, *source, "--joints", joints]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"orthorobots {command}: error: joints='{joints}' is not allowed: three distinct joints ('{repeated}' is "
        "given more than once)")


# -- item 6: optimize --cache that is no cache, on a read-only file system; design --points binary or endless ------
CACHES = {
    "not UTF-8": (lambda p: p.write_bytes(b"\xff\xfe\x00\x81 not text"), "this file is not UTF-8 JSON"),
    "not JSON": (lambda p: p.write_text("points: none", encoding="utf-8"), "this file is not UTF-8 JSON"),
    "JSON, no cache": (lambda p: p.write_text("[1, 2, 3]", encoding="utf-8"), 'this JSON has no "points" object'),
}


@pytest.mark.parametrize("case", list(CACHES))
def test_a_cache_that_is_not_one_is_refused_and_left_as_it_is(tmp_path, monkeypatch, capsys, case):
    import orthorobots.search.optimize as search

    write, message = CACHES[case]
    cache = tmp_path / "cache.json"
    write(cache)
    before = cache.read_bytes()
    monkeypatch.setattr(search, "optimize_family", _refuse)
    assert main(["optimize", "--family", "E", "--quick", "--cache", str(cache)]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"orthorobots optimize: error: cache='{cache}' is not allowed: a search's JSON cache (")
    assert message in line and line.endswith("; remove it or give another --cache")
    assert cache.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["cache.json"]


def test_a_device_as_cache_is_refused_without_reading_it(monkeypatch, capsys):
    import orthorobots.search.optimize as search

    if not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero on this system")
    monkeypatch.setattr(search, "optimize_family", _refuse)
    assert main(["optimize", "--family", "E", "--quick", "--cache", "/dev/zero"]) == 2
    assert one_line(capsys.readouterr().err) == ("orthorobots optimize: error: cache='/dev/zero' is not allowed: a "
                                                 "regular file (a search's JSON cache), not a device or a folder")


def test_a_cache_in_a_read_only_folder_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    """A read-only file system, simulated: the folder's write access is refused (as EROFS does, even for root)."""
    import orthorobots._paths as paths

    access = os.access
    monkeypatch.setattr(paths.os, "access", lambda p, mode: False if str(p) == str(tmp_path) and mode & os.W_OK
                        else access(p, mode))
    _forbid_work(monkeypatch, "optimize")
    assert main(["optimize", "--family", "E", "--quick", "--cache", str(tmp_path / "c.json")]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"orthorobots optimize: error: --cache='{tmp_path / 'c.json'}' is not allowed: a path in a writable folder; "
        f"'{tmp_path}' is not writable")


def test_a_cache_that_cannot_be_written_during_the_search_is_one_line(tmp_path, monkeypatch, capsys):
    """The file system turns read-only while the search runs: the first save fails, in one line."""
    import errno

    from orthorobots.search._evalcache import EvaluationCache

    cache = tmp_path / "c.json"

    def read_only(self):
        raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(self.path))

    monkeypatch.setattr(EvaluationCache, "save", read_only)
    assert main(["optimize", "--family", "E", "--quick", "--jobs", "1", "--no-progress", "--cache", str(cache)]) == 2
    assert one_line(capsys.readouterr().err) == f"orthorobots optimize: error: Read-only file system ({cache})"


POINTS = {
    "binary": (lambda d: _bytes(d / "task.csv", bytes(range(256)) * 8), "a text CSV file (UTF-8) of x,y,z lines; "
                                                                        "this one is binary"),
    "/dev/zero": (lambda d: Path("/dev/zero"), "a CSV file of at most 64 MiB"),
    "a folder": (lambda d: d, "a readable CSV file (Is a directory)"),
}


def _bytes(path: Path, data: bytes) -> Path:
    path.write_bytes(data)
    return path


@pytest.mark.parametrize("case", list(POINTS))
def test_design_points_that_are_no_text_are_one_line_before_any_work(tmp_path, monkeypatch, capsys, case):
    make, message = POINTS[case]
    if case == "/dev/zero" and not os.path.exists("/dev/zero"):
        pytest.skip("no /dev/zero on this system")
    points = make(tmp_path)
    _forbid_work(monkeypatch, "design")
    assert main(["design", "--points", str(points), "--quick"]) == 2
    line = one_line(capsys.readouterr().err)
    assert line == f"orthorobots design: error: --points='{points}' is not allowed: {message}"


# -- item 11: the one rule for outputs that exist: a file is replaced and said so, a symbolic link is refused --------
_ANALYZE = ("orthorobots.analysis.pipeline", "analyze")
_TASK = ["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--quick"]
OUTPUTS = {  # command line writing {out}, the option, the output's suffix, where the work starts (None: urdf)
    "urdf -o": (["urdf", "--preset", "fig4-C", "-o", "{out}"], "-o", ".urdf", None),
    "analyze --plot": (["analyze", "--preset", "fig4-C", "--resolution", "16", "--plot", "{out}"], "--plot", ".png",
                       _ANALYZE),
    "analyze --export": (["analyze", "--preset", "fig4-C", "--resolution", "16", "--export", "{out}"], "--export",
                         ".json", _ANALYZE),
    "compare --plot": (["compare", "--preset", "fig4-C", "--plot", "{out}"], "--plot", ".svg",
                       ("orthorobots.search.compare", "compare")),
    "sweep --plot": (["sweep", "--type", "C", "--grid", "3", "--no-optimize", "--out", "{d}/C.zarr", "--plot",
                      "{out}"], "--plot", ".png", ("orthorobots.sweep.run", "run_sweep")),
    "show --html": (["show", "--preset", "fig4-C", "--resolution", "16", "--html", "{out}"], "--html", ".html",
                    _ANALYZE),
    "design -o": ([*_TASK, "-o", "{out}"], "-o", ".urdf", ("orthorobots.search.task", "design_for_task")),
    "design --plot": ([*_TASK, "--plot", "{out}"], "--plot", ".pdf", ("orthorobots.search.task", "design_for_task")),
    "design --html": ([*_TASK, "--html", "{out}"], "--html", ".html", ("orthorobots.search.task", "design_for_task")),
    "optimize --cache": (["optimize", "--family", "E", "--quick", "--cache", "{out}"], "--cache", ".json",
                         ("orthorobots.search.optimize", "optimize")),
}


@pytest.mark.parametrize("case", list(OUTPUTS))
def test_an_output_through_a_symbolic_link_is_refused(tmp_path, monkeypatch, capsys, case):
    """``-o link.urdf`` replaced the file the link points to."""
    argv, option, suffix, work = OUTPUTS[case]
    target = tmp_path / "elsewhere" / f"target{suffix}"
    target.parent.mkdir()
    target.write_bytes(b"keep me")
    link = tmp_path / f"link{suffix}"
    link.symlink_to(target)
    if work is not None:
        monkeypatch.setattr(importlib.import_module(work[0]), work[1], _refuse)
    assert main([a.format(out=link, d=tmp_path) for a in argv]) == 2
    assert one_line(capsys.readouterr().err) == (
        f"orthorobots {argv[0]}: error: {option}='{link}' is not allowed: a path that is not a symbolic link "
        f"(outputs are never written through a link); it points to '{target}': give the path of the file itself")
    assert target.read_bytes() == b"keep me" and link.is_symlink() and os.readlink(link) == str(target)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["elsewhere", link.name]


@pytest.mark.parametrize("case", ["urdf -o", "analyze --plot", "analyze --export", "show --html"])
def test_an_existing_output_is_replaced_and_the_line_says_so(tmp_path, capsys, case):
    argv, _, suffix, _ = OUTPUTS[case]
    out, fresh = tmp_path / f"old{suffix}", tmp_path / f"new{suffix}"
    out.write_bytes(b"old")
    assert main([a.format(out=out, d=tmp_path) for a in argv]) == 0
    said = capsys.readouterr()
    assert out.read_bytes() != b"old"
    assert re.search(rf"^wrote {re.escape(str(out))}( \(.*\))? \(replaced the file that was there\)$",
                     said.out + said.err, re.MULTILINE), said
    assert main([a.format(out=fresh, d=tmp_path) for a in argv]) == 0  # a new file: no note
    said = capsys.readouterr()
    assert f"wrote {fresh}" in said.out + said.err and "replaced" not in said.out + said.err


def test_the_python_writers_refuse_a_link_too(tmp_path):
    from orthorobots import InvalidParameter, preset, write_urdf

    target = tmp_path / "t.urdf"
    target.write_text("keep")
    (tmp_path / "l.urdf").symlink_to(target)
    with pytest.raises(InvalidParameter, match=r"path=.*not a symbolic link"):
        write_urdf(preset("fig4-C"), tmp_path / "l.urdf")
    assert target.read_text() == "keep"


# -- item 8: a task too large for any design is refused before the search, naming --rho -----------------------------
@pytest.mark.parametrize(("argv", "message"), [
    (["--rho", "1e299:1e300", "--z=-1e299:1e299"], "--rho='1e+299:1e+300' is not allowed: a task within 1e+195 of "
                                                   "the first axis and of z = 0"),
    (["--rho", "0.8:1.4", "--z=1e250:1e251"], "--z='1e+250:1e+251' is not allowed: a task within 1e+195"),
    (["--rho", "1e-299:2e-299", "--z=0:1e-299"], "--rho='1e-299:2e-299' is not allowed: a task rectangle whose sides "
                                                 "are at least 1e-195"),
])
def test_a_task_no_design_can_hold_is_refused_before_the_search(monkeypatch, capsys, argv, message):
    """``design --rho 1e299:1e300`` was refused after the search, naming an internal length (r2 = 1.95e299)."""
    _forbid_work(monkeypatch, "design")
    assert main(["design", *argv, "--quick"]) == 2
    assert message in one_line(capsys.readouterr().err)


def test_design_for_task_refuses_it_too():
    from orthorobots import InvalidParameter
    from orthorobots.search.task import Task, design_for_task

    with pytest.raises(InvalidParameter, match=r"^rho='1e\+299:1e\+300' is not allowed"):
        design_for_task(Task(rho=(1e299, 1e300), z=(-1.0, 1.0)), generations=1, popsize=2, certify=False)


# -- item 9: numbers on the command line are written the plain way ------------------------------------------------
@pytest.mark.parametrize(("option", "value"), [("--d4", "1_5"), ("--d4", "\u0661\u066b\u0665"),
                                               ("--d4", "\uff11.\uff15"), ("--r2", "\u0661"), ("--resolution", "3_2"),
                                               ("--resolution", "\uff16\uff14"), ("--kmin", "0.2_5")])
def test_underscores_and_non_ascii_digits_are_not_numbers(capsys, option, value):
    """``--d4 1_5`` was 15, and Arabic or full-width digits were numbers (Python's float and int take them)."""
    argv = ["analyze", "--preset", "fig4-C"] if option in ("--resolution", "--kmin") else ["analyze", "--d4", "1.5"]
    with pytest.raises(SystemExit) as exited:
        main([*argv, option, value])
    assert exited.value.code == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"orthorobots analyze: error: argument {option}: {value!r} is not a")


@pytest.mark.parametrize("argv", [["--jobs", "\uff11"], ["--jobs", "1_0"], ["--range", "0.5:1_0"]])
def test_the_other_number_options_too(capsys, argv):
    with pytest.raises(SystemExit) as exited:
        main(["sweep", "--type", "C", *argv])
    assert exited.value.code == 2 and re.search(r"is not (an integer|LO:HI)", one_line(capsys.readouterr().err))


# -- item 6: reproduce --out on a read-only file system -------------------------------------------------------------
def test_reproduce_into_a_read_only_folder_is_refused_before_any_work(tmp_path, monkeypatch, capsys):
    """A read-only file system, simulated as EROFS shows it to ``access`` (even for root)."""
    import orthorobots._paths as paths

    access = os.access
    monkeypatch.setattr(paths.os, "access", lambda p, mode: False if str(p) == str(tmp_path) and mode & os.W_OK
                        else access(p, mode))
    _forbid_work(monkeypatch, "reproduce")
    for out in (tmp_path / "rep", tmp_path):  # a folder to make in it, and the folder itself
        assert main(["reproduce", "--out", str(out)]) == 2
        line = one_line(capsys.readouterr().err)
        assert line.startswith(f"orthorobots reproduce: error: --out='{out}' is not allowed: a ") and \
            "writable folder" in line
    assert list(tmp_path.iterdir()) == []
