"""The shape of the package: the front door, the leaves that own the heavy optional libraries, module sizes, and one
home for every error class.  (The layers themselves are the import-linter contract in pyproject.toml, run by CI.)"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

import orthorobots

PACKAGE = Path(orthorobots.__file__).parent
MODULES = sorted(PACKAGE.rglob("*.py"))


def _imported_roots(path: Path) -> set[str]:
    """The top-level names of every module imported anywhere in ``path`` (functions included)."""
    roots = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            roots |= {alias.name.split(".")[0] for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            roots.add(node.module.split(".")[0])
    return roots


def _users(library: str) -> set[str]:
    return {p.relative_to(PACKAGE).as_posix() for p in MODULES if library in _imported_roots(p)}


def test_front_door_lists_and_serves_every_lazy_name():
    public = set(orthorobots.__all__)
    assert public <= set(dir(orthorobots))
    code = ("import sys, orthorobots; names = [n for n in orthorobots.__all__ if n != '__version__'];"
            "assert all(getattr(orthorobots, n) is not None for n in names); print('ok')")
    assert subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout == "ok\n"
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        orthorobots.nothing  # noqa: B018


def test_import_orthorobots_is_cheap():
    code = "import sys, orthorobots; print(sorted(m for m in ('numpy', 'pinocchio', 'matplotlib') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


@pytest.mark.parametrize(("library", "home"), [
    ("matplotlib", "figures/"),
    ("meshcat", ("scene/", "studio/")),  # the 3D scene, and the studio's live 3D view
    ("dask", "cluster.py"),
])
def test_each_heavy_optional_library_is_touched_by_one_leaf(library, home):
    users = _users(library)
    assert users, f"nothing imports {library}: the test is stale"
    assert all(u.startswith(home) for u in users), f"{library} imported outside {home}: {sorted(users)}"


def test_numba_is_imported_by_the_compiled_kernels_only():
    users = _users("numba")
    assert users and all(Path(u).stem.endswith(("_kernels", "_compiled")) or u == "engine.py" for u in users), users


def test_no_module_is_over_400_lines():
    sizes = {p.relative_to(PACKAGE).as_posix(): len(p.read_text(encoding="utf-8").splitlines()) for p in MODULES}
    assert {name: n for name, n in sizes.items() if n > 400} == {}


def test_every_error_class_lives_in_exceptions():
    """An exception class defined anywhere but exceptions.py would split the hierarchy users catch."""
    strays = []
    for path in MODULES:
        if path.name == "exceptions.py":
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.ClassDef) and any(
                    isinstance(b, ast.Name) and (b.id.endswith(("Error", "Exception")) or b.id in
                                                 {"InvalidParameter", "UnknownPreset", "InvariantError"})
                    for b in node.bases):
                strays.append(f"{path.relative_to(PACKAGE)}:{node.name}")
    assert strays == []
