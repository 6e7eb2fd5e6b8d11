"""The interval-arithmetic proof: enclosures, box adjacency, proofs and refutations, both parts of the RDW claim."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from dataclasses import replace
from pathlib import Path
from types import SimpleNamespace

import example_robot_data
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots.analysis.pipeline import analyze
from orthorobots.exceptions import InvalidParameter
from orthorobots.proof import interval as iv
from orthorobots.proof.covering import Covering
from orthorobots.proof.enclosures import Evaluator
from orthorobots.proof.prove import STATUSES, prove_rdw, prove_regular
from orthorobots.robot.chain_geometry import geometry_from_design, geometry_from_model
from orthorobots.robot.design import PRESETS, Design

from .conftest import designs

ROOT = Path(__file__).resolve().parents[1]
KMIN = 0.25
UR5 = (("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"), "wrist_1_link")
PANDA = (("panda_joint1", "panda_joint2", "panda_joint4"), "panda_link5")


def square(center, edge):
    return SimpleNamespace(center=center, edge=edge)


def scaled(sq, factor):
    """The square ``sq`` with its edge times ``factor``, same centre."""
    return square(sq.center, sq.edge * factor)


@pytest.fixture(scope="module")
def ur5():
    return example_robot_data.load("ur5").model


@pytest.fixture(scope="module")
def panda():
    return example_robot_data.load("panda").model


@pytest.fixture(scope="module")
def analyses():
    return {}


def analysis(cache, name):
    if name not in cache:
        cache[name] = analyze(PRESETS[name], backend="closed-form")
    return cache[name]


# -- interval arithmetic and enclosures ----------------------------------------------------------------------------
def random_interval(rng, n, scale=1.0):
    a, b = rng.normal(0, scale, n), rng.normal(0, scale, n)
    return iv.Interval(np.minimum(a, b), np.maximum(a, b))


def sample(rng, x: iv.Interval, k):
    return x.lo[None, :] + (x.hi - x.lo)[None, :] * rng.uniform(0, 1, (k, len(x.lo)))


def test_interval_operations_contain_sampled_results():
    rng = np.random.default_rng(5)
    x, y = random_interval(rng, 500), random_interval(rng, 500, 1e-3)
    xs, ys = sample(rng, x, 50), sample(rng, y, 50)
    for op, exact in [(x + y, xs + ys), (x - y, xs - ys), (x * y, xs * ys), (x.square(), xs * xs),
                      (iv.hypot(x, y), np.hypot(xs, ys)), (x.times_symmetric(np.full(500, 0.3)), xs * 0.3)]:
        assert np.all((op.lo <= exact) & (exact <= op.hi))
    matrix = rng.normal(0, 1, (4, 6))
    vec = random_interval(rng, 6 * 300).lo.reshape(6, 300)
    box = iv.Interval(vec, vec + rng.uniform(0, 1e-6, vec.shape))
    samples = box.lo[None] + (box.hi - box.lo)[None] * rng.uniform(0, 1, (20, *vec.shape))
    result = iv.dot(matrix, box)
    for s in samples:
        exact = matrix @ s
        assert np.all((result.lo <= exact) & (exact <= result.hi))
    centre, radius = rng.uniform(-10, 10, 400), 10 ** rng.uniform(-8, 0.7, 400)
    cos, sin = iv.cos_sin(centre, radius)
    t = centre[None] + radius[None] * rng.uniform(-1, 1, (50, 400))
    assert np.all(cos.contains(np.cos(t)) & sin.contains(np.sin(t)))
    assert np.all(cos.hi - cos.lo <= 2 * radius + 1e-14)  # width O(r)
    # The padding of numpy's cos/sin covers their error against libm's (math.cos, within an ulp of the truth).
    t = rng.uniform(-4 * math.pi, 4 * math.pi, 20_000)
    libm_cos = np.array([math.cos(x) for x in t])
    libm_sin = np.array([math.sin(x) for x in t])
    assert max(np.abs(np.cos(t) - libm_cos).max(), np.abs(np.sin(t) - libm_sin).max()) < iv.TRIG_PAD / 4


@settings(max_examples=25)
@given(design=designs(), log_radius=st.floats(-6, -0.5), seed=st.integers(0, 1000))
def test_enclosures_contain_the_true_values(design, log_radius, seed):
    geometry = geometry_from_design(design).normalized()
    rng = np.random.default_rng(seed)
    n, k = 40, 60
    c2, c3 = rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 2 * math.pi, n)
    r2 = 10.0**log_radius * rng.uniform(0.5, 1.0, n)
    r3 = 10.0**log_radius * rng.uniform(0.5, 1.0, n)
    enc = Evaluator(geometry)(c2, r2, c3, r3)
    t2 = (c2[None] + r2[None] * rng.uniform(-1, 1, (k, n))).ravel()
    t3 = (c3[None] + r3[None] * rng.uniform(-1, 1, (k, n))).ravel()
    p = geometry.position(t2, t3)
    jac = geometry.jacobian(t2, t3)
    sigma = np.linalg.svd(jac, compute_uv=False)
    kinv = (sigma[:, 2] / sigma[:, 0]).reshape(k, n)
    det = np.linalg.det(jac).reshape(k, n)
    rho, z = np.hypot(p[:, 0], p[:, 1]).reshape(k, n), p[:, 2].reshape(k, n)
    slack = 1e-13  # the float evaluation of the samples themselves
    assert np.all((enc.rho.lo - slack <= rho) & (rho <= enc.rho.hi + slack))
    assert np.all((enc.z.lo - slack <= z) & (z <= enc.z.hi + slack))
    assert np.all((enc.kinv_lo - 1e-10 <= kinv) & (kinv <= enc.kinv_hi + 1e-10))
    nonsingular = enc.nonsingular
    assert np.all(np.sign(det[:, nonsingular]) == enc.det_sign[nonsingular])
    # Tight on small boxes: the k^-1 bounds close in as the radius shrinks.
    if log_radius < -5:
        assert np.all((enc.kinv_hi - enc.kinv_lo)[nonsingular] < 1e-3)


def test_det_sign_at_a_point_is_the_float_sign():
    geometry = geometry_from_design(PRESETS["fig12-H"]).normalized()
    rng = np.random.default_rng(6)
    t2, t3 = rng.uniform(0, 2 * math.pi, 2000), rng.uniform(0, 2 * math.pi, 2000)
    zero = np.zeros_like(t2)
    enc = Evaluator(geometry)(t2, zero, t3, zero)
    det = np.linalg.det(geometry.jacobian(t2, t3))
    proven = enc.det_sign != 0
    assert proven.mean() > 0.99
    assert np.all(np.sign(det[proven]) == enc.det_sign[proven])


# -- box adjacency -------------------------------------------------------------------------------------------------
def brute_force_edges(cov: Covering, torus: tuple[bool, bool]) -> set[tuple[int, int]]:
    top2, top3 = int(cov.l2.max()), int(cov.l3.max())
    size2, size3 = 2 ** (top2 - cov.l2), 2 ** (top3 - cov.l3)
    lo_i, lo_j = cov.i * size2, cov.j * size3
    out = set()

    def touch(a0, a1, b0, b1, wrap, n):
        shifts = (-n, 0, n) if wrap else (0,)
        return any(a0 <= b1 + s and b0 + s <= a1 for s in shifts)

    for u in range(len(cov)):
        for v in range(u + 1, len(cov)):
            if touch(lo_i[u], lo_i[u] + size2[u], lo_i[v], lo_i[v] + size2[v], torus[0], 2**top2) and \
                    touch(lo_j[u], lo_j[u] + size3[u], lo_j[v], lo_j[v] + size3[v], torus[1], 2**top3):
                out.add((u, v))
    return out


@pytest.mark.parametrize("limits", [(None, None), ((-1.0, 2.0), None), ((-1.0, 2.0), (0.5, 3.0))])
def test_box_adjacency_with_mixed_sizes_and_wrap(limits):
    geometry = replace(geometry_from_design(PRESETS["fig4-C"]).normalized(), limits=(None, *limits))
    cov = Covering(geometry, 10**6, progress=False)
    rng = np.random.default_rng(7)
    for _ in range(3):  # refine random boxes, across one axis or both, including ones on the wrap and the faces
        mask = rng.uniform(size=len(cov)) < 0.15
        mask[[0, len(cov) - 1]] = True
        cov.split(mask, axes=rng.integers(1, 4, int(mask.sum())))
    cov.split(cov.can_split(rng.uniform(size=len(cov)) < 0.1))  # and as the proofs split them
    assert (cov.l2 != cov.l3).any()
    u, v = cov.edges(np.ones(len(cov), dtype=bool))
    ours = set(zip(u.tolist(), v.tolist(), strict=True))
    assert len(ours) == len(u) and (u < v).all()
    assert ours == brute_force_edges(cov, (limits[0] is None, limits[1] is None))
    face = cov.on_face()
    assert face.any() == (limits != (None, None))


# -- proofs on the presets -----------------------------------------------------------------------------------------
@pytest.mark.slow
@pytest.mark.parametrize("name", sorted(PRESETS))
def test_preset_squares_are_proved_and_enlarged_ones_refuted(name, analyses):
    result = analysis(analyses, name)
    geometry = geometry_from_design(PRESETS[name])
    regular = prove_regular(geometry, result.regular)
    rdw = prove_rdw(geometry, result.rdw, KMIN)
    assert regular.status == "proved", regular.explanation
    assert rdw.status == "proved", rdw.explanation
    assert regular.boxes > 0 and regular.smallest_box > 0 and regular.seconds > 0
    for sq, prove in ((result.regular, prove_regular), (result.rdw, lambda g, s: prove_rdw(g, s, KMIN))):
        big = prove(geometry, scaled(sq, 1.01))
        assert big.status == "refuted", big.explanation
        rho, z = big.witness
        assert abs(rho - sq.center[0]) <= 1.01 * sq.edge / 2 + 1e-12
        assert abs(z - sq.center[1]) <= 1.01 * sq.edge / 2 + 1e-12
        assert prove(geometry, scaled(sq, 0.9)).status == "proved"


def test_fig4c_squares_and_witnesses(analyses):
    result = analysis(analyses, "fig4-C")
    geometry = geometry_from_design(PRESETS["fig4-C"])
    assert prove_regular(geometry, result.regular).proved
    big = prove_regular(geometry, scaled(result.regular, 1.01))
    assert big.status == "refuted" and "det J" in big.explanation
    # The witness is the image of a zero of det J: on the singular circle of centre (+-1, 0), radius 1.5.
    rho, z = big.witness
    assert min(abs(math.hypot(rho - 1, z) - 1.5), abs(math.hypot(rho + 1, z) - 1.5)) < 1e-6


def test_square_centred_on_the_singular_circle_is_refuted():
    geometry = geometry_from_design(PRESETS["fig4-C"])
    angle = math.radians(60)
    centre = (1 + 1.5 * math.cos(angle), 1.5 * math.sin(angle))  # on the circle of centre (1, 0), radius 1.5
    proof = prove_regular(geometry, square(centre, 0.2))
    assert proof.status == "refuted"
    rdw = prove_rdw(geometry, square(centre, 0.2), KMIN)
    assert rdw.status == "refuted"


def test_interior_singular_curve_is_refuted_by_a_sign_change():
    # fig12-E (d2 = d4 = 4): det J ~ s3 c3, and the whole line c3 = 0 maps to the isolated singular point
    # (4 sqrt 2, 0) inside the workspace; det J changes sign across that line (a box edge of the dyadic covering).
    geometry = geometry_from_design(PRESETS["fig12-E"])
    proof = prove_regular(geometry, square((4 * math.sqrt(2), 0.0), 0.4))
    assert proof.status == "refuted" and "det J" in proof.explanation
    assert proof.witness == pytest.approx((4 * math.sqrt(2), 0.0), abs=1e-6)


def test_unreachable_square_is_refuted():
    geometry = geometry_from_design(PRESETS["fig4-C"])
    for proof in (prove_regular(geometry, ((3.0, 3.2), (0.0, 0.2))),
                  prove_rdw(geometry, ((3.0, 3.2), (0.0, 0.2)), KMIN)):
        assert proof.status == "refuted" and "reaches" in proof.explanation
        assert math.hypot(proof.witness[0] - 1, proof.witness[1]) > 1.5  # outside the lune


@pytest.mark.parametrize("factor", [1e-150, 1e150])
def test_scaled_design_gives_the_same_statuses(factor, analyses):
    result = analysis(analyses, "fig12-C")
    geometry = geometry_from_design(PRESETS["fig12-C"].scaled(factor))

    def at_scale(sq, edge_factor=1.0):
        return square((sq.center[0] * factor, sq.center[1] * factor), sq.edge * factor * edge_factor)

    assert prove_regular(geometry, at_scale(result.regular)).status == "proved"
    assert prove_rdw(geometry, at_scale(result.rdw), KMIN).status == "proved"
    refuted = prove_rdw(geometry, at_scale(result.rdw, 1.01), KMIN)
    assert refuted.status == "refuted" and abs(refuted.witness[0]) > 1e-3 * factor


# -- real robots ---------------------------------------------------------------------------------------------------
def test_ur5_square_established_by_sampling_is_proved(ur5):
    geometry = geometry_from_model(ur5, *UR5)
    centre, edge = (0.45, 0.0), 0.3
    # Dense sampling first: no sign change of det J on a fine joint grid maps into the square.
    t = np.linspace(0, 2 * math.pi, 1201)
    t2, t3 = np.meshgrid(t, t, indexing="ij")
    det = np.linalg.det(geometry.jacobian(t2.ravel(), t3.ravel())).reshape(t2.shape)
    p = geometry.position(t2.ravel(), t3.ravel())
    rho, z = np.hypot(p[:, 0], p[:, 1]).reshape(t2.shape), p[:, 2].reshape(t2.shape)
    change = (np.sign(det[1:, :]) != np.sign(det[:-1, :]))
    inside = (np.abs(rho[1:, :] - centre[0]) < edge / 2) & (np.abs(z[1:, :] - centre[1]) < edge / 2)
    assert not (change & inside).any() and inside.any()
    assert prove_regular(geometry, square(centre, edge)).proved
    assert prove_rdw(geometry, square(centre, edge), 0.1).status in ("proved", "refuted")
    big = prove_regular(geometry, square((0.7, 0.0), 0.4))  # reaches beyond the arm's length (0.82)
    assert big.status == "refuted"


def test_panda_limited_joints(panda):
    geometry = geometry_from_model(panda, *PANDA)
    proved = prove_regular(geometry, square((0.44, -0.02), 0.4))
    assert proved.proved and "joint-limit face" in proved.claim
    assert prove_rdw(geometry, square((0.44, -0.02), 0.2), KMIN).proved
    refuted = prove_regular(geometry, square((0.44, -0.02), 0.5))
    assert refuted.status == "refuted"


# -- posture -------------------------------------------------------------------------------------------------------
def test_fixed_posture_is_stronger_than_any():
    design = Design(r2=2.5, r3=1, d4=1.8)
    result = analyze(design, backend="closed-form")
    geometry = geometry_from_design(design)
    assert prove_rdw(geometry, result.rdw, KMIN, posture="any").proved
    # Issue 12: no single branch keeps k^-1 > 0.25 over this square (0.228 is reached).
    fixed = prove_rdw(geometry, result.rdw, KMIN, posture="fixed", max_boxes=40_000)
    assert fixed.status != "proved"
    small = prove_rdw(geometry, scaled(result.rdw, 0.5), KMIN, posture="fixed")
    assert small.proved and len(small.components) == 1
    info = small.components[0]
    t2, t3 = info["configuration"]
    jac = geometry.jacobian(np.array([t2]), np.array([t3]))[0]
    sigma = np.linalg.svd(jac, compute_uv=False)
    assert sigma[2] / sigma[0] > KMIN and np.sign(np.linalg.det(jac)) == info["det_sign"]


# -- arguments -----------------------------------------------------------------------------------------------------
def test_bad_arguments_name_the_parameter():
    geometry = geometry_from_design(PRESETS["fig4-C"])
    good = ((1.0, 1.5), (-0.2, 0.2))
    for kmin in (0, 1, -0.5, float("nan"), "x"):
        with pytest.raises(InvalidParameter, match="kmin"):
            prove_rdw(geometry, good, kmin)
    for budget in (0, -3, 1.5, True):
        with pytest.raises(InvalidParameter, match="max_boxes"):
            prove_regular(geometry, good, max_boxes=budget)
    with pytest.raises(InvalidParameter, match="posture"):
        prove_rdw(geometry, good, KMIN, posture="some")
    with pytest.raises(InvalidParameter, match="edge > 0"):
        prove_regular(geometry, square((1.0, 0.0), 0.0))
    for bad in (square((1.0, 0.0), -1.0), ((1.5, 1.0), (0.0, 0.1)), ((1.0, 1.0), (0.0, 0.1)),
                ((-0.1, 1.0), (0.0, 0.1)), ((1.0, float("inf")), (0.0, 0.1)), "square", square((0.1, 0.0), 0.5)):
        with pytest.raises(InvalidParameter, match="square"):
            prove_regular(geometry, bad)


def test_budget_gives_undecided_with_counts(analyses):
    result = analysis(analyses, "fig4-C")
    geometry = geometry_from_design(PRESETS["fig4-C"])
    proof = prove_rdw(geometry, result.rdw, KMIN, max_boxes=2000)
    assert proof.status == "undecided" and proof.boxes <= 2000 and "budget" in proof.explanation
    assert proof.smallest_box > 0 and proof.witness is None


def test_progress_bar(capsys):
    geometry = geometry_from_design(PRESETS["fig12-C"])
    assert prove_regular(geometry, ((3.0, 5.0), (-1.0, 1.0)), progress=True).proved


def test_bench_check_mode():
    """The benchmark runs the previous prover (git archive of its commit) beside this one and compares statuses."""
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_proof.py"), "--check"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("| proved | proved |") == 2 and result.stdout.count("| refuted | refuted |") == 1
    assert "statuses equal: yes" in result.stdout and "ratio" in result.stdout


# -- the RDW claim has two parts (issue 19) ------------------------------------------------------------------------
#: A general design whose RDW lies far from its regular square (the regular square sits near z = -2.7, the RDW near
#: z = 0): nothing about the regular square says the RDW is singularity-free.
OUTSIDE = Design(d2=0.6, d3=2.7, r2=0.76, r3=0.46, d4=1.08)


def test_rdw_is_proved_only_with_both_parts():
    from orthorobots.robot.ik import section_ik

    result = analyze(OUTSIDE, backend="closed-form")
    assert result.rdw.edge > 0 and not result.regular.contains(result.rdw)
    geometry = geometry_from_design(OUTSIDE)
    proof = prove_rdw(geometry, result.rdw, KMIN)
    assert proof.status == "proved" and set(proof.parts) == {"singularity_free", "conditioning"}
    assert all(part.proved for part in proof.parts.values())
    assert proof.boxes == sum(part.boxes for part in proof.parts.values())
    # 0.2 % larger, across a singular curve: every point still has a good IK solution (the conditioning part alone,
    # the whole claim before issue 19, is proved), but a singular configuration maps into the square.
    big = scaled(result.rdw, 1.002)
    wrong = prove_rdw(geometry, big, KMIN)
    singular = wrong.parts["singularity_free"]
    assert wrong.parts["conditioning"].status == "proved"
    assert singular.status == "refuted" and "det J" in singular.explanation
    assert wrong.status == "refuted" and wrong.witness == singular.witness
    rho, z = wrong.witness
    assert abs(rho - big.center[0]) <= big.edge / 2 and abs(z - big.center[1]) <= big.edge / 2
    # Independently (closed-form IK): the number of IK solutions changes inside the larger square, not in the RDW.
    counts = [section_ik(OUTSIDE, *sq_points(sq, 81).T)[2] for sq in (result.rdw, big)]
    assert counts[0].min() == counts[0].max() and counts[1].min() != counts[1].max()
    fixed = prove_rdw(geometry, big, KMIN, posture="fixed")
    assert fixed.status == "refuted" and fixed.parts["singularity_free"].status == "refuted"


def sq_points(sq, n):
    """An n x n grid of the closed square ``sq``."""
    r, z = sq.center
    h = sq.edge / 2
    rr, zz = np.meshgrid(np.linspace(r - h, r + h, n), np.linspace(z - h, z + h, n))
    return np.column_stack([rr.ravel(), zz.ravel()])


def test_certificate_reports_both_parts_of_the_rdw():
    from orthorobots.proof.certificate import certify

    result = analyze(OUTSIDE, backend="closed-form")
    cert = certify(result)
    data = json.loads(json.dumps(cert.to_dict()))
    rdw = data["squares"]["rdw"]
    assert data["status"] == rdw["status"] == "proved"
    for part in ("singularity_free", "conditioning"):
        assert {"status", "claim", "witness", "explanation", "boxes", "smallest_box", "seconds"} <= set(rdw[part])
        assert rdw[part]["status"] == "proved"
    assert "no singular configuration" in rdw["singularity_free"]["claim"]
    assert "k^-1 > 0.25" in rdw["conditioning"]["claim"]
    assert "singularity_free" not in data["squares"]["regular"]
    assert "singularity-free PROVED" in cert.summary() and "conditioning     PROVED" in cert.summary()
    assert cert.passed and data["passed"]


# -- crashes of the prover (issue 19) ------------------------------------------------------------------------------
def test_boxes_without_a_touching_pair_have_no_edges():
    geometry = geometry_from_design(PRESETS["fig12-C"]).normalized()
    cov = Covering(geometry, 10**6, progress=False)
    subset = np.zeros(len(cov), dtype=bool)
    subset[[0, 2 * 16 + 5]] = True  # boxes (0, 0) and (2, 5) of the 16 x 16 start: far apart
    u, v = cov.edges(subset)
    assert len(u) == len(v) == 0 and u.dtype == np.int64
    subset[[1]] = True  # (0, 1) touches (0, 0)
    u, v = cov.edges(subset)
    assert list(zip(u.tolist(), v.tolist(), strict=True)) == [(0, 1)]
    # The square of the report: an edges() call on such a subset raised IndexError.
    proof = prove_rdw(geometry_from_design(PRESETS["fig12-C"]), ((3.999, 4.001), (0.299, 0.301)), kmin=KMIN)
    assert proof.status == "proved", proof.explanation


@settings(max_examples=30)
@given(name=st.sampled_from(sorted(PRESETS)), rho=st.floats(0.0, 1.1), z=st.floats(-1.0, 1.0),
       log_edge=st.floats(-6.0, -1.0), aspect=st.sampled_from([1.0, 1e-3, 1e3]))
def test_tiny_and_thin_squares_anywhere(name, rho, z, log_edge, aspect):
    """Tiny squares and thin rectangles at random places (relative to the reach): a status, never an exception."""
    design = PRESETS[name]
    geometry = geometry_from_design(design)
    reach = design.length_scale
    w = 10.0**log_edge * reach
    r0, z0 = rho * reach, z * reach
    bounds = ((r0, r0 + w * min(aspect, 1.0)), (z0, z0 + w / max(aspect, 1.0)))
    regular = prove_regular(geometry, bounds, max_boxes=20_000)
    rdw = prove_rdw(geometry, bounds, KMIN, max_boxes=20_000)
    assert regular.status in STATUSES and rdw.status in STATUSES
    assert {part.status for part in rdw.parts.values()} <= set(STATUSES)
    assert regular.boxes <= 20_000 and rdw.boxes <= 20_000
    if rdw.status == "proved":  # the whole RDW claim implies the regular claim on the same square
        assert regular.status != "refuted"
