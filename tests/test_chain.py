import json

import numpy as np
import pytest

from orthorobots import Design, InvalidParameter, preset
from orthorobots.analysis import analyze
from orthorobots.chain import chain_from_robot, chain_from_urdf, chain_section_ik
from orthorobots.ik import section_ik
from orthorobots.report import format_analysis
from orthorobots.urdf import urdf_string

UR5_JOINTS = ("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint")
JSON_KEYS = {"robot", "joints", "tip", "kmin", "method", "rho_max", "regular", "rdw", "eta", "regular_ratio"}


@pytest.fixture(scope="module")
def ur5_chain():
    return chain_from_robot("ur5", UR5_JOINTS, "wrist_1_link")


@pytest.fixture(scope="module")
def ur5(ur5_chain):
    return analyze(ur5_chain)


def test_ur5_frames_and_limits(ur5_chain):
    frames = [f.name for f in ur5_chain.model.frames]
    assert "wrist_1_link" in frames and "tool0" in frames
    # the UR5's limits are [-2 pi, 2 pi] and [-pi, pi]: none is narrower than a full turn, so all are unlimited
    assert ur5_chain.limits == (None, None, None)
    np.testing.assert_allclose(ur5_chain.box, [[-np.pi, np.pi], [-np.pi, np.pi]])


@pytest.mark.parametrize("source", ["ur5", "fig12-G"])
def test_vectorised_kinematics_match_pinocchio(source, ur5_chain):
    if source == "ur5":
        chain = ur5_chain
    else:
        chain = chain_from_urdf(urdf_string(preset(source)), ["joint1", "joint2", "joint3"], "tip")
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (25, 3))
    at_zero = q.copy()
    at_zero[:, 0] = 0.0
    np.testing.assert_allclose(chain.position(q[:, 1], q[:, 2]), chain.pinocchio_positions(at_zero), atol=1e-12)
    np.testing.assert_allclose(chain.jacobian(q[:, 1], q[:, 2]), chain.pinocchio_jacobians(at_zero), atol=1e-12)
    # theta1 rotates about the first axis: rho and z do not change
    p = chain.pinocchio_positions(q)
    rho, z = chain.section_point(q[:, 1], q[:, 2])
    np.testing.assert_allclose(np.hypot(p[:, 0], p[:, 1]), rho, atol=1e-12)
    np.testing.assert_allclose(p[:, 2], z, atol=1e-12)


def test_numeric_ik_finds_every_closed_form_solution():
    design = Design(d2=1.0, d3=2.0, r2=1.0, r3=0.0, d4=1.5)  # cuspidal: regions with 0, 2 and 4 solutions
    chain = chain_from_urdf(urdf_string(design), ["joint1", "joint2", "joint3"], "tip")
    rng = np.random.default_rng(0)
    rho, z = rng.uniform(0, 4.7, 1500), rng.uniform(-3.5, 3.5, 1500)
    t2, t3, count = chain_section_ik(chain, rho, z)
    _, _, expected = section_ik(design, rho, z)
    assert set(np.unique(expected)) == {0, 2, 4}
    assert (count != expected).sum() <= 1
    valid = np.isfinite(t2)
    r, zz = chain.section_point(t2[valid], t3[valid])
    np.testing.assert_allclose(r, np.repeat(rho, count), atol=1e-9)
    np.testing.assert_allclose(zz, np.repeat(z, count), atol=1e-9)


def test_ur5_analysis(ur5, ur5_chain):
    d = ur5.to_dict()
    assert JSON_KEYS <= set(d)
    json.dumps(d)
    assert d["method"] == "global" and d["joints"] == list(UR5_JOINTS) and d["tip"] == "wrist_1_link"
    assert 0 < ur5.eta < 1 and 0 < ur5.rdw.edge <= ur5.regular.edge
    # reach: shoulder-to-wrist-1 distance with the arm stretched, the lateral offset included
    assert ur5.rho_max == pytest.approx(np.hypot(0.425 + 0.39225, 0.13585 - 0.1197), rel=1e-6)
    assert "eta" in format_analysis(ur5) and "shoulder_lift_joint" in format_analysis(ur5)


def test_ur5_fk_of_numeric_ik_with_pinocchio(ur5, ur5_chain):
    rng = np.random.default_rng(1)
    pts = rng.uniform([0.05, -0.7], [0.8, 0.7], (60, 2))
    t2, t3, count = chain_section_ik(ur5_chain, pts[:, 0], pts[:, 1])
    assert count.max() == 4
    valid = np.isfinite(t2)
    q = np.column_stack([np.zeros(valid.sum()), t2[valid], t3[valid]])
    p = ur5_chain.pinocchio_positions(q)
    np.testing.assert_allclose(np.column_stack([np.hypot(p[:, 0], p[:, 1]), p[:, 2]]),
                               np.repeat(pts, count, axis=0), atol=1e-10)


def test_ur5_certificate_like_check(ur5, ur5_chain):
    """Dense samples of the squares, numeric IK, Pinocchio Jacobians: k^-1 > kmin in the RDW, no singularity."""
    for square, need_kmin in ((ur5.rdw, True), (ur5.regular, False)):
        pts = square.samples(21)
        t2, t3, count = chain_section_ik(ur5_chain, pts[:, 0], pts[:, 1])
        assert count.min() == count.max() > 0  # a constant number of solutions: no singular curve crossed
        valid = np.isfinite(t2)
        q = np.column_stack([np.zeros(valid.sum()), t2[valid], t3[valid]])
        jac = ur5_chain.pinocchio_jacobians(q)
        sv = np.linalg.svd(jac, compute_uv=False)
        kinv = np.full(t2.shape, -1.0)
        kinv[valid] = sv[:, 2] / sv[:, 0]
        assert np.abs(np.linalg.det(jac)).min() > 0
        if need_kmin:
            assert kinv.max(axis=1).min() > ur5.kmin
    # no sign change of det J on a joint grid maps strictly inside the regular square
    t = np.linspace(-np.pi, np.pi, 401)
    g2, g3 = np.meshgrid(t, t)
    det = ur5_chain.det(g2, g3)
    i, j = np.nonzero(det[:, :-1] * det[:, 1:] < 0)
    rho, z = ur5_chain.section_point((g2[i, j] + g2[i, j + 1]) / 2, g3[i, j])
    r0, r1, z0, z1 = ur5.regular.bounds
    assert not np.any((rho > r0) & (rho < r1) & (z > z0) & (z < z1))


@pytest.mark.parametrize("name", ["fig4-C", "fig12-C", "fig12-E"])
def test_chain_of_the_generated_urdf_matches_the_closed_form_analysis(name):
    """The chain route (numeric IK, traced singular curves, Pinocchio's model) against the closed form: eta to 1e-4.

    Type C's ``c3^2`` factor of det J is a double zero: the chain traces it as well (points with cos theta3 = 0).
    """
    chain = chain_from_urdf(urdf_string(preset(name)), ["joint1", "joint2", "joint3"], "tip")
    result = analyze(chain)
    reference = analyze(preset(name), backend="closed-form")
    assert result.rho_max == pytest.approx(reference.rho_max, rel=1e-9)
    assert result.eta == pytest.approx(reference.eta, abs=1e-4)
    assert result.regular_ratio == pytest.approx(reference.regular_ratio, abs=1e-3)
    if name != "fig12-E":
        assert np.any(np.abs(np.cos(result.singular.theta3)) < 1e-9)  # the double zero c3 = 0 is traced


def test_limits_are_used_when_narrower_than_a_turn():
    chain = chain_from_robot("panda")
    assert chain.joints == ("panda_joint1", "panda_joint2", "panda_joint4")
    assert all(lim is not None for lim in chain.limits)
    np.testing.assert_allclose(chain.box, [chain.limits[1], chain.limits[2]])
    _, t3, count = chain_section_ik(chain, [0.4, 0.5], [0.1, -0.2])
    assert count.min() > 0 and np.all(t3[np.isfinite(t3)] <= chain.limits[2][1])


@pytest.mark.parametrize(("joints", "tip"), [
    (("shoulder_pan_joint", "nope", "elbow_joint"), "wrist_1_link"),
    (UR5_JOINTS, "no_such_frame"),
    (("elbow_joint", "shoulder_lift_joint", "shoulder_pan_joint"), "wrist_1_link"),
    (UR5_JOINTS[:2], "wrist_1_link"),
])
def test_bad_chains_are_invalid_parameters(ur5_chain, joints, tip):
    with pytest.raises(InvalidParameter):
        from orthorobots.chain import chain_from_model

        chain_from_model(ur5_chain.model, joints, tip)


def test_unknown_robot_and_missing_file():
    with pytest.raises(InvalidParameter):
        chain_from_robot("no-such-robot")
    with pytest.raises(InvalidParameter):
        chain_from_urdf("/nonexistent/robot.urdf", ["a", "b", "c"], "tip")
