import json
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from orthorobots import PRESETS, Design, InvalidParameter, InvariantError
from orthorobots.analysis.pipeline import AnalysisOptions, analyze, check_invariants
from orthorobots.analysis.singular import singular_curves
from orthorobots.analysis.squares import Square
from orthorobots.proof.certificate import quick_check
from orthorobots.robot.kinematics import det_jacobian

from .conftest import TYPE_DESIGNS, designs, type_design

JSON_KEYS = {"design", "family", "type", "kmin", "method", "rho_max", "regular", "rdw", "eta"}


def test_fig4_checks_from_the_paper():
    result = analyze(PRESETS["fig4-C"])
    assert result.rho_max == pytest.approx(2.5, abs=1e-9)
    assert result.m0 == pytest.approx((1.5, 0.0), abs=1e-3)
    # the lune spans rho in [0.5, 2.5] on z = 0, so no square is larger than 2 or reaches beyond
    r0, r1, _z0, _z1 = result.regular.bounds
    assert 0.5 - 1e-9 <= r0 and r1 <= 2.5 + 1e-9


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_quick_checks_pass(name):
    result = analyze(PRESETS[name], backend="closed-form")
    check = quick_check(result, samples=61)
    assert check.passed, check.summary()
    assert 0 < result.rdw.edge < result.regular.edge < result.rho_max


@pytest.mark.parametrize(("name", "analytic"), [
    ("fig4-C", (1 + np.sqrt(11)) / 2.5),  # the lune's largest inscribed square
    ("fig12-C", 4 * np.sqrt(2)),
    ("fig12-H", np.sqrt(34)),
])
def test_regular_edges_against_the_analytic_values(name, analytic):
    """Conservative (never larger) and within the stated tolerance of the exact edge."""
    result = analyze(PRESETS[name], backend="closed-form")
    assert analytic - 2 * result.tolerance <= result.regular.edge <= analytic
    assert analytic - result.regular.edge < 5e-4 * result.rho_max


@pytest.mark.parametrize("scale", [1e-150, 1e-60, 1e-3, 1e3, 1e60, 1e150])
def test_ratios_do_not_depend_on_the_unit(scale):
    reference = analyze(PRESETS["fig4-C"], backend="closed-form")
    result = analyze(PRESETS["fig4-C"].scaled(scale), backend="closed-form")
    assert result.eta == pytest.approx(reference.eta, abs=1e-9)
    assert result.regular_ratio == pytest.approx(reference.regular_ratio, abs=1e-9)
    assert result.rho_max == pytest.approx(2.5 * scale, rel=1e-12)
    np.testing.assert_allclose(result.rdw.center, np.asarray(reference.rdw.center) * scale, rtol=1e-9,
                               atol=1e-9 * result.rho_max)
    assert result.section.rho[-1] == pytest.approx(2.5 * scale, rel=1e-12)


def test_pinocchio_backend_at_extreme_scales():
    reference = analyze(PRESETS["fig12-H"], resolution=32)
    for scale in (1e-150, 1e150):
        assert analyze(PRESETS["fig12-H"].scaled(scale), resolution=32).eta == pytest.approx(reference.eta, abs=1e-9)


@pytest.mark.parametrize("values", [{"r2": 1e-320, "d4": 1.5e-320}, {"r2": 1e250, "d4": 1.5}, {"r2": 1e-13, "d4": 1}])
def test_lengths_that_cannot_be_computed_are_refused(values):
    with pytest.raises(InvalidParameter, match=r"^r2="):
        Design(**values)


def test_invariants_catch_impossible_results():
    result = analyze(PRESETS["fig4-C"], backend="closed-form")
    check_invariants(result)
    too_big = Square(center=result.regular.center, edge=1.01 * result.rho_max)
    with pytest.raises(InvariantError, match="regular edge"):
        check_invariants(replace(result, regular=too_big))
    outside = Square(center=(0.1, 0.0), edge=0.1)  # rho in [0.05, 0.15]: outside the lune [0.5, 2.5] on z = 0
    with pytest.raises(InvariantError, match="not reachable"):
        check_invariants(replace(result, rdw=outside))
    crossing = Square(center=(0.5, 0.0), edge=1.5)
    with pytest.raises(InvariantError, match="first axis"):
        check_invariants(replace(result, regular=crossing))


def test_options_are_checked_once():
    options = AnalysisOptions(kmin=0.3, resolution=np.int64(40))
    assert options.resolution == 40 and isinstance(options.resolution, int)
    for bad in ({"resolution": True}, {"kmin": True}, {"scan": 2.5}):
        with pytest.raises(InvalidParameter):
            AnalysisOptions(**bad)
    assert analyze(PRESETS["fig4-C"], options=AnalysisOptions(resolution=32)).resolution == 32


def test_options_and_a_conflicting_keyword_are_refused_naming_both():
    """Issue 18: ``analyze(design, kmin=0.5, options=AnalysisOptions())`` used to drop the explicit kmin (0.25)."""
    design = PRESETS["fig4-C"]
    with pytest.raises(InvalidParameter, match=r"^kmin=0\.5 .*options=.*kmin = 0\.25"):
        analyze(design, kmin=0.5, options=AnalysisOptions())
    with pytest.raises(InvalidParameter, match=r"^resolution=32 .*options="):
        analyze(design, resolution=32, options=AnalysisOptions(resolution=40))
    agreeing = analyze(design, kmin=0.5, resolution=32, options=AnalysisOptions(kmin=0.5, resolution=32))
    assert agreeing.kmin == 0.5 and agreeing.resolution == 32  # a keyword equal to the options' value is no conflict
    assert analyze(design, kmin=0.5, resolution=32).kmin == 0.5
    with pytest.raises(InvalidParameter, match=r"^options="):
        analyze(design, options={"kmin": 0.5})


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_backends_agree(name):
    """Jacobians agree to 1e-10; the searches may then break ties differently, within their tolerance."""
    a = analyze(PRESETS[name], backend="pinocchio")
    b = analyze(PRESETS[name], backend="closed-form")
    np.testing.assert_allclose(a.section.kinv, b.section.kinv, atol=1e-10)
    assert a.eta == pytest.approx(b.eta, abs=2e-4)
    assert a.regular.edge == pytest.approx(b.regular.edge, abs=1e-9 * a.rho_max)


def test_results_are_deterministic():
    design = Design(d2=0.3, d3=1.2, r2=0.5, r3=0.4, d4=1.6)
    first, second = analyze(design, backend="closed-form"), analyze(design, backend="closed-form")
    assert first.to_dict() == second.to_dict()


def test_json_has_the_promised_keys():
    d = analyze(PRESETS["fig12-H"], backend="closed-form").to_dict()
    assert JSON_KEYS <= set(d)
    assert set(d["design"]) == {"d2", "d3", "r2", "r3", "d4"}
    assert set(d["regular"]) >= {"edge", "center"} and len(d["rdw"]["center"]) == 2
    assert d["eta"] == pytest.approx(d["rdw"]["edge"] / d["rho_max"])
    json.dumps(d)


def test_empty_rdw_is_zero_not_an_error():
    result = analyze(PRESETS["fig4-C"], kmin=0.99, backend="closed-form")
    assert result.rdw.edge == 0 and result.eta == 0
    assert result.to_dict()["rdw"]["center"] is None
    check = quick_check(result)
    assert check.passed and "rdw_kinv_above_kmin" not in check.checks and check.details["rdw_empty"] == 1


def test_always_singular_design_has_empty_squares():
    result = analyze(Design(r3=0.5, d4=1.0), backend="closed-form")
    assert result.eta == 0 and result.regular.edge == 0
    json.dumps(result.to_dict(), allow_nan=False)  # strict JSON, no NaN


@pytest.mark.parametrize(("option", "value"), [("kmin", 0.0), ("kmin", 1.0), ("method", "fast"),
                                               ("resolution", 8), ("backend", "mujoco")])
def test_bad_options_name_the_parameter(option, value):
    with pytest.raises(InvalidParameter, match=rf"^{option}="):
        analyze(PRESETS["fig4-C"], **{option: value})


@pytest.mark.parametrize("kind", sorted(TYPE_DESIGNS))
def test_kinv_same_over_solutions_for_b1_c_e_only(kind):
    """The paper says every IK solution has the same k^-1 for the five types; it holds for B1, C, E, not G, H."""
    rng = np.random.default_rng(21)
    spreads = [analyze(type_design(kind, rng), resolution=32, backend="closed-form").kinv_spread for _ in range(4)]
    if kind in {"B1", "C", "E"}:
        assert max(spreads) < 1e-8
    else:
        assert max(spreads) > 1e-3


def test_singular_points_are_singular_and_dense():
    for design in PRESETS.values():
        curves = singular_curves(design, spacing=1e-3 * design.length_scale)
        scale = design.d4 * design.length_scale ** 2
        assert np.abs(det_jacobian(design, curves.theta2, curves.theta3)).max() < 1e-10 * scale
        assert curves.spacing <= 1e-3 * design.length_scale


def test_fig4_singular_curves_are_the_two_circles():
    curves = singular_curves(PRESETS["fig4-C"], spacing=1e-3)
    rho, z = curves.rho, curves.z
    on_circle = np.minimum(np.abs(np.hypot(rho - 1, z) - 1.5), np.abs(np.hypot(rho + 1, z) - 1.5))
    assert on_circle.max() < 1e-9


def test_paper_and_global_methods_are_close_and_reported():
    g = analyze(PRESETS["fig12-C"], method="global", backend="closed-form")
    p = analyze(PRESETS["fig12-C"], method="paper", backend="closed-form")
    assert p.regular.edge == pytest.approx(g.regular.edge, rel=0.01)
    assert abs(p.eta - g.eta) < 0.02
    assert p.regular.contains(p.rdw, tol=1e-9)  # the paper's RDW lies in its regular square


@pytest.mark.slow
@settings(max_examples=250, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(designs())
def test_quick_checks_pass_on_random_designs(design):
    assume(not design.always_singular)
    result = analyze(design, resolution=48, backend="closed-form")
    check = quick_check(result, samples=25)
    if result.regular.edge == 0:  # nothing to check: not a pass (e.g. a regular square thinner than the grid)
        assert not check.passed and not check.checks
        return
    assert check.passed, (design, check.summary())


@settings(max_examples=20)
@given(designs(zero_probability=0.0))
def test_step1_segment_against_the_solution_counts_on_the_axis(design):
    """Step 1 on general designs: [A, B] is reachable, the IK count is constant inside it, and the count changes
    (or a traced singular curve crosses z = 0) at both ends, unless an end is rho = 0 or rho_max."""
    from orthorobots.analysis.rdw import z_axis_segment
    from orthorobots.robot.ik import section_ik

    result = analyze(design, resolution=48, backend="closed-form")
    a, b = z_axis_segment(result.section, result.singular)
    assert np.isfinite(a) and 0 <= a < b <= result.rho_max
    assert result.m0[0] == pytest.approx((a + b) / 2)
    eps = 1e-7 * result.rho_max
    inside = np.linspace(a + eps, b - eps, 2001)
    _, _, count = section_ik(design, inside, np.zeros_like(inside))
    assert count.min() == count.max() > 0
    for end, outward in ((a, -1), (b, +1)):
        if end in (0.0, result.rho_max):
            continue
        _, _, beyond = section_ik(design, [end + outward * 1e-5 * result.rho_max], [0.0])
        near_curve = np.min(np.hypot(result.singular.rho - end, result.singular.z)) <= 2 * result.singular.spacing
        assert beyond[0] != count[0] or near_curve


def test_the_default_backend_of_a_design_is_the_closed_form_in_python_and_on_the_command_line():
    """Issue 19: a script calling analyze() in a loop gets the fast backend; the command line has the same default,
    and Pinocchio stays available by name (test_backends_agree holds the two together)."""
    from orthorobots.cli import build_parser
    from orthorobots.robot.kinematics import DEFAULT_BACKEND

    assert DEFAULT_BACKEND == "closed-form" == AnalysisOptions().backend
    assert analyze(PRESETS["fig4-C"], resolution=16).backend == DEFAULT_BACKEND
    for command in ("analyze", "certify", "show"):
        args = build_parser().parse_args([command, "--preset", "fig4-C"])
        assert args.backend == DEFAULT_BACKEND, command
    assert analyze(PRESETS["fig4-C"], resolution=16, backend="pinocchio").backend == "pinocchio"


@pytest.mark.parametrize("name", list(PRESETS))
def test_the_level_curve_is_contourpys(name):
    """kinv_level_curve builds contourpy's generator itself when the field has nothing to mask (faster): the same
    polylines, point for point, as contourpy.contour_generator's, on fields with and without NaN."""
    import contourpy

    from orthorobots.analysis.rdw import kinv_level_curve
    from orthorobots.analysis.section import half_section
    from orthorobots.analysis.workspace import DHWorkspace

    section = half_section(DHWorkspace(PRESETS[name], "closed-form"), 40)
    holed = np.where(section.count > 2, section.kinv, np.nan)
    for field in (section.kinv, holed):
        for kmin in (0.1, 0.25, 0.6):
            got = kinv_level_curve(section, kmin, field)
            want = contourpy.contour_generator(x=section.rho, y=section.z, z=field,
                                               line_type=contourpy.LineType.Separate).lines(kmin)
            assert len(got) == len(want) and all(np.array_equal(a, b) for a, b in zip(got, want, strict=True))
