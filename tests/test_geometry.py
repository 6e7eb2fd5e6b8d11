"""The geometry as data (orthorobots.analysis.geometry), the one owner of what limits each square: from the exported
JSON, each square touches the limits it names and contains no curve it must avoid; the touching points agree with
closed forms and exact evaluations; the curves, regions and M0 agree with closed forms."""

from __future__ import annotations

import csv
import dataclasses
import io
import json
import math

import numpy as np
import pytest

from orthorobots.analysis.geometry import CURVE_KINDS, FORMAT, section_geometry
from orthorobots.analysis.options import AnalysisOptions
from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.section import point_extremes
from orthorobots.analysis.squares import Square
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
    problems = []
    for name, sq in data["squares"].items():
        # rdw_other avoids the level curve of its own rule, exported as kmin_other
        level = data["curves"]["kmin_other" if name == "rdw_other" else "kmin"]
        obstacles = {**data["curves"], "kmin": level, "isolated": [[p] for p in data["isolated_singular_points"]]}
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


# -- what limits each square, against closed forms and exact evaluations --------------------------------------------
@pytest.fixture(scope="module")
def fig4():
    return analyze(PRESETS["fig4-C"], resolution=64, backend="closed-form")


def _points(square, kind=None) -> np.ndarray:
    return np.array([t.point for t in square.limits if kind is None or t.kind == kind]).reshape(-1, 2)


def test_fig4_regular_square_touches_the_two_circles_of_the_lune(fig4):
    """Fig. 4's section is the lune inside the circle (1, 0), r = 1.5 and outside the circle (-1, 0), r = 1.5: the
    regular square touches the inner circle at (0.5, 0) and the outer one at its two right corners, once each."""
    geometry = section_geometry(fig4)
    regular = geometry.squares["regular"]
    assert regular.limited_by == ["boundary"] and regular.rule is None
    points = _points(regular)
    assert len(points) == 3
    outer = np.abs(np.hypot(points[:, 0] - 1, points[:, 1]) - 1.5)
    inner = np.abs(np.hypot(points[:, 0] + 1, points[:, 1]) - 1.5)
    # on the exact circles: within the sagitta of a chord of rho_max / 400 (3.3e-6) between vertices on them
    assert np.minimum(outer, inner).max() <= 1e-5
    np.testing.assert_allclose(points[np.argmin(points[:, 0])], [0.5, 0.0], atol=geometry.touch_tolerance)
    for t in regular.limits:
        assert _cheb(t.point, regular.center)[0] == pytest.approx(regular.half + t.gap, abs=1e-12)
        assert abs(t.gap) <= geometry.touch_tolerance


def test_rdw_touching_points_lie_on_the_exact_level_curve_on_both_sides(fig4):
    rdw = section_geometry(fig4).squares["rdw"]
    assert rdw.limited_by == ["kmin"] and rdw.rule == "any"
    points = _points(rdw)
    best = point_extremes(DHWorkspace(fig4.design, "closed-form"), points[:, 0], points[:, 1])[0]
    np.testing.assert_allclose(best, fig4.kmin, atol=2e-3)  # on a chord between two vertices on the exact level
    # both sides are limited: the square cannot grow by moving (a square touching one side only could)
    assert points[:, 0].min() < rdw.center[0] < points[:, 0].max()
    assert rdw.nearest["boundary"].gap > 0.05 * fig4.rho_max and rdw.nearest["axis"].gap > 0.05 * fig4.rho_max


def test_a_smaller_square_touches_nothing(fig4):
    """The touches are measured, not assumed: shrink both squares by 10 % and nothing is touched any more."""
    shrunk = dataclasses.replace(fig4, regular=Square(fig4.regular.center, 0.9 * fig4.regular.edge),
                                 rdw=Square(fig4.rdw.center, 0.9 * fig4.rdw.edge))
    geometry = section_geometry(shrunk)
    for name in ("regular", "rdw"):
        square = geometry.squares[name]
        assert square.limits == () and min(t.gap for t in square.nearest.values()) > 0.04 * fig4.rdw.edge


def test_fig12_e_regular_square_is_limited_by_its_isolated_singular_point():
    geometry = section_geometry(analyze(PRESETS["fig12-E"], resolution=48, backend="closed-form"))
    regular = geometry.squares["regular"]
    assert regular.limited_by == ["boundary", "isolated"]
    (point,) = _points(regular, "isolated")
    np.testing.assert_allclose(point, [4 * math.sqrt(2), 0.0], atol=1e-9)
    assert point[0] == pytest.approx(regular.bounds[1], abs=geometry.touch_tolerance)  # on its right edge


def test_fixed_posture_rdw_is_limited_by_its_branch_level_and_the_other_by_the_papers():
    from orthorobots.analysis.posture import branch_score

    a = analyze(Design(r2=2.5, r3=1, d4=1.8), options=AnalysisOptions(posture="fixed", both_postures=True,
                                                                      resolution=48, backend="closed-form"))
    geometry = section_geometry(a)
    rdw, other = geometry.squares["rdw"], geometry.squares["rdw_other"]
    assert (rdw.rule, other.rule) == ("fixed", "any")
    assert rdw.limited_by == ["kmin"] and other.limited_by == ["kmin"]
    assert (rdw.edge, rdw.center) == (a.rdw.edge, a.rdw.center) and other.edge == a.rdw_other.edge
    ws = DHWorkspace(a.design, "closed-form")
    branch = branch_score(ws.normalized(), a.aspects, a.branch["aspect"])
    unit = a.design.length_scale
    mine = _points(rdw)
    np.testing.assert_allclose(branch(mine[:, 0] / unit, mine[:, 1] / unit), a.kmin, atol=2e-3)
    paper = _points(other)
    np.testing.assert_allclose(point_extremes(ws, paper[:, 0], paper[:, 1])[0], a.kmin, atol=2e-3)
    # the paper's rule takes the best solution: at the branch's touches it is at least the branch's k^-1
    assert (point_extremes(ws, mine[:, 0], mine[:, 1])[0] >= branch(mine[:, 0] / unit, mine[:, 1] / unit)
            - 1e-12).all()
    # the branch's singular curves are told from the others' (flags per polyline), and the flags are exported
    flags = geometry.of_branch
    assert len(flags["boundary"]) == len(geometry.curves["boundary"]) and any(flags["boundary"])
    data = json.loads(geometry.to_json())
    assert data["of_branch"]["boundary"] == list(flags["boundary"]) and data["curves"]["kmin_other"]
    assert check_squares(data) == []


def test_paper_method_reports_the_crossing_of_the_level_curve():
    """The paper's Steps 4-5 test scan points only: its RDW of Fig. 6 crosses k^-1 = kmin (a negative gap), and it
    stays in the regular square, which it does not touch."""
    geometry = section_geometry(analyze(PRESETS["fig4-C"], method="paper", resolution=48, backend="closed-form"))
    rdw = geometry.squares["rdw"]
    assert "regular" in rdw.avoids and rdw.limited_by == ["kmin"] and rdw.nearest["regular"].gap > 0
    assert min(t.gap for t in rdw.limits) < -geometry.touch_tolerance / 8


# -- the figures draw what the export says --------------------------------------------------------------------------
FIGURE_CASES = [(name, "global", "any") for name in PRESETS] + [("fig12-E", "paper", "any"),
                                                                 ("fig12-H", "global", "fixed")]
#: How the legend names each kind of limit (orthorobots.figures._layers.contact_label).
NAMED = {"boundary": "the workspace boundary", "singular": "a singular curve inside the workspace",
         "isolated": "an isolated singular point", "kmin": "k⁻¹ = 0.25", "axis": "the axis ρ = 0",
         "regular": "the regular square"}


def _drawn_line(ax, gid) -> np.ndarray:
    (line,) = [line for line in ax.lines if line.get_gid() == gid]
    xy = np.column_stack([line.get_xdata(), line.get_ydata()])
    return xy[np.isfinite(xy[:, 0])]


@pytest.mark.parametrize("case", FIGURE_CASES, ids=["-".join(c) for c in FIGURE_CASES])
def test_the_figure_marks_the_limits_the_exported_geometry_names(case, tmp_path):
    """``analyze --plot`` and ``analyze --export`` of one analysis: every touching point the figure marks, with the
    kind its legend names, is a limit of the exported geometry and every exported limit is marked; the drawn
    boundary and kmin curve are the exported polylines; and, from the export alone, each square touches what it
    names (:func:`check_squares`). fig12-E's regular square is limited by its isolated singular point."""
    from orthorobots.figures.section import plot_section

    name, method, posture = case
    options = AnalysisOptions(backend="closed-form", method=method, posture=posture,
                              both_postures=method == "global")
    analysis = analyze(PRESETS[name], options=options)
    data = json.loads(section_geometry(analysis).export(tmp_path / "section.json").read_text(encoding="utf-8"))
    assert check_squares(data) == []
    ax = plot_section(analysis).axes[0]  # computes its own geometry, as analyze --plot does
    legend = [t.get_text() for t in ax.get_legend().get_texts()]
    drawn = {}
    for line in ax.lines:
        gid = line.get_gid() or ""
        if gid.startswith("contact-"):
            _, square, kind = gid.split("-", 2)
            drawn[square, kind] = np.column_stack([line.get_xdata(), line.get_ydata()])
    exported = {}
    for square in ("regular", "rdw"):
        for limit in data["squares"][square]["limits"]:
            exported.setdefault((square, limit["kind"]), []).append(limit["point"])
    assert set(drawn) == set(exported) and exported
    for (square, kind), points in exported.items():
        np.testing.assert_allclose(drawn[square, kind], points, rtol=1e-12, atol=1e-9)
        who = "regular square" if square == "regular" else "RDW"
        assert any(text.startswith(f"{who} touches {NAMED[kind]}") or text.startswith(f"{who} crosses {NAMED[kind]}")
                   for text in legend), (square, kind, legend)
    for kind, gid in (("boundary", "curve-boundary"), ("kmin", "kmin-curve")):
        lines = data["curves"][kind]
        if data["of_branch"] is not None and kind == "boundary":  # the branch's, drawn in full colour
            lines = [line for line, own in zip(lines, data["of_branch"][kind], strict=True) if own]
        np.testing.assert_allclose(_drawn_line(ax, gid), np.concatenate([np.asarray(x) for x in lines]),
                                   rtol=1e-12, atol=1e-9)
    if name == "fig12-E" and method == "global":
        assert ("regular", "isolated") in drawn
