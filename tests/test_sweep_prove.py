"""Proved sweeps (``sweep --prove``): statuses per point beside eta, resumed, upgraded, counted and marked on the map.

B1 at resolution 24 is the type whose proofs are fastest (about a second per design on a loaded machine).
"""

import os
import shutil
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pytest

from orthorobots.analysis.pipeline import analyze
from orthorobots.exceptions import InvalidParameter, StoreError
from orthorobots.proof.certificate import certify
from orthorobots.proof.prove import DEFAULT_MAX_BOXES
from orthorobots.sweep.proofs import PROOF_STATUSES, REFUTED, UNDECIDED, point_status, proof_counts
from orthorobots.sweep.run import run_sweep, sweep_options
from orthorobots.sweep.store import DONE, FAILED, SweepFile, SweepStore

KIND, GRID, RESOLUTION = "B1", 4, 24
#: A budget too small for any proof of these designs (each needs over 1000 boxes): every square undecided.
TINY = 50
CLI = [sys.executable, "-m", "orthorobots", "sweep"]


def options(**proof):
    return sweep_options(KIND, grid=GRID, resolution=RESOLUTION, **proof)


def cli(*args, timeout=600):
    return subprocess.run([*CLI, *map(str, args)], capture_output=True, text=True, timeout=timeout)


def files(path):
    return {str(p.relative_to(path)): p.read_bytes() for p in sorted(path.rglob("*")) if p.is_file()}


def assert_same_store(a: SweepFile, b: SweepFile):
    for name in ("points", "eta", "regular_ratio", "rdw_center", "status", "proof_status", "proof_witness"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert a.errors == b.errors and a.provenance == b.provenance and a.proof == b.proof


@pytest.fixture(scope="module")
def proved(tmp_path_factory):
    """One proved sweep with the default budget (chunks of one design, as the kill test's)."""
    path = tmp_path_factory.mktemp("proved") / "B1.zarr"
    result = run_sweep(options(prove=True), path, jobs=1, progress=False, chunk=1)
    return path, result


def test_every_point_has_a_status_that_agrees_with_certify(proved):
    path, result = proved
    data = SweepFile.load(path)
    assert np.all(data.status == DONE) and result.computed == result.proved == len(data.status)
    assert data.proof == {"method": "interval arithmetic (orthorobots.proof.certificate.certify)",
                          "max_boxes": DEFAULT_MAX_BOXES}
    assert not np.any(data.proof_status == 0)  # none pending
    opts = options()
    for i, (x, y) in enumerate(data.points):
        analysis = analyze(opts.space.design(x, y), options=opts.analysis)
        assert (analysis.eta, analysis.regular_ratio) == (data.eta[i], data.regular_ratio[i])
        certificate = certify(analysis, max_boxes=DEFAULT_MAX_BOXES)
        for column, name in enumerate(("regular", "rdw")):
            square = certificate.squares[name]
            assert PROOF_STATUSES[data.proof_status[i, column]] == square["status"], (i, name)
            if square["status"] == "refuted":
                np.testing.assert_array_equal(data.proof_witness[i, column], square["witness"])
            else:
                assert np.isnan(data.proof_witness[i, column]).all()
    counts = result.proof_counts()
    assert sum(counts.values()) == len(data.status) and counts["pending"] == 0
    assert counts["proved"] >= 1  # B1's squares are provable at this budget


def test_a_store_made_without_proofs_is_upgraded_with_only_the_proofs(tmp_path, proved):
    path = tmp_path / "B1.zarr"
    plain = run_sweep(options(), path, jobs=1, progress=False, chunk=1)
    assert plain.proof_counts() is None and SweepFile.load(path).proof_status is None
    values = {name: files(path / name) for name in ("eta", "regular_ratio", "rdw_center", "status")}
    upgraded = run_sweep(options(prove=True), path, jobs=1, progress=False)
    assert upgraded.computed == 0 and upgraded.proved == plain.computed
    assert {name: files(path / name) for name in values} == values  # the values are not rewritten
    assert_same_store(SweepFile.load(path), SweepFile.load(proved[0]))
    before = files(path)
    again = run_sweep(options(prove=True), path, jobs=1, progress=False)
    assert again.computed == again.proved == 0 and files(path) == before  # a finished proved sweep reruns nothing


def test_a_larger_budget_proves_the_undecided_points_again(tmp_path, proved):
    path = tmp_path / "B1.zarr"
    small = run_sweep(options(prove=True, max_boxes=TINY), path, jobs=1, progress=False, chunk=1)
    assert small.proof_counts()["undecided"] == len(small.status)
    assert SweepFile.load(path).proof["max_boxes"] == TINY
    before = files(path)
    smaller = run_sweep(options(prove=True, max_boxes=TINY // 2), path, jobs=1, progress=False)
    assert smaller.proved == 0 and files(path) == before  # nothing left to prove: the store is left as it is
    larger = run_sweep(options(prove=True), path, jobs=1, progress=False)
    assert larger.computed == 0 and larger.proved == len(larger.status)
    assert_same_store(SweepFile.load(path), SweepFile.load(proved[0]))


def _proofs_written(path) -> int:
    """Points recorded with their proofs (a proof is written before its point's status: it counts once both are)."""
    try:
        store = SweepStore.open(path)
        return int(np.sum((store.status() == DONE) & np.all(store.read("proof_status") != 0, axis=1)))
    except StoreError as error:
        if "does not exist" in str(error):
            return 0
        pytest.fail(f"a partly written store was visible: {error}")


def test_a_killed_proved_sweep_resumes_to_the_uninterrupted_store(tmp_path, proved):
    path = tmp_path / "B1.zarr"
    script = textwrap.dedent(f"""
        from orthorobots.sweep.run import run_sweep, sweep_options
        options = sweep_options({KIND!r}, grid={GRID}, resolution={RESOLUTION}, prove=True)
        run_sweep(options, {str(path)!r}, jobs=1, progress=False, chunk=1)
    """)
    proc = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and _proofs_written(path) < 1:
        time.sleep(0.02)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    partial = SweepStore.open(path)  # never corrupt
    written = _proofs_written(path)
    assert 1 <= written < partial.n, "the run must be killed part-way"
    resumed = run_sweep(options(prove=True), path, jobs=1, progress=False)
    assert resumed.proved == partial.n - written  # what was proved is not proved again
    assert_same_store(SweepFile.load(path), SweepFile.load(proved[0]))


def _legend(fig) -> list[str]:
    return [t.get_text() for legend in fig.legends for t in legend.get_texts()]


def _marks(fig, marker: str) -> int:
    return sum(len(line.get_xdata()) for ax in fig.axes for line in ax.get_lines() if line.get_marker() == marker)


def test_the_map_marks_the_points_not_proved(tmp_path, proved):
    from orthorobots.figures.map import plot_map

    path = tmp_path / "B1.zarr"
    shutil.copytree(proved[0], path)
    fig = plot_map(run_sweep(options(prove=True), path, jobs=1, progress=False))
    assert any(text.startswith("every computed point proved") for text in _legend(fig))
    assert _marks(fig, "D") == _marks(fig, "X") == 0
    undecided = run_sweep(options(prove=True, max_boxes=TINY), tmp_path / "tiny.zarr", jobs=1, progress=False)
    fig = plot_map(undecided)
    n = len(undecided.status)
    assert f"proof undecided (box budget used up): {n} points" in _legend(fig) and _marks(fig, "D") == n
    assert not any(text.startswith("every computed point") for text in _legend(fig))
    # a refuted point is marked apart from the undecided ones
    store = SweepStore.open(path, writable=True)
    values = store.read_chunk(0)
    values["proof_status"][0] = [REFUTED, UNDECIDED]
    values["proof_witness"][0, 0] = [1.0, 0.5]
    store.write_proofs(0, values)
    data = SweepFile.load(path)
    assert proof_counts(data.status, data.proof_status)["refuted"] == 1
    assert point_status(data.proof_status)[0] == REFUTED
    fig = plot_map(run_sweep(options(prove=True), path, jobs=1, progress=False))
    legend = _legend(fig)
    assert "proof refuted (a witness contradicts a square): 1 point" in legend and _marks(fig, "X") == 1
    assert _marks(fig, "D") == 0 and not any(text.startswith("every computed point") for text in legend)


def test_cli_prints_the_counts_and_draws_the_marks(tmp_path):
    out, png = tmp_path / "B1.zarr", tmp_path / "B1.png"
    args = ["--type", KIND, "--grid", 3, "--resolution", RESOLUTION, "--jobs", 1, "--no-optimize", "--no-progress",
            "--out", out, "--prove", "--max-boxes", TINY, "--plot", png]
    result = cli(*args)
    assert result.returncode == 0, result.stderr
    assert (f"proofs (interval arithmetic, at most {TINY} boxes per square; 3 attempted in this run): 0 proved, "
            "0 refuted, 3 undecided of 3 computed points") in result.stdout
    assert png.read_bytes()[:4] == b"\x89PNG"
    again = cli(*args[:-2])
    assert again.returncode == 0, again.stderr
    assert "nothing to compute: all 3 points" in again.stdout and "and proved" in again.stdout
    assert "0 attempted in this run): 0 proved, 0 refuted, 3 undecided" in again.stdout


@pytest.mark.parametrize(("args", "message"), [
    (["--prove", "--max-boxes", "0"], "argument --max-boxes: 0 is not allowed: an integer from 1 to 1000000000"),
    (["--prove", "--max-boxes", "lots"], "argument --max-boxes: 'lots' is not an integer"),
    (["--max-boxes", "1000"], "--max-boxes=1000 is not allowed: the budget of --prove (give --prove too)"),
])
def test_cli_bad_max_boxes_is_one_error_line_and_exit_2(tmp_path, args, message):
    result = cli("--type", KIND, "--grid", 3, "--jobs", 1, "--out", tmp_path / "x.zarr", *args, timeout=120)
    assert result.returncode == 2 and "Traceback" not in result.stderr
    errors = [line for line in result.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0].startswith(f"orthorobots sweep: error: {message}"), result.stderr
    assert not (tmp_path / "x.zarr").exists()


@pytest.mark.parametrize(("given", "name"), [({"prove": 1}, "prove"), ({"prove": True, "max_boxes": 0}, "max_boxes"),
                                             ({"prove": True, "max_boxes": 2.5}, "max_boxes"),
                                             ({"max_boxes": 1000}, "max_boxes")])
def test_sweep_options_check_the_proof_options(given, name):
    with pytest.raises(InvalidParameter, match=f"^{name}="):
        options(**given)
    record = options(prove=True, max_boxes=7).to_record()
    assert record == options().to_record()  # a store resumes with or without proofs


def test_a_store_with_damaged_proof_arrays_is_refused(tmp_path, proved):
    path = tmp_path / "B1.zarr"
    shutil.copytree(proved[0], path)
    shutil.rmtree(path / "proof_witness")
    with pytest.raises(StoreError, match="proof arrays"):
        SweepStore.open(path)


def test_a_failing_proof_fails_its_point_with_the_reason(tmp_path, monkeypatch):
    import orthorobots.sweep.tasks as tasks

    def broken(design, options, values):
        raise RuntimeError("prover broke")

    monkeypatch.setattr(tasks, "prove_point", broken)
    result = run_sweep(sweep_options(KIND, grid=2, resolution=RESOLUTION, prove=True), tmp_path / "B1.zarr",
                       jobs=1, progress=False)
    data = result.data
    assert np.all(data.status == FAILED) and result.proved == 0
    assert set(data.errors.values()) == {"proof: RuntimeError: prover broke"}
