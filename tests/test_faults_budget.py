"""Issue 20, item 5 and item 10 (second half): nothing unbounded, nothing silent.

- memory: a command whose estimated peak memory exceeds 75 % of the RAM is refused before any work, in one line that
  names the option, the estimate and the limit (exit code 2, nothing written); the RAM is set small here, so that no
  test allocates what it refuses;
- time: a run expected to take more than a minute says how long first, then proceeds;
- progress: without a terminal, long work prints plain progress lines at an interval (set short here), and a batch
  that will compile the kernels first says so.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import pytest

from orthorobots import _estimates, _progress, engine
from orthorobots.cli import main

CLI = [sys.executable, "-m", "orthorobots"]
GIB = 2**30


def one_line(text: str) -> str:
    lines = text.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in text, text
    return lines[0]


def forbid(monkeypatch, module: str, name: str) -> None:
    """Replace ``module.name`` (where a command's work starts) by a function that fails the test."""
    def refuse(*args, **kwargs):
        raise AssertionError(f"{module}.{name} ran: the work started")

    monkeypatch.setattr(importlib.import_module(module), name, refuse)


@pytest.fixture
def ram(monkeypatch):
    """Set the RAM the estimates compare with: ``ram(bytes)``."""
    def set_ram(n: int) -> None:
        monkeypatch.setattr(_estimates, "physical_memory", lambda: n)

    return set_ram


# -- memory ---------------------------------------------------------------------------------------------------------
_ANALYZE = ("orthorobots.analysis.pipeline", "analyze")
#: A command line whose estimate exceeds 75 % of 1 GiB, the option it must name, and where its work starts.
TOO_BIG = {
    "analyze 4096": (["analyze", "--preset", "fig4-C", "--resolution", "4096"], "--resolution", _ANALYZE),
    "analyze closed form": (["analyze", "--r2", "1", "--d4", "1.5", "--backend", "closed-form", "--resolution",
                             "2048", "--plot", "{d}/s.png"], "--resolution", _ANALYZE),
    "analyze --robot ur5": (["analyze", "--robot", "ur5", "--resolution", "128"], "--resolution",
                            ("orthorobots.analysis.chain", "chain_from_robot")),
    "certify": (["certify", "--preset", "fig12-C", "--resolution", "4096"], "--resolution", _ANALYZE),
    "classify": (["classify", "--preset", "fig4-C", "--resolution", "4096"], "--resolution",
                 ("orthorobots.analysis.topology", "classify")),
    "compare": (["compare", "--resolution", "1024", "--plot", "{d}/c.png"], "--resolution",
                ("orthorobots.search.compare", "compare")),
    "show": (["show", "--preset", "fig4-C", "--resolution", "4096", "--html", "{d}/s.html"], "--resolution", _ANALYZE),
    "sweep": (["sweep", "--type", "H", "--resolution", "2048", "--no-optimize", "--out", "{d}/H.zarr"],
              "--resolution", ("orthorobots.sweep.run", "run_sweep")),
    "sweep --grid 2000": (["sweep", "--type", "H", "--grid", "2000", "--jobs", "1", "--resolution", "16",
                           "--no-optimize", "--out", "{d}/H.zarr"], "--grid", ("orthorobots.sweep.run", "run_sweep")),
    "reproduce": (["reproduce", "--out", "{d}/rep", "--resolution", "2048"], "--resolution",
                  ("orthorobots.reproduce", "reproduce")),
    "optimize": (["optimize", "--family", "E", "--quick", "--no-cache", "--resolution", "2048"], "--resolution",
                 ("orthorobots.search.optimize", "optimize")),
    "optimize final": (["optimize", "--family", "E", "--quick", "--no-cache", "--final-resolution", "4096"],
                       "--final-resolution", ("orthorobots.search.optimize", "optimize")),
}


@pytest.mark.parametrize("case", list(TOO_BIG))
def test_too_much_memory_is_refused_before_any_work(tmp_path, monkeypatch, capsys, ram, case):
    argv, option, work = TOO_BIG[case]
    ram(1 * GIB)
    forbid(monkeypatch, *work)
    assert main([a.format(d=tmp_path) for a in argv]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"orthorobots {argv[0]}: error: {option}=") and "at most what fits in memory" in line
    assert re.search(r"would need about [\d.]+ [GM]iB \(estimate\), above the limit of 768\.0 MiB \(75% of this "
                     r"machine's 1\.0 GiB\)", line), line
    assert list(tmp_path.iterdir()) == []


def test_the_refusal_line_of_analyze_4096(capsys, ram, monkeypatch):
    ram(12 * GIB)
    forbid(monkeypatch, *_ANALYZE)
    assert main(["analyze", "--preset", "fig4-C", "--backend", "pinocchio", "--resolution", "4096"]) == 2
    need = _estimates.format_bytes(_estimates.ANALYSIS["pinocchio"].bytes(4096))
    assert need == "11.0 GiB"  # 350 MiB + 680 B per cell of 4096 x 4096 (the model of orthorobots._estimates)
    assert one_line(capsys.readouterr().err) == (
        "orthorobots analyze: error: --resolution=4096 is not allowed: at most what fits in memory: an analysis at "
        "4096 x 4096 would need about 11.0 GiB (estimate), above the limit of 9.0 GiB (75% of this machine's 12.0 "
        "GiB); use a lower --resolution")


@pytest.mark.parametrize("argv", [["analyze", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "32"],
                                  ["classify", "--preset", "fig4-C", "--resolution", "64"]])
def test_the_same_commands_at_a_small_resolution_pass_the_check(capsys, ram, argv):
    """The control of the refusals: 1 GiB of RAM is plenty for the default work."""
    ram(1 * GIB)
    assert main(argv) == 0
    assert capsys.readouterr().err == ""


def test_a_sweep_needing_more_than_the_ram_is_refused_by_the_library_too(tmp_path, ram):
    from orthorobots import InvalidParameter
    from orthorobots.sweep.run import run_sweep, sweep_options

    ram(1 * GIB)
    with pytest.raises(InvalidParameter, match=r"resolution=2048 .*would need about .*above the limit"):
        run_sweep(sweep_options("H", grid=3, resolution=2048), tmp_path / "H.zarr", jobs=1, progress=False)
    assert list(tmp_path.iterdir()) == []


def test_the_ram_is_read_from_the_system():
    memory = _estimates.physical_memory()
    pages = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    assert memory > 0 and abs(memory - pages) <= 0.05 * pages


def test_the_memory_model_grows_with_the_grid():
    for cost in (*_estimates.ANALYSIS.values(), _estimates.CLASSIFY, _estimates.BATCH):
        assert 0 < cost.bytes(16) < cost.bytes(1024) < cost.bytes(4096)
        assert 0 < cost.seconds(16) < cost.seconds(4096)
    # measured peaks (the module's table) lie below the model: 2616 MiB at 2048 closed form, 612 MiB for the UR5 at 64
    assert _estimates.ANALYSIS["closed-form"].bytes(2048) > 2616 * 2**20
    assert _estimates.ANALYSIS["chain"].bytes(64) > 612 * 2**20


# -- time -----------------------------------------------------------------------------------------------------------
LONG = {  # a command line expected to take more than a minute, and where its work starts
    "analyze 4096": (["analyze", "--preset", "fig4-C", "--resolution", "4096"], _ANALYZE),
    "analyze --robot ur5 at 256": (["analyze", "--robot", "ur5", "--resolution", "256"],
                                   ("orthorobots.analysis.chain", "chain_from_robot")),
    "optimize --generations 10000": (["optimize", "--family", "E", "--no-cache", "--generations", "10000"],
                                     ("orthorobots.search.optimize", "optimize")),
    "optimize --popsize 1000": (["optimize", "--family", "all", "--no-cache", "--popsize", "1000"],
                                ("orthorobots.search.optimize", "optimize")),
    "design --generations 10000": (["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--generations", "10000"],
                                   ("orthorobots.search.task", "design_for_task")),
    "reproduce --grid 400": (["reproduce", "--out", "{d}/rep", "--grid", "400"], ("orthorobots.reproduce",
                                                                                  "reproduce")),
    "compare at 512": (["compare", "--resolution", "512"], ("orthorobots.search.compare", "compare")),
}


@pytest.mark.parametrize("case", list(LONG))
def test_a_long_run_says_how_long_before_it_starts(tmp_path, monkeypatch, capsys, ram, case):
    argv, work = LONG[case]
    ram(1024 * GIB)  # no refusal, whatever this machine has
    forbid(monkeypatch, *work)
    with pytest.raises(AssertionError, match="the work started"):  # it proceeds
        main([a.format(d=tmp_path) for a in argv])
    err = capsys.readouterr().err
    assert re.fullmatch(rf"orthorobots {argv[0]}: this will take about \d+(\.\d)? (min|h|h \d+ min|days) "
                        r"\(estimate: [^\n]+\)\n", err), err


@pytest.mark.parametrize("argv", [["analyze", "--preset", "fig4-C"], ["optimize", "--family", "E", "--quick"],
                                  ["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--quick"],
                                  ["classify", "--preset", "fig4-C"]])
def test_a_short_run_says_nothing_first(monkeypatch, capsys, argv):
    work = {"analyze": _ANALYZE, "optimize": ("orthorobots.search.optimize", "optimize"),
            "design": ("orthorobots.search.task", "design_for_task"),
            "classify": ("orthorobots.analysis.topology", "classify")}[argv[0]]
    forbid(monkeypatch, *work)
    monkeypatch.setenv("ORTHOROBOTS_ENGINE", "numpy")  # no compile notice either
    with pytest.raises(AssertionError, match="the work started"):
        main(argv)
    assert capsys.readouterr().err == ""


def test_a_long_sweep_says_how_long_then_runs(tmp_path, monkeypatch, capsys):
    """The sweep knows what its store lacks once it opens it: it says it there, and proceeds."""
    from orthorobots.sweep.run import run_sweep, sweep_options

    monkeypatch.setattr(_estimates, "BATCH", _estimates.Cost(0, 0, 30.0, 0.0))  # 30 s per design
    result = run_sweep(sweep_options("C", grid=4, resolution=16), tmp_path / "C.zarr", jobs=1, progress=True,
                       evaluate=_smooth)
    assert result.computed == 4
    err = capsys.readouterr().err
    assert "sweep C: this will take about 2 min (estimate: 4 designs, about 30000 ms of CPU each, on 1 worker)" in err
    resumed = run_sweep(sweep_options("C", grid=4, resolution=16), tmp_path / "C.zarr", jobs=1, progress=True,
                        evaluate=_smooth)
    assert resumed.computed == 0 and "this will take" not in capsys.readouterr().err  # nothing left to compute


def _smooth(design, options):
    return 0.5, 0.4, (1.0, 0.0)


@pytest.mark.parametrize(("seconds", "text"), [(59.9, None), (61, "61 s"), (125, "2 min"), (7200, "2 h"),
                                               (4e6 * 8e-3 / 2, "4 h 27 min"), (3e5, "3.5 days")])
def test_time_notice(seconds, text):
    notice = _estimates.time_notice(seconds, "x")
    assert notice == (None if text is None else f"this will take about {text} (estimate: x)")


# -- progress without a terminal --------------------------------------------------------------------------------------
def _run(*args, interval="0.1", env=None, timeout=600):
    environment = {**os.environ, "ORTHOROBOTS_PROGRESS_INTERVAL": interval, "ORTHOROBOTS_ENGINE": "numpy",
                   **(env or {})}
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout, env=environment)


PROGRESS = {  # a command line (stderr a pipe), and a pattern its progress lines match
    "analyze": (["analyze", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "512"],
                r"orthorobots analyze: working, \d+ s so far"),
    "sweep": (["sweep", "--type", "G", "--grid", "5", "--resolution", "32", "--jobs", "1", "--no-optimize",
               "--out", "{d}/G.zarr"], r"sweep G: \d+ of 25 designs \(\d+ %\), \d+ s so far"),
    "certify": (["certify", "--preset", "fig12-C"], r"proof \(budget 400000 boxes\): \d+ boxes, \d+ s so far$"),
    "optimize": (["optimize", "--family", "E", "--quick", "--no-cache", "--jobs", "1", "--no-certify"],
                 r"d2,d4 \(E\): \d+ of 18 pts \(\d+ %\), \d+ s so far"),
    "design": (["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--type", "C", "--quick", "--jobs", "1",
                "--no-certify"], r"shapes: \d+ of 15 shapes \(\d+ %\), \d+ s so far"),
}


@pytest.mark.parametrize("case", list(PROGRESS))
def test_progress_lines_without_a_terminal(tmp_path, case):
    argv, pattern = PROGRESS[case]
    result = _run(*[a.format(d=tmp_path) for a in argv])
    assert result.returncode == 0, result.stderr
    assert "\r" not in result.stderr and "Traceback" not in result.stderr
    assert re.search(rf"^{pattern}", result.stderr, re.MULTILINE), result.stderr


def test_no_progress_means_no_lines(tmp_path):
    result = _run("analyze", "--preset", "fig4-C", "--backend", "closed-form", "--resolution", "256",
                  "--no-progress", interval="0.01")
    assert result.returncode == 0 and result.stderr == ""


def test_a_bad_progress_interval_is_one_line():
    result = _run("analyze", "--preset", "fig4-C", interval="soon")
    assert result.returncode == 2
    assert one_line(result.stderr) == ("orthorobots analyze: error: ORTHOROBOTS_PROGRESS_INTERVAL='soon' is not "
                                       "allowed: a number of seconds > 0 (or unset)")


@pytest.mark.parametrize(("command", "work"), [(["reproduce", "--out", "{d}/rep"], ("orthorobots.reproduce",
                                                                                  "reproduce")),
                                               (["analyze", "--robot", "ur5"], _ANALYZE)])
def test_long_work_without_a_count_prints_working_lines(tmp_path, monkeypatch, capsys, command, work):
    """reproduce and one analysis of a robot chain (42 s of silence in the issue) say they are working."""
    monkeypatch.setenv("ORTHOROBOTS_PROGRESS_INTERVAL", "0.05")
    module = importlib.import_module(work[0])
    monkeypatch.setattr(module, work[1], lambda *a, **k: time.sleep(0.5) or _Done())
    if command[0] == "analyze":
        import orthorobots.cli.analyze as cli_analyze

        monkeypatch.setattr(cli_analyze, "target_from", lambda args, parser: None)
        monkeypatch.setattr("orthorobots.analysis.report.format_analysis", lambda result: "done")
    main([a.format(d=tmp_path) for a in command])
    err = capsys.readouterr().err
    assert re.search(rf"^orthorobots {command[0]}: working, 0 s so far", err, re.MULTILINE), err


class _Done:
    def to_dict(self):
        return {}

    def __str__(self):
        return "report.md"


def test_a_plain_bar_counts_and_says_when_it_is_done(monkeypatch, capsys):
    monkeypatch.setenv("ORTHOROBOTS_PROGRESS_INTERVAL", "0.05")
    with _progress.bar(10, "work", "box") as bar:
        for _ in range(10):
            time.sleep(0.03)
            bar.update(1)
        assert bar.n == 10
    lines = capsys.readouterr().err.splitlines()
    assert len(lines) >= 2 and all(re.fullmatch(r"work: \d+ of 10 boxes \(\d+ %\), \d s so far(, about \d s left)?", x)
                                   for x in lines[:-1]), lines
    assert re.fullmatch(r"work: 10 of 10 boxes in \d s", lines[-1]), lines


def test_quiet_silences_the_lines(monkeypatch, capsys):
    monkeypatch.setenv("ORTHOROBOTS_PROGRESS_INTERVAL", "0.02")
    with _progress.working("serving"), _progress.quiet():
        time.sleep(0.2)
    assert capsys.readouterr().err == ""


# -- the first compilation of the kernels -----------------------------------------------------------------------------
KERNELS = sorted(Path(engine.__file__).parent.glob("*/_*_kernels.py"))


def _index(folder: Path, source: Path, age: float = 0.0) -> None:
    index = folder / f"{source.stem}.kernel-1.py311.nbi"
    index.write_bytes(b"")
    stamp = source.stat().st_mtime + age
    os.utime(index, (stamp, stamp))


def test_kernels_cached_reads_the_cache_folder(tmp_path, monkeypatch):
    assert KERNELS, "no kernel module found: the test is stale"
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    assert not engine.kernels_cached()
    for source in KERNELS:
        _index(tmp_path, source, age=+10)
    assert engine.kernels_cached()
    _index(tmp_path, KERNELS[0], age=-10)  # older than its source: numba compiles again
    assert not engine.kernels_cached()


@pytest.fixture
def empty_cache(tmp_path, monkeypatch):
    """A numba cache folder with nothing compiled, and a process that has not said any compilation yet."""
    pytest.importorskip("numba")
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "numba-cache"))
    monkeypatch.setattr(engine, "_announced", set())
    # A process that has not loaded the kernels in the background yet (``auto`` does after 0.5 s of numpy analyses,
    # which earlier tests of the same session spend): ``auto`` outside a batch is then numpy.
    monkeypatch.setattr(engine, "_loaded", False)
    monkeypatch.setattr(engine, "_spent", 0.0)
    return tmp_path / "numba-cache"


def _reference(module: str):
    """``compiled()`` asked as the reference ``module`` asks it before it imports its kernels (no kernel runs)."""
    caller = {"__name__": module, "engine": engine}
    exec("def ask():\n    return engine.compiled()", caller)
    return caller["ask"]


@pytest.mark.parametrize(("name", "batch", "said"), [("auto", True, True), ("numba", False, True),
                                                     ("auto", False, False), ("numpy", True, False)])
def test_the_first_compilation_is_said_before_it_starts(empty_cache, capsys, name, batch, said):
    ask = _reference("orthorobots.analysis.squares")
    with engine.use(name):
        with engine.batch() if batch else contextlib.nullcontext():
            assert ask() == said and ask() == said  # said once
            assert _reference("orthorobots.robot.ik")() == said  # the same group
    assert capsys.readouterr().err == ("orthorobots: compiling the analysis kernels (once, about 20 s)\n" if said
                                       else "")


def test_each_group_of_kernels_is_said_once(empty_cache, capsys):
    with engine.use("numba"):
        for module in ("orthorobots.proof.enclosures", "orthorobots.analysis.rdw", "orthorobots.proof.covering"):
            assert _reference(module)()
    assert capsys.readouterr().err == ("orthorobots: compiling the proof kernels (once, about 20 s)\n"
                                       "orthorobots: compiling the analysis kernels (once, about 20 s)\n")


def test_a_proof_under_auto_says_its_first_compilation(empty_cache, capsys):
    """A proof runs its compiled kernels under ``auto`` whenever numba is there (``proof.enclosures.compiled``, not
    ``engine.compiled``): the first one said it compiled nothing and then compiled for 20 s and more."""
    from orthorobots.proof.enclosures import compiled

    with engine.use("auto"):
        assert compiled() and compiled()
    assert capsys.readouterr().err == "orthorobots: compiling the proof kernels (once, about 20 s)\n"


def test_a_cold_cache_is_in_the_time_estimate(empty_cache):
    """The plan of a command that proves adds the proof kernels' compilation when numba has not cached them."""
    from orthorobots.cli._plans import _compiling

    args = argparse.Namespace(command="certify", engine=None)
    assert _compiling(args) == 20.0
    assert _compiling(argparse.Namespace(command="certify", engine="numpy")) == 0.0
    assert _compiling(argparse.Namespace(command="analyze", engine=None, certify=False)) == 0.0


def test_nothing_is_said_when_the_kernels_are_cached(empty_cache, capsys):
    empty_cache.mkdir()
    for source in KERNELS:
        _index(empty_cache, source, age=+10)
    with engine.use("numba"):
        assert _reference("orthorobots.analysis.squares")() and _reference("orthorobots.proof.enclosures")()
    assert capsys.readouterr().err == ""


def test_a_group_is_cached_on_its_own(empty_cache):
    empty_cache.mkdir()
    for source in KERNELS:
        if source.parent.name in ("analysis", "robot"):
            _index(empty_cache, source, age=+10)
    assert engine.kernels_cached("analysis") and not engine.kernels_cached("proof")
    assert set(engine.KERNEL_GROUPS) == {s.parent.name for s in KERNELS}  # every kernel module has a group


@pytest.mark.slow
def test_the_first_numba_command_says_it_compiles(tmp_path):
    """End to end, into an empty cache: the line comes first, then the kernels compile (about 20 s of CPU)."""
    pytest.importorskip("numba")
    result = _run("analyze", "--preset", "fig4-C", "--resolution", "16", "--backend", "closed-form", "--engine",
                  "numba", "--no-progress", env={"NUMBA_CACHE_DIR": str(tmp_path)})
    assert result.returncode == 0, result.stderr
    assert result.stderr == "orthorobots: compiling the analysis kernels (once, about 20 s)\n"
    again = _run("analyze", "--preset", "fig4-C", "--resolution", "16", "--backend", "closed-form", "--engine",
                 "numba", "--no-progress", env={"NUMBA_CACHE_DIR": str(tmp_path)})
    assert again.returncode == 0 and again.stderr == ""  # cached now


def test_a_sweep_of_a_2000_grid_says_how_long(capsys):
    """``sweep --grid 2000`` (4 million designs) started without an estimate."""
    from orthorobots.sweep.run import _announce, sweep_options

    _announce(sweep_options("H", grid=2000), 4_000_000, 2)
    each = _estimates.BATCH.seconds(64)
    assert capsys.readouterr().err == (
        f"sweep H: this will take about {_estimates.format_duration(4e6 * each / 2)} (estimate: 4000000 designs, "
        f"about {each * 1e3:.0f} ms of CPU each, on 2 workers)\n")


@pytest.mark.slow
def test_a_dask_sweep_prints_progress_without_a_terminal(tmp_path):
    """A Dask sweep was silent for 300 s: its results arrive through the same bar as a local sweep's."""
    pytest.importorskip("distributed")
    from orthorobots.cluster import local_cluster

    with local_cluster(1) as cluster:
        result = _run("sweep", "--type", "G", "--grid", "5", "--resolution", "32", "--no-optimize", "--scheduler",
                      cluster.scheduler_address, "--out", tmp_path / "G.zarr", interval="0.05")
    assert result.returncode == 0, result.stderr
    assert re.search(r"^sweep G: \d+ of 25 designs", result.stderr, re.MULTILINE), result.stderr


# -- SIGTERM ends a search and its workers --------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("argv", [["optimize", "--family", "all", "--no-cache", "--jobs", "2"],
                                  ["design", "--rho", "0.8:1.4", "--z=-0.25:0.35", "--family", "all", "--jobs", "2"]])
def test_sigterm_ends_a_search_and_every_worker(argv):
    """``optimize --jobs 1000`` kept spawning and left 89 semaphores after SIGTERM; with the cores as the bound, a
    SIGTERM still left the two workers computing.  Now the command ends with 143 and takes its workers with it."""
    import signal

    psutil = pytest.importorskip("psutil")
    process = subprocess.Popen([*CLI, *argv], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "ORTHOROBOTS_ENGINE": "numpy"})
    parent = psutil.Process(process.pid)
    deadline = time.monotonic() + 120
    while len(parent.children(recursive=True)) < 2 and time.monotonic() < deadline:  # the pool has started
        time.sleep(0.2)
    children = parent.children(recursive=True)
    assert children, "no worker started"
    time.sleep(1.0)
    process.send_signal(signal.SIGTERM)
    _, err = process.communicate(timeout=60)
    assert process.returncode == 143, err
    alive = psutil.wait_procs(children, timeout=20)[1]
    assert [p for p in alive if p.is_running() and p.status() != psutil.STATUS_ZOMBIE] == []
    assert "leaked" not in err and "Traceback" not in err, err
