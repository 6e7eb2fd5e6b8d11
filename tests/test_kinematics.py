
import numpy as np
import pytest
from hypothesis import given, settings

from orthorobots import Design, make_kinematics
from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.conditioning import inverse_condition, singular_values
from orthorobots.robot.kinematics import det_jacobian, dh_chain, tip_jacobian, tip_position

from .conftest import designs


@settings(max_examples=60)
@given(designs())
def test_pinocchio_matches_closed_form_and_dh_product(design):
    rng = np.random.default_rng(1)
    q = rng.uniform(-np.pi, np.pi, (50, 3))
    pin_k = make_kinematics(design, "pinocchio")
    cf_k = make_kinematics(design, "closed-form")
    np.testing.assert_allclose(pin_k.positions(q), cf_k.positions(q), atol=1e-10, rtol=0)
    np.testing.assert_allclose(pin_k.jacobians(q), cf_k.jacobians(q), atol=1e-10, rtol=0)
    for qi, p in zip(q[:5], pin_k.positions(q[:5]), strict=True):
        np.testing.assert_allclose(p, dh_chain(design, qi)[0][-1], atol=1e-10)


@settings(max_examples=30)
@given(designs())
def test_jacobian_matches_central_differences(design):
    rng = np.random.default_rng(2)
    q = rng.uniform(-np.pi, np.pi, (20, 3))
    kin = make_kinematics(design, "pinocchio")
    h = 1e-6
    numeric = np.stack([(kin.positions(q + h * e) - kin.positions(q - h * e)) / (2 * h) for e in np.eye(3)], axis=-1)
    np.testing.assert_allclose(kin.jacobians(q), numeric, atol=1e-7 * max(design.length_scale, 1.0))


@settings(max_examples=40)
@given(designs())
def test_det_closed_form_matches_pinocchio(design):
    rng = np.random.default_rng(3)
    q = rng.uniform(-np.pi, np.pi, (30, 3))
    jac = make_kinematics(design, "pinocchio").jacobians(q)
    np.testing.assert_allclose(np.linalg.det(jac), det_jacobian(design, q[:, 1], q[:, 2]),
                               atol=1e-10 * max(design.length_scale, 1.0) ** 3)


@pytest.mark.parametrize(
    ("design", "factor"),
    [  # det J up to a constant factor, for the five types (the closed forms of docs/method.md)
        (Design(d3=4, d4=2.2), lambda c2, s2, c3, s3, d: s3 * c2 * (d.d3 + c3 * d.d4)),
        (Design(r2=1, d4=1.5), lambda c2, s2, c3, s3, d: c2 * c3 ** 2),
        (Design(d2=4, d4=4), lambda c2, s2, c3, s3, d: s3 * c3),
        (Design(d3=4, d4=2.5, r3=1), lambda c2, s2, c3, s3, d: s3 * (c2 * (d.d3 + c3 * d.d4) + d.r3 * s2)),
        (Design(r2=4, d4=4, r3=1), lambda c2, s2, c3, s3, d: c3 * (c2 * c3 * d.d4 + d.r3 * s2)),
    ],
)
def test_det_is_proportional_to_the_type_factor(design, factor):
    rng = np.random.default_rng(4)
    t2, t3 = rng.uniform(-np.pi, np.pi, (2, 200))
    det = det_jacobian(design, t2, t3)
    f = factor(np.cos(t2), np.sin(t2), np.cos(t3), np.sin(t3), design)
    ratio = det[np.abs(f) > 1e-3] / f[np.abs(f) > 1e-3]
    np.testing.assert_allclose(ratio, ratio[0], rtol=1e-9)


def test_first_column_is_ez_cross_p_and_kinv_ignores_theta1():
    d = Design(d2=0.4, d3=1.2, r2=0.3, r3=0.8, d4=1.1)
    rng = np.random.default_rng(5)
    q = rng.uniform(-np.pi, np.pi, (40, 3))
    p, jac = tip_position(d, q), tip_jacobian(d, q)
    np.testing.assert_allclose(jac[:, :, 0], np.cross([0, 0, 1.0], p), atol=1e-12)
    q2 = q.copy()
    q2[:, 0] = rng.uniform(-np.pi, np.pi, 40)
    np.testing.assert_allclose(inverse_condition(jac), inverse_condition(tip_jacobian(d, q2)), atol=1e-12)


def test_conditioning_matches_numpy_svd():
    rng = np.random.default_rng(6)
    jac = rng.normal(size=(5000, 3, 3))
    jac[:100, :, 2] = jac[:100, :, 0] + 1e-7 * rng.normal(size=(100, 3))  # nearly singular ones
    sigma = np.linalg.svd(jac, compute_uv=False)
    assert np.all(np.abs(singular_values(jac) - sigma) <= 1e-10 * sigma[:, :1])
    np.testing.assert_allclose(inverse_condition(jac), sigma[:, 2] / sigma[:, 0], atol=1e-10)
    assert inverse_condition(np.zeros((3, 3))) == 0.0
    assert inverse_condition(2 * np.eye(3)) == pytest.approx(1.0)


def test_unknown_backend_is_a_clear_error():
    with pytest.raises(InvalidParameter, match="backend"):
        make_kinematics(Design(d4=1), "mujoco")


def test_inverse_condition_of_random_gram_matrices_matches_svd():
    """k^-1 (closed form, its cos(arccos(y) / 3) by trigpoly.cos_third_arccos) against np.linalg.svd's
    sigma_min / sigma_max: 1e-12 relative on well-conditioned random matrices (k^-1 > 1e-3, the squared singular
    values apart by 1e-2 of the largest); on matrices with two equal singular values (the cubic's y = -1 or 1,
    where the rounding of y is amplified) 1e-7 (np.cos(np.arccos(y) / 3) gave 3.3e-7 on these)."""
    rng = np.random.default_rng(61)
    jac = rng.normal(size=(20000, 3, 3))
    q1, q2 = np.linalg.qr(rng.normal(size=(2000, 3, 3)))[0], np.linalg.qr(rng.normal(size=(2000, 3, 3)))[0]
    s = rng.uniform(0.1, 3.0, size=(2000, 2))
    double = q1 * np.stack([s[:, 0], s[:, 0], s[:, 1]], axis=1)[:, None, :] @ q2
    jac = np.concatenate([jac, 5.0 * jac[:500], double])
    sigma = np.linalg.svd(jac, compute_uv=False)
    expected, lam = sigma[:, 2] / sigma[:, 0], sigma ** 2
    error = np.abs(inverse_condition(jac) / expected - 1.0)
    apart = np.minimum(lam[:, 0] - lam[:, 1], lam[:, 1] - lam[:, 2]) > 1e-2 * lam[:, 0]
    fine = (expected > 1e-3) & apart
    assert fine.sum() > 18000
    assert np.max(error[fine]) < 1e-12
    assert np.max(error[-2000:][expected[-2000:] > 1e-3]) < 1e-7
