"""Every script in scripts/ runs (its --check or small mode), so a lint fix cannot silently break one."""

import subprocess
import sys
from pathlib import Path

import pytest

SCRIPTS = Path(__file__).resolve().parent.parent / "scripts"


@pytest.mark.slow
@pytest.mark.parametrize("script", ["bench_analysis.py", "bench_startup.py", "bench_sweep_prove.py",
                                    "calibrate_estimates.py", "generate_urdfs.py"])
def test_script_check_mode_runs(script):
    result = subprocess.run([sys.executable, str(SCRIPTS / script), "--check"], capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Traceback" not in result.stderr


def test_crosscheck_script_parses_its_options():
    """The brute-force reference itself takes minutes (CI runs ``--check fig4-C``, see .ci/run); here: its CLI."""
    result = subprocess.run([sys.executable, str(SCRIPTS / "crosscheck_reference.py"), "--check", "nope"],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 2 and "unknown design 'nope'" in result.stderr


@pytest.mark.parametrize(("args", "message"), [
    (["--set", "g-ray", "--check", "nope"], "one of B1-q1.632, G-q1.632-s2"),
    (["--lengths", "x=0,1,0,0,1"], "--lengths: give --out"),
    (["--lengths", "x=0,1,0,1", "--out", "unused.json"], "is not NAME=d2,d3,r2,r3,d4"),
    (["--lengths", "x=0,1,0,0,0", "--out", "unused.json"], "d4 > 0"),
    (["--lengths", "x=0,1,0,0,1", "--lengths", "x=1,1,0,0,1", "--out", "unused.json"], "given twice"),
])
def test_crosscheck_script_refuses_bad_designs(args, message, tmp_path):
    """Its other designs (``--set``, ``--lengths``) are refused before any work, naming what is allowed."""
    result = subprocess.run([sys.executable, str(SCRIPTS / "crosscheck_reference.py"), *args], capture_output=True,
                            text=True, timeout=120, cwd=tmp_path)
    assert result.returncode == 2 and message in result.stderr, result.stderr
    assert list(tmp_path.iterdir()) == []


@pytest.mark.browser
@pytest.mark.parametrize("script", ["bench_studio.py", "studio_screenshot.py"])
def test_studio_scripts_check_mode_runs(script):
    """The studio's latency benchmark and screenshot drive headless Chromium (which CI installs)."""
    import os
    import shutil

    if shutil.which("chromium") is None or shutil.which("chromedriver") is None:
        if os.environ.get("CI"):
            pytest.fail("chromium and chromium-driver are needed: CI must install them")
        pytest.skip("chromium or chromium-driver is not installed")
    result = subprocess.run([sys.executable, str(SCRIPTS / script), "--check"], capture_output=True, text=True,
                            timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Traceback" not in result.stderr


@pytest.mark.browser
def test_docs_figures_check_mode_runs():
    """The docs' figures and 3D screenshots (scripts/docs_figures.py), small, into a temporary folder."""
    import os
    import shutil

    if shutil.which("chromium") is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is needed: CI must install it")
        pytest.skip("chromium is not installed")
    result = subprocess.run([sys.executable, str(SCRIPTS / "docs_figures.py"), "--check"], capture_output=True,
                            text=True, timeout=900)
    assert result.returncode == 0, result.stdout + result.stderr
    assert "Traceback" not in result.stderr and "scene-ur5.png" in result.stdout
