import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from orthorobots import InvalidParameter
from orthorobots.space import SPACES, space
from orthorobots.store import DONE, FAILED, SweepFile
from orthorobots.sweep import evaluate_design, failed_points, run_sweep, sweep_options

SMALL = {"resolution": 24}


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
    """The property the ratio-curve maps rely on (KINEMATICS.md)."""
    sp = space("C")
    opts = sweep_options("C", **SMALL)
    a = evaluate_design(sp.design(1.0, 1.3), opts)[0]
    b = evaluate_design(sp.design(3.0, 3.9), opts)[0]
    assert a == pytest.approx(b, abs=2e-3)


def test_sweep_writes_provenance_and_resumes_without_recomputing(tmp_path):
    out = tmp_path / "C.npz"
    opts = sweep_options("C", grid=6, **SMALL)
    first = run_sweep(opts, out, jobs=1, progress=False)
    assert np.all(first.data.status == DONE)
    prov = SweepFile.load(out).provenance
    assert prov["options"] == opts and prov["version"] and prov["package"] == "orthorobots"
    calls = []

    def spy(design, options):  # any recomputation would be seen here
        calls.append(design)
        return evaluate_design(design, options)

    with pytest.raises(InvalidParameter, match="out"):  # a different evaluate is a different sweep
        run_sweep(opts, out, jobs=1, evaluate=spy)
    again = run_sweep(opts, out, jobs=1, progress=False)
    np.testing.assert_array_equal(again.data.eta, first.data.eta)


def test_other_options_do_not_resume_a_file(tmp_path):
    out = tmp_path / "C.npz"
    run_sweep(sweep_options("C", grid=4, **SMALL), out, jobs=1, progress=False)
    with pytest.raises(InvalidParameter, match="same sweep options"):
        run_sweep(sweep_options("C", grid=5, **SMALL), out, jobs=1, progress=False)


def flaky(design, options):
    if design.d4 > 3.0:
        raise RuntimeError("deliberate failure for the test")
    return evaluate_design(design, options)


def test_a_failing_point_is_recorded_and_the_sweep_goes_on(tmp_path):
    result = run_sweep(sweep_options("H", grid=4, **SMALL), tmp_path / "H.npz", jobs=1, progress=False,
                       evaluate=flaky)
    failed = failed_points(result)
    assert failed and all("deliberate failure" in why for _, why in failed)
    assert all(p[1] > 3.0 for p, _ in failed)
    assert np.sum(result.data.status == DONE) == len(result.data.points) - len(failed)
    assert np.all(np.isfinite(result.data.eta[result.data.status == DONE]))
    assert np.all(result.data.status[result.data.points[:, 1] > 3.0] == FAILED)


def test_parallel_equals_sequential(tmp_path):
    opts = sweep_options("G", grid=5, **SMALL)
    seq = run_sweep(opts, tmp_path / "a.npz", jobs=1, progress=False)
    par = run_sweep(opts, tmp_path / "b.npz", jobs=2, progress=False)
    np.testing.assert_array_equal(seq.data.eta, par.data.eta)


def test_dask_local_cluster_equals_local_run(tmp_path):
    distributed = pytest.importorskip("distributed")
    opts = sweep_options("H", grid=5, **SMALL)
    local = run_sweep(opts, tmp_path / "local.npz", jobs=1, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address=None, silence_logs=40) as cluster:
        remote = run_sweep(opts, tmp_path / "dask.npz", scheduler=cluster.scheduler_address, progress=False)
    np.testing.assert_array_equal(local.data.points, remote.data.points)
    np.testing.assert_array_equal(local.data.eta, remote.data.eta)
    np.testing.assert_array_equal(local.data.rdw_center, remote.data.rdw_center)


def test_killed_sweep_resumes_to_the_uninterrupted_result(tmp_path):
    cmd = [sys.executable, "-m", "orthorobots", "sweep", "--type", "G", "--grid", "12", "--resolution", "24",
           "--jobs", "1", "--no-optimize", "--no-progress"]
    killed = tmp_path / "killed.npz"
    proc = subprocess.Popen([*cmd, "--out", str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    done = 0
    while time.monotonic() < deadline:
        if killed.exists():
            try:
                done = int(np.sum(SweepFile.load(killed).status == DONE))
            except (OSError, ValueError, KeyError):
                pytest.fail("a partly written results file was visible")
            if done >= 12:
                break
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = SweepFile.load(killed)  # never corrupt
    total = len(partial.points)
    assert 12 <= np.sum(partial.status == DONE) < total, "the run must be killed part-way"
    subprocess.run([*cmd, "--out", str(killed)], check=True, capture_output=True)
    whole = tmp_path / "whole.npz"
    subprocess.run([*cmd, "--out", str(whole)], check=True, capture_output=True)
    a, b = SweepFile.load(killed), SweepFile.load(whole)
    assert np.all(a.status == DONE)
    np.testing.assert_array_equal(a.eta, b.eta)
    np.testing.assert_array_equal(a.regular_ratio, b.regular_ratio)
    assert a.provenance == b.provenance
    assert not list(tmp_path.glob(".*.tmp"))


def test_sweep_cli_prints_best_and_certificate(tmp_path):
    out, png = tmp_path / "B1.npz", tmp_path / "B1.png"
    result = subprocess.run([sys.executable, "-m", "orthorobots", "sweep", "--type", "B1", "--grid", "8",
                             "--resolution", "24", "--out", str(out), "--plot", str(png), "--jobs", "1"],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    assert "best grid design" in result.stdout and "optimiser" in result.stdout
    assert "certificate: PASSED" in result.stdout
    assert png.read_bytes()[:4] == b"\x89PNG"
    assert "it/s" not in result.stderr  # no progress bar when not on a terminal


@pytest.mark.parametrize(("args", "message"), [(["--type", "Z"], "--type"), (["--type", "C", "--grid", "1"], "--grid"),
                                               (["--type", "C", "--range", "3:1"], "--range"),
                                               (["--type", "C", "--jobs", "0"], "--jobs")])
def test_sweep_cli_bad_input(args, message):
    result = subprocess.run([sys.executable, "-m", "orthorobots", "sweep", *args], capture_output=True, text=True)
    assert result.returncode == 2 and message in result.stderr and "Traceback" not in result.stderr


def test_unreachable_scheduler_is_a_clear_error():
    result = subprocess.run([sys.executable, "-m", "orthorobots", "sweep", "--type", "C", "--grid", "3",
                             "--scheduler", "tcp://127.0.0.1:9", "--no-optimize"], capture_output=True, text=True,
                            timeout=120)
    assert result.returncode == 2, result.stderr
    assert "--scheduler" in result.stderr and "Traceback" not in result.stderr
