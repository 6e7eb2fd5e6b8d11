"""The proof's compiled kernels against the numpy reference, and the pieces of the reference they rest on.

Every compiled enclosure contains the reference's (it is the same, bit for bit) and contains the true values; the
verified singular-value bounds and the determinant test are held to LAPACK and to sampling; the graph and coverage
kernels give the reference's results; and a proof takes the same boxes under both engines.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots import engine
from orthorobots.proof import _covering_kernels, _enclosure_kernels, determinant
from orthorobots.proof.coverage import GridCoverage
from orthorobots.proof.covering import BOTH, THETA2, THETA3, Covering, components
from orthorobots.proof.enclosures import Evaluator
from orthorobots.proof.prove import prove_rdw, prove_regular
from orthorobots.proof.singular_values import GROW, NEWTON_STEPS, SHIFTS, SHRINK, singular_value_bounds
from orthorobots.robot.chain_geometry import geometry_from_design
from orthorobots.robot.design import PRESETS, Design

from .conftest import designs

FIELDS = ("nonsingular", "kinv_lo", "kinv_hi", "det_sign", "fk_share3", "eps_share3")


def random_boxes(rng, n, log_radius):
    c2, c3 = rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 2 * math.pi, n)
    r2 = 10.0**log_radius * rng.uniform(0.2, 1.0, n)
    r3 = 10.0**log_radius * rng.uniform(0.2, 1.0, n)
    r2[: n // 10] = 0.0  # points too
    return c2, r2, c3, r3


# -- the enclosure kernel ------------------------------------------------------------------------------------------
@settings(max_examples=30)
@given(design=designs(), log_radius=st.floats(-7, 0.3), seed=st.integers(0, 10_000))
def test_compiled_enclosures_contain_the_reference(design, log_radius, seed):
    geometry = geometry_from_design(design).normalized()
    evaluator = Evaluator(geometry)
    c2, r2, c3, r3 = random_boxes(np.random.default_rng(seed), 200, log_radius)
    ref = evaluator.reference(c2, r2, c3, r3)
    split = tuple(_enclosure_kernels.split_rows(rows) for rows in (evaluator.center_rows, evaluator.box_rows))
    got = _enclosure_kernels.evaluate(*split, c2, r2, c3, r3)
    rho, z, nonsingular, kinv_lo, kinv_hi = got[:5]
    for name, ours, theirs in (("rho", rho, ref.rho), ("z", z, ref.z)):
        assert np.all(ours.lo <= theirs.lo) and np.all(ours.hi >= theirs.hi), name  # contains
        assert np.array_equal(ours.lo, theirs.lo) and np.array_equal(ours.hi, theirs.hi), name  # and is the same
    assert np.all(kinv_lo <= ref.kinv_lo) and np.all(kinv_hi >= ref.kinv_hi)
    assert np.all(~nonsingular | ref.nonsingular)  # nothing proven that the reference does not prove
    for name, ours in zip(FIELDS, got[2:], strict=True):
        assert np.array_equal(ours, getattr(ref, name)), name


@pytest.mark.parametrize("name", ["numpy", "numba"])
@settings(max_examples=20)
@given(design=designs(), log_radius=st.floats(-6, -0.5), seed=st.integers(0, 10_000))
def test_both_engines_contain_sampled_true_values(name, design, log_radius, seed):
    geometry = geometry_from_design(design).normalized()
    rng = np.random.default_rng(seed)
    n, k = 40, 50
    c2, r2, c3, r3 = random_boxes(rng, n, log_radius)
    with engine.use(name):
        enc = Evaluator(geometry)(c2, r2, c3, r3)
    t2 = (c2[None] + r2[None] * rng.uniform(-1, 1, (k, n))).ravel()
    t3 = (c3[None] + r3[None] * rng.uniform(-1, 1, (k, n))).ravel()
    p, jac = geometry.position(t2, t3), geometry.jacobian(t2, t3)
    sigma = np.linalg.svd(jac, compute_uv=False)
    kinv = (sigma[:, 2] / sigma[:, 0]).reshape(k, n)
    rho, z = np.hypot(p[:, 0], p[:, 1]).reshape(k, n), p[:, 2].reshape(k, n)
    det = np.linalg.det(jac).reshape(k, n)
    slack = 1e-13  # the float evaluation of the samples
    assert np.all((enc.rho.lo - slack <= rho) & (rho <= enc.rho.hi + slack))
    assert np.all((enc.z.lo - slack <= z) & (z <= enc.z.hi + slack))
    assert np.all((enc.kinv_lo - 1e-10 <= kinv) & (kinv <= enc.kinv_hi + 1e-10))
    scale = np.abs(det).max() + 1e-300
    proven = enc.nonsingular & (np.abs(det) > 1e-9 * scale).all(axis=0)
    assert np.all(np.sign(det[:, proven]) == np.sign(det[0, proven]))  # no sign change on a nonsingular box


def test_next_up_and_down_are_nextafter():
    rng = np.random.default_rng(3)
    special = np.array([0.0, -0.0, 5e-324, -5e-324, 2.2250738585072014e-308, 1.0, -1.0, np.finfo(float).max,
                        -np.finfo(float).max, np.inf, -np.inf])
    values = np.concatenate([special, rng.normal(0, 1, 2000) * 10.0 ** rng.uniform(-300, 300, 2000)])
    with np.errstate(over="ignore"):  # nextafter(max, inf) is inf
        for x in values:
            assert _enclosure_kernels.next_up(x) == np.nextafter(x, np.inf)
            assert _enclosure_kernels.next_down(x) == np.nextafter(x, -np.inf)
    assert np.isnan(_enclosure_kernels.next_up(np.nan)) and np.isnan(_enclosure_kernels.next_down(np.nan))


# -- verified singular values --------------------------------------------------------------------------------------
def conditioned_matrices(rng, n):
    """Random 3x3 matrices with singular values spread over 1e-8 .. 10, some nearly double."""
    u, _, vt = np.linalg.svd(rng.normal(size=(n, 3, 3)))
    s = np.sort(np.exp(rng.uniform(-18, 2, (n, 3))), axis=1)[:, ::-1]
    s[: n // 4, 1] = s[: n // 4, 2] * (1 + 10 ** rng.uniform(-12, -2, n // 4))
    s[n // 4: n // 2, 0] = s[n // 4: n // 2, 1] * (1 + 10 ** rng.uniform(-12, -2, n // 4))
    return np.einsum("nij,nj,njk->nik", u, s, vt)


@pytest.mark.parametrize("kind", ["gaussian", "conditioned"])
def test_singular_value_bounds_contain_lapack(kind):
    rng = np.random.default_rng(11)
    m = rng.normal(size=(20_000, 3, 3)) if kind == "gaussian" else conditioned_matrices(rng, 20_000)
    lo3, hi3, lo1, hi1 = singular_value_bounds(m)
    sigma = np.linalg.svd(m, compute_uv=False)
    tol = 4e-16 * sigma[:, 0]  # LAPACK's own error, a few u ||M||
    assert np.all(lo3 <= sigma[:, 2] + tol) and np.all(sigma[:, 2] - tol <= hi3)
    assert np.all(lo1 <= sigma[:, 0] + tol) and np.all(sigma[:, 0] - tol <= hi1)
    assert np.all((0 <= lo3) & (lo3 <= hi3) & (lo1 <= hi1))
    if kind == "gaussian":  # tight away from double roots: far tighter than LAPACK's 1e-12 sigma_max of before
        assert np.median((hi3 - lo3) / sigma[:, 0]) < 1e-12 and np.median((hi1 - lo1) / sigma[:, 0]) < 1e-12
    mlo, mhi = np.empty(3), np.empty(3)
    for k in range(0, len(m), 997):  # the kernel's scalar form is the same computation
        got = _enclosure_kernels._singular_value_bounds(m[k], np.array(SHIFTS), NEWTON_STEPS, GROW, SHRINK, mlo, mhi)
        assert got == (lo3[k], hi3[k], lo1[k], hi1[k])


def test_singular_value_bounds_of_exact_matrices():
    m = np.array([np.diag([3.0, 2.0, 0.5]), np.zeros((3, 3)), np.eye(3), np.diag([1.0, 1.0, 0.0])])
    lo3, hi3, lo1, hi1 = singular_value_bounds(m)
    for k, (s3, s1) in enumerate([(0.5, 3.0), (0.0, 0.0), (1.0, 1.0), (0.0, 1.0)]):
        assert lo3[k] <= s3 <= hi3[k] and lo1[k] <= s1 <= hi1[k]
    assert hi3[0] - lo3[0] < 1e-12 and lo3[1] == 0.0 and hi1[1] < 1e-150


# -- the determinant test ------------------------------------------------------------------------------------------
@settings(max_examples=20)
@given(design=designs(), seed=st.integers(0, 10_000), log_radius=st.floats(-5, -0.5))
def test_determinant_polynomial_and_its_test(design, seed, log_radius):
    geometry = geometry_from_design(design).normalized()
    dmat, emat = determinant.coefficients(geometry)
    rng = np.random.default_rng(seed)
    t2, t3 = rng.uniform(0, 2 * math.pi, 300), rng.uniform(0, 2 * math.pi, 300)
    zero = np.zeros_like(t2)
    b2, b3 = determinant.basis(t2, zero)[0], determinant.basis(t3, zero)[0]
    assert np.allclose(np.sum(b2 * (dmat @ b3), axis=0), geometry.det(t2, t3), rtol=0, atol=1e-12)
    c2, r2, c3, r3 = random_boxes(rng, 300, log_radius)
    proven, share3 = determinant.nonsingular(dmat, emat, c2, r2, c3, r3)
    assert np.all((0 <= share3) & (share3 <= 1))
    for k in np.flatnonzero(proven)[:60]:
        det = geometry.det(c2[k] + r2[k] * rng.uniform(-1, 1, 100), c3[k] + r3[k] * rng.uniform(-1, 1, 100))
        assert np.all(det > 0) or np.all(det < 0)


def test_determinant_proves_long_boxes_beside_a_degenerate_line():
    """fig12-E: det J ~ sin t3 cos t3 vanishes on the whole line cos t3 = 0, which FK maps to one point. A box long
    along that line, at a distance from it, is proven nonsingular by the determinant and not by the Weyl bound."""
    geometry = geometry_from_design(PRESETS["fig12-E"]).normalized()
    evaluator = Evaluator(geometry)
    c2, r2 = np.array([1.0, 2.5]), np.array([0.05, 0.05])
    c3, r3 = np.array([math.pi / 2 + 4e-4, 3 * math.pi / 2 - 4e-4]), np.array([1e-4, 1e-4])
    weyl = evaluator.reference(c2, r2, c3, r3)
    assert not weyl.nonsingular.any()
    proven, share3 = determinant.nonsingular(*evaluator.det_coefficients, c2, r2, c3, r3)
    assert proven.all() and np.all(share3 > 0.75)  # and the split goes across theta3
    assert evaluator(c2, r2, c3, r3).nonsingular.all()
    touching = determinant.nonsingular(*evaluator.det_coefficients, c2, r2, np.full(2, math.pi / 2), r3)[0]
    assert not touching.any()  # a box on the line is not


# -- the covering's kernels ----------------------------------------------------------------------------------------
def refined_covering(limits, seed, engine_name):
    geometry = replace(geometry_from_design(PRESETS["fig4-C"]).normalized(), limits=(None, *limits))
    rng = np.random.default_rng(seed)
    with engine.use(engine_name):
        cov = Covering(geometry, 10**6, progress=False)
        for _ in range(5):
            mask = cov.can_split(rng.uniform(size=len(cov)) < 0.2)
            cov.split(mask, rng.choice([THETA2, THETA3, BOTH], int(mask.sum())))
    return cov


@pytest.mark.parametrize("limits", [(None, None), ((-1.0, 2.0), (0.5, 3.0))])
def test_covering_kernels_match_the_reference(limits):
    ref, comp = refined_covering(limits, 4, "numpy"), refined_covering(limits, 4, "numba")
    assert np.array_equal(ref.l2, comp.l2) and np.array_equal(ref.j, comp.j)
    pairs = [set(zip(*cov.edges(np.ones(len(cov), dtype=bool)), strict=True)) for cov in (ref, comp)]
    assert pairs[0] == pairs[1] and len(pairs[0]) > len(ref)
    rng = np.random.default_rng(5)
    u, v = ref.edges(np.ones(len(ref), dtype=bool))
    for _ in range(5):
        member = rng.uniform(size=len(ref)) < 0.6
        with engine.use("numpy"):
            expected = components(member, u, v, len(ref))  # scipy
        assert np.array_equal(_covering_kernels.components(member, u, v), expected)
    square = (0.4, 0.9, -0.3, 0.2)
    for cov in (ref, comp):
        assert np.array_equal(cov.enc["rho_lo"], ref.enc["rho_lo"])
    with engine.use("numpy"):
        counts_ref = ref.coverage(ref.enc["kinv_hi"] > 0.3, square)[0]
    with engine.use("numba"):
        assert np.array_equal(comp.coverage(comp.enc["kinv_hi"] > 0.3, square)[0], counts_ref)


@pytest.mark.parametrize("engine_name", ["numpy", "numba"])
def test_grid_coverage_follows_the_splits(engine_name):
    geometry = geometry_from_design(PRESETS["fig12-H"]).normalized()
    square = (0.3, 0.7, -0.2, 0.2)
    tests = {"good": lambda e: e["nonsingular"] & (e["kinv_lo"] > 0.25), "all": lambda e: e["rho_lo"] == e["rho_lo"]}
    rng = np.random.default_rng(6)
    with engine.use(engine_name):
        cov = Covering(geometry, 10**6, progress=False)
        with GridCoverage(cov, square, tests) as grid:
            for _ in range(5):
                cov.split(cov.can_split((rng.uniform(size=len(cov)) < 0.3) & cov.meets(square)))
                for name, test in tests.items():
                    assert np.array_equal(grid.counts(name), cov.coverage(test(cov.enc), square)[0])
        assert not cov.watchers


# -- whole proofs under both engines -------------------------------------------------------------------------------
def both_engines(prove, *args, **kwargs):
    out = []
    for name in ("numpy", "numba"):
        with engine.use(name):
            out.append(prove(*args, **kwargs))
    return out


@pytest.mark.parametrize("case", ["regular", "rdw any", "rdw fixed", "refuted"])
def test_a_proof_takes_the_same_boxes_under_both_engines(case):
    design = Design(d2=0.6, d3=2.7, r2=0.76, r3=0.46, d4=1.08)  # a general design (issue 19)
    geometry = geometry_from_design(design)
    square = ((1.2, 1.5), (-0.15, 0.15))
    if case == "regular":
        proofs = both_engines(prove_regular, geometry, square, max_boxes=30_000)
    elif case == "refuted":
        proofs = both_engines(prove_rdw, geometry, ((3.0, 3.4), (0.0, 0.4)), 0.25, max_boxes=30_000)
        assert proofs[0].status == "refuted"
    else:
        proofs = both_engines(prove_rdw, geometry, square, 0.25, posture=case.split()[1], max_boxes=30_000)
    ref, comp = (p.to_dict() for p in proofs)
    for key in ("status", "witness", "explanation", "boxes", "smallest_box", "components"):
        assert ref[key] == comp[key], key
