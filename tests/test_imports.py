"""What the command line and the analysis import: each heavy library only in the command that uses it.

Every case runs in a fresh interpreter (this session's ``sys.modules`` holds everything) and reports the modules
imported when it exits.  Nothing is timed: ``scripts/bench_startup.py`` measures what these imports cost.
"""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

#: Never imported by ``import orthorobots.cli``, by building the command line's parsers or by the analysis
#: module: each costs from tens of milliseconds (joblib) to a third of a second (scipy.optimize, yourdfpy) at start-up.
HEAVY = ("pinocchio", "matplotlib", "zarr", "dask", "joblib", "meshcat", "yourdfpy", "trimesh", "scipy.optimize",
         "scipy.spatial", "scipy.ndimage", "tqdm", "filelock", "psutil", "numba", "llvmlite")
#: Never imported by ``orthorobots analyze --backend closed-form``, the analysis included (its reach, square search
#: and aspects are numpy: scipy alone would cost a third of a second).
NOT_FOR_CLOSED_FORM = ("pinocchio", "matplotlib", "zarr", "dask", "joblib", "meshcat", "yourdfpy", "trimesh", "tqdm",
                       "filelock", "scipy", "numba", "llvmlite")
_MARK = "MODULES:"


def modules_after(code: str) -> set[str]:
    """The names in ``sys.modules`` when a fresh interpreter that ran ``code`` exits (with status 0)."""
    wrapper = ("import atexit, json, sys\n"
               f"atexit.register(lambda: print({_MARK!r} + json.dumps(sorted(sys.modules)), flush=True))\n" + code)
    result = subprocess.run([sys.executable, "-c", wrapper], capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stdout + result.stderr
    line = [text for text in result.stdout.splitlines() if text.startswith(_MARK)][-1]
    return set(json.loads(line[len(_MARK):]))


def among(modules: set[str], packages) -> list[str]:
    """The ``packages`` (a package stands for its submodules too) present in ``modules``."""
    return sorted(p for p in packages if any(m == p or m.startswith(p + ".") for m in modules))


def run_cli(*args: str) -> str:
    """Python code running ``orthorobots ARGS`` as the console script does (its exit status is the process')."""
    return ("import runpy\n"
            f"sys.argv = ['orthorobots', *{list(args)!r}]\n"
            "runpy.run_module('orthorobots', run_name='__main__', alter_sys=True)\n")


@pytest.mark.parametrize("code", [
    "import orthorobots.cli",
    "import orthorobots.analysis.pipeline",
    "from orthorobots.cli import build_parser; build_parser().parse_args(['analyze', '--d4', '1.5'])",
])
def test_cli_module_and_analysis_import_no_heavy_library(code):
    assert among(modules_after(code), HEAVY) == []


def test_every_command_parser_imports_no_heavy_library_and_the_top_level_help_no_numpy():
    top = modules_after(run_cli("--help"))
    assert among(top, ("numpy", *HEAVY)) == []
    every = modules_after("from orthorobots.cli import build_parser\n"
                          "for sub in build_parser()._subparsers._group_actions[0].choices.values():\n"
                          "    assert 'example:' in sub.format_help()\n")
    assert among(every, HEAVY) == []


def test_analyze_closed_form_imports_no_pinocchio_plotting_or_storage():
    modules = modules_after(run_cli("analyze", "--r2", "1", "--d4", "1.5", "--resolution", "16",
                                    "--backend", "closed-form"))
    assert "orthorobots.analysis.pipeline" in modules
    assert among(modules, NOT_FOR_CLOSED_FORM) == []


def test_analyze_default_backend_does_import_pinocchio():
    """The check above sees a lazy import: the default backend is Pinocchio, and that run does import it."""
    modules = modules_after(run_cli("analyze", "--r2", "1", "--d4", "1.5", "--resolution", "16"))
    assert among(modules, ("pinocchio", "matplotlib", "zarr")) == ["pinocchio"]


def test_analyze_with_the_compiled_engine_does_import_numba():
    """One design runs in numpy by default (loading the compiled kernels costs more than the analysis); asked for,
    the compiled engine is what runs, and the check above would see it."""
    modules = modules_after(run_cli("analyze", "--r2", "1", "--d4", "1.5", "--resolution", "16",
                                    "--backend", "closed-form", "--engine", "numba"))
    assert "numba" in among(modules, ("numba", "pinocchio"))
