"""eta at the default resolution against a 4x finer grid: converged to +-0.003 (the issue's requirement)."""

import pytest

from orthorobots import PRESETS, Design
from orthorobots.analysis.pipeline import DEFAULT_RESOLUTION, analyze

CASES = {**PRESETS, "general": Design(d2=0.6, d3=1.4, r2=0.5, r3=0.3, d4=1.7)}


@pytest.mark.parametrize("name", sorted(CASES))
def test_eta_is_converged_at_the_default_resolution(name):
    coarse = analyze(CASES[name], resolution=DEFAULT_RESOLUTION, backend="closed-form")
    fine = analyze(CASES[name], resolution=4 * DEFAULT_RESOLUTION, backend="closed-form")
    assert coarse.eta == pytest.approx(fine.eta, abs=0.003)
    assert coarse.regular_ratio == pytest.approx(fine.regular_ratio, abs=0.003)
