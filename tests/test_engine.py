"""The compiled engine (numba kernels) against the numpy reference, and how the engine is chosen.

Square searches and the chessboard distance only compare and subtract: the kernels must give exactly the
reference's numbers.  The IK and ``k^-1`` kernels evaluate the same closed forms per point, in the same order (libm's
functions, which numpy calls too): the same solutions, bit for bit, and so the same analyses.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots import engine
from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.singular import singular_curves
from orthorobots.analysis.squares import Obstacles, chessboard_distance, pattern_search, pattern_search_many
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot import _ik_kernels, ik
from orthorobots.robot.design import PRESETS, Design

from .conftest import designs

#: Seeded general designs (every length non-zero), as in scripts/bench_analysis.py.
_RNG = np.random.default_rng(2026)
RANDOM = [Design(**dict(zip(("d2", "d3", "r2", "r3"), _RNG.uniform(0.1, 2.0, 4).tolist(), strict=True)),
                 d4=float(_RNG.uniform(0.5, 2.0))) for _ in range(8)]


def both(function, *args, **kwargs):
    """``function(*args, **kwargs)`` with the numpy engine, then with the compiled one."""
    with engine.use("numpy"):
        reference = function(*args, **kwargs)
    with engine.use("numba"):
        compiled = function(*args, **kwargs)
    return reference, compiled


@pytest.fixture
def fresh(monkeypatch):
    """The engine's state of a process that has not loaded the kernels in the background (another test's analyses
    may have: "auto" would then be numba)."""
    engine.wait()
    monkeypatch.delenv("ORTHOROBOTS_ENGINE", raising=False)
    for name, value in (("_loaded", False), ("_loader", None), ("_spent", 0.0)):
        monkeypatch.setattr(engine, name, value)


# -- choosing the engine ------------------------------------------------------------------------------------------
def test_auto_is_numpy_for_one_design_and_numba_in_a_batch(fresh, monkeypatch):
    assert engine.requested() == "auto" and engine.current() == "numpy" and not engine.compiled()
    with engine.batch() as ran:
        assert ran == "numba" and engine.compiled()
        with engine.use("numpy") as inner:
            assert inner == "numpy" and not engine.compiled()
        assert engine.current() == "numba"
    assert engine.current() == "numpy"
    monkeypatch.setenv("ORTHOROBOTS_ENGINE", "numba")
    assert engine.current() == "numba"
    with engine.use("auto"):
        assert engine.current() == "numpy"  # use() overrides the environment


def test_bad_engine_names_are_refused(fresh, monkeypatch):
    with pytest.raises(InvalidParameter, match="engine"):
        engine.resolve("fortran")
    with pytest.raises(InvalidParameter, match="engine"), engine.use("gpu"):
        pass
    monkeypatch.setenv("ORTHOROBOTS_ENGINE", "fast")
    with pytest.raises(InvalidParameter, match="ORTHOROBOTS_ENGINE"):
        engine.current()


def test_numba_refused_with_a_clear_error_when_it_is_missing(fresh, monkeypatch):
    monkeypatch.setattr(engine, "_available", False)
    with pytest.raises(InvalidParameter, match="numba cannot be imported"):
        engine.resolve("numba")
    with engine.batch() as ran:
        assert ran == "numpy"  # auto falls back


def test_batched_functions_run_in_a_batch(fresh):
    @engine.batched
    def which():
        return engine.current()

    assert which() == "numba" and engine.current() == "numpy"


#: Run in a fresh interpreter: a loop of analyses with the default engine; prints, per analysis, the engine that
#: ran it and a fingerprint of its numbers, then the same for the numpy engine, and whether numba was imported by
#: the first analysis.
_LOOP = """
import hashlib, json, sys, time
from orthorobots import engine
from orthorobots.analysis.pipeline import analyze
from orthorobots.robot.design import PRESETS

def fingerprint(result):
    arrays = (result.section.kinv, result.section.count, result.singular.rho, result.singular.z)
    return [repr(result.regular), repr(result.rdw), repr(result.eta),
            *(hashlib.sha1(a.tobytes()).hexdigest() for a in arrays)]

engine.LOAD_AFTER = float(sys.argv[1])
designs = list(PRESETS.values())
ran, got = [], []
first_imports_numba = None
deadline = time.monotonic() + 300
while time.monotonic() < deadline and ran.count("numba") < 2 * len(designs):
    design = designs[len(ran) % len(designs)]
    ran.append("numba" if engine.loaded() else "numpy")  # the engine of the analysis is decided when it starts
    got.append(fingerprint(analyze(design, backend="closed-form", resolution=24)))
    if first_imports_numba is None:
        first_imports_numba = "numba" in sys.modules
with engine.use("numpy"):
    reference = [fingerprint(analyze(designs[k % len(designs)], backend="closed-form", resolution=24))
                 for k in range(len(got))]
print(json.dumps({"ran": ran, "same": [a == b for a, b in zip(got, reference)], "current": engine.current(),
                  "first_imports_numba": first_imports_numba}))
"""


@pytest.mark.parametrize("load_after", [0.0, engine.LOAD_AFTER], ids=["at-once", "default"])
def test_auto_ends_up_on_the_compiled_kernels_in_a_loop(load_after):
    """A fresh process analysing designs in a loop with the default engine starts with numpy (its first analysis does
    not even import numba), loads the compiled kernels in the background once the analyses have taken
    ``LOAD_AFTER`` seconds (0: at the second analysis), then runs them; every result is the numpy engine's, bit for
    bit."""
    env = {k: v for k, v in os.environ.items() if k != "ORTHOROBOTS_ENGINE"}
    out = subprocess.run([sys.executable, "-c", _LOOP, str(load_after)], capture_output=True, text=True, timeout=900,
                         env=env)
    assert out.returncode == 0, out.stderr
    report = json.loads(out.stdout.splitlines()[-1])
    ran = report["ran"]
    assert ran[0] == "numpy" and not report["first_imports_numba"]
    assert ran.count("numba") >= 2 * len(PRESETS) and report["current"] == "numba"
    assert ran == sorted(ran, key=lambda name: name == "numba")  # numpy, then numba for good
    assert all(report["same"])


# -- square searches: exactly the reference -----------------------------------------------------------------------
@settings(max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), wall=st.booleans(), size=st.integers(0, 3000))
def test_pattern_search_kernel_is_the_reference(seed, wall, size):
    rng = np.random.default_rng(seed)
    obstacles = Obstacles(rng.uniform(0, 1, (size, 2)), wall=wall)
    starts = rng.uniform(0, 1, (5, 2))
    (ref_c, ref_h), (new_c, new_h) = both(pattern_search_many, obstacles, starts, 0.05, 1e-6)
    assert np.array_equal(ref_c, new_c) and np.array_equal(ref_h, new_h)
    (ref_c, ref_h), (new_c, new_h) = both(pattern_search, obstacles, starts[0], 0.05, 1e-7)
    assert np.array_equal(ref_c, new_c) and ref_h == new_h


@settings(max_examples=40)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(1, 60), cols=st.integers(1, 60),
       density=st.floats(0.0, 1.0))
def test_chessboard_kernel_is_the_reference(seed, rows, cols, density):
    mask = np.random.default_rng(seed).uniform(size=(rows, cols)) < density
    reference, compiled = both(chessboard_distance, mask)
    assert np.array_equal(reference, compiled)


# -- IK and k^-1: the same solutions to round-off -----------------------------------------------------------------
def _points(design: Design, seed: int, n: int = 600):
    rng = np.random.default_rng(seed)
    scale = design.length_scale
    return rng.uniform(0, 1.2 * scale, n), rng.uniform(-1.2 * scale, 1.2 * scale, n)


def _close(a, b, tol=0.0):
    """The same values (and NaN in the same places) within ``tol``: 0, the same numbers."""
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.nanmax(np.abs(a - b), initial=0.0) <= tol


@settings(max_examples=60)
@given(design=designs(), seed=st.integers(0, 2**32 - 1))
def test_ik_kernels_agree_with_the_reference(design, seed):
    rho, z = _points(design, seed)
    ref, new = both(ik.section_conditioning, design, rho, z)
    assert np.array_equal(ref[3], new[3])  # the number of solutions of every point
    for a, b in zip(ref[:3], new[:3], strict=True):
        _close(a, b)
    ref_best, new_best = both(ik.section_best, design, rho, z)
    assert np.array_equal(ref_best[2], new_best[2])
    _close(ref_best[0], new_best[0])
    _close(ref_best[1], new_best[1])
    # section_best is section_conditioning's reductions
    with engine.use("numba"):
        _, _, kinv, count = ik.section_conditioning(design, rho, z)
    best = np.where(count > 0, np.fmax.reduce(kinv, axis=1), 0.0)
    assert np.array_equal(best, new_best[0])


def test_points_the_kernel_cannot_certify_are_solved_by_the_reference(monkeypatch):
    """Rows the kernel flags (its closed-form checks failed) are replaced by the reference's: corrupt every third
    row of the kernel's answer and flag it, and the result is still the reference's."""
    real = _ik_kernels.section_conditioning

    def flaky(*args):
        t2, t3, kinv, count, bad, general = real(*args)
        bad[::3] = True
        t2[::3], kinv[::3], count[::3] = 99.0, -1.0, 7
        return t2, t3, kinv, count, bad, general

    design = PRESETS["fig12-G"]
    rho, z = _points(design, 3)
    with engine.use("numpy"):
        reference = ik.section_conditioning(design, rho, z)
    monkeypatch.setattr(_ik_kernels, "section_conditioning", flaky)
    with engine.use("numba"):
        got = ik.section_conditioning(design, rho, z)
    assert np.array_equal(got[3], reference[3])
    for a, b in zip(got[:3], reference[:3], strict=True):
        _close(a, b)


# -- singular curves: the same samples ----------------------------------------------------------------------------
@pytest.mark.parametrize("design", [*PRESETS.values(), *RANDOM[:4], Design(d2=1, d4=1), Design(d3=1, d4=1),
                                    Design(r2=0.5, d4=1, r3=0.5)], ids=str)
def test_singular_curve_kernels_are_the_reference(design):
    ref, new = both(singular_curves, design, 5e-4 * design.length_scale)
    for name in ("theta2", "theta3", "rho", "z", "branch"):
        assert np.array_equal(getattr(ref, name), getattr(new, name), equal_nan=True), name
    assert ref.spacing == new.spacing and ref.line_branches == new.line_branches


# -- whole analyses -------------------------------------------------------------------------------------------------
def _same(ref, new) -> None:
    """Two analyses with the same numbers, bit for bit."""
    assert (ref.regular, ref.rdw, ref.rdw_other, ref.branch, ref.eta) == (new.regular, new.rdw, new.rdw_other,
                                                                       new.branch, new.eta)
    for name in ("kinv", "count", "kinv_spread"):
        assert np.array_equal(getattr(ref.section, name), getattr(new.section, name)), name
    for name in ("theta2", "theta3", "rho", "z", "branch"):
        assert np.array_equal(getattr(ref.singular, name), getattr(new.singular, name)), name
    assert ref.singular.spacing == new.singular.spacing


@pytest.mark.parametrize("design", [*PRESETS.values(), *RANDOM], ids=str)
def test_analyses_are_the_same_in_both_engines(design):
    _same(*both(analyze, design, backend="closed-form", posture="any"))


@pytest.mark.parametrize("design", [PRESETS["fig12-H"], PRESETS["fig12-C"], *RANDOM[:3]], ids=str)
def test_fixed_posture_and_paper_method_are_the_same_in_both_engines(design):
    """The fixed posture's branch at the RDW centre is one point: the reference solves it by the companion matrix,
    and the compiled engine takes the reference's roots for it."""
    _same(*both(analyze, design, backend="closed-form", posture="fixed"))
    ref, new = both(analyze, design, backend="closed-form", method="paper", resolution=32)
    _same(ref, new)
    assert ref.m0 == new.m0


def test_the_pinocchio_backend_is_the_same_in_both_engines():
    _same(*both(analyze, PRESETS["fig12-H"], backend="pinocchio", resolution=32))


# -- the command line ---------------------------------------------------------------------------------------------
def test_cli_engines_print_the_same_numbers():
    def run(*extra):
        out = subprocess.run([sys.executable, "-m", "orthorobots", "analyze", "--preset", "fig12-E", "--backend",
                              "closed-form", "--json", *extra], capture_output=True, text=True, timeout=600,
                             env={**os.environ, "ORTHOROBOTS_ENGINE": "auto"})
        assert out.returncode == 0, out.stderr
        return json.loads(out.stdout)

    assert run("--engine", "numpy") == run("--engine", "numba")


def test_cli_bad_engine_environment_is_one_line_and_exit_2():
    out = subprocess.run([sys.executable, "-m", "orthorobots", "analyze", "--preset", "fig4-C"], capture_output=True,
                         text=True, timeout=600, env={**os.environ, "ORTHOROBOTS_ENGINE": "turbo"})
    assert out.returncode == 2
    assert out.stderr.strip().splitlines() == [
        "orthorobots analyze: error: ORTHOROBOTS_ENGINE='turbo' is not allowed: one of auto, numpy, numba (or unset)"]


@settings(max_examples=60)
@given(seed=st.integers(0, 2**32 - 1), rows=st.integers(1, 50), cols=st.integers(1, 50),
       density=st.floats(0.3, 1.0), most=st.integers(1, 10), slack=st.sampled_from([0.0, 1.0, 1.5, 3.0]))
def test_grid_candidates_kernel_is_the_reference(seed, rows, cols, density, most, slack):
    from orthorobots.analysis.squares import grid_candidates

    mask = np.random.default_rng(seed).uniform(size=(rows, cols)) < density
    reference, compiled = both(grid_candidates, mask, slack, most)
    assert reference == compiled


@pytest.mark.parametrize("design", [*PRESETS.values(), *RANDOM[:3]], ids=str)
def test_singular_mask_and_coarse_set_kernels_are_the_reference(design):
    from orthorobots.analysis.rdw import _coarse_singular, _singular_mask
    from orthorobots.analysis.section import half_section
    from orthorobots.analysis.workspace import DHWorkspace

    workspace = DHWorkspace(design, "closed-form")
    section = half_section(workspace, 48)
    singular = workspace.singular_curves(section.spacing / 8)
    reference, compiled = both(_singular_mask, section, singular)
    assert np.array_equal(reference, compiled) and reference.any()
    (ref_points, ref_gap), (new_points, new_gap) = both(_coarse_singular, section, singular)
    assert np.array_equal(ref_points, new_points) and ref_gap == new_gap


def test_points_beyond_the_reach_have_no_solution_in_either_engine():
    """The compiled section skips points beyond the reach by a millionth; the reference finds none there either,
    and just inside the reach both find the same solutions."""
    from orthorobots.robot.kinematics import reach

    design = RANDOM[0]
    rho_max = reach(design)[0]
    angle = np.linspace(-np.pi / 2, np.pi / 2, 301)
    for radius, some in ((rho_max * (1 + 2e-6), False), (rho_max * (1 - 1e-3), True)):
        rho, z = radius * np.cos(angle), radius * np.sin(angle)
        ref, new = both(ik.section_best, design, rho, z)
        assert np.array_equal(ref[2], new[2]) and (ref[2] > 0).any() == some
        _close(ref[0], new[0])


def test_the_engine_choice_is_per_thread(fresh):
    """Dask workers run tasks in threads: one thread's batch or choice does not leak into another's."""
    import threading

    seen = {}
    inside, leave = threading.Event(), threading.Event()

    def worker():
        with engine.batch():
            inside.set()
            leave.wait(10)
            seen["worker"] = engine.current()

    thread = threading.Thread(target=worker)
    thread.start()
    inside.wait(10)
    seen["main"] = engine.current()
    leave.set()
    thread.join(10)
    assert seen == {"main": "numpy", "worker": "numba"}


def test_a_numba_that_fails_to_import_counts_as_missing(fresh, monkeypatch):
    monkeypatch.setattr(engine, "_available", None)
    monkeypatch.setitem(sys.modules, "numba", None)  # "import numba" now raises ImportError
    with engine.batch() as ran:
        assert ran == "numpy"
    with pytest.raises(InvalidParameter, match="numba cannot be imported"):
        engine.resolve("numba")


@settings(max_examples=60)
@given(design=designs(), seed=st.integers(0, 2**32 - 1), scaled=st.booleans())
def test_the_square_kernel_is_the_least_best_of_the_squares_points(design, seed, scaled):
    """The polish's compiled pass over a square's points (ik.square_least_best) gives min(section_best) of the
    points of Square.perimeter and Square.samples, bit for bit, or None where section_best takes another route;
    the numpy engine always says None (the caller evaluates the points)."""
    from orthorobots.analysis.squares import Square

    if scaled:  # a design whose length scale is not exactly 1 (its points are divided by it, as ik._unit does)
        design = design.scaled(1.0 + 1e-12)
    rng = np.random.default_rng(seed)
    scale = design.length_scale
    center = (float(rng.uniform(0, scale)), float(rng.uniform(-scale, scale)))
    half = float(rng.uniform(1e-4, 0.6) * scale)
    square = Square(center=center, edge=2 * half)
    points = np.concatenate([square.perimeter(97), square.samples(9)])
    with engine.use("numpy"):
        assert ik.square_least_best(design, center, half, 97, 9) is None
        reference = float(np.min(ik.section_best(design, points[:, 0], points[:, 1])[0]))
    with engine.use("numba"):
        got = ik.square_least_best(design, center, half, 97, 9)
    if got is not None:
        assert got == reference or (np.isnan(got) and np.isnan(reference))


@pytest.mark.parametrize("design", [*PRESETS.values(), *RANDOM[:3]], ids=str)
def test_the_polish_takes_the_square_kernel(design):
    """The compiled pass is what the polish of an analysis runs (not a fallback): at the RDW of each design it
    answers, with min(section_best) of the square's points."""
    from orthorobots.analysis.squares import Square

    rdw = analyze(design, backend="closed-form", resolution=32).rdw
    half = 0.9 * rdw.half
    points = np.concatenate([Square(center=rdw.center, edge=2 * half).perimeter(97),
                             Square(center=rdw.center, edge=2 * half).samples(9)])
    with engine.use("numba"):
        got = ik.square_least_best(design, rdw.center, half, 97, 9)
    with engine.use("numpy"):
        reference = float(np.min(ik.section_best(design, points[:, 0], points[:, 1])[0]))
    assert got is not None and got == reference
