"""What limits each square (orthorobots.analysis.limits), checked against the geometry and exact evaluations."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from orthorobots import preset
from orthorobots.analysis.limits import KINDS, SIDES, branch_kinv, square_limits
from orthorobots.analysis.pipeline import AnalysisOptions, analyze
from orthorobots.analysis.section import point_extremes
from orthorobots.analysis.squares import Square
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.robot.design import Design


@pytest.fixture(scope="module")
def fig4():
    return analyze(preset("fig4-C"), resolution=64, backend="closed-form")


@pytest.fixture(scope="module")
def fixed():
    return analyze(Design(r2=2.5, r3=1, d4=1.8), options=AnalysisOptions(posture="fixed", both_postures=True,
                                                                         resolution=48, backend="closed-form"))


def chebyshev(point, square) -> float:
    return float(np.abs(np.subtract(point, square.center)).max())


def test_fig4_regular_square_touches_the_two_circles_of_the_lune(fig4):
    """Fig. 4's section is the lune inside the circle (1, 0), r = 1.5 and outside the circle (-1, 0), r = 1.5: the
    regular square touches the inner circle at (0.5, 0) and the outer one at its two right corners."""
    limits = square_limits(fig4)
    regular = limits["regular"]
    assert regular["limits"] == ["boundary"] and regular["rule"] is None
    tol = fig4.tolerance
    points = np.array([c["point"] for c in regular["contacts"]])
    assert len(points) == 3
    outer = np.abs(np.hypot(points[:, 0] - 1, points[:, 1]) - 1.5)
    inner = np.abs(np.hypot(points[:, 0] + 1, points[:, 1]) - 1.5)
    assert np.minimum(outer, inner).max() <= tol
    np.testing.assert_allclose(points[np.argmin(points[:, 0])], [0.5, 0.0], atol=tol)
    for c in regular["contacts"]:
        assert chebyshev(c["point"], fig4.regular) == pytest.approx(fig4.regular.half + c["gap"], abs=1e-12)
        assert 0 <= c["gap"] <= tol
    json.dumps(limits)  # plain data


def test_rdw_contacts_lie_on_the_level_curve_by_exact_evaluation(fig4):
    rdw = square_limits(fig4)["rdw"]
    assert rdw["limits"] == ["kmin"] and rdw["rule"] == "any" and rdw["contacts"]
    ws = DHWorkspace(fig4.design, "closed-form")
    points = np.array([c["point"] for c in rdw["contacts"]])
    best = point_extremes(ws, points[:, 0], points[:, 1])[0]
    np.testing.assert_allclose(best, fig4.kmin, atol=1e-5)  # bisected to a thousandth of the tolerance
    for c in rdw["contacts"]:
        assert 0 <= c["gap"] <= fig4.tolerance and c["side"] in SIDES
    # both sides of the square are limited: it cannot grow by moving (a square touching one side only could)
    assert {"left", "right"} <= {c["side"] for c in rdw["contacts"]}
    assert rdw["gaps"]["singular"] > 0.05 * fig4.rho_max and rdw["gaps"]["axis"] > 0.05 * fig4.rho_max


def test_a_smaller_square_touches_nothing(fig4):
    """The contacts are measured, not assumed: shrink both squares by 10 % and nothing is touched any more."""
    shrunk = dataclasses.replace(fig4, regular=Square(fig4.regular.center, 0.9 * fig4.regular.edge),
                                 rdw=Square(fig4.rdw.center, 0.9 * fig4.rdw.edge))
    limits = square_limits(shrunk)
    for name in ("regular", "rdw"):
        assert limits[name]["limits"] == [] and limits[name]["contacts"] == []
        assert min(limits[name]["gaps"].values()) > 0.04 * fig4.rdw.edge


def test_fig12_e_regular_square_is_limited_by_its_isolated_singular_point():
    a = analyze(preset("fig12-E"), resolution=48, backend="closed-form")
    regular = square_limits(a)["regular"]
    assert regular["limits"] == ["boundary", "singular"]
    inner = [c for c in regular["contacts"] if c["kind"] == "singular"]
    assert len(inner) == 1 and inner[0]["side"] == "right"
    np.testing.assert_allclose(inner[0]["point"], [4 * np.sqrt(2), 0.0], atol=1e-9)


def test_fixed_posture_rdw_is_limited_by_its_branch_level_curve(fixed):
    limits = square_limits(fixed)
    assert limits["rdw"]["rule"] == "fixed" and limits["rdw_other"]["rule"] == "any"
    branch = branch_kinv(fixed)
    ws = DHWorkspace(fixed.design, "closed-form")
    for name, square in (("rdw", fixed.rdw), ("rdw_other", fixed.rdw_other)):
        entry = limits[name]
        assert entry["limits"] == ["kmin"], entry
        assert entry["edge"] == square.edge and entry["center"] == list(square.center)
    points = np.array([c["point"] for c in limits["rdw"]["contacts"]])
    np.testing.assert_allclose(branch(points[:, 0], points[:, 1]), fixed.kmin, atol=1e-5)
    # the paper's rule takes the best solution: at the branch's contacts it is at least the branch's k^-1
    assert (point_extremes(ws, points[:, 0], points[:, 1])[0] >= branch(points[:, 0], points[:, 1]) - 1e-12).all()
    # and the branch's field is the one of the branch the analysis reports (its det J sign at the RDW centre)
    c = np.array([fixed.rdw.center])
    assert branch(c[:, 0], c[:, 1])[0] == pytest.approx(fixed.branch["kinv"], abs=1e-6)


def test_paper_method_reports_the_crossing_of_the_level_curve():
    """The paper's Steps 4-5 test scan points only: its RDW of Fig. 6 crosses k^-1 = kmin (a negative gap)."""
    a = analyze(preset("fig4-C"), method="paper", resolution=48, backend="closed-form")
    rdw = square_limits(a)["rdw"]
    assert "regular" in rdw["gaps"] and rdw["limits"] == ["kmin"]
    assert min(c["gap"] for c in rdw["contacts"]) < 0
    assert set(KINDS) >= {c["kind"] for c in rdw["contacts"]}
