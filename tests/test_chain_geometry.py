"""The chain geometry read from a Pinocchio model, held to Pinocchio's own FK and Jacobians; its errors."""

from __future__ import annotations

import math
from dataclasses import replace

import example_robot_data
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings

from orthorobots.exceptions import InvalidParameter
from orthorobots.robot.chain_geometry import (
    geometry_from_design,
    geometry_from_model,
    pinocchio_jacobians,
    pinocchio_positions,
)
from orthorobots.robot.design import PRESETS
from orthorobots.robot.urdf import urdf_string

from .conftest import designs

UR5 = (("shoulder_pan_joint", "shoulder_lift_joint", "elbow_joint"), "wrist_1_link")
PANDA = (("panda_joint1", "panda_joint2", "panda_joint4"), "panda_link5")
#: Agreement with Pinocchio, relative to the chain's length (lengths of order 1 to 10 here: tighter than 1e-10).
TOL = 1e-12


@pytest.fixture(scope="module")
def ur5():
    return example_robot_data.load("ur5").model


@pytest.fixture(scope="module")
def panda():
    return example_robot_data.load("panda").model


def check_against_pinocchio(model: pin.Model, joints, tip, seed: int, geometry=None) -> None:
    """Positions and 3x3 positional Jacobians at 20 seeded random configurations (theta1 included, every other joint
    at neutral), in the world frame, against ``framesForwardKinematics`` and ``computeFrameJacobian``."""
    geometry = geometry_from_model(model, joints, tip) if geometry is None else geometry
    data = model.createData()
    frame = model.getFrameId(tip)
    ids = [model.getJointId(name) for name in joints]
    rng = np.random.default_rng(seed)
    for _ in range(20):
        q = pin.neutral(model)
        angles = rng.uniform(-math.pi, math.pi, 3)
        for jid, angle, limits in zip(ids, angles, geometry.limits, strict=True):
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
        ours = geometry.frame_origin + geometry.frame_rotation @ rz @ (geometry.unit * geometry.position(t2, t3))
        ours_jac = geometry.frame_rotation @ rz @ (geometry.unit * geometry.jacobian(t2, t3))
        tol = TOL * geometry.unit * geometry.length_scale
        np.testing.assert_allclose(ours, world, rtol=0, atol=tol)
        np.testing.assert_allclose(ours_jac, jac, rtol=0, atol=tol)


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_geometry_matches_pinocchio_on_our_urdfs(name):
    model = pin.buildModelFromXML(urdf_string(PRESETS[name]))
    check_against_pinocchio(model, ("joint1", "joint2", "joint3"), "tip", seed=1)
    # The normalized geometry (the proof's) is the same chain in another unit.
    normalized = geometry_from_model(model, ("joint1", "joint2", "joint3"), "tip").normalized()
    assert normalized.length_scale == pytest.approx(1.0, rel=1e-15)
    check_against_pinocchio(model, ("joint1", "joint2", "joint3"), "tip", seed=5, geometry=normalized)


@settings(max_examples=15)
@given(design=designs())
def test_geometry_matches_pinocchio_on_random_designs(design):
    model = pin.buildModelFromXML(urdf_string(design))
    check_against_pinocchio(model, ("joint1", "joint2", "joint3"), "tip", seed=2)


def test_geometry_matches_pinocchio_on_ur5_and_panda(ur5, panda):
    check_against_pinocchio(ur5, *UR5, seed=3)
    check_against_pinocchio(panda, *PANDA, seed=4)
    geometry = geometry_from_model(panda, *PANDA)
    assert geometry.limits[1] == pytest.approx((-1.7628, 1.7628))
    assert geometry.limits[2] == pytest.approx((-3.0718, -0.0698))
    np.testing.assert_allclose(geometry.box, [geometry.limits[1], geometry.limits[2]])
    ur5_geometry = geometry_from_model(ur5, *UR5)
    assert ur5_geometry.limits == (None, None, None)  # limits span 2 pi or more
    np.testing.assert_allclose(ur5_geometry.box, [[-np.pi, np.pi], [-np.pi, np.pi]])


def test_pinocchio_helpers_and_derivatives(panda):
    """The helpers the sampled check uses, and dp/dtheta against central differences."""
    geometry = geometry_from_model(panda, *PANDA).normalized()
    rng = np.random.default_rng(8)
    q = np.column_stack([np.zeros(25), rng.uniform(*geometry.limits[1], 25), rng.uniform(*geometry.limits[2], 25)])
    np.testing.assert_allclose(pinocchio_positions(panda, geometry, q), geometry.position(q[:, 1], q[:, 2]),
                               rtol=0, atol=TOL)
    np.testing.assert_allclose(pinocchio_jacobians(panda, geometry, q), geometry.jacobian(q[:, 1], q[:, 2]),
                               rtol=0, atol=TOL)
    h = 1e-6
    _, d2, d3 = geometry.derivatives(q[:, 1], q[:, 2])
    np.testing.assert_allclose(d2, (geometry.position(q[:, 1] + h, q[:, 2]) - geometry.position(q[:, 1] - h, q[:, 2]))
                               / (2 * h), atol=1e-8)
    np.testing.assert_allclose(d3, (geometry.position(q[:, 1], q[:, 2] + h) - geometry.position(q[:, 1], q[:, 2] - h))
                               / (2 * h), atol=1e-8)
    grid = geometry.position(*np.meshgrid(np.linspace(0, 1, 4), np.linspace(0, 1, 5)))
    assert grid.shape == (5, 4, 3)


def test_geometry_from_design_is_scale_free():
    base = geometry_from_design(PRESETS["fig12-C"])
    for factor in (1e-150, 1e150):
        other = geometry_from_design(PRESETS["fig12-C"].scaled(factor))
        assert other.unit == pytest.approx(base.unit * factor, rel=1e-12)
        np.testing.assert_allclose(other.coefficients, base.coefficients, rtol=0, atol=1e-14)


def test_geometry_rejects_degenerate_chains(panda, ur5):
    with pytest.raises(InvalidParameter, match="three distinct joints"):
        geometry_from_model(ur5, ("shoulder_pan_joint", "shoulder_pan_joint", "elbow_joint"), "wrist_1_link")
    with pytest.raises(InvalidParameter, match="a joint of the model"):
        geometry_from_model(ur5, ("shoulder_pan_joint", "nope", "elbow_joint"), "wrist_1_link")
    with pytest.raises(InvalidParameter, match="one serial chain"):
        geometry_from_model(ur5, ("elbow_joint", "shoulder_lift_joint", "wrist_1_joint"), "wrist_2_link")
    with pytest.raises(InvalidParameter, match="revolute"):  # a prismatic joint
        geometry_from_model(panda, ("panda_joint1", "panda_joint2", "panda_finger_joint1"), "panda_leftfinger")
    with pytest.raises(InvalidParameter, match="a frame of the model"):
        geometry_from_model(ur5, UR5[0], "no_such_frame")
    with pytest.raises(InvalidParameter, match="one serial chain"):  # a frame before joint 3
        geometry_from_model(ur5, UR5[0], "shoulder_link")


def test_the_value_object_checks_its_fields():
    base = geometry_from_design(PRESETS["fig4-C"])
    for name, value in (("o2", [1.0, 2.0]), ("r2", np.ones((3, 3))), ("a3", [0.0, 0.0, 2.0]),
                        ("limits", (None, (1.0, 0.5), None)), ("limits", (None, None)), ("unit", 0.0),
                        ("unit", float("nan"))):
        with pytest.raises(InvalidParameter, match=name):
            replace(base, **{name: value})
