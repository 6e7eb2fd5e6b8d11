"""The README's and the docs' promises: the set-up commands are what CI runs, every command they show parses into the
right subcommand and writes only where git ignores, the console examples print what they show, the README's Python
block runs after its command block, and the numbers they quote are what the commands print."""

from __future__ import annotations

import argparse
import os
import pkgutil
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

import orthorobots
from orthorobots.cli import build_parser

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")
PAGES = {path.name: path.read_text(encoding="utf-8") for path in sorted((ROOT / "docs").glob("*.md"))}
SOURCES = {"README.md": README, **{f"docs/{name}": text for name, text in PAGES.items()}}
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```", re.S | re.M)
#: Options whose value is a path the command writes.
OUTPUTS = ("output", "plot", "html", "out", "cache")


def blocks(text: str, language: str) -> list[str]:
    return [body for lang, body in FENCE.findall(text) if lang.strip() == language]


def command_lines(block: str) -> list[str]:
    """The ``orthorobots ...`` commands of a shell block (comments dropped, ``&&`` chains split, venv paths removed)."""
    lines = []
    for line in block.splitlines():
        line = line.split(" # ", 1)[0].split("\t#", 1)[0].strip()
        for part in line.split("&&"):
            part = part.strip().removeprefix(".venv/bin/")
            if part.startswith("orthorobots "):
                lines.append(part)
    return lines


def readme_cli_block() -> str:
    section = README.split("## Command line", 1)[1].split("\n## ", 1)[0]
    return blocks(section, "bash")[0]


EXAMPLES = [(source, line) for source, text in SOURCES.items() for block in blocks(text, "bash")
            for line in command_lines(block)]


def subcommand_functions(parser: argparse.ArgumentParser) -> dict:
    """``{command name: the function its parser dispatches to}``, read from the parser's own subparsers."""
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return {name: sub.get_default("func") for name, sub in action.choices.items()}


def test_cli_examples_pass_the_checks_before_work(tmp_path, monkeypatch):
    """Every example's output paths (and ``--jobs``, on a machine of 64 cores) pass the checks its command runs before
    any work, in a fresh folder, and the checks make nothing."""
    import orthorobots.cluster
    from orthorobots.cli._options import preflight

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(orthorobots.cluster, "available_cores", lambda: 64)
    for _, line in EXAMPLES:
        preflight(parse(line))
    assert list(tmp_path.iterdir()) == []


def parse(line: str) -> argparse.Namespace:
    argv = shlex.split(line)[1:]
    try:
        return build_parser().parse_args(argv)
    except SystemExit as exit_:  # argparse's error: say which line
        pytest.fail(f"{line!r} does not parse (exit {exit_.code})")


# -- the two set-up commands and CI --------------------------------------------------------------------------------
def test_two_setup_commands_are_present():
    main_job = ".venv/bin/pip install . && .venv/bin/orthorobots analyze --preset fig4-C --certify --plot fig4-C.png"
    assert main_job in README
    assert 'pip install -e ".[test]" && .venv/bin/python -m pytest' in README


def test_ci_runs_the_readme_test_command_and_builds_the_docs():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install -q -e ".[test]"' in ci and "python -m pytest" in ci
    assert "python3 -m venv" in ci
    assert "python -m sphinx -W --keep-going -b html docs docs/_build/html" in ci
    assert "python scripts/doc_numbers.py --check" in ci


def test_readme_is_short():
    assert len(README.splitlines()) <= 200


# -- every command block ---------------------------------------------------------------------------------------------
def test_the_examples_are_found():
    assert len(EXAMPLES) >= 30
    assert len(command_lines(readme_cli_block())) >= 8


@pytest.mark.parametrize(("source", "line"), EXAMPLES, ids=[f"{s}: {line}" for s, line in EXAMPLES])
def test_cli_examples_select_their_command(source, line):
    """Each example parses with the real parser, into the namespace of the command it names, whose function is the
    one registered for that command and no other command's."""
    name = shlex.split(line)[1]
    functions = subcommand_functions(build_parser())
    assert name in functions, f"{source}: unknown command in {line!r}"
    args = parse(line)
    assert args.command == name
    assert args.func is functions[name]
    assert sum(f is args.func for f in functions.values()) == 1, "two commands share one function"
    assert name in f"{args.func.__module__}.{args.func.__qualname__}", (
        f"{line!r} dispatches to {args.func.__module__}.{args.func.__qualname__}")


def test_subcommand_check_can_fail():
    """The check above tells commands apart: a parsed ``urdf`` line is not dispatched to ``analyze``'s function."""
    functions = subcommand_functions(build_parser())
    assert parse("orthorobots urdf --preset fig4-C").func is not functions["analyze"]


_PLACEHOLDER = re.compile(r"path/to|\.\.\.|<[^>]*>|\bold\.npz\b|\b(FILE|PATH|NAME|DIR)\b|tcp://\.\.\.")


@pytest.mark.parametrize(("source", "line"), EXAMPLES, ids=[f"{s}: {line}" for s, line in EXAMPLES])
def test_examples_have_no_placeholders(source, line):
    assert not _PLACEHOLDER.search(line), f"{source}: a placeholder in {line!r}"


def _written_paths(line: str) -> list[str]:
    args = parse(line)
    return [value for key in OUTPUTS if isinstance(value := getattr(args, key, None), str) and value != "-"]


def _git_ignores(path: str) -> bool:
    result = subprocess.run(["git", "check-ignore", "-q", "--no-index", path], cwd=ROOT, check=False,
                            capture_output=True)
    assert result.returncode in (0, 1), result.stderr
    return result.returncode == 0


@pytest.mark.skipif(shutil.which("git") is None or not (ROOT / ".git").exists(), reason="not a git work tree")
def test_what_the_examples_write_is_ignored_by_git():
    written = {(source, path) for source, line in EXAMPLES for path in _written_paths(line)}
    written |= {("README.md", "fig4-C.png")}
    assert len(written) >= 10
    not_ignored = sorted(f"{source}: {path}" for source, path in written if not _git_ignores(path))
    assert not not_ignored
    assert not _git_ignores("docs/fig6-rdw.png")  # the check can fail


# -- the console blocks print what they show -------------------------------------------------------------------------
CONSOLE = []
for _source, _text in SOURCES.items():
    for _block in blocks(_text, "console"):
        for _chunk in re.split(r"^\$ ", _block, flags=re.M)[1:]:
            _command, *_output = _chunk.rstrip("\n").split("\n")
            CONSOLE.append((_source, _command, _output))


def test_console_examples_are_found():
    assert len(CONSOLE) >= 3


@pytest.mark.parametrize(("source", "command", "output"), CONSOLE, ids=[f"{s}: {c}" for s, c, _ in CONSOLE])
def test_console_examples_print_what_they_show(source, command, output, tmp_path):
    argv = shlex.split(command)
    assert argv[0] == "orthorobots"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    done = subprocess.run([sys.executable, "-m", "orthorobots", *argv[1:]], cwd=tmp_path, env=env, check=False,
                          capture_output=True, text=True, timeout=300)
    printed = (done.stdout + done.stderr).splitlines()
    assert printed[-len(output):] == output, f"{source}: `{command}` printed:\n" + "\n".join(printed)
    assert done.returncode == 2


# -- the README's Python block -----------------------------------------------------------------------------------------
def readme_python_block() -> str:
    section = README.split("## Python", 1)[1].split("\n## ", 1)[0]
    return blocks(section, "python")[0]


def test_python_block_writes_nothing_the_cli_block_writes():
    """The Python block runs after the command block: a store both wrote would be refused (other options)."""
    cli = {path for line in command_lines(readme_cli_block()) for path in _written_paths(line)}
    python = set(re.findall(r"[\"'](runs/[^\"']+)[\"']", readme_python_block()))
    assert python, "the Python block writes no file under runs/?"
    assert not python & cli
    assert all(_git_ignores(path) for path in python)


@pytest.mark.slow
def test_python_block_runs_after_the_cli_block(tmp_path, monkeypatch, capsys):
    """The command block's sweeps (on small grids) then the Python block, in a fresh folder."""
    monkeypatch.chdir(tmp_path)
    (tmp_path / "runs").mkdir()  # the block's first line
    from orthorobots.cli import main

    sweeps = [line for line in command_lines(readme_cli_block()) if shlex.split(line)[1] == "sweep"]
    assert sweeps
    for line in sweeps:
        small = ["--grid", "4", "--resolution", "16", "--no-optimize", "--jobs", "1", "--no-progress"]
        assert main(shlex.split(line)[1:] + small) == 0, line
    exec(compile(readme_python_block(), "README.md (Python block)", "exec"), {"__name__": "readme"})
    printed = capsys.readouterr().out
    assert "proved" in printed
    assert (tmp_path / "runs" / "H-12.zarr").is_dir()


# -- the docs site --------------------------------------------------------------------------------------------------
def test_api_reference_lists_every_public_module():
    api = (ROOT / "docs" / "api.rst").read_text(encoding="utf-8")
    listed = set(re.findall(r"^   (orthorobots\.\w+)$", api, flags=re.M))
    public = {f"orthorobots.{m.name}" for m in pkgutil.iter_modules(orthorobots.__path__) if not m.name.startswith("_")}
    assert public - listed == set(), "add them to docs/api.rst"
    assert listed - public == set(), "docs/api.rst lists modules that do not exist"


def test_every_include_exists():
    includes = [(name, m) for name, text in PAGES.items() for m in re.findall(r"^```\{include\} (\S+)$", text, re.M)]
    assert len(includes) >= 10
    assert [f"{name}: {path}" for name, path in includes if not (ROOT / "docs" / path).is_file()] == []


def test_readme_regions_are_filled():
    regions = re.findall(r"<!-- doc_numbers: ([\w-]+) -->\n(.*?)<!-- /doc_numbers -->", README, re.S)
    assert {name for name, _ in regions} == {"presets", "paper"}
    assert all(body.count("\n|") >= 5 for _, body in regions)


def _resolves(name: str) -> bool:
    """Whether a dotted name is a module of the package, or an attribute of one (``orthorobots.cli.build_parser``)."""
    import importlib

    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            target = importlib.import_module(".".join(parts[:cut]))
        except ModuleNotFoundError:
            continue
        for attribute in parts[cut:]:
            if not hasattr(target, attribute):
                return False
            target = getattr(target, attribute)
        return True
    return False


def test_the_names_the_docs_cite_exist():
    """Every ``orthorobots.X.Y`` a page or the README names is a module or an attribute of one (a module that moves
    must take its mentions along)."""
    cited = {(source, name.rstrip(".")) for source, text in SOURCES.items()
             for name in re.findall(r"`(orthorobots(?:\.\w+)+)", text)}
    assert len(cited) >= 30
    assert sorted(f"{source}: {name}" for source, name in cited if not _resolves(name)) == []
    assert not _resolves("orthorobots.nothing_here")


def test_the_project_stands_alone():
    for source, text in SOURCES.items():
        assert "KINEMATICS" not in text and "../shared" not in text and "notes-" not in text, source


def test_no_placeholders_left():
    assert not re.search(r"\b(BENCH_ANALYSIS|BENCH_SWEEP|REPRO_TABLE|REPRO_TIME|DIFFERENCES)\b", README)


@pytest.mark.slow
def test_quoted_numbers_are_what_the_commands_print():
    """The cheap sections of scripts/doc_numbers.py (CI checks all of them): the presets, the first analysis, the
    limits of the lengths, the posture example and the topology examples."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(filter(None, [str(ROOT), os.environ.get("PYTHONPATH")])))
    sections = "presets,example,limits,posture,topology"
    done = subprocess.run([sys.executable, str(ROOT / "scripts" / "doc_numbers.py"), "--check", "--only", sections],
                          cwd=ROOT, env=env, check=False, capture_output=True, text=True, timeout=900)
    assert done.returncode == 0, done.stdout + done.stderr
