"""The two theta2 roots of det J at one theta3 are mirror images in the half-section (same rho, opposite z): the
singular-curve sampling sets the second branch's image from the first's, and the refinement's pair checks and the
branch labelling measure one column only."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots.analysis.pipeline import analyze
from orthorobots.analysis.singular import (
    SingularCurves,
    _length,
    _pair_checks,
    _sample,
    det_theta2_coefficients,
    singular_curves,
)
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.design import Design, preset
from orthorobots.robot.kinematics import det_jacobian, planar_position

from .conftest import designs

#: Round-off of the forward kinematics of unit-scale designs (lengths up to 3), relative to the length scale.
MIRROR_TOL = 1e-12


def _theta3(seed: int, n: int = 4001) -> np.ndarray:
    return np.sort(np.random.default_rng(seed).uniform(-np.pi, np.pi, n))


@settings(max_examples=60)
@given(designs(), st.integers(0, 2**32 - 1))
def test_the_two_roots_are_mirror_images(design, seed):
    """Forward kinematics of both roots (not the sampling's own formulas): same rho, opposite z, and both are roots
    of det J."""
    t3 = _theta3(seed)
    c2, s2, rho, z = _sample(design, t3)
    t2 = np.arctan2(s2, c2)  # SingularCurves.theta2
    ok = np.isfinite(t2[:, 0])
    assert np.array_equal(ok, np.isfinite(t2[:, 1]))  # a sample has both roots or neither
    assert np.array_equal(ok, np.isfinite(rho[:, 0])) and np.array_equal(ok, np.isfinite(z[:, 1]))
    x0, y0, z0 = planar_position(design, t2[ok, 0], t3[ok])
    x1, y1, z1 = planar_position(design, t2[ok, 1], t3[ok])
    scale = design.length_scale
    assert np.max(np.abs(np.hypot(x0, y0) - np.hypot(x1, y1)), initial=0.0) <= MIRROR_TOL * scale
    assert np.max(np.abs(z0 + z1), initial=0.0) <= MIRROR_TOL * scale
    a, b, c = det_theta2_coefficients(design, t3[ok])
    for j in (0, 1):
        assert np.max(np.abs(a * np.cos(t2[ok, j]) + b * np.sin(t2[ok, j]) + c), initial=0.0) <= 1e-12 * scale ** 2
    # The sampled images: column 1 is exactly the mirror of column 0, which is the forward kinematics of its root.
    assert np.array_equal(rho[:, 1], rho[:, 0], equal_nan=True) and np.array_equal(z[:, 1], -z[:, 0], equal_nan=True)
    assert np.max(np.abs(rho[ok, 1] - np.hypot(x1, y1)), initial=0.0) <= 1e-6 * scale
    assert np.max(np.abs(z[ok, 1] - z1), initial=0.0) <= 1e-6 * scale


@settings(max_examples=30)
@given(designs(), st.integers(0, 2**32 - 1))
def test_one_column_pair_checks_are_both_columns(design, seed):
    """On mirrored samples, the one-column gap and crossed gap equal the largest over both columns (the checks as
    written for two independent branches), exactly."""
    t3 = _theta3(seed, 1001)
    c2, _, rho, z = _sample(design, t3)
    lo = np.arange(len(t3) - 1)
    hi = lo + 1
    spacing = 1e-2 * design.length_scale
    size, turning = _pair_checks(rho, z, lo, hi, spacing)
    has = np.isfinite(c2)
    gap = _length(rho[hi] - rho[lo], z[hi] - z[lo])
    cross = _length(rho[hi][:, ::-1] - rho[lo], z[hi][:, ::-1] - z[lo])
    both = np.max(np.where(has[lo] & has[hi], np.minimum(gap, cross), 0.0), axis=1)
    assert np.array_equal(size, both)
    across = np.where(has[:, 0] & has[:, 1], _length(rho[:, 0] - rho[:, 1], z[:, 0] - z[:, 1]), 0.0)
    flip = (has[lo] ^ has[hi]).any(axis=1)
    assert np.array_equal(turning, flip & (np.maximum(across[lo], across[hi]) > spacing / 2))


def test_traced_curves_keep_the_spacing_and_the_mirror():
    """The traced branches come in mirror pairs: every point's mirror (rho, -z) is a point of the curves."""
    design = Design(d2=1.0, d3=0.7, r2=0.4, r3=0.6, d4=1.1)
    spacing = 5e-4 * design.length_scale
    curves = singular_curves(design, spacing)
    assert 0 < curves.spacing <= spacing * (1 + 1e-12)
    mirrored = {(r, -z) for r, z in zip(curves.rho.tolist(), curves.z.tolist(), strict=True)}
    points = set(zip(curves.rho.tolist(), curves.z.tolist(), strict=True))
    assert mirrored == points


#: ``|det J|`` at the traced points, relative to ``d4 L^2`` (8.7e-16 at most on the 26 bench designs).
DET_TOL = 1e-13


@pytest.mark.parametrize("name", ["fig4-C", "fig12-E"])
def test_theta2_is_computed_on_first_access(name):
    """An analysis never computes theta2 (no arctan2/arccos per sample); once read, it is arctan2 of the stored
    cosines and sines, then the whole lines' exact grid, and the points are singular to round-off."""
    design = preset(name)
    assert "theta2" not in vars(analyze(design).singular)
    curves = singular_curves(design, 1e-3 * design.length_scale)  # traced normalised, then scaled(): still lazy
    assert "theta2" not in vars(curves)
    cos, sin, exact = curves.theta2_parts
    theta2 = curves.theta2
    assert vars(curves)["theta2"] is theta2 and curves.theta2 is theta2  # computed once
    assert np.array_equal(theta2[:len(cos)], np.arctan2(sin, cos)) and np.array_equal(theta2[len(cos):], exact)
    lines = np.isin(curves.branch, curves.line_branches)
    assert len(exact) and lines[len(cos):].all() and not lines[:len(cos)].any()
    assert np.max(np.abs(theta2)) <= np.pi
    residual = np.abs(det_jacobian(design, theta2, curves.theta3)).max()
    assert residual <= DET_TOL * design.d4 * design.length_scale ** 2
    assert curves.scaled(2.0).theta2 is theta2  # a computed theta2 is passed on
    with pytest.raises(InvalidParameter, match="theta2"):
        SingularCurves(theta3=curves.theta3, rho=curves.rho, z=curves.z, branch=curves.branch, spacing=1.0)
