"""The README's promises: its two set-up commands are what CI runs, and its CLI examples parse."""

import re
import shlex
from pathlib import Path

import pytest

from orthorobots.cli import build_parser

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
def test_readme_cli_examples_parse(line):
    args = build_parser().parse_args(shlex.split(line)[1:])
    assert callable(args.func)


def test_no_placeholders_left():
    assert not re.search(r"\b(BENCH_ANALYSIS|BENCH_SWEEP|REPRO_TABLE|REPRO_TIME|DIFFERENCES)\b", README)
