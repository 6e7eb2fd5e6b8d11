"""The README's promises: its two set-up commands are what CI runs, and its CLI examples parse and pass the checks
before work."""

import re
import shlex
from pathlib import Path

import pytest

from orthorobots.cli import build_parser
from orthorobots.cli._options import preflight
from orthorobots.cli._parser import COMMANDS

ROOT = Path(__file__).resolve().parent.parent
README = (ROOT / "README.md").read_text(encoding="utf-8")


def test_two_setup_commands_are_present():
    assert 'pip install . && .venv/bin/orthorobots analyze --preset fig4-C' in README
    assert 'pip install -e ".[test]" && .venv/bin/python -m pytest' in README


def test_ci_runs_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text(encoding="utf-8")
    assert 'pip install -q -e ".[test]"' in ci and "python -m pytest" in ci
    assert "python3 -m venv" in ci


def cli_examples():
    block = README.split("## Command line", 1)[1].split("```", 2)[1]
    for line in block.splitlines():
        line = line.split("#", 1)[0].strip()
        if line.startswith("orthorobots "):
            yield line


@pytest.mark.parametrize("line", list(cli_examples()))
def test_readme_cli_examples_parse_and_pass_the_checks_before_work(line, tmp_path, monkeypatch):
    """Each example is one of the commands, and its output paths (and --jobs, on a machine of 64 cores) pass the
    checks its command runs before any work, in a fresh folder (missing folders such as runs/ are made on writing)."""
    import orthorobots.cluster

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(orthorobots.cluster, "available_cores", lambda: 64)
    args = build_parser().parse_args(shlex.split(line)[1:])
    assert args.func is {command.name: command.run for command in COMMANDS}[args.command]
    preflight(args)
    assert list(tmp_path.iterdir()) == []  # the checks make nothing


def test_no_placeholders_left():
    assert not re.search(r"\b(BENCH_ANALYSIS|BENCH_SWEEP|REPRO_TABLE|REPRO_TIME|DIFFERENCES)\b", README)
