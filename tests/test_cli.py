import importlib
import json
import re
import subprocess
import sys

import pytest
from matplotlib.backend_bases import FigureCanvasBase

from orthorobots._paths import FIGURE_SUFFIXES, check_output_path
from orthorobots.cli import main

CLI = [sys.executable, "-m", "orthorobots"]


def run(*args):
    return subprocess.run([*CLI, *args], capture_output=True, text=True)


def test_urdf_to_file_and_stdout(tmp_path):
    out = tmp_path / "c.urdf"
    assert main(["urdf", "--r2", "1", "--d4", "1.5", "-o", str(out)]) == 0
    assert "<robot" in out.read_text()
    result = run("urdf", "--preset", "fig12-H")
    assert result.returncode == 0 and result.stdout.startswith("<?xml")


def test_list_presets(capsys):
    assert main(["urdf", "--list-presets"]) == 0
    out = capsys.readouterr().out
    assert "fig12-B1" in out and "type G" in out


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["urdf", "--d4", "0"], "--d4"),
        (["urdf", "--d4", "-2"], "--d4"),
        (["urdf", "--d2", "abc", "--d4", "1"], "--d2"),
        (["urdf", "--d2", "1"], "--d4 is required"),
        (["urdf", "--preset", "nope"], "unknown preset"),
        (["urdf", "--preset", "fig4-C", "--d2", "1"], "cannot be combined"),
        (["analyze", "--preset", "fig4-C", "--kmin", "1.5"], "--kmin"),
        (["analyze", "--preset", "fig4-C", "--resolution", "3"], "--resolution"),
        (["analyze", "--preset", "fig4-C", "--method", "best"], "--method"),
        (["analyze", "--d4", "nan"], "--d4"),
    ],
)
def test_bad_input_is_one_line_and_exit_2(args, message):
    result = run(*args)
    assert result.returncode == 2
    assert "Traceback" not in result.stderr
    assert message in result.stderr


def test_analyze_json_keys_and_values():
    result = run("analyze", "--r2", "1", "--d4", "1.5", "--kmin", "0.25", "--method", "global", "--json")
    assert result.returncode == 0, result.stderr
    d = json.loads(result.stdout)
    assert {"design", "family", "type", "kmin", "method", "rho_max", "regular", "rdw", "eta"} <= set(d)
    assert d["type"] == "C" and d["method"] == "global" and d["kmin"] == 0.25
    assert d["rho_max"] == pytest.approx(2.5)


def test_analyze_table_plot_and_certificate(tmp_path, capsys):
    png = tmp_path / "section.png"
    assert main(["analyze", "--preset", "fig12-C", "--plot", str(png), "--certify", "--backend", "closed-form"]) == 0
    out = capsys.readouterr().out
    assert "eta = a_RDW / rho_max" in out and "certificate (interval arithmetic): PROVED" in out
    assert png.stat().st_size > 10_000 and png.read_bytes()[:4] == b"\x89PNG"


def test_analyze_paper_method(capsys):
    assert main(["analyze", "--preset", "fig4-C", "--method", "paper", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["method"] == "paper" and d["m0"] == pytest.approx([1.5, 0.0], abs=1e-3)


def test_classify_json_reports_cusps_of_the_cuspidal_design():
    result = run("classify", "--d2", "1", "--d3", "2", "--r2", "1", "--r3", "0", "--d4", "1.5", "--json")
    assert result.returncode == 0, result.stderr
    d = json.loads(result.stdout)
    assert d["cusps"] == 4 and d["cuspidal"] is True


@pytest.mark.slow
def test_analyze_a_robot_chain_and_compare(tmp_path):
    result = run("analyze", "--robot", "ur5", "--tip", "wrist_1_link", "--json", "--resolution", "32")
    assert result.returncode == 0, result.stderr
    d = json.loads(result.stdout)
    assert 0 < d["eta"] < 1 and d["rho_max"] == pytest.approx(0.8174, abs=1e-3)
    png = tmp_path / "compare.png"
    result = run("compare", "--preset", "fig12-C", "--preset", "fig12-H", "--robot", "ur5", "--plot", str(png),
                 "--resolution", "32")
    assert result.returncode == 0, result.stderr
    assert "fig12-C" in result.stdout and "ur5" in result.stdout and png.exists()


@pytest.mark.parametrize(("args", "message"), [
    (["analyze", "--robot", "ur5", "--joints", "a,b"], "--joints"),
    (["analyze", "--urdf", "x.urdf"], "--joints"),
    (["analyze", "--robot", "ur5", "--preset", "fig4-C"], "cannot be combined"),
    (["compare", "--robot", "nao"], "--robot"),
])
def test_chain_options_bad_input(args, message):
    result = run(*args)
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize(("args", "message"), [
    (["urdf", "--d4", "1", "-o", "{file}/x.urdf"], "is a file, not a folder"),
    (["urdf", "--d4", "1", "-o", "{dir}"], "not a folder"),
    (["urdf", "--d4", "1", "-o", "{file}/missing/x.urdf"], "is a file, not a folder"),
    (["urdf", "--d4", "1", "-o", "{dir}/x.txt"], "ending in .urdf, .xml"),
    (["analyze", "--preset", "fig4-C", "--plot", "{dir}/x.xyz"], "ending in .png, .svg, .pdf"),
    (["analyze", "--preset", "fig4-C", "--plot", "{dir}/noext"], "ending in .png, .svg, .pdf"),
    (["analyze", "--preset", "fig4-C", "--plot", ""], "it is empty"),
    (["compare", "--plot", "{file}/c.png"], "is a file, not a folder"),
    (["reproduce", "--out", "{file}"], "not an existing file"),
    (["reproduce", "--out", "{file}/sub"], "is a file, not a folder"),
])
def test_bad_output_paths_are_one_line_before_any_work(tmp_path, args, message):
    regular = tmp_path / "a-file"
    regular.write_text("x")
    args = [a.format(file=regular, dir=tmp_path) for a in args]
    result = run(*args)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1 and message in result.stderr, result.stderr
    assert regular.read_text() == "x"


@pytest.mark.parametrize("scale", ["1e-150", "1e150"])
def test_scale_sweep_of_the_fig4_design(scale):
    """Issue 9: eta is scale invariant; lengths from 1e-150 to 1e150 give 0.4516."""
    value = float(scale)
    result = run("analyze", "--r2", repr(value), "--d4", repr(1.5 * value), "--json", "--backend", "closed-form")
    assert result.returncode == 0, result.stderr
    assert json.loads(result.stdout)["eta"] == pytest.approx(0.4516, abs=0.003)
    tiny = run("analyze", "--r2", "1e-320", "--d4", "1.5e-320")
    assert tiny.returncode == 2 and "r2=" in tiny.stderr and "Traceback" not in tiny.stderr


# -- every --plot is checked by one validator, before any work ------------------------------------------------------
#: Where each command that draws a figure starts its work (replaced by a function that fails the test if called).
WORK = {"analyze": ("orthorobots.analysis.pipeline", "analyze"), "compare": ("orthorobots.search.compare", "compare"),
        "sweep": ("orthorobots.sweep.run", "run_sweep"), "design": ("orthorobots.search.task", "design_for_task")}
#: A valid command line of each, without its --plot.
PLOTTING = {"analyze": ["analyze", "--preset", "fig4-C"], "compare": ["compare", "--preset", "fig4-C"],
            "sweep": ["sweep", "--type", "C", "--grid", "3", "--out", "{d}/C.zarr", "--no-optimize"],
            "design": ["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--type", "C", "--quick"]}
BAD_PLOTS = {"jpg": ("{d}/map.jpg", "ending in"), "no suffix": ("{d}/map", "ending in"),
             "folder": ("{d}", "not a folder"), "under a file": ("{f}/sub/map.png", "is a file, not a folder"),
             "empty": ("", "it is empty"), "dangling link": ("{d}/link.png", "symbolic link to nothing"),
             "long name": ("{d}/" + "m" * 252 + ".png", "at most 255 bytes")}


def _no_work(command):
    def refuse(*args, **kwargs):
        raise AssertionError(f"{command} started its work before checking --plot")

    return refuse


@pytest.mark.parametrize("bad", list(BAD_PLOTS))
@pytest.mark.parametrize("command", list(PLOTTING))
def test_a_bad_plot_is_one_line_and_exit_2_before_any_work(tmp_path, monkeypatch, capsys, command, bad):
    """The bug of issue 18: ``sweep --plot map.jpg`` computed the whole sweep, then refused the suffix."""
    module, name = WORK[command]
    monkeypatch.setattr(importlib.import_module(module), name, _no_work(command))
    (tmp_path / "f").write_text("x")
    (tmp_path / "link.png").symlink_to(tmp_path / "nowhere" / "map.png")
    places = {"d": tmp_path, "f": tmp_path / "f"}
    plot, message = BAD_PLOTS[bad]
    argv = [a.format(**places) for a in PLOTTING[command]] + ["--plot", plot.format(**places)]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"orthorobots {command}: error: --plot=") and message in err[0], err
    if message == "ending in":  # the list of the error is exactly the suffixes that are accepted
        listed = tuple(re.search(r"ending in (.*)$", err[0]).group(1).split(", "))
        assert listed == FIGURE_SUFFIXES
    assert sorted(p.name for p in tmp_path.iterdir()) == ["f", "link.png"]  # nothing made


@pytest.mark.parametrize("suffix", sorted(FigureCanvasBase.get_supported_filetypes()))
def test_the_plot_suffixes_accepted_are_exactly_those_listed(tmp_path, suffix):
    """Of all the formats matplotlib writes, --plot takes exactly FIGURE_SUFFIXES (in any case), no other."""
    path = tmp_path / f"fig.{suffix.upper()}"
    if f".{suffix}" in FIGURE_SUFFIXES:
        assert check_output_path(path, "--plot", suffixes=FIGURE_SUFFIXES) == path
    else:
        with pytest.raises(ValueError, match=r"ending in \.png, \.svg, \.pdf$"):
            check_output_path(path, "--plot", suffixes=FIGURE_SUFFIXES)
