"""The geometry as data (orthorobots.analysis.geometry): from the exported JSON, each square touches the limits it
names and contains no curve it must avoid; the curves, regions and M0 agree with closed forms."""

from __future__ import annotations

import csv
import io
import json
import math

import numpy as np
import pytest

from orthorobots.analysis.geometry import CURVE_KINDS, FORMAT, section_geometry
from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.section import point_extremes
from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import PRESETS, Design

#: A touching point lies on its curve to round-off (it is a point of one of the curve's segments).
ON_CURVE = 1e-9
CASES = [(name, method, posture) for name in PRESETS for method, posture in
         (("global", "any"), ("paper", "any"), ("global", "fixed"))]


def _cheb(points, center) -> np.ndarray:
    points = np.asarray(points, dtype=float).reshape(-1, 2)
    return np.maximum(np.abs(points[:, 0] - center[0]), np.abs(points[:, 1] - center[1]))


def _distance_to_polylines(point, lines) -> float:
    """Euclidean distance from ``point`` to the segments (or single points) of the polylines."""
    p = np.asarray(point, dtype=float)
    best = math.inf
    for line in lines:
        line = np.asarray(line, dtype=float).reshape(-1, 2)
        if len(line) == 1:
            best = min(best, float(np.hypot(*(line[0] - p))))
            continue
        a, b = line[:-1], line[1:]
        ab = b - a
        t = np.clip(np.einsum("ij,ij->i", p - a, ab) / np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300), 0, 1)
        foot = a + t[:, None] * ab
        best = min(best, float(np.hypot(foot[:, 0] - p[0], foot[:, 1] - p[1]).min()))
    return best


def check_squares(data: dict) -> list[str]:
    """Every violation, in the exported geometry ``data``, of: each square names at least one limit; each limit's
    point lies on the obstacle it names and on the square's boundary within the stated touch tolerance; no vertex of
    an avoided curve lies inside the square (the paper's RDW, which tests scan points only, within that tolerance)."""
    rho_max = data["summary"]["rho_max"]
    tol = data["touch_tolerance"]
    obstacles = {**data["curves"], "isolated": [[p] for p in data["isolated_singular_points"]]}
    problems = []
    for name, sq in data["squares"].items():
        if sq["edge"] == 0:
            continue
        center, half = sq["center"], sq["half"]
        if not sq["limits"]:
            problems.append(f"{name}: no limit named")
        for limit in sq["limits"]:
            kind, point, gap = limit["kind"], limit["point"], limit["gap"]
            if kind == "axis":
                off = abs(point[0])
            elif kind == "regular":
                reg = data["squares"]["regular"]
                off = abs(_cheb(point, reg["center"])[0] - reg["half"])
            else:
                off = _distance_to_polylines(point, obstacles[kind])
            if off > ON_CURVE * rho_max:
                problems.append(f"{name}: touching point {point} is {off:.3g} from the {kind} it names")
            measured = _cheb(point, center)[0] - half if kind != "regular" else gap
            if abs(measured - gap) > ON_CURVE * rho_max or abs(gap) > tol:
                problems.append(f"{name}: {kind} gap {gap:.3g} (measured {measured:.3g}, tolerance {tol:.3g})")
        slack = tol if data["summary"]["method"] == "paper" and name == "rdw" else ON_CURVE * rho_max
        for kind in sq["avoids"]:
            if kind in ("axis", "regular"):
                continue
            pts = [p for line in obstacles[kind] for p in line]
            if pts and _cheb(pts, center).min() < half - slack:
                problems.append(f"{name}: a {kind} vertex lies inside the square "
                                f"(depth {half - _cheb(pts, center).min():.3g})")
    return problems


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    out = {}
    folder = tmp_path_factory.mktemp("geometry")
    for name, method, posture in CASES:
        analysis = analyze(PRESETS[name], backend="closed-form", method=method, posture=posture)
        path = section_geometry(analysis).export(folder / f"{name}-{method}-{posture}.json")
        out[name, method, posture] = (analysis, json.loads(path.read_text(encoding="utf-8")))
    return out


@pytest.mark.parametrize("case", CASES, ids=["-".join(c) for c in CASES])
def test_each_square_touches_the_limits_it_names(exported, case):
    analysis, data = exported[case]
    assert (data["format"], data["version"]) == FORMAT
    assert data["summary"]["eta"] == analysis.eta
    assert check_squares(data) == []
    regular = data["squares"]["regular"]
    assert set(regular["limited_by"]) <= {"boundary", "singular", "isolated", "axis"}
    assert data["squares"]["rdw"]["edge"] == analysis.rdw.edge and regular["edge"] == analysis.regular.edge


def test_the_check_fails_on_a_square_that_is_too_large(exported):
    _, data = exported["fig12-C", "global", "any"]
    grown = json.loads(json.dumps(data))
    for sq in grown["squares"].values():
        sq["half"] *= 1.02
        sq["edge"] *= 1.02
    problems = check_squares(grown)
    assert any("inside the square" in p for p in problems) and any("gap" in p for p in problems)
    moved = json.loads(json.dumps(data))
    moved["squares"]["rdw"]["limits"][0]["point"][1] += 0.05
    assert any("is " in p and "from the" in p for p in check_squares(moved))


def test_what_limits_the_fig12_squares(exported):
    """fig12-E: the regular square reaches the isolated singular point (4 sqrt 2, 0); every RDW is limited by the
    kmin curve (global method)."""
    _, data = exported["fig12-E", "global", "any"]
    np.testing.assert_allclose(data["isolated_singular_points"], [[4 * math.sqrt(2), 0.0]], atol=1e-9)
    assert "isolated" in data["squares"]["regular"]["limited_by"]
    for name in PRESETS:
        assert "kmin" in exported[name, "global", "any"][1]["squares"]["rdw"]["limited_by"]


def test_fig4_c_boundary_is_the_two_circles_and_the_lune_is_one_four_solution_region():
    analysis = analyze(PRESETS["fig4-C"], backend="closed-form", method="paper")
    geometry = section_geometry(analysis)
    pts = np.concatenate(geometry.curves["boundary"])
    radius = np.minimum(np.abs(np.hypot(pts[:, 0] - 1, pts[:, 1]) - 1.5), np.abs(np.hypot(pts[:, 0] + 1, pts[:, 1])
                                                                               - 1.5))
    assert radius.max() < 1e-9 and geometry.curves["singular"] == ()
    assert list(geometry.regions) == [4] and len(geometry.regions[4]) == 1
    ring = geometry.regions[4][0][0]
    area = 0.5 * abs(np.dot(ring[:-1, 0], ring[1:, 1]) - np.dot(ring[1:, 0], ring[:-1, 1]))
    # The lune by a fine midpoint rule: inside the circle (1, 0), outside the circle (-1, 0), rho >= 0.
    h = 1e-3
    rr, zz = np.meshgrid(np.arange(h / 2, 2.5, h), np.arange(-1.5 + h / 2, 1.5, h))
    lune = ((rr - 1) ** 2 + zz ** 2 <= 2.25) & ((rr + 1) ** 2 + zz ** 2 >= 2.25)
    assert area == pytest.approx(lune.sum() * h * h, rel=2e-3)
    np.testing.assert_allclose(geometry.m0, (1.5, 0.0), atol=1e-9)
    assert section_geometry(analyze(PRESETS["fig4-C"], backend="closed-form")).m0 is None  # global: no Step 1


def test_kmin_curve_lies_on_the_exact_level(exported):
    for name in ("fig12-G", "fig12-E"):
        analysis, data = exported[name, "global", "any"]
        pts = np.concatenate([np.asarray(line) for line in data["curves"]["kmin"]])
        unit = analysis.design.length_scale
        best = point_extremes(DHWorkspace(analysis.design, "closed-form").normalized(), pts[:, 0] / unit,
                              pts[:, 1] / unit)[0]
        error = np.abs(best - analysis.kmin)
        assert np.quantile(error, 0.99) < 1e-4 and error.max() < 1e-3, (name, np.sort(error)[-5:])


def test_interior_singular_curves_are_told_from_the_boundary():
    """A general design with a cusped interior curve: its vertices have solutions on both sides, the boundary's
    have none on one side; the regions are those of the section grid (2 and 4 solutions)."""
    design = Design(d2=1, d3=2, r2=1, d4=1.5)
    analysis = analyze(design, backend="closed-form")
    geometry = section_geometry(analysis)
    assert geometry.curves["singular"] and geometry.curves["boundary"]
    assert sorted(geometry.regions) == [2, 4]
    from orthorobots.robot.ik import section_ik

    step = 1e-3 * analysis.rho_max
    for kind, expect_zero in (("boundary", True), ("singular", False)):
        for line in geometry.curves[kind]:
            mid = line[len(line) // 2]
            t = line[min(len(line) // 2 + 1, len(line) - 1)] - line[max(len(line) // 2 - 1, 0)]
            n = np.array([-t[1], t[0]]) / np.hypot(*t)
            counts = section_ik(design, [mid[0] + step * n[0], mid[0] - step * n[0]],
                                [mid[1] + step * n[1], mid[1] - step * n[1]])[2]
            assert (0 in counts) == expect_zero, (kind, mid, counts)


def test_export_is_deterministic_and_writes_csv(tmp_path):
    analysis = analyze(PRESETS["fig12-H"], backend="closed-form")
    first, second = section_geometry(analysis), section_geometry(analyze(PRESETS["fig12-H"], backend="closed-form"))
    assert first.to_json() == second.to_json()
    path = first.export(tmp_path / "sub" / "h.csv")
    rows = list(csv.DictReader(io.StringIO(path.read_text(encoding="utf-8"))))
    for kind in CURVE_KINDS:
        vertices = sum(len(line) for line in first.curves[kind])
        assert sum(r["curve"] == kind for r in rows) == vertices
    assert float(rows[0]["rho"]) == first.curves["boundary"][0][0, 0]
    with pytest.raises(InvalidParameter, match="path"):
        first.export(tmp_path / "h.txt")


def test_lengths_are_in_the_designs_units():
    """Scaling every length by 1000 scales the curves and squares by 1000 and keeps eta."""
    small = section_geometry(analyze(PRESETS["fig12-C"], backend="closed-form")).to_dict()
    large = section_geometry(analyze(PRESETS["fig12-C"].scaled(1000.0), backend="closed-form")).to_dict()
    assert large["summary"]["eta"] == pytest.approx(small["summary"]["eta"], abs=1e-12)
    np.testing.assert_allclose(large["squares"]["rdw"]["center"], np.array(small["squares"]["rdw"]["center"]) * 1000,
                               rtol=1e-9)
    np.testing.assert_allclose(np.asarray(large["curves"]["boundary"][0]),
                               np.asarray(small["curves"]["boundary"][0]) * 1000, rtol=1e-9, atol=1e-6)


def test_cli_export_writes_the_same_geometry_and_refuses_other_suffixes_before_any_work(tmp_path, capsys,
                                                                                        monkeypatch):
    from orthorobots.cli import main

    out = tmp_path / "sub" / "section.json"
    args = ["analyze", "--preset", "fig4-C", "--resolution", "32", "--backend", "closed-form"]
    assert main([*args, "--export", str(out)]) == 0
    from orthorobots.analysis.options import AnalysisOptions

    options = AnalysisOptions(resolution=32, backend="closed-form", both_postures=True)
    expected = section_geometry(analyze(PRESETS["fig4-C"], options=options))
    assert json.loads(out.read_text()) == json.loads(expected.to_json())
    capsys.readouterr()

    import orthorobots.analysis.pipeline as pipeline

    monkeypatch.setattr(pipeline, "analyze", lambda *a, **k: pytest.fail("analysed before refusing --export"))
    assert main([*args, "--export", str(tmp_path / "section.txt")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--export" in err[0] and ".json, .csv" in err[0]
