import json

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings

from orthorobots import PRESETS, Design, InvalidParameter
from orthorobots.analysis import analyze
from orthorobots.certificate import certify
from orthorobots.kinematics import det_jacobian
from orthorobots.singular import singular_curves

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
def test_preset_certificates_pass(name):
    result = analyze(PRESETS[name], backend="closed-form")
    cert = certify(result, samples=61)
    assert cert.passed, cert.summary()
    assert 0 < result.rdw.edge < result.rho_max
    assert result.rdw.edge <= result.regular.edge + 1e-9 or result.method == "global"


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
    assert certify(result).passed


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


@settings(max_examples=250, suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(designs())
def test_certificates_pass_on_random_designs(design):
    assume(not design.always_singular)
    result = analyze(design, resolution=48, backend="closed-form")
    cert = certify(result, samples=25)
    assert cert.passed, (design, cert.summary())
