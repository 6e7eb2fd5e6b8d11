"""orthorobots optimize: families, determinism, constraints, cache, verified answers, CLI."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from orthorobots import engine as engines
from orthorobots.analysis.pipeline import AnalysisOptions, analyze
from orthorobots.analysis.topology import classify
from orthorobots.cli import main
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PARAMETERS, Design
from orthorobots.robot.families import FAMILIES, family, select_families
from orthorobots.search.evolution import Evaluations, evolve
from orthorobots.search.optimize import EvaluationCache, SearchOptions, optimize, optimize_family, score

TINY = {"generations": 2, "popsize": 4, "polish": 1, "polish_steps": 1}


def test_families_are_the_non_degenerate_sets_of_lengths():
    names = [n for n in FAMILIES if n != "general"]
    assert len(names) == 13 and "general" in FAMILIES
    for name, fam in FAMILIES.items():
        design = fam.design(np.linspace(0.3, 0.9, fam.dimension))
        assert (design.family or "general") == name
        assert not design.always_singular
    assert "d4" not in FAMILIES and "r3,d4" not in FAMILIES  # always singular
    assert family("d4,d3").name == "d3,d4"
    assert family("d2,d3,r2,r3,d4").name == "general"
    assert [f.kind for f in select_families("types")] == ["B1", "C", "E", "G", "H"]


def test_type_selection_bounds_and_bad_names():
    (lo, hi), = family("B1").bounds((0.05, 5.0))
    assert lo > 1.0 and hi == 5.0
    assert family("B1").design([lo]).type == "B1"
    with pytest.raises(InvalidParameter, match="family"):
        family("x9")
    with pytest.raises(InvalidParameter, match="family"):
        family("r3,d4")
    with pytest.raises(InvalidParameter, match="ratio_range"):
        family("B1").bounds((0.1, 0.9))
    with pytest.raises(InvalidParameter, match="require"):
        SearchOptions(requires=("compact",))


def test_infeasible_points_never_beat_feasible_ones():
    feasible = {"eta": 0.0, "broken": [], "error": None}
    broken = {"eta": 0.9, "broken": ["non-cuspidal"], "error": None}
    failed = {"eta": 0.0, "broken": [], "error": "InvariantError: x"}
    assert score(feasible) <= 0 < score(broken) < score(failed)


@pytest.fixture(scope="module")
def c_best():
    return optimize_family(family("C"), SearchOptions(seed=3, **TINY), certify=True)


@pytest.mark.slow
def test_deterministic_for_a_seed(c_best):
    again = optimize_family(family("C"), SearchOptions(seed=3, **TINY), certify=False, jobs=2)
    assert again.design == c_best.design and again.eta == c_best.eta


def test_answer_is_reanalysed_and_certified(c_best):
    d = c_best.design
    assert d.type == "C" and d.d4 == 1.0
    result = analyze(d, options=AnalysisOptions(resolution=64))
    assert c_best.eta == pytest.approx(result.eta, abs=1e-12)
    assert set(c_best.eta_by_posture) == {"any", "fixed"}
    assert c_best.certificate.passed and c_best.certificate.status == "proved"  # the proof's own Certificate
    rdw = c_best.certificate.squares["rdw"]  # both parts of the RDW claim proved, never a sampled check
    assert rdw["singularity_free"]["status"] == rdw["conditioning"]["status"] == "proved"
    # the paper's type C: the best ratio r2/d4 lies near 1 (its Fig. 8); a tiny budget still gets within 0.1
    assert 0.45 < c_best.eta < 0.6 and 0.5 < d.r2 < 1.6


@pytest.mark.slow
def test_non_cuspidal_constraint_is_honoured(tmp_path):
    # d2, d3, r2 > 0 with r3 = 0: a family where many designs are cuspidal
    options = SearchOptions(requires=("non-cuspidal",), seed=1, generations=1, popsize=3, polish=1, polish_steps=1)
    cache = tmp_path / "cache.json"
    result = optimize("d2,d3,r2,d4", options, cache_path=cache, jobs=2, certify=False)
    best = result.families[0]
    data = json.loads(cache.read_text())
    records = list(data["points"].values())
    assert any(r["broken"] for r in records), "the family has cuspidal designs: the constraint must bite"
    assert best.design is not None
    assert not classify(best.design, 128).cuspidal  # independent call of the classifier at its own resolution
    # resumable: a rerun replays every point from the cache and gives the same answer
    again = optimize("d2,d3,r2,d4", options, cache_path=cache, jobs=1, certify=False)
    assert again.families[0].design == best.design
    assert again.reused >= len(records)
    assert len(json.loads(cache.read_text())["points"]) == len(records)


def test_cache_of_other_options_is_refused(tmp_path):
    path = tmp_path / "c.json"
    cache = EvaluationCache(path, SearchOptions().cache_key())
    cache.put("x", {"eta": 0.1})
    cache.save()
    with pytest.raises(InvalidParameter, match="cache"):
        EvaluationCache(path, SearchOptions(kmin=0.3).cache_key())


@pytest.mark.slow
def test_cli_optimize_json(capsys):
    code = main(["optimize", "--family", "E", "--quick", "--no-cache", "--jobs", "1", "--json", "--no-progress"])
    assert code == 0
    payload = json.loads(capsys.readouterr().out)
    best = payload["overall"]
    assert best["family"] == "d2,d4" and set(best["design"]) == set(PARAMETERS)
    assert Design(**best["design"]).type == "E"
    for key in ("eta", "eta_by_posture", "regular_ratio", "topology", "certificate"):
        assert key in best


@pytest.mark.parametrize("argv, word", [(["--family", "q1"], "--family"), (["--require", "compact"], "--require"),
                                        (["--range", "5:1"], "--range")])
def test_cli_optimize_bad_arguments(argv, word, capsys):
    with pytest.raises(SystemExit) as info:
        main(["optimize", *argv])
    assert info.value.code == 2
    assert word in capsys.readouterr().err


def test_dask_scheduler_gives_the_local_answer():
    distributed = pytest.importorskip("distributed")
    options = SearchOptions(seed=5, **TINY)
    local = optimize("E", options, cache_path=False, jobs=1, certify=False)
    with distributed.LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                  dashboard_address="127.0.0.1:0", silence_logs=40) as cluster:
        remote = optimize("E", options, cache_path=False, scheduler=cluster.scheduler_address, certify=False)
    assert remote.families[0].design == local.families[0].design
    assert remote.families[0].eta == local.families[0].eta


def test_fixed_posture_is_maximised_and_reported_beside_any():
    best = optimize_family(family("H"), SearchOptions(posture="fixed", seed=2, **TINY), certify=False)
    assert best.eta == best.eta_by_posture["fixed"]
    # one branch with k^-1 > kmin over a square also satisfies the paper's rule there (searches to 1e-3)
    assert best.eta_by_posture["fixed"] <= best.eta_by_posture["any"] + 1e-3
    assert best.analysis.posture == "fixed" and best.analysis.branch is not None


@pytest.mark.parametrize("name", ["numpy", "auto", "numba"])
def test_engine_use_reaches_the_search_workers(name):
    """``with engine.use(...)`` reaches the joblib (loky) worker processes of a search, which never saw the caller's
    context variable: the driver hands its engine to every evaluation.  ("numpy" and "auto" cannot both be what
    the workers' environment says, so a worker that ignored the engine fails one of them.)"""
    if name == "numba" and not engines.available():
        pytest.skip("numba cannot be imported")
    with engines.use(name):
        evaluations = Evaluations(lambda p: (os.getpid(), engines.requested()), jobs=2)
    records = evaluations.records([[float(i)] for i in range(6)])
    assert {engine for _, engine in records} == {name}
    assert os.getpid() not in {pid for pid, _ in records}  # computed in worker processes
    assert SearchOptions(engine=name).engine == name
    with pytest.raises(InvalidParameter, match=r"^engine="):
        SearchOptions(engine="gpu")


def test_the_driver_evaluates_each_point_once_and_counts_what_was_asked():
    calls = []

    def parabola(p):
        calls.append(float(p[0]))
        return float((p[0] - 0.3) ** 2)

    evaluations = Evaluations(parabola)
    result = evolve(evaluations, float, [(-1.0, 1.0)], seed=4, maxiter=20, popsize=6)
    assert len(calls) == len(set(calls)) == len(evaluations.seen)  # a point asked for twice is analysed once
    assert evaluations.evaluated == result.nfev  # each point scipy asked for, counted once
    assert abs(result.x[0] - 0.3) < 0.05
    again = Evaluations(parabola)
    assert evolve(again, float, [(-1.0, 1.0)], seed=4, maxiter=20, popsize=6).x[0] == result.x[0]  # seeded
