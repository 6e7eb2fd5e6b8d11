"""Our numbers against an independent brute-force computation (``scripts/crosscheck_reference.py``).

The reference rasterises a 2000 x 2000 joint grid forward into a (rho, z) grid of step rho_max / 400, Newton-projects
every sample onto its cell centre, takes the largest k^-1 per cell, traces the singular set by marching squares in
joint space, and finds the largest squares by a continuous Chebyshev search; its squares were re-checked by a
multi-seed numeric IK. It shares no code with orthorobots. Its values are in ``reference_crosscheck.json``.
"""

import json
from pathlib import Path

import pytest

from orthorobots import Design
from orthorobots.analysis.pipeline import analyze

REFERENCE = json.loads((Path(__file__).with_name("reference_crosscheck.json")).read_text())["designs"]


@pytest.mark.parametrize("name", sorted(REFERENCE))
def test_against_the_independent_reference(name):
    ref = REFERENCE[name]
    result = analyze(Design(**ref["design"]), kmin=0.25, backend="closed-form")
    assert result.rho_max == pytest.approx(ref["rho_max"], rel=1e-6)
    # ours are conservative (certified), so at most the reference plus its error bar, and close below it
    assert ref["eta"] - 0.002 <= result.eta <= ref["eta"] + ref["eta_err"]
    edge_tol = 1e-3 * ref["rho_max"]
    assert ref["regular_edge"] - edge_tol <= result.regular.edge <= ref["regular_edge"] + ref["regular_edge_err"]
