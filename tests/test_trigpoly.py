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
