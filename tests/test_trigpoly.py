"""The closed-form quartic of trig_roots against the companion-matrix reference, and its checks."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots.analysis.workspace import DHWorkspace
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot import trigpoly
from orthorobots.robot.ik import theta3_polynomial
from orthorobots.robot.trigpoly import trig_eval, trig_roots

from .conftest import designs


def _same_roots(a, b, tol):
    """Both root sets have the same number of roots per row and every root of one is within ``tol`` (on the circle:
    a root at pi may be written -pi) of a root of the other."""
    assert np.array_equal(np.isfinite(a).sum(axis=1), np.isfinite(b).sum(axis=1))
    for x, y in ((a, b), (b, a)):
        gap = np.abs(np.angle(np.exp(1j * (x[:, :, None] - y[:, None, :]))))  # (n, 4, 4), NaN where a slot is empty
        nearest = np.nanmin(np.where(np.isfinite(gap), gap, np.inf), axis=2)
        assert nearest[np.isfinite(x)].max(initial=0.0) < tol


@settings(max_examples=40)
@given(designs())
def test_closed_form_equals_the_companion_route_on_ik_polynomials(design):
    """The theta3 polynomials of 3000 random section points of random designs: same roots to 1e-9 rad."""
    unit = DHWorkspace(design, "closed-form").normalized().design
    rng = np.random.default_rng(31)
    rho, z = rng.uniform(0, 1, 3000), rng.uniform(-1, 1, 3000)
    coeffs = theta3_polynomial(unit, rho, z)
    fast, _ = trig_roots(coeffs)
    reference, _ = trig_roots(coeffs, method="companion")
    _same_roots(fast, reference, 1e-9)


@settings(max_examples=60)
@given(st.lists(st.floats(-1, 1), min_size=5, max_size=5))
def test_closed_form_equals_the_companion_route_on_random_polynomials(c):
    coeffs = np.array([c] * 32)  # a batch: fewer than trigpoly.SMALL rows take the companion route anyway
    fast, _ = trig_roots(coeffs)
    reference, _ = trig_roots(coeffs, method="companion")
    _same_roots(fast, reference, 1e-7)


def test_double_roots_are_found():
    """(cos t - cos 1)^2 (1 + 0.5 sin t) style tangencies: f = (cos t - c)^2 has double roots at +-acos(c)."""
    c = 0.3
    # (cos t - c)^2 = cos^2 t - 2 c cos t + c^2 = 1/2 + c^2 - 2 c cos t + cos(2t) / 2
    coeffs = np.array([[0.5 + c * c, -2 * c, 0.0, 0.5, 0.0]])
    roots, _ = trig_roots(coeffs)
    found = np.sort(roots[np.isfinite(roots)])
    assert len(found) >= 2
    assert np.allclose(np.unique(np.round(found, 6)), [-np.arccos(c), np.arccos(c)], atol=1e-6)


def test_every_root_is_a_root():
    rng = np.random.default_rng(32)
    coeffs = rng.normal(size=(5000, 5))
    roots, _ = trig_roots(coeffs)
    unit = coeffs / np.abs(coeffs).max(axis=1, keepdims=True)
    assert np.nanmax(np.abs(trig_eval(unit, roots))) < 1e-12


def test_a_wrong_closed_form_is_caught_and_solved_again(monkeypatch):
    """Corrupt the resolvent cubic: the checks must flag every row, and the fallback must give the right roots."""
    rng = np.random.default_rng(33)
    coeffs = rng.normal(size=(500, 5))
    unit = coeffs / np.abs(coeffs).max(axis=1, keepdims=True)
    bad = trigpoly._closed_form_roots(unit)[1]
    assert not bad.any()
    reference, _ = trig_roots(coeffs, method="companion")
    original = trigpoly._largest_cubic_root
    monkeypatch.setattr(trigpoly, "_largest_cubic_root", lambda a, b, c: original(a, b, c) * 1.001 + 1e-3)
    bad = trigpoly._closed_form_roots(unit)[1]
    assert bad.all()
    fixed, _ = trig_roots(coeffs)
    _same_roots(fixed, reference, 1e-9)


def test_unknown_method_is_refused():
    with pytest.raises(InvalidParameter, match=r"method='eig' is not allowed: one of closed-form, companion"):
        trig_roots([[1.0, 0, 0, 0, 0]], method="eig")


def test_the_newton_steps_cos_and_sin_are_exact_to_round_off():
    """turned_cos_sin (angle addition with Taylor cos/sin of the step) equals np.cos / np.sin of t - delta for every
    step |delta| <= NEWTON_STEP, to 4 units of round-off of 1 (the Taylor remainders are below 1.4e-21)."""
    rng = np.random.default_rng(34)
    t = rng.uniform(-np.pi, np.pi, 20000)
    delta = np.concatenate([rng.uniform(-1, 1, 19990), [-1, 1, 0, 1e-300, -1e-12, 1e-9, 0.5, -0.5, 0.999, -0.25]])
    delta *= trigpoly.NEWTON_STEP
    c, s = trigpoly.turned_cos_sin(np.cos(t), np.sin(t), delta)
    assert np.abs(c - np.cos(t - delta)).max() <= 4 * np.spacing(1.0)
    assert np.abs(s - np.sin(t - delta)).max() <= 4 * np.spacing(1.0)
    # the Taylor parts alone: cos and sin of the step itself
    c0, s0 = trigpoly.turned_cos_sin(1.0, 0.0, -delta)
    assert np.abs(c0 - np.cos(delta)).max() <= np.spacing(1.0)
    assert np.all(np.abs(s0 - np.sin(delta)) <= 2 * np.spacing(np.abs(delta)))


@settings(max_examples=30)
@given(designs())
def test_the_carried_cos_and_sin_are_those_of_the_returned_roots(design):
    """The cos and sin that trig_roots' closed form carries (from x, then through Newton's step, the wrap and the
    sort) are np.cos / np.sin of the returned roots to a few ulp of pi (the angles' own rounding), NaN where a
    root is; every general row of these IK polynomials is solved by the closed form."""
    unit = DHWorkspace(design, "closed-form").normalized().design
    rng = np.random.default_rng(35)
    coeffs = theta3_polynomial(unit, rng.uniform(0, 1, 2000), rng.uniform(-1, 1, 2000))
    roots, _, c, s = trigpoly._roots_cos_sin(coeffs)
    assert np.array_equal(roots, trig_roots(coeffs)[0], equal_nan=True)
    assert np.array_equal(np.isnan(c), np.isnan(roots)) and np.array_equal(np.isnan(s), np.isnan(roots))
    tol = 4 * np.spacing(np.pi)
    assert np.nanmax(np.abs(c - np.cos(roots)), initial=0.0) <= tol
    assert np.nanmax(np.abs(s - np.sin(roots)), initial=0.0) <= tol


def test_half_angle_cos_sin_on_the_whole_line():
    """cos and sin of phi + 2 atan(x) for x from 0 to +-inf (no overflow) equal np.cos / np.sin to round-off."""
    rng = np.random.default_rng(36)
    x = np.concatenate([rng.normal(size=5000), 10.0 ** rng.uniform(-300, 300, 2000) * rng.choice([-1, 1], 2000),
                        [0.0, -0.0, 1.0, -1.0, np.inf, -np.inf, 1e200, -1e200]])
    phi = rng.uniform(-np.pi, np.pi, x.shape)
    c, s = trigpoly.half_angle_cos_sin(x, np.cos(phi), np.sin(phi))
    t = phi + 2.0 * np.arctan(x)
    assert np.abs(c - np.cos(t)).max() <= 4 * np.spacing(2 * np.pi)
    assert np.abs(s - np.sin(t)).max() <= 4 * np.spacing(2 * np.pi)
    assert np.isnan(trigpoly.half_angle_cos_sin(np.array([np.nan]), 1.0, 0.0)[0]).all()


def _trisection_grid():
    """y on [-1, 1] densely, and the floats next to -1 and 1 (where the cubic in c has a double and a simple root)."""
    tiny = np.logspace(-16, -1, 3000)
    return np.concatenate([np.linspace(-1.0, 1.0, 200001), -1.0 + np.arange(1, 3000) * 2.0 ** -53 * 2,
                           -1.0 + tiny, 1.0 - tiny, 1.0 - np.arange(1, 3000) * 2.0 ** -53, [-1.0, 1.0]])


def test_cos_third_arccos_is_cos_of_a_third_of_arccos_to_a_few_ulp():
    """Within 4 units of round-off of ``np.cos(np.arccos(y) / 3)`` on the whole of [-1, 1], including y = -1 and the
    floats next to it: no conditioning loss there, because the Halley step solves for ``f = (c - 1/2) / sqrt(1 + y)``
    (well conditioned) and ``1 + y`` is exact for ``y <= -1/2``.  Against the exact value (long double, where it is
    wider than double) both are within 2 units; out-of-range y is clipped, NaN stays NaN."""
    y = _trisection_grid()
    got, reference = trigpoly.cos_third_arccos(y), np.cos(np.arccos(y) / 3.0)
    ulp = np.spacing(reference)
    assert np.max(np.abs(got - reference) / ulp) <= 4.0
    assert np.array_equal(trigpoly.cos_third_arccos(np.array([-1.0, 1.0, -3.0, 3.0])), [0.5, 1.0, 0.5, 1.0])
    assert np.isnan(trigpoly.cos_third_arccos(np.array([np.nan])))[0]
    if np.finfo(np.longdouble).eps < 1e-18:
        exact = np.cos(np.arccos(y.astype(np.longdouble)) / 3)
        assert np.max(np.abs(got - exact) / ulp) <= 2.0
        assert np.max(np.abs(reference - exact) / ulp) <= 2.0


def test_the_trisection_guess_is_within_its_stated_bound():
    """TRISECT_GUESS is within 1.44e-6 (relative) of f(t) = (c - 1/2) / t, t = sqrt(1 + 4 c^3 - 3 c), for c in
    [1/2, 1] (t in [0, sqrt 2]): the bound the single Halley step relies on (cubic convergence: below 1e-17)."""
    e = np.linspace(0.0, 0.5, 100001)[1:]  # e = c - 1/2; 1 + y = 6 e^2 + 4 e^3
    t = np.sqrt(e * e * (6.0 + 4.0 * e))
    f = e / t
    guess = np.polynomial.polynomial.polyval(t, trigpoly.TRISECT_GUESS)
    assert np.max(np.abs(guess / f - 1.0)) < 1.44e-6
    assert abs(trigpoly.TRISECT_GUESS[0] * np.sqrt(6.0) - 1.0) < 1.44e-6  # f(0) = 1 / sqrt 6
