"""The interval-arithmetic certificate: geometry, enclosures, box adjacency, proofs and refutations."""

from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path
from types import SimpleNamespace

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from orthorobots.analysis.pipeline import analyze
from orthorobots.exceptions import InvalidParameter
from orthorobots.proof import interval as iv
from orthorobots.proof.prove import (
    ChainGeometry,
    _Covering,
    _Evaluator,
    geometry_from_design,
    geometry_from_model,
    prove_rdw,
    prove_regular,
)
from orthorobots.robot.design import PRESETS, Design
from orthorobots.robot.urdf import urdf_string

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


# -- geometry against Pinocchio ------------------------------------------------------------------------------------
def check_against_pinocchio(model: pin.Model, joints, tip, seed: int) -> None:
    geometry = geometry_from_model(model, joints, tip)
    data = model.createData()
    frame = model.getFrameId(tip)
    ids = [model.getJointId(name) for name in joints]
    rng = np.random.default_rng(seed)
    for _ in range(20):
        q = pin.neutral(model)
        angles = rng.uniform(-math.pi, math.pi, 3)
        for jid, angle, limits in zip(ids, angles, (None, geometry.limits2, geometry.limits3), strict=True):
            if limits is not None:
                angle = rng.uniform(*limits)
            q[model.joints[jid].idx_q] = angle
        pin.framesForwardKinematics(model, data, q)
        world = np.array(data.oMf[frame].translation)
        jac = pin.computeFrameJacobian(model, data, q, frame, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        jac = jac[:, [model.joints[j].idx_v for j in ids]]
        t1, t2, t3 = (q[model.joints[j].idx_q] for j in ids)
        c, s = math.cos(t1), math.sin(t1)
        rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])  # theta1 rotates about F's z axis
        ours = geometry.frame_origin + geometry.frame_rotation @ rz @ geometry.position(t2, t3)[0]
        ours_jac = geometry.frame_rotation @ rz @ geometry.jacobian(t2, t3)[0]
        tol = 1e-12 * geometry.scale
        np.testing.assert_allclose(ours, world, rtol=0, atol=tol)
        np.testing.assert_allclose(ours_jac, jac, rtol=0, atol=tol)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_geometry_matches_pinocchio_on_our_urdfs(name):
    model = pin.buildModelFromXML(urdf_string(PRESETS[name]))
    check_against_pinocchio(model, ("joint1", "joint2", "joint3"), "tip", seed=1)


@settings(max_examples=15)
@given(design=designs())
def test_geometry_matches_pinocchio_on_random_designs(design):
    model = pin.buildModelFromXML(urdf_string(design))
    check_against_pinocchio(model, ("joint1", "joint2", "joint3"), "tip", seed=2)


def test_geometry_matches_pinocchio_on_ur5_and_panda(ur5, panda):
    check_against_pinocchio(ur5, *UR5, seed=3)
    check_against_pinocchio(panda, *PANDA, seed=4)
    geometry = geometry_from_model(panda, *PANDA)
    assert geometry.limits2 == pytest.approx((-1.7628, 1.7628))
    assert geometry.limits3 == pytest.approx((-3.0718, -0.0698))
    ur5_geometry = geometry_from_model(ur5, *UR5)
    assert ur5_geometry.limits2 is None and ur5_geometry.limits3 is None  # limits span 2 pi or more


def test_geometry_from_design_is_scale_free():
    base = geometry_from_design(PRESETS["fig12-C"])
    for factor in (1e-150, 1e150):
        other = geometry_from_design(PRESETS["fig12-C"].scaled(factor))
        assert other.scale == pytest.approx(base.scale * factor, rel=1e-12)
        np.testing.assert_allclose(other.coefficients, base.coefficients, rtol=0, atol=1e-14)


def test_geometry_rejects_degenerate_chains(panda, ur5):
    with pytest.raises(InvalidParameter, match="joints"):
        geometry_from_model(ur5, ("shoulder_pan_joint", "shoulder_pan_joint", "elbow_joint"), "wrist_1_link")
    with pytest.raises(InvalidParameter, match="joints"):
        geometry_from_model(ur5, ("shoulder_pan_joint", "nope", "elbow_joint"), "wrist_1_link")
    with pytest.raises(InvalidParameter, match="joints"):  # not in series
        geometry_from_model(ur5, ("elbow_joint", "shoulder_lift_joint", "wrist_1_joint"), "wrist_2_link")
    with pytest.raises(InvalidParameter, match="joints"):  # a prismatic joint
        geometry_from_model(panda, ("panda_joint1", "panda_joint2", "panda_finger_joint1"), "panda_leftfinger")
    with pytest.raises(InvalidParameter, match="tip"):
        geometry_from_model(ur5, UR5[0], "no_such_frame")
    with pytest.raises(InvalidParameter, match="tip"):  # a frame before joint 3
        geometry_from_model(ur5, UR5[0], "shoulder_link")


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
    geometry = geometry_from_design(design)
    rng = np.random.default_rng(seed)
    n, k = 40, 60
    c2, c3 = rng.uniform(0, 2 * math.pi, n), rng.uniform(0, 2 * math.pi, n)
    r2 = 10.0**log_radius * rng.uniform(0.5, 1.0, n)
    r3 = 10.0**log_radius * rng.uniform(0.5, 1.0, n)
    enc = _Evaluator(geometry)(c2, r2, c3, r3)
    t2 = (c2[None] + r2[None] * rng.uniform(-1, 1, (k, n))).ravel()
    t3 = (c3[None] + r3[None] * rng.uniform(-1, 1, (k, n))).ravel()
    p = geometry.position(t2, t3) / geometry.scale
    jac = geometry.jacobian(t2, t3) / geometry.scale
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
    geometry = geometry_from_design(PRESETS["fig12-H"])
    rng = np.random.default_rng(6)
    t2, t3 = rng.uniform(0, 2 * math.pi, 2000), rng.uniform(0, 2 * math.pi, 2000)
    zero = np.zeros_like(t2)
    enc = _Evaluator(geometry)(t2, zero, t3, zero)
    det = np.linalg.det(geometry.jacobian(t2, t3))
    proven = enc.det_sign != 0
    assert proven.mean() > 0.99
    assert np.all(np.sign(det[proven]) == enc.det_sign[proven])


# -- box adjacency -------------------------------------------------------------------------------------------------
def brute_force_edges(cov: _Covering, torus: tuple[bool, bool]) -> set[tuple[int, int]]:
    top = int(cov.level.max())
    size = 2 ** (top - cov.level)
    lo_i, lo_j = cov.i * size, cov.j * size
    n = 2**top
    out = set()

    def touch(a0, a1, b0, b1, wrap):
        shifts = (-n, 0, n) if wrap else (0,)
        return any(a0 <= b1 + s and b0 + s <= a1 for s in shifts)

    for u in range(len(cov)):
        for v in range(u + 1, len(cov)):
            if touch(lo_i[u], lo_i[u] + size[u], lo_i[v], lo_i[v] + size[v], torus[0]) and \
                    touch(lo_j[u], lo_j[u] + size[u], lo_j[v], lo_j[v] + size[v], torus[1]):
                out.add((u, v))
    return out


@pytest.mark.parametrize("limits", [(None, None), ((-1.0, 2.0), None), ((-1.0, 2.0), (0.5, 3.0))])
def test_box_adjacency_with_mixed_sizes_and_wrap(limits):
    base = geometry_from_design(PRESETS["fig4-C"])
    geometry = ChainGeometry(o2=base.o2, r2=base.r2, a2=base.a2, t23=base.t23, r23=base.r23, a3=base.a3,
                             p3=base.p3, limits2=limits[0], limits3=limits[1], scale=base.scale)
    cov = _Covering(geometry, 10**6, progress=False)
    rng = np.random.default_rng(7)
    for _ in range(3):  # refine random boxes, including ones on the wrap and the faces
        mask = rng.uniform(size=len(cov)) < 0.15
        mask[[0, len(cov) - 1]] = True
        cov.split(mask)
    u, v = cov.edges(np.ones(len(cov), dtype=bool))
    ours = set(zip(u.tolist(), v.tolist(), strict=True))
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
    result = subprocess.run([sys.executable, str(ROOT / "scripts" / "bench_proof.py"), "--check"],
                            capture_output=True, text=True, timeout=600)
    assert result.returncode == 0, result.stderr
    assert result.stdout.count("| proved |") == 2
