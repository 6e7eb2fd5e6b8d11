"""Type G towards type B1 (docs/method.md, "Differences from the paper", point 8), checked by the brute force.

``reference_g_ray.json`` holds the independent brute force's (``scripts/crosscheck_reference.py --set g-ray``, no
code shared with orthorobots) eta of the type-G designs d3 = q s, d4 = s, r3 = 1 (s = 2, 4, 8, 16) and of the
type-B1 design d3 = q, d4 = 1 they tend to, for q = 1.632 (the answer of the previous release's
``optimize --family d3,d4``) and q = 1.59 (the peak of a scan of B1's eta over d3 / d4). The package's eta is
compared with it, and the claim of point 8 is checked on the brute force's numbers alone.
"""

import itertools
import json
from pathlib import Path

import pytest

from orthorobots import Design
from orthorobots.analysis.pipeline import analyze

REFERENCE = json.loads((Path(__file__).with_name("reference_g_ray.json")).read_text())["designs"]
RATIOS = ("1.632", "1.59")
SCALES = (2, 4, 8, 16)


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_the_package_against_the_brute_force(name):
    ref = REFERENCE[name]
    result = analyze(Design(**ref["design"]), kmin=0.25, backend="closed-form")
    assert result.to_dict()["type"] == name.split("-")[0]
    assert result.rho_max == pytest.approx(ref["rho_max"], rel=1e-6)
    # ours is conservative (certified): at most the brute force plus its error bar, and below it by at most the error
    # bar and our stated accuracy of the square (``tolerance``, on the half-edge: twice that on the edge)
    low = ref["eta"] - ref["eta_err"] - 2 * result.tolerance / result.rho_max
    assert low <= result.eta <= ref["eta"] + ref["eta_err"]


def test_the_file_holds_both_rays():
    assert set(REFERENCE) == {f"B1-q{q}" for q in RATIOS} | {f"G-q{q}-s{s}" for q in RATIOS for s in SCALES}
    for q in RATIOS:
        assert REFERENCE[f"B1-q{q}"]["design"] == {"d2": 0.0, "d3": float(q), "r2": 0.0, "r3": 0.0, "d4": 1.0}
        for s in SCALES:
            design = REFERENCE[f"G-q{q}-s{s}"]["design"]
            assert design["d3"] == pytest.approx(float(q) * s, rel=1e-12)
            assert (design["d2"], design["r2"], design["r3"], design["d4"]) == (0.0, 0.0, 1.0, s)


def _bounds(name):
    """The brute force's eta of ``name`` as (low, high): its value minus and plus its error bar."""
    ref = REFERENCE[name]
    return ref["eta"] - ref["eta_err"], ref["eta"] + ref["eta_err"]


@pytest.mark.parametrize("q", RATIOS)
def test_the_brute_force_shows_type_g_rising_towards_b1_from_below(q):
    """Point 8 on the brute force's numbers alone: along the ray eta rises (by more than the error bars), stays
    below the B1 design it tends to (error bars apart), and the gap to it shrinks at least twofold per doubling of
    s (the brute force gives about fourfold: a gap of order (r3 / d4)^2)."""
    ray = [_bounds(f"G-q{q}-s{s}") for s in SCALES]
    b1_low, b1_high = _bounds(f"B1-q{q}")
    assert all(lower[1] < upper[0] for lower, upper in itertools.pairwise(ray))
    assert all(high < b1_low for _, high in ray)
    gaps = [(b1_low - high, b1_high - low) for low, high in ray]  # eta(B1) - eta(G), as (low, high)
    assert all(bigger[0] > 2 * smaller[1] for bigger, smaller in itertools.pairwise(gaps))


def test_the_optimiser_finds_b1s_peak_the_brute_force_confirms():
    """``optimize --family d3,d4`` (default budget, no proof) reaches the brute force's B1 peak at d3 = 1.59 d4 within
    the package's stated accuracy (0.0012 of rho_max); the previous release's polish stopped at 1.632 (eta 0.557,
    0.0103 below the peak's lower bound)."""
    from orthorobots.search.optimize import SearchOptions, optimize

    best = optimize("d3,d4", SearchOptions(), cache_path=None, jobs=1, certify=False).families[0]
    low, _ = _bounds("B1-q1.59")
    assert best.eta >= low - 0.0012, (best.design, best.eta, low)
    assert abs(best.design.d3 / best.design.d4 - 1.59) < 0.01, best.design


def test_the_brute_force_puts_b1_higher_at_1_59_than_at_the_optimizers_answer():
    """B1 at d3 = 1.59 d4 is above B1 at d3 = 1.632 d4 (the previous release's optimiser's answer), and
    every type-G design of both rays is below it: the B1 design G tends to from below is not the optimiser's."""
    best_low, _ = _bounds("B1-q1.59")
    assert _bounds("B1-q1.632")[1] < best_low
    assert all(_bounds(name)[1] < best_low for name in REFERENCE if name.startswith("G-"))
