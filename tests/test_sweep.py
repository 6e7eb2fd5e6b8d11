import json
import os
import shutil
import signal
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import numpy as np
import pytest

from orthorobots import InvalidParameter
from orthorobots import engine as engines
from orthorobots.exceptions import StoreError
from orthorobots.robot.space import SPACES, space
from orthorobots.sweep.run import (
    SweepOptions,
    check_resources,
    evaluate_design,
    failed_points,
    run_sweep,
    sweep_options,
)
from orthorobots.sweep.store import DONE, FAILED, PENDING, SweepFile, SweepStore, default_chunk

SMALL = {"resolution": 24}
CLI = [sys.executable, "-m", "orthorobots", "sweep"]


def cli(*args, timeout=300):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def assert_one_line_error(result, *needles):
    assert result.returncode == 2, (result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    for needle in needles:
        assert needle in lines[0], lines[0]


def snapshot(path: Path) -> dict:
    """Every file under ``path`` with its bytes and mode (or the file itself)."""
    if path.is_file():
        return {".": (path.read_bytes(), path.stat().st_mode)}
    return {str(p.relative_to(path)): (p.read_bytes() if p.is_file() else None, p.stat().st_mode)
            for p in sorted(path.rglob("*"))}


def test_spaces_cover_fig12_and_respect_b1():
    for _kind, sp in SPACES.items():
        pts = sp.grid_points(11, 0.25, 5.0)
        assert len(pts) and np.all(sp.allowed(pts[:, 0], pts[:, 1]))
    b1 = space("B1").grid_points(20, 0.25, 5.0)
    assert np.all(b1[:, 0] > b1[:, 1])  # only d3 > d4
    assert space("G").design(4, 2.5).r3 == 1.0
    with pytest.raises(InvalidParameter, match="type"):
        space("A")


def test_scale_invariance_of_eta():
    """eta is scale invariant (a_RDW and rho_max both scale with the lengths): the property the ratio-curve maps
    rely on."""
    sp = space("C")
    opts = sweep_options("C", **SMALL)
    a = evaluate_design(sp.design(1.0, 1.3), opts)[0]
    b = evaluate_design(sp.design(3.0, 3.9), opts)[0]
    assert a == pytest.approx(b, abs=2e-3)


CALLS = []


def counting(design, options):
    """evaluate_design, counted (jobs=1 runs the tasks in this process)."""
    CALLS.append(design)
    return evaluate_design(design, options)


def test_sweep_writes_provenance_and_resumes_without_recomputing(tmp_path):
    out = tmp_path / "C.zarr"
    opts = sweep_options("C", grid=6, **SMALL)
    CALLS.clear()
    first = run_sweep(opts, out, jobs=1, progress=False, evaluate=counting)
    assert np.all(first.data.status == DONE) and len(CALLS) == 6 and first.computed == 6
    prov = SweepFile.load(out).provenance
    assert SweepOptions.from_record(prov["options"]) == opts and prov["version"] and prov["package"] == "orthorobots"
    assert prov["evaluate"] == "test_sweep.counting" or prov["evaluate"].endswith(".counting")
    spied = []

    def spy(design, options):
        spied.append(design)
        return evaluate_design(design, options)

    with pytest.raises(InvalidParameter, match="out"):  # a different evaluate is a different sweep
        run_sweep(opts, out, jobs=1, evaluate=spy)
    assert spied == []
    again = run_sweep(opts, out, jobs=1, progress=False, evaluate=counting)
    assert len(CALLS) == 6 and again.computed == 0  # nothing recomputed
    np.testing.assert_array_equal(again.data.eta, first.data.eta)


def test_other_options_do_not_resume_a_store(tmp_path):
    out = tmp_path / "C.zarr"
    run_sweep(sweep_options("C", grid=4, **SMALL), out, jobs=1, progress=False)
    with pytest.raises(InvalidParameter, match="same sweep options"):
        run_sweep(sweep_options("C", grid=5, **SMALL), out, jobs=1, progress=False)
    result = cli("--type", "C", "--grid", 5, "--resolution", 24, "--out", out, "--no-optimize")
    assert_one_line_error(result, "same sweep options")


def test_sweep_options_are_frozen_validated_and_recorded_without_the_engine():
    opts = sweep_options("H", grid=np.int64(5), value_range=[0.5, 4], kmin=0.3, resolution=24, engine="numpy")
    assert opts.grid == 5 and isinstance(opts.grid, int) and opts.range == (0.5, 4.0)
    assert opts.analysis.kmin == 0.3 and opts.analysis.resolution == 24 and opts.analysis.backend == "closed-form"
    record = opts.to_record()
    assert "engine" not in record and "posture" not in record  # stores made before either option still resume
    assert json.loads(json.dumps(record)) == record
    assert SweepOptions.from_record(record) == opts.with_engine(None) and SweepOptions.from_record(record) != opts
    assert sweep_options("H", posture="fixed").to_record()["posture"] == "fixed"
    with pytest.raises(AttributeError):
        opts.grid = 6
    for bad, name in (({"grid": 1}, "grid"), ({"grid": True}, "grid"), ({"value_range": (3, 1)}, "range"),
                      ({"kmin": 1.0}, "kmin"), ({"resolution": 8}, "resolution"), ({"engine": "gpu"}, "engine")):
        with pytest.raises(InvalidParameter, match=rf"^{name}="):
            sweep_options("H", **bad)
    with pytest.raises(InvalidParameter, match=r"^type="):
        sweep_options("A")


def test_run_sweep_refuses_a_dict_and_an_engine_that_conflicts_with_its_options(tmp_path):
    opts = sweep_options("C", grid=3, engine="numpy", **SMALL)
    with pytest.raises(InvalidParameter, match=r"^engine='auto' .*options=.*'numpy'"):
        run_sweep(opts, tmp_path / "C.zarr", jobs=1, progress=False, engine="auto")
    with pytest.raises(InvalidParameter, match=r"^options="):
        run_sweep(opts.to_record(), tmp_path / "C.zarr", jobs=1, progress=False)
    assert not (tmp_path / "C.zarr").exists()
    agreeing = run_sweep(opts, tmp_path / "C.zarr", jobs=1, progress=False, engine="numpy")
    assert {t["engine"] for t in agreeing.tasks} == {"numpy"}


@pytest.mark.parametrize("name", ["numpy", "numba"])
def test_engine_use_reaches_the_sweep_workers(tmp_path, name):
    """``with engine.use(...)`` in the caller reaches loky worker processes (which never saw its context variable)
    through the options the sweep hands them."""
    if name == "numba" and not engines.available():
        pytest.skip("numba cannot be imported")
    opts = sweep_options("H", grid=3, **SMALL)
    with engines.use(name):
        result = run_sweep(opts, tmp_path / "H.zarr", jobs=2, progress=False, chunk=1)
    assert result.writers and os.getpid() not in result.writers
    assert {t["engine"] for t in result.tasks} == {name}


def test_store_layout_chunks_and_compact_errors(tmp_path):
    opts = sweep_options("H", grid=5, **SMALL)
    result = run_sweep(opts, tmp_path / "H.zarr", jobs=1, progress=False, evaluate=flaky, chunk=4)
    store = SweepStore.open(result.path)
    assert store.chunk == 4 and store.n == 25
    chunks = sorted(p.name for p in (result.path / "error" / "c").iterdir())
    failing = {int(i) // 4 for i in np.flatnonzero(result.data.status == FAILED)}
    assert chunks == sorted(str(k) for k in failing)  # error chunks exist only where a point failed
    done = {int(i) // 4 for i in np.flatnonzero(result.data.status == DONE)}
    eta_chunks = sorted(p.name for p in (result.path / "eta" / "c").iterdir())
    assert eta_chunks == sorted(str(k) for k in done)  # an all-failed chunk keeps the NaN fill: nothing written
    assert len(done | failing) == 7  # ceil(25 / 4) chunks, each written by one task
    assert [default_chunk(n) for n in (10, 144, 2500, 90000, 4_000_000)] == [8, 8, 32, 256, 256]


def flaky(design, options):
    if design.d4 > 3.0:
        raise RuntimeError("deliberate failure\nfor the test")
    return evaluate_design(design, options)


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    result = run_sweep(sweep_options("H", grid=4, **SMALL), tmp_path / "H.zarr", jobs=1, progress=False,
                       evaluate=flaky)
    failed = failed_points(result)
    assert failed and all(why == "RuntimeError: deliberate failure for the test" for _, why in failed)
    assert all(p[1] > 3.0 for p, _ in failed)
    assert np.sum(result.data.status == DONE) == len(result.data.points) - len(failed)
    assert np.all(np.isfinite(result.data.eta[result.data.status == DONE]))
    assert np.all(result.data.status[result.data.points[:, 1] > 3.0] == FAILED)


@pytest.mark.slow
def test_parallel_equals_sequential_and_the_workers_write(tmp_path):
    opts = sweep_options("G", grid=5, **SMALL)
    seq = run_sweep(opts, tmp_path / "a.zarr", jobs=1, progress=False)
    par = run_sweep(opts, tmp_path / "b.zarr", jobs=2, progress=False)
    np.testing.assert_array_equal(seq.data.eta, par.data.eta)
    np.testing.assert_array_equal(seq.data.rdw_center, par.data.rdw_center)
    assert seq.writers == {os.getpid()}
    assert par.writers and os.getpid() not in par.writers  # loky workers wrote their chunks


@pytest.mark.slow
def test_dask_local_cluster_equals_local_run_and_its_workers_write(tmp_path):
    distributed = pytest.importorskip("distributed")
    psutil = pytest.importorskip("psutil")
    from orthorobots.cluster import local_cluster

    opts = sweep_options("H", grid=5, **SMALL)
    local = run_sweep(opts, tmp_path / "local.zarr", jobs=1, progress=False)
    with local_cluster(2) as cluster, distributed.Client(cluster) as client:
        worker_pids = set(client.run(os.getpid).values())
        assert cluster.scheduler_address.startswith("tcp://127.0.0.1:")
        listening = [c.laddr.ip for pid in (os.getpid(), *worker_pids)
                     for c in psutil.Process(pid).net_connections(kind="inet") if c.status == psutil.CONN_LISTEN]
        assert listening and set(listening) == {"127.0.0.1"}  # scheduler, workers: loopback only, no dashboard
        remote = run_sweep(opts, tmp_path / "dask.zarr", scheduler=cluster.scheduler_address, progress=False)
    assert len(worker_pids) == 2 and remote.writers and remote.writers <= worker_pids
    np.testing.assert_array_equal(local.data.points, remote.data.points)
    np.testing.assert_array_equal(local.data.status, remote.data.status)
    np.testing.assert_array_equal(local.data.eta, remote.data.eta)
    np.testing.assert_array_equal(local.data.regular_ratio, remote.data.regular_ratio)
    np.testing.assert_array_equal(local.data.rdw_center, remote.data.rdw_center)


def _done(path: Path) -> int:
    try:
        return int(np.sum(SweepStore.open(path).status() == DONE))
    except StoreError as error:
        if "does not exist" in str(error):
            return 0
        pytest.fail(f"a partly written store was visible: {error}")


@pytest.mark.slow
@pytest.mark.parametrize("jobs", [1, 2])
def test_killed_sweep_resumes_to_the_uninterrupted_result(tmp_path, jobs):
    psutil = pytest.importorskip("psutil")
    cmd = [*CLI, "--type", "G", "--grid", "12", "--resolution", "24", "--jobs", str(jobs), "--no-optimize",
           "--no-progress"]
    killed = tmp_path / "killed.zarr"
    proc = subprocess.Popen([*cmd, "--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and _done(killed) < 12:
        time.sleep(0.02)
    children = psutil.Process(proc.pid).children(recursive=True)
    assert len(children) >= (2 if jobs == 2 else 0)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    _, alive = psutil.wait_procs(children, timeout=20)  # the workers see their parent gone and stop
    assert not alive, [p.cmdline() for p in alive]
    partial = SweepStore.open(killed).status()  # never corrupt
    assert 12 <= np.sum(partial == DONE) < len(partial), "the run must be killed part-way"
    resumed = subprocess.run([*cmd, "--out", str(killed)], check=True, capture_output=True, text=True)
    assert f"{len(partial)} of {len(partial)} points computed" in resumed.stdout
    whole = tmp_path / "whole.zarr"
    subprocess.run([*cmd, "--out", str(whole)], check=True, capture_output=True)
    a, b = SweepFile.load(killed), SweepFile.load(whole)
    assert np.all(a.status == DONE)
    np.testing.assert_array_equal(a.points, b.points)
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.regular_ratio, b.regular_ratio)
    np.testing.assert_array_equal(a.rdw_center, b.rdw_center)
    assert a.provenance == b.provenance


def test_a_second_sweep_on_the_same_store_is_refused_and_the_first_loses_nothing(tmp_path):
    out = tmp_path / "G.zarr"
    cmd = [*CLI, "--type", "G", "--grid", "10", "--resolution", "24", "--jobs", "1", "--no-optimize",
           "--no-progress", "--out", str(out)]
    first = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline and _done(out) < 4:
        time.sleep(0.02)
    # The first sweep is paused while the second runs (SIGSTOP; --jobs 1 computes in its own process), so that it
    # cannot finish first however fast the analysis is; its lock stays held.
    first.send_signal(signal.SIGSTOP)
    try:
        running = first.poll() is None
        second = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    finally:
        first.send_signal(signal.SIGCONT)
    stdout, _ = first.communicate(timeout=300)
    assert running, "the first sweep must still run when the second starts"
    assert_one_line_error(second, "is being written by another sweep", f"(pid {first.pid})")
    assert first.returncode == 0 and "100 of 100 points computed" in stdout
    status = SweepStore.open(out).status()
    assert len(status) == 100 and np.all(status == DONE)


@pytest.fixture(scope="module")
def finished_store(tmp_path_factory):
    out = tmp_path_factory.mktemp("base") / "G.zarr"
    run_sweep(sweep_options("G", grid=4, **SMALL), out, jobs=1, progress=False, chunk=4)
    return out


def _truncate_chunk(path):
    chunk = path / "eta" / "c" / "1"
    chunk.write_bytes(chunk.read_bytes()[:5])


def _random_chunk(path):
    rng = np.random.default_rng(0)
    (path / "status" / "c" / "2").write_bytes(rng.integers(0, 256, 64, dtype=np.uint8).tobytes())


def _bad_provenance_json(path):
    meta = path / "zarr.json"
    meta.write_text(meta.read_text().replace('"provenance": {', '"provenance": {{', 1))


def _provenance_not_a_dict(path):
    meta = path / "zarr.json"
    doc = json.loads(meta.read_text())
    doc["attributes"]["provenance"] = "options"
    meta.write_text(json.dumps(doc))


def _foreign_group(path):
    meta = path / "zarr.json"
    doc = json.loads(meta.read_text())
    doc["attributes"] = {"title": "someone else's"}
    meta.write_text(json.dumps(doc))


@pytest.mark.parametrize(("damage", "message"), [
    (_truncate_chunk, "unreadable chunks of array 'eta'"),
    (_random_chunk, "unreadable chunks of array 'status'"),
    (lambda p: shutil.rmtree(p / "regular_ratio"), "array 'regular_ratio' is missing"),
    (lambda p: (p / "rdw_center" / "zarr.json").unlink(), "array 'rdw_center' is missing"),
    (_bad_provenance_json, "metadata cannot be read"),
    (_provenance_not_a_dict, "provenance"),
    (_foreign_group, "not an orthorobots sweep store"),
    (lambda p: (p / "zarr.json").write_bytes(b'{"zarr_format": 3, "node_typ'), "metadata cannot be read"),
])
def test_damaged_stores_are_refused_in_one_line_and_left_as_they_are(tmp_path, finished_store, damage, message):
    out = tmp_path / "G.zarr"
    shutil.copytree(finished_store, out)
    # pending points, so that a run that ignored the damage would write
    status = out / "status" / "c" / "0"
    status.unlink()
    damage(out)
    before = snapshot(out)
    result = cli("--type", "G", "--grid", 4, "--resolution", 24, "--out", out, "--jobs", 1, "--no-optimize")
    assert_one_line_error(result, message)
    assert snapshot(out) == before


@pytest.mark.parametrize("make", ["empty dir", "file", "foreign npz", "random bytes npz"])
def test_foreign_outputs_and_npz_are_refused(tmp_path, make):
    out = tmp_path / ("x.npz" if "npz" in make else "x.zarr")
    if make == "empty dir":
        out.mkdir()
    elif make == "file":
        out.write_text("not a store")
    elif make == "foreign npz":
        np.savez(out, a=np.arange(3))
    else:
        out.write_bytes(np.random.default_rng(1).integers(0, 256, 300, dtype=np.uint8).tobytes())
    before = snapshot(out)
    if "npz" in make:
        assert_one_line_error(cli("--convert", out, tmp_path / "new.zarr"), str(out))
        assert not (tmp_path / "new.zarr").exists()
        with pytest.raises(StoreError):
            SweepFile.load(out)
    assert_one_line_error(cli("--type", "C", "--grid", 3, "--out", out, "--no-optimize"), str(out))
    assert snapshot(out) == before


class OldFile:
    """An old-format ``.npz`` results file (the previous sweep's), written here with ``np.savez``."""

    def __init__(self, points, provenance: dict) -> None:
        n = len(points)
        self.points, self.provenance = np.asarray(points, float), provenance
        self.eta, self.regular_ratio = np.full(n, np.nan), np.full(n, np.nan)
        self.rdw_center, self.status = np.full((n, 2), np.nan), np.zeros(n, np.int8)
        self.error = np.array([""] * n, dtype="<U200")

    def save(self, path: Path) -> None:
        np.savez(path, points=self.points, eta=self.eta, regular_ratio=self.regular_ratio, rdw_center=self.rdw_center,
                 status=self.status, error=self.error, provenance=np.array(json.dumps(self.provenance)))


def _old_npz(path: Path, opts: SweepOptions, fail_every: int = 0) -> OldFile:
    """An old-format results file of a real sweep, some points failed."""
    result = run_sweep(opts, None, jobs=1, progress=False)
    old = OldFile(result.data.points, result.provenance)
    for i in range(len(old.points)):
        if fail_every and i % fail_every == 0:
            old.status[i], old.error[i] = FAILED, "ValueError: deliberate"
        else:
            old.status[i], old.eta[i] = DONE, result.data.eta[i]
            old.regular_ratio[i], old.rdw_center[i] = result.data.regular_ratio[i], result.data.rdw_center[i]
    old.save(path)
    return old


def test_old_npz_files_are_read_and_converted(tmp_path):
    opts = sweep_options("C", grid=6, **SMALL)
    old = _old_npz(tmp_path / "C.npz", opts, fail_every=4)
    read = SweepFile.load(tmp_path / "C.npz")
    np.testing.assert_array_equal(read.eta, old.eta)
    assert read.errors == {0: "ValueError: deliberate", 4: "ValueError: deliberate"}
    refused = cli("--type", "C", "--grid", 6, "--resolution", 24, "--out", tmp_path / "C.npz", "--no-optimize")
    assert_one_line_error(refused, "--convert")
    converted = cli("--convert", tmp_path / "C.npz", tmp_path / "C.zarr")
    assert converted.returncode == 0, converted.stderr
    new = SweepFile.load(tmp_path / "C.zarr")
    for name in ("points", "eta", "regular_ratio", "rdw_center", "status"):
        np.testing.assert_array_equal(getattr(new, name), getattr(old, name))
    assert new.errors == read.errors and new.provenance == read.provenance
    rerun = cli("--type", "C", "--grid", 6, "--resolution", 24, "--out", tmp_path / "C.zarr", "--no-optimize")
    assert rerun.returncode == 0 and "nothing to compute" in rerun.stdout
    assert_one_line_error(cli("--convert", tmp_path / "C.npz", tmp_path / "C.zarr"), "never overwritten")


@pytest.mark.slow
def test_plot_of_an_all_failed_or_all_zero_sweep_is_one_line(tmp_path):
    opts = sweep_options("C", grid=3, **SMALL)
    _old_npz(tmp_path / "C.npz", opts, fail_every=1)
    assert cli("--convert", tmp_path / "C.npz", tmp_path / "C.zarr").returncode == 0
    failed = cli("--type", "C", "--grid", 3, "--resolution", 24, "--out", tmp_path / "C.zarr", "--no-optimize",
                 "--plot", tmp_path / "C.png")
    assert_one_line_error(failed, "every point of the sweep failed (3 of 3)")
    two = cli("--type", "C", "--grid", 2, "--resolution", 24, "--out", tmp_path / "two.zarr", "--no-optimize",
              "--plot", tmp_path / "two.png")  # both ends of C's ratio curve have eta = 0
    assert_one_line_error(two, "eta = 0 at every computed point")
    b1 = cli("--type", "B1", "--grid", 2, "--resolution", 24, "--out", tmp_path / "b1.zarr", "--no-optimize",
             "--plot", tmp_path / "b1.png")
    assert b1.returncode == 0 and (tmp_path / "b1.png").read_bytes()[:4] == b"\x89PNG"


def test_finished_sweep_rerun_reuses_the_optimiser(tmp_path, monkeypatch):
    import orthorobots.search.type_optimum as optimize

    searches = []
    real = optimize.best_design

    def counted(*args, **kwargs):
        searches.append(kwargs)
        return real(*args, **kwargs)

    monkeypatch.setattr(optimize, "best_design", counted)
    opts = sweep_options("B1", grid=4, **SMALL)
    settings = {"maxiter": 2, "popsize": 3, "workers": 1}
    first = run_sweep(opts, tmp_path / "B1.zarr", jobs=1, progress=False, optimize=settings)
    second = run_sweep(opts, tmp_path / "B1.zarr", jobs=1, progress=False, optimize=settings)
    assert len(searches) == 1 and not first.optimizer_reused and second.optimizer_reused
    assert second.computed == 0 and second.best_design.point == first.best_design.point
    assert second.best_design.eta == first.best_design.eta
    run_sweep(opts, tmp_path / "B1.zarr", jobs=1, progress=False, optimize={**settings, "seed": 1})
    assert len(searches) == 2  # other optimiser options: searched again


@pytest.mark.slow
def test_sweep_cli_prints_best_and_certificate_and_a_rerun_computes_nothing(tmp_path):
    out, png = tmp_path / "B1.zarr", tmp_path / "B1.png"
    args = ["--type", "B1", "--grid", 8, "--resolution", 24, "--out", out, "--plot", png, "--jobs", 1]
    result = cli(*args)
    assert result.returncode == 0, result.stderr
    assert "best grid design" in result.stdout and "optimiser" in result.stdout
    assert "certificate: PASSED" in result.stdout
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert "it/s" not in result.stderr  # no progress bar when not on a terminal
    before = snapshot(out)
    start = time.monotonic()
    again = cli(*args)
    assert again.returncode == 0, again.stderr
    assert "nothing to compute" in again.stdout and "stored in the sweep" in again.stdout
    assert time.monotonic() - start < 30
    assert snapshot(out) == before  # nothing rewritten

    def optimiser(text):  # the answer after the "(differential evolution, ...):" prefix
        return next(line for line in text.splitlines() if line.startswith("optimiser")).split(":", 1)[1]

    assert optimiser(again.stdout) == optimiser(result.stdout)


def test_stores_keep_their_file_mode(tmp_path):
    out = tmp_path / "C.zarr"
    old = os.umask(0o022)
    try:
        run_sweep(sweep_options("C", grid=4, **SMALL), out, jobs=1, progress=False)
    finally:
        os.umask(old)
    modes = {p.stat().st_mode & 0o777 for p in out.rglob("*") if p.is_file()}
    assert modes == {0o644}


@pytest.mark.parametrize(("args", "message"), [
    (["--type", "Z"], "--type"), (["--type", "C", "--grid", "1"], "--grid"),
    (["--type", "C", "--range", "3:1"], "--range"), (["--type", "C", "--jobs", "0"], "--jobs"),
    (["--grid", "3"], "--type"),
    (["--type", "C", "--jobs", "1000"], f"--jobs=1000 is not allowed: at most the {len(os.sched_getaffinity(0))} "
                                        "cores"),
])  # a sweep needing more memory than the machine has: tests/test_faults_budget.py (with a RAM of its choosing)
def test_sweep_cli_bad_input(args, message):
    result = cli(*args)
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


@pytest.mark.parametrize(("where", "message"), [
    ({"--out": "{f}/x.zarr"}, "is a file"), ({"--out": "{d}"}, "ending in .zarr"),
    ({"--out": "{f}/missing/x.zarr"}, "is a file"), ({"--out": ""}, "--out"),
    ({"--plot": "{d}/x.jpg"}, "ending in .png, .svg, .pdf"), ({"--plot": "{d}/noext"}, "--plot"),
    ({"--plot": ""}, "--plot"), ({"--plot": "{f}/missing/x.png"}, "is a file"), ({"--plot": "{f}/x.png"}, "is a file"),
    ({"--plot": "{d}/dir.png"}, "not a folder"),
])
def test_sweep_output_paths_are_checked_before_computing(tmp_path, where, message):
    (tmp_path / "file.txt").write_text("x")
    (tmp_path / "dir.png").mkdir()
    values = {"--out": str(tmp_path / "ok.zarr"), **where}
    args = [a for k, v in values.items() for a in (k, v.format(f=tmp_path / "file.txt", d=tmp_path))]
    result = cli("--type", "C", "--grid", 3, "--no-optimize", *args)
    assert_one_line_error(result, message)
    assert not (tmp_path / "ok.zarr").exists()


@pytest.mark.slow
def test_a_2000_grid_is_allowed_without_gigabytes_up_front(tmp_path):
    opts = sweep_options("G", grid=2000, **SMALL)
    assert check_resources(opts, jobs=1) == 1
    sp = space("G")
    tracemalloc.start()
    try:
        store = SweepStore.create(tmp_path / "big.zarr", sp.grid_points(2000, 0.25, 5.0),
                                  {"options": opts.to_record(), "evaluate": "x"})
        status = store.status()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert store.n == 4_000_000 and np.all(status == PENDING)
    assert peak < 400e6  # the points (64 MB) and their grid, no per-point strings
    written = sum(p.stat().st_size for p in (tmp_path / "big.zarr").rglob("*") if p.is_file())
    assert written < 80e6  # only the points and the metadata exist before anything is computed


@pytest.mark.slow
def test_unreachable_scheduler_is_a_clear_error(tmp_path):
    result = cli("--type", "C", "--grid", 3, "--scheduler", "tcp://127.0.0.1:9", "--no-optimize", "--out",
                 tmp_path / "C.zarr", timeout=120)
    assert result.returncode == 2, result.stderr
    assert "--scheduler" in result.stderr and "Traceback" not in result.stderr


SCRIPTS = Path(__file__).resolve().parents[1] / "scripts"


@pytest.mark.slow
def test_bench_store_check_mode():
    result = subprocess.run([sys.executable, str(SCRIPTS / "bench_store.py"), "--check"], capture_output=True,
                            text=True, timeout=300)
    assert result.returncode == 0, result.stderr
    assert "bytes written per point" in result.stdout and "ratio old / new" in result.stdout


@pytest.mark.slow
def test_bench_sweep_check_mode():
    pytest.importorskip("distributed")
    result = subprocess.run([sys.executable, str(SCRIPTS / "bench_sweep.py"), "--check"], capture_output=True,
                            text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert "identical results: True" in result.stdout and "| dask | 2 |" in result.stdout
