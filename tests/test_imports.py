"""What the command line and the analysis import: each heavy library only in the command that uses it.

Every case runs in a fresh interpreter (this session's ``sys.modules`` holds everything) and reports the modules
imported when it exits.  Nothing is timed: ``scripts/bench_startup.py`` measures what these imports cost.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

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


def test_analyze_default_backend_is_the_closed_form_and_pinocchio_is_imported_when_named():
    """The default backend of a DH design is the closed form: that run imports no Pinocchio; the check above sees a
    lazy import, for ``--backend pinocchio`` does import it."""
    modules = modules_after(run_cli("analyze", "--r2", "1", "--d4", "1.5", "--resolution", "16"))
    assert among(modules, NOT_FOR_CLOSED_FORM) == []
    modules = modules_after(run_cli("analyze", "--r2", "1", "--d4", "1.5", "--resolution", "16",
                                    "--backend", "pinocchio"))
    assert among(modules, ("pinocchio", "matplotlib", "zarr")) == ["pinocchio"]


def test_analyze_with_the_compiled_engine_does_import_numba():
    """One design runs in numpy by default (loading the compiled kernels costs more than the analysis); asked for,
    the compiled engine is what runs, and the check above would see it."""
    modules = modules_after(run_cli("analyze", "--r2", "1", "--d4", "1.5", "--resolution", "16",
                                    "--backend", "closed-form", "--engine", "numba"))
    assert "numba" in among(modules, ("numba", "pinocchio"))


# -- the compiled kernels: numba in kernel modules only, loaded lazily, cached on disk -----------------------------
PACKAGE = Path(__file__).resolve().parents[1] / "orthorobots"
#: The kernel modules: ``_<reference>_kernels.py`` beside the numpy reference they speed up.
KERNELS = sorted(PACKAGE.rglob("_*_kernels.py"))


def _module(path: Path) -> str:
    return ".".join(path.relative_to(PACKAGE.parent).with_suffix("").parts)


def _imports(path: Path) -> list[tuple[str, bool]]:
    """Every module ``path`` imports, and whether the import is at the module's top level (not in a function)."""
    tree = ast.parse(path.read_text(), str(path))
    nested = {id(node) for fn in ast.walk(tree) if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef)
              for node in ast.walk(fn)}
    found = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            found += [(alias.name, id(node) not in nested) for alias in node.names]
        elif isinstance(node, ast.ImportFrom) and node.module:
            found += [(node.module, id(node) not in nested)]
            found += [(f"{node.module}.{alias.name}", id(node) not in nested) for alias in node.names]
    return found


def test_numba_is_imported_by_the_kernel_modules_only():
    """Each kernel module imports numba at its top; no other module does, except the engine's availability probe
    (``import numba`` inside :func:`orthorobots.engine.available`, which compiles nothing)."""
    assert [_module(p) for p in KERNELS] == ["orthorobots.analysis._largest_kernels",
                                             "orthorobots.analysis._singular_kernels",
                                             "orthorobots.analysis._squares_kernels",
                                             "orthorobots.proof._conditioning_kernels",
                                             "orthorobots.proof._covering_kernels",
                                             "orthorobots.proof._enclosure_kernels", "orthorobots.robot._ik_kernels",
                                             "orthorobots.robot._square_kernels"]
    importers = {}
    for path in PACKAGE.rglob("*.py"):
        tops = {top for name, top in _imports(path) if name == "numba" or name.startswith("numba.")}
        if tops:
            importers[_module(path)] = tops
    assert importers == {**{_module(p): {True} for p in KERNELS}, "orthorobots.engine": {False}}


def test_kernel_modules_are_imported_lazily_by_their_references_only():
    """A kernel module is imported inside a function (after ``engine.compiled()``), never at a module's top, and
    only by modules of its own subpackage (its reference's); a kernel module may import a sibling kernel module at
    its top (it is itself loaded only when the kernels are)."""
    kernels = {_module(p) for p in KERNELS}
    for path in PACKAGE.rglob("*.py"):
        for name, top in _imports(path):
            if name in kernels:
                assert not top or _module(path) in kernels, f"{_module(path)} imports {name} at its top"
                assert name.rsplit(".", 1)[0] == _module(path).rsplit(".", 1)[0], (_module(path), name)


def test_a_kernel_that_compiles_in_another_files_kernels_declares_their_digests():
    """numba's on-disk cache of a kernel watches only the kernel's own file: a kernel module that imports another
    kernel module at its top (and so compiles its functions in) names that file in ``COMPILED_IN`` with the start of
    its SHA-256, so that an edit of the other file fails here until this file's line changes too (which makes numba
    recompile this file's kernels instead of loading them stale)."""
    import hashlib
    import importlib

    kernels = {_module(p): p for p in KERNELS}
    for path in KERNELS:
        inside = sorted(kernels[name].name for name, top in _imports(path) if top and name in kernels)
        declared = getattr(importlib.import_module(_module(path)), "COMPILED_IN", {})
        assert sorted(declared) == inside, f"{_module(path)}: COMPILED_IN must name {inside}"
        for name, digest in declared.items():
            actual = hashlib.sha256((path.parent / name).read_bytes()).hexdigest()[:16]
            assert digest == actual, f"{_module(path)}: {name} changed; set COMPILED_IN[{name!r}] = {actual!r}"


def test_every_kernel_is_cached_on_disk():
    """Every compiled function of the kernel modules has numba's on-disk cache (``cache=True``), so a process loads
    the kernels instead of compiling them (about 12 s)."""
    import importlib

    from numba.core.caching import NullCache
    from numba.core.registry import CPUDispatcher

    for path in KERNELS:
        module = importlib.import_module(_module(path))
        dispatchers = [f for f in vars(module).values() if isinstance(f, CPUDispatcher)
                       and f.py_func.__module__ == module.__name__]
        assert dispatchers, module.__name__
        for function in dispatchers:
            assert not isinstance(function._cache, NullCache), f"{module.__name__}.{function.__name__}"


@pytest.mark.slow
def test_a_second_process_loads_the_kernels_from_the_cache():
    """Run one compiled analysis in two fresh interpreters: the second compiles nothing (every kernel it calls is a
    hit of the on-disk cache)."""
    code = ("from numba.core.registry import CPUDispatcher\n"
            "from orthorobots import engine\n"
            "from orthorobots.analysis.pipeline import analyze\n"
            "from orthorobots.robot.design import PRESETS\n"
            "with engine.use('numba'):\n"
            "    analyze(PRESETS['fig12-E'], backend='closed-form', resolution=32)\n"
            "from orthorobots.analysis import _largest_kernels, _singular_kernels, _squares_kernels\n"
            "from orthorobots.robot import _ik_kernels, _square_kernels\n"
            "modules = (_ik_kernels, _square_kernels, _largest_kernels, _singular_kernels, _squares_kernels)\n"
            "stats = [f.stats for m in modules for f in vars(m).values() if isinstance(f, CPUDispatcher)]\n"
            "print(json.dumps([sum(sum(s.cache_hits.values()) for s in stats),\n"
            "                  sum(sum(s.cache_misses.values()) for s in stats)]))\n")
    for _ in range(2):
        result = subprocess.run([sys.executable, "-c", "import json\n" + code], capture_output=True, text=True,
                                timeout=600)
        assert result.returncode == 0, result.stderr
        hits, misses = json.loads(result.stdout.splitlines()[-1])
    assert hits > 0 and misses == 0
