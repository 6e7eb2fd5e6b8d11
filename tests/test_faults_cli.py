"""Faults at the command line (issue 20, its CLI items): each gives exit code 2, one line on stderr, no traceback,
and nothing written where the command refused.

- item 5: ``--jobs`` above the cores is refused on every command that takes it, before any work;
- item 8: ``reproduce --jobs 1000`` is refused before it writes anything;
- item 10: outputs in folders that do not exist yet are written, the folders made (as the default ``--out`` does);
- item 6: ``urdf -o`` onto a symbolic link to nothing or with a name too long, standard output on ``/dev/full`` or
  closed, ``optimize --cache`` on a folder.
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys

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
